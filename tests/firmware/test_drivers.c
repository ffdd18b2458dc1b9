/*
 * test_drivers.c - PCA9685, MPU-6050 family and VL53L0X against the
 * emulated register maps, and the shared test vectors written by tools/
 * (tests/vectors/ CSV files).  The pulse grid, the IMU's calibration,
 * bias and filter are shared/'s (tests/shared/test_servo.c, test_ctl.c,
 * test_imu.c).
 */
#include "fw_test.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ak8963.h"
#include "i2c_emu.h"
#include "mpu.h"
#include "pca9685.h"
#include "vl53l0x.h"

static void test_pca_init(void **state)
{
    i2c_emu e;
    i2c_bus bus;
    pca9685 p;
    i2c_emu_dev *d;
    unsigned ch;
    (void)state;
    i2c_emu_init(&e);
    d = i2c_emu_add(&e, I2C_EMU_PCA9685, 0x40);
    i2c_emu_bus(&e, &bus);
    assert_int_equal(pca9685_init(&p, &bus, 0x40, 25e6, 50.0), 0);
    assert_int_equal(d->regs[PCA9685_REG_PRE_SCALE], 121);
    assert_int_equal(d->prescale_blocked, 0);     /* written while asleep */
    assert_int_equal(d->regs[PCA9685_REG_MODE1],
                     PCA9685_MODE1_BIT_AI | PCA9685_MODE1_BIT_ALLCALL);
    assert_int_equal(d->regs[PCA9685_REG_MODE2], PCA9685_MODE2_BIT_OUTDRV);
    for (ch = 0; ch < 16; ch++)
        assert_int_equal(i2c_emu_pca9685_off(d, ch), 4096);
    assert_true(fabs(p.grid.frame_hz - 25e6 / (4096.0 * 122)) < 1e-9);
}

static void test_pca_pulse_registers(void **state)
{
    i2c_emu e;
    i2c_bus bus;
    pca9685 p;
    i2c_emu_dev *d;
    uint16_t counts[16] = {0};
    uint32_t before;
    unsigned ch;
    (void)state;
    i2c_emu_init(&e);
    d = i2c_emu_add(&e, I2C_EMU_PCA9685, 0x41);
    i2c_emu_bus(&e, &bus);
    assert_int_equal(pca9685_init(&p, &bus, 0x41, 25e6, 50.0), 0);
    assert_int_equal(pca9685_set_pulse_us(&p, 5, 1500.0), 0);
    /* actual 25e6 / (4096 * 122) = 50.032 Hz; 1500 us * 50.032 Hz * 4096
     * / 1e6 = 307.4 -> 307 = 0x133 */
    assert_int_equal(d->regs[PCA9685_REG_LED0_ON_L + 20], 0);
    assert_int_equal(d->regs[PCA9685_REG_LED0_ON_L + 21], 0);
    assert_int_equal(d->regs[PCA9685_REG_LED0_ON_L + 22], 0x33);
    assert_int_equal(d->regs[PCA9685_REG_LED0_ON_L + 23], 0x01);
    assert_true(fabs(i2c_emu_pca9685_pulse_us(d, 5, 25e6) - 1500.0) < 2.5);
    /* 12 channels in ONE auto-increment transaction; channel 11 at
     * NL_SERVO_OFF gets its full-off bit */
    for (ch = 0; ch < 12; ch++)
        counts[ch] = (uint16_t)(200 + 10 * ch);
    counts[11] = NL_SERVO_OFF;
    before = e.transfers;
    assert_int_equal(pca9685_set_counts(&p, 0x0fff, counts), 0);
    assert_int_equal(e.transfers - before, 1);
    for (ch = 0; ch < 11; ch++) {
        assert_int_equal(i2c_emu_pca9685_off(d, ch), counts[ch]);
        assert_true(fabs(i2c_emu_pca9685_pulse_us(d, ch, 25e6) -
                         nl_servo_grid_us(&p.grid, counts[ch])) < 1e-9);
    }
    assert_int_equal(i2c_emu_pca9685_off(d, 11), 4096);
    assert_int_equal(i2c_emu_pca9685_off(d, 12), 4096);  /* untouched */
    /* a channel outside the mask keeps its last value in the span */
    counts[0] = 300;
    counts[1] = 301;
    assert_int_equal(pca9685_set_counts(&p, 0x0004, counts), 0);
    assert_int_equal(i2c_emu_pca9685_off(d, 1), 210);
    assert_int_equal(pca9685_set_counts(&p, 0, counts), -EINVAL);
    /* all off */
    assert_int_equal(pca9685_all_off(&p), 0);
    for (ch = 0; ch < 16; ch++)
        assert_int_equal(i2c_emu_pca9685_off(d, ch), 4096);
    assert_int_equal(pca9685_set_pulse_us(&p, 16, 1500.0), -EINVAL);
}

