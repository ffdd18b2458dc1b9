/*
 * test_nl_quad.c - cmocka tests of shared/nl_quad.c: robot.ini through
 * inih (as the firmware reads it), the key table's errors, kinematics,
 * sensing, key bins, both primitive sets and the policy.ini keys.
 *
 * Run from the repository root (reads shared/robot.ini).
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "nl_quad.h"
#include "test_core.h"

/* |a - b| <= eps in double precision (cmocka's float assert is float). */
#define assert_double_equal(a, b, eps) near((a), (b), (eps), #a, __LINE__)
static void near(double a, double b, double eps, const char *what, int line)
{
    if (!(fabs(a - b) <= eps))
        fail_msg("line %d: %s = %.17g, expected %.17g (+- %g)", line, what, a, b, eps);
}

static void test_robot_ini_loads(void **state)
{
    nl_quad_robot r;
    (void)state;
    test_load_robot(&r);
    assert_string_equal(r.name, "needsbot-mini");
    assert_true(r.upper_m > 0.0 && r.lower_m > 0.0);
    assert_int_equal(r.channel[0], 0);
    assert_int_equal(r.channel[11], 11);
    assert_true(r.lower_rad[2] < r.rest_rad[2] && r.rest_rad[2] <= r.upper_rad[2]);
}

static void test_robot_set_errors(void **state)
{
    nl_quad_robot r;
    (void)state;
    nl_quad_robot_init(&r);
    assert_int_equal(nl_quad_robot_set(&r, "bodyy", "length_m", "0.2"), NL_QUAD_ESECTION);
    assert_int_equal(nl_quad_robot_set(&r, "body", "lenght_m", "0.2"), NL_QUAD_EKEY);
    assert_int_equal(nl_quad_robot_set(&r, "body", "length_m", "0.2x"), NL_QUAD_EVALUE);
    assert_int_equal(nl_quad_robot_set(&r, "body", "length_m", "-1"), NL_QUAD_EVALUE);
    assert_int_equal(nl_quad_robot_set(&r, "body", "length_m", " 0.2 "), NL_QUAD_OK);
    assert_double_equal(r.body_length_m, 0.2, 0.0);
    assert_int_equal(nl_quad_robot_set(&r, "joint.fl_elbow", "channel", "0"), NL_QUAD_ESECTION);
    assert_int_equal(nl_quad_robot_set(&r, "joint.fl_hip", "chanel", "0"), NL_QUAD_EKEY);
    assert_int_equal(nl_quad_robot_set(&r, "joint.fl_hip", "channel", "16"), NL_QUAD_EVALUE);
    assert_int_equal(nl_quad_robot_set(&r, "joint.fl_hip", "channel", "1.5"), NL_QUAD_EVALUE);
    assert_int_equal(nl_quad_robot_set(&r, "robot", "name",
                                       "a name far too long for the thirty-two bytes"),
                     NL_QUAD_EVALUE);
    assert_int_equal(nl_quad_robot_set(NULL, "body", "length_m", "1"), NL_QUAD_EINVAL);
}

static void test_robot_check_names_problem(void **state)
{
    nl_quad_robot r;
    const char *s, *k;
    (void)state;
    /* missing key */
    test_load_robot(&r);
    r.lower_rad[5] = NAN;
    assert_int_equal(nl_quad_robot_check(&r, &s, &k), NL_QUAD_EMISSING);
    assert_string_equal(s, "joint.fr_knee");
    assert_string_equal(k, "lower_rad");
    test_load_robot(&r);
    r.foot_friction = NAN;
    assert_int_equal(nl_quad_robot_check(&r, &s, &k), NL_QUAD_EMISSING);
    assert_string_equal(s, "leg");
    assert_string_equal(k, "foot_friction");
    /* limits reversed */
    test_load_robot(&r);
    r.lower_rad[7] = 1.0;
    r.upper_rad[7] = -1.0;
    assert_int_equal(nl_quad_robot_check(&r, &s, &k), NL_QUAD_ELIMITS);
    assert_string_equal(s, "joint.rl_hip");
    /* rest outside */
    test_load_robot(&r);
    r.rest_rad[0] = 5.0;
    assert_int_equal(nl_quad_robot_check(&r, &s, &k), NL_QUAD_EREST);
    assert_string_equal(s, "joint.fl_abd");
    assert_string_equal(k, "rest_rad");
    /* channel twice */
    test_load_robot(&r);
    r.channel[11] = 0;
    assert_int_equal(nl_quad_robot_check(&r, &s, &k), NL_QUAD_ECHANNEL);
    assert_string_equal(s, "joint.rr_knee");
    assert_non_null(strstr(nl_quad_strerror(NL_QUAD_ECHANNEL), "channel"));
}

