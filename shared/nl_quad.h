/*
 * nl_quad.h - the quadruped's sensing-to-needs code and primitive sets,
 * shared by the simulator's learners (through cffi) and the firmware.
 *
 * Portable C99, libc + libm only, no I/O, no allocation: every object is a
 * plain struct the caller owns.  Prefix nl_quad_ / NL_QUAD_.
 *
 * What lives here, so that one policy means the same thing in simulation
 * and on the robot (needs-learning-spec.md section 4):
 *   1. The robot description (shared/robot.ini) as a struct, with the key
 *      table both INI readers use: nl_quad_robot_set() is the body of an
 *      inih handler and of the Python loader, nl_quad_robot_check() says
 *      which key is missing or wrong.
 *   2. Leg kinematics (forward and inverse) from that description.
 *   3. Sensing: IMU attitude (roll, pitch), heading error (yaw since the
 *      episode start), body rates, the commanded joint
 *      targets and a forward-progress measurement -> the satisfaction
 *      variables x[0] (basic: tilt and a height estimate from the COMMANDED
 *      joints, never ground truth) and x[1] (growth: progress toward the
 *      goal), and a 64-bit state key from configurable bins.
 *   4. Primitive sets: (primitive id, current targets) -> new targets,
 *      clamped to the joint limits.  NL_QUAD_SET_PAPER is the paper's set
 *      (each of the 12 motors -d, 0 or +d: 3^12 primitives);
 *      NL_QUAD_SET_LEG is a leg-level set whose compositions are gaits;
 *      NL_QUAD_SET_GAIT a set of phase-locked trot half-cycles whose
 *      primitives only steer and pace a trot (targets moved every tick).
 *   5. The task and policy settings (sensing bins, primitive-set
 *      parameters) as an INI key table too (nl_quad_task_set), so the
 *      trainer can write them beside a policy and the firmware can rebuild
 *      the exact same sensing.
 *
 * Joint order (index 0..11) is the project's: fl_abd fl_hip fl_knee fr_abd
 * fr_hip fr_knee rl_abd rl_hip rl_knee rr_abd rr_hip rr_knee; legs fl, fr,
 * rl, rr are 0..3, joint j of leg l is 3 l + j.  Angles in radians, lengths
 * in metres, the body frame x forward, y left, z up (see robot.ini).
 */
#ifndef NL_QUAD_H
#define NL_QUAD_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define NL_QUAD_LEGS 4
#define NL_QUAD_JOINTS 12
/* Longest name or model string kept from robot.ini, including the NUL. */
#define NL_QUAD_NAME_LEN 32
/* Longest leg robot.ini may describe (m): upper_m + lower_m +
 * foot_radius_m + |hip_z_m| + |abd_offset_m|.  A hobby quadruped's leg
 * is about 0.15 m; 10 m leaves room for any robot this code drives and
 * keeps every sum of leg lengths (heights, reaches) far from overflow. */
#ifndef NL_QUAD_LEG_MAX_M
#define NL_QUAD_LEG_MAX_M 10.0
#endif

/* Status codes: 0 or negative. */
enum nl_quad_status {
    NL_QUAD_OK = 0,
    NL_QUAD_EINVAL = -1,    /* NULL pointer or argument out of range */
    NL_QUAD_ESECTION = -2,  /* unknown INI section */
    NL_QUAD_EKEY = -3,      /* unknown key in a known section */
    NL_QUAD_EVALUE = -4,    /* value is not a number / out of its range */
    NL_QUAD_EMISSING = -5,  /* a required key was never set */
    NL_QUAD_ELIMITS = -6,   /* joint lower_rad >= upper_rad */
    NL_QUAD_EREST = -7,     /* rest_rad outside [lower_rad, upper_rad] */
    NL_QUAD_ECHANNEL = -8,  /* servo channel used twice */
    NL_QUAD_EREACH = -9,    /* inverse kinematics: foot out of reach */
    NL_QUAD_ESTAND = -10,   /* the rest pose does not stand: standing
                               height (nl_quad_stand_height) not > 0 */
    NL_QUAD_ESIZE = -11     /* a leg longer than NL_QUAD_LEG_MAX_M */
};

