/*
 * nl_quad.c - quadruped sensing, kinematics, primitive sets and the INI key
 * tables of robot.ini and policy.ini.  See nl_quad.h; no I/O, no malloc.
 */
#include "nl_quad.h"

#include "nl_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* pi to double precision (M_PI is not C99). */
#define NLQ_PI 3.14159265358979323846

/* ---- names and messages ------------------------------------------------- */

static const char *const joint_names[NL_QUAD_JOINTS] = {
    "fl_abd", "fl_hip", "fl_knee", "fr_abd", "fr_hip", "fr_knee",
    "rl_abd", "rl_hip", "rl_knee", "rr_abd", "rr_hip", "rr_knee"};

/* INI section of each joint, "joint." + name, kept static for check(). */
static const char *const joint_sections[NL_QUAD_JOINTS] = {
    "joint.fl_abd", "joint.fl_hip", "joint.fl_knee",
    "joint.fr_abd", "joint.fr_hip", "joint.fr_knee",
    "joint.rl_abd", "joint.rl_hip", "joint.rl_knee",
    "joint.rr_abd", "joint.rr_hip", "joint.rr_knee"};

const char *nl_quad_joint_name(uint32_t joint)
{
    return joint < NL_QUAD_JOINTS ? joint_names[joint] : NULL;
}

const char *nl_quad_strerror(int status)
{
    switch (status) {
    case NL_QUAD_OK: return "ok";
    case NL_QUAD_EINVAL: return "invalid argument (NULL pointer or value out of range): check the call";
    case NL_QUAD_ESECTION: return "unknown section: check its spelling against shared/robot.ini (or policy.ini: [sense], [primitives])";
    case NL_QUAD_EKEY: return "unknown key in this section: check its spelling against shared/robot.ini, or remove it";
    case NL_QUAD_EVALUE: return "bad value: give a finite number in its unit (channel: an integer 0..15; lengths and masses > 0)";
    case NL_QUAD_EMISSING: return "a required key is missing: add it (every key of shared/robot.ini is required)";
    case NL_QUAD_ELIMITS: return "joint limits reversed or empty: lower_rad must be smaller than upper_rad";
    case NL_QUAD_EREST: return "rest pose outside the joint limits: put rest_rad between lower_rad and upper_rad";
    case NL_QUAD_ECHANNEL: return "servo channel used by two joints: give every joint its own PCA9685 channel";
    case NL_QUAD_EREACH: return "foot position out of the leg's reach";
    case NL_QUAD_ESTAND: return "the rest pose does not stand: at rest_rad the feet (upper_m, lower_m, foot_radius_m below hip_z_m) must reach below the body centre (standing height > 0); fix: check the signs of hip_z_m and the rest angles";
    case NL_QUAD_ESIZE: return "a leg longer than 10 m (upper_m + lower_m + foot_radius_m + |hip_z_m| + |abd_offset_m|); fix: give the lengths in metres";
    default: return "unknown nl_quad status code";
    }
}

/* ---- robot.ini key table -------------------------------------------------- */

enum field_type { F_DOUBLE, F_STRING, F_POSITIVE };

typedef struct robot_key {
    const char *section;
    const char *key;
    size_t offset;
    enum field_type type;
} robot_key;

#define RK(sec, key, field, type) {sec, key, offsetof(nl_quad_robot, field), type}

static const robot_key robot_keys[] = {
    RK("robot", "name", name, F_STRING),
    RK("body", "length_m", body_length_m, F_POSITIVE),
    RK("body", "width_m", body_width_m, F_POSITIVE),
    RK("body", "height_m", body_height_m, F_POSITIVE),
    RK("body", "mass_kg", body_mass_kg, F_POSITIVE),
    RK("leg", "hip_x_m", hip_x_m, F_POSITIVE),
    RK("leg", "hip_y_m", hip_y_m, F_POSITIVE),
    RK("leg", "hip_z_m", hip_z_m, F_DOUBLE),
    RK("leg", "abd_offset_m", abd_offset_m, F_DOUBLE),
    RK("leg", "upper_m", upper_m, F_POSITIVE),
    RK("leg", "lower_m", lower_m, F_POSITIVE),
    RK("leg", "foot_radius_m", foot_radius_m, F_POSITIVE),
    RK("leg", "link_radius_m", link_radius_m, F_POSITIVE),
    RK("leg", "abd_mass_kg", abd_mass_kg, F_POSITIVE),
    RK("leg", "upper_mass_kg", upper_mass_kg, F_POSITIVE),
    RK("leg", "lower_mass_kg", lower_mass_kg, F_POSITIVE),
    RK("leg", "foot_friction", foot_friction, F_POSITIVE),
    RK("servo", "model", servo_model, F_STRING),
    RK("servo", "deadband_rad", deadband_rad, F_DOUBLE),
    RK("servo", "control_hz", control_hz, F_POSITIVE),
    RK("sensors", "imu_x_m", imu_x_m, F_DOUBLE),
    RK("sensors", "imu_y_m", imu_y_m, F_DOUBLE),
    RK("sensors", "imu_z_m", imu_z_m, F_DOUBLE),
    RK("sensors", "range_x_m", range_x_m, F_DOUBLE),
    RK("sensors", "range_z_m", range_z_m, F_DOUBLE),
    RK("sensors", "range_max_m", range_max_m, F_POSITIVE),
    RK("sensors", "range_elevation_rad", range_elevation_rad, F_DOUBLE),
};
#define N_ROBOT_KEYS (sizeof robot_keys / sizeof robot_keys[0])

