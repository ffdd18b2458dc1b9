/* cffi cdef of shared/nl_quad.h (quadruped sensing, kinematics, primitive
 * sets, robot.ini / policy.ini key tables), read by trainer/_build.py after
 * 00_core.h.  Mirrors the header declaration for declaration; cffi checks
 * struct layouts and constants against the real header when it compiles
 * trainer._nl.  Arrays sized NL_QUAD_JOINTS / NL_QUAD_NAME_LEN are spelled
 * [12] / [32] (cffi cannot size a field by a "..." constant);
 * sim/quadruped/robot.py asserts the constants. */

#define NL_QUAD_LEGS ...
#define NL_QUAD_JOINTS ...
#define NL_QUAD_NAME_LEN ...

enum nl_quad_status {
    NL_QUAD_OK = 0,
    NL_QUAD_EINVAL = -1,
    NL_QUAD_ESECTION = -2,
    NL_QUAD_EKEY = -3,
    NL_QUAD_EVALUE = -4,
    NL_QUAD_EMISSING = -5,
    NL_QUAD_ELIMITS = -6,
    NL_QUAD_EREST = -7,
    NL_QUAD_ECHANNEL = -8,
    NL_QUAD_EREACH = -9
};

const char *nl_quad_strerror(int status);
const char *nl_quad_joint_name(uint32_t joint);

typedef struct nl_quad_robot {
    char name[32];
    double body_length_m;
    double body_width_m;
    double body_height_m;
    double body_mass_kg;
    double hip_x_m;
    double hip_y_m;
    double hip_z_m;
    double abd_offset_m;
    double upper_m;
    double lower_m;
    double foot_radius_m;
    double link_radius_m;
    double abd_mass_kg;
    double upper_mass_kg;
    double lower_mass_kg;
    double foot_friction;
    char servo_model[32];
    double deadband_rad;
    double control_hz;
    double imu_x_m;
    double imu_y_m;
    double imu_z_m;
    double range_x_m;
    double range_z_m;
    double range_max_m;
    double range_elevation_rad;
    int32_t channel[12];
    double lower_rad[12];
    double upper_rad[12];
    double rest_rad[12];
    double stall_torque_nm[12];
    double speed_rad_s[12];
} nl_quad_robot;

int nl_quad_robot_init(nl_quad_robot *r);
int nl_quad_robot_set(nl_quad_robot *r, const char *section, const char *key,
                      const char *value);
int nl_quad_robot_check(const nl_quad_robot *r, const char **section,
                        const char **key);

int nl_quad_foot_position(const nl_quad_robot *r, uint32_t leg,
                          const double q[3], double p[3]);
int nl_quad_leg_ik(const nl_quad_robot *r, uint32_t leg, const double p[3],
                   double q[3]);
double nl_quad_height_estimate(const nl_quad_robot *r, const double t[12]);
double nl_quad_stand_height(const nl_quad_robot *r);
void nl_quad_clamp(const nl_quad_robot *r, double t[12]);

typedef struct nl_quad_sense_cfg {
    double goal_m;
    double tilt_limit_rad;
    double fall_ratio;
    uint32_t roll_bins;
    double roll_max_rad;
    uint32_t pitch_bins;
    double pitch_max_rad;
    uint32_t rate_bins;
    double rate_max_rad_s;
    uint32_t height_bins;
    uint32_t foot_x_bins;
    double foot_x_max_m;
    uint32_t foot_lift;
    double lift_threshold_m;
    uint32_t progress_bins;
} nl_quad_sense_cfg;

typedef struct nl_quad_obs {
    double roll;
    double pitch;
    double rate[3];
    double accel[3];
    double progress_m;
    double targets[12];
} nl_quad_obs;

int nl_quad_sense_default(nl_quad_sense_cfg *c, uint32_t set);
int nl_quad_sense(const nl_quad_robot *r, const nl_quad_sense_cfg *c,
                  const nl_quad_obs *o, double x[2], uint64_t *key);
uint64_t nl_quad_key_count(const nl_quad_sense_cfg *c);

#define NL_QUAD_SET_PAPER ...
#define NL_QUAD_SET_LEG ...

enum nl_quad_leg_prim {
    NL_QUAD_LEG_HOLD = 0,
    NL_QUAD_LEG_STAND = 1,
    NL_QUAD_LEG_STEP_FL = 2,
    NL_QUAD_LEG_STEP_FR = 3,
    NL_QUAD_LEG_STEP_RL = 4,
    NL_QUAD_LEG_STEP_RR = 5,
    NL_QUAD_LEG_STEP_FL_RR = 6,
    NL_QUAD_LEG_STEP_FR_RL = 7,
    NL_QUAD_LEG_COUNT = 8
};

typedef struct nl_quad_primset {
    uint32_t set;
    uint32_t ticks;
    double step_rad;
    double stride_m;
    double lift_m;
    double push_m;
} nl_quad_primset;

int nl_quad_primset_default(nl_quad_primset *p, uint32_t set);
uint32_t nl_quad_primset_count(const nl_quad_primset *p);
int nl_quad_primset_apply(const nl_quad_robot *r, const nl_quad_primset *p,
                          uint32_t prim, const double cur[12], double out[12]);

int nl_quad_task_set(nl_quad_sense_cfg *c, nl_quad_primset *p,
                     const char *section, const char *key, const char *value);

double nl_quad_ql_reward(double progress_delta_m, int fell);
