/*
 * fw_devices.c - the chips: bring-up with the fix for each failure, and
 * the loop's I2C calls with retries.
 */
#include "fw_devices.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "fw_log.h"

/* Why mpu_init failed (rc), with the fix, into out. */
static void imu_problem(fw_devices *d, const nl_imu_cfg *imu_cfg,
                        const char *imu_path, int rc, char *out, size_t n)
{
    const mpu *m = &d->imu;
    uint8_t who = 0;
    uint16_t a = imu_cfg->address ? imu_cfg->address : MPU_ADDR_LOW;
    if (rc == -ENODEV) {
        i2c_read_u8(&d->bus.bus, a, MPU_REG_WHO_AM_I, &who);
        snprintf(out, n, "WHO_AM_I = 0x%02x is not the %s expected; fix: set "
                 "[imu] type in %.300s (auto, mpu6050, mpu6500, mpu9250) or "
                 "check the part", who, nl_imu_type_name(imu_cfg->type),
                 imu_path);
    } else if (rc == -ETIMEDOUT) {
        snprintf(out, n, "still in reset %u ms after DEVICE_RESET "
                 "(PWR_MGMT_1 = 0x%02x); fix: power-cycle the IMU (its "
                 "3.3 V) and check its supply and ground; a chip that never "
                 "leaves reset is faulty", MPU_RESET_WAIT_US / 1000u,
                 m->pwr_mgmt_1);
    } else if (rc == -EIO && m->pwr_read) {
        snprintf(out, n, "did not wake up: PWR_MGMT_1 = 0x%02x after writing "
                 "0x%02x (%s), so it would read all zeros; fix: power-cycle "
                 "the IMU and check its 3.3 V supply (a brown-out puts it "
                 "back to sleep), then restart", m->pwr_mgmt_1,
                 MPU_PWR1_CLKSEL_PLL_XGYRO,
                 m->pwr_mgmt_1 & MPU_PWR1_BIT_SLEEP ? "SLEEP still set" :
                 "another clock");
    } else {
        snprintf(out, n, "%s; fix: check its wiring (SDA, SCL, 3.3 V, GND, "
                 "AD0 sets 0x68/0x69) and [imu] address", strerror(-rc));
    }
}

/* The MPU-9250's AK8963, if there is one: the heading then uses it. */
static void open_mag(fw_devices *d, const nl_imu_cfg *imu_cfg)
{
    int rc;
    d->have_mag = 0;
    if (d->imu.type != NL_IMU_TYPE_MPU9250) {
        fw_log(FW_LOG_INFO, "heading: gyro only (an %s has no magnetometer)",
               nl_imu_type_name(d->imu.type));
        return;
    }
    if (!(imu_cfg->mag_gain > 0.0)) {
        fw_log(FW_LOG_INFO, "heading: gyro only ([imu] mag_gain = 0)");
        return;
    }
    rc = ak8963_init(&d->mag, &d->bus.bus, d->imu.addr);
    if (rc < 0) {
        fw_log(FW_LOG_WARN, "heading: gyro only: no AK8963 magnetometer at "
               "0x%02x behind the MPU-9250's bypass (%s%s)", NL_AK8963_ADDRESS,
               rc == -ENODEV ? "WIA is not 0x48: " : "", strerror(-rc));
        return;
    }
    d->have_mag = 1;
    fw_log(FW_LOG_INFO, "heading: gyro + AK8963 magnetometer (ASA %u %u %u, "
           "mag_gain %.3g /s, offsets %.1f %.1f %.1f uT%s)", d->mag.asa[0],
           d->mag.asa[1], d->mag.asa[2], imu_cfg->mag_gain,
           imu_cfg->mag_offset[0], imu_cfg->mag_offset[1],
           imu_cfg->mag_offset[2],
           imu_cfg->mag_offset[0] == 0.0 && imu_cfg->mag_offset[1] == 0.0 &&
           imu_cfg->mag_offset[2] == 0.0 ? "; not calibrated: run needsbot "
           "mag-cal" : "");
}

