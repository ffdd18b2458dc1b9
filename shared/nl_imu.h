/*
 * nl_imu.h - the IMU front end shared by the firmware and the simulator:
 * raw counts to SI units, the start-up gyro bias, and the Mahony attitude
 * filter that gives the roll, pitch and body rates the sensing
 * (nl_quad_sense) sees.
 *
 * It also holds what the firmware, the chip models and the bring-up tools
 * must agree on about the MPU-6050 family (WHO_AM_I, full-scale ranges and
 * their sensitivities, the low-pass filter and sample-rate divider, the
 * temperature formula) and the key table of the IMU settings file
 * (imu.ini), which the firmware's inih handler and the Python loader both
 * call, so the two accept exactly the same files.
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
    NL_IMU_EMOVING = -2,    /* bias: too few samples, or the body moved */
    NL_IMU_ESECTION = -3,   /* settings: unknown INI section */
    NL_IMU_EKEY = -4,       /* settings: unknown key in a known section */
    NL_IMU_EVALUE = -5      /* settings: value not of the key's form or range */
};

/* Message for a status code: static string, never NULL. */
const char *nl_imu_strerror(int status);

/* ---- the MPU-6050 family ------------------------------------------------ */

/* The parts (imu.ini [imu] type).  AUTO: whichever WHO_AM_I says. */
enum nl_imu_type {
    NL_IMU_TYPE_AUTO = 0,
    NL_IMU_TYPE_MPU6050 = 1,
    NL_IMU_TYPE_MPU6500 = 2,
    NL_IMU_TYPE_MPU9250 = 3
};
#define NL_IMU_TYPES 4

/* "auto", "mpu6050", "mpu6500", "mpu9250" (imu.ini's spelling); NULL for
 * a value that is not an enum nl_imu_type. */
const char *nl_imu_type_name(int type);
/* The part a WHO_AM_I value (register 0x75) names: 0x68 MPU-6050, 0x70
 * MPU-6500, 0x71 MPU-9250 and 0x73 MPU-9255 (an MPU-9250 for this
 * project); NL_IMU_TYPE_AUTO for anything else (not of the family). */
int nl_imu_type_for_who(uint32_t who_am_i);
/* The WHO_AM_I a part answers (0x68, 0x70, 0x71); 0 for AUTO or a bad
 * type. */
uint32_t nl_imu_who_am_i(int type);

/* Full-scale ranges: FS_SEL (GYRO_CONFIG bits 4:3) and AFS_SEL
 * (ACCEL_CONFIG bits 4:3) take NL_IMU_FS_SELS values, 0..3. */
#define NL_IMU_FS_SELS 4
/* Range of an AFS_SEL value: 2, 4, 8, 16 g; 0 for AFS_SEL > 3. */
uint32_t nl_imu_accel_range_g(uint32_t afs_sel);
/* Range of an FS_SEL value: 250, 500, 1000, 2000 deg/s; 0 for FS_SEL > 3. */
uint32_t nl_imu_gyro_range_dps(uint32_t fs_sel);
/* Sensitivity of an accelerometer range as the datasheets print it (LSB
 * per g): 16384, 8192, 4096, 2048 at 2, 4, 8, 16 g; 0.0 for a range the
 * chip lacks. */
double nl_imu_accel_lsb_per_g(uint32_t range_g);
/* Sensitivity of a gyro range (LSB per deg/s): 131, 65.5, 32.8, 16.4 at
 * 250, 500, 1000, 2000 deg/s; 0.0 for a range the chip lacks. */
double nl_imu_gyro_lsb_per_dps(uint32_t range_dps);

/* Digital low-pass filter: CONFIG bits 2:0 (DLPF_CFG) 0..6 by bandwidth. */
#define NL_IMU_DLPF_CFGS 7
/* Bandwidth (Hz) of DLPF_CFG 0..6: 260, 184, 94, 44, 21, 10, 5 (the
 * MPU-6050's accelerometer bands; the 6500/9250 use the same index for
 * nearly the same bands); 0 for DLPF_CFG > 6. */
uint32_t nl_imu_dlpf_hz(uint32_t dlpf_cfg);
/* DLPF_CFG for a bandwidth in Hz, -1 if it is not one of the table. */
int nl_imu_dlpf_cfg_for_hz(uint32_t hz);
/* SMPLRT_DIV for a sample rate (Hz, > 0): the gyro output rate is 8 kHz
 * with DLPF_CFG 0 and 1 kHz with the filter on, divided by (1 +
 * SMPLRT_DIV); the divider is output / rate - 1 (rounded down, so the rate
 * is never below the one asked for), 0..255. */
uint32_t nl_imu_smplrt_div(uint32_t sample_rate_hz, uint32_t dlpf_cfg);

