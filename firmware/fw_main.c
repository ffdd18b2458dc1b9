/*
 * fw_main.c - `needsbot`, the robot's runtime.  Parses the command line,
 * loads the configuration, puts the runtime together (fw_runtime.h),
 * installs the signal handlers and runs the loop (fw_loop.h).  See
 * `needsbot --help`.
 */
#include <errno.h>
#include <sched.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>

#include "fw_config.h"
#include "fw_log.h"
#include "fw_loop.h"
#include "fw_runtime.h"

#ifndef FW_DEFAULT_CONFIG
#define FW_DEFAULT_CONFIG "/etc/needsbot/needsbot.ini"
#endif
#define EX_CONFIG 78   /* sysexits.h: configuration error */

/* SCHED_FIFO priority of the loop on the real clock: the middle of Linux's
 * 1..99, above every ordinary (SCHED_OTHER) task, the value the unit set
 * before (CPUSchedulingPriority=50). */
#ifndef FW_RT_PRIORITY
#define FW_RT_PRIORITY 50
#endif

static volatile sig_atomic_t stop_request;

static void on_signal(int sig)
{
    (void)sig;
    stop_request = 1;
}

/* Fault in this much stack now, so the loop never grows it (RSS fixed). */
#define FW_STACK_PREFAULT (128 * 1024)

static void prefault_stack(void)
{
    volatile unsigned char buf[FW_STACK_PREFAULT];
    size_t i;
    for (i = 0; i < sizeof buf; i += 4096)
        buf[i] = 0;
}

/* Memory locked, and on the real clock a real-time priority: both make the
 * 50 Hz deadlines tighter, neither is needed to run.  The service grants
 * CAP_IPC_LOCK and CAP_SYS_NICE for them; without (a user's shell, a
 * container), each is a warning and the loop runs anyway. */
static void realtime_setup(int clock_mode)
{
    struct sched_param sp;
    int policy;
    /* Resident memory fixed from here on: every page mapped now or later
     * is locked in RAM (no page faults in the loop). */
    prefault_stack();
    if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
        fw_log(FW_LOG_WARN, "memory locking (mlockall) refused: %s; the "
               "loop runs unlocked (page faults can delay a tick); fix: run "
               "it as the systemd unit (it grants CAP_IPC_LOCK), as root, or "
               "with a higher memlock limit (ulimit -l)", strerror(errno));
    /* The virtual and SITL clocks never wait for time: a real-time policy
     * would only starve the rest of the machine. */
    if (clock_mode != FW_CLOCK_REAL)
        return;
    policy = sched_getscheduler(0);
    if (policy == SCHED_FIFO || policy == SCHED_RR)
        return;                     /* already real-time (chrt, the bench) */
    memset(&sp, 0, sizeof sp);
    sp.sched_priority = FW_RT_PRIORITY;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0)
        fw_log(FW_LOG_WARN, "real-time priority (SCHED_FIFO %d) refused: %s; "
               "the loop runs at normal priority (more jitter on a busy "
               "Pi); fix: run it as the systemd unit (it grants "
               "CAP_SYS_NICE) or as root", FW_RT_PRIORITY, strerror(errno));
    else
        fw_log(FW_LOG_INFO, "real-time priority: SCHED_FIFO %d", FW_RT_PRIORITY);
}

static void usage(FILE *f)
{
    fprintf(f,
"usage: needsbotd [options]\n"
"\n"
"The needsbot robot runtime: reads the IMU, runs the controller the\n"
"trainer runs (shared/nl_ctl.c: attitude, sensing, the needs-learning\n"
"policy's next leg primitive, limits) and drives 12 servos through a\n"
"PCA9685, at the configured rate (50 Hz), until SIGINT/SIGTERM or a\n"
"safety stop.\n"
"\n"
"options:\n"
"  --config FILE     runtime config INI (default " FW_DEFAULT_CONFIG ")\n"
"  --learn           continue needs learning on the robot, exploration\n"
"                    capped by [learn] exploration_cap, checkpoints to\n"
"                    [paths] checkpoint (resumes from it at start)\n"
"  --policy FILE     policy file instead of [paths] policy\n"
"  --bus SPEC        I2C bus instead of [bus] i2c: /dev/i2c-1, emu (built-in\n"
"                    emulated robot), stdio or unix:PATH (SITL bridge)\n"
"  --clock MODE      real (default; absolute 50 Hz deadlines) or virtual\n"
"                    (no sleeping; tests and bench). A bridge bus always\n"
"                    runs in lockstep with the simulation.\n"
"  --max-ticks N     stop (safely) after N ticks (0 = never)\n"
"  --log-csv FILE    per-tick CSV log (attitude, x, key, primitive, timing)\n"
"  --replay FILE     take roll,pitch,rate_x,rate_y,rate_z,progress_m per\n"
"                    line from FILE instead of the IMU, one line per\n"
"                    decision (golden traces against the trainer);\n"
"                    implies --bus emu --clock virtual\n"
"  --check-config    load and check every file, print a summary, exit\n"
"  --verbose, --quiet  more / less logging\n"
"  --help            this text\n"
"\n"
"exit status: 0 stopped by signal or tick limit, 1 start-up failure,\n"
"2 usage, 3 tilt stop, 4 IMU failure, 5 PCA9685 failure, 6 overruns,\n"
"7 SITL bridge failure, 8 the core refused a decision, 9 IMU data frozen,\n"
"10 IMU data stuck (all ones or all zeros), 11 IMU start-up implausible\n"
"(not what a still chip reads), 78 configuration error (a bad value, a\n"
"section or key given twice).\n");
}