int fw_devices_open(fw_devices *d, const fw_config *cfg,
                    const nl_imu_cfg *imu_cfg, double control_hz,
                    i2c_emu *emu, char *err, size_t errlen)
{
    char why[FW_ERR_MAX * 2];
    int rc;
    memset(d, 0, sizeof *d);
    d->retries = cfg->i2c_retries;
    if ((rc = fw_bus_open(&d->bus, cfg, imu_cfg->address, emu, err,
                          errlen)) < 0)
        return rc;
    rc = pca9685_init(&d->pwm, &d->bus.bus, cfg->pca9685_address,
                      cfg->pca9685_osc_hz, control_hz);
    if (rc < 0) {
        snprintf(err, errlen, "PCA9685 at 0x%02x on %s: %s; fix: check its "
                 "wiring (SDA GPIO2, SCL GPIO3, VCC 3.3 V, GND) and [bus] "
                 "pca9685_address (i2cdetect -y 1)", cfg->pca9685_address,
                 d->bus.bus.name, strerror(-rc));
        return rc;
    }
    fw_log(FW_LOG_INFO, "PCA9685 at 0x%02x: prescale %u, %.2f Hz",
           d->pwm.addr, (unsigned)d->pwm.grid.prescale, d->pwm.grid.frame_hz);
    rc = mpu_init(&d->imu, &d->bus.bus, imu_cfg);
    if (rc < 0) {
        imu_problem(d, imu_cfg, cfg->imu, rc, why, sizeof why);
        snprintf(err, errlen, "IMU on %s: %s", d->bus.bus.name, why);
        return rc;
    }
    fw_log(FW_LOG_INFO, "IMU %s (WHO_AM_I 0x%02x) at 0x%02x, +-%u g, "
           "+-%u dps, DLPF %u Hz", nl_imu_type_name(d->imu.type),
           d->imu.who_am_i, d->imu.addr, imu_cfg->accel_range_g,
           imu_cfg->gyro_range_dps, imu_cfg->dlpf_hz);
    open_mag(d, imu_cfg);
    if (!cfg->range_sensor)
        return 0;
    rc = vl53l0x_probe(&d->range, &d->bus.bus, cfg->range_address);
    if (rc < 0 && cfg->growth_source == FW_GROWTH_RANGE) {
        snprintf(err, errlen, "range sensor at 0x%02x: %s; fix: wire the "
                 "VL53L0X or set [learn] growth_source = estimate",
                 cfg->range_address, strerror(-rc));
        return rc;
    }
    if (rc < 0) {
        fw_log(FW_LOG_WARN, "range sensor at 0x%02x: %s; going on without it",
               cfg->range_address, strerror(-rc));
        return 0;
    }
    d->have_range = 1;
    vl53l0x_start(&d->range);
    return 0;
}

void fw_devices_close(fw_devices *d)
{
    fw_bus_close(&d->bus);
}

/* The loop's I2C calls as fw_bus_retry's operations. */
typedef struct imu_read {
    fw_devices *d;
    int16_t *counts;
} imu_read;

static int read_imu_once(void *arg)
{
    imu_read *r = arg;
    return mpu_read(&r->d->imu, r->counts);
}

int fw_devices_read_imu(fw_devices *d, int16_t counts[6])
{
    imu_read r;
    r.d = d;
    r.counts = counts;
    return fw_bus_retry(d->retries, read_imu_once, &r);
}

typedef struct pulse_write {
    fw_devices *d;
    uint16_t mask;
    const uint16_t *counts;
} pulse_write;

static int write_pulses_once(void *arg)
{
    pulse_write *w = arg;
    return pca9685_set_counts(&w->d->pwm, w->mask, w->counts);
}

int fw_devices_write_pulses(fw_devices *d, uint16_t mask,
                            const uint16_t counts[PCA9685_CHANNELS])
{
    pulse_write w;
    w.d = d;
    w.mask = mask;
    w.counts = counts;
    return fw_bus_retry(d->retries, write_pulses_once, &w);
}

static int pwm_off_once(void *arg)
{
    return pca9685_all_off(&((fw_devices *)arg)->pwm);
}

int fw_devices_pwm_off(fw_devices *d)
{
    return fw_bus_retry(d->retries, pwm_off_once, d);
}

void fw_devices_poll_range(fw_devices *d, nl_ctl_raw *raw)
{
    unsigned mm;
    int rc;
    raw->range = NL_CTL_RANGE_NONE;
    if (!d->have_range)
        return;
    rc = vl53l0x_poll(&d->range, &mm);
    if (rc == 0) {
        if (mm < VL53L0X_OUT_OF_RANGE_MM) {
            raw->range = NL_CTL_RANGE_NEW;
            raw->range_mm = mm;
        }
        vl53l0x_start(&d->range);
    } else if (rc != -EAGAIN) {
        fw_log(FW_LOG_WARN, "range sensor: %s; using the estimate from "
               "now on", strerror(-rc));
        d->have_range = 0;
        raw->range = NL_CTL_RANGE_LOST;
    }
}

void fw_devices_poll_mag(fw_devices *d, nl_ctl_raw *raw)
{
    int rc;
    raw->mag_state = NL_CTL_MAG_NONE;
    if (!d->have_mag)
        return;
    rc = ak8963_read(&d->mag, raw->mag);
    if (rc > 0) {
        raw->mag_state = NL_CTL_MAG_NEW;
    } else if (rc < 0) {
        fw_log(FW_LOG_WARN, "magnetometer: %s; heading from the gyro only "
               "from now on", strerror(-rc));
        d->have_mag = 0;
    }
}