/* Message for a status code: static string, never NULL, names the
 * problem and the fix. */
const char *nl_quad_strerror(int status);

/* Joint name of index 0..11 ("fl_abd" ...), NULL outside. */
const char *nl_quad_joint_name(uint32_t joint);

/* ---- 1. robot description ------------------------------------------------ */

/* Every field is one key of robot.ini: [section] key, as commented. */
typedef struct nl_quad_robot {
    char name[NL_QUAD_NAME_LEN];         /* [robot] name */
    double body_length_m;                /* [body] length_m */
    double body_width_m;                 /* [body] width_m */
    double body_height_m;                /* [body] height_m */
    double body_mass_kg;                 /* [body] mass_kg */
    double hip_x_m;                      /* [leg] hip_x_m */
    double hip_y_m;                      /* [leg] hip_y_m */
    double hip_z_m;                      /* [leg] hip_z_m */
    double abd_offset_m;                 /* [leg] abd_offset_m */
    double upper_m;                      /* [leg] upper_m */
    double lower_m;                      /* [leg] lower_m */
    double foot_radius_m;                /* [leg] foot_radius_m */
    double link_radius_m;                /* [leg] link_radius_m */
    double abd_mass_kg;                  /* [leg] abd_mass_kg */
    double upper_mass_kg;                /* [leg] upper_mass_kg */
    double lower_mass_kg;                /* [leg] lower_mass_kg */
    double foot_friction;                /* [leg] foot_friction */
    char servo_model[NL_QUAD_NAME_LEN];  /* [servo] model */
    double deadband_rad;                 /* [servo] deadband_rad */
    double control_hz;                   /* [servo] control_hz */
    double imu_x_m;                      /* [sensors] imu_x_m */
    double imu_y_m;                      /* [sensors] imu_y_m */
    double imu_z_m;                      /* [sensors] imu_z_m */
    double range_x_m;                    /* [sensors] range_x_m */
    double range_z_m;                    /* [sensors] range_z_m */
    double range_max_m;                  /* [sensors] range_max_m */
    double range_elevation_rad;          /* [sensors] range_elevation_rad */
    int32_t channel[NL_QUAD_JOINTS];     /* [joint.<name>] channel, 0..15 */
    double lower_rad[NL_QUAD_JOINTS];    /* [joint.<name>] lower_rad */
    double upper_rad[NL_QUAD_JOINTS];    /* [joint.<name>] upper_rad */
    double rest_rad[NL_QUAD_JOINTS];     /* [joint.<name>] rest_rad */
    double stall_torque_nm[NL_QUAD_JOINTS]; /* [joint.<name>] stall_torque_nm */
    double speed_rad_s[NL_QUAD_JOINTS];  /* [joint.<name>] speed_rad_s */
} nl_quad_robot;

/* Mark every field unset (numbers NaN, channels -1, strings empty), before
 * the nl_quad_robot_set calls.  NL_QUAD_OK or NL_QUAD_EINVAL (NULL). */
int nl_quad_robot_init(nl_quad_robot *r);

/* Set one robot.ini key from its text value (as an inih handler gets it:
 * section, key and value strings, value without comments).  Numbers are
 * parsed with strtod (channel: a decimal integer 0..15), surrounding
 * spaces allowed, anything else after the number is an error.
 * Returns NL_QUAD_OK, NL_QUAD_ESECTION (unknown section), NL_QUAD_EKEY
 * (unknown key in that section), NL_QUAD_EVALUE (not a number, not finite,
 * channel out of 0..15, string too long) or NL_QUAD_EINVAL (NULL).
 * inih: return nl_quad_robot_set(...) == NL_QUAD_OK from the handler. */
int nl_quad_robot_set(nl_quad_robot *r, const char *section, const char *key,
                      const char *value);

