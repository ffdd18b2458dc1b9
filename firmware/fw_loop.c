/*
 * fw_loop.c - the control loop: phases, timing, safe stops (fw_loop.h).
 */
#include "fw_loop.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "fw_log.h"
#include "i2c.h"

#define NS 1000000000ull

/* ---- clocks -------------------------------------------------------------- */

static uint64_t mono_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * NS + (uint64_t)ts.tv_nsec;
}

static uint64_t cpu_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (uint64_t)ts.tv_sec * NS + (uint64_t)ts.tv_nsec;
}

static uint64_t now_ns(const fw_runtime *rt)
{
    return rt->cfg.clock_mode == FW_CLOCK_REAL ? mono_ns() : rt->state.virt_ns;
}

/* Resident set size in KiB (/proc/self/statm), 0 if unknown. */
static long rss_kib(void)
{
    long pages = 0, rss = 0;
    FILE *f = fopen("/proc/self/statm", "r");
    if (!f)
        return 0;
    if (fscanf(f, "%ld %ld", &pages, &rss) != 2)
        rss = 0;
    fclose(f);
    return rss * (sysconf(_SC_PAGESIZE) / 1024);
}

/* Sleep to the absolute deadline (REAL), or let the simulation advance to
 * it (SITL), or just move the virtual clock.  0 or the bridge's negative
 * errno. */
static int wait_until(fw_runtime *rt, uint64_t deadline)
{
    fw_state *st = &rt->state;
    if (rt->dev.bus.emu) {
        /* The emulated chips sample on the loop's clock. */
        uint64_t now = now_ns(rt);
        i2c_emu_advance_us(rt->dev.bus.emu,
                           deadline > now ? (deadline - now) / 1000 : 0);
    }
    if (rt->cfg.clock_mode == FW_CLOCK_REAL) {
        struct timespec ts;
        ts.tv_sec = (time_t)(deadline / NS);
        ts.tv_nsec = (long)(deadline % NS);
        /* Absolute deadline: no drift, no busy wait.  A signal wakes it
         * early (EINTR); the tick then sees the stop request. */
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) ==
               EINTR)
            if (st->stop_request && *st->stop_request)
                break;
        return 0;
    }
    if (rt->cfg.clock_mode == FW_CLOCK_SITL) {
        uint64_t dt = deadline > st->virt_ns ? deadline - st->virt_ns : 0;
        int rc = i2c_pipe_tick(&rt->dev.bus.bus, dt);
        if (rc < 0)
            return rc;
    }
    st->virt_ns = deadline;
    return 0;
}

/* ---- episodes, checkpoints, stops ---------------------------------------- */

static int checkpoint_due(const fw_runtime *rt)
{
    const fw_config *ini = &rt->cfg.ini;
    return ini->learn && now_ns(rt) - rt->state.last_checkpoint_ns >=
           (uint64_t)(ini->checkpoint_interval_s * 1e9);
}

static void checkpoint(fw_runtime *rt)
{
    if (fw_agent_save(&rt->agent, rt->cfg.ini.checkpoint) == 0)
        rt->state.last_checkpoint_ns = now_ns(rt);
}

/* Whether [loop] max_episodes episodes have ended in this run (a person
 * carries the robot back to its start between runs). */
static int episodes_done(const fw_runtime *rt)
{
    unsigned limit = rt->cfg.ini.max_episodes;
    return limit && rt->state.ctl.episodes >= limit;
}

static void end_episode(fw_runtime *rt, int failed)
{
    nl_ctl *c = &rt->state.ctl;
    int rc;
    if (!c->in_episode)
        return;
    rc = nl_ctl_end_episode(c, failed);
    if (rc < 0) {
        fw_log(FW_LOG_ERR, "episode end refused: %s", nl_strerror(rc));
        return;
    }
    fw_log(FW_LOG_INFO, "episode end: %s after %u actions, progress %.3f m",
           failed ? "failed" : "ok", c->actions, c->progress_m);
}

/* Enter HOLD because of `stop`: rest pose now, PWM off after rest_hold_s.
 * Returns 0 (the tick's result: the loop goes on into HOLD). */
