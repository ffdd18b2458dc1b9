/*
 * test_config.c - the runtime config, servo calibration, IMU settings and
 * robot description loaders: the shipped examples load, bad values are
 * refused naming the key and the fix.  (The limits on the servo pulses are
 * shared/nl_servo.c's, tested in tests/shared/test_servo.c.)
 */
#include "fw_test.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fw_config.h"
#include "fw_robot.h"

static void test_examples_load(void **state)
{
    fw_config c;
    nl_servo_cal cal;
    nl_imu_cfg m;
    nl_quad_robot r;
    char err[1024] = "";
    int j;
    (void)state;
    fw_config_default(&c);
    assert_int_equal(fw_config_load(&c, "firmware/config/needsbot.ini", err,
                                    sizeof err), 0);
    assert_string_equal(c.i2c, "/dev/i2c-1");
    assert_int_equal(c.pca9685_address, 0x40);
    assert_true(fabs(c.rate_hz - 50.0) < 1e-12);
    assert_string_equal(c.policy, "/var/lib/needsbot/policy.nlp");
    assert_int_equal(c.max_episodes, 0);
    assert_int_equal(fw_servo_load(&cal, "shared/servo_calibration.ini",
                                   err, sizeof err), 0);
    for (j = 0; j < FW_JOINTS; j++)
        assert_int_equal(cal.joint[j].channel, j);
    assert_int_equal(fw_imu_load(&m, "shared/imu.ini", err, sizeof err), 0);
    assert_int_equal(m.address, 0x68);
    assert_int_equal(m.gyro_range_dps, 500);
    if (fw_robot_load(&r, "shared/robot.ini", err, sizeof err) != 0)
        fail_msg("robot.ini: %s", err);
    assert_int_equal(r.channel[11], 11);
}

/* Load `text` as a runtime config; expect -EINVAL and every needle in the
 * message. */
static void expect_config_error(const char *text, const char *n1,
                                const char *n2)
{
    const char *path = fw_test_path("bad.ini");
    fw_config c;
    char err[1024] = "";
    fw_test_write(path, text);
    fw_config_default(&c);
    assert_int_equal(fw_config_load(&c, path, err, sizeof err), -EINVAL);
    if (!strstr(err, n1) || (n2 && !strstr(err, n2)))
        fail_msg("message \"%s\" lacks \"%s\" / \"%s\"", err, n1, n2 ? n2 : "");
    assert_non_null(strstr(err, "fix"));
}

static void test_bad_runtime_config(void **state)
{
    (void)state;
    expect_config_error("[loop]\nrate_hz = fast\n", "rate_hz", "not a number");
    expect_config_error("[loop]\nrate_hz = 5000\n", "rate_hz", "out of range");
    expect_config_error("[safety]\ntilt_limit_deg = 95\n", "tilt_limit_deg", "89");
    expect_config_error("[safety]\nafter_stop = maybe\n", "after_stop", "wait_level");
    expect_config_error("[bus]\ni2c = i2c-1\n", "[bus] i2c", "/dev/i2c-1");
    expect_config_error("[bus]\npca9685_address = 0x20\n", "pca9685_address", NULL);
    expect_config_error("[loop]\nratehz = 50\n", "ratehz", "unknown key");
    expect_config_error("[learn]\nexploration_cap = 1.5\n", "exploration_cap", NULL);
    expect_config_error("[learn]\ngrowth_source = gps\n", "growth_source", "estimate");
    expect_config_error("[loop]\noverrun_limit = -3\n", "overrun_limit", NULL);
    expect_config_error("[learn]\nexploration_floor = 2\n", "exploration_floor",
                        "out of range");
    expect_config_error("[loop]\nmax_episodes = -1\n", "max_episodes",
                        "whole number");
    expect_config_error("[loop]\nmax_episodes = 1000001\n", "max_episodes",
                        "between 0 and 1000000");
    /* the line number is named */
    expect_config_error("[loop]\nrate_hz = 50\n\nbias_s = x\n", ":4:", "bias_s");
}

