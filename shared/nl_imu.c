/*
 * nl_imu.c - IMU counts to SI, start-up gyro bias, Mahony attitude filter.
 * See nl_imu.h.  The arithmetic is written out in a fixed order (and the
 * builds use -ffp-contract=off) so that the firmware and the simulator,
 * built from this file, compute the same attitude bit for bit.
 */
#include "nl_imu.h"

#include <math.h>
#include <string.h>

#define DEG2RAD (3.14159265358979323846 / 180.0)
#define HALF_PI 1.5707963267948966

void nl_imu_from_counts(const int16_t counts[6], double accel_lsb_per_g,
                        double gyro_lsb_per_dps, double accel[3],
                        double gyro[3])
{
    int i;
    for (i = 0; i < 3; i++) {
        accel[i] = counts[i] / accel_lsb_per_g * NL_IMU_G;
        gyro[i] = counts[3 + i] / gyro_lsb_per_dps * DEG2RAD;
    }
}

/* ---- bias ------------------------------------------------------------------ */

void nl_imu_bias_reset(nl_imu_bias *b)
{
    memset(b, 0, sizeof *b);
}

void nl_imu_bias_add(nl_imu_bias *b, const double accel[3], const double gyro[3])
{
    int i;
    b->n++;
    for (i = 0; i < 3; i++) {
        b->gyro_sum[i] += gyro[i];
        b->gyro_sumsq[i] += gyro[i] * gyro[i];
        b->accel_sum[i] += accel[i];
        b->accel_sumsq[i] += accel[i] * accel[i];
    }
}

static double stddev(double sum, double sumsq, uint32_t n)
{
    double mean = sum / n, var = sumsq / n - mean * mean;
    return var > 0.0 ? sqrt(var) : 0.0;
}

int nl_imu_bias_finish(const nl_imu_bias *b, double gyro_std_max,
                       double accel_std_max, double mean_gyro[3])
{
    int i;
    if (!b || !mean_gyro)
        return NL_IMU_EINVAL;
    /* Ten samples: 0.2 s at 50 Hz, enough to average a gyro's white noise
     * down to a third of one sample's. */
    if (b->n < 10)
        return NL_IMU_EMOVING;
    for (i = 0; i < 3; i++)
        if (stddev(b->gyro_sum[i], b->gyro_sumsq[i], b->n) > gyro_std_max ||
            stddev(b->accel_sum[i], b->accel_sumsq[i], b->n) > accel_std_max)
            return NL_IMU_EMOVING;
    for (i = 0; i < 3; i++)
        mean_gyro[i] = b->gyro_sum[i] / b->n;
    return NL_IMU_OK;
}

/* ---- Mahony ------------------------------------------------------------------ */

void nl_attitude_init(nl_attitude *a, double kp, double ki)
{
    memset(a, 0, sizeof *a);
    a->q[0] = 1.0;
    a->kp = kp;
    a->ki = ki;
}

static void euler(nl_attitude *a)
{
    const double *q = a->q;
    double sp = 2.0 * (q[0] * q[2] - q[3] * q[1]);
    a->roll = atan2(2.0 * (q[0] * q[1] + q[2] * q[3]),
                    1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2]));
    a->pitch = sp >= 1.0 ? HALF_PI : sp <= -1.0 ? -HALF_PI : asin(sp);
    a->yaw = atan2(2.0 * (q[0] * q[3] + q[1] * q[2]),
                   1.0 - 2.0 * (q[2] * q[2] + q[3] * q[3]));
}

void nl_attitude_update(nl_attitude *a, const double accel[3],
                        const double gyro[3], double dt)
{
    double ax = accel[0], ay = accel[1], az = accel[2];
    double gx = gyro[0], gy = gyro[1], gz = gyro[2];
    double n = sqrt(ax * ax + ay * ay + az * az);
    double *q = a->q, qw, qx, qy, qz, vx, vy, vz, ex, ey, ez;
    a->rate[0] = gx;
    a->rate[1] = gy;
    a->rate[2] = gz;
    if (!a->started) {
        double r = n > 0.0 ? atan2(ay, az) : 0.0;
        double p = n > 0.0 ? atan2(-ax, sqrt(ay * ay + az * az)) : 0.0;
        double cr = cos(r / 2), sr = sin(r / 2), cp = cos(p / 2), sp = sin(p / 2);
        q[0] = cr * cp;
        q[1] = sr * cp;
        q[2] = cr * sp;
        q[3] = -sr * sp;
        a->started = 1;
        euler(a);
        return;
    }
    if (n > 0.0) {
        ax /= n; ay /= n; az /= n;
        /* Gravity direction the quaternion predicts, in the body frame. */
        vx = 2.0 * (q[1] * q[3] - q[0] * q[2]);
        vy = 2.0 * (q[0] * q[1] + q[2] * q[3]);
        vz = q[0] * q[0] - q[1] * q[1] - q[2] * q[2] + q[3] * q[3];
        /* Error = measured x predicted. */
        ex = ay * vz - az * vy;
        ey = az * vx - ax * vz;
        ez = ax * vy - ay * vx;
        if (a->ki > 0.0) {
            a->integral[0] += a->ki * ex * dt;
            a->integral[1] += a->ki * ey * dt;
            a->integral[2] += a->ki * ez * dt;
        }
        gx += a->kp * ex + a->integral[0];
        gy += a->kp * ey + a->integral[1];
        gz += a->kp * ez + a->integral[2];
    }
    /* q += 0.5 q (x) (0, g) dt, then renormalise. */
    gx *= 0.5 * dt; gy *= 0.5 * dt; gz *= 0.5 * dt;
    qw = q[0]; qx = q[1]; qy = q[2]; qz = q[3];
    q[0] += -qx * gx - qy * gy - qz * gz;
    q[1] += qw * gx + qy * gz - qz * gy;
    q[2] += qw * gy - qx * gz + qz * gx;
    q[3] += qw * gz + qx * gy - qy * gx;
    n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    q[0] /= n; q[1] /= n; q[2] /= n; q[3] /= n;
    euler(a);
}