/* Check a filled description: every key set, lengths and masses > 0,
 * lower_rad < upper_rad, rest within the limits, channels distinct, and
 * the rest pose standing on its feet (nl_quad_stand_height > 0: else the
 * basic need's height term divides by zero or turns over).
 * Returns NL_QUAD_OK or the first problem (NL_QUAD_EMISSING,
 * NL_QUAD_EVALUE, NL_QUAD_ELIMITS, NL_QUAD_EREST, NL_QUAD_ECHANNEL,
 * NL_QUAD_ESTAND: reported as [leg] hip_z_m); then
 * *section and *key (each may be NULL) point to static strings naming the
 * offending [section] and key, e.g. "joint.fl_knee", "lower_rad". */
int nl_quad_robot_check(const nl_quad_robot *r, const char **section,
                        const char **key);

/* ---- 2. kinematics --------------------------------------------------------- */

/* Foot centre of leg `leg` (0..3) in the body frame (m) for its three joint
 * angles q[0..2] = abd, hip, knee (rad).  NL_QUAD_OK or NL_QUAD_EINVAL. */
int nl_quad_foot_position(const nl_quad_robot *r, uint32_t leg,
                          const double q[3], double p[3]);

/* Joint angles q[0..2] placing the foot centre of `leg` at p (body frame,
 * m), knee bent backward (knee <= 0).  Not clamped to the joint limits.
 * NL_QUAD_OK, NL_QUAD_EREACH (p farther than upper + lower or nearer than
 * the abduction offset allows) or NL_QUAD_EINVAL. */
int nl_quad_leg_ik(const nl_quad_robot *r, uint32_t leg, const double p[3],
                   double q[3]);

/* Body-centre height above flat ground (m) that the joint targets t[0..11]
 * would give with the body level: the mean depth of the three deepest foot
 * centres below the body centre plus the foot radius (a quadruped stands on
 * at least three feet).  The basic need's height estimate. */
double nl_quad_height_estimate(const nl_quad_robot *r, const double t[12]);

/* nl_quad_height_estimate of the rest pose: the standing height (m). */
double nl_quad_stand_height(const nl_quad_robot *r);

/* Clamp t[0..11] to [lower_rad, upper_rad] in place. */
void nl_quad_clamp(const nl_quad_robot *r, double t[12]);

/* ---- 3. sensing: x[] and the state key -------------------------------------- */

/* Task and discretisation settings (policy.ini [sense]).  A variable with
 * bins = 1 does not enter the key.  A bins count n over a range [-m, m]
 * splits it in n equal bins; values outside go to the end bins. */
typedef struct nl_quad_sense_cfg {
    double goal_m;            /* goal_m: forward distance of success (1.0) */
    double tilt_limit_rad;    /* tilt_limit_rad: tilt where x_basic reaches 0
                                 (0.5 rad = 29 deg: past it a 1 kg robot
                                 with a 0.15 m stance tips over) */
    double fall_ratio;        /* fall_ratio: a fall is the centre-of-mass
                                 height below fall_ratio * standing height
                                 (0.5); x_basic's height term is 0 there */
    uint32_t roll_bins;       /* roll_bins (3) over +-roll_max_rad (0.3) */
    double roll_max_rad;      /* roll_max_rad */
    uint32_t pitch_bins;      /* pitch_bins (3) over +-pitch_max_rad (0.3) */
    double pitch_max_rad;     /* pitch_max_rad */
    uint32_t rate_bins;       /* rate_bins: roll and pitch rate each (1) */
    double rate_max_rad_s;    /* rate_max_rad_s (2.0) */
    uint32_t height_bins;     /* height_bins: height estimate over
                                 [fall_ratio, 1] * standing height (1) */
    uint32_t foot_x_bins;     /* foot_x_bins: per leg, commanded foot x
                                 minus rest foot x over +-foot_x_max_m */
    double foot_x_max_m;      /* foot_x_max_m */
    uint32_t foot_lift;       /* foot_lift: 1 = per leg a lifted bit (commanded
                                 foot above rest by > lift_threshold_m) */
    double lift_threshold_m;  /* lift_threshold_m (0.01) */
    uint32_t progress_bins;   /* progress_bins: progress over [0, goal] (1) */
    uint32_t heading_bins;    /* heading_bins: the heading error (yaw since
                                 the episode start) over +-heading_max_rad
                                 (1: not in the key; 3: right / straight /
                                 left, straight = within heading_max / 3) */
    double heading_max_rad;   /* heading_max_rad (0.3: straight is +-0.1 rad,
                                 5.7 deg; walking the 1 m goal with a heading
                                 error growing to 0.1 rad ends about 0.05 m
                                 to the side) */
    double heading_limit_rad; /* heading_limit_rad: a basic-need condition,
                                 x_basic's heading term clip(1 - |heading| /
                                 heading_limit_rad, 0, 1); 0 = off (0) */
} nl_quad_sense_cfg;