/* Temperature (deg C) of the TEMP_OUT count: MPU-6050 count / 340 +
 * 36.53 (register map 4.18); MPU-6500/9250 count / 333.87 + 21 (register
 * map 4.23, RoomTemp_Offset 0 assumed).  AUTO reads as an MPU-6050. */
double nl_imu_temp_c(int16_t count, int type);
/* The inverse for the chip models: the count of temp_c, rounded to the
 * nearest (floor(v + 0.5)) and saturated at the 16-bit limits. */
int16_t nl_imu_temp_count(double temp_c, int type);

/* ---- counts to SI ------------------------------------------------------ */

/* counts: ax ay az gx gy gz as the chip's signed 16-bit registers hold
 * them; accel_lsb_per_g, gyro_lsb_per_dps: the sensitivities of the
 * configured ranges (nl_imu_accel_lsb_per_g, nl_imu_gyro_lsb_per_dps).  Writes
 * accel (m/s^2) = counts / lsb_per_g * NL_IMU_G and gyro (rad/s) =
 * counts / lsb_per_dps * pi / 180; no calibration applied. */
void nl_imu_from_counts(const int16_t counts[6], double accel_lsb_per_g,
                        double gyro_lsb_per_dps, double accel[3],
                        double gyro[3]);
/* The inverse, as the chip measures (its models and the simulator use it):
 * accel (m/s^2) times accel_lsb_per_g / NL_IMU_G and gyro (rad/s) times
 * gyro_lsb_per_dps * 180 / pi, each rounded to the nearest count
 * (floor(v + 0.5)) and saturated at the 16-bit limits as the chip
 * saturates; counts: ax ay az gx gy gz. */
void nl_imu_to_counts(const double accel[3], const double gyro[3],
                      double accel_lsb_per_g, double gyro_lsb_per_dps,
                      int16_t counts[6]);

/* ---- the IMU settings file (imu.ini) --------------------------------------- */

/* Every field is one key of imu.ini, [section] key, its form and range as
 * commented; nl_imu_cfg_default gives each its default (in brackets).  The
 * firmware reads the file with inih, the bring-up tools with configparser,
 * both through nl_imu_cfg_set; `needsbot imu` writes it. */
typedef struct nl_imu_cfg {
    int type;                 /* [imu] type: auto mpu6050 mpu6500 mpu9250
                                 (enum nl_imu_type) [auto: by WHO_AM_I] */
    uint32_t bus;             /* [imu] bus: I2C bus number 0..255 [1]; the
                                 tools' /dev/i2c-N (the firmware takes its
                                 bus from its own config) */
    uint16_t address;         /* [imu] address: 0x68 (AD0 low) or 0x69 (AD0
                                 high) [0: not set, probe 0x68 then 0x69] */
    uint32_t sample_rate_hz;  /* [imu] sample_rate_hz: 4..1000 [100] */
    uint32_t gyro_range_dps;  /* [imu] gyro_range_dps: 250 500 1000 2000 [500] */
    uint32_t accel_range_g;   /* [imu] accel_range_g: 2 4 8 16 [4] */
    uint32_t dlpf_hz;         /* [imu] dlpf_hz: 260 184 94 44 21 10 5 [44] */
    double gyro_bias[3];      /* [calibration] gyro_bias_x, _y, _z: rad/s,
                                 subtracted, -1..1 [0] */
    double accel_offset[3];   /* [calibration] accel_offset_x, _y, _z: m/s^2,
                                 subtracted, -5..5 [0] */
    double accel_scale[3];    /* [calibration] accel_scale_x, _y, _z:
                                 multiplied after the offset, 0.5..1.5 [1] */
    int calibrated;           /* [calibration] calibrated: 0 or 1 (also
                                 false/true, no/yes) [0] */
    double mag_gain;          /* [imu] mag_gain: 1/s, 0..10, how fast the
                                 MPU-9250's magnetometer pulls the heading
                                 (nl_heading_update); 0 = gyro only [0.2:
                                 a 5 s time constant, long against the
                                 servos' current spikes, short against a
                                 bias-corrected gyro's drift] */
    double mag_offset[3];     /* [calibration] mag_offset_x, _y, _z: uT,
                                 the hard-iron offsets in the body frame,
                                 subtracted, -1000..1000 [0] (needsbot
                                 mag-cal writes them) */
} nl_imu_cfg;

/* The defaults (in brackets above).  NL_IMU_OK or NL_IMU_EINVAL (NULL). */
int nl_imu_cfg_default(nl_imu_cfg *c);

/* Set one key from its text value (as an inih handler gets it: section,
 * key and value strings, the value without comments).  Whole numbers are
 * read with strtoul base 0 (0x68 is hex; no sign), numbers with strtod;
 * trailing spaces are allowed, anything else after the value is an error;
 * the calibration bounds are plausibility bounds (beyond them the
 * calibration failed).  Every key is optional.  Returns NL_IMU_OK,
 * NL_IMU_ESECTION (not [imu] or [calibration]), NL_IMU_EKEY (unknown key
 * in that section), NL_IMU_EVALUE (not of the key's form or out of its
 * range; nl_imu_cfg_rule says what is) or NL_IMU_EINVAL (NULL).
 * inih: return nl_imu_cfg_set(...) == NL_IMU_OK from the handler. */