static void test_fk_ik_round_trip(void **state)
{
    nl_quad_robot r;
    uint32_t leg, i;
    (void)state;
    test_load_robot(&r);
    for (leg = 0; leg < NL_QUAD_LEGS; leg++) {
        for (i = 0; i < 50; i++) {
            /* a deterministic sweep over the working range, knee bent */
            double q[3] = {-0.4 + 0.016 * i, -0.6 + 0.03 * i, -0.2 - 0.035 * i};
            double p[3], q2[3], p2[3];
            assert_int_equal(nl_quad_foot_position(&r, leg, q, p), NL_QUAD_OK);
            assert_int_equal(nl_quad_leg_ik(&r, leg, p, q2), NL_QUAD_OK);
            assert_double_equal(q2[0], q[0], 1e-9);
            assert_double_equal(q2[1], q[1], 1e-9);
            assert_double_equal(q2[2], q[2], 1e-9);
            nl_quad_foot_position(&r, leg, q2, p2);
            assert_double_equal(p2[2], p[2], 1e-12);
        }
    }
    {
        double far[3] = {0.0, 0.0, -1.0}, q[3];
        assert_int_equal(nl_quad_leg_ik(&r, 0, far, q), NL_QUAD_EREACH);
    }
}

static void test_foot_sides_and_height(void **state)
{
    nl_quad_robot r;
    double p[3];
    double h = 0.0;
    (void)state;
    test_load_robot(&r);
    nl_quad_foot_position(&r, 0, r.rest_rad, p); /* fl: front, left */
    assert_true(p[0] > 0.0 && p[1] > 0.0);
    nl_quad_foot_position(&r, 3, r.rest_rad + 9, p); /* rr: rear, right */
    assert_true(p[0] < 0.0 && p[1] < 0.0);
    /* rest pose: in the leg plane the foot is d = u cos(hip) + l cos(hip +
     * knee) below the hip pitch axis; abduction a tilts that plane: depth
     * d cos(a) - offset sin(|a|) below the abduction axis (same on all legs,
     * the rest pose is symmetric) */
    {
        double a = r.rest_rad[0];
        double d = r.upper_m * cos(r.rest_rad[1]) +
                   r.lower_m * cos(r.rest_rad[1] + r.rest_rad[2]);
        h = d * cos(a) - r.abd_offset_m * sin(fabs(a)) - r.hip_z_m + r.foot_radius_m;
    }
    assert_double_equal(nl_quad_stand_height(&r), h, 1e-12);
    {
        double t[12];
        memcpy(t, r.rest_rad, sizeof t);
        t[2] = -2.0; /* fold one knee: the three deepest feet still stand */
        assert_double_equal(nl_quad_height_estimate(&r, t), h, 1e-12);
        t[5] = -2.0;
        assert_true(nl_quad_height_estimate(&r, t) < h);
    }
}

static void test_sense_x(void **state)
{
    nl_quad_robot r;
    nl_quad_sense_cfg c;
    nl_quad_obs o;
    double x[2];
    uint64_t key;
    (void)state;
    test_load_robot(&r);
    nl_quad_sense_default(&c, NL_QUAD_SET_LEG);
    memset(&o, 0, sizeof o);
    memcpy(o.targets, r.rest_rad, sizeof o.targets);
    assert_int_equal(nl_quad_sense(&r, &c, &o, x, &key), NL_QUAD_OK);
    assert_double_equal(x[0], 1.0, 1e-12);
    assert_double_equal(x[1], 0.0, 0.0);
    o.roll = 0.5 * c.tilt_limit_rad;
    o.progress_m = 0.5;
    nl_quad_sense(&r, &c, &o, x, &key);
    assert_double_equal(x[0], 0.5, 1e-9);
    assert_double_equal(x[1], 0.75, 1e-12);
    o.roll = 2.0;
    o.progress_m = 3.0;
    nl_quad_sense(&r, &c, &o, x, &key);
    assert_double_equal(x[0], 0.0, 0.0);
    assert_double_equal(x[1], 1.5, 0.0);
    o.progress_m = -0.2;
    nl_quad_sense(&r, &c, &o, x, NULL);
    assert_double_equal(x[1], 0.0, 0.0);
    /* crouch: all knees folded -> height at or below the fall line */
    o.roll = 0.0;
    {
        uint32_t l;
        for (l = 0; l < 4; l++) {
            o.targets[3 * l + 1] = 1.4;
            o.targets[3 * l + 2] = -2.0;
        }
    }
    nl_quad_sense(&r, &c, &o, x, NULL);
    assert_true(x[0] < 0.5);
}

