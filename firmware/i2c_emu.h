/*
 * i2c_emu.h - an emulated I2C bus with register-level device models, same
 * interface as the real bus (i2c.h).  Used by the unit tests, the bench and
 * `needsbot --bus emu` (a dry run on any Linux machine).
 *
 * Models (register maps from the datasheets; only what the drivers use;
 * the Python models of needsbot.chips follow the same rules, and both
 * replay the transaction scripts tests/vectors/<chip>_transactions.txt):
 *   PCA9685  MODE1 resets to SLEEP|ALLCALL (0x11); PRE_SCALE writes are
 *            ignored unless SLEEP is set, values below 3 are stored as 3
 *            (datasheet 7.3.5); register auto-increment only with
 *            MODE1.AI, rolling over to MODE1 after LED15_OFF_H and after
 *            PRE_SCALE (7.3); ALL_LED_* writes set every channel and read
 *            back 0.  Restart (7.3.1.1): setting SLEEP while a channel runs
 *            (its full-off bit clear) sets RESTART; after waking, RESTART
 *            reads 1 and the outputs stay off until 1 is written to
 *            RESTART while awake (it then clears and the channels run
 *            again) or a PWM register is written (as with MODE2.OCH = 0:
 *            the outputs then run the new values); writing RESTART while
 *            it reads 0, or while asleep, does nothing.  Addresses (7.1.2,
 *            7.1.3): the device's own, the LED all-call address
 *            ALLCALLADR >> 1 (0x70 after reset) while MODE1.ALLCALL is
 *            set, SUBADR1..3 >> 1 while SUB1..3 are set (their bit 0 reads
 *            0); a write to a shared address reaches every device
 *            answering it.  Not modelled: the 500 us oscillator start-up,
 *            EXTCLK, output inversion (MODE2.INVRT, OUTNE), MODE2.OCH = 1,
 *            the software reset, reserved registers (a real chip NAKs
 *            them).
 *   MPU-6050/6500/9250  WHO_AM_I as given; PWR_MGMT_1 resets to SLEEP
 *            (0x40); writing DEVICE_RESET restores the defaults and keeps
 *            the chip in reset for reset_us of the bus's clock: writes
 *            are ignored and PWR_MGMT_1 reads DEVICE_RESET | SLEEP (0xC0;
 *            the bit clears itself when the reset is done, register map
 *            4.28), then 0x40; reads always auto-increment (burst from
 *            ACCEL_XOUT_H).  Sampling (register map 4.2, 4.17): awake,
 *            the chip takes a sample of its input (i2c_emu_mpu_set_raw /
 *            _set_si, in effect from the bus time they are called; SI
 *            values are encoded at the ranges configured when the sample
 *            is taken) at the start of each sample period of the bus
 *            clock (periods at its multiples), 1 ms (DLPF_CFG 1..6) or
 *            125 us (0, 7) times 1 + SMPLRT_DIV (the MPU-6500/9250 ignore
 *            the divider with DLPF_CFG 0 or 7); the sample registers
 *            0x3B..0x48 hold that sample through the period, so two reads
 *            in one period return the same sample even if the input
 *            changed between them; while in reset or asleep (SLEEP set)
 *            they read 0, as a sleeping chip's do.  A sample carries the
 *            MEMS noise i2c_emu_mpu_set_noise gives (none by default: the
 *            register tests read the input exactly).
 *   AK8963   (behind an MPU-9250) answers at 0x0C only while its MPU's
 *            INT_PIN_CFG BYPASS_EN is set and the MPU is out of reset; WIA
 *            0x48; the fuse ROM's ASA (0x10..0x12, 128 = no adjustment)
 *            reads only in fuse-ROM mode (CNTL1 0x0F), 0 otherwise; in a
 *            continuous mode (CNTL1 MODE 2: 8 Hz, 6: 100 Hz) a sample of
 *            the input is taken at the first read of each period, ST1
 *            DRDY set, HX..HZ little-endian, ST2 HOFL if the input
 *            saturated; reading ST2 clears DRDY (datasheet 8.3.3..8.3.6).
 *   VL53L0X  IDENTIFICATION_MODEL_ID 0xC0 = 0xEE; SYSRANGE_START = 1 starts
 *            a single-shot measurement that is ready at once; its result
 *            registers read the model's range_mm at the moment they are
 *            read; SYSTEM_INTERRUPT_CLEAR clears it.
 * Faults: a device marked absent NAKs (-ENXIO); the whole bus can be made
 * to fail (-EIO) after a number of transactions, for a number of them; an
 * MPU can freeze (it stops sampling: every burst reads its last sample)
 * or read all ones (every register 0xFF: the chip acknowledges its
 * address but no longer drives the data line), its mpu_fault.
 * Time: the bus has its own clock (now_us), advanced only by i2c_delay_us
 * (a driver's wait) and i2c_emu_advance_us (the caller's clock: the
 * firmware's loop, a test); transactions take no time, so a driver that
 * does not wait for a device sees it still busy, and nothing really
 * sleeps.
 */
