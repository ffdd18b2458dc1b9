/*
 * test_ctl.c - cmocka tests of shared/nl_ctl.c, the controller: its
 * settings, the start-up (rest ticks, bias window, stillness), counts to
 * SI with the IMU calibration, the hold / due / limit rhythm of primitives,
 * the counts it writes, progress from the range and the estimate, episodes
 * with and without an agent, and the replay path.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "nl_ctl.h"
#include "test_core.h"

#define PI 3.14159265358979323846

static void near(double a, double b, double eps, const char *what, int line)
{
    if (!(fabs(a - b) <= eps))
        fail_msg("line %d: %s = %.17g, expected %.17g (+- %g)", line, what, a, b, eps);
}
#define assert_near(a, b, eps) near((a), (b), (eps), #a, __LINE__)

/* Everything a controller points to, for one test. */
typedef struct rig {
    nl_quad_robot robot;
    nl_servo_cal cal;
    nl_quad_sense_cfg sense;
    nl_quad_primset prims;
    nl_ctl_cfg cfg;
    nl_ctl ctl;
    nl_ctl_raw raw;
} rig;

static rig R;   /* big: keep off the stack */

/* Leg set, 50 Hz, rest 0.1 s (5 ticks), bias 0.2 s (10 ticks). */
static void setup_rig(rig *r)
{
    memset(r, 0, sizeof *r);
    test_load_robot(&r->robot);
    test_load_servo_cal(&r->cal, "shared/servo_calibration.ini");
    nl_quad_sense_default(&r->sense, NL_QUAD_SET_LEG);
    nl_quad_primset_default(&r->prims, NL_QUAD_SET_LEG);
    nl_ctl_cfg_default(&r->cfg);
    r->cfg.rest_hold_s = 0.1;
    r->cfg.bias_s = 0.2;
}

static int init(rig *r, nl_agent *a)
{
    return nl_ctl_init(&r->ctl, &r->cfg, &r->robot, &r->cal, &r->sense, &r->prims, a);
}

/* A level, still body at 4 g / 500 dps, with gyro counts g. */
static void level(nl_ctl_raw *raw, int16_t gx, int16_t gy, int16_t gz)
{
    raw->imu[0] = 0;
    raw->imu[1] = 0;
    raw->imu[2] = 8192;          /* 1 g */
    raw->imu[3] = gx;
    raw->imu[4] = gy;
    raw->imu[5] = gz;
}

/* Through the start-up; returns the ticks it took. */
static int start_up(rig *r)
{
    int n = 0, st;
    assert_int_equal(nl_ctl_start(&r->ctl), NL_CTL_OK);
    do {
        st = nl_ctl_sense(&r->ctl, &r->raw);
        n++;
        assert_true(st == NL_CTL_STARTUP || st == NL_CTL_READY);
    } while (st != NL_CTL_READY);
    return n;
}

/* A controller whose start-up takes no gyro bias (bias_s 0), started on a
 * level body whose gyro z reads gz counts: the heading tests' drifting rig. */
static void start_without_bias(rig *r, int16_t gz)
{
    setup_rig(r);
    r->cfg.bias_s = 0.0;
    assert_int_equal(init(r, NULL), NL_CTL_OK);
    level(&r->raw, 0, 0, gz);
    start_up(r);
}