static void test_sense_key(void **state)
{
    nl_quad_robot r;
    nl_quad_sense_cfg c;
    nl_quad_obs o;
    uint64_t k0, k1, k2, k3;
    (void)state;
    test_load_robot(&r);
    nl_quad_sense_default(&c, NL_QUAD_SET_LEG);
    /* roll 3 x pitch 3 x (foot x 4 x lifted 2)^4 */
    assert_int_equal(nl_quad_key_count(&c), 9u * 4096u);
    memset(&o, 0, sizeof o);
    memcpy(o.targets, r.rest_rad, sizeof o.targets);
    nl_quad_sense(&r, &c, &o, NULL, &k0);
    o.roll = 0.05; /* same centre bin */
    nl_quad_sense(&r, &c, &o, NULL, &k1);
    assert_true(k0 == k1);
    o.roll = 0.25;
    nl_quad_sense(&r, &c, &o, NULL, &k2);
    assert_true(k2 != k0);
    o.roll = 0.0;
    o.progress_m = 0.7; /* progress_bins 1: ignored */
    nl_quad_sense(&r, &c, &o, NULL, &k3);
    assert_true(k3 == k0);
    c.progress_bins = 4;
    nl_quad_sense(&r, &c, &o, NULL, &k3);
    assert_true(k3 != k0);
    assert_true(k3 < nl_quad_key_count(&c));
    c.roll_bins = 0;
    assert_int_equal(nl_quad_sense(&r, &c, &o, NULL, &k3), NL_QUAD_EINVAL);
    assert_int_equal(nl_quad_key_count(&c), 0);
}

/* The heading error's bin in the key, as a digit of the key's top radix. */
static uint64_t heading_bin(const nl_quad_robot *r, nl_quad_sense_cfg *c,
                            nl_quad_obs *o, double heading)
{
    uint64_t key, base;
    uint32_t n = c->heading_bins;
    c->heading_bins = 1;
    base = nl_quad_key_count(c);
    c->heading_bins = n;
    o->heading = heading;
    assert_int_equal(nl_quad_sense(r, c, o, NULL, &key), NL_QUAD_OK);
    return key / base;
}