static int safe_stop(fw_runtime *rt, int stop, const char *detail)
{
    fw_state *st = &rt->state;
    char why[sizeof st->stop_text];
    int broken = i2c_pipe_error(&rt->dev.bus.bus);
    /* A device "failed" because the SITL bridge's stream broke: the bridge
     * is the reason (and there is nothing left to command). */
    if ((stop == FW_STOP_IMU || stop == FW_STOP_PWM) && broken < 0) {
        fw_bus_bridge_problem(&rt->dev.bus, broken, why, sizeof why);
        stop = FW_STOP_BRIDGE;
        detail = why;
    }
    st->stop = stop;
    snprintf(st->stop_text, sizeof st->stop_text, "%s", detail);
    fw_log(FW_LOG_ERR, "safe stop: %s: %s", fw_stop_name(stop), detail);
    end_episode(rt, stop == FW_STOP_TILT);
    if (rt->cfg.ini.learn)
        checkpoint(rt);
    st->phase = FW_PHASE_HOLD;
    st->phase_ticks = 0;
    return 0;
}

/* ---- one tick: sense, safety, decide, actuate ---------------------------- */

static int signalled(const fw_runtime *rt)
{
    return rt->state.stop_request && *rt->state.stop_request;
}

/* "WHAT failed N times: REASON" for an I2C call that failed rc after the
 * retries. */
static void failed_text(const fw_runtime *rt, const char *what, int rc,
                        char *why, size_t n)
{
    snprintf(why, n, "%s failed %u times: %s", what,
             rt->cfg.ini.i2c_retries + 1, strerror(-rc));
}

/* This tick's IMU counts into state.raw.imu, their raw data checked.
 * FW_STOP_NONE, or the stop (FW_STOP_IMU, the IMU watch's) with why. */
static int read_imu(fw_runtime *rt, char *why, size_t n)
{
    int rc = fw_devices_read_imu(&rt->dev, rt->state.raw.imu);
    if (rc < 0) {
        failed_text(rt, "IMU read", rc, why, n);
        return FW_STOP_IMU;
    }
    return fw_imu_watch_read(&rt->state.imu_watch, rt->state.raw.imu, why, n);
}

/* The controller's pulse counts to the PCA9685.  0 or negative errno. */
static int write_pulses(fw_runtime *rt)
{
    uint16_t counts[PCA9685_CHANNELS];
    uint16_t mask = (uint16_t)nl_ctl_pulses(&rt->state.ctl, counts);
    return fw_devices_write_pulses(&rt->dev, mask, counts);
}

static int tick_bias(fw_runtime *rt)
{
    fw_state *st = &rt->state;
    const nl_ctl *c = &st->ctl;
    char why[sizeof st->stop_text];
    int rc, stop;
    if (signalled(rt))
        return safe_stop(rt, FW_STOP_SIGNAL,
                         "SIGINT/SIGTERM received during start-up");
    if (st->phase_ticks == 0) {
        nl_ctl_start(&st->ctl);
        if ((rc = write_pulses(rt)) < 0) {
            failed_text(rt, "PWM write", rc, why, sizeof why);
            return safe_stop(rt, FW_STOP_PWM, why);
        }
    }
    if ((stop = read_imu(rt, why, sizeof why)) != FW_STOP_NONE)
        return safe_stop(rt, stop, why);
    st->raw.range = NL_CTL_RANGE_NONE;
    rc = nl_ctl_sense(&st->ctl, &st->raw);
    st->phase_ticks++;
    if (rc == NL_CTL_STARTUP)
        return 0;
    if ((stop = fw_imu_startup_check(c, why, sizeof why)) != FW_STOP_NONE)
        return safe_stop(rt, stop, why);
    if (c->bias_status == NL_IMU_OK)
        fw_log(FW_LOG_INFO, "gyro bias measured: %.5f %.5f %.5f rad/s",
               c->startup_bias[0], c->startup_bias[1], c->startup_bias[2]);
    else if (c->bias_status == NL_IMU_EMOVING)
        fw_log(FW_LOG_WARN, "robot not still during the gyro bias "
               "measurement; using the calibration file's bias only");
    st->phase = FW_PHASE_RUN;
    st->phase_ticks = 0;
    return 0;
}

/* Step 3 of a RUN tick, after the sensing said `sensed`: a new episode at
 * its bounds, the decision when one is due.  FW_STOP_NONE, FW_STOP_EPISODES
 * (the episode that ended was the run's last) or FW_STOP_CORE with why. */
