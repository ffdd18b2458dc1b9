/*
 * fw_config.c - runtime config, servo calibration and IMU settings (inih).
 */
#include "fw_config.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fw_ini.h"
#include "nl_ctl.h"

#define PI 3.14159265358979323846
#define DEG2RAD (PI / 180.0)

const char *const fw_joint_names[FW_JOINTS] = {
    "fl_abd", "fl_hip", "fl_knee", "fr_abd", "fr_hip", "fr_knee",
    "rl_abd", "rl_hip", "rl_knee", "rr_abd", "rr_hip", "rr_knee"};

int fw_parse_double(const char *s, double *out)
{
    char *end;
    double v;
    if (!s || !*s)
        return -EINVAL;
    errno = 0;
    v = strtod(s, &end);
    while (*end == ' ' || *end == '\t')
        end++;
    if (*end || errno || v != v || v == HUGE_VAL || v == -HUGE_VAL)
        return -EINVAL;
    *out = v;
    return 0;
}

int fw_parse_ulong(const char *s, unsigned long *out)
{
    char *end;
    unsigned long v;
    if (!s || !*s || *s == '-')
        return -EINVAL;
    errno = 0;
    v = strtoul(s, &end, 0);
    while (*end == ' ' || *end == '\t')
        end++;
    if (*end || errno)
        return -EINVAL;
    *out = v;
    return 0;
}

void fw_resolve_path(char *out, size_t cap, const char *base, const char *path)
{
    const char *slash = base ? strrchr(base, '/') : NULL;
    if (!path[0] || path[0] == '/' || !slash)
        snprintf(out, cap, "%s", path);
    else
        snprintf(out, cap, "%.*s/%s", (int)(slash - base), base, path);
}

/* Parsing context shared by the three loaders. */
typedef struct parse_ctx {
    FILE *f;
    const char *path;         /* the name in messages, base of relative paths */
    char *err;
    size_t errlen;
    int failed;
    char why[FW_ERR_MAX];
    void *target;
} parse_ctx;

static int fail(parse_ctx *p, const char *section, const char *name,
                const char *value, const char *fmt, ...)
{
    char why[300];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(why, sizeof why, fmt, ap);
    va_end(ap);
    /* run_parse puts "path:line: " in front. */
    if (!p->failed)
        snprintf(p->why, sizeof p->why, "[%s] %s = %s: %s", section, name,
                 value, why);
    p->failed = 1;
    return 0;
}

static int get_double(parse_ctx *p, const char *s, const char *n,
                      const char *v, double lo, double hi, double *out)
{
    double d;
    if (fw_parse_double(v, &d) < 0)
        return fail(p, s, n, v, "not a number; fix: write a decimal number "
                    "between %g and %g", lo, hi);
    if (d < lo || d > hi)
        return fail(p, s, n, v, "out of range; fix: use a value between %g "
                    "and %g", lo, hi);
    *out = d;
    return 1;
}

static int get_ulong(parse_ctx *p, const char *s, const char *n,
                     const char *v, unsigned long lo, unsigned long hi,
                     unsigned long *out)
{
    unsigned long u;
    if (fw_parse_ulong(v, &u) < 0)
        return fail(p, s, n, v, "not a whole number; fix: write an integer "
                    "(0x.. for hex) between %lu and %lu", lo, hi);
    if (u < lo || u > hi)
        return fail(p, s, n, v, "out of range; fix: use a value between %lu "
                    "and %lu", lo, hi);
    *out = u;
    return 1;
}

static int get_bool(parse_ctx *p, const char *s, const char *n, const char *v,
                    int *out)
{
    if (!strcmp(v, "1") || !strcmp(v, "true") || !strcmp(v, "yes"))
        *out = 1;
    else if (!strcmp(v, "0") || !strcmp(v, "false") || !strcmp(v, "no"))
        *out = 0;
    else
        return fail(p, s, n, v, "not a boolean; fix: write 0 or 1");
    return 1;
}