static void test_pca_missing(void **state)
{
    i2c_emu e;
    i2c_bus bus;
    pca9685 p;
    (void)state;
    i2c_emu_init(&e);
    i2c_emu_add(&e, I2C_EMU_MPU, 0x68);
    i2c_emu_bus(&e, &bus);
    assert_int_equal(pca9685_init(&p, &bus, 0x40, 25e6, 50.0), -ENXIO);
}

static void test_mpu_detect(void **state)
{
    static const uint8_t who[3] = {0x68, 0x70, 0x71};
    static const int type[3] = {NL_IMU_TYPE_MPU6050, NL_IMU_TYPE_MPU6500, NL_IMU_TYPE_MPU9250};
    nl_imu_cfg c;
    int i;
    (void)state;
    nl_imu_cfg_default(&c);
    for (i = 0; i < 3; i++) {
        i2c_emu e;
        i2c_bus bus;
        mpu m;
        i2c_emu_dev *d;
        i2c_emu_init(&e);
        /* at 0x69 (AD0 high): the probe must try both addresses */
        d = i2c_emu_add_mpu(&e, 0x69, who[i]);
        i2c_emu_bus(&e, &bus);
        assert_int_equal(mpu_init(&m, &bus, &c), 0);
        assert_int_equal(m.addr, 0x69);
        assert_int_equal(m.type, type[i]);
        /* woken on the gyro PLL, ranges, DLPF, 100 Hz = 1 kHz / (1 + 9) */
        assert_int_equal(d->regs[MPU_REG_PWR_MGMT_1], MPU_PWR1_CLKSEL_PLL_XGYRO);
        assert_int_equal(d->regs[MPU_REG_GYRO_CONFIG], 1 << 3);   /* 500 dps */
        assert_int_equal(d->regs[MPU_REG_ACCEL_CONFIG], 1 << 3);  /* 4 g */
        assert_int_equal(d->regs[MPU_REG_CONFIG], 3);             /* 44 Hz */
        assert_int_equal(d->regs[MPU_REG_SMPLRT_DIV], 9);
    }
}

/* The MPU-9250's AK8963 behind the bypass: found, its fuse ROM read, 16-bit
 * continuous 100 Hz, one sample per 10 ms period; no AK8963 (an MPU-6500
 * sold as a 9250), or a closed bypass, answers nothing. */