static void test_sense_heading(void **state)
{
    nl_quad_robot r;
    nl_quad_sense_cfg c;
    nl_quad_obs o;
    uint64_t k0, k1;
    double x[2];
    (void)state;
    test_load_robot(&r);
    nl_quad_sense_default(&c, NL_QUAD_SET_LEG);
    memset(&o, 0, sizeof o);
    memcpy(o.targets, r.rest_rad, sizeof o.targets);
    /* off by default: the key and x of the sensing before the heading */
    assert_int_equal(c.heading_bins, 1);
    assert_double_equal(c.heading_limit_rad, 0.0, 0.0);
    assert_int_equal(nl_quad_key_count(&c), 9u * 4096u);
    nl_quad_sense(&r, &c, &o, x, &k0);
    o.heading = 2.5;
    nl_quad_sense(&r, &c, &o, x, &k1);
    assert_true(k0 == k1);
    assert_double_equal(x[0], 1.0, 1e-12);
    /* 3 bins over +-0.3: right below -0.1, straight within +-0.1, left
     * above 0.1, the end bins beyond +-0.3 (and NaN in bin 0) */
    c.heading_bins = 3;
    assert_int_equal(nl_quad_key_count(&c), 3u * 9u * 4096u);
    assert_int_equal(heading_bin(&r, &c, &o, -3.0), 0);
    assert_int_equal(heading_bin(&r, &c, &o, -0.1 - 1e-9), 0);
    assert_int_equal(heading_bin(&r, &c, &o, -0.1 + 1e-9), 1);
    assert_int_equal(heading_bin(&r, &c, &o, 0.0), 1);
    assert_int_equal(heading_bin(&r, &c, &o, 0.1 - 1e-9), 1);
    assert_int_equal(heading_bin(&r, &c, &o, 0.1 + 1e-9), 2);
    assert_int_equal(heading_bin(&r, &c, &o, 3.0), 2);
    assert_int_equal(heading_bin(&r, &c, &o, NAN), 0);
    /* the lower digits are the old key's */
    o.heading = 0.0;
    nl_quad_sense(&r, &c, &o, NULL, &k1);
    assert_true(k1 == k0 + 1u * 9u * 4096u);
    /* the need: x_basic falls linearly to 0 at heading_limit_rad */
    c.heading_limit_rad = 0.5;
    o.heading = 0.0;
    nl_quad_sense(&r, &c, &o, x, NULL);
    assert_double_equal(x[0], 1.0, 1e-12);
    o.heading = -0.25;
    nl_quad_sense(&r, &c, &o, x, NULL);
    assert_double_equal(x[0], 0.5, 1e-12);
    o.heading = 0.5;
    nl_quad_sense(&r, &c, &o, x, NULL);
    assert_double_equal(x[0], 0.0, 0.0);
    o.heading = -3.0;
    nl_quad_sense(&r, &c, &o, x, NULL);
    assert_double_equal(x[0], 0.0, 0.0);
    /* with the tilt term: the product */
    o.heading = 0.25;
    o.roll = 0.5 * c.tilt_limit_rad;
    nl_quad_sense(&r, &c, &o, x, NULL);
    assert_double_equal(x[0], 0.25, 1e-9);
    /* bad settings */
    c.heading_limit_rad = -0.1;
    assert_int_equal(nl_quad_key_count(&c), 0);
    c.heading_limit_rad = 0.0;
    c.heading_max_rad = 0.0;
    assert_int_equal(nl_quad_key_count(&c), 0);
    c.heading_max_rad = 0.3;
    c.heading_bins = 0;
    assert_int_equal(nl_quad_key_count(&c), 0);
    /* the policy.ini keys */
    assert_int_equal(nl_quad_task_set(&c, NULL, "sense", "heading_bins", "5"), NL_QUAD_OK);
    assert_int_equal(c.heading_bins, 5);
    assert_int_equal(nl_quad_task_set(&c, NULL, "sense", "heading_max_rad", "0.2"),
                     NL_QUAD_OK);
    assert_double_equal(c.heading_max_rad, 0.2, 0.0);
    assert_int_equal(nl_quad_task_set(&c, NULL, "sense", "heading_limit_rad", "0.4"),
                     NL_QUAD_OK);
    assert_double_equal(c.heading_limit_rad, 0.4, 0.0);
}

static void test_paper_set(void **state)
{
    nl_quad_robot r;
    nl_quad_primset p;
    double out[12];
    uint32_t hold = 0, j, pow3 = 1;
    (void)state;
    test_load_robot(&r);
    nl_quad_primset_default(&p, NL_QUAD_SET_PAPER);
    assert_int_equal(nl_quad_primset_count(&p), 531441u);
    for (j = 0; j < 12; j++) {
        hold += pow3; /* digit 1 everywhere */
        pow3 *= 3u;
    }
    assert_int_equal(nl_quad_primset_apply(&r, &p, hold, r.rest_rad, out), NL_QUAD_OK);
    assert_memory_equal(out, r.rest_rad, sizeof out);
    /* prim 0: every joint -d; prim with only digit 0 = 2: joint 0 +d */
    nl_quad_primset_apply(&r, &p, 0, r.rest_rad, out);
    for (j = 0; j < 12; j++)
        assert_double_equal(out[j], fmax(r.rest_rad[j] - p.step_rad, r.lower_rad[j]), 1e-12);
    nl_quad_primset_apply(&r, &p, hold + 1, r.rest_rad, out);
    assert_double_equal(out[0], r.rest_rad[0] + p.step_rad, 1e-12);
    assert_double_equal(out[1], r.rest_rad[1], 0.0);
    /* knee rest is -1.0, upper limit 0.0: +d repeatedly clamps there */
    {
        double t[12];
        int i;
        memcpy(t, r.rest_rad, sizeof t);
        for (i = 0; i < 30; i++)
            nl_quad_primset_apply(&r, &p, 531440u, t, t); /* all +d */
        for (j = 0; j < 12; j++)
            assert_double_equal(t[j], r.upper_rad[j], 0.0);
    }
    assert_int_equal(nl_quad_primset_apply(&r, &p, 531441u, r.rest_rad, out), NL_QUAD_EINVAL);
}

static void foot(const nl_quad_robot *r, const double *t, uint32_t leg, double p[3])
{
    nl_quad_foot_position(r, leg, t + 3 * leg, p);
}

