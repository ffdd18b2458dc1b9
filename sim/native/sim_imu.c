/*
 * sim_imu.c - the simulated MPU-6050; see sim_imu.h.
 */
#include "sim_imu.h"

#include "nl_imu.h"

#include <math.h>

void sim_imu_reset(sim_imu *s, const double lin[3])
{
    int i;
    for (i = 0; i < 3; i++)
        s->prev_lin[i] = lin[i];
    s->has_prev = 0;
}

/* The body-frame mean rate over dt of the rotation from p to m (row-major
 * world-from-body matrices): the rotation vector of D = P^T M, angle
 * atan2(|v|, (trace D - 1) / 2) along v = the skew part of D, over dt. */
static void mean_rate(const double p[9], const double m[9], double dt,
                      double w[3])
{
    double d[9], v[3], sn, cs, k;
    int i, j;
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++)
            d[3 * i + j] = p[i] * m[j] + p[3 + i] * m[3 + j] + p[6 + i] * m[6 + j];
    v[0] = 0.5 * (d[7] - d[5]);
    v[1] = 0.5 * (d[2] - d[6]);
    v[2] = 0.5 * (d[3] - d[1]);
    sn = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    cs = 0.5 * (d[0] + d[4] + d[8] - 1.0);
    /* angle / sin(angle); 1 for a rotation too small to resolve */
    k = sn > 1e-12 ? atan2(sn, cs) / sn : 1.0;
    for (i = 0; i < 3; i++)
        w[i] = k * v[i] / dt;
}

void sim_imu_sample(sim_imu *s, const double m[9], const double lin[3],
                    const double ang[3], const double *noise,
                    int16_t counts[6])
{
    double a[3], w[3];
    int i;
    if (s->mean_rate && s->has_prev)
        mean_rate(s->prev_m, m, s->dt, w);
    else
        for (i = 0; i < 3; i++)
            w[i] = m[i] * ang[0] + m[3 + i] * ang[1] + m[6 + i] * ang[2];
    a[0] = (lin[0] - s->prev_lin[0]) / s->dt;
    a[1] = (lin[1] - s->prev_lin[1]) / s->dt;
    a[2] = (lin[2] - s->prev_lin[2]) / s->dt + s->gravity;
    for (i = 0; i < 3; i++) {
        /* R^T v: column i of the row-major R */
        s->accel[i] = m[i] * a[0] + m[3 + i] * a[1] + m[6 + i] * a[2];
        s->gyro[i] = w[i];
        s->prev_lin[i] = lin[i];
    }
    for (i = 0; i < 9; i++)
        s->prev_m[i] = m[i];
    s->has_prev = 1;
    if (noise)
        for (i = 0; i < 3; i++) {
            s->accel[i] += noise[i];
            s->gyro[i] += noise[3 + i];
        }
    nl_imu_to_counts(s->accel, s->gyro, s->accel_lsb_per_g, s->gyro_lsb_per_dps,
                     counts);
}
