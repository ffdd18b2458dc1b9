/*
 * i2c_emu.c - register-level device models behind the i2c.h interface.
 */
#include "i2c_emu.h"

#include "nl_imu.h"
#include "nl_servo.h"

#include <errno.h>
#include <math.h>
#include <string.h>

/* Register addresses the models act on (datasheet numbers; the drivers
 * have their own named copies, kept apart on purpose so that a wrong
 * driver constant is caught by a test rather than shared). */
#define PCA_MODE1 0x00
#define PCA_MODE1_BIT_RESTART 0x80
#define PCA_MODE1_BIT_AI 0x20
#define PCA_MODE1_BIT_SLEEP 0x10
#define PCA_MODE1_BIT_SUB1 0x08      /* SUB2 0x04, SUB3 0x02: SUB1 >> n */
#define PCA_MODE1_BIT_ALLCALL 0x01
#define PCA_SUBADR1 0x02             /* SUBADR2 0x03, SUBADR3 0x04 */
#define PCA_ALLCALLADR 0x05
#define PCA_LED0 0x06
#define PCA_LED_END 0x46             /* LED15_OFF_H + 1 */
#define PCA_LED_BIT_FULL 0x10        /* LEDn_ON_H / LEDn_OFF_H bit 4 */
#define PCA_ALL_LED 0xFA
#define PCA_PRESCALE 0xFE
#define PCA_PRESCALE_MIN 3           /* "the hardware forces a minimum of 3" */
#define MPU_SMPLRT_DIV 0x19
#define MPU_CONFIG 0x1A
#define MPU_WHO 0x75
#define MPU_PWR1 0x6B
#define MPU_PWR1_BIT_RESET 0x80          /* DEVICE_RESET, register map 4.28 */
#define MPU_PWR1_BIT_SLEEP 0x40          /* SLEEP: PWR_MGMT_1's reset value */
#define MPU_ACCEL_CONFIG 0x1C
#define MPU_GYRO_CONFIG 0x1B
#define MPU_DATA 0x3B
#define MPU_DATA_LEN 14              /* accel xyz, temp, gyro xyz: 0x3B..0x48 */
#define MPU_INT_PIN_CFG 0x37
#define MPU_BYPASS_EN 0x02
#define AK_WIA 0x00
#define AK_ST1 0x02
#define AK_HXL 0x03
#define AK_ST2 0x09
#define AK_CNTL1 0x0A
#define AK_ASA 0x10
#define AK_MODE_FUSE 0x0F
#define VL_SYSRANGE_START 0x00
#define VL_INT_CLEAR 0x0B
#define VL_INT_STATUS 0x13
#define VL_RANGE_STATUS 0x14

static void reset_regs(i2c_emu_dev *d)
{
    memset(d->regs, 0, sizeof d->regs);
    d->ptr = 0;
    switch (d->kind) {
    case I2C_EMU_PCA9685:
        d->regs[PCA_MODE1] = 0x11;   /* SLEEP | ALLCALL (datasheet 7.3.1) */
        d->regs[0x01] = 0x04;        /* MODE2: OUTDRV */
        d->regs[PCA_SUBADR1] = 0xE2; /* 7.3.6: I2C addresses 0x71, 0x72, */
        d->regs[PCA_SUBADR1 + 1] = 0xE4; /* 0x74 in bits 7:1 */
        d->regs[PCA_SUBADR1 + 2] = 0xE8;
        d->regs[PCA_ALLCALLADR] = 0xE0;  /* 7.3.7: the all-call 0x70 */
        d->regs[PCA_PRESCALE] = 0x1E;/* 200 Hz with the 25 MHz oscillator */
        {
            unsigned ch;             /* LEDn_OFF_H bit 4: full off at reset */
            for (ch = 0; ch < 16; ch++)
                d->regs[PCA_LED0 + 4 * ch + 3] = 0x10;
            d->regs[PCA_ALL_LED + 3] = 0x10;
        }
        break;
    case I2C_EMU_MPU:
        d->regs[MPU_WHO] = d->who_am_i;
        d->regs[MPU_PWR1] = MPU_PWR1_BIT_SLEEP; /* asleep after power-on */
        d->mpu_next_us = 0;          /* the first sample once awake */
        break;
    case I2C_EMU_AK8963:
        d->regs[AK_WIA] = NL_AK8963_WIA;
        d->mag_next_us = 0;
        break;
    case I2C_EMU_VL53L0X:
        d->regs[0xC0] = 0xEE;        /* IDENTIFICATION_MODEL_ID */
        d->regs[0xC1] = 0xAA;
        d->regs[0xC2] = 0x10;        /* IDENTIFICATION_REVISION_ID */
        break;
    default:
        break;
    }
}

