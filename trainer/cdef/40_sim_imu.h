/* cffi cdef of sim/native/sim_imu.h (the simulated MPU-6050), read by
 * trainer/_build.py after 30_imu.h.  Mirrors the header declaration for
 * declaration; cffi checks the layout against the real header. */

typedef struct sim_imu {
    double gravity;
    double dt;
    double accel_lsb_per_g;
    double gyro_lsb_per_dps;
    double prev_lin[3];
    double accel[3];
    double gyro[3];
    int16_t counts[6];
} sim_imu;

void sim_imu_counts(const double accel[3], const double gyro[3],
                    double accel_lsb_per_g, double gyro_lsb_per_dps,
                    int16_t counts[6]);
void sim_imu_reset(sim_imu *s, const double lin[3]);
void sim_imu_sample(sim_imu *s, const double m[9], const double lin[3],
                    const double ang[3], const double *noise);