#define N_JOINT_KEYS 6
static const char *const joint_keys[N_JOINT_KEYS] = {
    "channel", "lower_rad", "upper_rad", "rest_rad", "stall_torque_nm",
    "speed_rad_s"};

int nl_ini_number(const char *s, double *out)
{
    char *end;
    double v;
    if (!s)
        return -1;
    v = strtod(s, &end);
    if (end == s)
        return -1;
    while (*end == ' ' || *end == '\t' || *end == '\r' || *end == '\n')
        end++;
    if (*end != '\0' || !isfinite(v))
        return -1;
    *out = v;
    return 0;
}

static int parse_double(const char *s, double *out)
{
    if (!s)
        return NL_QUAD_EINVAL;
    return nl_ini_number(s, out) == 0 ? NL_QUAD_OK : NL_QUAD_EVALUE;
}

static int parse_u32(const char *s, uint32_t lo, uint32_t hi, uint32_t *out)
{
    char *end;
    long v;
    if (!s)
        return NL_QUAD_EINVAL;
    v = strtol(s, &end, 10);
    if (end == s)
        return NL_QUAD_EVALUE;
    while (*end == ' ' || *end == '\t' || *end == '\r' || *end == '\n')
        end++;
    if (*end != '\0' || v < (long)lo || v > (long)hi)
        return NL_QUAD_EVALUE;
    *out = (uint32_t)v;
    return NL_QUAD_OK;
}

/* Copy a string value without surrounding spaces into dst[NL_QUAD_NAME_LEN]. */
static int copy_name(char *dst, const char *s)
{
    size_t n;
    while (*s == ' ' || *s == '\t')
        s++;
    n = strlen(s);
    while (n > 0 && (s[n - 1] == ' ' || s[n - 1] == '\t' || s[n - 1] == '\r' ||
                     s[n - 1] == '\n'))
        n--;
    if (n == 0 || n >= NL_QUAD_NAME_LEN)
        return NL_QUAD_EVALUE;
    memcpy(dst, s, n);
    dst[n] = '\0';
    return NL_QUAD_OK;
}

int nl_quad_robot_init(nl_quad_robot *r)
{
    size_t i;
    if (!r)
        return NL_QUAD_EINVAL;
    memset(r, 0, sizeof *r);
    for (i = 0; i < N_ROBOT_KEYS; i++)
        if (robot_keys[i].type != F_STRING)
            *(double *)((char *)r + robot_keys[i].offset) = NAN;
    for (i = 0; i < NL_QUAD_JOINTS; i++) {
        r->channel[i] = -1;
        r->lower_rad[i] = NAN;
        r->upper_rad[i] = NAN;
        r->rest_rad[i] = NAN;
        r->stall_torque_nm[i] = NAN;
        r->speed_rad_s[i] = NAN;
    }
    return NL_QUAD_OK;
}

int nl_quad_robot_set(nl_quad_robot *r, const char *section, const char *key,
                      const char *value)
{
    size_t i;
    int known_section = 0;
    if (!r || !section || !key || !value)
        return NL_QUAD_EINVAL;
    if (strncmp(section, "joint.", 6) == 0) {
        uint32_t j, k;
        for (j = 0; j < NL_QUAD_JOINTS; j++)
            if (strcmp(section + 6, joint_names[j]) == 0)
                break;
        if (j == NL_QUAD_JOINTS)
            return NL_QUAD_ESECTION;
        for (k = 0; k < N_JOINT_KEYS; k++)
            if (strcmp(key, joint_keys[k]) == 0)
                break;
        if (k == N_JOINT_KEYS)
            return NL_QUAD_EKEY;
        if (k == 0) {
            uint32_t ch;
            /* PCA9685: 16 outputs, 0..15. */
            int st = parse_u32(value, 0, 15, &ch);
            if (st == NL_QUAD_OK)
                r->channel[j] = (int32_t)ch;
            return st;
        } else {
            double v;
            int st = parse_double(value, &v);
            if (st != NL_QUAD_OK)
                return st;
            if (k >= 4 && !(v > 0.0))
                return NL_QUAD_EVALUE; /* torque and speed must be > 0 */
            if (k == 1)
                r->lower_rad[j] = v;
            else if (k == 2)
                r->upper_rad[j] = v;
            else if (k == 3)
                r->rest_rad[j] = v;
            else if (k == 4)
                r->stall_torque_nm[j] = v;
            else
                r->speed_rad_s[j] = v;
            return NL_QUAD_OK;
        }
    }
    for (i = 0; i < N_ROBOT_KEYS; i++) {
        if (strcmp(section, robot_keys[i].section) != 0)
            continue;
        known_section = 1;
        if (strcmp(key, robot_keys[i].key) != 0)
            continue;
        if (robot_keys[i].type == F_STRING)
            return copy_name((char *)r + robot_keys[i].offset, value);
        {
            double v;
            int st = parse_double(value, &v);
            if (st != NL_QUAD_OK)
                return st;
            if (robot_keys[i].type == F_POSITIVE && !(v > 0.0))
                return NL_QUAD_EVALUE;
            *(double *)((char *)r + robot_keys[i].offset) = v;
            return NL_QUAD_OK;
        }
    }
    return known_section ? NL_QUAD_EKEY : NL_QUAD_ESECTION;
}

