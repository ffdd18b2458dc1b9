/*
 * test_imu.c - cmocka tests of shared/nl_imu.c: the MPU family's numbers
 * (WHO_AM_I, ranges and sensitivities, DLPF, divider, temperature), the
 * imu.ini key table, counts to SI and back, the start-up gyro bias and its
 * stillness limits, and the Mahony attitude filter.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "nl_imu.h"
#include "test_core.h"

#define PI 3.14159265358979323846

static void near(double a, double b, double eps, const char *what, int line)
{
    if (!(fabs(a - b) <= eps))
        fail_msg("line %d: %s = %.17g, expected %.17g (+- %g)", line, what, a, b, eps);
}
#define assert_near(a, b, eps) near((a), (b), (eps), #a, __LINE__)

static void test_counts_to_si(void **state)
{
    /* +-4 g: 8192 LSB per g; +-500 dps: 65.5 LSB per deg/s */
    const int16_t counts[6] = {8192, -4096, 16384, 655, -131, 0};
    double a[3], g[3];
    (void)state;
    nl_imu_from_counts(counts, 8192.0, 65.5, a, g);
    assert_near(a[0], NL_IMU_G, 1e-12);
    assert_near(a[1], -0.5 * NL_IMU_G, 1e-12);
    assert_near(a[2], 2.0 * NL_IMU_G, 1e-12);
    assert_near(g[0], 10.0 * PI / 180.0, 1e-12);
    assert_near(g[1], -2.0 * PI / 180.0, 1e-12);
    assert_near(g[2], 0.0, 0.0);
}

static void test_the_family(void **state)
{
    (void)state;
    /* MPU-6000/6050 register map 4.4, 4.5: the sensitivities per range */
    assert_near(nl_imu_accel_lsb_per_g(2), 16384.0, 0.0);
    assert_near(nl_imu_accel_lsb_per_g(4), 8192.0, 0.0);
    assert_near(nl_imu_accel_lsb_per_g(8), 4096.0, 0.0);
    assert_near(nl_imu_accel_lsb_per_g(16), 2048.0, 0.0);
    assert_near(nl_imu_accel_lsb_per_g(3), 0.0, 0.0);       /* no such range */
    assert_near(nl_imu_gyro_lsb_per_dps(250), 131.0, 0.0);
    assert_near(nl_imu_gyro_lsb_per_dps(500), 65.5, 0.0);
    assert_near(nl_imu_gyro_lsb_per_dps(1000), 32.8, 0.0);
    assert_near(nl_imu_gyro_lsb_per_dps(2000), 16.4, 0.0);
    assert_near(nl_imu_gyro_lsb_per_dps(300), 0.0, 0.0);
    assert_int_equal(nl_imu_accel_range_g(2), 8);           /* AFS_SEL 2 */
    assert_int_equal(nl_imu_gyro_range_dps(3), 2000);       /* FS_SEL 3 */
    assert_int_equal(nl_imu_gyro_range_dps(4), 0);
    /* 4.3: DLPF_CFG by band */
    assert_int_equal(nl_imu_dlpf_cfg_for_hz(44), 3);
    assert_int_equal(nl_imu_dlpf_cfg_for_hz(260), 0);
    assert_int_equal(nl_imu_dlpf_cfg_for_hz(45), -1);
    assert_int_equal(nl_imu_dlpf_hz(6), 5);
    assert_int_equal(nl_imu_dlpf_hz(7), 0);
    /* 4.2: 1 kHz / (1 + 9) = 100 Hz; 8 kHz / (1 + 7) = 1 kHz with the DLPF
     * off; 1 kHz / 300 Hz = 3.3: divider 2 (333 Hz, never below the rate) */
    assert_int_equal(nl_imu_smplrt_div(100, 3), 9);
    assert_int_equal(nl_imu_smplrt_div(1000, 0), 7);
    assert_int_equal(nl_imu_smplrt_div(300, 1), 2);
    assert_int_equal(nl_imu_smplrt_div(1000, 1), 0);
    assert_int_equal(nl_imu_smplrt_div(4, 0), 255);          /* 8 kHz / 4: clamped */
    /* WHO_AM_I */
    assert_int_equal(nl_imu_type_for_who(0x68), NL_IMU_TYPE_MPU6050);
    assert_int_equal(nl_imu_type_for_who(0x70), NL_IMU_TYPE_MPU6500);
    assert_int_equal(nl_imu_type_for_who(0x71), NL_IMU_TYPE_MPU9250);
    assert_int_equal(nl_imu_type_for_who(0x73), NL_IMU_TYPE_MPU9250);
    assert_int_equal(nl_imu_type_for_who(0x12), NL_IMU_TYPE_AUTO);
    assert_int_equal(nl_imu_who_am_i(NL_IMU_TYPE_MPU6500), 0x70);
    assert_int_equal(nl_imu_who_am_i(NL_IMU_TYPE_AUTO), 0);
    assert_string_equal(nl_imu_type_name(NL_IMU_TYPE_MPU9250), "mpu9250");
    assert_null(nl_imu_type_name(NL_IMU_TYPES));
    /* 4.18 and the 6500's 4.23: -3400 = 10 degrees below 36.53 */
    assert_near(nl_imu_temp_c(-3400, NL_IMU_TYPE_MPU6050), 26.53, 1e-12);
    assert_near(nl_imu_temp_c(3339, NL_IMU_TYPE_MPU6500), 3339 / 333.87 + 21.0, 0.0);
    assert_int_equal(nl_imu_temp_count(25.0, NL_IMU_TYPE_MPU6050), -3920);
    assert_int_equal(nl_imu_temp_count(500.0, NL_IMU_TYPE_MPU6050), 32767);
}