static void test_leg_set(void **state)
{
    nl_quad_robot r;
    nl_quad_primset p;
    double out[12], t[12], p0[3], pf[3];
    uint32_t l;
    (void)state;
    test_load_robot(&r);
    nl_quad_primset_default(&p, NL_QUAD_SET_LEG);
    assert_int_equal(nl_quad_primset_count(&p), NL_QUAD_LEG_COUNT);
    nl_quad_primset_apply(&r, &p, NL_QUAD_LEG_STEP_FL, r.rest_rad, out);
    for (l = 0; l < 4; l++) {
        foot(&r, r.rest_rad, l, p0);
        foot(&r, out, l, pf);
        if (l == 0) {
            assert_double_equal(pf[0], p0[0] + p.stride_m / 2, 1e-9);
            assert_double_equal(pf[2], p0[2] + p.lift_m, 1e-9);
        } else {
            assert_double_equal(pf[0], p0[0] - p.push_m, 1e-9);
            assert_double_equal(pf[2], p0[2], 1e-9);
        }
        assert_double_equal(pf[1], p0[1], 1e-9);
    }
    /* pushes stop at the back end of the stride */
    memcpy(t, r.rest_rad, sizeof t);
    for (l = 0; l < 10; l++)
        nl_quad_primset_apply(&r, &p, NL_QUAD_LEG_STEP_FL, t, t);
    foot(&r, r.rest_rad, 3, p0);
    foot(&r, t, 3, pf);
    assert_double_equal(pf[0], p0[0] - p.stride_m / 2, 1e-9);
    /* a trot step lifts the diagonal pair */
    nl_quad_primset_apply(&r, &p, NL_QUAD_LEG_STEP_FR_RL, r.rest_rad, out);
    foot(&r, out, 1, pf);
    foot(&r, r.rest_rad, 1, p0);
    assert_true(pf[2] > p0[2] + 0.5 * p.lift_m);
    foot(&r, out, 0, pf);
    foot(&r, r.rest_rad, 0, p0);
    assert_double_equal(pf[2], p0[2], 1e-9);
    /* stand returns to rest; hold keeps */
    nl_quad_primset_apply(&r, &p, NL_QUAD_LEG_STAND, t, out);
    assert_memory_equal(out, r.rest_rad, sizeof out);
    nl_quad_primset_apply(&r, &p, NL_QUAD_LEG_HOLD, t, out);
    assert_memory_equal(out, t, sizeof out);
    /* always within the limits */
    for (l = 0; l < 12; l++)
        assert_true(out[l] >= r.lower_rad[l] && out[l] <= r.upper_rad[l]);
    assert_int_equal(nl_quad_primset_apply(&r, &p, NL_QUAD_LEG_COUNT, t, out), NL_QUAD_EINVAL);
}

/* The gait set: one trot half-cycle per primitive, targets moved every
 * tick; the pair further back swings, so the pairs alternate; a turn
 * shortens one side's stride. */