static void test_config_cross_check(void **state)
{
    fw_config c;
    char err[512] = "";
    (void)state;
    fw_config_default(&c);
    c.learn = 1;
    c.growth_source = FW_GROWTH_RANGE;
    assert_int_equal(fw_config_check(&c, err, sizeof err), -EINVAL);
    assert_non_null(strstr(err, "range_sensor"));
    c.range_sensor = 1;
    assert_int_equal(fw_config_check(&c, err, sizeof err), 0);
    /* an exploration floor above the cap */
    c.exploration_floor = 0.3;
    assert_int_equal(fw_config_check(&c, err, sizeof err), -EINVAL);
    assert_non_null(strstr(err, "exploration_floor = 0.3 is above exploration_cap = 0.1"));
    assert_non_null(strstr(err, "fix"));
    c.exploration_cap = 0.3;
    assert_int_equal(fw_config_check(&c, err, sizeof err), 0);
}

/* A complete calibration, every joint calibrated, of every joint but
 * skip_joint (-1: none), with fl_hip's key set to value (a key of no
 * joint: added to it). */
static const char *servo_text(int skip_joint, const char *key,
                              const char *value)
{
    static const char *const keys[7] = {"channel", "center_us", "direction",
                                        "us_per_rad", "min_us", "max_us",
                                        "calibrated"};
    static char text[8192];
    size_t n = 0;
    int j, k, set;
    for (j = 0; j < FW_JOINTS; j++) {
        const char *vals[7] = {NULL, "1500", "1", "636.6", "600", "2400",
                               "1"};
        char ch[12];
        if (j == skip_joint)
            continue;
        snprintf(ch, sizeof ch, "%d", j);
        vals[0] = ch;
        n += (size_t)snprintf(text + n, sizeof text - n, "[servo.%s]\n",
                              fw_joint_names[j]);
        for (k = 0, set = 0; k < 7; k++) {
            int here = j == 1 && key && !strcmp(key, keys[k]);
            set |= here;
            n += (size_t)snprintf(text + n, sizeof text - n, "%s = %s\n",
                                  keys[k], here ? value : vals[k]);
        }
        if (j == 1 && key && !set)
            n += (size_t)snprintf(text + n, sizeof text - n, "%s = %s\n",
                                  key, value);
        n += (size_t)snprintf(text + n, sizeof text - n, "\n");
    }
    return text;
}

static void expect_servo_error(const char *text, const char *n1, const char *n2)
{
    const char *path = fw_test_path("bad_servo.ini");
    nl_servo_cal cal;
    char err[1024] = "";
    fw_test_write(path, text);
    assert_int_equal(fw_servo_load(&cal, path, err, sizeof err), -EINVAL);
    if (!strstr(err, n1) || (n2 && !strstr(err, n2)))
        fail_msg("message \"%s\" lacks \"%s\" / \"%s\"", err, n1, n2 ? n2 : "");
}

static void test_bad_calibration(void **state)
{
    const char *path = fw_test_path("good_servo.ini");
    nl_servo_cal cal;
    char err[512];
    (void)state;
    fw_test_write(path, servo_text(-1, NULL, NULL));
    assert_int_equal(fw_servo_load(&cal, path, err, sizeof err), 0);
    expect_servo_error(servo_text(4, NULL, NULL), "fr_hip", "missing");
    expect_servo_error(servo_text(-1, "channel", "0"), "fl_hip", "channel used twice");
    expect_servo_error(servo_text(-1, "min_us", "2500"), "fl_hip", "min_us");
    expect_servo_error(servo_text(-1, "direction", "2"), "direction", "1 or -1");
    expect_servo_error(servo_text(-1, "center_us", "2450"), "fl_hip", "center_us");
    expect_servo_error(servo_text(-1, "speed", "3"), "speed", "unknown key");
    expect_servo_error("[servo.fl_elbow]\nchannel = 1\n", "fl_elbow", "unknown joint");
    expect_servo_error(servo_text(-1, "calibrated", "yes"), "calibrated = yes", "0 or 1");
    /* a file without the key (as the bring-up tool wrote before it) */
    {
        static char old[8192];
        const char *in = servo_text(-1, NULL, NULL);
        size_t n = 0;
        while (*in) {
            if (!strncmp(in, "calibrated = 1\n", 15))
                in += 15;
            else
                old[n++] = *in++;
        }
        old[n] = 0;
        expect_servo_error(old, "[servo.fl_abd] calibrated", "key missing; fix");
    }
}

