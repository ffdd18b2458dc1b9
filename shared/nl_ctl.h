/*
 * nl_ctl.h - the quadruped's controller: everything that runs every
 * control tick (20 ms) from the chips' raw data to the servos' pulse
 * counts, shared by the firmware (its 50 Hz loop) and the simulator (the
 * trainer's episode loop and the Gymnasium env, through cffi).
 *
 * Why it is here: a policy only means the same thing in simulation and on
 * the robot if both run the same controller.  The firmware keeps timing,
 * I/O, safety and checkpoints; the simulator keeps the physics and the
 * chips' encoding; the rest is this.
 *
 * One tick, the firmware's and the simulator's alike:
 *
 *   raw chip data (MPU-6050 counts, VL53L0X mm)     nl_ctl_raw
 *     -> nl_ctl_sense: start-up, or counts -> SI (imu.ini calibration,
 *        start-up gyro bias removed) -> Mahony attitude (nl_imu.h) ->
 *        heading (the filter's yaw since the episode start: the
 *        bias-corrected gyro integrated in the world frame) -> progress
 *        along the start heading (range or estimate) -> nl_quad_sense (x,
 *        state key)
 *     -> [caller: safety, task judgement]
 *     -> when a primitive is due: nl_ctl_decide (the needs agent's nl_act)
 *        or nl_ctl_apply (a primitive chosen outside: the trainer's
 *        Q-learner) or nl_ctl_set_targets (joint targets: the Gymnasium
 *        env) -> joint limits -> pulse counts on the PCA9685's grid
 *     -> nl_ctl_pulses -> the caller writes them (PCA9685, or the
 *        simulated servos).
 *
 * Start-up (nl_ctl_start, from the rest pose): the rest pose is held for
 * rest_hold_s, then the gyro is averaged over bias_s while the robot
 * stands still (nl_imu_bias_*: the mean becomes the start-up bias if it
 * was still), then the filter restarts: the next tick's sample starts it,
 * and that tick is the first of the episode (a primitive is due).
 *
 * Episodes: the start-up's end begins one (the agent's nl_begin_episode);
 * a due tick reports NL_CTL_LIMIT once the episode has run episode_actions
 * primitives or its progress reached success_distance_m (what the robot
 * itself can know: the simulator judges ground truth outside); the caller
 * ends it (nl_ctl_end_episode) and begins the next (nl_ctl_begin_episode).
 *
 * Portable C99, libc + libm only, no I/O, no allocation: the caller owns
 * the nl_ctl and everything it points to.  Prefix nl_ctl_ / NL_CTL_.
 * Units: rad, rad/s, m/s^2, m, s; body frame x forward, y left, z up.
 */
#ifndef NL_CTL_H
#define NL_CTL_H

#include <stdint.h>

#include "nl.h"
#include "nl_imu.h"
#include "nl_quad.h"
#include "nl_servo.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Status codes, and what nl_ctl_sense says about a tick. */
enum nl_ctl_status {
    NL_CTL_OK = 0,        /* success (the calls that only succeed or fail) */
    NL_CTL_STARTUP = 0,   /* sense: the start-up goes on (no decision) */
    NL_CTL_READY = 1,     /* sense: the start-up ended with this tick; the
                             next tick is the episode's first */
    NL_CTL_HOLD = 2,      /* sense: running; the current primitive holds */
    NL_CTL_DUE = 3,       /* sense: running; a new primitive is due now */
    NL_CTL_LIMIT = 4,     /* sense: due, and the episode reached its bounds
                             (episode_actions, success_distance_m) */
    NL_CTL_EINVAL = -1,   /* NULL pointer, bad setting, or a call out of
                             place (e.g. a decision while none is due) */
    NL_CTL_ECAL = -2,     /* the servo calibration failed nl_servo_cal_check
                             or a joint's pulse limits hold no grid step */
    NL_CTL_EAGENT = -3    /* the agent has not 2 need levels, or its
                             primitive count is not the set's */
};