static void test_si_to_counts(void **state)
{
    /* +-4 g, +-500 dps: 1 g = 8192 counts, 10 deg/s = 655; rounded to the
     * nearest, halves up; saturated at the 16-bit limits */
    const double a[3] = {NL_IMU_G, -0.5 * NL_IMU_G, 5.0 * NL_IMU_G};
    const double g[3] = {10.0 * PI / 180.0, 0.5 / 65.5 * PI / 180.0, -1000.0 * PI / 180.0};
    int16_t c[6];
    double a2[3], g2[3];
    (void)state;
    nl_imu_to_counts(a, g, 8192.0, 65.5, c);
    assert_int_equal(c[0], 8192);
    assert_int_equal(c[1], -4096);
    assert_int_equal(c[2], 32767);
    assert_int_equal(c[3], 655);
    assert_int_equal(c[4], 1);
    assert_int_equal(c[5], -32768);
    /* and back, within half a count */
    nl_imu_from_counts(c, 8192.0, 65.5, a2, g2);
    assert_near(a2[0], a[0], 0.5 * NL_IMU_G / 8192.0);
    assert_near(g2[0], g[0], 0.5 / 65.5 * PI / 180.0);
}

/* Load `text` (lines "section key value") into c; the first status != OK. */
static int cfg_text(nl_imu_cfg *c, const char *const *lines, int n)
{
    int i, st;
    for (i = 0; i < n; i += 3)
        if ((st = nl_imu_cfg_set(c, lines[i], lines[i + 1], lines[i + 2])) != NL_IMU_OK)
            return st;
    return NL_IMU_OK;
}

