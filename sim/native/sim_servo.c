/*
 * sim_servo.c - the simulated servos' commands; see sim_servo.h.
 */
#include "sim_servo.h"

#include <math.h>

uint32_t sim_servo_command(const nl_servo_cal *cal, const nl_servo_grid *grid,
                           const uint16_t counts[NL_SERVO_CHANNELS],
                           const double deadband_rad[NL_QUAD_JOINTS],
                           double cmd[NL_QUAD_JOINTS])
{
    double angle[NL_QUAD_JOINTS];
    uint32_t moved = 0, j;
    if (!cmd || !deadband_rad || nl_servo_angles(cal, grid, counts, angle) < 0)
        return 0;
    for (j = 0; j < NL_QUAD_JOINTS; j++)
        /* NaN (no pulse) never passes the comparison. */
        if (fabs(angle[j] - cmd[j]) >= deadband_rad[j]) {
            cmd[j] = angle[j];
            moved |= 1u << j;
        }
    return moved;
}
