/*
 * fuzz_config.c - libFuzzer target for the runtime configuration loader
 * (needsbot.ini: firmware/fw_config.c fw_config_read over the defaults).
 *
 * Any text must give 0 or a documented status naming the file.  A
 * configuration it accepts holds every value inside the range
 * fw_config_read documents for its key (the bounds below are the ones in
 * config_handler: a value outside one got past its check), terminated
 * strings, a bus the runtime knows; fw_config_check then answers 0 or
 * -EINVAL with a message.
 */
#define _POSIX_C_SOURCE 200809L
#define FUZZ_NAME "fuzz_config"
#include "fuzz.h"

#include "fw_config.h"

#define PI 3.14159265358979323846
#define IN(v, lo, hi) CHECK((v) >= (lo) && (v) <= (hi), "%s = %g outside " \
                            "[%g, %g]", #v, (double)(v), (double)(lo),      \
                            (double)(hi))

static void check_string(const char *s, size_t cap, const char *what)
{
    CHECK(strnlen(s, cap) < cap, "%s not terminated", what);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fw_config c;
    char err[FW_ERR_MAX];
    FILE *f = fuzz_stream(data, size);
    int rc;
    memset(err, 0, sizeof err);
    fw_config_default(&c);
    rc = fw_config_read(&c, f, FUZZ_FILE, err, sizeof err);
    fclose(f);
    fuzz_check_status(rc, err, sizeof err);
    if (rc != 0)
        return 0;
    check_string(c.i2c, sizeof c.i2c, "i2c");
    CHECK(!strncmp(c.i2c, "/dev/", 5) || !strcmp(c.i2c, "emu") ||
          !strcmp(c.i2c, "stdio") || !strncmp(c.i2c, "unix:", 5),
          "bus %s", c.i2c);
    IN(c.pca9685_address, 0x40, 0x7f);
    IN(c.pca9685_osc_hz, NL_SERVO_OSC_MIN_HZ, NL_SERVO_OSC_MAX_HZ);
    IN(c.range_sensor, 0, 1);
    IN(c.range_address, 0x08, 0x77);
    IN(c.rate_hz, 1.0, 500.0);
    IN(c.overrun_limit, 1, 1000);
    IN(c.i2c_retries, 0, 20);
    IN(c.log_interval_s, 0.1, 3600.0);
    IN(c.max_ticks, 0, 0xffffffffUL);
    IN(c.max_episodes, 0, 1000000);
    IN(c.bias_s, 0.0, 30.0);
    IN(c.attitude_kp, 0.0, 50.0);
    /* Degrees in the file, radians here (rounding of the conversion). */
    IN(c.tilt_limit_rad, 5.0 * PI / 180.0 * (1 - 1e-12),
       89.0 * PI / 180.0 * (1 + 1e-12));
    IN(c.after_stop, FW_AFTER_EXIT, FW_AFTER_WAIT_LEVEL);
    IN(c.level_rad, 0.5 * PI / 180.0 * (1 - 1e-12),
       45.0 * PI / 180.0 * (1 + 1e-12));
    IN(c.still_rad_s, 0.1 * PI / 180.0 * (1 - 1e-12),
       180.0 * PI / 180.0 * (1 + 1e-12));
    IN(c.still_s, 0.0, 600.0);
    IN(c.rest_hold_s, 0.0, 10.0);
    check_string(c.robot, sizeof c.robot, "robot");
    check_string(c.calibration, sizeof c.calibration, "calibration");
    check_string(c.imu, sizeof c.imu, "imu");
    check_string(c.policy, sizeof c.policy, "policy");
    check_string(c.checkpoint, sizeof c.checkpoint, "checkpoint");
    check_string(c.task, sizeof c.task, "task");
    check_string(c.log_csv, sizeof c.log_csv, "log_csv");
    IN(c.learn, 0, 1);
    IN(c.exploration_cap, 0.0, 1.0);
    IN(c.exploration_floor, 0.0, 1.0);
    IN(c.checkpoint_interval_s, 1.0, 86400.0);
    IN(c.episode_actions, 1, 1000000);
    IN(c.success_distance_m, 0.05, 100.0);
    IN(c.growth_source, FW_GROWTH_ESTIMATE, FW_GROWTH_RANGE);
    IN(c.growth_estimate_mps, 0.0, 2.0);
    IN(c.seed, 0, 0xffffffffUL);
    memset(err, 0, sizeof err);
    rc = fw_config_check(&c, err, sizeof err);
    CHECK(rc == 0 || (rc == -EINVAL && err[0] && strnlen(err, sizeof err) <
                      sizeof err), "fw_config_check: %d", rc);
    return 0;
}