/* Joints nobody calibrated (calibrated = 0) load, and are named with the
 * fix: the first one's section and key, the others, the tool's --joint. */
static void test_uncalibrated_joints_named(void **state)
{
    const char *path = fw_test_path("uncal_servo.ini");
    nl_servo_cal cal;
    char err[512], msg[1024];
    (void)state;
    fw_test_write(path, servo_text(-1, NULL, NULL));
    assert_int_equal(fw_servo_load(&cal, path, err, sizeof err), 0);
    assert_int_equal(fw_servo_uncalibrated(&cal, path, msg, sizeof msg), 0);
    assert_string_equal(msg, "");
    fw_test_write(path, servo_text(-1, "calibrated", "0"));
    assert_int_equal(fw_servo_load(&cal, path, err, sizeof err), 0);
    assert_int_equal(fw_servo_uncalibrated(&cal, path, msg, sizeof msg), 1);
    if (!strstr(msg, path) || !strstr(msg, "[servo.fl_hip] calibrated = 0: joint never calibrated") ||
        !strstr(msg, "fix: robot on a stand, needsbot servo-cal") ||
        !strstr(msg, "needsbot servo-cal --joint fl_hip") || strstr(msg, "also"))
        fail_msg("message \"%s\" does not name [servo.fl_hip] alone and the fix", msg);
    /* the example: nominal values, all twelve */
    assert_int_equal(fw_servo_load(&cal, "shared/servo_calibration.ini", err, sizeof err), 0);
    assert_int_equal(fw_servo_uncalibrated(&cal, "shared/servo_calibration.ini", msg,
                                           sizeof msg), FW_JOINTS);
    if (!strstr(msg, "[servo.fl_abd] calibrated = 0 (also fl_hip, fl_knee,") ||
        !strstr(msg, "rr_knee): joint never calibrated") ||
        !strstr(msg, "--joint fl_abd"))
        fail_msg("message \"%s\" does not list the joints", msg);
}

/* The sample calibration the Python writer made (tests/vectors/
 * servo_calibration.ini, needsbot.core.servo through
 * needsbot.tools.gen_vectors): the firmware reads back exactly its values
 * (the formula of gen_vectors.sample_servo_cal). */
static void test_python_written_servo_calibration(void **state)
{
    const char *path = "tests/vectors/servo_calibration.ini";
    nl_servo_cal cal;
    char err[512], msg[1024];
    int j;
    (void)state;
    if (fw_servo_load(&cal, path, err, sizeof err) != 0)
        fail_msg("%s", err);
    for (j = 0; j < FW_JOINTS; j++) {
        const nl_servo_joint *s = &cal.joint[j];
        int d = j % 3 == 1 ? -1 : 1, knee = j % 3 == 2;
        assert_int_equal(s->channel, j);
        if (j == 11) {              /* never calibrated: nominal, -2.0..0 rad */
            assert_true(s->center_us == 1500.0 && s->direction == 1 &&
                        s->us_per_rad == 636.6 && s->min_us == 400.0 &&
                        s->max_us == 1500.0 && s->calibrated == 0);
            continue;
        }
        assert_int_equal(s->direction, d);
        assert_int_equal(s->calibrated, 1);
        if (knee) {
            assert_true(s->center_us == 1480.25 + j && s->us_per_rad == 612.25);
            assert_true(s->min_us == (d > 0 ? 560.0 : 1480.25 + j));
            assert_true(s->max_us == (d > 0 ? 1480.25 + j : 2440.0));
        } else {
            assert_true(s->center_us == 1500.0 - 10 * j &&
                        s->us_per_rad == 636.6 + j / 8.0);
            assert_true(s->min_us == 700.0 + j && s->max_us == 2300.0 - j);
        }
    }
    assert_int_equal(fw_servo_uncalibrated(&cal, path, msg, sizeof msg), 1);
    assert_non_null(strstr(msg, "[servo.rr_knee] calibrated = 0"));
}

