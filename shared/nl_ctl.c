/*
 * nl_ctl.c - the quadruped's controller; see nl_ctl.h.  No I/O, no malloc.
 * The arithmetic is the firmware's (the order of operations of its IMU
 * path and progress), which the simulator always reproduced: a policy
 * decides the same on both.
 */
#include "nl_ctl.h"

#include <math.h>
#include <string.h>

const char *nl_ctl_strerror(int status)
{
    switch (status) {
    case NL_CTL_EINVAL: return "invalid controller argument or setting (NULL, a rate, time, gain, sensitivity, scale or oscillator out of range, a bad sensing or primitive-set setting), or a call out of place: check the call";
    case NL_CTL_ECAL: return "the servo calibration is incomplete or a joint's min_us..max_us holds no PCA9685 step: check it (nl_servo_cal_check) or widen the pulse limits";
    case NL_CTL_EAGENT: return "the agent does not fit the task (2 need levels, the primitive set's primitive count): use the policy's own task settings";
    default: return status >= 0 ? "ok" : "unknown nl_ctl status code";
    }
}

void nl_ctl_cfg_default(nl_ctl_cfg *c)
{
    int i;
    if (!c)
        return;
    memset(c, 0, sizeof *c);
    c->rate_hz = 50.0;
    c->rest_hold_s = 0.5;
    c->bias_s = 1.0;
    c->attitude_kp = NL_ATTITUDE_KP;
    /* MPU-6050 at +-4 g and +-500 dps (shared/imu.ini): register map 4.4,
     * 4.5. */
    c->accel_lsb_per_g = 8192.0;
    c->gyro_lsb_per_dps = 65.5;
    for (i = 0; i < 3; i++)
        c->accel_scale[i] = 1.0;
    c->osc_hz = NL_SERVO_OSC_HZ;
    c->progress = NL_CTL_PROGRESS_RANGE;
    /* The paper's measured needs-learning gait speed (section 4.1). */
    c->estimate_mps = 0.058;
    for (i = 0; i < 3; i++)
        c->mag_scale[i] = NL_AK8963_UT_PER_LSB;
}

static int cfg_ok(const nl_ctl_cfg *c)
{
    int i;
    if (!(c->rate_hz > 0.0) || !isfinite(c->rate_hz) ||
        !(c->rest_hold_s >= 0.0) || !isfinite(c->rest_hold_s) ||
        !(c->bias_s >= 0.0) || !isfinite(c->bias_s) ||
        !(c->attitude_kp >= 0.0) || !isfinite(c->attitude_kp) ||
        !(c->accel_lsb_per_g > 0.0) || !(c->gyro_lsb_per_dps > 0.0) ||
        !(c->osc_hz > 0.0) || !isfinite(c->osc_hz) ||
        c->progress > NL_CTL_PROGRESS_ESTIMATE ||
        !isfinite(c->estimate_mps) || !isfinite(c->success_distance_m) ||
        !(c->mag_gain >= 0.0) || !isfinite(c->mag_gain))
        return 0;
    for (i = 0; i < 3; i++)
        if (!isfinite(c->gyro_bias[i]) || !isfinite(c->accel_offset[i]) ||
            !isfinite(c->accel_scale[i]) || !isfinite(c->mag_scale[i]) ||
            !isfinite(c->mag_offset[i]))
            return 0;
    return 1;
}

/* Start-up lengths in ticks, rounded as the firmware always did. */
static uint64_t ticks_of(double s, double rate_hz)
{
    return (uint64_t)(s * rate_hz + 0.5);
}

static void command(nl_ctl *c)
{
    int n = nl_servo_counts(c->cal, &c->grid, c->robot, c->targets, c->counts);
    if (n > 0)
        c->clamps += (uint64_t)n;
}