#ifndef FW_I2C_EMU_H
#define FW_I2C_EMU_H

#include "i2c.h"

#ifndef I2C_EMU_DEVS_MAX
#define I2C_EMU_DEVS_MAX 8
#endif

/* How long an emulated MPU stays in reset after DEVICE_RESET (us): some
 * time inside the 100 ms a driver must allow (mpu.h, MPU_RESET_WAIT_US);
 * a test sets a device's reset_us to model a slower chip. */
#ifndef I2C_EMU_MPU_RESET_US
#define I2C_EMU_MPU_RESET_US 50000u
#endif

/* An MPU's injected fault (i2c_emu_dev.mpu_fault). */
enum i2c_emu_mpu_fault {
    I2C_EMU_MPU_OK = 0,
    I2C_EMU_MPU_FROZEN,      /* no new samples: bursts repeat the last one */
    I2C_EMU_MPU_ONES         /* every register reads 0xFF */
};

enum i2c_emu_kind {
    I2C_EMU_GENERIC = 0,   /* plain 256-byte register file */
    I2C_EMU_PCA9685,
    I2C_EMU_MPU,
    I2C_EMU_VL53L0X,
    I2C_EMU_AK8963         /* the MPU-9250's magnetometer (i2c_emu_add_ak8963) */
};

struct i2c_emu;

typedef struct i2c_emu_dev {
    struct i2c_emu *emu;      /* the bus it is on (its clock) */
    uint16_t addr;
    int kind;                 /* enum i2c_emu_kind */
    int present;              /* 0: NAKs every message (-ENXIO) */
    uint8_t regs[256];
    uint8_t ptr;              /* register pointer */
    uint8_t who_am_i;         /* MPU: value of WHO_AM_I after reset */
    uint16_t range_mm;        /* VL53L0X: the distance it measures (mm) */
    uint32_t reg_writes;      /* register bytes written (statistics) */
    uint32_t prescale_blocked;/* PCA9685: PRE_SCALE writes ignored (awake) */
    uint32_t reset_us;        /* MPU: time in reset after DEVICE_RESET */
    int in_reset;             /* MPU: resetting until reset_done_us */
    uint64_t reset_done_us;
    uint32_t writes_in_reset; /* MPU: register writes ignored in reset */
    int16_t mpu_counts[7];    /* MPU: input ax ay az temp gx gy gz (counts) */
    double mpu_si[6];         /* MPU: input ax ay az (m/s^2) gx gy gz (rad/s) */
    int mpu_si_input;         /* MPU: 1 = mpu_si is the input (encoded when
                                 sampled), 0 = mpu_counts */
    uint64_t mpu_next_us;     /* MPU: bus time the next sample is due */
    uint32_t mpu_samples;     /* MPU: samples taken (statistics) */
    unsigned noise_counts;    /* MPU: each axis's noise on a sample, uniform
                                 in +-this many counts (0: none) */
    uint32_t noise_state;     /* its xorshift32 state (never 0) */
    int mpu_fault;            /* MPU: enum i2c_emu_mpu_fault */
    struct i2c_emu_dev *host; /* AK8963: the MPU-9250 whose bypass it is behind */
    int16_t mag_counts[3];    /* AK8963: input HX HY HZ (its axes, counts) */
    int mag_overflow;         /* AK8963: the input saturates (ST2 HOFL) */
    uint64_t mag_next_us;     /* AK8963: bus time the next sample is due */
} i2c_emu_dev;