int nl_ini_report(int st, const char **section, const char **key,
                  const char *s, const char *k)
{
    if (section)
        *section = s;
    if (key)
        *key = k;
    return st;
}

int nl_quad_robot_check(const nl_quad_robot *r, const char **section,
                        const char **key)
{
    size_t i;
    uint32_t j, k;
    if (section)
        *section = NULL;
    if (key)
        *key = NULL;
    if (!r)
        return NL_QUAD_EINVAL;
    for (i = 0; i < N_ROBOT_KEYS; i++) {
        const char *p = (const char *)r + robot_keys[i].offset;
        if (robot_keys[i].type == F_STRING) {
            if (p[0] == '\0')
                return nl_ini_report(NL_QUAD_EMISSING, section, key,
                                     robot_keys[i].section, robot_keys[i].key);
        } else if (isnan(*(const double *)p)) {
            return nl_ini_report(NL_QUAD_EMISSING, section, key,
                                 robot_keys[i].section, robot_keys[i].key);
        }
    }
    for (j = 0; j < NL_QUAD_JOINTS; j++) {
        const char *js = joint_sections[j];
        if (r->channel[j] < 0)
            return nl_ini_report(NL_QUAD_EMISSING, section, key, js, "channel");
        if (isnan(r->lower_rad[j]))
            return nl_ini_report(NL_QUAD_EMISSING, section, key, js, "lower_rad");
        if (isnan(r->upper_rad[j]))
            return nl_ini_report(NL_QUAD_EMISSING, section, key, js, "upper_rad");
        if (isnan(r->rest_rad[j]))
            return nl_ini_report(NL_QUAD_EMISSING, section, key, js, "rest_rad");
        if (isnan(r->stall_torque_nm[j]))
            return nl_ini_report(NL_QUAD_EMISSING, section, key, js, "stall_torque_nm");
        if (isnan(r->speed_rad_s[j]))
            return nl_ini_report(NL_QUAD_EMISSING, section, key, js, "speed_rad_s");
        if (!(r->lower_rad[j] < r->upper_rad[j]))
            return nl_ini_report(NL_QUAD_ELIMITS, section, key, js, "lower_rad");
        if (r->rest_rad[j] < r->lower_rad[j] || r->rest_rad[j] > r->upper_rad[j])
            return nl_ini_report(NL_QUAD_EREST, section, key, js, "rest_rad");
        for (k = 0; k < j; k++)
            if (r->channel[k] == r->channel[j])
                return nl_ini_report(NL_QUAD_ECHANNEL, section, key, js, "channel");
    }
    if (r->deadband_rad < 0.0)
        return nl_ini_report(NL_QUAD_EVALUE, section, key, "servo", "deadband_rad");
    if (r->abd_offset_m < 0.0)
        return nl_ini_report(NL_QUAD_EVALUE, section, key, "leg", "abd_offset_m");
    /* Lengths of 1e307 m are finite, but the sums of three legs' depths
     * in the height estimate are not (found by the robot fuzzer). */
    if (!(r->upper_m + r->lower_m + r->foot_radius_m + fabs(r->hip_z_m) +
          fabs(r->abd_offset_m) <= NL_QUAD_LEG_MAX_M))
        return nl_ini_report(NL_QUAD_ESIZE, section, key, "leg", "lower_m");
    /* Not > 0 also refuses NaN (and inf - inf of absurd lengths). */
    if (!(nl_quad_stand_height(r) > 0.0) || !isfinite(nl_quad_stand_height(r)))
        return nl_ini_report(NL_QUAD_ESTAND, section, key, "leg", "hip_z_m");
    return NL_QUAD_OK;
}

/* ---- kinematics --------------------------------------------------------------- */

/* Leg l's abduction axis position: fl, fr front (+x), left legs fl, rl +y. */
static double leg_sx(uint32_t leg) { return leg < 2 ? 1.0 : -1.0; }
static double leg_sy(uint32_t leg) { return (leg & 1u) == 0 ? 1.0 : -1.0; }

int nl_quad_foot_position(const nl_quad_robot *r, uint32_t leg,
                          const double q[3], double p[3])
{
    double sy, px, py, pz, c0, s0;
    if (!r || !q || !p || leg >= NL_QUAD_LEGS)
        return NL_QUAD_EINVAL;
    sy = leg_sy(leg);
    /* In the abduction-rotated leg frame: offset to the hip pitch axis, then
     * thigh and shank rotated about +y (R_y(t) (0,0,-L) = (-L sin t, 0,
     * -L cos t)). */
    px = -r->upper_m * sin(q[1]) - r->lower_m * sin(q[1] + q[2]);
    py = sy * r->abd_offset_m;
    pz = -r->upper_m * cos(q[1]) - r->lower_m * cos(q[1] + q[2]);
    c0 = cos(q[0]);
    s0 = sin(q[0]);
    p[0] = leg_sx(leg) * r->hip_x_m + px;
    p[1] = sy * r->hip_y_m + py * c0 - pz * s0;
    p[2] = r->hip_z_m + py * s0 + pz * c0;
    return NL_QUAD_OK;
}