static void test_init_checks(void **state)
{
    rig *r = &R;
    nl_params p;
    nl_agent *a;
    (void)state;
    setup_rig(r);
    assert_int_equal(init(r, NULL), NL_CTL_OK);
    assert_int_equal(r->ctl.phase, NL_CTL_IDLE);
    assert_int_equal(r->ctl.mask, 0x0fff);
    assert_int_equal(r->ctl.counts[12], NL_SERVO_OFF);
    /* 5 rest ticks, 10 bias ticks, dt 0.02 s */
    assert_int_equal(r->ctl.rest_ticks, 5);
    assert_int_equal(r->ctl.bias_ticks, 10);
    assert_near(r->ctl.dt, 0.02, 0.0);
    assert_int_equal(nl_ctl_init(NULL, &r->cfg, &r->robot, &r->cal, &r->sense,
                                 &r->prims, NULL), NL_CTL_EINVAL);
    assert_int_equal(nl_ctl_init(&r->ctl, &r->cfg, &r->robot, NULL, &r->sense,
                                 &r->prims, NULL), NL_CTL_EINVAL);
    r->cfg.rate_hz = 0.0;
    assert_int_equal(init(r, NULL), NL_CTL_EINVAL);
    setup_rig(r);
    r->cfg.attitude_kp = -1.0;
    assert_int_equal(init(r, NULL), NL_CTL_EINVAL);
    setup_rig(r);
    r->cfg.gyro_lsb_per_dps = 0.0;
    assert_int_equal(init(r, NULL), NL_CTL_EINVAL);
    setup_rig(r);
    r->cfg.accel_scale[1] = NAN;
    assert_int_equal(init(r, NULL), NL_CTL_EINVAL);
    setup_rig(r);
    r->cfg.progress = 7;
    assert_int_equal(init(r, NULL), NL_CTL_EINVAL);
    setup_rig(r);
    r->sense.roll_bins = 0;
    assert_int_equal(init(r, NULL), NL_CTL_EINVAL);
    /* an unchecked calibration; one whose limits hold no grid step */
    setup_rig(r);
    r->cal.joint[3].channel = -1;
    assert_int_equal(init(r, NULL), NL_CTL_ECAL);
    setup_rig(r);
    r->cal.joint[3].min_us = 1499.0;
    r->cal.joint[3].max_us = 1502.0;
    assert_int_equal(init(r, NULL), NL_CTL_ECAL);
    /* an agent for another primitive set */
    setup_rig(r);
    nl_params_default(&p, 27, 10);
    p.table_capacity = 256;
    p.library_capacity = 16;
    a = new_agent(&p, 1);
    assert_int_equal(init(r, a), NL_CTL_EAGENT);
    free_agent(a);
    assert_non_null(strstr(nl_ctl_strerror(NL_CTL_EAGENT), "primitive"));
    /* nothing runs before the start */
    setup_rig(r);
    assert_int_equal(init(r, NULL), NL_CTL_OK);
    assert_int_equal(nl_ctl_sense(&r->ctl, &r->raw), NL_CTL_EINVAL);
    assert_int_equal(nl_ctl_apply(&r->ctl, 0), NL_CTL_EINVAL);
}

static void test_startup_bias_from_the_window_only(void **state)
{
    rig *r = &R;
    const double d2r = PI / 180.0;
    int k, st;
    (void)state;
    setup_rig(r);
    assert_int_equal(init(r, NULL), NL_CTL_OK);
    assert_int_equal(nl_ctl_start(&r->ctl), NL_CTL_OK);
    /* rest ticks: a settling servo shakes the body (not still); the bias
     * window: still, with a gyro offset of (33, -13, 7) counts */
    for (k = 0; k < 15; k++) {
        if (k < 5)
            level(&r->raw, k % 2 ? 900 : -900, 0, 0);
        else
            level(&r->raw, 33, -13, 7);
        st = nl_ctl_sense(&r->ctl, &r->raw);
        assert_int_equal(st, k < 14 ? NL_CTL_STARTUP : NL_CTL_READY);
    }
    assert_int_equal(r->ctl.phase, NL_CTL_RUNNING);
    assert_int_equal(r->ctl.bias_status, NL_IMU_OK);
    assert_near(r->ctl.startup_bias[0], 33 / 65.5 * d2r, 1e-12);
    assert_near(r->ctl.startup_bias[1], -13 / 65.5 * d2r, 1e-12);
    assert_near(r->ctl.startup_bias[2], 7 / 65.5 * d2r, 1e-12);
    assert_int_equal(r->ctl.in_episode, 1);
    /* the first running tick: the filter starts from the accelerometer,
     * the bias is gone from the gyro, a primitive is due */
    assert_true(nl_ctl_due(&r->ctl));
    assert_int_equal(nl_ctl_sense(&r->ctl, &r->raw), NL_CTL_DUE);
    assert_near(r->ctl.gyro[0], 0.0, 1e-15);
    assert_near(r->ctl.att.roll, 0.0, 1e-12);
    assert_near(r->ctl.att.pitch, 0.0, 1e-12);
    assert_near(r->ctl.accel[2], NL_IMU_G, 1e-12);
    assert_near(r->ctl.x[0], 1.0, 1e-12);     /* level, at the rest pose */
    assert_near(r->ctl.x[1], 0.0, 0.0);

    /* moving in the window: no bias taken; a restart measures afresh */
    assert_int_equal(nl_ctl_start(&r->ctl), NL_CTL_OK);
    assert_near(r->ctl.startup_bias[0], 0.0, 0.0);
    for (k = 0; k < 15; k++) {
        level(&r->raw, k % 2 ? 900 : -900, 0, 0);
        nl_ctl_sense(&r->ctl, &r->raw);
    }
    assert_int_equal(r->ctl.bias_status, NL_IMU_EMOVING);
    assert_near(r->ctl.startup_bias[0], 0.0, 0.0);
    /* no start-up at all: ready at the first tick, nothing measured */
    setup_rig(r);
    r->cfg.rest_hold_s = r->cfg.bias_s = 0.0;
    assert_int_equal(init(r, NULL), NL_CTL_OK);
    level(&r->raw, 33, 0, 0);
    assert_int_equal(start_up(r), 1);
    assert_int_equal(r->ctl.bias_status, 1);
}

