/*
 * fuzz_task.c - libFuzzer target for the policy's task settings loader
 * (policy.ini beside a policy: firmware/fw_robot.c fw_task_read, the
 * [primitives] and [sense] keys of shared/nl_quad.c's table).
 *
 * Any text must give 0 or a documented status naming the file.  The
 * loader is run twice, over output structs filled with two different
 * byte patterns: a result that depends on what was there before (a field
 * the loader forgot to set) differs between the runs.  Settings it
 * accepts must pass nl_quad_task_check, give a primitive set and a state
 * key count > 0, and work on the shipped robot (shared/robot.ini, read
 * once at start-up): primitives and sensing finite and in range
 * (fuzz_quad.h).
 */
#define _POSIX_C_SOURCE 200809L
#define FUZZ_NAME "fuzz_task"
#include "fuzz.h"
#include "fuzz_quad.h"

#include "fw_robot.h"

/* The shipped robot, relative to the repository root (where make runs the
 * harness). */
static nl_quad_robot robot;

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    fuzz_load_shipped_robot(&robot);
    return 0;
}

/* fw_task_read of the input over structs filled with byte `fill`. */
static int load(const uint8_t *data, size_t size, int fill,
                nl_quad_sense_cfg *c, nl_quad_primset *p, char *err,
                size_t cap)
{
    FILE *f = fuzz_stream(data, size);
    int rc;
    memset(c, fill, sizeof *c);
    memset(p, fill, sizeof *p);
    memset(err, 0, cap);
    rc = fw_task_read(c, p, f, FUZZ_FILE, err, cap);
    fclose(f);
    return rc;
}

/* Field by field (the structs have padding): the two runs agree. */
static void check_same(const nl_quad_sense_cfg *a, const nl_quad_sense_cfg *b,
                       const nl_quad_primset *p, const nl_quad_primset *q)
{
#define SAME(x, y, f) CHECK(!memcmp(&(x)->f, &(y)->f, sizeof (x)->f), \
                            "%s depends on the struct's old contents", #f)
    SAME(a, b, goal_m); SAME(a, b, tilt_limit_rad); SAME(a, b, fall_ratio);
    SAME(a, b, roll_bins); SAME(a, b, roll_max_rad); SAME(a, b, pitch_bins);
    SAME(a, b, pitch_max_rad); SAME(a, b, rate_bins);
    SAME(a, b, rate_max_rad_s); SAME(a, b, height_bins);
    SAME(a, b, foot_x_bins); SAME(a, b, foot_x_max_m); SAME(a, b, foot_lift);
    SAME(a, b, lift_threshold_m); SAME(a, b, progress_bins);
    SAME(a, b, heading_bins); SAME(a, b, heading_max_rad);
    SAME(a, b, heading_limit_rad);
    SAME(p, q, set); SAME(p, q, ticks); SAME(p, q, step_rad);
    SAME(p, q, stride_m); SAME(p, q, lift_m); SAME(p, q, push_m);
#undef SAME
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    nl_quad_sense_cfg c, c2;
    nl_quad_primset p, p2;
    const char *sec, *key, *rule;
    char err[512], err2[512];
    uint64_t rs = fuzz_seed(data, size);
    int rc, rc2, st;
    rc = load(data, size, 0xA5, &c, &p, err, sizeof err);
    fuzz_check_status(rc, err, sizeof err);
    rc2 = load(data, size, 0x5A, &c2, &p2, err2, sizeof err2);
    CHECK(rc == rc2 && !strcmp(err, err2), "second run: %d \"%s\", first: "
          "%d \"%s\"", rc2, err2, rc, err);
    if (rc != 0)
        return 0;
    check_same(&c, &c2, &p, &p2);
    st = nl_quad_task_check(&c, &p, &sec, &key, &rule);
    CHECK(st == NL_QUAD_OK, "accepted settings its check refuses: [%s] %s",
          sec, key ? key : "");
    CHECK(nl_quad_primset_count(&p) > 0, "no primitives");
    CHECK(nl_quad_key_count(&c) > 0, "no state keys");
    fuzz_exercise_robot(&robot, &c, &p, &rs);
    return 0;
}