static void test_ak8963(void **state)
{
    const double field[3] = {15.0, -6.0, -42.0};
    i2c_emu e;
    i2c_bus bus;
    mpu m;
    ak8963 a;
    nl_imu_cfg c;
    i2c_emu_dev *d, *ak;
    int16_t counts[3];
    double got[3];
    const double zero[3] = {0.0, 0.0, 0.0};
    (void)state;
    nl_imu_cfg_default(&c);
    i2c_emu_init(&e);
    d = i2c_emu_add_mpu(&e, 0x68, 0x71);
    ak = i2c_emu_add_ak8963(&e, d);
    assert_non_null(ak);
    i2c_emu_bus(&e, &bus);
    assert_int_equal(mpu_init(&m, &bus, &c), 0);
    /* closed bypass (after the MPU's reset): nothing at 0x0C */
    {
        uint8_t v;
        assert_int_equal(i2c_read_u8(&bus, NL_AK8963_ADDRESS, AK8963_REG_WIA, &v), -ENXIO);
    }
    i2c_emu_ak8963_set_field(ak, field);
    assert_int_equal(ak8963_init(&a, &bus, m.addr), 0);
    assert_int_equal(d->regs[MPU_REG_INT_PIN_CFG], MPU_INT_PIN_CFG_BYPASS_EN);
    assert_int_equal(a.wia, NL_AK8963_WIA);
    assert_int_equal(a.asa[0], 128);          /* read in fuse-ROM mode */
    assert_int_equal(ak->regs[AK8963_REG_CNTL1], AK8963_MODE_CONT_100HZ_16BIT);
    assert_true(fabs(a.scale[0] - NL_AK8963_UT_PER_LSB) < 1e-15);
    assert_int_equal(ak8963_read(&a, counts), 1);
    nl_imu_mag_from_counts(counts, a.scale, zero, got);
    assert_true(fabs(got[0] - 15.0) < 0.08 && fabs(got[1] + 6.0) < 0.08 &&
                fabs(got[2] + 42.0) < 0.08);
    /* the same period: no new sample; the next one: a sample */
    assert_int_equal(ak8963_read(&a, counts), 0);
    i2c_emu_advance_us(&e, 10000);
    assert_int_equal(ak8963_read(&a, counts), 1);
    /* a magnet on the sensor: overflow, no sample */
    {
        const double magnet[3] = {6000.0, 0.0, 0.0};
        i2c_emu_ak8963_set_field(ak, magnet);
        i2c_emu_advance_us(&e, 10000);
        assert_int_equal(ak8963_read(&a, counts), 0);
    }
    /* an MPU-9250 without its AK8963 */
    i2c_emu_init(&e);
    i2c_emu_add_mpu(&e, 0x68, 0x71);
    i2c_emu_bus(&e, &bus);
    assert_int_equal(mpu_init(&m, &bus, &c), 0);
    assert_int_equal(ak8963_init(&a, &bus, m.addr), -ENXIO);
    /* something else at 0x0C */
    i2c_emu_init(&e);
    d = i2c_emu_add_mpu(&e, 0x68, 0x71);
    ak = i2c_emu_add_ak8963(&e, d);
    i2c_emu_bus(&e, &bus);
    assert_int_equal(mpu_init(&m, &bus, &c), 0);
    ak->regs[AK8963_REG_WIA] = 0x47;
    assert_int_equal(ak8963_init(&a, &bus, m.addr), -ENODEV);
}

static void test_mpu_who_mismatch(void **state)
{
    i2c_emu e;
    i2c_bus bus;
    mpu m;
    nl_imu_cfg c;
    (void)state;
    nl_imu_cfg_default(&c);
    i2c_emu_init(&e);
    i2c_emu_add_mpu(&e, 0x68, 0x12);          /* not of the family */
    i2c_emu_bus(&e, &bus);
    assert_int_equal(mpu_init(&m, &bus, &c), -ENODEV);
    i2c_emu_init(&e);
    i2c_emu_add_mpu(&e, 0x68, 0x68);   /* WHO_AM_I of an MPU-6050 */
    i2c_emu_bus(&e, &bus);
    c.type = NL_IMU_TYPE_MPU6500;                         /* configured another part */
    assert_int_equal(mpu_init(&m, &bus, &c), -ENODEV);
    c.type = NL_IMU_TYPE_MPU6050;
    assert_int_equal(mpu_init(&m, &bus, &c), 0);
    c.gyro_range_dps = 300;                    /* not a range */
    assert_int_equal(mpu_init(&m, &bus, &c), -EINVAL);
}

static void test_mpu_missing(void **state)
{
    i2c_emu e;
    i2c_bus bus;
    mpu m;
    nl_imu_cfg c;
    (void)state;
    nl_imu_cfg_default(&c);
    i2c_emu_init(&e);
    i2c_emu_add(&e, I2C_EMU_PCA9685, 0x40);
    i2c_emu_bus(&e, &bus);
    assert_int_equal(mpu_init(&m, &bus, &c), -ENXIO);
    c.address = 0x69;
    i2c_emu_add_mpu(&e, 0x68, 0x68);   /* an MPU-6050, at the other address */
    assert_int_equal(mpu_init(&m, &bus, &c), -ENXIO);
}

/* Test hook: a chip that drops back to sleep (a brown-out) whenever it
 * has been woken: PWR_MGMT_1 reads SLEEP again. */
static void put_back_to_sleep(i2c_emu *e, void *user)
{
    i2c_emu_dev *d = user;
    (void)e;
    if (!d->in_reset)
        d->regs[MPU_REG_PWR_MGMT_1] = MPU_PWR1_BIT_SLEEP;
}

