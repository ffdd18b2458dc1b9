/*
 * fuzz_robot.c - libFuzzer target for the robot description loader
 * (firmware/fw_robot.c fw_robot_read: fw_ini.c's INI rule over inih, then
 * shared/nl_quad.c's robot.ini key table and check, the ones the Python
 * loader calls too).
 *
 * Any text must give 0 or a documented status with a message naming the
 * file.  A description the loader accepts must pass nl_quad_robot_check
 * again, hold finite numbers and distinct channels 0..15, and be usable:
 * its rest feet finite, the inverse kinematics of them finite (or out of
 * reach, never NaN), the leg primitives and the sensing finite and within
 * the joint limits and the needs' ranges (fuzz_quad.h).
 */
#define _POSIX_C_SOURCE 200809L
#define FUZZ_NAME "fuzz_robot"
#include "fuzz.h"
#include "fuzz_quad.h"

#include "fw_robot.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    nl_quad_robot r;
    nl_quad_sense_cfg c;
    nl_quad_primset p;
    const char *sec, *key;
    char err[512];
    uint64_t rs = fuzz_seed(data, size);
    FILE *f = fuzz_stream(data, size);
    int rc, j, k;
    memset(err, 0, sizeof err);
    rc = fw_robot_read(&r, f, FUZZ_FILE, err, sizeof err);
    fclose(f);
    fuzz_check_status(rc, err, sizeof err);
    if (rc != 0)
        return 0;
    CHECK(nl_quad_robot_check(&r, &sec, &key) == NL_QUAD_OK,
          "accepted a robot its check refuses: [%s] %s", sec, key);
    CHECK(strnlen(r.name, NL_QUAD_NAME_LEN) < NL_QUAD_NAME_LEN && r.name[0],
          "name");
    CHECK(strnlen(r.servo_model, NL_QUAD_NAME_LEN) < NL_QUAD_NAME_LEN &&
          r.servo_model[0], "servo model");
    for (j = 0; j < NL_QUAD_JOINTS; j++) {
        CHECK(r.channel[j] >= 0 && r.channel[j] <= 15, "channel %d",
              (int)r.channel[j]);
        for (k = 0; k < j; k++)
            CHECK(r.channel[k] != r.channel[j], "channel %d twice",
                  (int)r.channel[j]);
        CHECK(isfinite(r.lower_rad[j]) && isfinite(r.upper_rad[j]) &&
              r.lower_rad[j] < r.upper_rad[j] &&
              r.rest_rad[j] >= r.lower_rad[j] &&
              r.rest_rad[j] <= r.upper_rad[j], "joint %d limits", j);
        CHECK(r.stall_torque_nm[j] > 0.0 && isfinite(r.stall_torque_nm[j]) &&
              r.speed_rad_s[j] > 0.0 && isfinite(r.speed_rad_s[j]),
              "joint %d servo", j);
    }
    CHECK(r.upper_m > 0.0 && r.lower_m > 0.0 && isfinite(r.upper_m) &&
          isfinite(r.lower_m) && r.abd_offset_m >= 0.0 &&
          isfinite(r.hip_z_m) && r.control_hz > 0.0 && r.deadband_rad >= 0.0,
          "leg geometry");
    /* Both primitive sets with their default sensing. */
    nl_quad_primset_default(&p, NL_QUAD_SET_LEG);
    nl_quad_sense_default(&c, NL_QUAD_SET_LEG);
    fuzz_exercise_robot(&r, &c, &p, &rs);
    nl_quad_primset_default(&p, NL_QUAD_SET_PAPER);
    nl_quad_sense_default(&c, NL_QUAD_SET_PAPER);
    fuzz_exercise_robot(&r, &c, &p, &rs);
    return 0;
}