static int get_path(parse_ctx *p, const char *s, const char *n, const char *v,
                    char *out)
{
    if (strlen(v) >= FW_PATH_MAX)
        return fail(p, s, n, v, "path too long; fix: use a path shorter than "
                    "%d characters", FW_PATH_MAX);
    fw_resolve_path(out, FW_PATH_MAX, p->path, v);
    return 1;
}

/* Parse p->f (named p->path) with the firmware's INI rule (fw_ini.h) and
 * handler h.  0, or -EINVAL with the reason in p->err (-EIO, -ENOMEM:
 * fw_ini_parse_file). */
static int run_parse(parse_ctx *p, ini_handler h)
{
    fw_ini_names seen;
    int line, rc = fw_ini_parse_file(p->f, p->path, h, p, &seen, &line,
                                     p->err, p->errlen);
    if (rc == -ECANCELED) {
        if (p->err && p->errlen)
            snprintf(p->err, p->errlen, "%s:%d: %s", p->path, line, p->why);
        rc = -EINVAL;
    }
    return rc;
}

/* A parse context for stream f named name. */
static void ctx_init(parse_ctx *p, FILE *f, const char *name, void *target,
                     char *err, size_t errlen)
{
    memset(p, 0, sizeof *p);
    p->f = f;
    p->path = name;
    p->err = err;
    p->errlen = errlen;
    p->target = target;
}

/* Open path and run reader(target, f, path, err, errlen) on it: its
 * return, or -errno when path cannot be opened (err: fw_ini_open's). */
static int load_path(int (*reader)(void *, FILE *, const char *, char *,
                                   size_t),
                     void *target, const char *path, char *err, size_t errlen)
{
    int rc;
    FILE *f = fw_ini_open(path, &rc, err, errlen);
    if (!f)
        return rc;
    rc = reader(target, f, path, err, errlen);
    fclose(f);
    return rc;
}

/* ---- runtime config ------------------------------------------------------ */

void fw_config_default(fw_config *c)
{
    nl_ctl_cfg k;
    nl_ctl_cfg_default(&k);      /* the controller's own defaults */
    memset(c, 0, sizeof *c);
    strcpy(c->i2c, "/dev/i2c-1");
    c->pca9685_address = 0x40;
    c->pca9685_osc_hz = k.osc_hz;
    c->range_sensor = 0;
    c->range_address = 0x29;
    c->rate_hz = k.rate_hz;
    c->overrun_limit = 10;
    c->i2c_retries = 3;
    c->log_interval_s = 10.0;
    c->bias_s = k.bias_s;
    c->attitude_kp = k.attitude_kp;
    c->tilt_limit_rad = 40.0 * DEG2RAD;
    c->after_stop = FW_AFTER_EXIT;
    c->level_rad = 10.0 * DEG2RAD;
    c->still_rad_s = 10.0 * DEG2RAD;
    c->still_s = 2.0;
    c->rest_hold_s = k.rest_hold_s;
    strcpy(c->robot, "/etc/needsbot/robot.ini");
    strcpy(c->calibration, "/etc/needsbot/servo_calibration.ini");
    strcpy(c->imu, "/etc/needsbot/imu.ini");
    strcpy(c->policy, "/var/lib/needsbot/policy.nlp");
    strcpy(c->checkpoint, "/var/lib/needsbot/checkpoint.nlp");
    c->exploration_cap = 0.1;
    c->checkpoint_interval_s = 60.0;
    c->episode_actions = 1000;
    c->success_distance_m = 1.0;
    c->growth_source = FW_GROWTH_ESTIMATE;
    c->growth_estimate_mps = k.estimate_mps;
    c->seed = 1;
}