/* The start-up after DEVICE_RESET: the driver waits (on the bus's clock:
 * the emulated chip stays in reset for reset_us, ignoring writes), reads
 * PWR_MGMT_1 back, and refuses a chip still in reset or asleep. */
static void test_mpu_reset_wait(void **state)
{
    static const double level[3] = {0.0, 0.0, MPU_G}, still[3] = {0, 0, 0};
    i2c_emu e;
    i2c_bus bus;
    mpu m;
    nl_imu_cfg c;
    int16_t counts[6];
    i2c_emu_dev *d;
    (void)state;
    nl_imu_cfg_default(&c);
    /* a chip in reset for 50 ms (the model's default), then for exactly
     * the 100 ms the driver allows: awake on the PLL, no write lost, and
     * the samples are not the zeros of a sleeping chip */
    {
        const uint32_t reset_us[2] = {I2C_EMU_MPU_RESET_US, MPU_RESET_WAIT_US};
        int i;
        for (i = 0; i < 2; i++) {
            i2c_emu_init(&e);
            d = i2c_emu_add_mpu(&e, 0x68, 0x68);
            d->reset_us = reset_us[i];
            i2c_emu_bus(&e, &bus);
            assert_int_equal(mpu_init(&m, &bus, &c), 0);
            assert_int_equal(e.now_us, MPU_RESET_WAIT_US + MPU_WAKE_WAIT_US);
            assert_int_equal(m.pwr_mgmt_1, MPU_PWR1_CLKSEL_PLL_XGYRO);
            assert_int_equal(d->regs[MPU_REG_PWR_MGMT_1], MPU_PWR1_CLKSEL_PLL_XGYRO);
            assert_int_equal(d->writes_in_reset, 0);
            assert_int_equal(d->regs[MPU_REG_ACCEL_CONFIG], 1 << 3);
            i2c_emu_mpu_set_si(d, level, still);
            i2c_emu_advance_us(&e, 10000);   /* the next 100 Hz sample */
            assert_int_equal(mpu_read(&m, counts), 0);
            assert_int_equal(counts[2], 8192);    /* 1 g at +-4 g */
        }
    }
    /* a chip slower than 100 ms: still in reset after the wait */
    i2c_emu_init(&e);
    d = i2c_emu_add_mpu(&e, 0x68, 0x68);
    d->reset_us = MPU_RESET_WAIT_US + MPU_WAKE_WAIT_US + 1u;
    i2c_emu_bus(&e, &bus);
    assert_int_equal(mpu_init(&m, &bus, &c), -ETIMEDOUT);
    assert_int_equal(m.pwr_mgmt_1, MPU_PWR1_BIT_DEVICE_RESET | MPU_PWR1_BIT_SLEEP);
    assert_true(d->writes_in_reset > 0);
    /* a chip that does not stay awake */
    i2c_emu_init(&e);
    d = i2c_emu_add_mpu(&e, 0x68, 0x68);
    e.before = put_back_to_sleep;
    e.user = d;
    i2c_emu_bus(&e, &bus);
    assert_int_equal(mpu_init(&m, &bus, &c), -EIO);
    assert_true(m.pwr_read);
    assert_int_equal(m.pwr_mgmt_1, MPU_PWR1_BIT_SLEEP);
    /* the bus's delay: the emulated clock moves, nothing sleeps */
    assert_int_equal(i2c_delay_us(&bus, 7), 0);
    assert_int_equal(e.now_us, MPU_RESET_WAIT_US + MPU_WAKE_WAIT_US + 7u);
    i2c_close(&bus);
    assert_int_equal(i2c_delay_us(&bus, 7), -EINVAL);   /* closed */
}