static int decide(fw_runtime *rt, int sensed, char *why, size_t n)
{
    fw_state *st = &rt->state;
    nl_ctl *c = &st->ctl;
    int32_t prim;
    /* Episode bounds: the controller reports them where a new primitive
     * would start (as the trainer's episode loop checks its own). */
    if (sensed == NL_CTL_LIMIT) {
        end_episode(rt, 0);
        if (episodes_done(rt)) {
            snprintf(why, n, "%u episodes ended ([loop] max_episodes)",
                     (unsigned)c->episodes);
            return FW_STOP_EPISODES;
        }
        sensed = nl_ctl_begin_episode(c);
        if (checkpoint_due(rt))
            checkpoint(rt);
    }
    st->decided = 0;
    if (sensed == NL_CTL_DUE || sensed == NL_CTL_LIMIT) {
        prim = nl_ctl_decide(c);
        if (prim < 0) {
            fw_log(FW_LOG_ERR, "nl_ctl_decide: %s", prim == NL_CTL_EINVAL ?
                   nl_ctl_strerror(prim) : nl_strerror(prim));
            snprintf(why, n, "the core refused the decision");
            return FW_STOP_CORE;
        }
        rt->stats.decisions++;
        st->decided = 1;
    } else if (sensed < 0) {
        fw_log(FW_LOG_ERR, "nl_ctl_sense: %s", nl_ctl_strerror(sensed));
        snprintf(why, n, "the controller refused the tick");
        return FW_STOP_CORE;
    }
    return FW_STOP_NONE;
}

static int tick_run(fw_runtime *rt)
{
    fw_state *st = &rt->state;
    nl_ctl *c = &st->ctl;
    char why[sizeof st->stop_text];
    int rc, stop, sensed;
    if (signalled(rt))
        return safe_stop(rt, FW_STOP_SIGNAL, "SIGINT/SIGTERM received");

    /* 1. sense */
    if (rt->replay.f) {
        /* One observation per decision (the trainer's env step): held
         * while the primitive runs. */
        const double *o = rt->replay.obs;
        if (nl_ctl_due(c) && fw_replay_next(&rt->replay) < 0)
            return safe_stop(rt, FW_STOP_MAX_TICKS, "end of the replay file");
        sensed = nl_ctl_sense_given(c, o[0], o[1], o + 2, o[6], o[5]);
    } else {
        if ((stop = read_imu(rt, why, sizeof why)) != FW_STOP_NONE)
            return safe_stop(rt, stop, why);
        fw_devices_poll_range(&rt->dev, &st->raw);
        fw_devices_poll_mag(&rt->dev, &st->raw);
        sensed = nl_ctl_sense(c, &st->raw);
    }
    /* 2. safety */
    if ((stop = fw_safety_tilt(rt->cfg.ini.tilt_limit_rad, c->att.roll,
                               c->att.pitch, why, sizeof why)) != FW_STOP_NONE)
        return safe_stop(rt, stop, why);
    /* 3. decide */
    if ((stop = decide(rt, sensed, why, sizeof why)) != FW_STOP_NONE)
        return safe_stop(rt, stop, why);
    /* 4. actuate */
    if ((rc = write_pulses(rt)) < 0) {
        failed_text(rt, "PWM write", rc, why, sizeof why);
        return safe_stop(rt, FW_STOP_PWM, why);
    }
    /* 5. save */
    if (checkpoint_due(rt)) {
        checkpoint(rt);
        st->overrun_run = 0;   /* the fsync stall is expected: see fw_run */
    }
    return 0;
}

static int tick_hold(fw_runtime *rt)
{
    fw_state *st = &rt->state;
    const fw_config *ini = &rt->cfg.ini;
    uint64_t hold = (uint64_t)(ini->rest_hold_s * ini->rate_hz + 0.5);
    int rc;
    int no_pwm = st->stop == FW_STOP_PWM || st->stop == FW_STOP_BRIDGE;
    if (st->phase_ticks == 0 && !no_pwm) {
        nl_ctl_set_targets(&st->ctl, rt->cfg.robot.rest_rad, 0);
        if ((rc = write_pulses(rt)) < 0) {
            fw_log(FW_LOG_ERR, "rest pose not reached: %s", strerror(-rc));
            hold = 0;
        }
    }
    if (no_pwm)
        hold = 0;
    if (st->phase_ticks++ < hold)
        return 0;
    rc = fw_devices_pwm_off(&rt->dev);
    if (rc < 0)
        fw_log(FW_LOG_ERR, "PWM off failed: %s (cut the servo power)",
               strerror(-rc));
    else
        fw_log(FW_LOG_NOTE, "servos at rest pose, PWM off");
    /* The tilt stop ended an episode: the run's last one ends the run. */
    if (ini->after_stop == FW_AFTER_WAIT_LEVEL && !episodes_done(rt) &&
        (st->stop == FW_STOP_TILT || st->stop == FW_STOP_OVERRUN)) {
        fw_log(FW_LOG_NOTE, "waiting until level (< %.1f deg) and still "
               "(< %.1f deg/s) for %.1f s", ini->level_rad * FW_DEG_PER_RAD,
               ini->still_rad_s * FW_DEG_PER_RAD, ini->still_s);
        st->phase = FW_PHASE_WAIT;
        st->phase_ticks = 0;
        st->still_ticks = 0;
        return 0;
    }
    st->phase = FW_PHASE_DONE;
    return st->stop;
}