int nl_ctl_init(nl_ctl *c, const nl_ctl_cfg *cfg, const nl_quad_robot *robot,
                const nl_servo_cal *cal, const nl_quad_sense_cfg *sense,
                const nl_quad_primset *prims, nl_agent *agent)
{
    uint32_t j, lo, hi;
    if (!c || !cfg || !robot || !cal || !sense || !prims || !cfg_ok(cfg) ||
        nl_quad_key_count(sense) == 0 || nl_quad_primset_count(prims) == 0 ||
        !(robot->control_hz > 0.0))
        return NL_CTL_EINVAL;
    if (nl_servo_cal_check(cal, NULL, NULL) != NL_SERVO_OK)
        return NL_CTL_ECAL;
    /* x holds the two levels of nl_quad_sense: basic, growth. */
    if (agent && (nl_agent_params(agent)->levels != 2 ||
                  nl_agent_params(agent)->n_primitives != nl_quad_primset_count(prims)))
        return NL_CTL_EAGENT;
    memset(c, 0, sizeof *c);
    c->cfg = *cfg;
    c->robot = robot;
    c->cal = cal;
    c->sense = sense;
    c->prims = prims;
    c->agent = agent;
    if (nl_servo_grid_init(&c->grid, cfg->osc_hz,
                           nl_servo_prescale(cfg->osc_hz, robot->control_hz)) != NL_SERVO_OK)
        return NL_CTL_EINVAL;
    for (j = 0; j < NL_QUAD_JOINTS; j++) {
        if (nl_servo_joint_limits(&cal->joint[j], &c->grid, &lo, &hi) != NL_SERVO_OK)
            return NL_CTL_ECAL;
        c->mask |= (uint16_t)(1u << cal->joint[j].channel);
    }
    c->dt = 1.0 / cfg->rate_hz;
    c->rest_ticks = ticks_of(cfg->rest_hold_s, cfg->rate_hz);
    c->bias_ticks = ticks_of(cfg->bias_s, cfg->rate_hz);
    c->phase = NL_CTL_IDLE;
    c->bias_status = 1;
    c->prim = -1;
    for (j = 0; j < NL_SERVO_CHANNELS; j++)
        c->counts[j] = NL_SERVO_OFF;
    memcpy(c->targets, robot->rest_rad, sizeof c->targets);
    command(c);
    nl_attitude_init(&c->att, cfg->attitude_kp, 0.0);
    return NL_CTL_OK;
}

int nl_ctl_start(nl_ctl *c)
{
    if (!c || !c->robot)
        return NL_CTL_EINVAL;
    memcpy(c->targets, c->robot->rest_rad, sizeof c->targets);
    command(c);
    memset(c->startup_bias, 0, sizeof c->startup_bias);
    nl_imu_bias_reset(&c->bias);
    nl_attitude_init(&c->att, c->cfg.attitude_kp, 0.0);
    nl_heading_init(&c->hd);
    c->phase = NL_CTL_STARTING;
    c->ticks = 0;
    c->in_episode = 0;
    c->hold_left = 0;
    c->prim = -1;
    c->prim_tick = 0;
    return NL_CTL_OK;
}

/* The sample in SI: the firmware's mpu_read order (decode, offset, scale;
 * both gyro biases at once). */
static void decode(nl_ctl *c, const int16_t imu[6])
{
    const nl_ctl_cfg *k = &c->cfg;
    int i;
    nl_imu_from_counts(imu, k->accel_lsb_per_g, k->gyro_lsb_per_dps, c->accel,
                       c->gyro);
    for (i = 0; i < 3; i++) {
        c->accel[i] = (c->accel[i] - k->accel_offset[i]) * k->accel_scale[i];
        c->gyro[i] -= k->gyro_bias[i] + c->startup_bias[i];
    }
}

/* The episode starts at tick index `tick`. */
static void begin(nl_ctl *c, uint64_t tick)
{
    if (c->agent)
        nl_begin_episode(c->agent);
    c->in_episode = 1;
    c->actions = 0;
    c->hold_left = 0;
    c->prim_tick = 0;
    c->episode_tick = tick;
    c->range_start_mm = c->range_mm;
    c->progress_m = 0.0;
    c->yaw_start = c->yaw;
    c->yaw_start_pending = c->cfg.mag_gain > 0.0 && !c->hd.started;
    c->heading = 0.0;
    c->cos_sum = 0.0;
}

static int startup_tick(nl_ctl *c, const nl_ctl_raw *raw)
{
    decode(c, raw->imu);
    if (c->ticks >= c->rest_ticks)
        nl_imu_bias_add(&c->bias, c->accel, c->gyro);
    c->ticks++;
    if (c->ticks < c->rest_ticks + c->bias_ticks)
        return NL_CTL_STARTUP;
    if (c->bias_ticks == 0) {
        c->bias_status = 1;
    } else {
        double mean[3];
        int i;
        c->bias_status = nl_imu_bias_finish(&c->bias, NL_IMU_STILL_GYRO_STD,
                                            NL_IMU_STILL_ACCEL_STD, mean);
        if (c->bias_status == NL_IMU_OK)
            for (i = 0; i < 3; i++)
                c->startup_bias[i] = mean[i];
    }
    nl_attitude_init(&c->att, c->cfg.attitude_kp, 0.0);
    nl_heading_init(&c->hd);
    c->yaw = 0.0;
    c->phase = NL_CTL_RUNNING;
    c->range_valid = 0;
    begin(c, c->ticks);
    return NL_CTL_READY;
}

