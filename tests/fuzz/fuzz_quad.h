/*
 * fuzz_quad.h - the use a loaded robot description and task settings must
 * survive (fuzz_robot.c: a fuzzed robot with the default task;
 * fuzz_task.c: the shipped robot with a fuzzed task): kinematics,
 * primitives and sensing give finite numbers inside their documented
 * ranges.  Include after fuzz.h.
 */
#ifndef FUZZ_QUAD_H
#define FUZZ_QUAD_H

#include "nl_quad.h"
#include "fw_robot.h"

/* The robot.ini the task and servo harnesses check against (they run
 * from the repository root, as make runs them). */
#ifndef FUZZ_ROBOT_INI
#define FUZZ_ROBOT_INI "shared/robot.ini"
#endif

/* Load FUZZ_ROBOT_INI into *r, or exit 2 saying why (a harness started
 * from elsewhere). */
static inline void fuzz_load_shipped_robot(nl_quad_robot *r)
{
    char err[512];
    if (fw_robot_load(r, FUZZ_ROBOT_INI, err, sizeof err) != 0) {
        fprintf(stderr, "%s: %s (run from the repository root)\n", FUZZ_NAME,
                err);
        exit(2);
    }
}

/* Primitives applied in a row from the rest pose. */
#ifndef FUZZ_QUAD_STEPS
#define FUZZ_QUAD_STEPS 4
#endif

/* Every target finite and inside the joint limits. */
static inline void fuzz_check_targets(const nl_quad_robot *r, const double t[12],
                               const char *what)
{
    int j;
    for (j = 0; j < NL_QUAD_JOINTS; j++)
        CHECK(isfinite(t[j]) && t[j] >= r->lower_rad[j] &&
              t[j] <= r->upper_rad[j], "%s: joint %d target %g outside "
              "[%g, %g]", what, j, t[j], r->lower_rad[j], r->upper_rad[j]);
}

/* One observation near the rest pose (attitude, rates, progress, heading
 * drawn from *rs, including far outside the bins' ranges): nl_quad_sense gives
 * x[0] in [0, 1], x[1] in [0, 1.5] and a key below nl_quad_key_count. */
static inline void fuzz_check_sense(const nl_quad_robot *r,
                             const nl_quad_sense_cfg *c, const double t[12],
                             uint64_t *rs)
{
    nl_quad_obs o;
    double x[2];
    uint64_t key, count = nl_quad_key_count(c);
    int st;
    memset(&o, 0, sizeof o);
    o.roll = fuzz_uniform(rs, -4.0, 4.0);
    o.pitch = fuzz_uniform(rs, -4.0, 4.0);
    o.rate[0] = fuzz_uniform(rs, -40.0, 40.0);
    o.rate[1] = fuzz_uniform(rs, -40.0, 40.0);
    o.progress_m = fuzz_uniform(rs, -3.0, 3.0) * c->goal_m;
    o.heading = fuzz_uniform(rs, -4.0, 4.0);
    memcpy(o.targets, t, sizeof o.targets);
    st = nl_quad_sense(r, c, &o, x, &key);
    CHECK(st == NL_QUAD_OK, "nl_quad_sense: %d", st);
    CHECK(x[0] >= 0.0 && x[0] <= 1.0, "x_basic %g", x[0]);
    CHECK(x[1] >= 0.0 && x[1] <= 1.5, "x_growth %g", x[1]);
    CHECK(count > 0 && key < count, "key %llu of %llu",
          (unsigned long long)key, (unsigned long long)count);
}

/* Kinematics of robot r (one that nl_quad_robot_check passed), then the
 * primitive set p and the sensing c on it. */
static inline void fuzz_exercise_robot(const nl_quad_robot *r,
                                const nl_quad_sense_cfg *c,
                                const nl_quad_primset *p, uint64_t *rs)
{
    double t[12], h;
    uint32_t count = nl_quad_primset_count(p), l, i;
    CHECK(count > 0, "primitive set %u: no primitives", (unsigned)p->set);
    for (l = 0; l < NL_QUAD_LEGS; l++) {
        double pos[3], q[3], back[3];
        int st;
        CHECK(nl_quad_foot_position(r, l, r->rest_rad + 3 * l, pos) ==
              NL_QUAD_OK, "foot_position");
        CHECK(isfinite(pos[0]) && isfinite(pos[1]) && isfinite(pos[2]),
              "leg %u rest foot (%g, %g, %g)", l, pos[0], pos[1], pos[2]);
        st = nl_quad_leg_ik(r, l, pos, q);
        CHECK(st == NL_QUAD_OK || st == NL_QUAD_EREACH, "ik: %d", st);
        if (st == NL_QUAD_OK) {
            CHECK(isfinite(q[0]) && isfinite(q[1]) && isfinite(q[2]),
                  "leg %u: ik of its rest foot gives (%g, %g, %g)", l, q[0],
                  q[1], q[2]);
            CHECK(q[2] <= 0.0, "leg %u: knee %g bent forward", l, q[2]);
            nl_quad_foot_position(r, l, q, back);
            CHECK(isfinite(back[0]) && isfinite(back[1]) && isfinite(back[2]),
                  "leg %u: fk(ik) not finite", l);
        }
    }
    h = nl_quad_stand_height(r);
    CHECK(isfinite(h), "standing height %g", h);
    memcpy(t, r->rest_rad, sizeof t);
    fuzz_check_targets(r, t, "rest");
    fuzz_check_sense(r, c, t, rs);
    for (i = 0; i < FUZZ_QUAD_STEPS; i++) {
        uint32_t prim = (uint32_t)(fuzz_next(rs) % count);
        int st = nl_quad_primset_apply(r, p, prim, t, t);
        CHECK(st == NL_QUAD_OK, "primitive %u: %d", prim, st);
        fuzz_check_targets(r, t, "after a primitive");
        h = nl_quad_height_estimate(r, t);
        CHECK(isfinite(h), "height estimate %g", h);
        fuzz_check_sense(r, c, t, rs);
    }
}

#endif /* FUZZ_QUAD_H */