static int tick_wait(fw_runtime *rt)
{
    fw_state *st = &rt->state;
    const fw_config *ini = &rt->cfg.ini;
    const nl_attitude *att = &st->ctl.att;
    uint64_t need = (uint64_t)(ini->still_s * ini->rate_hz + 0.5);
    char why[sizeof st->stop_text];
    int i, still = 1, stop;
    if (signalled(rt)) {
        st->stop = FW_STOP_SIGNAL;
        fw_log(FW_LOG_NOTE, "signal while waiting; exiting");
        st->phase = FW_PHASE_DONE;
        return st->stop;
    }
    if ((stop = read_imu(rt, why, sizeof why)) != FW_STOP_NONE) {
        /* The PWM is off already: nothing to hold. */
        st->stop = stop;
        snprintf(st->stop_text, sizeof st->stop_text, "%s", why);
        fw_log(FW_LOG_ERR, "safe stop: %s while waiting: %s",
               fw_stop_name(stop), why);
        st->phase = FW_PHASE_DONE;
        return st->stop;
    }
    /* The controller keeps filtering without an episode. */
    st->raw.range = NL_CTL_RANGE_NONE;
    nl_ctl_sense(&st->ctl, &st->raw);
    for (i = 0; i < 3; i++)
        if (fabs(att->rate[i]) > ini->still_rad_s)
            still = 0;
    if (still && fabs(att->roll) < ini->level_rad &&
        fabs(att->pitch) < ini->level_rad)
        st->still_ticks++;
    else
        st->still_ticks = 0;
    st->phase_ticks++;
    if (st->still_ticks >= need) {
        fw_log(FW_LOG_NOTE, "level and still: resuming");
        rt->stats.resumes++;
        st->stop = FW_STOP_NONE;
        st->overrun_run = 0;
        st->phase = FW_PHASE_BIAS;
        st->phase_ticks = 0;
    }
    return 0;
}

int fw_tick(fw_runtime *rt)
{
    fw_state *st = &rt->state;
    int r = 0;
    if (rt->test.tick_hook)
        rt->test.tick_hook(rt, rt->test.hook_user);
    switch (st->phase) {
    case FW_PHASE_BIAS: r = tick_bias(rt); break;
    case FW_PHASE_RUN: r = tick_run(rt); break;
    case FW_PHASE_HOLD: r = tick_hold(rt); break;
    case FW_PHASE_WAIT: r = tick_wait(rt); break;
    default: r = st->stop ? st->stop : FW_STOP_MAX_TICKS; break;
    }
    st->tick++;
    return r;
}

/* ---- the loop ------------------------------------------------------------ */

/* The deadline after `deadline`, the tick's work having ended at t1.  On
 * the real clock a tick whose work ran past the next deadline is an
 * overrun: the missed deadlines are skipped (no burst of catch-up ticks),
 * and [loop] overrun_limit of them in a row stop the robot. */
static uint64_t next_deadline(fw_runtime *rt, uint64_t deadline, uint64_t t1)
{
    fw_state *st = &rt->state;
    uint64_t period = rt->cfg.period_ns;
    if (rt->cfg.clock_mode == FW_CLOCK_REAL && t1 > deadline + period) {
        rt->stats.timing.overruns++;
        rt->stats.window.overruns++;
        st->overrun_run++;
        deadline = t1 - (t1 - deadline) % period;
        if (st->overrun_run >= rt->cfg.ini.overrun_limit &&
            st->phase == FW_PHASE_RUN) {
            char d[96];
            snprintf(d, sizeof d, "%u consecutive ticks overran the "
                     "%.1f ms period", st->overrun_run, period / 1e6);
            safe_stop(rt, FW_STOP_OVERRUN, d);
        }
    } else {
        st->overrun_run = 0;
    }
    return deadline + period;
}