int nl_quad_leg_ik(const nl_quad_robot *r, uint32_t leg, const double p[3],
                   double q[3])
{
    double sy, x, y, z, yz2, d, X, Z, r2, u, lo, c2, q2;
    if (!r || !p || !q || leg >= NL_QUAD_LEGS)
        return NL_QUAD_EINVAL;
    sy = leg_sy(leg);
    x = p[0] - leg_sx(leg) * r->hip_x_m;
    y = p[1] - sy * r->hip_y_m;
    z = p[2] - r->hip_z_m;
    /* Abduction: (y, z) = R_x(q0) (sy off, d) with d < 0 the depth of the
     * foot below the hip pitch axis in the leg plane. */
    yz2 = y * y + z * z - r->abd_offset_m * r->abd_offset_m;
    /* Not > 0 also catches NaN (a NaN p, or inf - inf from a point too far
     * for its square): out of reach, never a NaN angle. */
    if (!(yz2 > 0.0) || !isfinite(yz2))
        return NL_QUAD_EREACH;
    d = -sqrt(yz2);
    q[0] = atan2(z, y) - atan2(d, sy * r->abd_offset_m);
    /* Wrap into (-pi, pi]. */
    if (q[0] > NLQ_PI)
        q[0] -= 2.0 * NLQ_PI;
    if (q[0] <= -NLQ_PI)
        q[0] += 2.0 * NLQ_PI;
    /* Planar two-link in the leg plane, angles from the downward axis:
     * X = u sin q1 + lo sin(q1+q2), Z = u cos q1 + lo cos(q1+q2). */
    X = -x;
    Z = -d;
    u = r->upper_m;
    lo = r->lower_m;
    r2 = X * X + Z * Z;
    c2 = (r2 - u * u - lo * lo) / (2.0 * u * lo);
    /* Written to fail on NaN too (0 / 0, inf / inf: links so short or
     * long that their products leave the doubles). */
    if (!(c2 >= -1.0 && c2 <= 1.0))
        return NL_QUAD_EREACH;
    q2 = -acos(c2); /* knee bent backward */
    q[2] = q2;
    q[1] = atan2(X, Z) - atan2(lo * sin(q2), u + lo * cos(q2));
    return NL_QUAD_OK;
}

double nl_quad_height_estimate(const nl_quad_robot *r, const double t[12])
{
    double depth[NL_QUAD_LEGS], p[3], sum;
    uint32_t l, a, b;
    for (l = 0; l < NL_QUAD_LEGS; l++) {
        nl_quad_foot_position(r, l, t + 3 * l, p);
        depth[l] = -p[2];
    }
    /* Sort the four depths, largest first (insertion sort). */
    for (a = 1; a < NL_QUAD_LEGS; a++)
        for (b = a; b > 0 && depth[b] > depth[b - 1]; b--) {
            double tmp = depth[b];
            depth[b] = depth[b - 1];
            depth[b - 1] = tmp;
        }
    sum = depth[0] + depth[1] + depth[2];
    return sum / 3.0 + r->foot_radius_m;
}

double nl_quad_stand_height(const nl_quad_robot *r)
{
    return nl_quad_height_estimate(r, r->rest_rad);
}

void nl_quad_clamp(const nl_quad_robot *r, double t[12])
{
    uint32_t j;
    for (j = 0; j < NL_QUAD_JOINTS; j++) {
        if (t[j] < r->lower_rad[j])
            t[j] = r->lower_rad[j];
        if (t[j] > r->upper_rad[j])
            t[j] = r->upper_rad[j];
    }
}

/* ---- sensing -------------------------------------------------------------------- */

int nl_quad_sense_default(nl_quad_sense_cfg *c, uint32_t set)
{
    if (!c || set > NL_QUAD_SET_GAIT)
        return NL_QUAD_EINVAL;
    memset(c, 0, sizeof *c);
    c->goal_m = 1.0;
    c->tilt_limit_rad = 0.5;
    c->fall_ratio = 0.5;
    /* 3 bins over +-0.3 rad: level (|angle| < 0.1 rad = 5.7 deg) or
     * leaning to either side. */
    c->roll_bins = 3;
    c->roll_max_rad = 0.3;
    c->pitch_bins = 3;
    c->pitch_max_rad = 0.3;
    c->rate_bins = 1;
    c->rate_max_rad_s = 2.0;
    c->height_bins = 1;
    c->foot_x_bins = 1;
    /* Half the leg set's default stride (0.06 m). */
    c->foot_x_max_m = 0.03;
    c->foot_lift = 0;
    /* Below half the leg set's lift height (0.025 m). */
    c->lift_threshold_m = 0.01;
    c->progress_bins = 1;
    /* Off by default: a policy.ini written before the heading existed has
     * no heading keys and must read as the sensing it was trained with.
     * The trainer keeps it off too unless asked (--heading-bins,
     * --heading-limit-rad): the committed results were made without it. */
    c->heading_bins = 1;
    c->heading_max_rad = 0.3;
    c->heading_limit_rad = 0.0;
    if (set == NL_QUAD_SET_LEG) {
        /* The leg set's stance feet sit at front - k * push (k = 0..3), 4
         * distinct x values over the stride: 4 bins tell them apart. */
        c->foot_x_bins = 4;
        c->foot_lift = 1;
    } else if (set == NL_QUAD_SET_GAIT) {
        /* The gait set's feet are where the trot's phase put them: 2 bins
         * (behind or ahead of rest) tell which pair is ahead, and with it
         * which pair swings next.  What is left to decide is the steering,
         * so the key has the heading error in 5 bins over +-0.25 rad
         * (straight within +-0.05 rad = 2.9 deg, a little or a lot off to
         * either side), and the basic need falls with it, to 0 at 0.3 rad
         * off the start heading.  Measured (seeds 1 and 2, 200 episodes
         * across robots.ini [robot.random], greedy over 5 robots of the
         * robustness set), seeds 1-3: 100% success, no fall, 0.13-0.21
         * m/s, final sideways offsets 4-34%; with 3 bins over +-0.15 rad,
         * seed 2 turned more (28-54% against 5-20%), seed 3 as much. */
        c->foot_x_bins = 2;
        c->heading_bins = 5;
        c->heading_max_rad = 0.25;
        c->heading_limit_rad = 0.3;
    } else {
        /* The paper set moves single joints; its posture does not fit a
         * key, so the key sees how far it has crouched instead. */
        c->height_bins = 3;
    }
    return NL_QUAD_OK;
}