static int config_handler(void *user, const char *s, const char *n,
                          const char *v)
{
    parse_ctx *p = user;
    fw_config *c = p->target;
    unsigned long u;
    double d;
    if (p->failed)
        return 0;
#define IS(sec, key) (!strcmp(s, sec) && !strcmp(n, key))
    if (IS("bus", "i2c")) {
        if (strncmp(v, "/dev/", 5) && strcmp(v, "emu") && strcmp(v, "stdio") &&
            strncmp(v, "unix:", 5))
            return fail(p, s, n, v, "unknown bus; fix: /dev/i2c-1 (the Pi's "
                        "header bus), emu, stdio or unix:/path/to/bridge.sock");
        if (strlen(v) >= sizeof c->i2c)
            return fail(p, s, n, v, "too long; fix: a shorter path");
        strcpy(c->i2c, v);
    } else if (IS("bus", "pca9685_address")) {
        if (!get_ulong(p, s, n, v, 0x40, 0x7f, &u)) return 0;
        c->pca9685_address = (uint16_t)u;
    } else if (IS("bus", "pca9685_osc_hz")) {
        if (!get_double(p, s, n, v, NL_SERVO_OSC_MIN_HZ, NL_SERVO_OSC_MAX_HZ,
                        &c->pca9685_osc_hz))
            return 0;
    } else if (IS("bus", "range_sensor")) {
        if (!strcmp(v, "none")) c->range_sensor = 0;
        else if (!strcmp(v, "vl53l0x")) c->range_sensor = 1;
        else return fail(p, s, n, v, "unknown sensor; fix: none or vl53l0x");
    } else if (IS("bus", "range_address")) {
        if (!get_ulong(p, s, n, v, 0x08, 0x77, &u)) return 0;
        c->range_address = (uint16_t)u;
    } else if (IS("loop", "rate_hz")) {
        if (!get_double(p, s, n, v, 1.0, 500.0, &c->rate_hz)) return 0;
    } else if (IS("loop", "overrun_limit")) {
        if (!get_ulong(p, s, n, v, 1, 1000, &u)) return 0;
        c->overrun_limit = (unsigned)u;
    } else if (IS("loop", "i2c_retries")) {
        if (!get_ulong(p, s, n, v, 0, 20, &u)) return 0;
        c->i2c_retries = (unsigned)u;
    } else if (IS("loop", "log_interval_s")) {
        if (!get_double(p, s, n, v, 0.1, 3600.0, &c->log_interval_s)) return 0;
    } else if (IS("loop", "max_ticks")) {
        if (!get_ulong(p, s, n, v, 0, 0xffffffffUL, &u)) return 0;
        c->max_ticks = u;
    } else if (IS("loop", "max_episodes")) {
        if (!get_ulong(p, s, n, v, 0, 1000000, &u)) return 0;
        c->max_episodes = (unsigned)u;
    } else if (IS("loop", "bias_s")) {
        if (!get_double(p, s, n, v, 0.0, 30.0, &c->bias_s)) return 0;
    } else if (IS("loop", "attitude_kp")) {
        if (!get_double(p, s, n, v, 0.0, 50.0, &c->attitude_kp)) return 0;
    } else if (IS("safety", "tilt_limit_deg")) {
        if (!get_double(p, s, n, v, 5.0, 89.0, &d)) return 0;
        c->tilt_limit_rad = d * DEG2RAD;
    } else if (IS("safety", "after_stop")) {
        if (!strcmp(v, "exit")) c->after_stop = FW_AFTER_EXIT;
        else if (!strcmp(v, "wait_level")) c->after_stop = FW_AFTER_WAIT_LEVEL;
        else return fail(p, s, n, v, "unknown action; fix: exit (systemd "
                         "restarts the service) or wait_level (resume when "
                         "level and still)");
    } else if (IS("safety", "level_deg")) {
        if (!get_double(p, s, n, v, 0.5, 45.0, &d)) return 0;
        c->level_rad = d * DEG2RAD;
    } else if (IS("safety", "still_dps")) {
        if (!get_double(p, s, n, v, 0.1, 180.0, &d)) return 0;
        c->still_rad_s = d * DEG2RAD;
    } else if (IS("safety", "still_s")) {
        if (!get_double(p, s, n, v, 0.0, 600.0, &c->still_s)) return 0;
    } else if (IS("safety", "rest_hold_s")) {
        if (!get_double(p, s, n, v, 0.0, 10.0, &c->rest_hold_s)) return 0;
    } else if (IS("paths", "robot")) {
        return get_path(p, s, n, v, c->robot);
    } else if (IS("paths", "calibration")) {
        return get_path(p, s, n, v, c->calibration);
    } else if (IS("paths", "imu")) {
        return get_path(p, s, n, v, c->imu);
    } else if (IS("paths", "policy")) {
        return get_path(p, s, n, v, c->policy);
    } else if (IS("paths", "checkpoint")) {
        return get_path(p, s, n, v, c->checkpoint);
    } else if (IS("paths", "task")) {
        return get_path(p, s, n, v, c->task);
    } else if (IS("paths", "log_csv")) {
        return get_path(p, s, n, v, c->log_csv);
    } else if (IS("learn", "enabled")) {
        return get_bool(p, s, n, v, &c->learn);
    } else if (IS("learn", "exploration_cap")) {
        if (!get_double(p, s, n, v, 0.0, 1.0, &c->exploration_cap)) return 0;
    } else if (IS("learn", "exploration_floor")) {
        if (!get_double(p, s, n, v, 0.0, 1.0, &c->exploration_floor))
            return 0;
    } else if (IS("learn", "checkpoint_interval_s")) {
        if (!get_double(p, s, n, v, 1.0, 86400.0, &c->checkpoint_interval_s))
            return 0;
    } else if (IS("learn", "episode_actions")) {
        if (!get_ulong(p, s, n, v, 1, 1000000, &u)) return 0;
        c->episode_actions = (unsigned)u;
    } else if (IS("learn", "success_distance_m")) {
        if (!get_double(p, s, n, v, 0.05, 100.0, &c->success_distance_m))
            return 0;
    } else if (IS("learn", "growth_source")) {
        if (!strcmp(v, "estimate")) c->growth_source = FW_GROWTH_ESTIMATE;
        else if (!strcmp(v, "range")) c->growth_source = FW_GROWTH_RANGE;
        else return fail(p, s, n, v, "unknown source; fix: range (needs "
                         "[bus] range_sensor = vl53l0x) or estimate");
    } else if (IS("learn", "growth_estimate_mps")) {
        if (!get_double(p, s, n, v, 0.0, 2.0, &c->growth_estimate_mps))
            return 0;
    } else if (IS("learn", "seed")) {
        if (!get_ulong(p, s, n, v, 0, 0xffffffffUL, &u)) return 0;
        c->seed = u;
    } else {
        return fail(p, s, n, v, "unknown key; fix: remove it or check the "
                    "spelling against firmware/config/needsbot.ini");
    }
#undef IS
    return 1;
}

