/*
 * fw_config.h - the firmware's configuration files, all INI read by
 * fw_ini.h (inih, and configparser's rule: a section or key given twice is
 * refused, naming both lines):
 *   runtime config   (firmware/config/needsbot.ini)   fw_config_load
 *   servo calibration (written by tools/, [servo.<joint>]) fw_servo_load
 *   IMU settings     (written by needsbot imu, [imu] + [calibration]) fw_imu_load
 * The robot description (shared/robot.ini) is read with nl_quad's key
 * table (fw_robot_load in fw_robot.c).
 *
 * A bad value is refused: the loaders return -EINVAL and write into err a
 * line naming the file, line, section, key, the problem and the fix.
 */
#ifndef FW_CONFIG_H
#define FW_CONFIG_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "nl_imu.h"
#include "nl_servo.h"

#define FW_JOINTS 12
#define FW_PATH_MAX 512
#define FW_ERR_MAX 512

/* Joint names in the project's fixed order (index 0..11). */
extern const char *const fw_joint_names[FW_JOINTS];

enum fw_after_stop { FW_AFTER_EXIT = 0, FW_AFTER_WAIT_LEVEL = 1 };
enum fw_growth_source { FW_GROWTH_ESTIMATE = 0, FW_GROWTH_RANGE = 1 };

typedef struct fw_config {
    /* [bus] */
    char i2c[FW_PATH_MAX];        /* /dev/i2c-N | emu | stdio | unix:PATH */
    uint16_t pca9685_address;
    double pca9685_osc_hz;
    int range_sensor;             /* 0 none, 1 vl53l0x */
    uint16_t range_address;
    /* [loop] */
    double rate_hz;
    unsigned overrun_limit;       /* consecutive overruns -> safe stop */
    unsigned i2c_retries;         /* extra tries of a failed transaction */
    double log_interval_s;        /* timing statistics line period */
    uint64_t max_ticks;           /* 0 = run until stopped */
    unsigned max_episodes;        /* end the run after this many episodes
                                     ended; 0 = no limit */
    double bias_s;                /* start-up gyro bias window */
    double attitude_kp;           /* Mahony gain */
    /* [safety] */
    double tilt_limit_rad;
    int after_stop;               /* enum fw_after_stop */
    double level_rad;             /* wait_level: |roll|,|pitch| below */
    double still_rad_s;           /* wait_level: |rates| below */
    double still_s;               /* ... for this long */
    double rest_hold_s;           /* hold the rest pose before PWM off */
    /* [paths] (relative paths resolved against the config's folder) */
    char robot[FW_PATH_MAX];
    char calibration[FW_PATH_MAX];
    char imu[FW_PATH_MAX];
    char policy[FW_PATH_MAX];
    char checkpoint[FW_PATH_MAX];
    char task[FW_PATH_MAX];       /* the policy's [sense]/[primitives] INI;
                                     "" = the policy path with .ini */
    char log_csv[FW_PATH_MAX];    /* "" = no CSV log */
    /* [learn] */
    int learn;                    /* also set by --learn */
    double exploration_cap;       /* 0..1 */
    double exploration_floor;     /* 0..exploration_cap; 0 = the policy's
                                     schedule alone */
    double checkpoint_interval_s;
    unsigned episode_actions;     /* actions before an episode ends */
    double success_distance_m;    /* an episode succeeds after this far */
    int growth_source;            /* enum fw_growth_source */
    double growth_estimate_mps;   /* forward speed assumed while walking */
    uint64_t seed;
} fw_config;

/* Defaults (as in firmware/config/needsbot.ini). */
void fw_config_default(fw_config *c);
/* Load path over the defaults.  0, -ENOENT/-EACCES (file), or -EINVAL with
 * the reason in err. */
int fw_config_load(fw_config *c, const char *path, char *err, size_t errlen);
/* The same from stream f (the caller's: a file or fmemopen'ed memory),
 * named name in messages and the base of relative paths.  0, -EINVAL +
 * err (-EIO, -ENOMEM: fw_ini_parse_file). */
int fw_config_read(fw_config *c, FILE *f, const char *name, char *err,
                   size_t errlen);
/* Check cross-field consistency (after overrides).  0 or -EINVAL + err. */
int fw_config_check(const fw_config *c, char *err, size_t errlen);

/* ---- servo calibration -------------------------------------------------- */

/* Load and check a servo calibration with shared/nl_servo.h's key table
 * and check (the rules the simulator's loader uses too): all 12 joints,
 * every key, channels 0..15 and distinct, direction +-1, us_per_rad
 * 1..5000, 400 <= min_us <= center_us <= max_us <= 2600, min_us < max_us,
 * calibrated 0 or 1.  0, -ENOENT, or -EINVAL + err naming the section and
 * key.  A joint with calibrated = 0 loads: see fw_servo_uncalibrated. */
int fw_servo_load(nl_servo_cal *cal, const char *path, char *err,
                  size_t errlen);
/* The same from stream f, named name (as fw_config_read). */
int fw_servo_read(nl_servo_cal *cal, FILE *f, const char *name, char *err,
                  size_t errlen);

/* The number of joints of a loaded calibration that nobody calibrated
 * (calibrated = 0, nominal values: nl_servo_cal_uncalibrated); for more
 * than 0, msg names the file, the first joint's section and key, the
 * others, and the fix.  fw_open refuses such a calibration on a real I2C
 * bus and warns with msg on the simulated ones. */
int fw_servo_uncalibrated(const nl_servo_cal *cal, const char *path,
                          char *msg, size_t msglen);

/* ---- IMU settings --------------------------------------------------------- */

/* Load the IMU settings INI into *m (over nl_imu_cfg_default) with
 * shared/nl_imu.c's key table (the bring-up tools' loader uses the same).
 * 0, -ENOENT, or -EINVAL + err. */
int fw_imu_load(nl_imu_cfg *m, const char *path, char *err, size_t errlen);
/* The same from stream f, named name (as fw_config_read). */
int fw_imu_read(nl_imu_cfg *m, FILE *f, const char *name, char *err,
                size_t errlen);

/* ---- helpers shared with fw_robot.c -------------------------------------- */

/* Parse a whole string as a double / unsigned long (base 0: 0x.. ok).
 * 0 or -EINVAL. */
int fw_parse_double(const char *s, double *out);
int fw_parse_ulong(const char *s, unsigned long *out);
/* Resolve path relative to the folder of base (unchanged when absolute or
 * base has no folder) into out. */
void fw_resolve_path(char *out, size_t cap, const char *base, const char *path);

#endif /* FW_CONFIG_H */