/* Load `text` as IMU settings; expect -EINVAL and `needle` in the message. */
static void expect_imu_error(const char *text, const char *needle)
{
    const char *path = fw_test_path("bad_imu.ini");
    nl_imu_cfg m;
    char err[512] = "";
    fw_test_write(path, text);
    assert_int_equal(fw_imu_load(&m, path, err, sizeof err), -EINVAL);
    if (!strstr(err, needle))
        fail_msg("message \"%s\" lacks \"%s\"", err, needle);
}

static void test_bad_imu_settings(void **state)
{
    const char *path = fw_test_path("bad_imu.ini");
    nl_imu_cfg m;
    char err[512];
    (void)state;
    expect_imu_error("[imu]\ngyro_range_dps = 300\n",
                     ":2: [imu] gyro_range_dps = 300: bad value; fix: 250, 500, 1000 or 2000");
    expect_imu_error("[imu]\ntype = bmi160\n", "fix: auto, mpu6050");
    expect_imu_error("[calibration]\ngyro_bias_w = 0.1\n",
                     "unknown key; fix: the keys of [calibration]");
    expect_imu_error("[imu]\n[servo]\ntype = auto\n", "[servo] type = auto: unknown section");
    expect_imu_error("[calibration]\naccel_scale_x = 2\n", "0.5..1.5");
    fw_test_write(path, "[imu]\ndlpf_hz = 44\n[calibration]\ngyro_bias_z = 0.01\n"
                        "accel_scale_y = 1.01\ncalibrated = 1\n");
    assert_int_equal(fw_imu_load(&m, path, err, sizeof err), 0);
    assert_true(fabs(m.gyro_bias[2] - 0.01) < 1e-15);
    assert_true(fabs(m.accel_scale[1] - 1.01) < 1e-15);
    assert_int_equal(m.calibrated, 1);
}

/* The sample imu.ini the Python writer made (tests/vectors/imu.ini, from
 * needsbot.tools.gen_vectors): the firmware reads back exactly its values. */
static void test_python_written_imu_settings(void **state)
{
    nl_imu_cfg m;
    char err[512] = "";
    (void)state;
    if (fw_imu_load(&m, "tests/vectors/imu.ini", err, sizeof err) != 0)
        fail_msg("%s", err);
    assert_int_equal(m.type, NL_IMU_TYPE_MPU6500);
    assert_int_equal(m.bus, 1);
    assert_int_equal(m.address, 0x69);
    assert_int_equal(m.sample_rate_hz, 200);
    assert_int_equal(m.gyro_range_dps, 1000);
    assert_int_equal(m.accel_range_g, 8);
    assert_int_equal(m.dlpf_hz, 94);
    assert_true(m.gyro_bias[0] == 0.0125 && m.gyro_bias[1] == -0.003 &&
                m.gyro_bias[2] == 1e-05);
    assert_true(m.accel_offset[0] == 0.25 && m.accel_offset[1] == -0.125 &&
                m.accel_offset[2] == -0.3);
    assert_true(m.accel_scale[0] == 1.0125 && m.accel_scale[1] == 0.99 &&
                m.accel_scale[2] == 1.0);
    assert_int_equal(m.calibrated, 1);
}

