/*
 * fw_safety.c - stop reasons, the tilt limit, the IMU's raw-data checks.
 */
#include "fw_safety.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define PI 3.14159265358979323846

const char *fw_stop_name(int stop)
{
    switch (stop) {
    case FW_STOP_NONE: return "none";
    case FW_STOP_MAX_TICKS: return "tick limit reached";
    case FW_STOP_SIGNAL: return "signal";
    case FW_STOP_TILT: return "tilt beyond the limit";
    case FW_STOP_IMU: return "IMU failure";
    case FW_STOP_PWM: return "PCA9685 failure";
    case FW_STOP_OVERRUN: return "repeated deadline overruns";
    case FW_STOP_BRIDGE: return "SITL bridge failure";
    case FW_STOP_CORE: return "the core refused a decision";
    case FW_STOP_IMU_FROZEN: return "IMU data frozen";
    case FW_STOP_IMU_STUCK: return "IMU data stuck";
    case FW_STOP_IMU_IMPLAUSIBLE: return "IMU start-up implausible";
    case FW_STOP_EPISODES: return "episode limit reached";
    default: return "unknown";
    }
}

int fw_exit_code(int stop)
{
    switch (stop) {
    case FW_STOP_NONE:
    case FW_STOP_MAX_TICKS:
    case FW_STOP_EPISODES:
    case FW_STOP_SIGNAL: return 0;
    case FW_STOP_TILT: return 3;
    case FW_STOP_IMU: return 4;
    case FW_STOP_PWM: return 5;
    case FW_STOP_OVERRUN: return 6;
    case FW_STOP_CORE: return 8;
    case FW_STOP_IMU_FROZEN: return 9;
    case FW_STOP_IMU_STUCK: return 10;
    case FW_STOP_IMU_IMPLAUSIBLE: return 11;
    default: return 7;
    }
}

int fw_safety_tilt(double limit_rad, double roll, double pitch, char *why,
                   size_t n)
{
    double c = cos(roll) * cos(pitch);
    double tilt = acos(c > 1.0 ? 1.0 : c < -1.0 ? -1.0 : c);
    if (!(tilt > limit_rad))
        return FW_STOP_NONE;
    snprintf(why, n, "tilt %.1f deg > limit %.1f deg (roll %.1f, pitch %.1f)",
             tilt * FW_DEG_PER_RAD, limit_rad * FW_DEG_PER_RAD,
             roll * FW_DEG_PER_RAD, pitch * FW_DEG_PER_RAD);
    return FW_STOP_TILT;
}

/* ---- the IMU's raw data -------------------------------------------------- */

unsigned fw_imu_stale_limit(double accel_lsb_per_g, unsigned dlpf_hz,
                            unsigned sample_rate_hz, double rate_hz)
{
    double per_sample = ceil(rate_hz / sample_rate_hz - 1e-9);
    double dt = fmax(1.0 / rate_hz, 1.0 / sample_rate_hz);
    double sigma = FW_IMU_ACCEL_NOISE_G * sqrt((double)dlpf_hz) *
                   accel_lsb_per_g;
    double rho = exp(-2.0 * PI * dlpf_hz * dt);
    double p1 = erf(1.0 / (sigma * sqrt(1.0 - rho * rho) * sqrt(2.0)));
    double p = p1 * p1 * p1;
    double k = p < 1.0 ? ceil(log(1.0 / FW_IMU_FALSE_STOP_TICKS) / log(p))
                       : 1e6;
    double ticks = fmax(k * fmax(per_sample, 1.0),
                        ceil(FW_IMU_FIRST_SAMPLE_S * rate_hz));
    return ticks > 1e6 ? 1000000u : ticks < 1.0 ? 1u : (unsigned)ticks;
}

void fw_imu_watch_init(fw_imu_watch *w, unsigned stale_limit)
{
    memset(w, 0, sizeof *w);
    w->stale_limit = stale_limit;
}

static int all_counts(const int16_t counts[6], int16_t v)
{
    int i;
    for (i = 0; i < 6; i++)
        if (counts[i] != v)
            return 0;
    return 1;
}

