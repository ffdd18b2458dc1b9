/*
 * ak8963.c - the MPU-9250's magnetometer; see ak8963.h.
 */
#include "ak8963.h"

#include <errno.h>
#include <string.h>

static int16_t le16(const uint8_t *p)
{
    return (int16_t)(uint16_t)((unsigned)p[1] << 8 | p[0]);
}

/* CNTL1 = mode, then the wait a mode change needs. */
static int set_mode(ak8963 *a, uint8_t mode)
{
    int rc = i2c_write_u8(a->bus, NL_AK8963_ADDRESS, AK8963_REG_CNTL1, mode);
    return rc < 0 ? rc : i2c_delay_us(a->bus, AK8963_MODE_WAIT_US);
}

int ak8963_init(ak8963 *a, i2c_bus *bus, uint16_t mpu_addr)
{
    uint8_t user = 0;
    int rc;
    if (!a || !bus)
        return -EINVAL;
    memset(a, 0, sizeof *a);
    a->bus = bus;
    /* The MPU's own I2C master off (it would drive the aux bus), the
     * bypass on: the AK8963 then sits on the host's bus. */
    if ((rc = i2c_read_u8(bus, mpu_addr, MPU_REG_USER_CTRL, &user)) < 0 ||
        (rc = i2c_write_u8(bus, mpu_addr, MPU_REG_USER_CTRL,
                           (uint8_t)(user & ~MPU_USER_CTRL_I2C_MST_EN))) < 0 ||
        (rc = i2c_write_u8(bus, mpu_addr, MPU_REG_INT_PIN_CFG,
                           MPU_INT_PIN_CFG_BYPASS_EN)) < 0)
        return rc;
    if ((rc = i2c_read_u8(bus, NL_AK8963_ADDRESS, AK8963_REG_WIA, &a->wia)) < 0)
        return rc;
    if (a->wia != NL_AK8963_WIA)
        return -ENODEV;
    /* The fuse ROM is readable in its own mode, entered from power-down
     * (datasheet 8.3.6, 8.3.11). */
    if ((rc = set_mode(a, AK8963_MODE_POWER_DOWN)) < 0 ||
        (rc = set_mode(a, AK8963_MODE_FUSE_ROM)) < 0 ||
        (rc = i2c_read_reg(bus, NL_AK8963_ADDRESS, AK8963_REG_ASAX, a->asa, 3)) < 0 ||
        (rc = set_mode(a, AK8963_MODE_POWER_DOWN)) < 0 ||
        (rc = set_mode(a, AK8963_MODE_CONT_100HZ_16BIT)) < 0)
        return rc;
    nl_imu_mag_scale(a->asa, a->scale);
    return 0;
}

int ak8963_read(ak8963 *a, int16_t counts[3])
{
    uint8_t raw[AK8963_READ_LEN];
    int rc, i;
    if (!a || !counts)
        return -EINVAL;
    rc = i2c_read_reg(a->bus, NL_AK8963_ADDRESS, AK8963_REG_ST1, raw, sizeof raw);
    if (rc < 0)
        return rc;
    if (!(raw[0] & AK8963_ST1_DRDY) || (raw[7] & AK8963_ST2_HOFL))
        return 0;
    for (i = 0; i < 3; i++)
        counts[i] = le16(raw + 1 + 2 * i);
    return 1;
}
