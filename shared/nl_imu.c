/*
 * nl_imu.c - the MPU-6050 family's numbers, the imu.ini key table, IMU
 * counts to SI and back, start-up gyro bias, Mahony attitude filter.
 * See nl_imu.h.  The arithmetic is written out in a fixed order (and the
 * builds use -ffp-contract=off) so that the firmware and the simulator,
 * built from this file, compute the same attitude bit for bit.
 */
#include "nl_imu.h"

#include <errno.h>
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#define IMU_PI 3.14159265358979323846
#define DEG2RAD (IMU_PI / 180.0)
#define HALF_PI 1.5707963267948966

const char *nl_imu_strerror(int status)
{
    switch (status) {
    case NL_IMU_OK: return "ok";
    case NL_IMU_EINVAL: return "invalid argument (NULL pointer or value out of range): check the call";
    case NL_IMU_EMOVING: return "the robot moved (or too few samples) while the gyro bias was measured: keep it still and measure again";
    case NL_IMU_ESECTION: return "unknown section";
    case NL_IMU_EKEY: return "unknown key";
    case NL_IMU_EVALUE: return "bad value";
    default: return "unknown nl_imu status code";
    }
}

/* ---- the MPU-6050 family ------------------------------------------------------ */

static const char *const type_names[NL_IMU_TYPES] = {
    "auto", "mpu6050", "mpu6500", "mpu9250"};

const char *nl_imu_type_name(int type)
{
    return type >= 0 && type < NL_IMU_TYPES ? type_names[type] : NULL;
}

int nl_imu_type_for_who(uint32_t who_am_i)
{
    switch (who_am_i) {
    case 0x68: return NL_IMU_TYPE_MPU6050;
    case 0x70: return NL_IMU_TYPE_MPU6500;
    case 0x71:                        /* MPU-9250 */
    case 0x73: return NL_IMU_TYPE_MPU9250; /* MPU-9255: the same here */
    default: return NL_IMU_TYPE_AUTO;
    }
}

uint32_t nl_imu_who_am_i(int type)
{
    switch (type) {
    case NL_IMU_TYPE_MPU6050: return 0x68;
    case NL_IMU_TYPE_MPU6500: return 0x70;
    case NL_IMU_TYPE_MPU9250: return 0x71;
    default: return 0;
    }
}

/* Register map 4.4 and 4.5 (MPU-6000/6050 rev 4.2; the 6500/9250 print the
 * same sensitivities): each range doubles the last and halves the LSB. */
static const double accel_lsb[NL_IMU_FS_SELS] = {16384.0, 8192.0, 4096.0, 2048.0};
static const double gyro_lsb[NL_IMU_FS_SELS] = {131.0, 65.5, 32.8, 16.4};

uint32_t nl_imu_accel_range_g(uint32_t afs_sel)
{
    return afs_sel < NL_IMU_FS_SELS ? 2u << afs_sel : 0;
}

uint32_t nl_imu_gyro_range_dps(uint32_t fs_sel)
{
    return fs_sel < NL_IMU_FS_SELS ? 250u << fs_sel : 0;
}

/* The sensitivity of a range: lsb[i] for the FS_SEL / AFS_SEL i whose
 * range it is (range_of), 0.0 if none is. */
static double lsb_of(uint32_t range, uint32_t (*range_of)(uint32_t),
                     const double lsb[NL_IMU_FS_SELS])
{
    uint32_t i;
    for (i = 0; i < NL_IMU_FS_SELS; i++)
        if (range_of(i) == range)
            return lsb[i];
    return 0.0;
}

double nl_imu_accel_lsb_per_g(uint32_t range_g)
{
    return lsb_of(range_g, nl_imu_accel_range_g, accel_lsb);
}

double nl_imu_gyro_lsb_per_dps(uint32_t range_dps)
{
    return lsb_of(range_dps, nl_imu_gyro_range_dps, gyro_lsb);
}