typedef struct i2c_emu {
    i2c_emu_dev dev[I2C_EMU_DEVS_MAX];
    unsigned ndev;
    uint32_t transfers;       /* transactions seen */
    uint64_t now_us;          /* the models' clock: i2c_delay_us (a driver's
                                 wait) and i2c_emu_advance_us (the caller's
                                 clock) advance it */
    /* Fault injection: when fail_after reaches 0 (counted down per
     * transaction; < 0 = never), the next fail_count transactions (< 0 =
     * all) return -fail_errno. */
    int fail_after;
    int fail_count;
    int fail_errno;
    /* Called at the start of every transaction (tests move the body). */
    void (*before)(struct i2c_emu *e, void *user);
    void *user;
} i2c_emu;

/* Empty bus, no faults. */
void i2c_emu_init(i2c_emu *e);
/* Add a device model at addr in its power-on state; NULL if full. */
i2c_emu_dev *i2c_emu_add(i2c_emu *e, int kind, uint16_t addr);
/* Add an MPU with the given WHO_AM_I (nl_imu_who_am_i: 0x68 MPU-6050, 0x70
 * MPU-6500, 0x71 MPU-9250); NULL if full.  Its input is all zero counts
 * until set. */
i2c_emu_dev *i2c_emu_add_mpu(i2c_emu *e, uint16_t addr, uint8_t who_am_i);
/* Add the AK8963 of the MPU-9250 model mpu at NL_AK8963_ADDRESS; NULL if
 * full or mpu is NULL.  Its input is zero until set. */
i2c_emu_dev *i2c_emu_add_ak8963(i2c_emu *e, i2c_emu_dev *mpu);
/* AK8963: the field it measures from now on, body frame (uT; the chip's
 * axes and counts: nl_imu_mag_to_counts, ASA 128). */
void i2c_emu_ak8963_set_field(i2c_emu_dev *d, const double field_ut[3]);
/* The device whose own address is addr, or NULL. */
i2c_emu_dev *i2c_emu_find(i2c_emu *e, uint16_t addr);
/* Attach e to bus (e must outlive the bus; close does nothing). */
void i2c_emu_bus(i2c_emu *e, i2c_bus *bus);

/* Let us microseconds pass on the models' clock (they sample on it). */
void i2c_emu_advance_us(i2c_emu *e, uint64_t us);

/* MPU: set the input, what the sensors measure from now on, as counts (the
 * chip's signed 16-bit sample registers); it reaches the registers when
 * the chip next takes a sample. */
void i2c_emu_mpu_set_raw(i2c_emu_dev *d, const int16_t accel[3],
                         int16_t temp, const int16_t gyro[3]);
/* MPU: MEMS noise on every sample from now on: each accelerometer and
 * gyro axis off the input by a uniform whole number of counts in
 * [-counts, counts] (0: none), from a generator seeded with seed (runs
 * repeat; the temperature stays as set). */
void i2c_emu_mpu_set_noise(i2c_emu_dev *d, unsigned counts, uint32_t seed);
/* MPU: set the input as SI values (accel m/s^2, gyro rad/s, temperature
 * 25 deg C), encoded at the ranges configured when a sample is taken
 * (ACCEL_CONFIG / GYRO_CONFIG; nl_imu_to_counts: rounded, saturated). */
void i2c_emu_mpu_set_si(i2c_emu_dev *d, const double accel[3],
                        const double gyro[3]);
/* PCA9685: OFF count (0..4095) of channel ch, 4096 for full off, as
 * registers hold it. */
unsigned i2c_emu_pca9685_off(const i2c_emu_dev *d, unsigned ch);
/* PCA9685: the steps of the 4096 of a PWM period that channel ch's output
 * is high now: 0 while the oscillator sleeps, while RESTART holds the
 * outputs, or when the channel is off; 4096 for full on. */
unsigned i2c_emu_pca9685_high_steps(const i2c_emu_dev *d, unsigned ch);
/* PCA9685: the pulse width in microseconds channel ch produces now
 * (i2c_emu_pca9685_high_steps of the frame of shared/nl_servo.c's grid),
 * for osc_hz; 0 for an oscillator nl_servo_grid_init refuses. */
double i2c_emu_pca9685_pulse_us(const i2c_emu_dev *d, unsigned ch,
                                double osc_hz);

#endif /* FW_I2C_EMU_H */