static void test_mpu_burst(void **state)
{
    /* accel x = 0x1000 = 4096, y = -4096, z = 8192; temp = -340 * 10
     * (-3400 = 0xF2B8); gyro 131, -65, 0x7fff */
    static const uint8_t raw[14] = {0x10, 0x00, 0xF0, 0x00, 0x20, 0x00,
                                    0xF2, 0xB8, 0x00, 0x83, 0xFF, 0xBF,
                                    0x7F, 0xFF};
    static const int16_t want[6] = {4096, -4096, 8192, 131, -65, 32767};
    const double d2r = 3.14159265358979323846 / 180.0;
    mpu_sample s;
    i2c_emu e;
    i2c_bus bus;
    mpu m;
    nl_imu_cfg c;
    i2c_emu_dev *d;
    uint32_t before;
    int16_t counts[6];
    int i;
    (void)state;
    mpu_decode(raw, 2, 250, NL_IMU_TYPE_MPU6050, &s);
    assert_true(fabs(s.accel[0] - 0.25 * MPU_G) < 1e-12);
    assert_true(fabs(s.accel[1] + 0.25 * MPU_G) < 1e-12);
    assert_true(fabs(s.accel[2] - 0.5 * MPU_G) < 1e-12);
    assert_true(fabs(s.temp_c - (36.53 - 10.0)) < 1e-9);
    assert_true(fabs(s.gyro[0] - 1.0 * d2r) < 1e-12);
    assert_true(fabs(s.gyro[1] - (-65.0 / 131.0) * d2r) < 1e-12);
    assert_true(fabs(s.gyro[2] - (32767.0 / 131.0) * d2r) < 1e-12);
    mpu_decode(raw, 16, 2000, NL_IMU_TYPE_MPU6050, &s);
    assert_true(fabs(s.accel[2] - 4.0 * MPU_G) < 1e-12);
    assert_true(fabs(s.gyro[0] - (131.0 / 16.4) * d2r) < 1e-12);
    /* one 14-byte burst per read, through the driver: the six sample
     * registers as counts (the controller calibrates them) */
    nl_imu_cfg_default(&c);
    i2c_emu_init(&e);
    d = i2c_emu_add_mpu(&e, 0x68, 0x68);   /* WHO_AM_I of an MPU-6050 */
    i2c_emu_bus(&e, &bus);
    assert_int_equal(mpu_init(&m, &bus, &c), 0);
    {
        static const int16_t a[3] = {4096, -4096, 8192}, g[3] = {131, -65, 32767};
        i2c_emu_mpu_set_raw(d, a, -3400, g);   /* the words of raw */
    }
    i2c_emu_advance_us(&e, 10000);   /* the next 100 Hz sample takes them */
    before = e.transfers;
    assert_int_equal(mpu_read(&m, counts), 0);
    assert_int_equal(e.transfers - before, 1);
    for (i = 0; i < 6; i++)
        assert_int_equal(counts[i], want[i]);
    assert_int_equal(memcmp(&d->regs[MPU_REG_ACCEL_XOUT_H], raw, 14), 0);
    c.accel_scale[2] = 2.0;                    /* not a calibration: refused */
    assert_int_equal(mpu_init(&m, &bus, &c), -EINVAL);
    d->present = 0;
    assert_int_equal(mpu_read(&m, counts), -ENXIO);
}

static void test_vl53l0x(void **state)
{
    i2c_emu e;
    i2c_bus bus;
    vl53l0x v;
    i2c_emu_dev *d;
    unsigned mm = 0;
    (void)state;
    i2c_emu_init(&e);
    i2c_bus *bp = &bus;
    i2c_emu_bus(&e, bp);
    assert_int_equal(vl53l0x_probe(&v, bp, 0x29), -ENXIO);
    d = i2c_emu_add(&e, I2C_EMU_VL53L0X, 0x29);
    assert_int_equal(vl53l0x_probe(&v, bp, 0x29), 0);
    assert_int_equal(vl53l0x_poll(&v, &mm), -EAGAIN);   /* nothing started */
    d->range_mm = 734;
    assert_int_equal(vl53l0x_start(&v), 0);
    assert_int_equal(vl53l0x_poll(&v, &mm), 0);
    assert_int_equal(mm, 734);
    assert_int_equal(d->regs[VL53L0X_REG_RESULT_INTERRUPT_STATUS], 0);
    d->regs[VL53L0X_REG_IDENTIFICATION_MODEL_ID] = 0x11;
    assert_int_equal(vl53l0x_probe(&v, bp, 0x29), -ENODEV);
}

