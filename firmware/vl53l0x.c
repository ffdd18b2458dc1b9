/*
 * vl53l0x.c - VL53L0X presence and single-shot ranging.
 */
#include "vl53l0x.h"

#include <errno.h>
#include <string.h>

int vl53l0x_probe(vl53l0x *v, i2c_bus *bus, uint16_t addr)
{
    uint8_t id = 0;
    int rc;
    if (!v || !bus)
        return -EINVAL;
    memset(v, 0, sizeof *v);
    v->bus = bus;
    v->addr = addr;
    rc = i2c_read_u8(bus, addr, VL53L0X_REG_IDENTIFICATION_MODEL_ID, &id);
    if (rc < 0)
        return rc;
    return id == VL53L0X_MODEL_ID ? 0 : -ENODEV;
}

int vl53l0x_start(vl53l0x *v)
{
    int rc = i2c_write_u8(v->bus, v->addr, VL53L0X_REG_SYSRANGE_START,
                          VL53L0X_SYSRANGE_BIT_START);
    if (rc == 0)
        v->pending = 1;
    return rc;
}

int vl53l0x_poll(vl53l0x *v, unsigned *mm)
{
    uint8_t st = 0, r[2];
    int rc;
    if (!v->pending)
        return -EAGAIN;
    rc = i2c_read_u8(v->bus, v->addr, VL53L0X_REG_RESULT_INTERRUPT_STATUS, &st);
    if (rc < 0)
        return rc;
    if ((st & VL53L0X_INT_STATUS_MASK) == 0)
        return -EAGAIN;
    rc = i2c_read_reg(v->bus, v->addr,
                      VL53L0X_REG_RESULT_RANGE_STATUS + VL53L0X_RANGE_OFFSET,
                      r, 2);
    if (rc < 0)
        return rc;
    *mm = (unsigned)r[0] << 8 | r[1];
    v->pending = 0;
    return i2c_write_u8(v->bus, v->addr, VL53L0X_REG_SYSTEM_INTERRUPT_CLEAR, 1);
}