/* Register map 4.3, DLPF_CFG 0..6 (the accelerometer's bandwidths). */
static const uint32_t dlpf_bands_hz[NL_IMU_DLPF_CFGS] = {260, 184, 94, 44, 21, 10, 5};

uint32_t nl_imu_dlpf_hz(uint32_t dlpf_cfg)
{
    return dlpf_cfg < NL_IMU_DLPF_CFGS ? dlpf_bands_hz[dlpf_cfg] : 0;
}

int nl_imu_dlpf_cfg_for_hz(uint32_t hz)
{
    int i;
    for (i = 0; i < NL_IMU_DLPF_CFGS; i++)
        if (dlpf_bands_hz[i] == hz)
            return i;
    return -1;
}

uint32_t nl_imu_smplrt_div(uint32_t sample_rate_hz, uint32_t dlpf_cfg)
{
    /* Register map 4.2: gyro output 8 kHz with the DLPF off (DLPF_CFG 0),
     * else 1 kHz; sample rate = output / (1 + SMPLRT_DIV). */
    uint32_t out_hz = dlpf_cfg == 0 ? 8000u : 1000u, div;
    if (sample_rate_hz == 0)
        return 255;
    div = out_hz / sample_rate_hz;
    div = div == 0 ? 0 : div - 1;
    return div > 255 ? 255 : div;
}

double nl_imu_temp_c(int16_t count, int type)
{
    if (type == NL_IMU_TYPE_MPU6500 || type == NL_IMU_TYPE_MPU9250)
        return count / 333.87 + 21.0;
    return count / 340.0 + 36.53;
}

static int16_t saturate16(double v)
{
    double c = floor(v + 0.5);
    if (c < -32768.0)
        return -32768;
    if (c > 32767.0)
        return 32767;
    return (int16_t)c;
}

int16_t nl_imu_temp_count(double temp_c, int type)
{
    if (type == NL_IMU_TYPE_MPU6500 || type == NL_IMU_TYPE_MPU9250)
        return saturate16((temp_c - 21.0) * 333.87);
    return saturate16((temp_c - 36.53) * 340.0);
}

/* ---- imu.ini key table ---------------------------------------------------------- */

enum key_kind { K_TYPE, K_U32, K_U16, K_DOUBLE, K_BOOL };

typedef struct imu_key {
    const char *section;
    const char *key;
    size_t offset;
    enum key_kind kind;
    int (*ok)(uint32_t v);        /* K_U32 / K_U16: is v allowed */
    double lo, hi;                /* K_DOUBLE: bounds */
    const char *rule;             /* what it takes, for messages */
} imu_key;

static int bus_ok(uint32_t v) { return v <= 255; }
static int address_ok(uint32_t v) { return v == 0x68 || v == 0x69; }
static int rate_ok(uint32_t v) { return v >= 4 && v <= 1000; }
static int gyro_ok(uint32_t v) { return nl_imu_gyro_lsb_per_dps(v) > 0.0; }
static int accel_ok(uint32_t v) { return nl_imu_accel_lsb_per_g(v) > 0.0; }
static int dlpf_ok(uint32_t v) { return nl_imu_dlpf_cfg_for_hz(v) >= 0; }

#define CFG(field) offsetof(nl_imu_cfg, field)
#define U32(key, field, ok, rule) {"imu", key, CFG(field), K_U32, ok, 0, 0, rule}
/* x, y, z of one [calibration] vector, with its plausibility bounds. */
#define AXES(key, field, lo, hi, rule) \
    {"calibration", key "_x", CFG(field), K_DOUBLE, NULL, lo, hi, rule}, \
    {"calibration", key "_y", CFG(field) + sizeof(double), K_DOUBLE, NULL, lo, hi, rule}, \
    {"calibration", key "_z", CFG(field) + 2 * sizeof(double), K_DOUBLE, NULL, lo, hi, rule}