/* Message for a negative status: static, never NULL. */
const char *nl_ctl_strerror(int status);

/* Where the growth need's progress comes from. */
#define NL_CTL_PROGRESS_RANGE 0u     /* start range minus range now (a wall
                                        ahead); the estimate until the first
                                        reading, and after the sensor is lost */
#define NL_CTL_PROGRESS_ESTIMATE 1u  /* estimate_mps times the time walked */

/* Settings (the firmware's needsbot.ini and imu.ini; the simulator's
 * defaults are the same). */
typedef struct nl_ctl_cfg {
    double rate_hz;             /* control ticks per s ([loop] rate_hz; the
                                   simulator: robot.ini control_hz); the
                                   filter's dt is 1 / rate_hz */
    double rest_hold_s;         /* start-up: rest pose held first (s) */
    double bias_s;              /* start-up: gyro bias window (s) after it;
                                   ticks = (uint64_t)(s * rate_hz + 0.5) */
    double attitude_kp;         /* Mahony gain (1/s), >= 0 */
    double accel_lsb_per_g;     /* the MPU's sensitivities at its configured */
    double gyro_lsb_per_dps;    /* ranges (4 g: 8192, 500 dps: 65.5) */
    double gyro_bias[3];        /* imu.ini calibration: rad/s, subtracted */
    double accel_offset[3];     /* m/s^2, subtracted */
    double accel_scale[3];      /* multiplied after the offset */
    double osc_hz;              /* PCA9685 oscillator ([bus] pca9685_osc_hz);
                                   the frame rate is robot.ini control_hz */
    uint32_t episode_actions;   /* primitives after which an episode ends
                                   (NL_CTL_LIMIT); 0: no limit */
    double success_distance_m;  /* progress (m) after which it ends; <= 0:
                                   no such end */
    uint32_t progress;          /* NL_CTL_PROGRESS_* */
    double estimate_mps;        /* forward speed the estimate assumes (m/s) */
    double mag_gain;            /* imu.ini [imu] mag_gain (1/s) when the
                                   firmware found an MPU-9250's AK8963; 0:
                                   the heading is the gyro's alone (the
                                   default, and the simulator's) */
    double mag_scale[3];        /* uT per AK8963 count by its axes
                                   (nl_imu_mag_scale of its ASA) */
    double mag_offset[3];       /* imu.ini mag_offset: uT, body frame */
} nl_ctl_cfg;

/* Defaults: 50 Hz, rest 0.5 s, bias 1.0 s, NL_ATTITUDE_KP, 4 g / 500 dps,
 * an uncalibrated IMU (zero offsets, unit scales), 25 MHz, no episode
 * limits, progress from the range, estimate 0.058 m/s (the paper's gait),
 * no magnetometer (mag_gain 0; scales NL_AK8963_UT_PER_LSB, offsets 0).
 * Nothing for NULL. */
void nl_ctl_cfg_default(nl_ctl_cfg *c);

/* One tick's raw chip data. */
#define NL_CTL_RANGE_NONE 0   /* no new range reading this tick */
#define NL_CTL_RANGE_NEW 1    /* range_mm is a new reading */
#define NL_CTL_RANGE_LOST 2   /* the range sensor failed: progress from the
                                 estimate from now on (until nl_ctl_init) */

/* The magnetometer this tick. */
#define NL_CTL_MAG_NONE 0     /* no new reading (or no magnetometer) */
#define NL_CTL_MAG_NEW 1      /* mag is a new AK8963 reading */

typedef struct nl_ctl_raw {
    int16_t imu[6];           /* MPU-6050 sample registers: accel x y z,
                                 gyro x y z (signed 16-bit counts) */
    int32_t range;            /* NL_CTL_RANGE_* */
    uint32_t range_mm;        /* VL53L0X reading (mm) when range is NEW */
    int32_t mag_state;        /* NL_CTL_MAG_* */
    int16_t mag[3];           /* AK8963 HX HY HZ (its axes, 16-bit output)
                                 when mag_state is NEW */
} nl_ctl_raw;

