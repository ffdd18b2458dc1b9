/*
 * ak8963.h - the AK8963 magnetometer inside the MPU-9250, reached through
 * the MPU's I2C bypass (the host talks to it directly at 0x0C).
 * AK8963 datasheet (AKM MS1356-E-02): registers 8.3, fuse ROM 8.3.11;
 * MPU-9250 register map rev 1.6: INT_PIN_CFG 4.15, USER_CTRL 4.29.
 * The counts go to the controller as they are (nl_ctl_raw.mag); their
 * scale, axes and tilt compensation are shared/nl_imu.h's.
 */
#ifndef FW_AK8963_H
#define FW_AK8963_H

#include <stdint.h>

#include "i2c.h"
#include "nl_imu.h"

#define AK8963_REG_WIA 0x00        /* device ID: NL_AK8963_WIA (0x48) */
#define AK8963_REG_ST1 0x02        /* bit 0 DRDY: a new sample */
#define AK8963_REG_HXL 0x03        /* HX HY HZ, little-endian, 0x03..0x08 */
#define AK8963_REG_ST2 0x09        /* bit 3 HOFL: overflow; read ends a sample */
#define AK8963_REG_CNTL1 0x0A      /* bits 3:0 MODE, bit 4 BIT (1: 16-bit) */
#define AK8963_REG_ASAX 0x10       /* fuse ROM: ASAX ASAY ASAZ */
#define AK8963_ST1_DRDY 0x01
#define AK8963_ST2_HOFL 0x08
#define AK8963_MODE_POWER_DOWN 0x00
#define AK8963_MODE_FUSE_ROM 0x0F
/* 16-bit output, continuous measurement mode 2 (100 Hz): a new sample
 * every 10 ms, two per 20 ms control tick. */
#define AK8963_MODE_CONT_100HZ_16BIT 0x16
/* ST1 .. ST2: the 8 bytes one read takes (ST2 must be read to release
 * the data registers, datasheet 8.3.3). */
#define AK8963_READ_LEN 8

/* MPU-9250 registers that open the bypass. */
#define MPU_REG_INT_PIN_CFG 0x37
#define MPU_INT_PIN_CFG_BYPASS_EN 0x02
#define MPU_REG_USER_CTRL 0x6A
#define MPU_USER_CTRL_I2C_MST_EN 0x20

/* Waits (us): the datasheet asks for 100 us after a power-down before
 * another mode (8.3.6, "wait at least 100 us"). */
#ifndef AK8963_MODE_WAIT_US
#define AK8963_MODE_WAIT_US 100u
#endif

typedef struct ak8963 {
    i2c_bus *bus;             /* not owned */
    uint8_t wia;              /* what WIA read */
    uint8_t asa[3];           /* the fuse ROM's sensitivity adjustments */
    double scale[3];          /* uT per count by axis (nl_imu_mag_scale) */
} ak8963;

/* Open the MPU-9250's bypass (USER_CTRL I2C_MST_EN off, INT_PIN_CFG
 * BYPASS_EN on, on the MPU at mpu_addr), check WIA at NL_AK8963_ADDRESS,
 * read the fuse ROM's ASA and start 16-bit continuous measurement at
 * 100 Hz.  0, or a negative errno: -ENXIO (nothing at 0x0C: an MPU-6500
 * sold as a 9250, or the bypass is not open), -ENODEV (WIA is not 0x48),
 * or the bus's. */
int ak8963_init(ak8963 *a, i2c_bus *bus, uint16_t mpu_addr);

/* The latest sample: 1 and HX HY HZ into counts when ST1 says one is
 * ready and ST2 no overflow (a magnet near the robot), 0 when there is
 * none, or a negative errno of the bus. */
int ak8963_read(ak8963 *a, int16_t counts[3]);

#endif /* FW_AK8963_H */