int fw_config_read(fw_config *c, FILE *f, const char *name, char *err,
                   size_t errlen)
{
    parse_ctx p;
    ctx_init(&p, f, name, c, err, errlen);
    return run_parse(&p, config_handler);
}

static int config_read(void *c, FILE *f, const char *name, char *err,
                       size_t errlen)
{
    return fw_config_read(c, f, name, err, errlen);
}

int fw_config_load(fw_config *c, const char *path, char *err, size_t errlen)
{
    return load_path(config_read, c, path, err, errlen);
}

int fw_config_check(const fw_config *c, char *err, size_t errlen)
{
    if (c->learn && c->growth_source == FW_GROWTH_RANGE && !c->range_sensor) {
        snprintf(err, errlen, "[learn] growth_source = range but [bus] "
                 "range_sensor = none; fix: set range_sensor = vl53l0x or "
                 "growth_source = estimate");
        return -EINVAL;
    }
    if (c->exploration_floor > c->exploration_cap) {
        snprintf(err, errlen, "[learn] exploration_floor = %g is above "
                 "exploration_cap = %g; fix: a floor at most the cap (or raise "
                 "the cap)", c->exploration_floor, c->exploration_cap);
        return -EINVAL;
    }
    if (c->learn && !c->checkpoint[0]) {
        snprintf(err, errlen, "[paths] checkpoint is empty but learning is "
                 "on; fix: give a checkpoint path (e.g. "
                 "/var/lib/needsbot/checkpoint.nlp)");
        return -EINVAL;
    }
    if (!c->policy[0] && !c->checkpoint[0]) {
        snprintf(err, errlen, "[paths] policy is empty; fix: give the policy "
                 "file trained in simulation (needsbot train quadruped)");
        return -EINVAL;
    }
    return 0;
}