/* Phases. */
#define NL_CTL_IDLE 0u        /* after nl_ctl_init: nl_ctl_start first */
#define NL_CTL_STARTING 1u    /* start-up */
#define NL_CTL_RUNNING 2u     /* the loop: sensing and decisions */

/* The controller.  Fields are for reading (logs, the simulator's
 * observation); only nl_ctl_* calls change them. */
typedef struct nl_ctl {
    /* set by nl_ctl_init, never changed after */
    nl_ctl_cfg cfg;
    const nl_quad_robot *robot;     /* checked description (nl_quad_robot_check) */
    const nl_servo_cal *cal;        /* checked calibration */
    const nl_quad_sense_cfg *sense; /* the policy's sensing */
    const nl_quad_primset *prims;   /* the policy's primitive set */
    nl_agent *agent;                /* the needs agent nl_ctl_decide asks;
                                       NULL when primitives come from outside */
    nl_servo_grid grid;             /* the PCA9685 frame at control_hz */
    double dt;                      /* s per tick, 1 / rate_hz */
    uint64_t rest_ticks;            /* start-up ticks at rest before the bias */
    uint64_t bias_ticks;            /* start-up ticks of the bias window */
    uint16_t mask;                  /* bit n: channel n drives a joint */

    /* the IMU */
    uint32_t phase;                 /* NL_CTL_IDLE / STARTING / RUNNING */
    uint64_t ticks;                 /* ticks sensed since nl_ctl_start */
    double startup_bias[3];         /* rad/s, this start-up's measured gyro
                                       bias (0 until it is taken) */
    int32_t bias_status;            /* last start-up: NL_IMU_OK (bias taken),
                                       NL_IMU_EMOVING (not still: kept the
                                       old), 1 (bias_s = 0: not measured) */
    nl_imu_bias bias;               /* this start-up's sums */
    nl_attitude att;                /* the filter: roll, pitch, rate[] */
    double accel[3];                /* the last sample, m/s^2, calibrated */
    double gyro[3];                 /* rad/s, calibrated, biases removed */

    /* heading */
    nl_heading hd;                  /* gyro yaw + magnetometer (mag_gain > 0) */
    double mag[3];                  /* the last magnetometer field, uT, body
                                       frame, offsets removed */
    double mag_yaw;                 /* its tilt-compensated heading (rad) */
    double yaw;                     /* rad: the filter's yaw (mag_gain 0) or
                                       the fused one */
    int32_t yaw_start_pending;      /* the start heading is taken at the
                                       next update (the fused yaw is not
                                       started yet) */
    double yaw_start;               /* rad, the yaw at the episode start:
                                       the start heading */
    double heading;                 /* rad, -pi..pi: yaw now minus
                                       yaw_start (+ = turned left) */
    double cos_sum;                 /* sum of cos(heading) over the episode's
                                       ticks since its start (the estimate's
                                       ticks along the start heading; kept
                                       for a policy that senses the
                                       heading only) */

    /* progress */
    int32_t range_lost;             /* the sensor failed (sticky) */
    int32_t range_valid;            /* range_start_mm is set this run */
    uint32_t range_start_mm;        /* the episode's start range */
    uint32_t range_mm;              /* the last reading */
    double progress_m;              /* progress along the start heading
                                       this episode (m) */

    /* sensing */
    nl_quad_obs obs;                /* what nl_quad_sense saw this tick */
    double x[2];                    /* x basic, x growth */
    uint64_t key;                   /* state key */

    /* actuation */
    double targets[NL_QUAD_JOINTS]; /* commanded joint targets (rad), within
                                       the joint limits */
    uint16_t counts[NL_SERVO_CHANNELS]; /* pulse counts by channel
                                       (NL_SERVO_OFF on unused channels) */
    uint64_t clamps;                /* joints a joint or pulse limit clamped */

    /* episode */
    int32_t in_episode;             /* 1 between begin and end */
    uint32_t episodes;              /* episodes ended since nl_ctl_init */
    uint32_t actions;               /* primitives started this episode */
    uint64_t episode_tick;          /* tick index (ticks - 1) of its start */
    uint32_t hold_left;             /* ticks the current primitive still
                                       holds; 0: a new one is due at the
                                       next running tick (or at this one,
                                       after it was sensed) */
    int32_t prim;                   /* the last primitive started, -1 none */
    uint32_t prim_tick;             /* a moving primitive (nl_quad_primset_
                                       moves): its tick now, 1 .. ticks; 0
                                       when no primitive moves the targets */
    double prim_start[NL_QUAD_JOINTS]; /* its start targets (rad) */
} nl_ctl;