static void take_range(nl_ctl *c, const nl_ctl_raw *raw)
{
    if (raw->range == NL_CTL_RANGE_LOST) {
        c->range_lost = 1;
    } else if (raw->range == NL_CTL_RANGE_NEW) {
        c->range_mm = raw->range_mm;
        if (!c->range_valid) {
            c->range_valid = 1;
            c->range_start_mm = raw->range_mm;
        }
    }
}

/* The heading error of this tick: the yaw (-pi..pi) minus the start
 * heading, wrapped once into -pi..pi (the difference of two angles of
 * -pi..pi lies in -2 pi..2 pi).  A tick after the episode's start tick
 * adds cos h to the estimate's sum. */
static void update_heading(nl_ctl *c, const nl_ctl_raw *raw)
{
    if (c->cfg.mag_gain > 0.0) {
        int have = raw->mag_state == NL_CTL_MAG_NEW;
        if (have) {
            nl_imu_mag_from_counts(raw->mag, c->cfg.mag_scale,
                                   c->cfg.mag_offset, c->mag);
            c->mag_yaw = nl_imu_mag_heading(c->mag, c->att.roll, c->att.pitch);
        }
        nl_heading_update(&c->hd, c->att.yaw, have, c->mag_yaw,
                          c->cfg.mag_gain, c->dt);
        c->yaw = c->hd.yaw;
    } else {
        c->yaw = c->att.yaw;
    }
    if (c->yaw_start_pending) {
        c->yaw_start = c->yaw;
        c->yaw_start_pending = 0;
    }
    c->heading = nl_heading_wrap(c->yaw - c->yaw_start);
    /* Only progress along the start heading reads the sum: no cosine a
     * tick for the policies that do not sense the heading. */
    if (c->ticks - 1 > c->episode_tick && nl_quad_senses_heading(c->sense))
        c->cos_sum += cos(c->heading);
}

/* Progress, along the start heading when the policy senses the heading
 * (nl_quad_senses_heading); see nl_ctl_sense.  Without it the expressions
 * are the ones every policy trained before the heading was trained with,
 * term for term (the same doubles). */
static void update_progress(nl_ctl *c)
{
    int along = nl_quad_senses_heading(c->sense);
    if (c->cfg.progress == NL_CTL_PROGRESS_RANGE && c->range_valid &&
        !c->range_lost) {
        c->progress_m = ((double)c->range_start_mm - c->range_mm) / 1000.0;
        if (along)
            c->progress_m += ((double)c->range_mm / 1000.0 + c->robot->range_x_m) *
                             (1.0 - cos(c->heading));
    } else if (along) {
        c->progress_m = c->cfg.estimate_mps * c->cos_sum * c->dt;
    } else {
        c->progress_m = c->cfg.estimate_mps *
                        (double)(c->ticks - 1 - c->episode_tick) * c->dt;
    }
}

/* nl_quad_sense on what the controller knows now. */
static void sense_obs(nl_ctl *c)
{
    nl_quad_obs *o = &c->obs;
    o->roll = c->att.roll;
    o->pitch = c->att.pitch;
    memcpy(o->rate, c->att.rate, sizeof o->rate);
    memcpy(o->accel, c->accel, sizeof o->accel);
    o->progress_m = c->progress_m;
    memcpy(o->targets, c->targets, sizeof o->targets);
    o->heading = c->heading;
    nl_quad_sense(c->robot, c->sense, o, c->x, &c->key);
}

static int run_status(nl_ctl *c)
{
    if (c->hold_left > 0) {
        c->hold_left--;
        if (c->prim_tick > 0) {
            /* A moving primitive: this tick's targets (the sensing above
             * saw the last tick's, as the servos did). */
            c->prim_tick++;
            nl_quad_primset_at(c->robot, c->prims, (uint32_t)c->prim,
                               c->prim_start, c->prim_tick, c->targets);
            command(c);
        }
        return NL_CTL_HOLD;
    }
    if ((c->cfg.episode_actions && c->actions >= c->cfg.episode_actions) ||
        (c->cfg.success_distance_m > 0.0 &&
         c->progress_m >= c->cfg.success_distance_m))
        return NL_CTL_LIMIT;
    return NL_CTL_DUE;
}

