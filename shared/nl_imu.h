/*
 * nl_imu.h - the IMU front end shared by the firmware and the simulator:
 * raw counts to SI units, the start-up gyro bias, and the Mahony attitude
 * filter that gives the roll, pitch and body rates the sensing
 * (nl_quad_sense) sees.
 *
 * Why it is here and not in the firmware: the learnt gaits are sensitive
 * to the attitude they are shown (a few degrees change a state key), so
 * the simulator trains on the attitude this filter gives from simulated
 * raw samples, and the firmware computes it with the same code from the
 * chip's.  Portable C99, libm only, no I/O, no allocation; prefix nl_imu_
 * and nl_attitude_.
 *
 * Units: accelerations are specific force in m/s^2 (what an accelerometer
 * measures: +9.80665 on z when level and still), rates rad/s, angles rad,
 * time s.  Body frame: x forward, y left, z up.
 */
#ifndef NL_IMU_H
#define NL_IMU_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Standard gravity: m/s^2 per g, the scale of the chip's accelerometer. */
#define NL_IMU_G 9.80665

/* Status codes: 0 or negative. */
enum nl_imu_status {
    NL_IMU_OK = 0,
    NL_IMU_EINVAL = -1,     /* NULL pointer or argument out of range */
    NL_IMU_EMOVING = -2     /* bias: too few samples, or the body moved */
};

/* ---- counts to SI ------------------------------------------------------ */

/* counts: ax ay az gx gy gz as the chip's signed 16-bit registers hold
 * them; accel_lsb_per_g, gyro_lsb_per_dps: the sensitivities of the
 * configured ranges (MPU-6050: 16384/8192/4096/2048 LSB per g at 2/4/8/16
 * g, 131/65.5/32.8/16.4 LSB per deg/s at 250/500/1000/2000 dps).  Writes
 * accel (m/s^2) = counts / lsb_per_g * NL_IMU_G and gyro (rad/s) =
 * counts / lsb_per_dps * pi / 180; no calibration applied. */
void nl_imu_from_counts(const int16_t counts[6], double accel_lsb_per_g,
                        double gyro_lsb_per_dps, double accel[3],
                        double gyro[3]);

/* ---- start-up gyro bias -------------------------------------------------- */

/* Sums of samples taken while the robot stands still. */
typedef struct nl_imu_bias {
    uint32_t n;
    double gyro_sum[3], gyro_sumsq[3];
    double accel_sum[3], accel_sumsq[3];
} nl_imu_bias;

/* Stillness limits of the start-up measurement (standard deviations over
 * the samples): a hobby servo robot standing on its rest pose shows well
 * under 0.01 rad/s and 0.1 m/s^2 of MEMS noise; a hand touching it, or a
 * servo still settling, shows several times the limits. */
#ifndef NL_IMU_STILL_GYRO_STD
#define NL_IMU_STILL_GYRO_STD 0.05    /* rad/s */
#endif
#ifndef NL_IMU_STILL_ACCEL_STD
#define NL_IMU_STILL_ACCEL_STD 0.5    /* m/s^2 */
#endif

void nl_imu_bias_reset(nl_imu_bias *b);
/* Add one sample (accel m/s^2, gyro rad/s, both already calibrated). */
void nl_imu_bias_add(nl_imu_bias *b, const double accel[3], const double gyro[3]);
/* If the robot was still over the samples (>= 10 of them, and the standard
 * deviation of every gyro axis <= gyro_std_max rad/s and of every accel
 * axis <= accel_std_max m/s^2), write the mean gyro (rad/s) to mean_gyro
 * and return NL_IMU_OK; else NL_IMU_EMOVING and mean_gyro is untouched.
 * The caller subtracts the mean from every later gyro sample. */
int nl_imu_bias_finish(const nl_imu_bias *b, double gyro_std_max,
                       double accel_std_max, double mean_gyro[3]);

/* ---- attitude: Mahony filter (accelerometer + gyro, no magnetometer) -- */

typedef struct nl_attitude {
    double q[4];              /* body-to-world quaternion w, x, y, z */
    double kp;                /* proportional gain on the gravity error (1/s) */
    double ki;                /* integral gain (1/s^2); 0 = off */
    double integral[3];       /* rad/s */
    int started;              /* 0 until the first update */
    double roll, pitch, yaw;  /* rad, ZYX Euler angles of q */
    double rate[3];           /* rad/s, the last gyro sample */
} nl_attitude;

/* Default proportional gain: the gravity direction corrects the gyro's
 * integration with a time constant of about 1 / kp = 0.5 s, long against
 * a 0.1-0.3 s gait cycle (whose accelerations would otherwise be taken
 * for tilt), short against the drift of a bias-corrected MEMS gyro. */
#ifndef NL_ATTITUDE_KP
#define NL_ATTITUDE_KP 2.0
#endif

/* kp, ki >= 0 (ki 0: the start-up bias already removes the gyro offset).
 * The filter is unstarted: the first update sets it from the
 * accelerometer. */
void nl_attitude_init(nl_attitude *a, double kp, double ki);
/* One update over dt > 0 seconds with a calibrated sample.  The first call
 * takes roll = atan2(ay, az), pitch = atan2(-ax, sqrt(ay^2 + az^2)), yaw 0
 * from the accelerometer; later calls integrate the gyro, corrected toward
 * the accelerometer's gravity direction (skipped if the accel is zero). */
void nl_attitude_update(nl_attitude *a, const double accel[3],
                        const double gyro[3], double dt);

#ifdef __cplusplus
}
#endif

#endif /* NL_IMU_H */