void i2c_emu_init(i2c_emu *e)
{
    memset(e, 0, sizeof *e);
    e->fail_after = -1;
    e->fail_count = -1;
    e->fail_errno = EIO;
}

i2c_emu_dev *i2c_emu_add(i2c_emu *e, int kind, uint16_t addr)
{
    i2c_emu_dev *d;
    if (e->ndev >= I2C_EMU_DEVS_MAX)
        return NULL;
    d = &e->dev[e->ndev++];
    memset(d, 0, sizeof *d);
    d->emu = e;
    d->addr = addr;
    d->kind = kind;
    d->present = 1;
    d->who_am_i = 0x68;
    d->range_mm = 8190;              /* VL53L0X "out of range" reading */
    d->reset_us = I2C_EMU_MPU_RESET_US;
    reset_regs(d);
    return d;
}

i2c_emu_dev *i2c_emu_add_mpu(i2c_emu *e, uint16_t addr, uint8_t who_am_i)
{
    i2c_emu_dev *d = i2c_emu_add(e, I2C_EMU_MPU, addr);
    if (d) {
        d->who_am_i = who_am_i;
        reset_regs(d);
    }
    return d;
}

i2c_emu_dev *i2c_emu_add_ak8963(i2c_emu *e, i2c_emu_dev *mpu)
{
    i2c_emu_dev *d;
    if (!mpu || !(d = i2c_emu_add(e, I2C_EMU_AK8963, NL_AK8963_ADDRESS)))
        return NULL;
    d->host = mpu;
    return d;
}

void i2c_emu_ak8963_set_field(i2c_emu_dev *d, const double field_ut[3])
{
    int i;
    nl_imu_mag_to_counts(field_ut, d->mag_counts);
    d->mag_overflow = 0;
    for (i = 0; i < 3; i++)
        if (d->mag_counts[i] == 32760 || d->mag_counts[i] == -32760)
            d->mag_overflow = 1;
}

/* AK8963: the sample period of a continuous mode (us), 0 for none. */
static uint64_t ak_period_us(const i2c_emu_dev *d)
{
    switch (d->regs[AK_CNTL1] & 0x0F) {
    case 0x02: return 125000u;       /* mode 1: 8 Hz */
    case 0x06: return 10000u;        /* mode 2: 100 Hz */
    default: return 0;
    }
}

/* AK8963: the first read of a period takes a sample. */
static void ak_latch(i2c_emu_dev *d, uint64_t now_us)
{
    uint64_t period = ak_period_us(d);
    int i;
    if (!period || now_us < d->mag_next_us)
        return;
    for (i = 0; i < 3; i++) {
        d->regs[AK_HXL + 2 * i] = (uint8_t)((uint16_t)d->mag_counts[i] & 0xff);
        d->regs[AK_HXL + 2 * i + 1] = (uint8_t)((uint16_t)d->mag_counts[i] >> 8);
    }
    d->regs[AK_ST1] |= 0x01;
    d->regs[AK_ST2] = d->mag_overflow ? 0x18 : 0x10;   /* BITM: 16-bit */
    d->mag_next_us = now_us / period * period + period;
}

i2c_emu_dev *i2c_emu_find(i2c_emu *e, uint16_t addr)
{
    unsigned i;
    for (i = 0; i < e->ndev; i++)
        if (e->dev[i].addr == addr)
            return &e->dev[i];
    return NULL;
}

/* PCA9685: a channel runs when its full-off bit is clear. */
static int pca_any_running(const i2c_emu_dev *d)
{
    unsigned ch;
    for (ch = 0; ch < 16; ch++)
        if (!(d->regs[PCA_LED0 + 4 * ch + 3] & PCA_LED_BIT_FULL))
            return 1;
    return 0;
}

/* PCA9685: MODE1 after writing v (datasheet 7.3.1.1).  RESTART is set by
 * the chip when it goes to sleep with channels running; a written 1 clears
 * it (restarting the channels) only while the chip is awake and stays so
 * (SLEEP must be clear before RESTART is written); a written 0 leaves it
 * as it is. */