static void test_counts_to_si_with_calibration(void **state)
{
    rig *r = &R;
    const double d2r = PI / 180.0;
    (void)state;
    setup_rig(r);
    r->cfg.rest_hold_s = r->cfg.bias_s = 0.0;
    r->cfg.accel_offset[0] = 0.2;
    r->cfg.accel_scale[0] = 1.1;
    r->cfg.accel_scale[2] = 0.9;
    r->cfg.gyro_bias[1] = 0.01;
    assert_int_equal(init(r, NULL), NL_CTL_OK);
    level(&r->raw, 0, 131, 0);
    r->raw.imu[0] = 4096;                      /* 0.5 g */
    start_up(r);
    nl_ctl_sense(&r->ctl, &r->raw);
    /* the firmware's order: decode, minus offset, times scale */
    assert_near(r->ctl.accel[0], (4096 / 8192.0 * NL_IMU_G - 0.2) * 1.1, 1e-12);
    assert_near(r->ctl.accel[2], (8192 / 8192.0 * NL_IMU_G) * 0.9, 1e-12);
    assert_near(r->ctl.gyro[1], 131 / 65.5 * d2r - 0.01, 1e-12);
    assert_near(r->ctl.att.rate[1], r->ctl.gyro[1], 0.0);
}

static void test_hold_due_and_counts(void **state)
{
    rig *r = &R;
    double want[NL_QUAD_JOINTS];
    uint16_t counts[NL_SERVO_CHANNELS], expect[NL_SERVO_CHANNELS];
    int k;
    (void)state;
    setup_rig(r);
    assert_int_equal(init(r, NULL), NL_CTL_OK);
    level(&r->raw, 0, 0, 0);
    start_up(r);
    /* the start pose is the rest pose, on the grid */
    memset(expect, 0xff, sizeof expect);
    assert_int_equal(nl_servo_counts(&r->cal, &r->ctl.grid, &r->robot,
                                     r->robot.rest_rad, expect), 0);
    assert_int_equal(nl_ctl_pulses(&r->ctl, counts), 0x0fff);
    assert_memory_equal(counts, expect, 12 * sizeof counts[0]);
    assert_int_equal(counts[15], NL_SERVO_OFF);
    assert_int_equal(nl_ctl_sense(&r->ctl, &r->raw), NL_CTL_DUE);
    assert_int_equal(nl_ctl_decide(&r->ctl), NL_CTL_EINVAL);   /* no agent */
    assert_int_equal(nl_ctl_apply(&r->ctl, NL_QUAD_LEG_COUNT), NL_CTL_EINVAL);
    assert_int_equal(nl_ctl_apply(&r->ctl, NL_QUAD_LEG_STEP_FL), NL_CTL_OK);
    nl_quad_primset_apply(&r->robot, &r->prims, NL_QUAD_LEG_STEP_FL,
                          r->robot.rest_rad, want);
    assert_memory_equal(r->ctl.targets, want, sizeof want);
    nl_servo_counts(&r->cal, &r->ctl.grid, &r->robot, want, expect);
    nl_ctl_pulses(&r->ctl, counts);
    assert_memory_equal(counts, expect, 12 * sizeof counts[0]);
    assert_int_equal(r->ctl.actions, 1);
    assert_int_equal(r->ctl.prim, NL_QUAD_LEG_STEP_FL);
    assert_false(nl_ctl_due(&r->ctl));
    assert_int_equal(nl_ctl_apply(&r->ctl, 0), NL_CTL_EINVAL);  /* held */
    /* the leg set holds a primitive 4 ticks: this one and 3 more */
    for (k = 0; k < 3; k++)
        assert_int_equal(nl_ctl_sense(&r->ctl, &r->raw), NL_CTL_HOLD);
    assert_true(nl_ctl_due(&r->ctl));
    assert_int_equal(nl_ctl_sense(&r->ctl, &r->raw), NL_CTL_DUE);
    /* the sensing saw the commanded targets */
    assert_memory_equal(r->ctl.obs.targets, want, sizeof want);
}

/* A moving primitive set (gait): the controller gives the servos the
 * primitive's targets of each tick (nl_quad_primset_at from the targets it
 * started from), its counts too, and the next primitive starts from the
 * last tick's; a direct target stops the motion. */