/* The first field of c (sense_keys) or p (prim_keys) outside its range,
 * or NULL: the one list of the task settings' rules (policy.ini table
 * below). */
static const struct task_key *task_bad_field(const nl_quad_sense_cfg *c,
                                             const nl_quad_primset *p);

static int sense_cfg_ok(const nl_quad_sense_cfg *c)
{
    return task_bad_field(c, NULL) == NULL;
}

int nl_quad_senses_heading(const nl_quad_sense_cfg *c)
{
    return c && (c->heading_bins > 1 || c->heading_limit_rad > 0.0);
}

/* Bin of v in n equal bins over [lo, hi]; outside -> the end bins. */
static uint32_t bin_of(double v, double lo, double hi, uint32_t n)
{
    double f;
    long b;
    if (n <= 1)
        return 0;
    f = (v - lo) / (hi - lo) * (double)n;
    if (!(f >= 0.0)) /* also NaN */
        return 0;
    /* Before the conversion: a value far outside a narrow range gives an
     * f past any integer type (converting it is undefined). */
    if (f >= (double)n)
        return n - 1;
    b = (long)f;
    return (uint32_t)b;
}

/* The radices of the key, in order; returns how many. */
static uint32_t key_radices(const nl_quad_sense_cfg *c, uint32_t rad[16])
{
    uint32_t n = 0, l;
    rad[n++] = c->roll_bins;
    rad[n++] = c->pitch_bins;
    rad[n++] = c->rate_bins;
    rad[n++] = c->rate_bins;
    rad[n++] = c->height_bins;
    for (l = 0; l < NL_QUAD_LEGS; l++) {
        rad[n++] = c->foot_x_bins;
        rad[n++] = c->foot_lift ? 2u : 1u;
    }
    rad[n++] = c->progress_bins;
    rad[n++] = c->heading_bins;
    return n;
}

uint64_t nl_quad_key_count(const nl_quad_sense_cfg *c)
{
    uint32_t rad[16], n, i;
    uint64_t total = 1;
    if (!c || !sense_cfg_ok(c))
        return 0;
    n = key_radices(c, rad);
    for (i = 0; i < n; i++) {
        if (total > UINT64_MAX / rad[i])
            return 0;
        total *= rad[i];
    }
    return total;
}

static double clip(double v, double lo, double hi)
{
    return v < lo ? lo : (v > hi ? hi : v);
}

int nl_quad_sense(const nl_quad_robot *r, const nl_quad_sense_cfg *c,
                  const nl_quad_obs *o, double x[2], uint64_t *key)
{
    double h, h0, hmin, ct, tilt;
    if (!r || !c || !o || !sense_cfg_ok(c))
        return NL_QUAD_EINVAL;
    h = nl_quad_height_estimate(r, o->targets);
    h0 = nl_quad_stand_height(r);
    hmin = c->fall_ratio * h0;
    if (x) {
        ct = cos(o->roll) * cos(o->pitch);
        tilt = acos(clip(ct, -1.0, 1.0));
        x[0] = clip(1.0 - tilt / c->tilt_limit_rad, 0.0, 1.0) *
               clip((h - hmin) / (h0 - hmin), 0.0, 1.0);
        if (c->heading_limit_rad > 0.0)
            x[0] *= clip(1.0 - fabs(o->heading) / c->heading_limit_rad, 0.0, 1.0);
        x[1] = clip(1.5 * o->progress_m / c->goal_m, 0.0, 1.5);
    }
    if (key) {
        uint32_t rad[16], bins[16], n = 0, i, l;
        uint64_t k = 0, mul = 1;
        if (nl_quad_key_count(c) == 0)
            return NL_QUAD_EINVAL;
        bins[n++] = bin_of(o->roll, -c->roll_max_rad, c->roll_max_rad, c->roll_bins);
        bins[n++] = bin_of(o->pitch, -c->pitch_max_rad, c->pitch_max_rad, c->pitch_bins);
        bins[n++] = bin_of(o->rate[0], -c->rate_max_rad_s, c->rate_max_rad_s, c->rate_bins);
        bins[n++] = bin_of(o->rate[1], -c->rate_max_rad_s, c->rate_max_rad_s, c->rate_bins);
        bins[n++] = bin_of(h, hmin, h0, c->height_bins);
        for (l = 0; l < NL_QUAD_LEGS; l++) {
            double p[3], p0[3];
            nl_quad_foot_position(r, l, o->targets + 3 * l, p);
            nl_quad_foot_position(r, l, r->rest_rad + 3 * l, p0);
            bins[n++] = bin_of(p[0] - p0[0], -c->foot_x_max_m, c->foot_x_max_m,
                               c->foot_x_bins);
            bins[n++] = (c->foot_lift && p[2] - p0[2] > c->lift_threshold_m) ? 1u : 0u;
        }
        bins[n++] = bin_of(o->progress_m, 0.0, c->goal_m, c->progress_bins);
        bins[n++] = bin_of(o->heading, -c->heading_max_rad, c->heading_max_rad,
                           c->heading_bins);
        key_radices(c, rad);
        for (i = 0; i < n; i++) {
            k += mul * bins[i];
            mul *= rad[i];
        }
        *key = k;
    }
    return NL_QUAD_OK;
}