static uint8_t pca_mode1(const i2c_emu_dev *d, uint8_t v)
{
    uint8_t old = d->regs[PCA_MODE1];
    uint8_t restart = old & PCA_MODE1_BIT_RESTART;
    if ((v & PCA_MODE1_BIT_SLEEP) && !(old & PCA_MODE1_BIT_SLEEP) && pca_any_running(d))
        restart = PCA_MODE1_BIT_RESTART;
    else if ((v & PCA_MODE1_BIT_RESTART) && !(v & PCA_MODE1_BIT_SLEEP) &&
             !(old & PCA_MODE1_BIT_SLEEP))
        restart = 0;
    return (uint8_t)((v & ~PCA_MODE1_BIT_RESTART) | restart);
}

/* One register byte written through the pointer at bus time now_us. */
static void dev_write(i2c_emu_dev *d, uint8_t reg, uint8_t v, uint64_t now_us)
{
    d->reg_writes++;
    switch (d->kind) {
    case I2C_EMU_PCA9685:
        if (reg == PCA_PRESCALE) {
            if (!(d->regs[PCA_MODE1] & PCA_MODE1_BIT_SLEEP)) {
                d->prescale_blocked++;
                return;
            }
            d->regs[reg] = v < PCA_PRESCALE_MIN ? PCA_PRESCALE_MIN : v;
            return;
        }
        if (reg == PCA_MODE1) {
            d->regs[reg] = pca_mode1(d, v);
            return;
        }
        if (reg >= PCA_SUBADR1 && reg <= PCA_ALLCALLADR) {
            d->regs[reg] = v & 0xFE; /* 7.3.6, 7.3.7: bit 0 reads 0 */
            return;
        }
        if (reg >= PCA_ALL_LED && reg < PCA_ALL_LED + 4) {
            unsigned ch;             /* ALL_LED_* writes every channel */
            for (ch = 0; ch < 16; ch++)
                d->regs[PCA_LED0 + 4 * ch + (reg - PCA_ALL_LED)] = v;
            return;                  /* and reads back 0 */
        }
        d->regs[reg] = v;
        break;
    case I2C_EMU_MPU:
        if (d->in_reset) {
            d->writes_in_reset++;    /* busy resetting: the write is lost */
            return;
        }
        if (reg == MPU_WHO)
            return;                  /* read-only */
        if (reg == MPU_PWR1 && (v & MPU_PWR1_BIT_RESET)) {
            reset_regs(d);           /* DEVICE_RESET: defaults, after a while */
            d->regs[MPU_PWR1] = MPU_PWR1_BIT_RESET | MPU_PWR1_BIT_SLEEP;
            d->in_reset = d->reset_us > 0;
            d->reset_done_us = now_us + d->reset_us;
            if (!d->in_reset)
                d->regs[MPU_PWR1] = MPU_PWR1_BIT_SLEEP;
            return;
        }
        d->regs[reg] = v;
        break;
    case I2C_EMU_AK8963:
        if (reg == AK_CNTL1) {
            d->regs[reg] = v;
            d->mag_next_us = now_us;     /* a new mode samples at once */
        }
        return;                          /* the rest is read-only */
    case I2C_EMU_VL53L0X:
        if (reg == VL_SYSRANGE_START && (v & 1)) {
            d->regs[VL_RANGE_STATUS] = 0x0B << 3; /* range valid */
            d->regs[VL_INT_STATUS] = 0x04;        /* new sample ready */
            d->regs[reg] = 0;                     /* start bit self-clears */
            return;
        }
        if (reg == VL_INT_CLEAR) {
            d->regs[VL_INT_STATUS] = 0;
            return;
        }
        d->regs[reg] = v;
        break;
    default:
        d->regs[reg] = v;
        break;
    }
}

/* The register pointer after an access to reg: the next register, but a
 * PCA9685 moves only with MODE1.AI and rolls over to MODE1 after
 * LED15_OFF_H and after PRE_SCALE (datasheet 7.3, table 4's remark). */
static uint8_t next_reg(const i2c_emu_dev *d, uint8_t reg)
{
    if (d->kind != I2C_EMU_PCA9685)
        return (uint8_t)(reg + 1);
    if (!(d->regs[PCA_MODE1] & PCA_MODE1_BIT_AI))
        return reg;
    return reg == PCA_LED_END - 1 || reg == PCA_PRESCALE ? PCA_MODE1 : (uint8_t)(reg + 1);
}

/* A register as a read sees it: an MPU in reset or asleep has no samples;
 * one that reads all ones reads them everywhere. */