static void test_gait_set(void **state)
{
    nl_quad_robot r;
    nl_quad_primset p;
    nl_quad_sense_cfg c;
    double t[12], a[12], mid[12], p0[3], pf[3];
    uint32_t l, k;
    (void)state;
    test_load_robot(&r);
    nl_quad_primset_default(&p, NL_QUAD_SET_GAIT);
    assert_int_equal(nl_quad_primset_count(&p), NL_QUAD_GAIT_COUNT);
    assert_int_equal(p.ticks, 8u);
    assert_true(nl_quad_primset_moves(&p));
    nl_quad_primset_default(&p, NL_QUAD_SET_LEG);
    assert_false(nl_quad_primset_moves(&p));
    nl_quad_primset_default(&p, NL_QUAD_SET_GAIT);
    /* its sensing: the heading in the key, feet ahead of or behind rest */
    assert_int_equal(nl_quad_sense_default(&c, NL_QUAD_SET_GAIT), NL_QUAD_OK);
    assert_true(nl_quad_senses_heading(&c));
    assert_int_equal(nl_quad_key_count(&c), 3u * 3u * 16u * 5u);
    assert_double_equal(c.heading_limit_rad, 0.3, 0.0);
    /* from rest: fl + rr swing to the front, fr + rl push to the back */
    assert_int_equal(nl_quad_primset_apply(&r, &p, NL_QUAD_GAIT_TROT, r.rest_rad, a),
                     NL_QUAD_OK);
    for (l = 0; l < 4; l++) {
        int swings = l == 0 || l == 3;
        foot(&r, r.rest_rad, l, p0);
        foot(&r, a, l, pf);
        assert_double_equal(pf[0], p0[0] + (swings ? 0.5 : -0.5) * p.stride_m, 1e-9);
        assert_double_equal(pf[1], p0[1], 1e-9);
        assert_double_equal(pf[2], p0[2], 1e-9);   /* landed: sin(pi) */
    }
    /* mid-way the swing feet are up by lift_m, half-way along */
    assert_int_equal(nl_quad_primset_at(&r, &p, NL_QUAD_GAIT_TROT, r.rest_rad, 4, mid),
                     NL_QUAD_OK);
    foot(&r, r.rest_rad, 0, p0);
    foot(&r, mid, 0, pf);
    assert_double_equal(pf[2], p0[2] + p.lift_m, 1e-9);
    assert_double_equal(pf[0], p0[0] + 0.25 * p.stride_m, 1e-9);
    foot(&r, mid, 1, pf);
    foot(&r, r.rest_rad, 1, p0);
    assert_double_equal(pf[2], p0[2], 1e-9);
    /* the next half-cycle swings the other pair, from back to front */
    nl_quad_primset_apply(&r, &p, NL_QUAD_GAIT_TROT, a, t);
    for (l = 0; l < 4; l++) {
        int swings = l == 1 || l == 2;
        foot(&r, r.rest_rad, l, p0);
        foot(&r, t, l, pf);
        assert_double_equal(pf[0], p0[0] + (swings ? 0.5 : -0.5) * p.stride_m, 1e-9);
    }
    nl_quad_primset_at(&r, &p, NL_QUAD_GAIT_TROT, a, 4, mid);
    foot(&r, mid, 1, pf);
    foot(&r, r.rest_rad, 1, p0);
    assert_double_equal(pf[2], p0[2] + p.lift_m, 1e-9);
    /* a left turn: the left legs (fl, rl) half the stride */
    nl_quad_primset_apply(&r, &p, NL_QUAD_GAIT_LEFT, r.rest_rad, t);
    for (l = 0; l < 4; l++) {
        int swings = l == 0 || l == 3, left = l == 0 || l == 2;
        foot(&r, r.rest_rad, l, p0);
        foot(&r, t, l, pf);
        assert_double_equal(pf[0], p0[0] + (swings ? 0.5 : -0.5) * (left ? 0.5 : 1.0)
                            * p.stride_m, 1e-9);
    }
    nl_quad_primset_apply(&r, &p, NL_QUAD_GAIT_RIGHT, r.rest_rad, t);
    foot(&r, r.rest_rad, 3, p0);
    foot(&r, t, 3, pf);
    assert_double_equal(pf[0], p0[0] + 0.25 * p.stride_m, 1e-9);
    /* every tick within the joint limits; ticks outside 1..ticks refused */
    for (k = 1; k <= p.ticks; k++) {
        nl_quad_primset_at(&r, &p, NL_QUAD_GAIT_TROT, a, k, t);
        for (l = 0; l < 12; l++)
            assert_true(t[l] >= r.lower_rad[l] && t[l] <= r.upper_rad[l]);
    }
    assert_int_equal(nl_quad_primset_at(&r, &p, NL_QUAD_GAIT_TROT, a, 0, t), NL_QUAD_EINVAL);
    assert_int_equal(nl_quad_primset_at(&r, &p, NL_QUAD_GAIT_TROT, a, 9, t), NL_QUAD_EINVAL);
    assert_int_equal(nl_quad_primset_apply(&r, &p, NL_QUAD_GAIT_COUNT, a, t), NL_QUAD_EINVAL);
    /* the leg set is the same at every tick */
    nl_quad_primset_default(&p, NL_QUAD_SET_LEG);
    nl_quad_primset_at(&r, &p, NL_QUAD_LEG_STEP_FL, r.rest_rad, 1, t);
    nl_quad_primset_apply(&r, &p, NL_QUAD_LEG_STEP_FL, r.rest_rad, a);
    assert_memory_equal(t, a, sizeof t);
}