static void test_gait_moves_every_tick(void **state)
{
    rig *r = &R;
    double start[NL_QUAD_JOINTS], want[NL_QUAD_JOINTS];
    uint16_t counts[NL_SERVO_CHANNELS], expect[NL_SERVO_CHANNELS];
    uint32_t k;
    (void)state;
    setup_rig(r);
    nl_quad_sense_default(&r->sense, NL_QUAD_SET_GAIT);
    nl_quad_primset_default(&r->prims, NL_QUAD_SET_GAIT);
    assert_int_equal(init(r, NULL), NL_CTL_OK);
    level(&r->raw, 0, 0, 0);
    start_up(r);
    assert_int_equal(nl_ctl_sense(&r->ctl, &r->raw), NL_CTL_DUE);
    memcpy(start, r->ctl.targets, sizeof start);
    assert_int_equal(nl_ctl_apply(&r->ctl, NL_QUAD_GAIT_TROT), NL_CTL_OK);
    for (k = 1; k <= r->prims.ticks; k++) {
        nl_quad_primset_at(&r->robot, &r->prims, NL_QUAD_GAIT_TROT, start, k, want);
        assert_memory_equal(r->ctl.targets, want, sizeof want);
        nl_servo_counts(&r->cal, &r->ctl.grid, &r->robot, want, expect);
        nl_ctl_pulses(&r->ctl, counts);
        assert_memory_equal(counts, expect, 12 * sizeof counts[0]);
        if (k < r->prims.ticks)
            assert_int_equal(nl_ctl_sense(&r->ctl, &r->raw), NL_CTL_HOLD);
    }
    assert_int_equal(nl_ctl_sense(&r->ctl, &r->raw), NL_CTL_DUE);
    /* the sensing saw the half-cycle's end; the next one starts there */
    assert_memory_equal(r->ctl.obs.targets, want, sizeof want);
    memcpy(start, want, sizeof start);
    assert_int_equal(nl_ctl_apply(&r->ctl, NL_QUAD_GAIT_LEFT), NL_CTL_OK);
    assert_int_equal(nl_ctl_sense(&r->ctl, &r->raw), NL_CTL_HOLD);
    nl_quad_primset_at(&r->robot, &r->prims, NL_QUAD_GAIT_LEFT, start, 2, want);
    assert_memory_equal(r->ctl.targets, want, sizeof want);
    /* the rest pose commanded directly (a safe stop) is kept */
    assert_int_equal(nl_ctl_set_targets(&r->ctl, r->robot.rest_rad, 0), NL_CTL_OK);
    assert_int_equal(nl_ctl_sense(&r->ctl, &r->raw), NL_CTL_HOLD);
    assert_memory_equal(r->ctl.targets, r->robot.rest_rad, sizeof want);
}

static void test_set_targets(void **state)
{
    rig *r = &R;
    double t[NL_QUAD_JOINTS];
    int k;
    (void)state;
    setup_rig(r);
    assert_int_equal(init(r, NULL), NL_CTL_OK);
    for (k = 0; k < NL_QUAD_JOINTS; k++)
        t[k] = 10.0;
    t[2] = NAN;
    /* a pose any time after init */
    assert_int_equal(nl_ctl_set_targets(&r->ctl, t, 0), NL_CTL_OK);
    assert_near(r->ctl.targets[0], r->robot.upper_rad[0], 0.0);
    assert_near(r->ctl.targets[2], r->robot.rest_rad[2], 0.0);
    /* an action only where one is due */
    assert_int_equal(nl_ctl_set_targets(&r->ctl, t, 3), NL_CTL_EINVAL);
    level(&r->raw, 0, 0, 0);
    start_up(r);
    assert_int_equal(nl_ctl_sense(&r->ctl, &r->raw), NL_CTL_DUE);
    assert_int_equal(nl_ctl_set_targets(&r->ctl, t, 2), NL_CTL_OK);
    assert_int_equal(r->ctl.actions, 1);
    assert_int_equal(r->ctl.prim, -1);
    assert_int_equal(nl_ctl_sense(&r->ctl, &r->raw), NL_CTL_HOLD);
    assert_int_equal(nl_ctl_sense(&r->ctl, &r->raw), NL_CTL_DUE);
}