static uint8_t dev_read(const i2c_emu_dev *d, uint8_t reg)
{
    if (d->kind == I2C_EMU_MPU && d->mpu_fault == I2C_EMU_MPU_ONES)
        return 0xFF;
    if (d->kind == I2C_EMU_MPU && reg >= MPU_DATA &&
        reg < MPU_DATA + MPU_DATA_LEN &&
        (d->in_reset || (d->regs[MPU_PWR1] & MPU_PWR1_BIT_SLEEP)))
        return 0;
    if (d->kind == I2C_EMU_AK8963 && reg >= AK_ASA && reg < AK_ASA + 3)
        return (d->regs[AK_CNTL1] & 0x0F) == AK_MODE_FUSE ? 128 : 0;
    if (d->kind == I2C_EMU_PCA9685 && reg >= PCA_ALL_LED && reg < PCA_ALL_LED + 4)
        return 0;                    /* ALL_LED_*: write only, read zero */
    if (d->kind == I2C_EMU_VL53L0X && (d->regs[VL_INT_STATUS] & 7) &&
        (reg == VL_RANGE_STATUS + 10 || reg == VL_RANGE_STATUS + 11)) {
        unsigned mm = d->range_mm > 8190 ? 8190 : d->range_mm;
        return (uint8_t)(reg == VL_RANGE_STATUS + 10 ? mm >> 8 : mm & 0xff);
    }                                /* a ready shot: the range now */
    return d->regs[reg];
}

/* Whether d acknowledges addr: its own address, or a PCA9685's all-call
 * and sub-addresses while MODE1 enables them (datasheet 7.1.2, 7.1.3). */
static int answers(const i2c_emu_dev *d, uint16_t addr)
{
    unsigned k;
    if (!d->present)
        return 0;
    if (d->kind == I2C_EMU_AK8963 &&
        (!d->host || d->host->in_reset ||
         !(d->host->regs[MPU_INT_PIN_CFG] & MPU_BYPASS_EN)))
        return 0;                    /* behind a closed bypass */
    if (d->addr == addr)
        return 1;
    if (d->kind != I2C_EMU_PCA9685)
        return 0;
    if ((d->regs[PCA_MODE1] & PCA_MODE1_BIT_ALLCALL) &&
        d->regs[PCA_ALLCALLADR] >> 1 == addr)
        return 1;
    for (k = 0; k < 3; k++)
        if ((d->regs[PCA_MODE1] & (PCA_MODE1_BIT_SUB1 >> k)) &&
            d->regs[PCA_SUBADR1 + k] >> 1 == addr)
            return 1;
    return 0;
}

/* MPU: the sample period in us (register map 4.2): the gyro output rate
 * over 1 + SMPLRT_DIV; 1 kHz with the DLPF on (DLPF_CFG 1..6), 8 kHz off
 * (0 or 7), where the MPU-6500/9250 ignore the divider. */
static uint64_t mpu_period_us(const i2c_emu_dev *d)
{
    unsigned cfg = d->regs[MPU_CONFIG] & 7;
    uint64_t div = 1u + d->regs[MPU_SMPLRT_DIV];
    if (cfg >= 1 && cfg <= 6)
        return 1000u * div;
    if (nl_imu_type_for_who(d->who_am_i) != NL_IMU_TYPE_MPU6050 &&
        nl_imu_type_for_who(d->who_am_i) != NL_IMU_TYPE_AUTO)
        return 125u;
    return 125u * div;
}

static void put_be16(uint8_t *p, int16_t v)
{
    uint16_t u = (uint16_t)v;
    p[0] = (uint8_t)(u >> 8);
    p[1] = (uint8_t)(u & 0xff);
}

/* xorshift32 (Marsaglia 2003): whole-number noise in [-noise_counts,
 * noise_counts], the same on every machine. */
static int noise(i2c_emu_dev *d)
{
    uint32_t x = d->noise_state;
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    d->noise_state = x;
    return (int)(x % (2u * d->noise_counts + 1u)) - (int)d->noise_counts;
}

static int16_t sat16(long v)
{
    return (int16_t)(v > 32767 ? 32767 : v < -32768 ? -32768 : v);
}

/* MPU: take a sample of the input for the period that starts at
 * boundary_us: encode it, with the noise, into the sample registers. */