/* ---- primitive sets ----------------------------------------------------------- */

/* 3^12: every joint -d, 0 or +d. */
#define PAPER_COUNT 531441u

int nl_quad_primset_default(nl_quad_primset *p, uint32_t set)
{
    if (!p || set > NL_QUAD_SET_GAIT)
        return NL_QUAD_EINVAL;
    memset(p, 0, sizeof *p);
    p->set = set;
    /* Paper: one 20 ms tick per primitive.  Leg: 4 ticks = 80 ms, about
     * the time an MG996R at 6.5 rad/s needs for a step's 0.5 rad hip swing.
     * Measured (needs learning, 200 episodes, seed 0, greedy evaluation):
     * 3 ticks 0.086 m/s, 4 ticks 0.116 m/s, 5 ticks 0.089 m/s. */
    p->ticks = set == NL_QUAD_SET_PAPER ? 1u : 4u;
    /* Gait: a half-cycle of 8 ticks = 160 ms, a 3.1 Hz trot, about the
     * open-loop reference trot's 3 Hz (sim/quadruped/gaits.py). */
    if (set == NL_QUAD_SET_GAIT)
        p->ticks = 8u;
    /* 0.1 rad per tick = 5 rad/s, about half the servo's speed. */
    p->step_rad = 0.1;
    p->stride_m = 0.06;
    p->lift_m = 0.025;
    p->push_m = 0.02;
    return NL_QUAD_OK;
}

static int primset_ok(const nl_quad_primset *p)
{
    return task_bad_field(NULL, p) == NULL;
}

uint32_t nl_quad_primset_count(const nl_quad_primset *p)
{
    if (!p || !primset_ok(p))
        return 0;
    switch (p->set) {
    case NL_QUAD_SET_PAPER: return PAPER_COUNT;
    case NL_QUAD_SET_LEG: return (uint32_t)NL_QUAD_LEG_COUNT;
    default: return (uint32_t)NL_QUAD_GAIT_COUNT;
    }
}

int nl_quad_primset_moves(const nl_quad_primset *p)
{
    return p && primset_ok(p) && p->set == NL_QUAD_SET_GAIT;
}

/* Bit mask of the legs a step primitive swings (bit l = leg l). */
static uint32_t step_legs(uint32_t prim)
{
    switch (prim) {
    case NL_QUAD_LEG_STEP_FL: return 1u << 0;
    case NL_QUAD_LEG_STEP_FR: return 1u << 1;
    case NL_QUAD_LEG_STEP_RL: return 1u << 2;
    case NL_QUAD_LEG_STEP_RR: return 1u << 3;
    case NL_QUAD_LEG_STEP_FL_RR: return (1u << 0) | (1u << 3);
    case NL_QUAD_LEG_STEP_FR_RL: return (1u << 1) | (1u << 2);
    default: return 0;
    }
}

static void apply_leg(const nl_quad_robot *r, const nl_quad_primset *p,
                      uint32_t prim, const double cur[12], double out[12])
{
    uint32_t swing = step_legs(prim), l;
    double tmp[12];
    if (prim == NL_QUAD_LEG_STAND) {
        memcpy(out, r->rest_rad, sizeof tmp);
        return;
    }
    memcpy(tmp, cur, sizeof tmp);
    if (prim == NL_QUAD_LEG_HOLD) {
        memcpy(out, tmp, sizeof tmp);
        return;
    }
    for (l = 0; l < NL_QUAD_LEGS; l++) {
        double p0[3], pc[3], pt[3], q[3];
        nl_quad_foot_position(r, l, r->rest_rad + 3 * l, p0);
        nl_quad_foot_position(r, l, tmp + 3 * l, pc);
        pt[1] = p0[1];
        if (swing & (1u << l)) {
            pt[0] = p0[0] + 0.5 * p->stride_m;
            pt[2] = p0[2] + p->lift_m;
        } else {
            /* Planted at its current x, pushed back, never past the back
             * end of the stride (nor ahead of its front). */
            pt[0] = clip(pc[0] - p->push_m, p0[0] - 0.5 * p->stride_m,
                         p0[0] + 0.5 * p->stride_m);
            pt[2] = p0[2];
        }
        if (nl_quad_leg_ik(r, l, pt, q) == NL_QUAD_OK) {
            tmp[3 * l] = q[0];
            tmp[3 * l + 1] = q[1];
            tmp[3 * l + 2] = q[2];
        } /* unreachable: keep the leg's targets */
    }
    memcpy(out, tmp, sizeof tmp);
}