/* What the robot senses in one control tick. */
typedef struct nl_quad_obs {
    double roll;              /* IMU attitude, rad (about x; + = left side up) */
    double pitch;             /* rad (about y; + = nose down) */
    double rate[3];           /* body angular rates x, y, z, rad/s */
    double accel[3];          /* body accelerations, m/s^2 (not used by the
                                 default sensing; kept for extensions) */
    double progress_m;        /* forward progress since the episode start, m:
                                 range sensor (start range - range now) or an
                                 odometry estimate */
    double targets[NL_QUAD_JOINTS];  /* commanded joint targets, rad */
    double heading;           /* heading error, rad, -pi..pi: the IMU's yaw
                                 since the episode start (+ = turned left,
                                 counter-clockwise seen from above) */
} nl_quad_obs;

/* Defaults for a primitive set (NL_QUAD_SET_*): the values in the comments
 * above; SET_LEG adds foot_x_bins 4 over +-0.03 m and foot_lift 1 (posture),
 * SET_PAPER height_bins 3 instead.  NL_QUAD_OK or NL_QUAD_EINVAL. */
int nl_quad_sense_default(nl_quad_sense_cfg *c, uint32_t set);

/* Satisfaction variables and state key for one observation.
 * x[0] basic = clip(1 - tilt / tilt_limit, 0, 1)
 *              * clip((h - fall_ratio h0) / ((1 - fall_ratio) h0), 0, 1)
 *              [* clip(1 - |heading| / heading_limit, 0, 1) if heading_limit > 0]
 *   with tilt = acos(cos roll cos pitch), h = nl_quad_height_estimate of the
 *   commanded targets, h0 = nl_quad_stand_height;
 * x[1] growth = clip(1.5 * progress_m / goal_m, 0, 1.5).
 * *key: the bins as a mixed-radix number (exact, no hash): roll, pitch,
 * roll rate, pitch rate, height, per leg foot x and lifted bit, progress,
 * heading, first variable least significant (heading_bins 1 gives the keys
 * of the sensing before the heading existed).  x or key may be NULL.
 * NL_QUAD_OK, NL_QUAD_EINVAL (NULL r/c/o, bad cfg, key would need more than
 * 64 bits). */
int nl_quad_sense(const nl_quad_robot *r, const nl_quad_sense_cfg *c,
                  const nl_quad_obs *o, double x[2], uint64_t *key);

/* 1 when c senses the heading (heading_bins > 1 or heading_limit_rad > 0),
 * else 0 (also for NULL): then the controller measures progress along the
 * start heading (nl_ctl.h nl_ctl_sense); without it progress is the range
 * difference as before the heading existed, so a policy trained without
 * the heading decides exactly as it was trained. */
int nl_quad_senses_heading(const nl_quad_sense_cfg *c);

/* Number of distinct keys cfg can produce (product of the radices), 0 if it
 * does not fit in 64 bits or cfg is bad. */
uint64_t nl_quad_key_count(const nl_quad_sense_cfg *c);

/* ---- 4. primitive sets ------------------------------------------------------ */

#define NL_QUAD_SET_PAPER 0u
#define NL_QUAD_SET_LEG 1u
#define NL_QUAD_SET_GAIT 2u

