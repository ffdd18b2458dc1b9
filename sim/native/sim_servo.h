/*
 * sim_servo.h - the simulated servos' commands from the PCA9685's pulse
 * counts.
 *
 * Every control tick the quadruped body turns the counts the controller
 * (shared/nl_ctl.h) wrote into the angles they stand for (shared/
 * nl_servo.h nl_servo_angles, the calibration the firmware uses) and
 * passes each to its servo unless it differs from the servo's current
 * command by less than that servo's dead band: a hobby servo ignores a
 * change of a few microseconds (robot.ini deadband_rad; per servo, as a
 * randomised robot draws them, sim/quadruped/robots.ini).  The servo
 * then moves toward its command no faster than its speed and with no more
 * than its torque (PyBullet's position control, sim/quadruped/body.py).
 * C because it runs every tick of every episode; no allocation, no I/O;
 * prefix sim_servo_.
 */
#ifndef SIM_SERVO_H
#define SIM_SERVO_H

#include <stdint.h>

#include "nl_servo.h"

#ifdef __cplusplus
extern "C" {
#endif

/* cmd[0..11]: the servos' current commands (rad), updated in place: joint
 * j takes the angle of its channel's count when |angle - cmd[j]| >=
 * deadband_rad[j] (rad, caller-owned, 12 values); a channel at
 * NL_SERVO_OFF (no pulse) keeps its command (the body has no limp servo).  Returns the bit mask of the joints whose
 * command changed (bit j: joint j), 0 also for a NULL argument. */
uint32_t sim_servo_command(const nl_servo_cal *cal, const nl_servo_grid *grid,
                           const uint16_t counts[NL_SERVO_CHANNELS],
                           const double deadband_rad[NL_QUAD_JOINTS],
                           double cmd[NL_QUAD_JOINTS]);

#ifdef __cplusplus
}
#endif

#endif /* SIM_SERVO_H */