static void test_imu_settings_key_table(void **state)
{
    static const char *const good[] = {
        "imu", "type", "mpu6500", "imu", "address", "0x69", "imu", "bus", "3",
        "imu", "sample_rate_hz", "200 ", "imu", "gyro_range_dps", "1000",
        "imu", "accel_range_g", "8", "imu", "dlpf_hz", "94",
        "calibration", "gyro_bias_z", "1e-05", "calibration", "accel_offset_x", "-0.3",
        "calibration", "accel_scale_y", "1.0125\t", "calibration", "calibrated", "yes"};
    nl_imu_cfg c;
    const char *sec = "x", *key = "x";
    (void)state;
    assert_int_equal(nl_imu_cfg_default(&c), NL_IMU_OK);
    assert_int_equal(c.type, NL_IMU_TYPE_AUTO);
    assert_int_equal(c.address, 0);                  /* probe */
    assert_int_equal(c.sample_rate_hz, 100);
    assert_int_equal(c.gyro_range_dps, 500);
    assert_int_equal(c.accel_range_g, 4);
    assert_int_equal(c.dlpf_hz, 44);
    assert_near(c.accel_scale[2], 1.0, 0.0);
    assert_int_equal(nl_imu_cfg_check(&c, &sec, &key), NL_IMU_OK);
    assert_null(sec);
    assert_int_equal(cfg_text(&c, good, (int)(sizeof good / sizeof good[0])), NL_IMU_OK);
    assert_int_equal(c.type, NL_IMU_TYPE_MPU6500);
    assert_int_equal(c.address, 0x69);
    assert_int_equal(c.bus, 3);
    assert_int_equal(c.sample_rate_hz, 200);
    assert_near(c.gyro_bias[2], 1e-05, 0.0);
    assert_near(c.accel_offset[0], -0.3, 0.0);
    assert_near(c.accel_scale[1], 1.0125, 0.0);
    assert_int_equal(c.calibrated, 1);
    /* the firmware's rules: one value out of each key's range */
    assert_int_equal(nl_imu_cfg_set(&c, "imu", "type", "bmi160"), NL_IMU_EVALUE);
    assert_int_equal(nl_imu_cfg_set(&c, "imu", "type", "MPU6050"), NL_IMU_EVALUE);
    assert_int_equal(nl_imu_cfg_set(&c, "imu", "address", "0x50"), NL_IMU_EVALUE);
    assert_int_equal(nl_imu_cfg_set(&c, "imu", "address", "-104"), NL_IMU_EVALUE);
    assert_int_equal(nl_imu_cfg_set(&c, "imu", "bus", "256"), NL_IMU_EVALUE);
    assert_int_equal(nl_imu_cfg_set(&c, "imu", "sample_rate_hz", "3"), NL_IMU_EVALUE);
    assert_int_equal(nl_imu_cfg_set(&c, "imu", "sample_rate_hz", "fast"), NL_IMU_EVALUE);
    assert_int_equal(nl_imu_cfg_set(&c, "imu", "sample_rate_hz", "100 Hz"), NL_IMU_EVALUE);
    assert_int_equal(nl_imu_cfg_set(&c, "imu", "gyro_range_dps", "300"), NL_IMU_EVALUE);
    assert_int_equal(nl_imu_cfg_set(&c, "imu", "gyro_range_dps", "4294967546"), NL_IMU_EVALUE);
    assert_int_equal(nl_imu_cfg_set(&c, "imu", "accel_range_g", "3"), NL_IMU_EVALUE);
    assert_int_equal(nl_imu_cfg_set(&c, "imu", "dlpf_hz", "45"), NL_IMU_EVALUE);
    assert_int_equal(nl_imu_cfg_set(&c, "calibration", "gyro_bias_x", "1.5"), NL_IMU_EVALUE);
    assert_int_equal(nl_imu_cfg_set(&c, "calibration", "gyro_bias_x", "nan"), NL_IMU_EVALUE);
    assert_int_equal(nl_imu_cfg_set(&c, "calibration", "accel_offset_y", "-5.5"), NL_IMU_EVALUE);
    assert_int_equal(nl_imu_cfg_set(&c, "calibration", "accel_scale_z", "0.4"), NL_IMU_EVALUE);
    assert_int_equal(nl_imu_cfg_set(&c, "calibration", "calibrated", "2"), NL_IMU_EVALUE);
    assert_int_equal(nl_imu_cfg_set(&c, "imu", "colour", "red"), NL_IMU_EKEY);
    assert_int_equal(nl_imu_cfg_set(&c, "calibration", "gyro_bias_w", "0"), NL_IMU_EKEY);
    assert_int_equal(nl_imu_cfg_set(&c, "servo", "type", "auto"), NL_IMU_ESECTION);
    assert_int_equal(nl_imu_cfg_set(&c, "imu", NULL, "auto"), NL_IMU_EINVAL);
    /* a refused value leaves the field as it was */
    assert_int_equal(c.gyro_range_dps, 1000);
    /* the rules are what the messages say */
    assert_string_equal(nl_imu_cfg_rule("imu", "gyro_range_dps"), "250, 500, 1000 or 2000");
    assert_non_null(strstr(nl_imu_cfg_rule("imu", "colour"), "dlpf_hz"));
    assert_non_null(strstr(nl_imu_cfg_rule("calibration", "x"), "accel_scale_z"));
    assert_non_null(strstr(nl_imu_cfg_rule("servo", "x"), "[calibration]"));
    /* check: a struct filled in code, against the same rules */
    c.accel_range_g = 3;
    assert_int_equal(nl_imu_cfg_check(&c, &sec, &key), NL_IMU_EVALUE);
    assert_string_equal(sec, "imu");
    assert_string_equal(key, "accel_range_g");
    c.accel_range_g = 8;
    c.accel_scale[2] = 2.0;
    assert_int_equal(nl_imu_cfg_check(&c, &sec, &key), NL_IMU_EVALUE);
    assert_string_equal(sec, "calibration");
    assert_string_equal(key, "accel_scale_z");
    c.accel_scale[2] = 1.0;
    c.address = 0x50;
    assert_int_equal(nl_imu_cfg_check(&c, &sec, &key), NL_IMU_EVALUE);
    assert_string_equal(key, "address");
    c.address = 0;                                   /* not set: fine */
    assert_int_equal(nl_imu_cfg_check(&c, NULL, NULL), NL_IMU_OK);
}

