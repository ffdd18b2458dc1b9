/*
 * fw_devices.h - the robot's chips on the configured bus: bring-up (each
 * failure named with the chip, the bus and the fix) and the I2C calls the
 * loop makes every tick, each through fw_bus_retry ([loop] i2c_retries
 * more tries in a row before it counts as a failure).
 *
 *   PCA9685   the servo board: frames at robot.ini control_hz, every
 *             channel off until the loop writes pulse counts
 *   MPU-6050 / 6500 / 9250   the IMU: reset, woken, its ranges set
 *             (mpu_init); a burst of its six sample registers every tick
 *   AK8963    the MPU-9250's magnetometer, optional: looked for behind
 *             the MPU's bypass when WHO_AM_I says MPU-9250; read every
 *             tick; absent or failing: the heading is the gyro's (logged)
 *   VL53L0X   optional ([bus] range_sensor): single shots, polled every
 *             tick; it is not retried and its failure is no stop: the
 *             progress falls back to the estimate (nl_ctl.h)
 */
#ifndef FW_DEVICES_H
#define FW_DEVICES_H

#include <stddef.h>
#include <stdint.h>

#include "fw_bus.h"
#include "fw_config.h"
#include "ak8963.h"
#include "mpu.h"
#include "nl_ctl.h"
#include "pca9685.h"
#include "vl53l0x.h"

typedef struct fw_devices {
    fw_bus bus;
    pca9685 pwm;
    mpu imu;
    vl53l0x range;
    int have_range;           /* the range sensor answers and is polled */
    ak8963 mag;               /* the MPU-9250's magnetometer */
    int have_mag;             /* it answered at the bring-up and is read */
    unsigned retries;         /* [loop] i2c_retries */
} fw_devices;

/* Open the bus of cfg (or the caller's emulated bus emu, see fw_bus_open)
 * and bring up the PCA9685 (frames at control_hz, PWM off), the IMU with
 * imu_cfg (cfg->imu names its file in messages) and, with [bus]
 * range_sensor, the VL53L0X (missing: a warning, unless the growth need
 * takes its progress from it).  0, or a negative errno with err naming the
 * chip, the bus and the fix: -ENXIO nothing answers, -ENODEV another part,
 * the IMU's -ETIMEDOUT (still in reset) and -EIO (did not wake up), the
 * bus's errors.  fw_devices_close undoes a partial bring-up too. */
int fw_devices_open(fw_devices *d, const fw_config *cfg,
                    const nl_imu_cfg *imu_cfg, double control_hz,
                    i2c_emu *emu, char *err, size_t errlen);

/* The magnetometer's latest sample into raw (mag_state NL_CTL_MAG_NEW
 * and mag, or NL_CTL_MAG_NONE: no new sample, no magnetometer).  A failed
 * read is no stop: a warning, and the heading is the gyro's from then on. */
void fw_devices_poll_mag(fw_devices *d, nl_ctl_raw *raw);

/* Close the bus (the chips keep their last state: the loop turns the PWM
 * off before). */
void fw_devices_close(fw_devices *d);

/* The IMU's six sample registers (accel x y z, gyro x y z counts) into
 * counts.  0 or the last try's negative errno. */
int fw_devices_read_imu(fw_devices *d, int16_t counts[6]);

/* Pulse counts for the channels in mask (pca9685_set_counts: one
 * auto-increment write).  0 or the last try's negative errno. */
int fw_devices_write_pulses(fw_devices *d, uint16_t mask,
                            const uint16_t counts[PCA9685_CHANNELS]);

/* Every PWM output off (servos limp).  0 or the last try's negative
 * errno. */
int fw_devices_pwm_off(fw_devices *d);

/* This tick's range reading into raw->range / raw->range_mm
 * (NL_CTL_RANGE_NONE without a new one; NL_CTL_RANGE_LOST once, with a
 * warning, when the sensor fails: it is not polled again). */
void fw_devices_poll_range(fw_devices *d, nl_ctl_raw *raw);

#endif /* FW_DEVICES_H */