static void test_progress_range_and_estimate(void **state)
{
    rig *r = &R;
    int k;
    (void)state;
    setup_rig(r);
    r->cfg.rest_hold_s = r->cfg.bias_s = 0.0;
    assert_int_equal(init(r, NULL), NL_CTL_OK);
    level(&r->raw, 0, 0, 0);
    r->raw.range = NL_CTL_RANGE_NEW;
    r->raw.range_mm = 1300;                  /* ignored in the start-up */
    start_up(r);
    r->raw.range_mm = 1491;                  /* the first reading: the start */
    nl_ctl_sense(&r->ctl, &r->raw);
    assert_near(r->ctl.progress_m, 0.0, 0.0);
    assert_int_equal(r->ctl.range_start_mm, 1491);
    r->raw.range_mm = 1400;
    nl_ctl_sense(&r->ctl, &r->raw);
    assert_near(r->ctl.progress_m, 0.091, 1e-15);
    assert_near(r->ctl.x[1], 1.5 * 0.091, 1e-15);   /* goal 1 m */
    r->raw.range = NL_CTL_RANGE_NONE;        /* no new reading: the last one */
    nl_ctl_sense(&r->ctl, &r->raw);
    assert_near(r->ctl.progress_m, 0.091, 1e-15);
    /* the sensor lost: the estimate from then on, 0.058 m/s since the
     * episode began, 4 ticks ago */
    r->raw.range = NL_CTL_RANGE_LOST;
    nl_ctl_sense(&r->ctl, &r->raw);
    assert_near(r->ctl.progress_m, 0.058 * 3 * 0.02, 1e-15);
    r->raw.range = NL_CTL_RANGE_NEW;
    nl_ctl_sense(&r->ctl, &r->raw);
    assert_near(r->ctl.progress_m, 0.058 * 4 * 0.02, 1e-15);
    /* estimate mode ignores the range */
    setup_rig(r);
    r->cfg.rest_hold_s = r->cfg.bias_s = 0.0;
    r->cfg.progress = NL_CTL_PROGRESS_ESTIMATE;
    r->cfg.estimate_mps = 0.1;
    assert_int_equal(init(r, NULL), NL_CTL_OK);
    start_up(r);
    for (k = 0; k < 5; k++) {
        nl_ctl_sense(&r->ctl, &r->raw);
        assert_near(r->ctl.progress_m, 0.1 * k * 0.02, 1e-15);
    }
}

static void test_episode_limits(void **state)
{
    rig *r = &R;
    int k;
    (void)state;
    setup_rig(r);
    r->cfg.rest_hold_s = r->cfg.bias_s = 0.0;
    r->cfg.episode_actions = 3;
    r->cfg.success_distance_m = 0.5;
    assert_int_equal(init(r, NULL), NL_CTL_OK);
    level(&r->raw, 0, 0, 0);
    r->raw.range = NL_CTL_RANGE_NEW;
    r->raw.range_mm = 1500;
    start_up(r);
    for (k = 0; k < 3; k++) {
        int st = nl_ctl_sense(&r->ctl, &r->raw);
        while (st == NL_CTL_HOLD)
            st = nl_ctl_sense(&r->ctl, &r->raw);
        assert_int_equal(st, NL_CTL_DUE);
        assert_int_equal(nl_ctl_apply(&r->ctl, NL_QUAD_LEG_HOLD), NL_CTL_OK);
    }
    for (k = 0; k < 3; k++)
        assert_int_equal(nl_ctl_sense(&r->ctl, &r->raw), NL_CTL_HOLD);
    r->raw.range_mm = 1450;
    assert_int_equal(nl_ctl_sense(&r->ctl, &r->raw), NL_CTL_LIMIT);
    assert_true(nl_ctl_due(&r->ctl));
    assert_near(r->ctl.progress_m, 0.05, 1e-15);
    assert_int_equal(nl_ctl_begin_episode(&r->ctl), NL_CTL_EINVAL);  /* still open */
    assert_int_equal(nl_ctl_end_episode(&r->ctl, 0), NL_CTL_OK);
    assert_int_equal(r->ctl.episodes, 1);
    assert_int_equal(nl_ctl_end_episode(&r->ctl, 0), NL_CTL_OK);      /* once */
    assert_int_equal(r->ctl.episodes, 1);
    /* the next episode starts at this tick, sensed again: progress 0 */
    assert_int_equal(nl_ctl_begin_episode(&r->ctl), NL_CTL_DUE);
    assert_int_equal(r->ctl.actions, 0);
    assert_near(r->ctl.progress_m, 0.0, 0.0);
    assert_near(r->ctl.x[1], 0.0, 0.0);
    assert_int_equal(nl_ctl_apply(&r->ctl, NL_QUAD_LEG_HOLD), NL_CTL_OK);
    /* success distance: 0.5 m of progress ends it too */
    for (k = 0; k < 3; k++)
        nl_ctl_sense(&r->ctl, &r->raw);
    r->raw.range_mm = 950;
    assert_int_equal(nl_ctl_sense(&r->ctl, &r->raw), NL_CTL_LIMIT);
    assert_near(r->ctl.progress_m, 0.5, 1e-15);
}