static void fill_bias(nl_imu_bias *b, unsigned n, double wobble)
{
    unsigned i;
    nl_imu_bias_reset(b);
    for (i = 0; i < n; i++) {
        double s = (i % 2) ? wobble : -wobble;
        const double a[3] = {0.01 + s, -0.02 - s, NL_IMU_G + s};
        const double g[3] = {0.003 + s, -0.001, 0.002 - s};
        nl_imu_bias_add(b, a, g);
    }
}

static void test_bias_only_when_still(void **state)
{
    nl_imu_bias b;
    double mean[3] = {7.0, 7.0, 7.0};
    (void)state;
    fill_bias(&b, 50, 0.001);
    assert_int_equal(b.n, 50u);
    assert_int_equal(nl_imu_bias_finish(&b, NL_IMU_STILL_GYRO_STD, NL_IMU_STILL_ACCEL_STD,
                                        mean), NL_IMU_OK);
    assert_near(mean[0], 0.003, 1e-12);
    assert_near(mean[1], -0.001, 1e-12);
    assert_near(mean[2], 0.002, 1e-12);
    /* moving: the gyro's deviation over the limit; mean untouched */
    fill_bias(&b, 50, 0.2);
    mean[0] = 7.0;
    assert_int_equal(nl_imu_bias_finish(&b, NL_IMU_STILL_GYRO_STD, NL_IMU_STILL_ACCEL_STD,
                                        mean), NL_IMU_EMOVING);
    assert_near(mean[0], 7.0, 0.0);
    /* too few samples to judge */
    fill_bias(&b, 9, 0.0);
    assert_int_equal(nl_imu_bias_finish(&b, NL_IMU_STILL_GYRO_STD, NL_IMU_STILL_ACCEL_STD,
                                        mean), NL_IMU_EMOVING);
}

static void test_attitude_starts_from_the_accelerometer(void **state)
{
    nl_attitude att;
    /* gravity seen tilted: nose up and left side down */
    const double a[3] = {-1.5, 2.0, 9.2};
    const double g[3] = {0.0, 0.0, 0.0};
    (void)state;
    nl_attitude_init(&att, NL_ATTITUDE_KP, 0.0);
    assert_int_equal(att.started, 0);
    nl_attitude_update(&att, a, g, 0.02);
    assert_int_equal(att.started, 1);
    /* nl_imu.h: roll = atan2(ay, az), pitch = atan2(-ax, sqrt(ay^2 + az^2)) */
    assert_near(att.roll, atan2(a[1], a[2]), 1e-12);
    assert_near(att.pitch, atan2(-a[0], sqrt(a[1] * a[1] + a[2] * a[2])), 1e-12);
    assert_near(att.yaw, 0.0, 1e-12);
}