static void test_task_keys(void **state)
{
    nl_quad_sense_cfg c;
    nl_quad_primset p;
    (void)state;
    nl_quad_sense_default(&c, NL_QUAD_SET_LEG);
    nl_quad_primset_default(&p, NL_QUAD_SET_LEG);
    assert_int_equal(p.ticks, 4u);
    assert_int_equal(nl_quad_task_set(&c, &p, "sense", "roll_bins", "5"), NL_QUAD_OK);
    assert_int_equal(c.roll_bins, 5u);
    assert_int_equal(nl_quad_task_set(&c, &p, "primitives", "stride_m", "0.05"), NL_QUAD_OK);
    assert_double_equal(p.stride_m, 0.05, 0.0);
    assert_int_equal(nl_quad_task_set(&c, &p, "sense", "roll_binz", "5"), NL_QUAD_EKEY);
    assert_int_equal(nl_quad_task_set(&c, &p, "senses", "roll_bins", "5"), NL_QUAD_ESECTION);
    assert_int_equal(nl_quad_task_set(&c, &p, "sense", "roll_bins", "-1"), NL_QUAD_EVALUE);
    assert_int_equal(nl_quad_task_set(NULL, &p, "sense", "roll_bins", "5"), NL_QUAD_ESECTION);
    assert_double_equal(nl_quad_ql_reward(0.01, 0), 0.9, 1e-12);
    assert_double_equal(nl_quad_ql_reward(0.0, 1), -200.1, 1e-12);
}

/* The task settings' ranges, one rule for a file and for code
 * (nl_quad_task_check, which fw_task_read applies): each bad field named
 * with what it takes; the state key's bins within 64 bits. */
static void test_task_check(void **state)
{
    nl_quad_sense_cfg c;
    nl_quad_primset p;
    const char *sec, *key, *rule;
    (void)state;
    nl_quad_sense_default(&c, NL_QUAD_SET_LEG);
    nl_quad_primset_default(&p, NL_QUAD_SET_LEG);
    assert_int_equal(nl_quad_task_check(&c, &p, &sec, &key, &rule), NL_QUAD_OK);
    p.set = 7;   /* a file's set = 7 left the sensing unset before */
    assert_int_equal(nl_quad_task_check(&c, &p, &sec, &key, &rule), NL_QUAD_EVALUE);
    assert_string_equal(sec, "primitives");
    assert_string_equal(key, "set");
    assert_non_null(strstr(rule, "0 (paper), 1 (leg) or 2 (gait)"));
    nl_quad_primset_default(&p, NL_QUAD_SET_LEG);
    c.roll_bins = 0;
    assert_int_equal(nl_quad_task_check(&c, &p, &sec, &key, &rule), NL_QUAD_EVALUE);
    assert_string_equal(sec, "sense");
    assert_string_equal(key, "roll_bins");
    nl_quad_sense_default(&c, NL_QUAD_SET_LEG);
    c.fall_ratio = 1.0;  /* the upper bound is open */
    assert_int_equal(nl_quad_task_check(&c, &p, &sec, &key, &rule), NL_QUAD_EVALUE);
    assert_string_equal(key, "fall_ratio");
    c.fall_ratio = NAN;
    assert_int_equal(nl_quad_task_check(&c, &p, &sec, &key, &rule), NL_QUAD_EVALUE);
    nl_quad_sense_default(&c, NL_QUAD_SET_LEG);
    c.roll_bins = c.pitch_bins = c.rate_bins = c.height_bins = 1u << 20;
    assert_int_equal(nl_quad_task_check(&c, &p, &sec, &key, &rule), NL_QUAD_EVALUE);
    assert_string_equal(sec, "sense");
    assert_null(key);
    assert_non_null(strstr(rule, "64 bits"));
    assert_int_equal(nl_quad_task_check(NULL, &p, NULL, NULL, NULL), NL_QUAD_EINVAL);
}

/* Links so long that their squares leave the doubles (1e200 m: found by
 * the robot.ini fuzzer): the inverse kinematics said NL_QUAD_OK with NaN
 * angles; now out of reach, and a NaN point too. */
static void test_ik_extreme_geometry(void **state)
{
    nl_quad_robot r;
    double p[3], q[3] = {0.0, 0.0, 0.0};
    uint32_t l;
    (void)state;
    test_load_robot(&r);
    r.upper_m = r.lower_m = 1e200;
    for (l = 0; l < NL_QUAD_LEGS; l++) {
        int st;
        nl_quad_foot_position(&r, l, r.rest_rad + 3 * l, p);
        st = nl_quad_leg_ik(&r, l, p, q);
        assert_true(st == NL_QUAD_EREACH ||
                    (st == NL_QUAD_OK && isfinite(q[0]) && isfinite(q[1]) &&
                     isfinite(q[2])));
    }
    test_load_robot(&r);
    p[0] = NAN;
    p[1] = p[2] = 0.0;
    assert_int_equal(nl_quad_leg_ik(&r, 0, p, q), NL_QUAD_EREACH);
}

