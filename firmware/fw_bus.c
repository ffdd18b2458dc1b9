/*
 * fw_bus.c - the configured bus, the built-in emulated robot, the retry.
 */
#include "fw_bus.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mpu.h"

/* The built-in robot's VL53L0X sees a wall 1.5 m ahead (the emulated
 * robot does not walk: it stays there). */
#define BUILTIN_RANGE_MM 1500u

/* Seed of the built-in MPU's noise (any fixed value: runs repeat). */
#define BUILTIN_NOISE_SEED 0x6d707531u

static void builtin_robot(i2c_emu *e, const fw_config *cfg,
                          uint16_t imu_address)
{
    static const double level[3] = {0.0, 0.0, MPU_G}, still[3] = {0, 0, 0};
    i2c_emu_dev *d;
    i2c_emu_init(e);
    i2c_emu_add(e, I2C_EMU_PCA9685, cfg->pca9685_address);
    d = i2c_emu_add_mpu(e, imu_address ? imu_address : MPU_ADDR_LOW,
                        (uint8_t)nl_imu_who_am_i(NL_IMU_TYPE_MPU6050));
    /* A level, still body (encoded at the ranges the driver sets). */
    i2c_emu_mpu_set_si(d, level, still);
    i2c_emu_mpu_set_noise(d, FW_BUS_EMU_NOISE_COUNTS, BUILTIN_NOISE_SEED);
    if (cfg->range_sensor) {
        d = i2c_emu_add(e, I2C_EMU_VL53L0X, cfg->range_address);
        d->range_mm = BUILTIN_RANGE_MM;
    }
}

int fw_bus_open(fw_bus *b, const fw_config *cfg, uint16_t imu_address,
                i2c_emu *emu, char *err, size_t errlen)
{
    int rc = 0;
    memset(b, 0, sizeof *b);
    if (emu) {
        i2c_emu_bus(emu, &b->bus);
        b->emu = emu;
    } else if (!strcmp(cfg->i2c, "emu")) {
        b->emu = malloc(sizeof *b->emu);
        if (!b->emu) {
            snprintf(err, errlen, "the built-in emulated robot: out of memory");
            return -ENOMEM;
        }
        b->emu_owned = 1;
        builtin_robot(b->emu, cfg, imu_address);
        i2c_emu_bus(b->emu, &b->bus);
    } else if (!strcmp(cfg->i2c, "stdio")) {
        rc = i2c_pipe_open(&b->bus, 0, 1, 0);
    } else if (!strncmp(cfg->i2c, "unix:", 5)) {
        rc = i2c_pipe_connect(&b->bus, cfg->i2c + 5);
    } else {
        rc = i2c_linux_open(&b->bus, cfg->i2c);
    }
    if (rc < 0)
        snprintf(err, errlen, "cannot open I2C bus %s: %s; fix: %s",
                 cfg->i2c, strerror(-rc),
                 rc == -ENOENT ? "enable I2C (sudo raspi-config nonint "
                 "do_i2c 0) and check [bus] i2c" :
                 rc == -EACCES ? "run as root or add the user to group i2c" :
                 "check [bus] i2c and that the SITL bridge is running");
    return rc;
}

int fw_bus_is_simulated(const fw_config *cfg, const i2c_emu *emu)
{
    return emu || !strcmp(cfg->i2c, "emu") || !strcmp(cfg->i2c, "stdio") ||
           !strncmp(cfg->i2c, "unix:", 5);
}

void fw_bus_close(fw_bus *b)
{
    i2c_close(&b->bus);
    if (b->emu_owned)
        free(b->emu);
    b->emu = NULL;
    b->emu_owned = 0;
}

int fw_bus_retry(unsigned retries, fw_bus_op op, void *arg)
{
    unsigned i;
    int rc = -EIO;
    for (i = 0; i <= retries; i++)
        if ((rc = op(arg)) == 0)
            return 0;
    return rc;
}

void fw_bus_bridge_problem(const fw_bus *b, int rc, char *out, size_t n)
{
    const char *name = b->bus.name;
    if (rc == -ETIMEDOUT)
        snprintf(out, n, "the bridge on %s did not answer within %g s (it "
                 "went silent without closing the connection); fix: check "
                 "that the bridge process (needsbot sitl) is "
                 "running and not stuck, then start both again",
                 name, i2c_pipe_timeout(&b->bus) / 1000.0);
    else if (rc == -EPIPE)
        snprintf(out, n, "the bridge on %s closed the connection; fix: see "
                 "the bridge's output for why it ended", name);
    else if (rc == -EPROTO)
        snprintf(out, n, "the bridge on %s answered out of protocol "
                 "(needsbot-sitl 1); fix: run the bridge of this checkout",
                 name);
    else
        snprintf(out, n, "the bridge on %s: %s; fix: check the bridge "
                 "process and [bus] i2c", name, strerror(-rc));
}