static void test_bus_faults(void **state)
{
    i2c_emu e;
    i2c_bus bus;
    uint8_t v;
    (void)state;
    i2c_emu_init(&e);
    i2c_emu_add(&e, I2C_EMU_GENERIC, 0x10)->regs[3] = 0xAB;
    i2c_emu_bus(&e, &bus);
    assert_int_equal(i2c_read_u8(&bus, 0x10, 3, &v), 0);
    assert_int_equal(v, 0xAB);
    e.fail_after = 1;
    e.fail_count = 2;
    assert_int_equal(i2c_read_u8(&bus, 0x10, 3, &v), 0);
    assert_int_equal(i2c_read_u8(&bus, 0x10, 3, &v), -EIO);
    assert_int_equal(i2c_read_u8(&bus, 0x10, 3, &v), -EIO);
    assert_int_equal(i2c_read_u8(&bus, 0x10, 3, &v), 0);
    assert_int_equal(bus.errors, 2);
    assert_int_equal(i2c_read_reg(&bus, 0x10, 0, &v, 0), -EINVAL);
    assert_int_equal(i2c_read_u8(&bus, 0x80, 0, &v), -EINVAL);  /* 8-bit addr */
    assert_int_equal(i2c_linux_open(&bus, "/nonexistent/i2c-9"), -ENOENT);
}

/* ---- shared vectors (tests/vectors, written by tools/) -------------------- */

/* A vector file; a missing one fails the test (it is part of the tests:
 * written by make vectors, or by hand for the transaction scripts). */
static FILE *open_vectors(const char *name)
{
    char path[256];
    FILE *f;
    snprintf(path, sizeof path, "tests/vectors/%s", name);
    f = fopen(path, "r");
    if (!f)
        fail_msg("%s: cannot open: %s; fix: restore it (git checkout "
                 "tests/vectors; the CSV files are written by make vectors)",
                 path, strerror(errno));
    return f;
}

static int hex_bytes(const char *s, uint8_t *out, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++) {
        unsigned v;
        if (sscanf(s + 2 * i, "%2x", &v) != 1)
            return -1;
        out[i] = (uint8_t)v;
    }
    return 0;
}

static void test_vectors_mpu(void **state)
{
    char line[1024];
    FILE *f = open_vectors("mpu6050_burst.csv");
    int rows = 0;
    (void)state;
    assert_non_null(fgets(line, sizeof line, f));   /* header */
    assert_non_null(strstr(line, "raw_hex"));
    while (fgets(line, sizeof line, f)) {
        unsigned ag, gd;
        char hex[64];
        double v[7];
        uint8_t raw[14];
        mpu_sample s;
        int i;
        if (sscanf(line, "%u,%u,%63[0-9a-fA-F],%lf,%lf,%lf,%lf,%lf,%lf,%lf",
                   &ag, &gd, hex, &v[0], &v[1], &v[2], &v[3], &v[4], &v[5],
                   &v[6]) != 10)
            fail_msg("bad vector line: %s", line);
        assert_int_equal(strlen(hex), 28);
        assert_int_equal(hex_bytes(hex, raw, 14), 0);
        mpu_decode(raw, ag, gd, NL_IMU_TYPE_MPU6050, &s);
        for (i = 0; i < 3; i++) {
            assert_true(fabs(s.accel[i] - v[i]) <= 1e-9 * (1 + fabs(v[i])));
            assert_true(fabs(s.gyro[i] - v[4 + i]) <= 1e-9 * (1 + fabs(v[4 + i])));
        }
        assert_true(fabs(s.temp_c - v[3]) <= 1e-9 * (1 + fabs(v[3])));
        rows++;
    }
    fclose(f);
    assert_true(rows > 0);
    print_message("checked %d MPU-6050 burst vectors\n", rows);
}

static void test_vectors_pca(void **state)
{
    char line[512];
    FILE *f = open_vectors("pca9685_pulse.csv");
    int rows = 0;
    (void)state;
    assert_non_null(fgets(line, sizeof line, f));
    assert_non_null(strstr(line, "prescale"));
    while (fgets(line, sizeof line, f)) {
        double osc, pwm, us;
        unsigned pre, ch, onl, onh, offl, offh;
        i2c_emu e;
        i2c_bus bus;
        pca9685 p;
        i2c_emu_dev *d;
        const uint8_t *r;
        if (sscanf(line, "%lf,%lf,%u,%u,%lf,%u,%u,%u,%u", &osc, &pwm, &pre, &ch,
                   &us, &onl, &onh, &offl, &offh) != 9)
            fail_msg("bad vector line: %s", line);
        assert_int_equal(nl_servo_prescale(osc, pwm), pre);
        i2c_emu_init(&e);
        d = i2c_emu_add(&e, I2C_EMU_PCA9685, 0x40);
        i2c_emu_bus(&e, &bus);
        assert_int_equal(pca9685_init(&p, &bus, 0x40, osc, pwm), 0);
        assert_int_equal(d->regs[PCA9685_REG_PRE_SCALE], pre);
        assert_int_equal(pca9685_set_pulse_us(&p, ch, us), 0);
        r = &d->regs[PCA9685_REG_LED0_ON_L + 4 * ch];
        if (r[0] != onl || r[1] != onh || r[2] != offl || r[3] != offh)
            fail_msg("vector %s: registers %02x %02x %02x %02x", line, r[0],
                     r[1], r[2], r[3]);
        rows++;
    }
    fclose(f);
    assert_true(rows > 0);
    print_message("checked %d PCA9685 pulse vectors\n", rows);
}