static const imu_key imu_keys[] = {
    {"imu", "type", CFG(type), K_TYPE, NULL, 0, 0,
     "auto, mpu6050, mpu6500 or mpu9250"},
    U32("bus", bus, bus_ok, "an I2C bus number 0..255 (1: the Pi's header pins 3 and 5)"),
    {"imu", "address", CFG(address), K_U16, address_ok, 0, 0,
     "0x68 (AD0 low) or 0x69 (AD0 high)"},
    U32("sample_rate_hz", sample_rate_hz, rate_ok,
        "a whole number of Hz, 4..1000 (100 suits the 50 Hz loop)"),
    U32("gyro_range_dps", gyro_range_dps, gyro_ok, "250, 500, 1000 or 2000"),
    U32("accel_range_g", accel_range_g, accel_ok, "2, 4, 8 or 16"),
    U32("dlpf_hz", dlpf_hz, dlpf_ok, "260, 184, 94, 44, 21, 10 or 5"),
    /* Bounds: a bias or offset beyond them is a failed calibration (the
     * robot moved, or the wrong face was up), not a sensor. */
    AXES("gyro_bias", gyro_bias, -1.0, 1.0,
         "a number of rad/s, -1..1; beyond that the calibration failed: "
         "run needsbot imu --calibrate again"),
    AXES("accel_offset", accel_offset, -5.0, 5.0,
         "a number of m/s^2, -5..5; beyond that the calibration failed: "
         "run needsbot imu --calibrate again"),
    AXES("accel_scale", accel_scale, 0.5, 1.5,
         "a number 0.5..1.5; beyond that the calibration failed: run "
         "needsbot imu --calibrate again"),
    {"calibration", "calibrated", CFG(calibrated), K_BOOL, NULL, 0, 0, "0 or 1"},
    {"imu", "mag_gain", CFG(mag_gain), K_DOUBLE, NULL, 0.0, 10.0,
     "a number of 1/s, 0..10 (0: heading from the gyro only)"},
    /* The AK8963 measures +-4912 uT; a hard-iron offset near that leaves no
     * range for the earth's 25..65 uT: beyond 1000 uT the robot's own
     * field swamps the sensor (move it away from the motors' magnets). */
    AXES("mag_offset", mag_offset, -1000.0, 1000.0,
         "a number of uT, -1000..1000; beyond that the calibration failed: "
         "run needsbot mag-cal again"),
};
#define N_IMU_KEYS (sizeof imu_keys / sizeof imu_keys[0])

static const char *const section_keys[2][2] = {
    {"imu", "the keys of [imu] are type, bus, address, sample_rate_hz, "
            "gyro_range_dps, accel_range_g, dlpf_hz, mag_gain"},
    {"calibration", "the keys of [calibration] are gyro_bias_x, gyro_bias_y, "
                    "gyro_bias_z, accel_offset_x, accel_offset_y, "
                    "accel_offset_z, accel_scale_x, accel_scale_y, "
                    "accel_scale_z, calibrated, mag_offset_x, mag_offset_y, "
                    "mag_offset_z"}};

int nl_imu_cfg_default(nl_imu_cfg *c)
{
    int i;
    if (!c)
        return NL_IMU_EINVAL;
    memset(c, 0, sizeof *c);
    c->type = NL_IMU_TYPE_AUTO;
    c->bus = 1;
    c->address = 0;
    c->sample_rate_hz = 100;
    c->gyro_range_dps = 500;
    c->accel_range_g = 4;
    c->dlpf_hz = 44;
    for (i = 0; i < 3; i++)
        c->accel_scale[i] = 1.0;
    c->calibrated = 0;
    c->mag_gain = 0.2;
    return NL_IMU_OK;
}

/* Only spaces or tabs after a number (inih strips the rest). */
static int blank(const char *s)
{
    while (*s == ' ' || *s == '\t')
        s++;
    return *s == '\0';
}

/* The firmware's number forms: a whole number (strtoul base 0, no sign). */
static int parse_ulong(const char *s, unsigned long *out)
{
    char *end;
    unsigned long v;
    if (!*s || *s == '-')
        return NL_IMU_EVALUE;
    errno = 0;
    v = strtoul(s, &end, 0);
    if (end == s || errno || !blank(end))
        return NL_IMU_EVALUE;
    *out = v;
    return NL_IMU_OK;
}

