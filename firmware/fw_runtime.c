/*
 * fw_runtime.c - the runtime's parts put together (fw_open) and taken
 * apart (fw_close).
 */
#include "fw_runtime.h"

#include <errno.h>
#include <string.h>

#include "fw_log.h"
#include "fw_loop.h"
#include "fw_robot.h"
#include "i2c.h"

/* The files cfg->ini names: robot, servo calibration, IMU settings, the
 * policy's task settings (default: beside the policy, its name with
 * .ini).  A calibration with joints nobody calibrated only on a bus whose
 * servos are simulated (emu: the caller's emulated bus).  0, -ENOENT (no
 * robot description) or -EINVAL + err. */
static int load_files(fw_settings *cfg, const i2c_emu *emu, char *err,
                      size_t errlen)
{
    fw_config *ini = &cfg->ini;
    char why[FW_ERR_MAX * 2];
    int rc, j;
    if (!ini->task[0]) {
        /* The trainer writes the task settings beside the policy. */
        char *dot;
        snprintf(ini->task, sizeof ini->task, "%s", ini->policy);
        dot = strrchr(ini->task, '.');
        if (dot && !strchr(dot, '/'))
            *dot = 0;
        strncat(ini->task, ".ini", sizeof ini->task - strlen(ini->task) - 1);
    }
    if ((rc = fw_robot_load(&cfg->robot, ini->robot, err, errlen)) < 0)
        return rc == -ENOENT ? rc : -EINVAL;
    if (fw_servo_load(&cfg->cal, ini->calibration, err, errlen) < 0)
        return -EINVAL;
    if (fw_servo_uncalibrated(&cfg->cal, ini->calibration, why,
                              sizeof why) > 0) {
        /* Nominal values can drive a leg into the body or an end stop; the
         * simulated servos (SITL, emu) are the nominal ones. */
        if (!fw_bus_is_simulated(ini, emu)) {
            snprintf(err, errlen, "%s", why);
            return -EINVAL;
        }
        fw_log(FW_LOG_WARN, "%s; running anyway: the servos of bus %s are "
               "simulated (a real I2C bus refuses this calibration)", why,
               emu ? "emu" : ini->i2c);
    }
    if (fw_imu_load(&cfg->imu, ini->imu, err, errlen) < 0 ||
        fw_task_load(&cfg->sense, &cfg->prims, ini->task, err, errlen) < 0)
        return -EINVAL;
    for (j = 0; j < NL_QUAD_JOINTS; j++)
        if (cfg->cal.joint[j].channel != cfg->robot.channel[j])
            fw_log(FW_LOG_WARN, "joint %s: calibration channel %d differs "
                   "from robot.ini channel %d; using the calibration's",
                   fw_joint_names[j], (int)cfg->cal.joint[j].channel,
                   (int)cfg->robot.channel[j]);
    return 0;
}

/* The controller with the runtime's settings, the IMU's sensitivities
 * and calibration, the loaded robot, calibration, task and agent. */
static int init_controller(nl_ctl *ctl, const fw_settings *cfg,
                           const fw_devices *dev, nl_agent *agent)
{
    const mpu *imu = &dev->imu;
    const fw_config *ini = &cfg->ini;
    nl_ctl_cfg c;
    nl_ctl_cfg_default(&c);
    c.rate_hz = ini->rate_hz;
    c.rest_hold_s = ini->rest_hold_s;
    c.bias_s = ini->bias_s;
    c.attitude_kp = ini->attitude_kp;
    c.accel_lsb_per_g = imu->accel_lsb_per_g;
    c.gyro_lsb_per_dps = imu->gyro_lsb_per_dps;
    memcpy(c.gyro_bias, cfg->imu.gyro_bias, sizeof c.gyro_bias);
    memcpy(c.accel_offset, cfg->imu.accel_offset, sizeof c.accel_offset);
    memcpy(c.accel_scale, cfg->imu.accel_scale, sizeof c.accel_scale);
    c.osc_hz = ini->pca9685_osc_hz;
    c.episode_actions = ini->episode_actions;
    c.success_distance_m = ini->success_distance_m;
    c.progress = ini->growth_source == FW_GROWTH_RANGE ?
                 NL_CTL_PROGRESS_RANGE : NL_CTL_PROGRESS_ESTIMATE;
    c.estimate_mps = ini->growth_estimate_mps;
    if (dev->have_mag) {
        c.mag_gain = cfg->imu.mag_gain;
        memcpy(c.mag_scale, dev->mag.scale, sizeof c.mag_scale);
        memcpy(c.mag_offset, cfg->imu.mag_offset, sizeof c.mag_offset);
    }
    return nl_ctl_init(ctl, &c, &cfg->robot, &cfg->cal, &cfg->sense,
                       &cfg->prims, agent);
}

int fw_open(fw_runtime *rt, const fw_config *cfg, int clock_mode,
            i2c_emu *emu, char *err, size_t errlen)
{
    fw_settings *s = &rt->cfg;
    fw_state *st = &rt->state;
    int rc;
    memset(rt, 0, sizeof *rt);
    s->ini = *cfg;
    s->clock_mode = clock_mode;
    if ((rc = fw_config_check(&s->ini, err, errlen)) < 0 ||
        (rc = load_files(s, emu, err, errlen)) < 0)
        return rc;
    if (fw_agent_load(&rt->agent, &s->ini, &s->prims, err, errlen) < 0)
        return -EINVAL;
    s->period_ns = (uint64_t)(1e9 / s->ini.rate_hz + 0.5);
    if ((rc = fw_devices_open(&rt->dev, &s->ini, &s->imu,
                              s->robot.control_hz, emu, err, errlen)) < 0)
        return rc;
    if (i2c_is_pipe(&rt->dev.bus.bus)) {
        s->clock_mode = FW_CLOCK_SITL;
    } else if (s->clock_mode == FW_CLOCK_SITL) {
        snprintf(err, errlen, "the SITL clock needs a bridge bus; fix: "
                 "[bus] i2c = stdio or unix:PATH");
        return -EINVAL;
    }
    if ((rc = fw_csvlog_open(&rt->csv, s->ini.log_csv, err, errlen)) < 0)
        return rc;
    rc = init_controller(&st->ctl, s, &rt->dev, rt->agent.agent);
    if (rc < 0) {
        snprintf(err, errlen, "%s: %s", s->ini.calibration,
                 nl_ctl_strerror(rc));
        return -EINVAL;
    }
    /* Learning continues with a capped exploration, at least the floor (a
     * policy past its training schedule's end explores with r = 0, so it
     * would compose nothing new on the robot); otherwise greedy. */
    nl_set_exploration_cap(rt->agent.agent, s->ini.learn ?
                           s->ini.exploration_cap : 0.0);
    nl_set_exploration_floor(rt->agent.agent, s->ini.learn ?
                             s->ini.exploration_floor : 0.0);
    fw_imu_watch_init(&st->imu_watch, fw_imu_stale_limit(
        rt->dev.imu.accel_lsb_per_g, s->imu.dlpf_hz, s->imu.sample_rate_hz,
        s->ini.rate_hz));
    fw_timing_reset(&rt->stats.timing, s->period_ns);
    fw_timing_reset(&rt->stats.window, s->period_ns);
    st->phase = FW_PHASE_BIAS;
    return 0;
}

void fw_close(fw_runtime *rt)
{
    fw_csvlog_close(&rt->csv);
    fw_replay_close(&rt->replay);
    fw_devices_close(&rt->dev);
    fw_agent_free(&rt->agent);
}