/* ---- register-transaction scripts (tests/vectors/<chip>_transactions.txt,
 * the format in tests/vectors/README.md; the Python chip models of
 * needsbot.chips replay the same files) --------------------------------- */

#define SCRIPT_WORDS 40

/* Words w[from..n) as hex bytes into out[cap]; the count, -1 if bad. */
static int script_bytes(char **w, int from, int n, uint8_t *out, int cap)
{
    int i;
    for (i = from; i < n; i++) {
        char *end;
        unsigned long v = strtoul(w[i], &end, 16);
        if (*end || v > 0xff || i - from >= cap)
            return -1;
        out[i - from] = (uint8_t)v;
    }
    return n - from;
}

static void replay_script(const char *name)
{
    FILE *f = open_vectors(name);
    char line[512];
    int lineno = 0, run = 0;
    i2c_emu e;
    i2c_bus bus;
    i2c_emu_init(&e);
    i2c_emu_bus(&e, &bus);
    while (fgets(line, sizeof line, f)) {
        char text[512], *w[SCRIPT_WORDS], *hash, *tok;
        uint8_t want[I2C_MSG_MAX], got[I2C_MSG_MAX], reg;
        unsigned long addr = 0;
        int n = 0, k, rc;
        i2c_emu_dev *d = NULL;
        lineno++;
        line[strcspn(line, "\r\n")] = 0;
        snprintf(text, sizeof text, "%s", line);
        if ((hash = strchr(line, '#')) != NULL)
            *hash = 0;
        for (tok = strtok(line, " \t"); tok && n < SCRIPT_WORDS; tok = strtok(NULL, " \t"))
            w[n++] = tok;
        if (n == 0)
            continue;
        if (n > 1 && strcmp(w[0], "chip") && strcmp(w[0], "advance")) {
            addr = strtoul(w[1], NULL, 16);
            d = i2c_emu_find(&e, (uint16_t)addr);
        }
        if (!strcmp(w[0], "chip") && n >= 3) {
            unsigned long a = strtoul(w[2], NULL, 16);
            if (!strcmp(w[1], "pca9685"))
                d = i2c_emu_add(&e, I2C_EMU_PCA9685, (uint16_t)a);
            else if (!strcmp(w[1], "mpu") && n >= 4)
                d = i2c_emu_add_mpu(&e, (uint16_t)a, (uint8_t)strtoul(w[3], NULL, 16));
            else if (!strcmp(w[1], "vl53l0x"))
                d = i2c_emu_add(&e, I2C_EMU_VL53L0X, (uint16_t)a);
            if (!d)
                fail_msg("%s:%d: %s: unknown chip or bus full", name, lineno, text);
        } else if (!strcmp(w[0], "write") && n >= 3) {
            i2c_xfer x;
            k = script_bytes(w, 2, n, want, (int)sizeof want);
            x.addr = (uint16_t)addr;
            x.flags = 0;
            x.len = (uint16_t)k;
            x.buf = want;
            if (k < 1 || (rc = i2c_transfer(&bus, &x, 1)) != 0)
                fail_msg("%s:%d: %s: write failed (%d)", name, lineno, text, k < 1 ? k : rc);
        } else if (!strcmp(w[0], "read") && n >= 5 && !strcmp(w[4], "=")) {
            i2c_xfer x[2];
            unsigned m = 0, len = (unsigned)strtoul(w[3], NULL, 10);
            k = script_bytes(w, 5, n, want, (int)sizeof want);
            if (k != (int)len || len == 0)
                fail_msg("%s:%d: %s: bad read line", name, lineno, text);
            if (strcmp(w[2], "-")) {
                reg = (uint8_t)strtoul(w[2], NULL, 16);
                x[m].addr = (uint16_t)addr;
                x[m].flags = 0;
                x[m].len = 1;
                x[m++].buf = &reg;
            }
            x[m].addr = (uint16_t)addr;
            x[m].flags = I2C_XFER_READ;
            x[m].len = (uint16_t)len;
            x[m++].buf = got;
            if ((rc = i2c_transfer(&bus, x, m)) != 0)
                fail_msg("%s:%d: %s: read failed (%d)", name, lineno, text, rc);
            if (memcmp(got, want, len)) {
                char hex[3 * I2C_MSG_MAX + 1] = "";
                unsigned j;
                for (j = 0; j < len; j++)
                    snprintf(hex + 3 * j, 4, "%02x ", got[j]);
                fail_msg("%s:%d: %s: read %s", name, lineno, text, hex);
            }
        } else if ((!strcmp(w[0], "ack") || !strcmp(w[0], "nack")) && n == 2) {
            /* a quick write: the address alone (i2c_transfer refuses a
             * zero-length message, the backend takes it) */
            i2c_xfer x;
            x.addr = (uint16_t)addr;
            x.flags = 0;
            x.len = 0;
            x.buf = want;
            rc = bus.ops->transfer(bus.ctx, &x, 1);
            if (rc != (w[0][0] == 'a' ? 0 : -ENXIO))
                fail_msg("%s:%d: %s: %s", name, lineno, text,
                         rc == 0 ? "acknowledged" : "no acknowledge");
        } else if (!strcmp(w[0], "advance") && n == 2) {
            i2c_emu_advance_us(&e, strtoull(w[1], NULL, 10));
        } else if (!strcmp(w[0], "mpu_input") && n == 9 && d) {
            int16_t a[3], t, g[3];
            for (k = 0; k < 3; k++) {
                a[k] = (int16_t)strtol(w[2 + k], NULL, 10);
                g[k] = (int16_t)strtol(w[6 + k], NULL, 10);
            }
            t = (int16_t)strtol(w[5], NULL, 10);
            i2c_emu_mpu_set_raw(d, a, t, g);
        } else if (!strcmp(w[0], "vl53l0x_range") && n == 3 && d) {
            d->range_mm = (uint16_t)strtoul(w[2], NULL, 10);
        } else if (!strcmp(w[0], "pwm") && n == 5 && d && !strcmp(w[3], "=")) {
            unsigned steps = i2c_emu_pca9685_high_steps(d, (unsigned)strtoul(w[2], NULL, 10));
            if (steps != strtoul(w[4], NULL, 10))
                fail_msg("%s:%d: %s: the output is high %u steps", name, lineno, text, steps);
        } else {
            fail_msg("%s:%d: %s: not a script line (or no such chip)", name, lineno, text);
        }
        run++;
    }
    fclose(f);
    assert_true(run > 10);
    print_message("replayed %d lines of %s\n", run, name);
}