static void test_decide_is_nl_act(void **state)
{
    rig *r = &R;
    nl_params p;
    nl_agent *a, *twin;
    int k, decided = 0;
    (void)state;
    setup_rig(r);
    r->cfg.rest_hold_s = 0.0;
    r->cfg.bias_s = 0.0;
    nl_params_default(&p, NL_QUAD_LEG_COUNT, 50);
    p.table_capacity = 1024;
    p.library_capacity = 64;
    a = new_agent(&p, 5);
    twin = new_agent(&p, 5);
    assert_int_equal(init(r, a), NL_CTL_OK);
    level(&r->raw, 0, 0, 0);
    start_up(r);                              /* begins the agent's episode */
    nl_begin_episode(twin);
    for (k = 0; k < 200; k++) {
        int st;
        /* a rocking body: the state keys change */
        r->raw.imu[1] = (int16_t)(3000.0 * sin(0.05 * k));
        st = nl_ctl_sense(&r->ctl, &r->raw);
        if (st == NL_CTL_DUE) {
            int32_t prim = nl_ctl_decide(&r->ctl);
            assert_int_equal(prim, nl_act(twin, r->ctl.key, r->ctl.x));
            assert_int_equal(prim, r->ctl.prim);
            decided++;
        }
    }
    assert_int_equal(decided, 50);            /* 4 ticks each */
    assert_int_equal(nl_ctl_end_episode(&r->ctl, 1), NL_CTL_OK);
    assert_int_equal(nl_agent_stats(a)->episode, 1);
    /* an agent outside its episode: the core's refusal comes back */
    assert_int_equal(nl_ctl_start(&r->ctl), NL_CTL_OK);
    start_up(r);
    nl_end_episode(a, 0, r->ctl.x, 0);
    assert_int_equal(nl_ctl_sense(&r->ctl, &r->raw), NL_CTL_DUE);
    assert_int_equal(nl_ctl_decide(&r->ctl), NL_ESTATE);
    free_agent(a);
    free_agent(twin);
}

static void test_sense_given(void **state)
{
    rig *r = &R;
    const double rate[3] = {0.1, -0.2, 0.3};
    nl_quad_obs o;
    double x[2];
    uint64_t key;
    (void)state;
    setup_rig(r);
    r->cfg.rest_hold_s = r->cfg.bias_s = 0.0;
    r->sense.heading_bins = 3;
    assert_int_equal(init(r, NULL), NL_CTL_OK);
    assert_int_equal(nl_ctl_sense_given(&r->ctl, 0.2, 0.1, rate, 0.25, 0.4),
                     NL_CTL_EINVAL);
    level(&r->raw, 0, 0, 0);
    start_up(r);
    assert_int_equal(nl_ctl_sense_given(&r->ctl, 0.2, 0.1, rate, 0.25, 0.4),
                     NL_CTL_DUE);
    memset(&o, 0, sizeof o);
    o.roll = 0.2;
    o.pitch = 0.1;
    memcpy(o.rate, rate, sizeof rate);
    o.progress_m = 0.4;
    o.heading = 0.25;
    memcpy(o.targets, r->robot.rest_rad, sizeof o.targets);
    nl_quad_sense(&r->robot, &r->sense, &o, x, &key);
    assert_int_equal(r->ctl.key, key);
    assert_near(r->ctl.x[0], x[0], 0.0);
    assert_near(r->ctl.x[1], x[1], 0.0);
    assert_near(r->ctl.obs.heading, 0.25, 0.0);
    /* the heading's bin is in the key: another heading, another key */
    o.heading = 0.0;
    nl_quad_sense(&r->robot, &r->sense, &o, x, &key);
    assert_true(r->ctl.key != key);
}

/* 655 gyro counts at 500 dps (65.5 LSB per deg/s): 10 deg/s. */
#define TEN_DPS_COUNTS 655
#define TEN_DPS (10.0 * PI / 180.0)

/* Running ticks of a level body turning at gz counts about z. */
static void turn(rig *r, int16_t gz, int ticks)
{
    int i;
    level(&r->raw, 0, 0, gz);
    for (i = 0; i < ticks; i++)
        assert_true(nl_ctl_sense(&r->ctl, &r->raw) >= NL_CTL_HOLD);
}