int nl_imu_cfg_set(nl_imu_cfg *c, const char *section, const char *key,
                   const char *value);

/* Check a filled struct (one set from code) against the same rules:
 * NL_IMU_OK, or NL_IMU_EVALUE with *section and *key (each may be NULL)
 * pointing to static strings naming the first bad field, e.g.
 * "imu", "gyro_range_dps"; NL_IMU_EINVAL for NULL c. */
int nl_imu_cfg_check(const nl_imu_cfg *c, const char **section,
                     const char **key);

/* The fix for a message about a key, a static string: what the key takes
 * ("250, 500, 1000 or 2000"); for an unknown key, the keys of its section;
 * for an unknown section, the sections.  NULL only for NULL arguments. */
const char *nl_imu_cfg_rule(const char *section, const char *key);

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

/* ---- heading: the MPU-9250's magnetometer (AK8963) ----------------------- */

/* The AK8963 sits behind the MPU-9250's I2C bypass (INT_PIN_CFG BYPASS_EN)
 * at 7-bit address 0x0C (AK8963 datasheet 8.1); WIA (register 0x00) reads
 * 0x48. */
#define NL_AK8963_ADDRESS 0x0C
#define NL_AK8963_WIA 0x48
/* 16-bit output (CNTL1 BIT = 1): 0.15 uT per LSB (datasheet 5.1). */
#define NL_AK8963_UT_PER_LSB 0.15

/* The scale (uT per count) of each AK8963 axis from its fuse-ROM
 * sensitivity adjustment ASA (registers 0x10..0x12): H_adj = H ((ASA -
 * 128) * 0.5 / 128 + 1) (datasheet 8.3.11), times NL_AK8963_UT_PER_LSB. */
void nl_imu_mag_scale(const uint8_t asa[3], double scale[3]);

/* counts: HX HY HZ as the AK8963 holds them (its own axes); scale: from
 * nl_imu_mag_scale; offset: the hard-iron offsets (uT, body frame).
 * Writes the field in the body frame (uT): the AK8963's x is the
 * MPU-9250's y, its y the MPU's x, its z the MPU's -z (MPU-9250 product
 * specification 9.1), minus offset. */
void nl_imu_mag_from_counts(const int16_t counts[3], const double scale[3],
                            const double offset[3], double mag[3]);

/* The inverse, as the chip measures (the chip models): the body-frame
 * field mag (uT, offsets included: what the chip sees) to HX HY HZ counts
 * for the unit scale of asa 128 (NL_AK8963_UT_PER_LSB), rounded to the
 * nearest (floor(v + 0.5)), saturated at +-32760 (the 16-bit range,
 * datasheet 8.3.5). */
void nl_imu_mag_to_counts(const double mag[3], int16_t counts[3]);

/* The tilt-compensated magnetic heading (rad, -pi..pi): the yaw of the
 * body about the world's z axis counted counter-clockwise from the
 * horizontal field, as the attitude's yaw is.  mag: body-frame field
 * (uT); roll, pitch: the attitude (rad, nl_attitude).  The field is
 * rotated level, h = Ry(pitch) Rx(roll) mag, and the heading is
 * atan2(-h_y, h_x).  0 for a field with no horizontal part. */
double nl_imu_mag_heading(const double mag[3], double roll, double pitch);

/* The heading of the controller: the gyro's yaw (nl_attitude) for the
 * turns, pulled toward the magnetometer's heading when one is read. */
typedef struct nl_heading {
    double yaw;               /* rad, -pi..pi */
    double last_att_yaw;      /* the attitude's yaw at the last update */
    int started;              /* 0 until the first update */
} nl_heading;

/* Wrap an angle (rad) into -pi..pi, once (for values in -3 pi..3 pi). */
double nl_heading_wrap(double a);

/* Unstarted: the first update takes the attitude's yaw. */
void nl_heading_init(nl_heading *h);

/* One tick: yaw += wrap(att_yaw - last_att_yaw) (the gyro's turn); then,
 * if have_mag, yaw += min(1, gain dt) wrap(mag_yaw - yaw), all wrapped
 * into -pi..pi.  The first call sets yaw = att_yaw (or mag_yaw when
 * have_mag and gain > 0).  gain (1/s) >= 0, dt (s) > 0. */
void nl_heading_update(nl_heading *h, double att_yaw, int have_mag,
                       double mag_yaw, double gain, double dt);

#ifdef __cplusplus
}
#endif

#endif /* NL_IMU_H */