static void test_attitude_integrates_the_gyro_and_corrects_to_gravity(void **state)
{
    nl_attitude att;
    const double level[3] = {0.0, 0.0, NL_IMU_G};
    const double spin[3] = {0.0, 0.0, 0.5};      /* yaw rate, rad/s */
    const double roll_rate[3] = {1.0, 0.0, 0.0};
    int i;
    (void)state;
    /* no correction (kp 0): 50 ticks of 0.5 rad/s about z give 0.5 rad yaw
     * (to the first-order quaternion step's 1e-5: (w dt)^2 per tick) */
    nl_attitude_init(&att, 0.0, 0.0);
    nl_attitude_update(&att, level, spin, 0.02);
    for (i = 0; i < 50; i++)
        nl_attitude_update(&att, level, spin, 0.02);
    assert_near(att.yaw, 0.5, 1e-4);
    assert_near(att.roll, 0.0, 1e-9);
    assert_near(att.rate[2], 0.5, 0.0);
    /* with kp: a roll the gyro reports but gravity denies decays back */
    nl_attitude_init(&att, NL_ATTITUDE_KP, 0.0);
    nl_attitude_update(&att, level, roll_rate, 0.02);
    for (i = 0; i < 10; i++)
        nl_attitude_update(&att, level, roll_rate, 0.02);
    assert_true(att.roll > 0.1);
    for (i = 0; i < 500; i++)
        nl_attitude_update(&att, level, (const double[3]){0.0, 0.0, 0.0}, 0.02);
    assert_near(att.roll, 0.0, 1e-3);
}

/* The body-frame field of a world field (north x, z up) seen by a body at
 * yaw, pitch, roll (ZYX): b = (Rz Ry Rx)^T w. */
static void field_in_body(const double w[3], double yaw, double pitch,
                          double roll, double b[3])
{
    double cy = cos(yaw), sy = sin(yaw), cp = cos(pitch), sp = sin(pitch),
           cr = cos(roll), sr = sin(roll), u[3], v[3];
    /* Rz^T */
    u[0] = cy * w[0] + sy * w[1];
    u[1] = -sy * w[0] + cy * w[1];
    u[2] = w[2];
    /* Ry^T */
    v[0] = cp * u[0] - sp * u[2];
    v[1] = u[1];
    v[2] = sp * u[0] + cp * u[2];
    /* Rx^T */
    b[0] = v[0];
    b[1] = cr * v[1] + sr * v[2];
    b[2] = -sr * v[1] + cr * v[2];
}

static void test_mag_heading_tilt_compensated(void **state)
{
    /* 20 uT north, 45 uT down: central Europe */
    const double w[3] = {20.0, 0.0, -45.0};
    const double yaws[] = {0.0, 0.7, -2.0, 3.0};
    const double tilts[] = {0.0, 0.3, -0.25};
    double b[3];
    size_t i, j, k;
    (void)state;
    for (i = 0; i < 4; i++)
        for (j = 0; j < 3; j++)
            for (k = 0; k < 3; k++) {
                field_in_body(w, yaws[i], tilts[j], tilts[k], b);
                assert_near(nl_imu_mag_heading(b, tilts[k], tilts[j]), yaws[i], 1e-12);
            }
    /* uncompensated, a 0.3 rad pitch at yaw 0.7 reads far off: the tilt
     * matters (so the test would catch its loss) */
    field_in_body(w, 0.7, 0.3, 0.0, b);
    assert_true(fabs(nl_imu_mag_heading(b, 0.0, 0.0) - 0.7) > 0.1);
    b[0] = b[1] = 0.0;
    b[2] = -45.0;
    assert_near(nl_imu_mag_heading(b, 0.0, 0.0), 0.0, 0.0);
}