static void test_bad_robot(void **state)
{
    /* robot.ini with one joint key removed, and with an unknown key */
    const char *path = fw_test_path("bad_robot.ini");
    char line[512], err[1024] = "";
    FILE *in = fopen("shared/robot.ini", "r"), *out;
    nl_quad_robot r;
    int in_knee = 0;
    (void)state;
    assert_non_null(in);
    out = fopen(path, "w");
    assert_non_null(out);
    while (fgets(line, sizeof line, in)) {
        if (line[0] == '[')
            in_knee = strstr(line, "[joint.rr_knee]") != NULL;
        if (in_knee && !strncmp(line, "upper_rad", 9))
            continue;
        fputs(line, out);
    }
    fclose(in);
    fclose(out);
    assert_int_equal(fw_robot_load(&r, path, err, sizeof err), -EINVAL);
    if (!strstr(err, "rr_knee") || !strstr(err, "upper_rad"))
        fail_msg("message \"%s\" does not name [joint.rr_knee] upper_rad", err);
    fw_test_write(path, "[body]\nlength_mm = 200\n");
    assert_int_equal(fw_robot_load(&r, path, err, sizeof err), -EINVAL);
    assert_non_null(strstr(err, "length_mm"));
}

/* ---- one INI rule for every file: no section or key given twice ------- */

static int load_runtime(const char *path, char *err, size_t n)
{
    fw_config c;
    fw_config_default(&c);
    return fw_config_load(&c, path, err, n);
}

static int load_robot(const char *path, char *err, size_t n)
{
    static nl_quad_robot r;
    return fw_robot_load(&r, path, err, n);
}

static int load_servo(const char *path, char *err, size_t n)
{
    nl_servo_cal cal;
    return fw_servo_load(&cal, path, err, n);
}

static int load_imu(const char *path, char *err, size_t n)
{
    nl_imu_cfg m;
    return fw_imu_load(&m, path, err, n);
}

static int load_task(const char *path, char *err, size_t n)
{
    nl_quad_sense_cfg sense;
    nl_quad_primset prims;
    return fw_task_load(&sense, &prims, path, err, n);
}

/* Every kind of INI file the firmware reads: a shipped one, a key of one
 * of its sections and another value for it. */
static const struct ini_kind {
    const char *kind, *file, *section, *key, *value;
    int (*load)(const char *path, char *err, size_t n);
} ini_kinds[] = {
    {"needsbot.ini", "firmware/config/needsbot.ini", "loop", "rate_hz", "5",
     load_runtime},
    {"robot.ini", "shared/robot.ini", "body", "mass_kg", "0.6", load_robot},
    {"servo_calibration.ini", "shared/servo_calibration.ini", "servo.fl_hip",
     "min_us", "700", load_servo},
    {"imu.ini", "shared/imu.ini", "imu", "gyro_range_dps", "2000", load_imu},
    {"task .ini", "tests/firmware/fixtures/nl-seed1/policy.ini", "sense",
     "goal_m", "2.0", load_task},
};

/* k's file with "key = value" right after its [section] line (twice = 0:
 * the key given twice), or [section] with that key again at the end
 * (twice = 1: the section given twice), at path; returns the line the
 * loader must name: the second key, or the second [section]; *first: the
 * line of the first one. */
static int write_twice(const struct ini_kind *k, int section_twice,
                       const char *path, int *first)
{
    char line[1024], header[96], key[96];
    FILE *in = fopen(k->file, "r"), *out = fopen(path, "w");
    int n = 0, in_section = 0, want = 0;
    assert_non_null(in);
    assert_non_null(out);
    snprintf(header, sizeof header, "[%s]", k->section);
    snprintf(key, sizeof key, "%s =", k->key);
    *first = 0;
    while (fgets(line, sizeof line, in)) {
        fputs(line, out);
        n++;
        if (line[0] == '[')
            in_section = !strncmp(line, header, strlen(header));
        if (in_section && line[0] == '[') {
            if (section_twice)
                *first = n;
            else {
                fprintf(out, "%s = %s\n", k->key, k->value);
                *first = ++n;
            }
        } else if (in_section && !section_twice && !want &&
                   !strncmp(line, key, strlen(key))) {
            want = n;                /* the shipped key, now the second */
        }
    }
    if (section_twice) {
        fprintf(out, "\n%s\n%s = %s\n", header, k->key, k->value);
        want = n + 2;
    }
    fclose(in);
    fclose(out);
    assert_true(*first > 0 && want > *first);
    return want;
}

