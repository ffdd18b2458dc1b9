/*
 * fw_safety.h - why the robot stops: the stop reasons and exit codes, the
 * tilt limit, and the checks on the IMU's raw data that no controller
 * would notice (a frozen chip, a stuck bus, a start-up that is not what a
 * still chip reads).  The firmware's alone: the simulator's chips never
 * fail, so shared/ does not carry them.
 *
 * IMU data, every read (fw_imu_watch_read):
 *
 *   all ones    every sample register reads 0xFF (counts -1): the chip
 *               acknowledged its address but nothing drives the data line
 *               (a chip without power, a loose SDA or GND).  A live chip
 *               never reads it: gravity alone is hundreds of counts on
 *               some axis.  Stops at the first such read
 *               (FW_STOP_IMU_STUCK).
 *   all zeros   every sample register reads 0: the chip is asleep or was
 *               reset (a brown-out of its 3.3 V puts it back to its
 *               power-on state, asleep).  The registers' power-on value
 *               too, so before the chip's first sample after the start-up
 *               it counts as frozen data (below); after a sample came in,
 *               it stops at the first such read (FW_STOP_IMU_STUCK).
 *   frozen      the six sample registers (12 bytes; the temperature's two
 *               bytes may rightly hold still for seconds) equal to the
 *               last read's for stale_limit reads in a row
 *               (FW_STOP_IMU_FROZEN; all zeros: FW_STOP_IMU_STUCK).
 *
 * The frozen-data limit (fw_imu_stale_limit), from the sensor's noise.  A
 * live MEMS chip's noise changes its samples: the accelerometer's noise
 * density is at least 300 ug/sqrt(Hz) (MPU-6500 and MPU-9250 product
 * specifications; MPU-6050 PS 6.2: 400), so behind the DLPF of bandwidth
 * B an axis's noise is sigma >= 300e-6 g sqrt(B Hz) (B taken as the noise
 * bandwidth, which is less than the filter's: sigma is underestimated):
 * 16.3 counts at 4 g (8192 counts per g) and 44 Hz, 1.4 counts at the
 * quietest settings (16 g, 5 Hz).  Two samples dt apart (the longer of the
 * tick and the sample period) of that noise, low-pass filtered at B (first
 * order), correlate by rho = exp(-2 pi B dt); whatever came before, a new
 * sample lies within one count of the last (as it must to read the same)
 * with probability at most
 *     p1 = erf(1 / (sigma sqrt(1 - rho^2) sqrt(2)))
 * on one axis, p = p1^3 on the three accelerometer axes (independent
 * noise; the gyro is left out: at 2000 dps and 5 Hz its noise is under a
 * count).  K samples in a row each equal to the one before come with
 * probability p^K from a live chip; K = ceil(ln(1e-12) / ln(p)) makes that
 * one false stop in 1e12 ticks (630 years of walking at 50 Hz).  When the
 * chip samples slower than the loop, a sample stays in the registers for
 * ceil(rate_hz / sample_rate_hz) ticks: the limit is K times that, and at
 * least 0.1 s of ticks, the chip's first sample after the wake-up (its
 * gyro start-up is 30 ms typical, MPU-6050 PS 6.1, plus a sample period).
 *     defaults (4 g, 44 Hz, 100 Hz sampling, 50 Hz loop): p = 1.2e-4,
 *       K = 4: 5 ticks (the 0.1 s floor), 100 ms;
 *     quietest (16 g, 5 Hz, 1000 Hz): p = 0.23, K = 19: 19 ticks;
 *     sampling at 4 Hz (4 g, 44 Hz): 13 ticks a sample, K = 4: 52 ticks.
 *
 * The start-up (fw_imu_startup_check), when the bias window found the
 * robot still: what a still chip at the configured ranges reads, or the
 * robot does not start (FW_STOP_IMU_IMPLAUSIBLE): no walking with a zero
 * gyro bias and no tilt protection.  Every 16-bit count is a value the
 * configured range can produce (its full scale spans the register), so a
 * wrong range shows as a wrong gravity: a chip back at its reset range (2 g
 * read as 4 g) reads 2 g at rest.
 *   |mean a| within FW_IMU_REST_G_TOL of 1 g;
 *   every gyro axis's mean, imu.ini's bias not removed (the chip's own
 *   zero-rate output), within FW_IMU_GYRO_BIAS_MAX_DPS.
 * Zeros and all ones at start-up are caught per read, above.
 */
#ifndef FW_SAFETY_H
#define FW_SAFETY_H

#include <stddef.h>
#include <stdint.h>

#include "nl_ctl.h"

