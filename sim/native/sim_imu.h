/*
 * sim_imu.h - the simulated MPU-6050: the simulator's base state as the
 * chip's sample registers.
 *
 * The quadruped body calls sim_imu_sample once per 20 ms control tick with
 * PyBullet's base state, and hands the counts to the controller
 * (shared/nl_ctl.h); the counts are the chip's encoding (shared/nl_imu.h
 * nl_imu_to_counts, which the chip models of needsbot.chips use too).  The
 * firmware's side of the chip (counts to SI, gyro bias, attitude) is
 * shared/nl_imu.h as well.  C because it runs every
 * tick of every episode (about 15 us less per tick than the Python it
 * replaced); no allocation, no I/O; prefix sim_imu_.
 *
 * Units: m/s^2 (specific force: what an accelerometer measures, +g up
 * when still), rad/s, s.  Body frame x forward, y left, z up.
 */
#ifndef SIM_IMU_H
#define SIM_IMU_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Caller-owned state of one simulated IMU. */
typedef struct sim_imu {
    double gravity;            /* m/s^2 of the simulated world (9.81) */
    double dt;                 /* s between samples (one control tick) */
    double accel_lsb_per_g;    /* the configured ranges' sensitivities */
    double gyro_lsb_per_dps;
    int mean_rate;             /* 1: the gyro is the tick's mean rate; 0
                                  (the default: every committed result was
                                  made with it): the instantaneous rate at
                                  the tick's end (sim_imu_sample) */
    double prev_lin[3];        /* world base velocity at the last sample */
    double prev_m[9];          /* world-from-body rotation at the last sample */
    int has_prev;              /* prev_m is set (0 after sim_imu_reset) */
    double accel[3];           /* the last sample, body frame, noise added */
    double gyro[3];
} sim_imu;

/* Start from a world base velocity lin (m/s): the next sample's
 * acceleration is measured against it (and its rate is the instantaneous
 * one: no orientation to measure the tick's rotation from yet). */
void sim_imu_reset(sim_imu *s, const double lin[3]);

/* One sample at the end of a tick.  m: PyBullet's row-major
 * world-from-body rotation matrix (getMatrixFromQuaternion); lin, ang: the
 * world base velocity (m/s) and angular velocity (rad/s).  accel =
 * R^T ((lin - prev_lin) / dt + (0, 0, gravity)), the tick's mean specific
 * force; gyro = R^T ang, the instantaneous rate (mean_rate 0), or with
 * mean_rate 1 the tick's mean rate too: the rotation vector of
 * R_prev^T R (the body's rotation over the tick, in the body frame)
 * divided by dt (R^T ang, the instantaneous rate, for the first sample
 * after a reset).  A MEMS gyro behind its low-pass filter reports about
 * the mean; the instantaneous rate at the tick's end aliases the gait's
 * contact jolts: integrated, it turned a walk that turned 0.09 rad into
 * 0.25 rad of yaw in 7 s (measured; the mean gave 0.089).  Then
 * noise (NULL for none: accel noise[0..2] m/s^2, gyro noise[3..5] rad/s)
 * is added and the sample encoded into counts[6] (nl_imu_to_counts: the
 * chip's registers ax ay az gx gy gz); prev_lin becomes lin, prev_m m. */
void sim_imu_sample(sim_imu *s, const double m[9], const double lin[3],
                    const double ang[3], const double *noise,
                    int16_t counts[6]);

#ifdef __cplusplus
}
#endif

#endif /* SIM_IMU_H */