/* A rest pose with the feet level with the body centre (standing height
 * exactly 0: found by the robot.ini fuzzer) made the basic need NaN (0 /
 * 0 in its height term); the check refuses it, and one with the feet
 * above. */
static void test_robot_must_stand(void **state)
{
    nl_quad_robot r;
    const char *s, *k;
    uint32_t j;
    (void)state;
    test_load_robot(&r);
    r.hip_z_m = 1.0;
    r.upper_m = r.lower_m = 0.25;
    r.foot_radius_m = 0.5;
    for (j = 0; j < NL_QUAD_JOINTS; j++)
        r.rest_rad[j] = 0.0 < r.lower_rad[j] ? r.lower_rad[j] : 0.0 > r.upper_rad[j] ? r.upper_rad[j] : 0.0;
    assert_true(nl_quad_stand_height(&r) == 0.0);
    assert_int_equal(nl_quad_robot_check(&r, &s, &k), NL_QUAD_ESTAND);
    assert_string_equal(s, "leg");
    assert_string_equal(k, "hip_z_m");
    assert_non_null(strstr(nl_quad_strerror(NL_QUAD_ESTAND), "fix"));
    r.hip_z_m = 2.0;
    assert_int_equal(nl_quad_robot_check(&r, &s, &k), NL_QUAD_ESTAND);
    test_load_robot(&r);
    assert_true(nl_quad_stand_height(&r) > 0.0);
    assert_int_equal(nl_quad_robot_check(&r, &s, &k), NL_QUAD_OK);
    /* A finite but absurd link (lower_m = 0.071e309, found by the robot
     * fuzzer: the rest pose stands, a primitive's height estimate is
     * infinite) is a leg longer than NL_QUAD_LEG_MAX_M; a 9 m leg is fine. */
    r.lower_m = 0.071e309;
    assert_int_equal(nl_quad_robot_check(&r, &s, &k), NL_QUAD_ESIZE);
    assert_string_equal(k, "lower_m");
    assert_non_null(strstr(nl_quad_strerror(NL_QUAD_ESIZE), "fix"));
    r.lower_m = NL_QUAD_LEG_MAX_M - 1.0 - r.upper_m - r.foot_radius_m -
                fabs(r.hip_z_m) - fabs(r.abd_offset_m);
    assert_int_equal(nl_quad_robot_check(&r, &s, &k), NL_QUAD_OK);
}

/* A value far outside a narrow bin range (roll_max_rad = 1e-300: found by
 * the task fuzzer) went through a double -> long conversion out of range
 * (undefined; UBSan in the asan build): it is the end bin. */
static void test_sense_bins_far_outside(void **state)
{
    nl_quad_robot r;
    nl_quad_sense_cfg c;
    nl_quad_obs o;
    uint64_t key;
    (void)state;
    test_load_robot(&r);
    nl_quad_sense_default(&c, NL_QUAD_SET_PAPER);
    c.roll_max_rad = 1e-300;
    memset(&o, 0, sizeof o);
    memcpy(o.targets, r.rest_rad, sizeof o.targets);
    o.roll = 0.3;
    assert_int_equal(nl_quad_sense(&r, &c, &o, NULL, &key), NL_QUAD_OK);
    assert_int_equal(key % c.roll_bins, c.roll_bins - 1);
    o.roll = -0.3;
    assert_int_equal(nl_quad_sense(&r, &c, &o, NULL, &key), NL_QUAD_OK);
    assert_int_equal(key % c.roll_bins, 0);
}

int test_quad_group(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_robot_ini_loads),
        cmocka_unit_test(test_robot_set_errors),
        cmocka_unit_test(test_robot_check_names_problem),
        cmocka_unit_test(test_fk_ik_round_trip),
        cmocka_unit_test(test_foot_sides_and_height),
        cmocka_unit_test(test_sense_x),
        cmocka_unit_test(test_sense_key),
        cmocka_unit_test(test_sense_heading),
        cmocka_unit_test(test_paper_set),
        cmocka_unit_test(test_leg_set),
        cmocka_unit_test(test_gait_set),
        cmocka_unit_test(test_task_keys),
        cmocka_unit_test(test_task_check),
        cmocka_unit_test(test_ik_extreme_geometry),
        cmocka_unit_test(test_robot_must_stand),
        cmocka_unit_test(test_sense_bins_far_outside),
    };
    return cmocka_run_group_tests_name("shared: nl_quad", tests, NULL, NULL);
}