/* Why the loop stopped (also the process exit status, see fw_exit_code). */
enum fw_stop {
    FW_STOP_NONE = 0,
    FW_STOP_MAX_TICKS,   /* --max-ticks / replay reached its end */
    FW_STOP_SIGNAL,      /* SIGINT / SIGTERM */
    FW_STOP_TILT,        /* |tilt| beyond [safety] tilt_limit_deg */
    FW_STOP_IMU,         /* IMU read failed after [loop] i2c_retries */
    FW_STOP_PWM,         /* PCA9685 write failed after the retries */
    FW_STOP_OVERRUN,     /* [loop] overrun_limit consecutive overruns */
    FW_STOP_BRIDGE,      /* SITL bridge closed, went silent (no reply
                            within I2C_PIPE_TIMEOUT_MS) or broke the
                            protocol; also when a device call failed
                            because of it */
    FW_STOP_CORE,        /* the core refused a decision (nl_act < 0) */
    FW_STOP_IMU_FROZEN,  /* the IMU's samples stopped changing */
    FW_STOP_IMU_STUCK,   /* the IMU reads all ones or all zeros */
    FW_STOP_IMU_IMPLAUSIBLE, /* the start-up samples are not a still chip's */
    FW_STOP_EPISODES     /* [loop] max_episodes episodes ended */
};

/* Degrees per radian, for log lines. */
#define FW_DEG_PER_RAD (180.0 / 3.14159265358979323846)

/* A stop's name for log lines ("tilt beyond the limit"); never NULL. */
const char *fw_stop_name(int stop);

/* Process exit status for a stop reason: 0 max ticks / episodes / signal,
 * 3 tilt,
 * 4 IMU, 5 PWM, 6 overruns, 7 bridge, 8 core, 9 IMU data frozen, 10 IMU
 * data stuck, 11 IMU start-up implausible (1 = start-up error, 2 = usage,
 * 78 = configuration error, EX_CONFIG). */
int fw_exit_code(int stop);

/* FW_STOP_TILT when the tilt acos(cos roll cos pitch) exceeds limit_rad,
 * with why naming the angles and the limit; else FW_STOP_NONE. */
int fw_safety_tilt(double limit_rad, double roll, double pitch, char *why,
                   size_t n);

/* ---- the IMU's raw data -------------------------------------------------- */

/* The floor of the frozen-data limit (s): the chip's first sample after
 * the wake-up, see above. */
#define FW_IMU_FIRST_SAMPLE_S 0.1
/* Accelerometer noise density the frozen-data limit counts on (g per
 * sqrt(Hz)): the family's lowest. */
#define FW_IMU_ACCEL_NOISE_G 300e-6
/* A live chip's false frozen-data stops: at most one in this many ticks. */
#define FW_IMU_FALSE_STOP_TICKS 1e12

/* Start-up: |a| at rest within this of 1 g.  Uncalibrated MPU-6050 worst
 * case: zero-g offsets 50 mg (x, y) and 80 mg (z) (MPU-6500, MPU-9250: 60,
 * 80) plus their drift over temperature (35, 60 mg), a sensitivity
 * tolerance of 3 %: sqrt(0.11^2 + 0.11^2 + 0.14^2) + 0.03 = 0.24 g on any
 * mounting.  A wrong range reads 2 g or 0.5 g. */
#define FW_IMU_REST_G_TOL 0.25
/* Start-up: the gyro's zero-rate output at rest, per axis (deg/s): the
 * MPU-6050's initial tolerance, 20, plus its variation over -40..85 C,
 * 20 (MPU-6050 PS 6.1; the 6500 and 9250: 5 and 30 over the range). */
#define FW_IMU_GYRO_BIAS_MAX_DPS 40.0

/* Reads with the same six sample registers (each equal to the one before)
 * after which the data counts as frozen, in ticks of the loop at rate_hz,
 * for an accelerometer of accel_lsb_per_g counts per g (the configured
 * range), a DLPF of dlpf_hz and a sample rate of sample_rate_hz (the
 * derivation above).  At least 1. */
unsigned fw_imu_stale_limit(double accel_lsb_per_g, unsigned dlpf_hz,
                            unsigned sample_rate_hz, double rate_hz);

typedef struct fw_imu_watch {
    unsigned stale_limit;     /* fw_imu_stale_limit */
    unsigned repeats;         /* reads in a row equal to the one before */
    int16_t last[6];          /* the last read's counts */
    int have_last;
    int sampled;              /* a read that was not all zeros came in */
} fw_imu_watch;

/* A watch with nothing read yet. */
void fw_imu_watch_init(fw_imu_watch *w, unsigned stale_limit);

/* One read's counts (accel x y z, gyro x y z): FW_STOP_NONE, or
 * FW_STOP_IMU_STUCK / FW_STOP_IMU_FROZEN with why naming the data, what it
 * means and the fix. */
int fw_imu_watch_read(fw_imu_watch *w, const int16_t counts[6], char *why,
                      size_t n);

/* At the tick nl_ctl_sense returned NL_CTL_READY: when the bias window
 * found the robot still (c->bias_status NL_IMU_OK), FW_STOP_IMU_IMPLAUSIBLE
 * with why if the window's mean is not what a still chip reads (above),
 * else FW_STOP_NONE (also when the robot moved, or with no window). */
int fw_imu_startup_check(const nl_ctl *c, char *why, size_t n);

#endif /* FW_SAFETY_H */