/* Gait set (nl_quad_primset_at): one half-cycle of the trot. */
static void gait_at(const nl_quad_robot *r, const nl_quad_primset *p,
                    uint32_t prim, const double start[12], uint32_t tick,
                    double out[12])
{
    double s = (double)tick / (double)p->ticks, tmp[12];
    double p0[NL_QUAD_LEGS][3], ps[NL_QUAD_LEGS][3], ahead_a, ahead_b;
    uint32_t swing, l;
    for (l = 0; l < NL_QUAD_LEGS; l++) {
        nl_quad_foot_position(r, l, r->rest_rad + 3 * l, p0[l]);
        nl_quad_foot_position(r, l, start + 3 * l, ps[l]);
    }
    /* Legs fl 0, fr 1, rl 2, rr 3; pair A = fl + rr, pair B = fr + rl,
     * each pair's mean foot x ahead of rest.  The pair further back
     * swings; A on a tie (1 um: the IK's round-off at rest is far below
     * it). */
    ahead_a = 0.5 * ((ps[0][0] - p0[0][0]) + (ps[3][0] - p0[3][0]));
    ahead_b = 0.5 * ((ps[1][0] - p0[1][0]) + (ps[2][0] - p0[2][0]));
    swing = ahead_b < ahead_a - 1e-6 ? (1u << 1) | (1u << 2)
                                     : (1u << 0) | (1u << 3);
    memcpy(tmp, start, sizeof tmp);
    for (l = 0; l < NL_QUAD_LEGS; l++) {
        /* Legs 0 and 2 are on the left (y > 0). */
        int left = l == 0 || l == 2;
        double half = 0.5 * p->stride_m, pt[3], q[3], end;
        if ((prim == NL_QUAD_GAIT_LEFT && left) ||
            (prim == NL_QUAD_GAIT_RIGHT && !left))
            half *= 0.5;
        end = swing & (1u << l) ? p0[l][0] + half : p0[l][0] - half;
        pt[0] = ps[l][0] + s * (end - ps[l][0]);
        pt[1] = p0[l][1];
        pt[2] = p0[l][2];
        if (swing & (1u << l))
            pt[2] += p->lift_m * sin(NLQ_PI * s);
        if (nl_quad_leg_ik(r, l, pt, q) == NL_QUAD_OK) {
            tmp[3 * l] = q[0];
            tmp[3 * l + 1] = q[1];
            tmp[3 * l + 2] = q[2];
        } /* unreachable: keep the leg's start targets */
    }
    memcpy(out, tmp, sizeof tmp);
}

int nl_quad_primset_at(const nl_quad_robot *r, const nl_quad_primset *p,
                       uint32_t prim, const double start[12], uint32_t tick,
                       double out[12])
{
    if (!r || !p || !start || !out || prim >= nl_quad_primset_count(p) ||
        tick == 0 || tick > p->ticks)
        return NL_QUAD_EINVAL;
    if (p->set == NL_QUAD_SET_PAPER) {
        uint32_t j, v = prim;
        for (j = 0; j < NL_QUAD_JOINTS; j++) {
            double step = ((double)(v % 3u) - 1.0) * p->step_rad;
            out[j] = start[j] + step;
            v /= 3u;
        }
    } else if (p->set == NL_QUAD_SET_LEG) {
        apply_leg(r, p, prim, start, out);
    } else {
        gait_at(r, p, prim, start, tick, out);
    }
    nl_quad_clamp(r, out);
    return NL_QUAD_OK;
}

int nl_quad_primset_apply(const nl_quad_robot *r, const nl_quad_primset *p,
                          uint32_t prim, const double cur[12], double out[12])
{
    if (!p)
        return NL_QUAD_EINVAL;
    return nl_quad_primset_at(r, p, prim, cur, p->ticks, out);
}

/* ---- policy.ini key table ------------------------------------------------------ */

/* A key of policy.ini and its range: lo < v (lo_open) or lo <= v, and
 * v < hi (hi_open) or v <= hi; rule says it for messages. */
typedef struct task_key {
    const char *key;
    size_t offset;
    int is_u32;
    double lo, hi;
    int lo_open, hi_open;
    const char *rule;
} task_key;

/* Bins are small counts; 1 << 20 bounds them well inside 64 bits (the
 * product of all of them is checked too: nl_quad_key_count). */