/* The bridge is gone (rc from the lockstep tick): nothing to command any
 * more.  Logged once: a device call may have found it gone already. */
static void bridge_gone(fw_runtime *rt, int rc)
{
    fw_state *st = &rt->state;
    if (st->stop != FW_STOP_BRIDGE) {
        fw_bus_bridge_problem(&rt->dev.bus, rc, st->stop_text,
                              sizeof st->stop_text);
        fw_log(FW_LOG_ERR, "safe stop: %s: %s", fw_stop_name(FW_STOP_BRIDGE),
               st->stop_text);
        end_episode(rt, 0);
        if (rt->cfg.ini.learn)
            checkpoint(rt);
    }
    st->stop = FW_STOP_BRIDGE;
}

int fw_run(fw_runtime *rt)
{
    fw_state *st = &rt->state;
    fw_stats *stats = &rt->stats;
    const fw_config *ini = &rt->cfg.ini;
    uint64_t deadline, prev = 0, t0, t1, c0, c1;
    uint64_t log_ns = (uint64_t)(ini->log_interval_s * 1e9);
    int r = FW_STOP_NONE, rc;
    fw_log(FW_LOG_NOTE, "start: %s, %.0f Hz, %s clock, %s, policy %s, "
           "RSS %ld KiB", rt->dev.bus.bus.name, ini->rate_hz,
           rt->cfg.clock_mode == FW_CLOCK_REAL ? "real" :
           rt->cfg.clock_mode == FW_CLOCK_SITL ? "SITL" : "virtual",
           ini->learn ? "learning" : "greedy", rt->agent.loaded_from,
           rss_kib());
    deadline = now_ns(rt) + rt->cfg.period_ns;
    st->last_log_ns = now_ns(rt);
    st->last_checkpoint_ns = now_ns(rt);
    for (;;) {
        if (ini->max_ticks && st->tick >= ini->max_ticks &&
            st->phase != FW_PHASE_HOLD && st->phase != FW_PHASE_DONE) {
            if (st->phase == FW_PHASE_WAIT) {
                r = st->stop;
                break;
            }
            safe_stop(rt, FW_STOP_MAX_TICKS, "tick limit reached");
        }
        /* sleep to the deadline; then read sensors, decide, actuate */
        if ((rc = wait_until(rt, deadline)) < 0) {
            bridge_gone(rt, rc);
            r = FW_STOP_BRIDGE;
            break;
        }
        t0 = now_ns(rt);
        c0 = cpu_ns();
        if (prev) {
            fw_timing_period(&stats->timing, t0 - prev);
            fw_timing_period(&stats->window, t0 - prev);
        }
        r = fw_tick(rt);
        c1 = cpu_ns();
        fw_timing_cpu(&stats->timing, c1 - c0);
        fw_timing_cpu(&stats->window, c1 - c0);
        if (rt->csv.f)
            fw_csvlog_tick(&rt->csv, st->tick, now_ns(rt) / 1e9, st->phase,
                           &st->ctl, st->decided, prev ? t0 - prev : 0,
                           c1 - c0);
        prev = t0;
        if (r != FW_STOP_NONE)
            break;
        t1 = now_ns(rt);
        deadline = next_deadline(rt, deadline, t1);
        if (t1 - st->last_log_ns >= log_ns) {
            fw_timing_log(&stats->window, "timing");
            fw_timing_reset(&stats->window, rt->cfg.period_ns);
            st->last_log_ns = t1;
        }
    }
    fw_timing_log(&stats->timing, "timing (whole run)");
    fw_log(FW_LOG_NOTE, "stop: %s after %llu ticks, %llu decisions, %u "
           "episodes, %llu limit clamps, RSS %ld KiB", fw_stop_name(r),
           (unsigned long long)st->tick, (unsigned long long)stats->decisions,
           (unsigned)st->ctl.episodes, (unsigned long long)st->ctl.clamps,
           rss_kib());
    fw_csvlog_flush(&rt->csv);
    if (i2c_is_pipe(&rt->dev.bus.bus))
        i2c_pipe_bye(&rt->dev.bus.bus, fw_stop_name(r));
    return r;
}