/* Lines inih cannot take whole (found by the INI fuzzers): a line over
 * 199 characters came back in pieces, its tail read as a line of its own
 * (here a comment's tail became "[loop] rate_hz = 5"), and a NUL byte
 * cut a line short unseen.  Both are refused for every kind of file (one
 * reader), naming the line; a line of exactly 199 characters is fine. */
static void test_ini_long_line_and_nul_refused(void **state)
{
    const char *path = fw_test_path("long.ini");
    char text[1024], err[1024];
    static const char nul[] = "[loop]\nrate_hz = 50\0 60\n";
    fw_config c;
    FILE *f;
    size_t i;
    int n;
    (void)state;
    n = snprintf(text, sizeof text, "[loop]\n; %0*d", 197 - 2, 0);
    snprintf(text + n, sizeof text - (size_t)n, "rate_hz = 5\n");
    for (i = 0; i < sizeof ini_kinds / sizeof ini_kinds[0]; i++) {
        fw_test_write(path, text);
        err[0] = 0;
        assert_int_equal(ini_kinds[i].load(path, err, sizeof err), -EINVAL);
        if (!strstr(err, ":2: a line longer than 199 characters") ||
            !strstr(err, "fix: shorten it"))
            fail_msg("%s: \"%s\"", ini_kinds[i].kind, err);
    }
    printf("long line: %s\n", err);
    /* 199 characters and the newline: read whole */
    n = snprintf(text, sizeof text, "[loop]\nrate_hz = 5 ; %0*d\n", 199 - 14, 0);
    assert_int_equal(n, 7 + 199 + 1);
    snprintf(text + n, sizeof text - (size_t)n, "bias_s = 1\n");
    fw_test_write(path, text);
    fw_config_default(&c);
    assert_int_equal(fw_config_load(&c, path, err, sizeof err), 0);
    assert_true(c.rate_hz == 5.0 && c.bias_s == 1.0);
    /* a NUL byte (memory through fw_config_read, as the fuzzer reads) */
    f = fmemopen((void *)nul, sizeof nul - 1, "r");
    assert_non_null(f);
    fw_config_default(&c);
    assert_int_equal(fw_config_read(&c, f, "nul.ini", err, sizeof err), -EINVAL);
    fclose(f);
    printf("NUL: %s\n", err);
    assert_non_null(strstr(err, "nul.ini:2: a NUL byte; fix:"));
}

/* Task settings the firmware took before (found by the task fuzzer):
 * set = 7 left the sensing uninitialised, out-of-range values loaded and
 * only failed later without a line.  Now each names the file, key and
 * fix. */
static void test_bad_task_settings(void **state)
{
    const char *path = fw_test_path("task.ini");
    char err[1024];
    (void)state;
    fw_test_write(path, "[primitives]\nset = 7\n");
    assert_int_equal(load_task(path, err, sizeof err), -EINVAL);
    assert_non_null(strstr(err, ":2: [primitives] set = 7: no such primitive "
                           "set; fix: 0 (paper) or 1 (leg)"));
    fw_test_write(path, "[primitives]\nset = 0\n[sense]\nroll_bins = 0\n");
    assert_int_equal(load_task(path, err, sizeof err), -EINVAL);
    assert_non_null(strstr(err, "[sense] roll_bins: out of range; fix: a "
                           "whole number of bins"));
    fw_test_write(path, "[primitives]\nticks = 0\n");
    assert_int_equal(load_task(path, err, sizeof err), -EINVAL);
    assert_non_null(strstr(err, "[primitives] ticks: out of range; fix:"));
    fw_test_write(path, "[sense]\nroll_bins = 1048576\npitch_bins = 1048576\n"
                        "rate_bins = 1048576\nheight_bins = 1048576\n");
    assert_int_equal(load_task(path, err, sizeof err), -EINVAL);
    printf("too many bins: %s\n", err);
    assert_non_null(strstr(err, "[sense]: out of range; fix: fewer bins"));
    fw_test_write(path, "[primitives]\nset = 0\n[trainer]\nalgo = nl\n");
    assert_int_equal(load_task(path, err, sizeof err), 0);
}

