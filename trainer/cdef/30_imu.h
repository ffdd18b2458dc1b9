/* cffi cdef of shared/nl_imu.h (IMU counts to SI, start-up gyro bias,
 * Mahony attitude filter), read by trainer/_build.py after 20_quad.h.
 * Mirrors the header declaration for declaration; cffi checks layouts and
 * constants against the real header when it compiles trainer._nl. */

/* floating-point macros: cffi reads their values as static consts */
static const double NL_IMU_G;
static const double NL_IMU_STILL_GYRO_STD;
static const double NL_IMU_STILL_ACCEL_STD;
static const double NL_ATTITUDE_KP;

enum nl_imu_status {
    NL_IMU_OK = 0,
    NL_IMU_EINVAL = -1,
    NL_IMU_EMOVING = -2
};

void nl_imu_from_counts(const int16_t counts[6], double accel_lsb_per_g,
                        double gyro_lsb_per_dps, double accel[3],
                        double gyro[3]);

typedef struct nl_imu_bias {
    uint32_t n;
    double gyro_sum[3], gyro_sumsq[3];
    double accel_sum[3], accel_sumsq[3];
} nl_imu_bias;

void nl_imu_bias_reset(nl_imu_bias *b);
void nl_imu_bias_add(nl_imu_bias *b, const double accel[3], const double gyro[3]);
int nl_imu_bias_finish(const nl_imu_bias *b, double gyro_std_max,
                       double accel_std_max, double mean_gyro[3]);

typedef struct nl_attitude {
    double q[4];
    double kp;
    double ki;
    double integral[3];
    int started;
    double roll, pitch, yaw;
    double rate[3];
} nl_attitude;

void nl_attitude_init(nl_attitude *a, double kp, double ki);
void nl_attitude_update(nl_attitude *a, const double accel[3],
                        const double gyro[3], double dt);