static void mpu_take(i2c_emu_dev *d, uint64_t boundary_us)
{
    int16_t c[7];
    int i;
    memcpy(c, d->mpu_counts, sizeof c);
    if (d->mpu_si_input) {
        int16_t counts[6];
        double a[3], g[3];
        for (i = 0; i < 3; i++) {
            a[i] = d->mpu_si[i];
            g[i] = d->mpu_si[3 + i];
        }
        nl_imu_to_counts(a, g, nl_imu_accel_lsb_per_g(
                             nl_imu_accel_range_g((d->regs[MPU_ACCEL_CONFIG] >> 3) & 3)),
                         nl_imu_gyro_lsb_per_dps(
                             nl_imu_gyro_range_dps((d->regs[MPU_GYRO_CONFIG] >> 3) & 3)),
                         counts);
        for (i = 0; i < 3; i++) {
            c[i] = counts[i];
            c[4 + i] = counts[3 + i];
        }
    }
    for (i = 0; d->noise_counts && i < 7; i++)
        if (i != 3)                  /* the temperature stays as set */
            c[i] = sat16((long)c[i] + noise(d));
    for (i = 0; i < 7; i++)
        put_be16(&d->regs[MPU_DATA + 2 * i], c[i]);
    d->mpu_samples++;
    d->mpu_next_us = boundary_us + mpu_period_us(d);
}

/* MPU: a read sees the sample of the period it falls in: the registers
 * copy the chip's latest sample while the bus is idle (register map
 * 4.17), so the models take it lazily, at the first read of a period
 * (asleep, none is taken). */
static void mpu_latch(i2c_emu_dev *d, uint64_t now_us)
{
    uint64_t period;
    if (d->in_reset || (d->regs[MPU_PWR1] & MPU_PWR1_BIT_SLEEP) ||
        d->mpu_fault == I2C_EMU_MPU_FROZEN || now_us < d->mpu_next_us)
        return;
    period = mpu_period_us(d);
    mpu_take(d, now_us / period * period);
}

/* MPU: before the input changes, a period that began before now (and had
 * no read) takes the old input, the one in effect when it began. */
static void mpu_catch_up(i2c_emu_dev *d)
{
    uint64_t now_us = d->emu ? d->emu->now_us : 0, period;
    if (d->in_reset || (d->regs[MPU_PWR1] & MPU_PWR1_BIT_SLEEP) ||
        d->mpu_fault == I2C_EMU_MPU_FROZEN || !(d->mpu_next_us < now_us))
        return;
    period = mpu_period_us(d);
    mpu_take(d, (now_us - 1) / period * period);
}

/* A write message to d: the register pointer, then data bytes through it;
 * a write to a PCA9685's PWM registers clears RESTART at the STOP (7.3.1.1
 * with MODE2.OCH = 0: the outputs change at the STOP). */
static void dev_write_msg(i2c_emu_dev *d, const uint8_t *buf, unsigned len,
                          uint64_t now_us)
{
    unsigned j;
    int pwm = 0;
    if (len == 0)
        return;                      /* a quick write: acknowledged only */
    d->ptr = buf[0];
    for (j = 1; j < len; j++) {
        if ((d->ptr >= PCA_LED0 && d->ptr < PCA_LED_END) ||
            (d->ptr >= PCA_ALL_LED && d->ptr < PCA_ALL_LED + 4))
            pwm = 1;
        dev_write(d, d->ptr, buf[j], now_us);
        d->ptr = next_reg(d, d->ptr);
    }
    if (d->kind == I2C_EMU_PCA9685 && pwm)
        d->regs[PCA_MODE1] &= (uint8_t)~PCA_MODE1_BIT_RESTART;
}

/* An MPU whose reset time has passed: out of reset, asleep. */
static void finish_resets(i2c_emu *e)
{
    unsigned i;
    for (i = 0; i < e->ndev; i++) {
        i2c_emu_dev *d = &e->dev[i];
        if (d->in_reset && e->now_us >= d->reset_done_us) {
            d->in_reset = 0;
            d->regs[MPU_PWR1] = MPU_PWR1_BIT_SLEEP;
        }
    }
}