/* ---- servo calibration ------------------------------------------------------ */

static int servo_handler(void *user, const char *s, const char *n,
                         const char *v)
{
    parse_ctx *p = user;
    int rc;
    if (p->failed)
        return 0;
    rc = nl_servo_cal_set(p->target, s, n, v);
    if (rc != NL_SERVO_OK)
        return fail(p, s, n, v, "%s", nl_servo_strerror(rc));
    return 1;
}

int fw_servo_read(nl_servo_cal *cal, FILE *f, const char *name, char *err,
                  size_t errlen)
{
    parse_ctx p;
    const char *sec = NULL, *key = NULL;
    int rc;
    nl_servo_cal_init(cal);
    ctx_init(&p, f, name, cal, err, errlen);
    rc = run_parse(&p, servo_handler);
    if (rc < 0)
        return rc;
    rc = nl_servo_cal_check(cal, &sec, &key);
    if (rc != NL_SERVO_OK) {
        snprintf(err, errlen, "%s: [%s]%s%s: %s", name, sec ? sec : "?",
                 key ? " " : "", key ? key : "", nl_servo_strerror(rc));
        return -EINVAL;
    }
    return 0;
}

static int servo_read(void *cal, FILE *f, const char *name, char *err,
                      size_t errlen)
{
    return fw_servo_read(cal, f, name, err, errlen);
}

int fw_servo_load(nl_servo_cal *cal, const char *path, char *err,
                  size_t errlen)
{
    return load_path(servo_read, cal, path, err, errlen);
}

int fw_servo_uncalibrated(const nl_servo_cal *cal, const char *path,
                          char *msg, size_t msglen)
{
    uint32_t bits = nl_servo_cal_uncalibrated(cal);
    int j, first = -1, n = 0;
    size_t len;
    if (!msg || !msglen)
        return -EINVAL;
    msg[0] = 0;
    for (j = 0; j < FW_JOINTS; j++) {
        if (!(bits & (1u << j)))
            continue;
        n++;
        if (first < 0) {
            first = j;
            snprintf(msg, msglen, "%s: [servo.%s] calibrated = 0", path,
                     fw_joint_names[j]);
        } else {
            len = strlen(msg);
            snprintf(msg + len, msglen - len, "%s%s",
                     n == 2 ? " (also " : ", ", fw_joint_names[j]);
        }
    }
    if (n) {
        len = strlen(msg);
        snprintf(msg + len, msglen - len, "%s: %s (needsbot servo-cal "
                 "--joint %s starts there)", n > 1 ? ")" : "",
                 nl_servo_strerror(NL_SERVO_EUNCALIBRATED),
                 fw_joint_names[first]);
    }
    return n;
}

/* ---- IMU settings ---------------------------------------------------------- */

static int imu_handler(void *user, const char *s, const char *n,
                       const char *v)
{
    parse_ctx *p = user;
    int st;
    if (p->failed)
        return 0;
    st = nl_imu_cfg_set(p->target, s, n, v);
    if (st == NL_IMU_OK)
        return 1;
    return fail(p, s, n, v, "%s; fix: %s", nl_imu_strerror(st),
                nl_imu_cfg_rule(s, n));
}

int fw_imu_read(nl_imu_cfg *m, FILE *f, const char *name, char *err,
                size_t errlen)
{
    parse_ctx p;
    nl_imu_cfg_default(m);
    ctx_init(&p, f, name, m, err, errlen);
    return run_parse(&p, imu_handler);
}

static int imu_read(void *m, FILE *f, const char *name, char *err,
                    size_t errlen)
{
    return fw_imu_read(m, f, name, err, errlen);
}

int fw_imu_load(nl_imu_cfg *m, const char *path, char *err, size_t errlen)
{
    return load_path(imu_read, m, path, err, errlen);
}