static void test_script_pca9685(void **state)
{
    (void)state;
    replay_script("pca9685_transactions.txt");
}

static void test_script_mpu(void **state)
{
    (void)state;
    replay_script("mpu_transactions.txt");
}

static void test_script_vl53l0x(void **state)
{
    (void)state;
    replay_script("vl53l0x_transactions.txt");
}

int fw_test_drivers(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pca_init),
        cmocka_unit_test(test_pca_pulse_registers),
        cmocka_unit_test(test_pca_missing),
        cmocka_unit_test(test_mpu_detect),
        cmocka_unit_test(test_mpu_who_mismatch),
        cmocka_unit_test(test_mpu_missing),
        cmocka_unit_test(test_mpu_reset_wait),
        cmocka_unit_test(test_mpu_burst),
        cmocka_unit_test(test_ak8963),
        cmocka_unit_test(test_vl53l0x),
        cmocka_unit_test(test_bus_faults),
        cmocka_unit_test(test_vectors_mpu),
        cmocka_unit_test(test_vectors_pca),
        cmocka_unit_test(test_script_pca9685),
        cmocka_unit_test(test_script_mpu),
        cmocka_unit_test(test_script_vl53l0x),
    };
    return cmocka_run_group_tests_name("firmware drivers", tests, NULL, NULL);
}