/* Set up a controller: copies cfg, keeps the pointers (the caller keeps
 * robot, cal, sense, prims and agent alive and unchanged while it runs).
 * agent may be NULL (every primitive then comes from nl_ctl_apply or
 * nl_ctl_set_targets).  Phase IDLE, targets at rest.
 * NL_CTL_OK, NL_CTL_EINVAL (NULL, a setting out of range, a bad
 * sense / primitive-set setting), NL_CTL_ECAL (calibration), NL_CTL_EAGENT
 * (the agent's levels != 2 or n_primitives != nl_quad_primset_count). */
int nl_ctl_init(nl_ctl *c, const nl_ctl_cfg *cfg, const nl_quad_robot *robot,
                const nl_servo_cal *cal, const nl_quad_sense_cfg *sense,
                const nl_quad_primset *prims, nl_agent *agent);

/* Start (or restart, e.g. after the firmware waited for the robot to be
 * level) from the rest pose: targets at rest, their counts, no start-up
 * bias (every start-up measures afresh, so each one is the same), bias
 * sums empty, filter unstarted, phase STARTING.  An episode still open is
 * dropped, not ended (end it first to score it: the start-up's end begins
 * the next).  NL_CTL_OK or NL_CTL_EINVAL. */
int nl_ctl_start(nl_ctl *c);

/* One tick's sensing from the chips' data (call once per tick, after the
 * sample was taken).
 * STARTING: the sample (counts -> SI: accel = (counts / lsb * g - offset)
 * * scale, gyro = counts / lsb * pi / 180 - gyro_bias - startup_bias)
 * joins the bias sums after the rest ticks; after rest_ticks + bias_ticks
 * ticks (at least one) the bias is taken if the robot was still, the
 * filter restarts, an episode begins: returns NL_CTL_READY (else
 * NL_CTL_STARTUP).
 * RUNNING: the filter's update over dt, the yaw (the filter's; with
 * mag_gain > 0 nl_heading_update of it and of the tilt-compensated heading
 * of a NEW magnetometer reading), the heading h = yaw - yaw_start
 * wrapped to -pi..pi, the progress (range, once a reading came in this
 * run: (start - now) / 1000; else the estimate: estimate_mps * ticks of
 * the episode * dt), nl_quad_sense on attitude, heading, rates, accel,
 * progress and the targets.  When the policy senses the heading
 * (nl_quad_senses_heading: heading_bins > 1 or heading_limit_rad > 0) the
 * progress is along the start heading (range: the body centre's distance
 * to the wall ahead is (range + range_x_m) cos h for a wall square to the
 * start heading, so
 * progress = (start - now) / 1000 + (now / 1000 + range_x_m) (1 - cos h),
 * which is (start - now) / 1000 exactly when h = 0; else the estimate:
 * estimate_mps * dt * the sum of cos h over the episode's ticks, which is
 * estimate_mps * ticks * dt exactly when h = 0).  Returns NL_CTL_DUE or
 * NL_CTL_LIMIT when a primitive is due, NL_CTL_HOLD otherwise.  With no
 * episode open (after nl_ctl_end_episode) it goes on filtering and sensing:
 * the firmware watches the attitude so while it waits for the robot to be
 * level.  NL_CTL_EINVAL for NULL or phase IDLE. */