static void test_ini_section_or_key_twice_refused(void **state)
{
    const char *path = fw_test_path("twice.ini");
    char err[1024], needle[256];
    size_t i;
    int twice, line, first;
    (void)state;
    for (i = 0; i < sizeof ini_kinds / sizeof ini_kinds[0]; i++) {
        const struct ini_kind *k = &ini_kinds[i];
        err[0] = 0;
        if (k->load(k->file, err, sizeof err) != 0)
            fail_msg("%s: the shipped %s does not load: %s", k->kind, k->file, err);
        for (twice = 0; twice < 2; twice++) {
            line = write_twice(k, twice, path, &first);
            err[0] = 0;
            assert_int_equal(k->load(path, err, sizeof err), -EINVAL);
            printf("%s, %s twice: %s\n", k->kind, twice ? "section" : "key", err);
            if (twice)
                snprintf(needle, sizeof needle, "%s:%d: [%s] given twice "
                         "(first at line %d)", path, line, k->section, first);
            else
                snprintf(needle, sizeof needle, "%s:%d: [%s] %s given twice "
                         "(first at line %d)", path, line, k->section, k->key,
                         first);
            if (!strstr(err, needle) || !strstr(err, "fix: remove one of them"))
                fail_msg("%s: \"%s\" lacks \"%s\" or the fix", k->kind, err,
                         needle);
        }
    }
    /* a section given twice in a row: inih hands its keys over as one
     * section, the reader sees the second header (as needsbot.core.ini) */
    fw_test_write(path, "[loop]\nrate_hz = 50\n[loop]\nbias_s = 1\n");
    assert_int_equal(load_runtime(path, err, sizeof err), -EINVAL);
    printf("section twice in a row: %s\n", err);
    assert_non_null(strstr(err, ":3: [loop] given twice (first at line 1)"));
    /* a continuation line is no second key, and is refused as what it is */
    fw_test_write(path, "[loop]\nrate_hz = 50\n  60\n");
    assert_int_equal(load_runtime(path, err, sizeof err), -EINVAL);
    assert_non_null(strstr(err, ":3: [loop] rate_hz: a continuation line"));
    assert_non_null(strstr(err, "fix:"));
    /* sections are told apart: the same key in two sections is fine */
    fw_test_write(path, "[servo.fl_hip]\nchannel = 1\n[servo.fl_knee]\n"
                        "channel = 2\n");
    assert_int_equal(load_servo(path, err, sizeof err), -EINVAL); /* incomplete */
    printf("two sections, one key each: %s\n", err);
    assert_null(strstr(err, "given twice"));
}

int fw_test_config(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_examples_load),
        cmocka_unit_test(test_bad_runtime_config),
        cmocka_unit_test(test_config_cross_check),
        cmocka_unit_test(test_bad_calibration),
        cmocka_unit_test(test_uncalibrated_joints_named),
        cmocka_unit_test(test_python_written_servo_calibration),
        cmocka_unit_test(test_bad_imu_settings),
        cmocka_unit_test(test_python_written_imu_settings),
        cmocka_unit_test(test_bad_robot),
        cmocka_unit_test(test_ini_section_or_key_twice_refused),
        cmocka_unit_test(test_ini_long_line_and_nul_refused),
        cmocka_unit_test(test_bad_task_settings),
    };
    return cmocka_run_group_tests_name("firmware config", tests, NULL, NULL);
}