int nl_ctl_sense(nl_ctl *c, const nl_ctl_raw *raw)
{
    if (!c || !raw)
        return NL_CTL_EINVAL;
    if (c->phase == NL_CTL_STARTING)
        return startup_tick(c, raw);
    if (c->phase != NL_CTL_RUNNING)
        return NL_CTL_EINVAL;
    c->ticks++;
    decode(c, raw->imu);
    nl_attitude_update(&c->att, c->accel, c->gyro, c->dt);
    update_heading(c, raw);
    take_range(c, raw);
    update_progress(c);
    sense_obs(c);
    return run_status(c);
}

int nl_ctl_sense_given(nl_ctl *c, double roll, double pitch,
                       const double rate[3], double heading,
                       double progress_m)
{
    if (!c || !rate || c->phase != NL_CTL_RUNNING)
        return NL_CTL_EINVAL;
    c->ticks++;
    c->att.roll = roll;
    c->att.pitch = pitch;
    memcpy(c->att.rate, rate, sizeof c->att.rate);
    c->heading = heading;
    c->progress_m = progress_m;
    sense_obs(c);
    return run_status(c);
}

int nl_ctl_due(const nl_ctl *c)
{
    return c && c->phase == NL_CTL_RUNNING && c->ticks > 0 && c->hold_left == 0;
}

/* A primitive or an action of `ticks` starts at this due tick. */
static void started(nl_ctl *c, int32_t prim, uint32_t ticks)
{
    command(c);
    c->prim = prim;
    c->hold_left = ticks - 1;
    c->actions++;
}

int nl_ctl_apply(nl_ctl *c, uint32_t prim)
{
    int moves;
    if (!nl_ctl_due(c) || prim >= nl_quad_primset_count(c->prims))
        return NL_CTL_EINVAL;
    moves = nl_quad_primset_moves(c->prims);
    memcpy(c->prim_start, c->targets, sizeof c->prim_start);
    nl_quad_primset_at(c->robot, c->prims, prim, c->prim_start,
                       moves ? 1u : c->prims->ticks, c->targets);
    started(c, (int32_t)prim, c->prims->ticks);
    c->prim_tick = moves ? 1u : 0u;
    return NL_CTL_OK;
}

int32_t nl_ctl_decide(nl_ctl *c)
{
    int32_t prim;
    if (!nl_ctl_due(c) || !c->agent)
        return NL_CTL_EINVAL;
    prim = nl_act(c->agent, c->key, c->x);
    if (prim < 0)
        return prim;
    if (nl_ctl_apply(c, (uint32_t)prim) != NL_CTL_OK)
        return NL_CTL_EINVAL;
    return prim;
}

int nl_ctl_set_targets(nl_ctl *c, const double t[NL_QUAD_JOINTS],
                       uint32_t ticks)
{
    uint32_t j;
    if (!c || !t || !c->robot || (ticks > 0 && !nl_ctl_due(c)))
        return NL_CTL_EINVAL;
    for (j = 0; j < NL_QUAD_JOINTS; j++)
        c->targets[j] = t[j] != t[j] ? c->robot->rest_rad[j] : t[j];
    nl_quad_clamp(c->robot, c->targets);
    c->prim_tick = 0;
    if (ticks > 0)
        started(c, -1, ticks);
    else
        command(c);
    return NL_CTL_OK;
}

uint32_t nl_ctl_pulses(const nl_ctl *c, uint16_t counts[NL_SERVO_CHANNELS])
{
    if (!c)
        return 0;
    if (counts)
        memcpy(counts, c->counts, sizeof c->counts);
    return c->mask;
}

int nl_ctl_end_episode(nl_ctl *c, int failed)
{
    int rc = NL_OK;
    if (!c)
        return NL_CTL_EINVAL;
    if (!c->in_episode)
        return NL_CTL_OK;
    if (c->agent) {
        rc = nl_end_episode(c->agent, c->key, c->x, failed);
        if (rc != NL_OK)
            return rc;
    }
    c->in_episode = 0;
    c->episodes++;
    return NL_CTL_OK;
}

int nl_ctl_begin_episode(nl_ctl *c)
{
    if (!c || c->phase != NL_CTL_RUNNING || c->in_episode || c->ticks == 0)
        return NL_CTL_EINVAL;
    begin(c, c->ticks - 1);
    update_progress(c);
    sense_obs(c);
    return run_status(c);
}