/* A finite number (strtod). */
static int parse_double(const char *s, double *out)
{
    char *end;
    double v;
    errno = 0;
    v = strtod(s, &end);
    if (end == s || errno || !isfinite(v) || !blank(end))
        return NL_IMU_EVALUE;
    *out = v;
    return NL_IMU_OK;
}

static int parse_bool(const char *s, int *out)
{
    if (!strcmp(s, "1") || !strcmp(s, "true") || !strcmp(s, "yes"))
        *out = 1;
    else if (!strcmp(s, "0") || !strcmp(s, "false") || !strcmp(s, "no"))
        *out = 0;
    else
        return NL_IMU_EVALUE;
    return NL_IMU_OK;
}

static int known_section(const char *section)
{
    return !strcmp(section, "imu") || !strcmp(section, "calibration");
}

static const imu_key *find_key(const char *section, const char *key)
{
    size_t i;
    for (i = 0; i < N_IMU_KEYS; i++)
        if (!strcmp(section, imu_keys[i].section) && !strcmp(key, imu_keys[i].key))
            return &imu_keys[i];
    return NULL;
}

int nl_imu_cfg_set(nl_imu_cfg *c, const char *section, const char *key,
                   const char *value)
{
    const imu_key *k;
    char *field;
    unsigned long u;
    double d;
    int i, st;
    if (!c || !section || !key || !value)
        return NL_IMU_EINVAL;
    if (!known_section(section))
        return NL_IMU_ESECTION;
    if (!(k = find_key(section, key)))
        return NL_IMU_EKEY;
    field = (char *)c + k->offset;
    switch (k->kind) {
    case K_TYPE:
        for (i = 0; i < NL_IMU_TYPES; i++)
            if (!strcmp(value, type_names[i])) {
                *(int *)field = i;
                return NL_IMU_OK;
            }
        return NL_IMU_EVALUE;
    case K_U32:
    case K_U16:
        if ((st = parse_ulong(value, &u)) != NL_IMU_OK)
            return st;
        if ((uint32_t)u != u || !k->ok((uint32_t)u))
            return NL_IMU_EVALUE;
        if (k->kind == K_U16)
            *(uint16_t *)field = (uint16_t)u;
        else
            *(uint32_t *)field = (uint32_t)u;
        return NL_IMU_OK;
    case K_DOUBLE:
        if ((st = parse_double(value, &d)) != NL_IMU_OK)
            return st;
        if (d < k->lo || d > k->hi)
            return NL_IMU_EVALUE;
        *(double *)field = d;
        return NL_IMU_OK;
    case K_BOOL:
        return parse_bool(value, (int *)field);
    }
    return NL_IMU_EINVAL;
}

int nl_imu_cfg_check(const nl_imu_cfg *c, const char **section,
                     const char **key)
{
    size_t i;
    if (section)
        *section = NULL;
    if (key)
        *key = NULL;
    if (!c)
        return NL_IMU_EINVAL;
    for (i = 0; i < N_IMU_KEYS; i++) {
        const imu_key *k = &imu_keys[i];
        const char *field = (const char *)c + k->offset;
        int bad = 0;
        switch (k->kind) {
        case K_TYPE:
            bad = nl_imu_type_name(*(const int *)field) == NULL;
            break;
        case K_U32:
            bad = !k->ok(*(const uint32_t *)field);
            break;
        case K_U16:
            /* address 0: not set, the driver probes (the default) */
            bad = *(const uint16_t *)field != 0 && !k->ok(*(const uint16_t *)field);
            break;
        case K_DOUBLE: {
            double d = *(const double *)field;
            bad = !(d >= k->lo && d <= k->hi);
            break;
        }
        case K_BOOL:
            bad = *(const int *)field != 0 && *(const int *)field != 1;
            break;
        }
        if (bad) {
            if (section)
                *section = k->section;
            if (key)
                *key = k->key;
            return NL_IMU_EVALUE;
        }
    }
    return NL_IMU_OK;
}