int nl_ctl_sense(nl_ctl *c, const nl_ctl_raw *raw);

/* A running tick's sensing from an attitude, heading error (rad) and
 * progress given by the caller instead of the chips' data (the firmware's
 * --replay of a trainer's observations: golden traces).  rate[3] rad/s.
 * The same returns as nl_ctl_sense in RUNNING; NL_CTL_EINVAL outside it. */
int nl_ctl_sense_given(nl_ctl *c, double roll, double pitch,
                       const double rate[3], double heading,
                       double progress_m);

/* 1 when a primitive is due at this running tick: after nl_ctl_sense
 * returned DUE or LIMIT and before the decision; also before the sense of
 * a tick that will be due (hold_left is 0).  0 otherwise. */
int nl_ctl_due(const nl_ctl *c);

/* At a due tick: the agent's next primitive (nl_act on the tick's key and
 * x), applied as nl_ctl_apply does.  Returns the primitive (>= 0), the
 * core's negative nl_status when nl_act refuses, or NL_CTL_EINVAL (no
 * agent, nothing due). */
int32_t nl_ctl_decide(nl_ctl *c);

/* At a due tick: primitive prim (chosen outside, e.g. by a Q-learner)
 * turns the targets into new ones (nl_quad_primset_apply: within the joint
 * limits), their counts are computed, and it holds for the set's ticks
 * (this one included); the episode's action count goes up.  A set whose
 * primitives move (the gait set) gets this tick's targets of the primitive
 * now (nl_quad_primset_at, tick 1) and each later tick's at that tick's
 * nl_ctl_sense / nl_ctl_sense_given, after its sensing.  0, or
 * NL_CTL_EINVAL (prim out of the set, nothing due). */
int nl_ctl_apply(nl_ctl *c, uint32_t prim);

/* Joint targets t[0..11] (rad) commanded directly: clamped to the joint
 * limits (NaN: the rest pose), their counts computed.  ticks >= 1: at a due
 * tick, as an action held for ticks ticks (the Gymnasium env's step; the
 * action count goes up, prim becomes -1).  ticks = 0: a pose outside any
 * action (the firmware's rest pose after a stop), at any time after
 * nl_ctl_init.  Either way a moving primitive stops moving the targets.
 * 0 or NL_CTL_EINVAL. */
int nl_ctl_set_targets(nl_ctl *c, const double t[NL_QUAD_JOINTS],
                       uint32_t ticks);

/* The pulse counts to write, by channel (NL_SERVO_OFF on the channels no
 * joint uses), into counts[16] (may be NULL); returns the channel mask
 * (bit n: channel n drives a joint), 0 for a NULL c. */
uint32_t nl_ctl_pulses(const nl_ctl *c, uint16_t counts[NL_SERVO_CHANNELS]);

/* End the episode (nl_end_episode(agent, key, x, failed) with this tick's
 * key and x, when there is an agent).  Nothing when none is open.  0, or
 * the core's negative status. */
int nl_ctl_end_episode(nl_ctl *c, int failed);

/* Begin the next episode at this running tick (after nl_ctl_end_episode,
 * on NL_CTL_LIMIT): the agent's nl_begin_episode, action count 0,
 * progress counted from here (the last range reading is the new start,
 * the yaw now the new start heading),
 * and the tick sensed again with that progress, so its decision sees the
 * new episode.  Returns what nl_ctl_sense would (DUE normally), or
 * NL_CTL_EINVAL (not running, or an episode still open). */
int nl_ctl_begin_episode(nl_ctl *c);

#ifdef __cplusplus
}
#endif

#endif /* NL_CTL_H */