static int stuck_zeros(char *why, size_t n, const char *when)
{
    snprintf(why, n, "the IMU reads all zeros %s: it is asleep or was reset "
             "(a brown-out of its 3.3 V puts it back to its power-on state, "
             "asleep); fix: check the IMU's power and ground wiring (VCC "
             "3.3 V, GND) and the bus (i2cdetect -y 1), then restart: the "
             "start-up resets and wakes it", when);
    return FW_STOP_IMU_STUCK;
}

int fw_imu_watch_read(fw_imu_watch *w, const int16_t counts[6], char *why,
                      size_t n)
{
    const int16_t *c = counts;
    int zeros = all_counts(counts, 0);
    if (all_counts(counts, -1)) {
        snprintf(why, n, "the IMU reads all ones (every sample register "
                 "0xFF): it acknowledges its address but nothing drives the "
                 "data line (a chip without power, a loose SDA or GND); fix: "
                 "check the wiring (SDA GPIO2, SCL GPIO3, VCC 3.3 V, GND), "
                 "the bus (i2cdetect -y 1) and the chip's power, then "
                 "restart");
        return FW_STOP_IMU_STUCK;
    }
    if (zeros && w->sampled)
        return stuck_zeros(why, n, "after it sampled");
    w->sampled |= !zeros;
    if (w->have_last && !memcmp(w->last, counts, sizeof w->last))
        w->repeats++;
    else
        w->repeats = 0;
    memcpy(w->last, counts, sizeof w->last);
    w->have_last = 1;
    if (w->repeats < w->stale_limit)
        return FW_STOP_NONE;
    if (zeros)
        return stuck_zeros(why, n, "since the start-up (it never sampled)");
    snprintf(why, n, "the IMU's samples stopped changing: accel %d %d %d, "
             "gyro %d %d %d counts in %u reads in a row (a live chip's noise "
             "repeats them so often less than once in 1e12 ticks); fix: "
             "check the IMU's wiring (SDA, SCL, GND), the bus (i2cdetect -y "
             "1) and the chip's 3.3 V, then restart: the start-up resets it",
             c[0], c[1], c[2], c[3], c[4], c[5], w->repeats + 1);
    return FW_STOP_IMU_FROZEN;
}

int fw_imu_startup_check(const nl_ctl *c, char *why, size_t n)
{
    static const char axes[] = "xyz";
    const nl_imu_bias *b = &c->bias;
    double a2 = 0.0, g;
    int i;
    if (c->bias_status != NL_IMU_OK || b->n == 0)
        return FW_STOP_NONE;
    for (i = 0; i < 3; i++)
        a2 += (b->accel_sum[i] / b->n) * (b->accel_sum[i] / b->n);
    g = sqrt(a2) / NL_IMU_G;
    if (fabs(g - 1.0) > FW_IMU_REST_G_TOL) {
        snprintf(why, n, "the IMU read |a| = %.2f g standing still at the "
                 "start-up (mean of %u samples); a still chip reads 1 g "
                 "(+-%.2f g uncalibrated), a chip on another range reads "
                 "0.5 or 2 g; fix: check [imu] accel_range_g and type in "
                 "imu.ini against the part, the chip's 3.3 V and ground, "
                 "and calibrate it (needsbot imu --calibrate)", g,
                 (unsigned)b->n, FW_IMU_REST_G_TOL);
        return FW_STOP_IMU_IMPLAUSIBLE;
    }
    for (i = 0; i < 3; i++) {
        double dps = (b->gyro_sum[i] / b->n + c->cfg.gyro_bias[i]) *
                     FW_DEG_PER_RAD;
        if (fabs(dps) > FW_IMU_GYRO_BIAS_MAX_DPS) {
            snprintf(why, n, "the IMU's gyro %c read %.1f deg/s standing "
                     "still at the start-up (mean of %u samples): beyond "
                     "the %.0f deg/s a chip's zero-rate output can be, so "
                     "no bias to remove and no attitude to trust; fix: "
                     "check [imu] gyro_range_dps and type in imu.ini "
                     "against the part; a chip that reads so at rest is "
                     "faulty", axes[i], dps, (unsigned)b->n,
                     FW_IMU_GYRO_BIAS_MAX_DPS);
            return FW_STOP_IMU_IMPLAUSIBLE;
        }
    }
    return FW_STOP_NONE;
}