static void test_heading_integrates_the_z_rate(void **state)
{
    rig *r = &R;
    double prev, h;
    int i, wrapped = 0;
    (void)state;
    setup_rig(r);
    assert_int_equal(init(r, NULL), NL_CTL_OK);
    level(&r->raw, 0, 0, 0);
    start_up(r);
    assert_near(r->ctl.heading, 0.0, 0.0);
    /* the first running tick starts the filter (no integration), each of
     * the next 50 integrates 10 deg/s over 0.02 s: 0.1745 rad, to the
     * first-order quaternion step's (w dt)^2 ~ 1e-5 per tick */
    turn(r, TEN_DPS_COUNTS, 51);
    assert_near(r->ctl.heading, 50 * 0.02 * TEN_DPS, 1e-6);
    assert_near(r->ctl.obs.heading, r->ctl.heading, 0.0);
    /* turning right: negative */
    turn(r, -2 * TEN_DPS_COUNTS, 50);
    assert_near(r->ctl.heading, -50 * 0.02 * TEN_DPS, 1e-5);
    /* 100 deg/s for 4 s = 400 deg: the heading stays within -pi..pi and
     * steps by 2 pi only where it wraps */
    prev = r->ctl.heading;
    for (i = 0; i < 200; i++) {
        turn(r, 10 * TEN_DPS_COUNTS, 1);
        h = r->ctl.heading;
        assert_true(h >= -PI && h <= PI);
        if (h < prev) {
            wrapped++;
            assert_near(h + 2.0 * PI - prev, 0.02 * 10 * TEN_DPS, 1e-4);
        } else {
            assert_near(h - prev, 0.02 * 10 * TEN_DPS, 1e-4);
        }
        prev = h;
    }
    assert_int_equal(wrapped, 1);
    /* the next episode's start heading is the yaw now */
    assert_int_equal(nl_ctl_end_episode(&r->ctl, 0), NL_CTL_OK);
    assert_true(nl_ctl_begin_episode(&r->ctl) >= NL_CTL_HOLD);
    assert_near(r->ctl.heading, 0.0, 0.0);
    assert_near(r->ctl.yaw_start, r->ctl.att.yaw, 0.0);
    turn(r, TEN_DPS_COUNTS, 50);
    assert_near(r->ctl.heading, 50 * 0.02 * TEN_DPS, 1e-4);
}

static void test_heading_bias_corrected(void **state)
{
    rig *r = &R;
    (void)state;
    /* a gyro z offset of 50 counts (0.76 deg/s) from the start-up on: the
     * start-up bias removes it, the heading does not drift */
    setup_rig(r);
    assert_int_equal(init(r, NULL), NL_CTL_OK);
    level(&r->raw, 0, 0, 50);
    start_up(r);
    assert_int_equal(r->ctl.bias_status, NL_IMU_OK);
    turn(r, 50, 500);
    assert_near(r->ctl.heading, 0.0, 1e-12);
    /* without the start-up bias it drifts 0.76 deg/s * 10 s = 0.13 rad */
    start_without_bias(r, 50);
    turn(r, 50, 501);
    assert_near(r->ctl.heading, 500 * 0.02 * 50 / 65.5 * PI / 180.0, 1e-6);
}

static void test_progress_along_the_start_heading(void **state)
{
    rig *r = &R;
    const double rx = R.robot.range_x_m;
    double h, r_mm;
    int k;
    (void)state;
    setup_rig(r);
    r->sense.heading_bins = 3;       /* the policy senses the heading */
    assert_int_equal(init(r, NULL), NL_CTL_OK);
    level(&r->raw, 0, 0, 0);
    start_up(r);
    r->raw.range = NL_CTL_RANGE_NEW;
    r->raw.range_mm = 1500;
    turn(r, 0, 1);
    assert_near(r->ctl.progress_m, 0.0, 0.0);
    /* turning on the spot by 0.349 rad (20 deg): the beam meets the wall
     * square to the start heading at (1.5 + rx) / cos h - rx; the progress
     * along the start heading stays 0 (the range alone says -0.1 m) */
    r->raw.range = NL_CTL_RANGE_NONE;
    turn(r, 2 * TEN_DPS_COUNTS, 100);
    h = r->ctl.heading;
    assert_near(h, 100 * 0.02 * 2 * TEN_DPS, 1e-4);
    r_mm = floor(1000.0 * ((1.5 + rx) / cos(h) - rx) + 0.5);
    r->raw.range = NL_CTL_RANGE_NEW;
    r->raw.range_mm = (uint32_t)r_mm;
    turn(r, 0, 1);
    assert_near(r->ctl.progress_m, 0.0, 0.5e-3 + 1e-12);
    assert_near(r->ctl.progress_m,
                (1500.0 - r_mm) / 1000.0 + (r_mm / 1000.0 + rx) * (1.0 - cos(h)),
                1e-15);
    /* the estimate counts the ticks along the start heading: sum cos h */
    setup_rig(r);
    r->sense.heading_limit_rad = 0.5; /* senses it as a basic need */
    r->cfg.progress = NL_CTL_PROGRESS_ESTIMATE;
    r->cfg.estimate_mps = 0.1;
    assert_int_equal(init(r, NULL), NL_CTL_OK);
    level(&r->raw, 0, 0, 0);
    start_up(r);
    turn(r, 0, 11);                  /* 10 ticks straight ahead */
    assert_near(r->ctl.progress_m, 0.1 * 10 * 0.02, 0.0);
    for (k = 0; k < 50; k++) {
        double before = r->ctl.progress_m;
        turn(r, 9 * TEN_DPS_COUNTS, 1);
        assert_near(r->ctl.progress_m - before, 0.1 * 0.02 * cos(r->ctl.heading),
                    1e-15);
    }
    /* after 50 ticks at 90 deg/s the robot faces sideways (90 deg): an
     * estimate tick adds (almost) nothing */
    assert_near(r->ctl.heading, PI / 2, 1e-3);
}

