/*
 * trace_imu.c - a trace of the shared IMU front end (shared/nl_imu.c).
 * `make test-quadruped-c` runs it on x86-64, aarch64 and armhf (qemu-user)
 * and fails unless the three outputs are identical: the firmware on the Pi
 * computes the attitude the trainer computed on a PC from the same counts.
 *
 * The filter's state (the quaternion, the bias) is printed with %a, every
 * bit: it uses + - * / and sqrt only, which IEEE 754 rounds the same
 * everywhere.  The Euler angles come from libm's atan2 and asin, which may
 * differ in the last bit between targets (measured: glibc's asin on
 * aarch64 gave 1 ulp more for 1 of these 1,200 angles), so they are
 * printed to 1e-12 rad, far below any sensing bin.
 *
 * Inputs: 20,000 ticks of chip counts from integer arithmetic only (a
 * body rocking in roll and pitch with the accelerometer agreeing, plus a
 * deterministic dither), the start-up bias over the first 50, then one
 * filter update per tick at 50 Hz.
 */
#include <stdio.h>

#include "nl_imu.h"

/* The counts of tick t: a triangle-wave roll/pitch rate (LSB) and the
 * gravity counts of a +-0.3 rad tilt, in integers (no libm on the input
 * side, so the inputs are the same on every target by construction). */
static void counts_at(long t, int16_t c[6])
{
    long tri = (t % 200) < 100 ? (t % 200) - 50 : 150 - (t % 200); /* -50..50 */
    long dither = (t * 7919L) % 13 - 6;
    c[0] = (int16_t)(-20 * tri + dither);          /* ax: pitch tilt */
    c[1] = (int16_t)(30 * tri - dither);           /* ay: roll tilt */
    c[2] = (int16_t)(8192 - (tri * tri) / 2);      /* az: ~1 g at 4 g range */
    c[3] = (int16_t)((t % 200) < 100 ? 40 : -40);  /* gx: roll rate */
    c[4] = (int16_t)((t % 100) < 50 ? -25 : 25);   /* gy */
    c[5] = (int16_t)(dither);                      /* gz */
}

int main(void)
{
    nl_imu_bias b;
    nl_attitude a;
    double acc[3], gyr[3], bias[3] = {0, 0, 0}, mean[3];
    int16_t c[6];
    long t;
    int i;
    nl_imu_bias_reset(&b);
    for (t = 0; t < 50; t++) {
        int16_t still[6] = {3, -2, 8190, 5, -4, 2};
        still[0] = (int16_t)(still[0] + t % 3);
        nl_imu_from_counts(still, 8192.0, 65.5, acc, gyr);
        nl_imu_bias_add(&b, acc, gyr);
    }
    printf("bias %d", nl_imu_bias_finish(&b, NL_IMU_STILL_GYRO_STD,
                                         NL_IMU_STILL_ACCEL_STD, mean));
    for (i = 0; i < 3; i++) {
        bias[i] = mean[i];
        printf(" %a", mean[i]);
    }
    printf("\n");
    nl_attitude_init(&a, NL_ATTITUDE_KP, 0.0);
    for (t = 0; t < 20000; t++) {
        counts_at(t, c);
        nl_imu_from_counts(c, 8192.0, 65.5, acc, gyr);
        for (i = 0; i < 3; i++)
            gyr[i] -= bias[i];
        nl_attitude_update(&a, acc, gyr, 0.02);
        if (t % 50 == 0)
            printf("%ld %.12f %.12f %.12f %a %a %a %a\n", t, a.roll, a.pitch,
                   a.yaw, a.q[0], a.q[1], a.q[2], a.q[3]);
    }
    /* the heading: the filter's yaw fused with AK8963 counts of a field
     * whose heading turns by one count-derived step per tick (integers in,
     * so the same inputs everywhere), through the wrap at pi */
    {
        nl_heading h;
        const uint8_t asa[3] = {128, 120, 140};
        const double off[3] = {1.5, -2.0, 3.0};
        double scale[3], mag[3];
        int16_t m[3];
        nl_imu_mag_scale(asa, scale);
        nl_heading_init(&h);
        for (t = 0; t < 5000; t++) {
            long k = t % 400;
            /* the field turning in the horizontal plane: a square path of
             * integer counts around (0, 0), 45 uT down */
            m[0] = (int16_t)(k < 100 ? 130 : k < 200 ? 130 - 2 * (k - 100) :
                             k < 300 ? -70 : -70 + 2 * (k - 300));
            m[1] = (int16_t)(k < 100 ? -100 + 2 * k : k < 200 ? 100 :
                             k < 300 ? 100 - 2 * (k - 200) : -100);
            m[2] = 300;
            nl_imu_mag_from_counts(m, scale, off, mag);
            nl_heading_update(&h, nl_heading_wrap(0.01 * (double)(t % 700)), t % 2 == 0,
                              nl_imu_mag_heading(mag, 0.05, -0.03), 0.5, 0.02);
            if (t % 50 == 0)
                printf("heading %ld %a %a %a %.12f\n", t, mag[0], mag[1], mag[2], h.yaw);
        }
    }
    return 0;
}