/* Leg-set primitive ids (NL_QUAD_SET_LEG, 8 primitives). */
enum nl_quad_leg_prim {
    NL_QUAD_LEG_HOLD = 0,      /* keep every target */
    NL_QUAD_LEG_STAND = 1,     /* back to the rest pose (all feet planted) */
    NL_QUAD_LEG_STEP_FL = 2,   /* step one leg: it lifts and swings to the */
    NL_QUAD_LEG_STEP_FR = 3,   /* front of its stride; the others are      */
    NL_QUAD_LEG_STEP_RL = 4,   /* planted and push back by push_m, moving  */
    NL_QUAD_LEG_STEP_RR = 5,   /* the body forward (a crawl is 4 of these) */
    NL_QUAD_LEG_STEP_FL_RR = 6,/* step a diagonal pair (a trot is these two) */
    NL_QUAD_LEG_STEP_FR_RL = 7,
    NL_QUAD_LEG_COUNT = 8
};

/* Gait-set primitive ids (NL_QUAD_SET_GAIT, 3 primitives): phase-locked
 * trot half-cycles.  Each one moves a diagonal pair through a swing and the
 * other pair through a stance, tick by tick over the set's ticks, as the
 * open-loop trot does (sim/quadruped/gaits.py); the primitive only chooses
 * the stride of each side, that is, the steering.  Which pair swings is not
 * chosen: it is the pair whose feet are further back where the primitive
 * starts (the fl + rr pair on a tie, as at rest), so the pairs alternate by
 * themselves and no composition can break the trot's rhythm.
 * Why these three: a needs learner runs its composed behaviours open loop
 * and keeps the one whose run made the most progress, however long (spec
 * 2 steps 5-9), so every primitive in a composition must keep walking.
 * Measured (needs learning, seed 1, trained on robot.ini's robot, greedy
 * on its nominal robot): with a half-stride trot and a stand added (5
 * primitives) the gaits walked 0.03-0.14 m/s over five settings, choosing
 * the full-stride trot in only 14-22 % of their decisions; with these
 * three 0.16-0.17 m/s; the trot primitive alone walks 0.23 m/s. */
enum nl_quad_gait_prim {
    NL_QUAD_GAIT_TROT = 0,     /* full stride (stride_m) both sides */
    NL_QUAD_GAIT_LEFT = 1,     /* left legs half stride, right full: turns
                                  left (+ yaw) */
    NL_QUAD_GAIT_RIGHT = 2,    /* right legs half stride, left full */
    NL_QUAD_GAIT_COUNT = 3
};

/* A primitive set and its parameters (policy.ini [primitives]). */
typedef struct nl_quad_primset {
    uint32_t set;             /* set: NL_QUAD_SET_PAPER (0), _LEG (1) or
                                 _GAIT (2) */
    uint32_t ticks;           /* ticks: control ticks (1 / control_hz) each
                                 primitive lasts (paper 1, leg 4, gait 8);
                                 paper and leg hold their targets, gait
                                 moves them every tick */
    double step_rad;          /* step_rad: paper set's d (0.1 rad) */
    double stride_m;          /* stride_m: leg and gait sets, foot travel
                                 front to back end of the stride (0.06 m) */
    double lift_m;            /* lift_m: leg and gait sets, swing foot
                                 height (0.025 m) */
    double push_m;            /* push_m: leg set, backward push of the planted
                                 feet per step (stride / 3 = 0.02 m: a crawl's
                                 three stance steps cover one stride) */
} nl_quad_primset;

/* Defaults of a set (values above).  NL_QUAD_OK or NL_QUAD_EINVAL. */
int nl_quad_primset_default(nl_quad_primset *p, uint32_t set);

/* Primitive count: 3^12 = 531441 (paper), NL_QUAD_LEG_COUNT (leg),
 * NL_QUAD_GAIT_COUNT (gait); 0 for a bad set. */
uint32_t nl_quad_primset_count(const nl_quad_primset *p);

/* 1 when the set's primitives move the targets during their ticks (gait),
 * 0 when they set them once and hold them (paper, leg) or p is bad. */
int nl_quad_primset_moves(const nl_quad_primset *p);