const char *nl_imu_cfg_rule(const char *section, const char *key)
{
    const imu_key *k;
    int i;
    if (!section || !key)
        return NULL;
    if ((k = find_key(section, key)))
        return k->rule;
    for (i = 0; i < 2; i++)
        if (!strcmp(section, section_keys[i][0]))
            return section_keys[i][1];
    return "the sections are [imu] and [calibration]";
}

/* ---- counts and SI ---------------------------------------------------------- */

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

void nl_imu_to_counts(const double accel[3], const double gyro[3],
                      double accel_lsb_per_g, double gyro_lsb_per_dps,
                      int16_t counts[6])
{
    double a = accel_lsb_per_g / NL_IMU_G, g = gyro_lsb_per_dps * 180.0 / IMU_PI;
    int i;
    for (i = 0; i < 3; i++) {
        counts[i] = saturate16(accel[i] * a);
        counts[3 + i] = saturate16(gyro[i] * g);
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

/* ---- heading: the magnetometer ------------------------------------------ */

#define HEADING_PI 3.14159265358979323846

void nl_imu_mag_scale(const uint8_t asa[3], double scale[3])
{
    int i;
    for (i = 0; i < 3; i++)
        scale[i] = (((double)asa[i] - 128.0) * 0.5 / 128.0 + 1.0) *
                   NL_AK8963_UT_PER_LSB;
}

void nl_imu_mag_from_counts(const int16_t counts[3], const double scale[3],
                            const double offset[3], double mag[3])
{
    double h0 = counts[0] * scale[0], h1 = counts[1] * scale[1],
           h2 = counts[2] * scale[2];
    mag[0] = h1 - offset[0];
    mag[1] = h0 - offset[1];
    mag[2] = -h2 - offset[2];
}

static int16_t mag_count(double ut)
{
    double v = floor(ut / NL_AK8963_UT_PER_LSB + 0.5);
    /* 32760: the AK8963's 16-bit output range (datasheet 8.3.5) */
    if (v > 32760.0)
        v = 32760.0;
    if (v < -32760.0)
        v = -32760.0;
    return (int16_t)v;
}

void nl_imu_mag_to_counts(const double mag[3], int16_t counts[3])
{
    counts[0] = mag_count(mag[1]);
    counts[1] = mag_count(mag[0]);
    counts[2] = mag_count(-mag[2]);
}

double nl_imu_mag_heading(const double mag[3], double roll, double pitch)
{
    double cr = cos(roll), sr = sin(roll), cp = cos(pitch), sp = sin(pitch);
    /* Rx(roll) then Ry(pitch): the field as a level body would see it */
    double vy = mag[1] * cr - mag[2] * sr;
    double vz = mag[1] * sr + mag[2] * cr;
    double hx = mag[0] * cp + vz * sp;
    if (hx == 0.0 && vy == 0.0)
        return 0.0;
    return atan2(-vy, hx);
}

double nl_heading_wrap(double a)
{
    if (a > HEADING_PI)
        a -= 2.0 * HEADING_PI;
    else if (a < -HEADING_PI)
        a += 2.0 * HEADING_PI;
    return a;
}

void nl_heading_init(nl_heading *h)
{
    memset(h, 0, sizeof *h);
}

void nl_heading_update(nl_heading *h, double att_yaw, int have_mag,
                       double mag_yaw, double gain, double dt)
{
    double k = gain * dt;
    if (!h->started) {
        h->yaw = have_mag && gain > 0.0 ? mag_yaw : att_yaw;
        h->last_att_yaw = att_yaw;
        h->started = 1;
        return;
    }
    h->yaw = nl_heading_wrap(h->yaw + nl_heading_wrap(att_yaw - h->last_att_yaw));
    h->last_att_yaw = att_yaw;
    if (have_mag && gain > 0.0)
        h->yaw = nl_heading_wrap(h->yaw + (k < 1.0 ? k : 1.0) *
                                 nl_heading_wrap(mag_yaw - h->yaw));
}