static int emu_transfer(void *ctx, i2c_xfer *msgs, unsigned n)
{
    i2c_emu *e = ctx;
    unsigned i, j, k;
    if (e->before)
        e->before(e, e->user);
    finish_resets(e);
    e->transfers++;
    if (e->fail_after > 0)
        e->fail_after--;
    else if (e->fail_after == 0 && e->fail_count != 0) {
        if (e->fail_count > 0)
            e->fail_count--;
        return -e->fail_errno;
    }
    for (i = 0; i < n; i++) {
        i2c_emu_dev *d = NULL;
        for (k = 0; k < e->ndev; k++)
            if (answers(&e->dev[k], msgs[i].addr)) {
                d = &e->dev[k];      /* a read: the first that answers */
                if (!(msgs[i].flags & I2C_XFER_READ))
                    dev_write_msg(d, msgs[i].buf, msgs[i].len, e->now_us);
            }
        if (!d)
            return -ENXIO;           /* address not acknowledged */
        if (msgs[i].flags & I2C_XFER_READ) {
            if (d->kind == I2C_EMU_MPU)
                mpu_latch(d, e->now_us);
            if (d->kind == I2C_EMU_AK8963)
                ak_latch(d, e->now_us);
            for (j = 0; j < msgs[i].len; j++) {
                msgs[i].buf[j] = dev_read(d, d->ptr);
                if (d->kind == I2C_EMU_AK8963 && d->ptr == AK_ST2)
                    d->regs[AK_ST1] &= (uint8_t)~0x01;  /* sample read */
                d->ptr = next_reg(d, d->ptr);
            }
        }
    }
    return 0;
}

/* Time passes for the models only: no real sleep. */
static int emu_delay(void *ctx, uint32_t us)
{
    i2c_emu *e = ctx;
    e->now_us += us;
    return 0;
}

static const i2c_bus_ops emu_ops = {emu_transfer, NULL, emu_delay};

void i2c_emu_bus(i2c_emu *e, i2c_bus *bus)
{
    memset(bus, 0, sizeof *bus);
    bus->ops = &emu_ops;
    bus->ctx = e;
    strcpy(bus->name, "emu");
}

void i2c_emu_advance_us(i2c_emu *e, uint64_t us)
{
    e->now_us += us;
}

void i2c_emu_mpu_set_raw(i2c_emu_dev *d, const int16_t accel[3],
                         int16_t temp, const int16_t gyro[3])
{
    int i;
    mpu_catch_up(d);
    for (i = 0; i < 3; i++) {
        d->mpu_counts[i] = accel[i];
        d->mpu_counts[4 + i] = gyro[i];
    }
    d->mpu_counts[3] = temp;
    d->mpu_si_input = 0;
}

void i2c_emu_mpu_set_noise(i2c_emu_dev *d, unsigned counts, uint32_t seed)
{
    d->noise_counts = counts;
    d->noise_state = seed ? seed : 1u;   /* xorshift stays 0 from 0 */
}

void i2c_emu_mpu_set_si(i2c_emu_dev *d, const double accel[3],
                        const double gyro[3])
{
    int i;
    mpu_catch_up(d);
    for (i = 0; i < 3; i++) {
        d->mpu_si[i] = accel[i];
        d->mpu_si[3 + i] = gyro[i];
    }
    d->mpu_counts[3] = nl_imu_temp_count(25.0, nl_imu_type_for_who(d->who_am_i));
    d->mpu_si_input = 1;
}

unsigned i2c_emu_pca9685_off(const i2c_emu_dev *d, unsigned ch)
{
    const uint8_t *r = &d->regs[PCA_LED0 + 4 * ch];
    if (r[3] & PCA_LED_BIT_FULL)
        return 4096;                 /* full-off bit */
    return (unsigned)(r[3] & 0x0f) << 8 | r[2];
}

unsigned i2c_emu_pca9685_high_steps(const i2c_emu_dev *d, unsigned ch)
{
    const uint8_t *r = &d->regs[PCA_LED0 + 4 * ch];
    unsigned on = (unsigned)(r[1] & 0x0f) << 8 | r[0];
    unsigned off = i2c_emu_pca9685_off(d, ch);
    if (d->regs[PCA_MODE1] & (PCA_MODE1_BIT_SLEEP | PCA_MODE1_BIT_RESTART) || off == 4096)
        return 0;                    /* no clock, held for a restart, or off */
    if (r[1] & PCA_LED_BIT_FULL)
        return 4096;                 /* full on: a DC level */
    return (off + 4096 - on) % 4096;
}

double i2c_emu_pca9685_pulse_us(const i2c_emu_dev *d, unsigned ch,
                                double osc_hz)
{
    nl_servo_grid g;                 /* the frame (shared/nl_servo.c) */
    unsigned steps = i2c_emu_pca9685_high_steps(d, ch);
    if (nl_servo_grid_init(&g, osc_hz, d->regs[PCA_PRESCALE]) != NL_SERVO_OK)
        return 0.0;
    return steps == NL_SERVO_STEPS ? g.frame_us : nl_servo_grid_us(&g, steps);
}