/* A policy that does not sense the heading (heading_bins 1, no limit, the
 * C defaults: every policy trained before the heading) gets the progress
 * it was trained with, bit for bit, however far the robot turned. */
static void test_progress_without_the_heading_as_before(void **state)
{
    rig *r = &R;
    int k;
    (void)state;
    setup_rig(r);
    assert_int_equal(nl_quad_senses_heading(&r->sense), 0);
    assert_int_equal(init(r, NULL), NL_CTL_OK);
    level(&r->raw, 0, 0, 0);
    start_up(r);
    r->raw.range = NL_CTL_RANGE_NEW;
    r->raw.range_mm = 1500;
    turn(r, 0, 1);
    r->raw.range = NL_CTL_RANGE_NONE;
    turn(r, 2 * TEN_DPS_COUNTS, 100);
    assert_true(fabs(r->ctl.heading) > 0.3);
    r->raw.range = NL_CTL_RANGE_NEW;
    r->raw.range_mm = 1583;
    turn(r, 0, 1);
    assert_true(r->ctl.progress_m == (1500.0 - 1583.0) / 1000.0);
    setup_rig(r);
    r->cfg.progress = NL_CTL_PROGRESS_ESTIMATE;
    r->cfg.estimate_mps = 0.1;
    assert_int_equal(init(r, NULL), NL_CTL_OK);
    level(&r->raw, 0, 0, 0);
    start_up(r);
    turn(r, 0, 1);
    for (k = 1; k <= 50; k++) {
        turn(r, 9 * TEN_DPS_COUNTS, 1);
        assert_true(r->ctl.progress_m == 0.1 * (double)k * 0.02);
    }
    assert_near(r->ctl.heading, PI / 2, 1e-3);
    assert_int_equal(nl_quad_senses_heading(NULL), 0);
}

static void test_heading_with_the_magnetometer(void **state)
{
    rig *r = &R;
    /* a level body facing 0.7 rad from north in a 20 uT north, 45 uT down
     * field: body-frame (20 cos 0.7, -20 sin 0.7, -45) uT */
    const double field[3] = {20.0 * cos(0.7), -20.0 * sin(0.7), -45.0};
    double drift, gyro_only;
    (void)state;
    /* a gyro z offset the start-up does not remove (no bias window): 50
     * counts = 0.0133 rad/s; over 20 s the gyro's heading drifts 0.27 rad,
     * the fused one settles at drift / gain = 0.027 rad */
    setup_rig(r);
    r->cfg.bias_s = 0.0;
    r->cfg.mag_gain = 0.5;
    assert_int_equal(init(r, NULL), NL_CTL_OK);
    nl_imu_mag_to_counts(field, r->raw.mag);
    r->raw.mag_state = NL_CTL_MAG_NEW;
    level(&r->raw, 0, 0, 50);
    start_up(r);
    turn(r, 50, 1);
    assert_near(r->ctl.mag_yaw, 0.7, 2e-3);   /* whole counts of 0.15 uT */
    assert_near(r->ctl.heading, 0.0, 0.0);    /* the start heading: now */
    turn(r, 50, 1000);
    drift = 50 / 65.5 * PI / 180.0;
    assert_near(r->ctl.heading, drift / 0.5, 2e-3);
    /* gyro only, the same body: it drifts on */
    start_without_bias(r, 50);
    turn(r, 50, 1001);
    gyro_only = r->ctl.heading;
    assert_near(gyro_only, 1000 * 0.02 * drift, 1e-6);
    /* a bad gain */
    setup_rig(r);
    r->cfg.mag_gain = -1.0;
    assert_int_equal(init(r, NULL), NL_CTL_EINVAL);
}

int test_ctl_group(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_init_checks),
        cmocka_unit_test(test_startup_bias_from_the_window_only),
        cmocka_unit_test(test_counts_to_si_with_calibration),
        cmocka_unit_test(test_hold_due_and_counts),
        cmocka_unit_test(test_gait_moves_every_tick),
        cmocka_unit_test(test_set_targets),
        cmocka_unit_test(test_progress_range_and_estimate),
        cmocka_unit_test(test_episode_limits),
        cmocka_unit_test(test_decide_is_nl_act),
        cmocka_unit_test(test_sense_given),
        cmocka_unit_test(test_heading_integrates_the_z_rate),
        cmocka_unit_test(test_heading_bias_corrected),
        cmocka_unit_test(test_progress_along_the_start_heading),
        cmocka_unit_test(test_progress_without_the_heading_as_before),
        cmocka_unit_test(test_heading_with_the_magnetometer),
    };
    return cmocka_run_group_tests_name("nl_ctl", tests, NULL, NULL);
}
