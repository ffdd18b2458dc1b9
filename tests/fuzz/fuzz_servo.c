/*
 * fuzz_servo.c - libFuzzer target for the servo calibration loader
 * (servo_calibration.ini: firmware/fw_config.c fw_servo_read, through
 * shared/nl_servo.c's key table and check, which the Python loader calls
 * too).
 *
 * Any text must give 0 or a documented status naming the file.  A
 * calibration it accepts must pass nl_servo_cal_check again with every
 * value in its documented range, and drive the PCA9685's grid (an
 * oscillator drawn from 20..30 MHz, the 50 Hz frame) as the README
 * promises: for targets anywhere (beyond the joint limits, infinite,
 * NaN), every count written lies inside the joint's pulse limits
 * min_us..max_us on the grid (or the joint has no step there, which
 * nl_servo_counts reports), and the angles read back are finite.  The
 * joint limits are the shipped robot's (shared/robot.ini).
 */
#define _POSIX_C_SOURCE 200809L
#define FUZZ_NAME "fuzz_servo"
#include "fuzz.h"
#include "fuzz_quad.h"

#include "fw_config.h"
#include "fw_robot.h"

/* Target sets tried per accepted calibration. */
#define FUZZ_SERVO_ROUNDS 8

static nl_quad_robot robot;

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    fuzz_load_shipped_robot(&robot);
    return 0;
}

/* A target for joint j: within, at or beyond its limits, or not finite. */
static double target(uint64_t *rs, int j)
{
    double lo = robot.lower_rad[j], hi = robot.upper_rad[j];
    switch (fuzz_next(rs) % 8u) {
    case 0: return lo;
    case 1: return hi;
    case 2: return NAN;
    case 3: return (fuzz_next(rs) & 1u) ? HUGE_VAL : -HUGE_VAL;
    case 4: return fuzz_uniform(rs, lo - 10.0, hi + 10.0);
    default: return fuzz_uniform(rs, lo, hi);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    nl_servo_cal cal;
    nl_servo_grid g;
    const char *sec, *key;
    char err[FW_ERR_MAX];
    uint64_t rs = fuzz_seed(data, size);
    FILE *f = fuzz_stream(data, size);
    double osc;
    int rc, j, k, round, nostep = 0;
    memset(err, 0, sizeof err);
    rc = fw_servo_read(&cal, f, FUZZ_FILE, err, sizeof err);
    fclose(f);
    fuzz_check_status(rc, err, sizeof err);
    if (rc != 0)
        return 0;
    CHECK(nl_servo_cal_check(&cal, &sec, &key) == NL_SERVO_OK,
          "accepted a calibration its check refuses: [%s] %s", sec,
          key ? key : "");
    for (j = 0; j < NL_QUAD_JOINTS; j++) {
        const nl_servo_joint *s = &cal.joint[j];
        CHECK(s->channel >= 0 && s->channel < NL_SERVO_CHANNELS, "channel");
        for (k = 0; k < j; k++)
            CHECK(cal.joint[k].channel != s->channel, "channel twice");
        CHECK(s->direction == 1 || s->direction == -1, "direction");
        CHECK(s->calibrated == 0 || s->calibrated == 1, "calibrated");
        CHECK(s->us_per_rad >= NL_SERVO_US_PER_RAD_MIN &&
              s->us_per_rad <= NL_SERVO_US_PER_RAD_MAX, "us_per_rad");
        CHECK(s->min_us >= NL_SERVO_PULSE_MIN_US && s->min_us < s->max_us &&
              s->max_us <= NL_SERVO_PULSE_MAX_US && s->center_us >= s->min_us &&
              s->center_us <= s->max_us, "pulses of joint %d", j);
    }
    osc = fuzz_uniform(&rs, NL_SERVO_OSC_MIN_HZ, NL_SERVO_OSC_MAX_HZ);
    CHECK(nl_servo_grid_init(&g, osc, nl_servo_prescale(osc, 50.0)) ==
          NL_SERVO_OK, "grid");
    for (j = 0; j < NL_QUAD_JOINTS; j++) {
        uint32_t lo, hi;
        if (nl_servo_joint_limits(&cal.joint[j], &g, &lo, &hi) != NL_SERVO_OK)
            nostep = 1;
    }
    for (round = 0; round < FUZZ_SERVO_ROUNDS; round++) {
        double t[NL_QUAD_JOINTS], a[NL_QUAD_JOINTS];
        uint16_t counts[NL_SERVO_CHANNELS];
        for (j = 0; j < NL_QUAD_JOINTS; j++)
            t[j] = target(&rs, j);
        for (k = 0; k < NL_SERVO_CHANNELS; k++)
            counts[k] = NL_SERVO_OFF;
        rc = nl_servo_counts(&cal, &g, &robot, t, counts);
        if (nostep) {
            CHECK(rc == NL_SERVO_ENOSTEP, "no step, counts %d", rc);
            return 0;
        }
        CHECK(rc >= 0 && rc <= NL_QUAD_JOINTS, "counts: %d", rc);
        for (j = 0; j < NL_QUAD_JOINTS; j++) {
            const nl_servo_joint *s = &cal.joint[j];
            uint32_t n = counts[s->channel];
            double us = nl_servo_grid_us(&g, n);
            CHECK(n < NL_SERVO_STEPS, "joint %d: count %u", j, n);
            CHECK(us >= s->min_us && us <= s->max_us, "joint %d: count %u = "
                  "%.6f us outside [%g, %g] us", j, n, us, s->min_us,
                  s->max_us);
        }
        CHECK(nl_servo_angles(&cal, &g, counts, a) == 0, "angles");
        for (j = 0; j < NL_QUAD_JOINTS; j++)
            CHECK(isfinite(a[j]), "joint %d angle %g", j, a[j]);
    }
    return 0;
}