static void test_mag_counts_axes_and_scale(void **state)
{
    const uint8_t asa[3] = {128, 0, 255};
    const double unit[3] = {NL_AK8963_UT_PER_LSB, NL_AK8963_UT_PER_LSB,
                            NL_AK8963_UT_PER_LSB};
    const double zero[3] = {0.0, 0.0, 0.0}, off[3] = {1.0, -2.0, 3.0};
    const double body[3] = {12.3, -4.5, -40.05};
    double scale[3], m[3];
    int16_t c[3], big[3];
    (void)state;
    nl_imu_mag_scale(asa, scale);
    assert_near(scale[0], 0.15, 0.0);
    assert_near(scale[1], 0.15 * 0.5, 1e-15);
    assert_near(scale[2], 0.15 * (1.0 + 127.0 * 0.5 / 128.0), 1e-15);
    /* the AK8963's x is the body's y, its y the body's x, its z down */
    nl_imu_mag_to_counts(body, c);
    assert_int_equal(c[0], -30);      /* -4.5 / 0.15 */
    assert_int_equal(c[1], 82);       /* 12.3 / 0.15 */
    assert_int_equal(c[2], 267);      /* 40.05 / 0.15 */
    nl_imu_mag_from_counts(c, unit, zero, m);
    assert_near(m[0], 12.3, 1e-12);
    assert_near(m[1], -4.5, 1e-12);
    assert_near(m[2], -40.05, 1e-12);
    nl_imu_mag_from_counts(c, unit, off, m);
    assert_near(m[0], 11.3, 1e-12);
    assert_near(m[1], -2.5, 1e-12);
    assert_near(m[2], -43.05, 1e-12);
    m[0] = 1e4;
    m[1] = -1e4;
    m[2] = 0.0;
    nl_imu_mag_to_counts(m, big);
    assert_int_equal(big[0], -32760);
    assert_int_equal(big[1], 32760);
}

static void test_heading_fusion(void **state)
{
    nl_heading h;
    double att = 0.0, err;
    int i;
    (void)state;
    /* gyro only: the attitude's yaw increments, through the wrap at pi */
    nl_heading_init(&h);
    nl_heading_update(&h, 3.0, 0, 0.0, 0.5, 0.02);
    assert_near(h.yaw, 3.0, 0.0);
    nl_heading_update(&h, -3.0, 0, 0.0, 0.5, 0.02); /* turned +0.283 rad */
    assert_near(h.yaw, -3.0, 1e-12);
    nl_heading_update(&h, -3.0, 1, 1.0, 0.0, 0.02); /* gain 0: no pull */
    assert_near(h.yaw, -3.0, 1e-12);
    /* a magnetometer at 1.0 rad, the gyro still: the error shrinks by
     * (1 - gain dt) per reading */
    nl_heading_init(&h);
    nl_heading_update(&h, 0.0, 0, 0.0, 0.5, 0.02);
    for (i = 0; i < 100; i++)
        nl_heading_update(&h, att, 1, 1.0, 0.5, 0.02);
    assert_near(h.yaw, 1.0 - pow(1.0 - 0.01, 100), 1e-12);
    /* a drifting gyro (0.01 rad/s) against a fixed field: the error stays
     * at drift / gain = 0.02 rad instead of growing */
    nl_heading_init(&h);
    for (i = 0; i < 5000; i++) {
        att = nl_heading_wrap(att + 0.01 * 0.02);
        nl_heading_update(&h, att, 1, 0.0, 0.5, 0.02);
    }
    err = h.yaw;
    assert_near(err, 0.02, 1e-3);
    assert_near(nl_heading_wrap(3.5), 3.5 - 2.0 * PI, 1e-15);
    assert_near(nl_heading_wrap(-3.5), -3.5 + 2.0 * PI, 1e-15);
    assert_near(nl_heading_wrap(1.0), 1.0, 0.0);
}

int test_imu_group(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_the_family),
        cmocka_unit_test(test_si_to_counts),
        cmocka_unit_test(test_imu_settings_key_table),
        cmocka_unit_test(test_counts_to_si),
        cmocka_unit_test(test_bias_only_when_still),
        cmocka_unit_test(test_attitude_starts_from_the_accelerometer),
        cmocka_unit_test(test_attitude_integrates_the_gyro_and_corrects_to_gravity),
        cmocka_unit_test(test_mag_heading_tilt_compensated),
        cmocka_unit_test(test_mag_counts_axes_and_scale),
        cmocka_unit_test(test_heading_fusion),
    };
    return cmocka_run_group_tests_name("shared: nl_imu", tests, NULL, NULL);
}