#define TASK_BINS_MAX 1048576.0
#define SK(field, u, lo, hi, lo_open, hi_open, rule) \
    {#field, offsetof(nl_quad_sense_cfg, field), u, lo, hi, lo_open, hi_open, rule}
#define PK(field, u, lo, hi, lo_open, hi_open, rule) \
    {#field, offsetof(nl_quad_primset, field), u, lo, hi, lo_open, hi_open, rule}
#define BINS(field) SK(field, 1, 1.0, TASK_BINS_MAX, 0, 0, \
                       "a whole number of bins, 1..1048576 (1: not in the key)")
#define POS(field, rule) SK(field, 0, 0.0, HUGE_VAL, 1, 0, rule)

static const task_key sense_keys[] = {
    POS(goal_m, "a distance > 0 (m)"),
    POS(tilt_limit_rad, "an angle > 0 (rad)"),
    SK(fall_ratio, 0, 0.0, 1.0, 0, 1, "a ratio, 0 <= fall_ratio < 1"),
    BINS(roll_bins), POS(roll_max_rad, "an angle > 0 (rad)"),
    BINS(pitch_bins), POS(pitch_max_rad, "an angle > 0 (rad)"),
    BINS(rate_bins), POS(rate_max_rad_s, "a rate > 0 (rad/s)"),
    BINS(height_bins), BINS(foot_x_bins), POS(foot_x_max_m, "a distance > 0 (m)"),
    SK(foot_lift, 1, 0.0, 1.0, 0, 0, "0 or 1"),
    SK(lift_threshold_m, 0, 0.0, HUGE_VAL, 0, 0, "a height >= 0 (m)"),
    BINS(progress_bins),
    BINS(heading_bins), POS(heading_max_rad, "an angle > 0 (rad)"),
    SK(heading_limit_rad, 0, 0.0, HUGE_VAL, 0, 0, "an angle >= 0 (rad), 0 = off"),
};
static const task_key prim_keys[] = {
    PK(set, 1, 0.0, 2.0, 0, 0, "0 (paper), 1 (leg) or 2 (gait)"),
    PK(ticks, 1, 1.0, TASK_BINS_MAX, 0, 0, "a whole number of ticks, 1..1048576"),
    PK(step_rad, 0, 0.0, HUGE_VAL, 1, 0, "an angle > 0 (rad)"),
    PK(stride_m, 0, 0.0, HUGE_VAL, 1, 0, "a distance > 0 (m)"),
    PK(lift_m, 0, 0.0, HUGE_VAL, 0, 0, "a height >= 0 (m)"),
    PK(push_m, 0, 0.0, HUGE_VAL, 0, 0, "a distance >= 0 (m)"),
};
#define N_SENSE_KEYS (sizeof sense_keys / sizeof sense_keys[0])
#define N_PRIM_KEYS (sizeof prim_keys / sizeof prim_keys[0])

/* Is field k of obj in its range (NaN is not)? */
static int task_field_ok(const void *obj, const task_key *k)
{
    const char *f = (const char *)obj + k->offset;
    double v = k->is_u32 ? (double)*(const uint32_t *)f : *(const double *)f;
    if (k->lo_open ? !(v > k->lo) : !(v >= k->lo))
        return 0;
    return k->hi_open ? v < k->hi : v <= k->hi;
}

static const task_key *task_bad_field(const nl_quad_sense_cfg *c,
                                      const nl_quad_primset *p)
{
    size_t i;
    for (i = 0; c && i < N_SENSE_KEYS; i++)
        if (!task_field_ok(c, &sense_keys[i]))
            return &sense_keys[i];
    for (i = 0; p && i < N_PRIM_KEYS; i++)
        if (!task_field_ok(p, &prim_keys[i]))
            return &prim_keys[i];
    return NULL;
}

int nl_quad_task_check(const nl_quad_sense_cfg *c, const nl_quad_primset *p,
                       const char **section, const char **key,
                       const char **rule)
{
    const task_key *k;
    if (section)
        *section = NULL;
    if (key)
        *key = NULL;
    if (rule)
        *rule = NULL;
    if (!c || !p)
        return NL_QUAD_EINVAL;
    if ((k = task_bad_field(NULL, p)) || (k = task_bad_field(c, NULL))) {
        if (rule)
            *rule = k->rule;
        return nl_ini_report(NL_QUAD_EVALUE, section, key,
                             k >= prim_keys && k < prim_keys + N_PRIM_KEYS ?
                             "primitives" : "sense", k->key);
    }
    if (nl_quad_key_count(c) == 0) {
        if (rule)
            *rule = "fewer bins: their product, the number of state keys, "
                    "must fit in 64 bits";
        return nl_ini_report(NL_QUAD_EVALUE, section, key, "sense", NULL);
    }
    return NL_QUAD_OK;
}

static int set_task_key(void *obj, const task_key *keys, size_t n,
                        const char *key, const char *value)
{
    size_t i;
    for (i = 0; i < n; i++) {
        if (strcmp(key, keys[i].key) != 0)
            continue;
        if (keys[i].is_u32) {
            uint32_t v;
            /* Any count up to the bins' bound; the range of the key is
             * nl_quad_task_check's (so a file and code are held to one
             * rule). */
            int st = parse_u32(value, 0, (uint32_t)TASK_BINS_MAX, &v);
            if (st == NL_QUAD_OK)
                *(uint32_t *)((char *)obj + keys[i].offset) = v;
            return st;
        } else {
            double v;
            int st = parse_double(value, &v);
            if (st == NL_QUAD_OK)
                *(double *)((char *)obj + keys[i].offset) = v;
            return st;
        }
    }
    return NL_QUAD_EKEY;
}

int nl_quad_task_set(nl_quad_sense_cfg *c, nl_quad_primset *p,
                     const char *section, const char *key, const char *value)
{
    if (!section || !key || !value)
        return NL_QUAD_EINVAL;
    if (strcmp(section, "sense") == 0) {
        if (!c)
            return NL_QUAD_ESECTION;
        return set_task_key(c, sense_keys, N_SENSE_KEYS, key, value);
    }
    if (strcmp(section, "primitives") == 0) {
        if (!p)
            return NL_QUAD_ESECTION;
        return set_task_key(p, prim_keys, N_PRIM_KEYS, key, value);
    }
    return NL_QUAD_ESECTION;
}

double nl_quad_ql_reward(double progress_delta_m, int fell)
{
    /* Spec section 3, quadruped row: -0.1 per action, 100 x progress,
     * -200 for a fall. */
    return -0.1 + 100.0 * progress_delta_m - (fell ? 200.0 : 0.0);
}