static int need_arg(int argc, char **argv, int i)
{
    if (i + 1 >= argc) {
        fprintf(stderr, "needsbotd: %s needs a value (see --help)\n", argv[i]);
        exit(2);
    }
    return i + 1;
}

int main(int argc, char **argv)
{
    const char *config = FW_DEFAULT_CONFIG, *policy = NULL, *bus = NULL;
    const char *csv = NULL, *replay = NULL;
    int learn = 0, clock_mode = FW_CLOCK_REAL, check_only = 0, i, rc, stop;
    unsigned long max_ticks = 0;
    int have_max = 0;
    static fw_config cfg;
    static fw_runtime rt;
    char err[FW_ERR_MAX * 2];
    struct sigaction sa;

    for (i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            return 0;
        } else if (!strcmp(a, "--config")) {
            config = argv[i = need_arg(argc, argv, i)];
        } else if (!strcmp(a, "--learn")) {
            learn = 1;
        } else if (!strcmp(a, "--policy")) {
            policy = argv[i = need_arg(argc, argv, i)];
        } else if (!strcmp(a, "--bus")) {
            bus = argv[i = need_arg(argc, argv, i)];
        } else if (!strcmp(a, "--clock")) {
            const char *m = argv[i = need_arg(argc, argv, i)];
            if (!strcmp(m, "real")) clock_mode = FW_CLOCK_REAL;
            else if (!strcmp(m, "virtual")) clock_mode = FW_CLOCK_VIRTUAL;
            else {
                fprintf(stderr, "needsbotd: --clock %s: use real or virtual\n", m);
                return 2;
            }
        } else if (!strcmp(a, "--max-ticks")) {
            if (fw_parse_ulong(argv[i = need_arg(argc, argv, i)], &max_ticks) < 0) {
                fprintf(stderr, "needsbotd: --max-ticks %s: not a number\n", argv[i]);
                return 2;
            }
            have_max = 1;
        } else if (!strcmp(a, "--log-csv")) {
            csv = argv[i = need_arg(argc, argv, i)];
        } else if (!strcmp(a, "--replay")) {
            replay = argv[i = need_arg(argc, argv, i)];
        } else if (!strcmp(a, "--check-config")) {
            check_only = 1;
        } else if (!strcmp(a, "--verbose")) {
            fw_log_max_level = FW_LOG_DEBUG;
        } else if (!strcmp(a, "--quiet")) {
            fw_log_max_level = FW_LOG_WARN;
        } else {
            fprintf(stderr, "needsbotd: unknown option %s (see --help)\n", a);
            return 2;
        }
    }

    fw_config_default(&cfg);
    rc = fw_config_load(&cfg, config, err, sizeof err);
    if (rc < 0) {
        fw_log(FW_LOG_ERR, "config refused: %s", err);
        return rc == -EINVAL ? EX_CONFIG : 1;
    }
    if (learn)
        cfg.learn = 1;
    if (policy)
        snprintf(cfg.policy, sizeof cfg.policy, "%s", policy);
    if (replay)
        bus = "emu", clock_mode = FW_CLOCK_VIRTUAL;
    if (bus)
        snprintf(cfg.i2c, sizeof cfg.i2c, "%s", bus);
    if (have_max)
        cfg.max_ticks = max_ticks;
    if (csv)
        snprintf(cfg.log_csv, sizeof cfg.log_csv, "%s", csv);
    if (replay) {
        cfg.bias_s = 0.0;
        cfg.rest_hold_s = 0.0;
    }

    rc = fw_open(&rt, &cfg, clock_mode, NULL, err, sizeof err);
    if (rc < 0) {
        fw_log(FW_LOG_ERR, "start-up failed: %s", err);
        fw_close(&rt);
        return rc == -EINVAL ? EX_CONFIG : 1;
    }
    if (check_only) {
        const fw_settings *s = &rt.cfg;
        printf("config OK: %s\n  robot %s (%s)\n  calibration %s\n  imu %s "
               "(%s at 0x%02x)\n  task %s (primitive set %u, %u primitives, "
               "%u ticks each)\n  policy %s\n  bus %s\n",
               config, s->ini.robot, s->robot.name, s->ini.calibration,
               s->ini.imu, nl_imu_type_name(rt.dev.imu.type), rt.dev.imu.addr,
               s->ini.task, s->prims.set, nl_quad_primset_count(&s->prims),
               s->prims.ticks, rt.agent.loaded_from, rt.dev.bus.bus.name);
        fw_close(&rt);
        return 0;
    }
    if (replay && (rc = fw_replay_open(&rt.replay, replay)) < 0) {
        fw_log(FW_LOG_ERR, "--replay %s: %s", replay, strerror(-rc));
        fw_close(&rt);
        return 1;
    }

    realtime_setup(rt.cfg.clock_mode);

    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    signal(SIGPIPE, SIG_IGN);   /* a dead bridge shows as EPIPE instead */
    rt.state.stop_request = &stop_request;

    stop = fw_run(&rt);
    fw_close(&rt);
    return fw_exit_code(stop);
}