/* Apply primitive `prim` to the current targets cur[0..11] -> out[0..11]
 * (cur and out may alias), clamped to the joint limits: the targets at the
 * primitive's end (nl_quad_primset_at at tick p->ticks).
 * Paper set: digit j of prim in base 3 (joint j, least significant first)
 * is 0: -step_rad, 1: hold, 2: +step_rad.
 * Leg set: feet planned in each leg's body-frame x/z around its rest foot
 * position (abduction kept at rest): "front" = rest x + stride/2, the back
 * end = rest x - stride/2; a lifted foot is rest z + lift_m; see
 * enum nl_quad_leg_prim.
 * NL_QUAD_OK, NL_QUAD_EINVAL (bad set, prim >= count, NULL). */
int nl_quad_primset_apply(const nl_quad_robot *r, const nl_quad_primset *p,
                          uint32_t prim, const double cur[12], double out[12]);

/* The targets at tick `tick` (1 .. p->ticks) of primitive `prim` started
 * from the targets start[0..11] -> out[0..11] (they may alias), clamped to
 * the joint limits.  Paper and leg sets: the same at every tick
 * (nl_quad_primset_apply).  Gait set, with s = tick / ticks and each leg's
 * rest foot (x0, y0, z0), the side's stride d (stride_m, or stride_m / 2
 * on the side a turn slows) and the foot's x at start xs: a swing foot at
 * x = xs + s (x0 + d/2 - xs), z = z0 + lift_m sin(pi s); a stance foot at
 * x = xs + s (x0 - d/2 - xs), z = z0; y = y0; a foot the leg cannot reach
 * keeps its start targets.
 * NL_QUAD_OK, NL_QUAD_EINVAL (bad set, prim >= count, tick 0 or > ticks,
 * NULL). */
int nl_quad_primset_at(const nl_quad_robot *r, const nl_quad_primset *p,
                       uint32_t prim, const double start[12], uint32_t tick,
                       double out[12]);

/* ---- 5. task settings as INI keys (policy.ini) ----------------------------- */

/* Set one key of section "sense" (nl_quad_sense_cfg field names) or
 * "primitives" (nl_quad_primset field names) from its text value.  Either
 * struct pointer may be NULL when its section is not expected.  Returns
 * NL_QUAD_OK, NL_QUAD_ESECTION, NL_QUAD_EKEY, NL_QUAD_EVALUE or
 * NL_QUAD_EINVAL.  Load the defaults of the set first, then the file. */
int nl_quad_task_set(nl_quad_sense_cfg *c, nl_quad_primset *p,
                     const char *section, const char *key, const char *value);

/* Check task settings (from a file or from code) against the rules of
 * their keys: primitives set 0, 1 or 2, ticks 1..2^20, step_rad and stride_m
 * > 0, lift_m and push_m >= 0; sense goal_m, tilt_limit_rad and the
 * *_max ranges > 0, 0 <= fall_ratio < 1, every *_bins 1..2^20, foot_lift
 * 0 or 1, lift_threshold_m >= 0, and the bins' product (the state keys,
 * nl_quad_key_count) within 64 bits.  NL_QUAD_OK, or NL_QUAD_EVALUE with
 * *section ("primitives" / "sense"), *key (NULL when the bins' product is
 * too large) and *rule (what the key takes, for the fix) naming the first
 * problem, static strings; each pointer may be NULL.  NL_QUAD_EINVAL for
 * NULL c or p.  The primitive set and the sensing accept exactly the
 * settings this passes (nl_quad_primset_count > 0, nl_quad_key_count >
 * 0). */
int nl_quad_task_check(const nl_quad_sense_cfg *c, const nl_quad_primset *p,
                       const char **section, const char **key,
                       const char **rule);

/* ---- Q-learning reward (spec section 3, quadruped) -------------------------- */

/* -0.1 per action + 100 * progress_delta_m - 200 if the action ended in a
 * fall. */
double nl_quad_ql_reward(double progress_delta_m, int fell);

#ifdef __cplusplus
}
#endif

#endif /* NL_QUAD_H */
