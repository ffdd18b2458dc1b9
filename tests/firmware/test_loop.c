/*
 * test_loop.c - the runtime on the emulated bus with the virtual clock:
 * start-up, greedy run, every safety trigger, what happens after a stop,
 * limits never exceeded on the wire, checkpoints, resume, corrupt -> .bak.
 */
#include "fw_test.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "fw_loop.h"

/* A body for the emulated IMU, moved by the tests' tick hook. */
typedef struct body {
    double roll, pitch;          /* rad */
    double gyro[3];
    uint64_t tilt_from, tilt_to; /* ticks with roll = tilt_roll */
    double tilt_roll;
    uint64_t imu_dead_from;      /* IMU stops answering (0 = never) */
    uint64_t pwm_dead_from;      /* PCA9685 stops answering */
    uint64_t signal_at;
    int transient_fail_at;       /* 2 failing transactions at this tick */
    uint64_t slow_from;          /* each tick sleeps 45 ms (real clock) */
    uint64_t core_refuses_at;    /* the agent's episode ends behind the
                                    controller's back: nl_act refuses */
    int imu_fault;               /* enum imu_fault, from tick imu_fault_at */
    uint64_t imu_fault_at;
    uint64_t stopped_at;         /* the first tick that began in HOLD */
    volatile sig_atomic_t flag;
    /* what went over the wire */
    uint64_t pwm_checks, pwm_violations;
    double rest_us[16];
    int saw_rest_after_stop;
    int off_at_end;
} body;

static fw_runtime rt;   /* big: keep off the stack */

/* IMU faults the emulated chip gets (body.imu_fault). */
enum imu_fault {
    IMU_FINE = 0,
    IMU_FROZEN,        /* stops sampling: every burst repeats the last */
    IMU_ONES,          /* every register reads 0xFF */
    IMU_BROWN_OUT,     /* reset to its power-on state: asleep, reads 0 */
    IMU_NEVER_SAMPLES, /* awake but its sample registers stay 0 */
    IMU_RANGE_LOST     /* back at its reset range (2 g): reads 2 g at rest */
};

static void inject_imu_fault(i2c_emu_dev *imu, int fault)
{
    static const int16_t zero[3] = {0, 0, 0};
    switch (fault) {
    case IMU_FROZEN: imu->mpu_fault = I2C_EMU_MPU_FROZEN; break;
    case IMU_ONES: imu->mpu_fault = I2C_EMU_MPU_ONES; break;
    case IMU_BROWN_OUT: imu->regs[MPU_REG_PWR_MGMT_1] = MPU_PWR1_BIT_SLEEP; break;
    case IMU_NEVER_SAMPLES:
        i2c_emu_mpu_set_noise(imu, 0, 1u);
        i2c_emu_mpu_set_raw(imu, zero, 0, zero);
        break;
    case IMU_RANGE_LOST: imu->regs[MPU_REG_ACCEL_CONFIG] = 0; break;
    default: break;
    }
}

static void hook(fw_runtime *r, void *user)
{
    body *b = user;
    i2c_emu_dev *imu = i2c_emu_find(r->dev.bus.emu, 0x68);
    i2c_emu_dev *pca = i2c_emu_find(r->dev.bus.emu, 0x40);
    double roll = b->roll, acc[3];
    unsigned j;
    if (r->state.tick >= b->tilt_from && r->state.tick < b->tilt_to)
        roll = b->tilt_roll;
    if (b->imu_fault && r->state.tick == b->imu_fault_at)
        inject_imu_fault(imu, b->imu_fault);
    if (r->state.phase == FW_PHASE_HOLD && !b->stopped_at)
        b->stopped_at = r->state.tick;
    acc[0] = -MPU_G * sin(b->pitch);
    acc[1] = MPU_G * cos(b->pitch) * sin(roll);
    acc[2] = MPU_G * cos(b->pitch) * cos(roll);
    if (!(b->imu_fault == IMU_NEVER_SAMPLES && r->state.tick >= b->imu_fault_at))
        i2c_emu_mpu_set_si(imu, acc, b->gyro);
    if (b->imu_dead_from && r->state.tick >= b->imu_dead_from)
        imu->present = 0;
    if (b->pwm_dead_from && r->state.tick >= b->pwm_dead_from)
        pca->present = 0;
    if (b->signal_at && r->state.tick == b->signal_at)
        b->flag = 1;
    if (b->transient_fail_at && r->state.tick == (uint64_t)b->transient_fail_at) {
        r->dev.bus.emu->fail_after = 0;
        r->dev.bus.emu->fail_count = 2;
    }
    if (b->core_refuses_at && r->state.tick == b->core_refuses_at) {
        const double x[2] = {1.0, 0.0};
        nl_end_episode(r->agent.agent, 0, x, 0);
    }
    if (b->slow_from && r->state.tick >= b->slow_from) {
        struct timespec ts = {0, 45000000};
        nanosleep(&ts, NULL);
    }
    /* Every channel's pulse as the chip would output it is inside the
     * calibration's pulse limits and stands for an angle within the joint
     * limits (the previous tick's writes). */
    if (!(pca->regs[0] & 0x10)) {
        for (j = 0; j < FW_JOINTS; j++) {
            const nl_servo_joint *s = &r->cfg.cal.joint[j];
            double us = i2c_emu_pca9685_pulse_us(pca, (unsigned)s->channel,
                                                 r->cfg.ini.pca9685_osc_hz);
            double q, step = 1e6 / (r->dev.pwm.grid.frame_hz * 4096.0);
            if (us == 0.0)
                continue;                      /* off */
            b->pwm_checks++;
            q = (us - s->center_us) / (s->direction * s->us_per_rad);
            if (us < s->min_us - step || us > s->max_us + step ||
                q < r->cfg.robot.lower_rad[j] - step / s->us_per_rad ||
                q > r->cfg.robot.upper_rad[j] + step / s->us_per_rad)
                b->pwm_violations++;
        }
    }
    if (r->state.phase == FW_PHASE_HOLD && r->state.phase_ticks == 1) {
        int same = 1;
        for (j = 0; j < FW_JOINTS; j++) {
            unsigned ch = (unsigned)r->cfg.cal.joint[j].channel;
            double us = i2c_emu_pca9685_pulse_us(pca, ch, r->cfg.ini.pca9685_osc_hz);
            if (fabs(us - b->rest_us[ch]) > 6.0)
                same = 0;
        }
        b->saw_rest_after_stop = same;
    }
}

static i2c_emu emu;

/* Open rt on a fresh emulated robot with config name/extra. */
static void open_rt(const char *name, const char *extra, body *b, int clock)
{
    fw_config c;
    char err[1024] = "";
    uint16_t rest[16];
    unsigned j;
    i2c_emu_init(&emu);
    i2c_emu_add(&emu, I2C_EMU_PCA9685, 0x40);
    /* an MPU-6050 (WHO_AM_I 0x68), a live chip: its noise changes every
     * sample (fw_safety.h) */
    i2c_emu_mpu_set_noise(i2c_emu_add_mpu(&emu, 0x68, 0x68),
                          FW_BUS_EMU_NOISE_COUNTS, 1u);
    fw_test_load_config(&c, fw_test_setup(name, extra));
    if (fw_open(&rt, &c, clock, &emu, err, sizeof err) != 0)
        fail_msg("fw_open: %s", err);
    rt.test.tick_hook = hook;
    rt.test.hook_user = b;
    rt.state.stop_request = &b->flag;
    assert_int_equal(nl_servo_counts(&rt.cfg.cal, &rt.dev.pwm.grid, &rt.cfg.robot,
                                     rt.cfg.robot.rest_rad, rest), 0);
    for (j = 0; j < FW_JOINTS; j++)
        b->rest_us[rt.cfg.cal.joint[j].channel] =
            nl_servo_grid_us(&rt.dev.pwm.grid, rest[rt.cfg.cal.joint[j].channel]);
    b->tilt_from = b->tilt_to = 0;
}

static int all_channels_off(void)
{
    i2c_emu_dev *pca = i2c_emu_find(&emu, 0x40);
    unsigned ch;
    for (ch = 0; ch < 16; ch++)
        if (i2c_emu_pca9685_off(pca, ch) != 4096)
            return 0;
    return 1;
}

static void test_greedy_run(void **state)
{
    body b;
    int stop;
    (void)state;
    memset(&b, 0, sizeof b);
    open_rt("greedy.ini", "[loop]\nmax_ticks = 600\n", &b, FW_CLOCK_VIRTUAL);
    stop = fw_run(&rt);
    assert_int_equal(stop, FW_STOP_MAX_TICKS);
    assert_int_equal(fw_exit_code(stop), 0);
    /* 0.2 s settle + 0.5 s bias = 35 ticks, then RUN: one decision per
     * 5-tick primitive of the leg set */
    assert_true(rt.stats.decisions >= (600 - 35) / 5 - 1);
    assert_true(b.pwm_checks > 5000);
    assert_int_equal(b.pwm_violations, 0);
    assert_true(b.saw_rest_after_stop);
    assert_true(all_channels_off());
    assert_int_equal(rt.stats.timing.overruns, 0);
    fw_close(&rt);
}

static void test_tilt_stop(void **state)
{
    body b;
    int stop;
    (void)state;
    memset(&b, 0, sizeof b);
    open_rt("tilt.ini", "[loop]\nmax_ticks = 2000\n[safety]\ntilt_limit_deg = 30\n",
            &b, FW_CLOCK_VIRTUAL);
    b.tilt_from = 200;
    b.tilt_to = 100000;
    b.tilt_roll = 1.0;                       /* 57 deg */
    stop = fw_run(&rt);
    assert_int_equal(stop, FW_STOP_TILT);
    assert_int_equal(fw_exit_code(stop), 3);
    assert_true(rt.state.tick < 400);              /* stopped soon after tick 200 */
    assert_true(b.saw_rest_after_stop);
    assert_true(all_channels_off());
    assert_non_null(strstr(rt.state.stop_text, "tilt"));
    assert_int_equal(b.pwm_violations, 0);
    fw_close(&rt);
}

static void test_tilt_wait_level_resumes(void **state)
{
    body b;
    int stop;
    (void)state;
    memset(&b, 0, sizeof b);
    open_rt("wait.ini", "[loop]\nmax_ticks = 1200\n[safety]\ntilt_limit_deg = 30\n"
            "after_stop = wait_level\nstill_s = 1\n", &b, FW_CLOCK_VIRTUAL);
    b.tilt_from = 200;
    b.tilt_to = 500;                         /* lying on its side 6 s */
    b.tilt_roll = 1.4;
    stop = fw_run(&rt);
    assert_int_equal(stop, FW_STOP_MAX_TICKS);
    assert_int_equal(rt.stats.resumes, 1);
    /* it waited for level: no resume before tick 500 + 1 s */
    assert_true(rt.state.ctl.episodes >= 1);
    assert_true(b.saw_rest_after_stop);
    assert_int_equal(b.pwm_violations, 0);
    fw_close(&rt);
}

static void test_imu_failure(void **state)
{
    body b;
    int stop;
    uint32_t before;
    (void)state;
    memset(&b, 0, sizeof b);
    open_rt("imu.ini", "[loop]\nmax_ticks = 2000\ni2c_retries = 3\n", &b,
            FW_CLOCK_VIRTUAL);
    b.imu_dead_from = 150;
    before = rt.dev.bus.bus.errors;
    stop = fw_run(&rt);
    assert_int_equal(stop, FW_STOP_IMU);
    assert_int_equal(fw_exit_code(stop), 4);
    assert_int_equal(rt.dev.bus.bus.errors - before, 4);   /* 1 + 3 retries, bounded */
    assert_true(b.saw_rest_after_stop);
    assert_true(all_channels_off());
    fw_close(&rt);
}

static void test_transient_i2c_error_rides_through(void **state)
{
    body b;
    (void)state;
    memset(&b, 0, sizeof b);
    open_rt("transient.ini", "[loop]\nmax_ticks = 300\ni2c_retries = 3\n", &b,
            FW_CLOCK_VIRTUAL);
    b.transient_fail_at = 100;
    assert_int_equal(fw_run(&rt), FW_STOP_MAX_TICKS);
    assert_int_equal(rt.dev.bus.bus.errors, 2);
    fw_close(&rt);
}

static void test_pwm_failure(void **state)
{
    body b;
    int stop;
    (void)state;
    memset(&b, 0, sizeof b);
    open_rt("pwm.ini", "[loop]\nmax_ticks = 2000\n", &b, FW_CLOCK_VIRTUAL);
    b.pwm_dead_from = 120;
    stop = fw_run(&rt);
    assert_int_equal(stop, FW_STOP_PWM);
    assert_int_equal(fw_exit_code(stop), 5);
    fw_close(&rt);
}

static void test_signal_stop(void **state)
{
    body b;
    int stop;
    (void)state;
    memset(&b, 0, sizeof b);
    open_rt("signal.ini", "[loop]\nmax_ticks = 5000\n[safety]\n"
            "after_stop = wait_level\n", &b, FW_CLOCK_VIRTUAL);
    b.signal_at = 100;
    stop = fw_run(&rt);
    assert_int_equal(stop, FW_STOP_SIGNAL);      /* never waits after a signal */
    assert_int_equal(fw_exit_code(stop), 0);
    assert_true(rt.state.tick < 100 + 20);             /* 0.2 s rest hold */
    assert_true(b.saw_rest_after_stop);
    assert_true(all_channels_off());
    fw_close(&rt);
}

static void test_overrun_stop(void **state)
{
    body b;
    int stop;
    (void)state;
    memset(&b, 0, sizeof b);
    /* The real clock: from tick 45 every tick's work takes 45 ms > 2
     * periods, so each one overruns (independent of machine speed). */
    open_rt("overrun.ini", "[loop]\nmax_ticks = 400\noverrun_limit = 3\n"
            "bias_s = 0.1\n", &b, FW_CLOCK_REAL);
    b.slow_from = 45;
    stop = fw_run(&rt);
    assert_int_equal(stop, FW_STOP_OVERRUN);
    assert_int_equal(fw_exit_code(stop), 6);
    assert_true(rt.stats.timing.overruns >= 3);
    assert_true(b.saw_rest_after_stop);
    assert_true(all_channels_off());
    fw_close(&rt);
}

static void test_core_refusal_is_its_own_stop(void **state)
{
    body b;
    int stop;
    (void)state;
    memset(&b, 0, sizeof b);
    open_rt("core.ini", "[loop]\nmax_ticks = 2000\n", &b, FW_CLOCK_VIRTUAL);
    b.core_refuses_at = 150;
    stop = fw_run(&rt);
    /* not an IMU failure: the core refused (nl_act outside an episode) */
    assert_int_equal(stop, FW_STOP_CORE);
    assert_int_equal(fw_exit_code(stop), 8);
    assert_true(rt.state.tick < 150 + 20);
    assert_non_null(strstr(rt.state.stop_text, "refused"));
    assert_true(b.saw_rest_after_stop);
    assert_true(all_channels_off());
    fw_close(&rt);
}

static int read_file(const char *path, unsigned char *buf, size_t cap, size_t *n)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return -1;
    *n = fread(buf, 1, cap, f);
    fclose(f);
    return 0;
}

static void test_policy_unchanged_when_greedy(void **state)
{
    static unsigned char a[1 << 20], b2[1 << 20];
    size_t na, nb;
    body b;
    (void)state;
    memset(&b, 0, sizeof b);
    open_rt("unchanged.ini", "[loop]\nmax_ticks = 300\n", &b, FW_CLOCK_VIRTUAL);
    assert_int_equal(read_file(rt.cfg.ini.policy, a, sizeof a, &na), 0);
    assert_int_equal(fw_run(&rt), FW_STOP_MAX_TICKS);
    assert_int_equal(read_file(rt.cfg.ini.policy, b2, sizeof b2, &nb), 0);
    assert_int_equal(na, nb);
    assert_memory_equal(a, b2, na);
    fw_close(&rt);
}

static uint32_t episodes_in(const char *path)
{
    nl_policy_info info;
    void *mem, *agent;
    uint32_t e;
    assert_int_equal(nl_policy_file_info(path, &info), NL_OK);
    mem = malloc(info.agent_size);
    assert_int_equal(nl_policy_load(path, NL_KIND_NEEDS, mem, info.agent_size,
                                    &info, &agent), NL_OK);
    e = nl_agent_stats(agent)->episode;
    free(mem);
    return e;
}

static void corrupt(const char *path)
{
    FILE *f = fopen(path, "r+b");
    unsigned char c;
    assert_non_null(f);
    fseek(f, 40, SEEK_SET);
    assert_int_equal(fread(&c, 1, 1, f), 1);
    c ^= 0x5a;
    fseek(f, 40, SEEK_SET);
    fwrite(&c, 1, 1, f);
    fclose(f);
}

static void test_checkpoint_resume_and_bak(void **state)
{
    const char *extra = "[loop]\nmax_ticks = 1500\n[learn]\nenabled = 1\n"
                        "checkpoint_interval_s = 5\nepisode_actions = 40\n"
                        "exploration_cap = 0.3\n";
    static unsigned char bak_before[1 << 20], bak_after[1 << 20];
    char ck[1024], bak[1100];
    uint32_t e0, e1, e2, e3;
    size_t nb, na;
    body b;
    (void)state;
    snprintf(ck, sizeof ck, "%s", fw_test_path("checkpoint.nlp"));
    snprintf(bak, sizeof bak, "%s.bak", ck);
    unlink(ck);
    unlink(bak);
    memset(&b, 0, sizeof b);
    open_rt("learn.ini", extra, &b, FW_CLOCK_VIRTUAL);
    assert_string_equal(rt.agent.loaded_from, rt.cfg.ini.policy);  /* no checkpoint yet */
    e0 = nl_agent_stats(rt.agent.agent)->episode;
    assert_int_equal(fw_run(&rt), FW_STOP_MAX_TICKS);
    fw_close(&rt);
    /* periodic + on-stop checkpoints: the file and its .bak exist */
    assert_int_equal(access(ck, F_OK), 0);
    assert_int_equal(access(bak, F_OK), 0);
    e1 = episodes_in(ck);
    assert_true(e1 > e0 + 3);     /* (1500 - 35) / 5 / 40 = 7 episodes */
    /* restart resumes from the checkpoint */
    memset(&b, 0, sizeof b);
    open_rt("learn.ini", extra, &b, FW_CLOCK_VIRTUAL);
    assert_string_equal(rt.agent.loaded_from, ck);
    assert_int_equal(nl_agent_stats(rt.agent.agent)->episode, e1);
    assert_int_equal(fw_run(&rt), FW_STOP_MAX_TICKS);
    fw_close(&rt);
    e2 = episodes_in(ck);
    assert_true(e2 > e1);
    /* a corrupt checkpoint: the .bak is used, with a log line */
    corrupt(ck);
    memset(&b, 0, sizeof b);
    open_rt("learn.ini", extra, &b, FW_CLOCK_VIRTUAL);
    assert_string_equal(rt.agent.loaded_from, bak);
    e3 = nl_agent_stats(rt.agent.agent)->episode;
    assert_true(e3 >= e1);
    /* ... and the next save (here only the one at the stop) replaces the
     * damaged checkpoint but keeps that good .bak: the damaged file never
     * becomes the .bak (nl.h's save rule; it did, and a kill during the
     * save then left nothing to resume from) */
    assert_int_equal(read_file(bak, bak_before, sizeof bak_before, &nb), 0);
    rt.cfg.ini.checkpoint_interval_s = 1e6;
    assert_int_equal(fw_run(&rt), FW_STOP_MAX_TICKS);
    fw_close(&rt);
    assert_int_equal(read_file(bak, bak_after, sizeof bak_after, &na), 0);
    assert_int_equal(na, nb);
    assert_memory_equal(bak_after, bak_before, nb);
    assert_int_equal(episodes_in(bak), e3);
    assert_true(episodes_in(ck) > e3);
    /* both corrupt: back to the policy trained in simulation */
    corrupt(ck);
    corrupt(bak);
    memset(&b, 0, sizeof b);
    open_rt("learn.ini", extra, &b, FW_CLOCK_VIRTUAL);
    assert_string_equal(rt.agent.loaded_from, rt.cfg.ini.policy);
    fw_close(&rt);
    unlink(ck);
    unlink(bak);
}

/* [loop] max_episodes, one episode per run as a person runs on-robot
 * learning: the run ends (exit 0) where its last episode ends, learnt and
 * saved to the checkpoint, long before the tick limit; with wait_level, a
 * tilt that ends the last episode ends the run instead of waiting. */
static void test_episode_limit_ends_the_run(void **state)
{
    const char *extra = "[loop]\nmax_ticks = 5000\nmax_episodes = 2\n"
                        "[learn]\nenabled = 1\ncheckpoint_interval_s = 1000\n"
                        "episode_actions = 30\n";
    char ck[1024];
    uint32_t e0;
    body b;
    int stop;
    (void)state;
    snprintf(ck, sizeof ck, "%s", fw_test_path("checkpoint.nlp"));
    unlink(ck);
    memset(&b, 0, sizeof b);
    open_rt("episodes.ini", extra, &b, FW_CLOCK_VIRTUAL);
    e0 = nl_agent_stats(rt.agent.agent)->episode;
    stop = fw_run(&rt);
    assert_int_equal(stop, FW_STOP_EPISODES);
    assert_int_equal(fw_exit_code(stop), 0);
    assert_string_equal(fw_stop_name(stop), "episode limit reached");
    assert_non_null(strstr(rt.state.stop_text, "2 episodes ended"));
    assert_int_equal(rt.state.ctl.episodes, 2);
    assert_int_equal(rt.stats.decisions, 2 * 30);
    /* 35 start-up ticks, 60 primitives of 5 ticks, the 10-tick hold */
    assert_true(rt.state.tick < 35 + 60 * 5 + 20);
    assert_true(b.saw_rest_after_stop);
    assert_true(all_channels_off());
    fw_close(&rt);
    /* the stop's checkpoint holds both episodes (no periodic save ran) */
    assert_int_equal(episodes_in(ck), e0 + 2);
    unlink(ck);

    memset(&b, 0, sizeof b);
    open_rt("episodes-wait.ini", "[loop]\nmax_ticks = 3000\nmax_episodes = 1\n"
            "[safety]\ntilt_limit_deg = 30\nafter_stop = wait_level\nstill_s = 1\n",
            &b, FW_CLOCK_VIRTUAL);
    b.tilt_from = 200;
    b.tilt_to = 500;
    b.tilt_roll = 1.4;
    stop = fw_run(&rt);
    assert_int_equal(stop, FW_STOP_TILT);
    assert_int_equal(rt.stats.resumes, 0);
    assert_int_equal(rt.state.ctl.episodes, 1);
    assert_true(rt.state.tick < 300);          /* no waiting for level */
    assert_true(all_channels_off());
    fw_close(&rt);
}

/* The policy's schedule past its end gives r = 0; [learn] exploration_floor
 * keeps a learning robot exploring (under the cap), a greedy one never. */
static void test_exploration_floor(void **state)
{
    static const struct { const char *extra; double r; } cases[] = {
        {"[learn]\nenabled = 1\nexploration_cap = 0.3\n", 0.0},
        {"[learn]\nenabled = 1\nexploration_cap = 0.3\nexploration_floor = 0.2\n", 0.2},
        {"[learn]\nenabled = 0\nexploration_cap = 0.3\nexploration_floor = 0.2\n", 0.0},
    };
    double x[2] = {1.0, 0.0};
    unsigned i, e;
    body b;
    (void)state;
    for (i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        nl_agent *a;
        unlink(fw_test_path("checkpoint.nlp"));
        memset(&b, 0, sizeof b);
        open_rt("floor.ini", cases[i].extra, &b, FW_CLOCK_VIRTUAL);
        a = rt.agent.agent;
        /* the fixture policy's E = 200 training episodes, all spent */
        for (e = nl_agent_stats(a)->episode; e < 200; e++) {
            nl_begin_episode(a);
            nl_end_episode(a, 0, x, 0);
        }
        nl_begin_episode(a);
        assert_true(nl_act(a, 1, x) >= 0);
        assert_true(nl_last_decision(a)->r == cases[i].r);
        fw_close(&rt);
    }
    unlink(fw_test_path("checkpoint.nlp"));
}

static void test_bad_policy_refused(void **state)
{
    fw_config c;
    char err[1024] = "";
    const char *p = fw_test_path("policy_paper.nlp");
    (void)state;
    /* a policy for 27 primitives does not fit the leg set's 8 */
    fw_test_make_policy(p, 27, 3);
    i2c_emu_init(&emu);
    fw_test_load_config(&c, fw_test_setup("badpol.ini", NULL));
    snprintf(c.policy, sizeof c.policy, "%s", p);
    assert_int_equal(fw_open(&rt, &c, FW_CLOCK_VIRTUAL, &emu, err, sizeof err),
                     -EINVAL);
    assert_non_null(strstr(err, "27 primitives"));
    fw_close(&rt);
    /* not a policy at all */
    fw_test_write(p, "this is not a policy\n");
    assert_int_equal(fw_open(&rt, &c, FW_CLOCK_VIRTUAL, &emu, err, sizeof err),
                     -EINVAL);
    assert_non_null(strstr(err, p));
    fw_close(&rt);
}

/* The example calibration's joints say calibrated = 0 (nominal values):
 * the emulated robot runs them (open_rt, every test here), a real I2C bus
 * is refused before it is opened, naming the joint and the fix. */
static void test_uncalibrated_servos_refused_on_a_real_bus(void **state)
{
    fw_config c;
    char err[1024] = "";
    (void)state;
    fw_test_load_config(&c, fw_test_setup("uncal.ini", NULL));
    snprintf(c.i2c, sizeof c.i2c, "%s", "/dev/i2c-needsbot-test-none");
    assert_int_equal(fw_open(&rt, &c, FW_CLOCK_VIRTUAL, NULL, err, sizeof err),
                     -EINVAL);
    if (!strstr(err, c.calibration) || !strstr(err, "[servo.fl_abd] calibrated = 0") ||
        !strstr(err, "fix: robot on a stand, needsbot servo-cal") ||
        strstr(err, "i2c-needsbot-test-none"))
        fail_msg("message \"%s\" does not name the joint and the fix", err);
    fw_close(&rt);
}

static void test_missing_imu_at_start(void **state)
{
    fw_config c;
    char err[1024] = "";
    (void)state;
    i2c_emu_init(&emu);
    i2c_emu_add(&emu, I2C_EMU_PCA9685, 0x40);
    i2c_emu_add_mpu(&emu, 0x68, 0x33);       /* wrong WHO_AM_I */
    fw_test_load_config(&c, fw_test_setup("noimu.ini", NULL));
    assert_true(fw_open(&rt, &c, FW_CLOCK_VIRTUAL, &emu, err, sizeof err) < 0);
    assert_non_null(strstr(err, "WHO_AM_I = 0x33"));
    fw_close(&rt);
    i2c_emu_init(&emu);                       /* nothing on the bus */
    assert_true(fw_open(&rt, &c, FW_CLOCK_VIRTUAL, &emu, err, sizeof err) < 0);
    assert_non_null(strstr(err, "PCA9685 at 0x40"));
    assert_non_null(strstr(err, "fix"));
    fw_close(&rt);
}

/* Test hook: the IMU falls back asleep whenever it was woken. */
static void imu_back_to_sleep(i2c_emu *e, void *user)
{
    i2c_emu_dev *d = i2c_emu_find(e, 0x68);
    (void)user;
    if (!d->in_reset)
        d->regs[MPU_REG_PWR_MGMT_1] = MPU_PWR1_BIT_SLEEP;
}

/* An IMU that stays in reset, or asleep, after the start-up: refused with
 * what is wrong and the fix (it would read all zeros, a level robot). */
static void test_imu_start_up_refused(void **state)
{
    fw_config c;
    char err[1024] = "";
    (void)state;
    fw_test_load_config(&c, fw_test_setup("imureset.ini", NULL));
    i2c_emu_init(&emu);
    i2c_emu_add(&emu, I2C_EMU_PCA9685, 0x40);
    i2c_emu_add_mpu(&emu, 0x68, 0x68)->reset_us = 1000000u;
    assert_int_equal(fw_open(&rt, &c, FW_CLOCK_VIRTUAL, &emu, err, sizeof err),
                     -ETIMEDOUT);
    printf("refused: %s\n", err);
    assert_non_null(strstr(err, "still in reset 100 ms after DEVICE_RESET"));
    assert_non_null(strstr(err, "PWR_MGMT_1 = 0xc0"));
    assert_non_null(strstr(err, "fix: power-cycle the IMU"));
    fw_close(&rt);
    i2c_emu_init(&emu);
    i2c_emu_add(&emu, I2C_EMU_PCA9685, 0x40);
    i2c_emu_add_mpu(&emu, 0x68, 0x68);
    emu.before = imu_back_to_sleep;
    assert_int_equal(fw_open(&rt, &c, FW_CLOCK_VIRTUAL, &emu, err, sizeof err),
                     -EIO);
    printf("refused: %s\n", err);
    assert_non_null(strstr(err, "did not wake up: PWR_MGMT_1 = 0x40"));
    assert_non_null(strstr(err, "SLEEP still set"));
    assert_non_null(strstr(err, "fix:"));
    fw_close(&rt);
}

/* Each IMU data fault, injected into the emulated chip at a tick of the
 * start-up (BIAS: ticks 0..34 here) or of the walk (RUN), stops the robot
 * safely with its own reason, a message with the fix, within the ticks
 * fw_safety.h derives.  Printed: the ticks from the first faulty read to
 * the stop, and to PWM off (firmware/README.md's table). */
static void test_imu_data_faults(void **state)
{
    /* 0.2 s rest + 0.5 s bias at 50 Hz: the start-up's ticks */
    const uint64_t ready = 35;
    /* When each stops, counted from the fault's first read (1: that one):
     * at the stale limit's repeat (LIMIT; LIMIT1 when the first faulty
     * read has no sample before it to repeat), at the first faulty read
     * (FIRST), at the start-up's end (READY). */
    enum { LIMIT, LIMIT1, FIRST, READY };
    const unsigned lim = fw_imu_stale_limit(8192.0, 44, 100, 50.0);
    static const struct {
        const char *name;
        int fault;
        uint64_t at;
        double gyro_x;             /* rad/s, the body's rate */
        int stop, exit_code;
        const char *needle;
        int when;                  /* the tick it stops at, enum below */
    } cases[] = {
        {"frozen while walking", IMU_FROZEN, 150, 0.0, FW_STOP_IMU_FROZEN, 9,
         "samples stopped changing", LIMIT},
        {"frozen during the start-up", IMU_FROZEN, 3, 0.0, FW_STOP_IMU_FROZEN,
         9, "samples stopped changing", LIMIT},
        {"all ones while walking", IMU_ONES, 150, 0.0, FW_STOP_IMU_STUCK, 10,
         "reads all ones", FIRST},
        {"all ones from the start", IMU_ONES, 0, 0.0, FW_STOP_IMU_STUCK, 10,
         "reads all ones", FIRST},
        {"brown-out (all zeros) while walking", IMU_BROWN_OUT, 150, 0.0,
         FW_STOP_IMU_STUCK, 10, "reads all zeros after it sampled", FIRST},
        {"never samples (all zeros from the start)", IMU_NEVER_SAMPLES, 0,
         0.0, FW_STOP_IMU_STUCK, 10, "never sampled", LIMIT1},
        {"back at its reset range (2 g at rest)", IMU_RANGE_LOST, 0, 0.0,
         FW_STOP_IMU_IMPLAUSIBLE, 11, "|a| = 2.00 g", READY},
        {"gyro beyond its bias limit (57 deg/s at rest)", IMU_FINE, 0, 1.0,
         FW_STOP_IMU_IMPLAUSIBLE, 11, "gyro x read 57.3 deg/s", READY},
    };
    size_t i;
    (void)state;
    assert_int_equal(lim, 5);       /* the derivation's defaults */
    for (i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        body b;
        int stop;
        uint64_t want, to_stop, to_off;
        memset(&b, 0, sizeof b);
        open_rt("imufault.ini", "[loop]\nmax_ticks = 600\n", &b,
                FW_CLOCK_VIRTUAL);
        assert_int_equal(rt.state.imu_watch.stale_limit, lim);
        b.imu_fault = cases[i].fault;
        b.imu_fault_at = cases[i].at;
        b.gyro[0] = cases[i].gyro_x;
        stop = fw_run(&rt);
        to_stop = b.stopped_at - cases[i].at;
        to_off = rt.state.tick - cases[i].at;
        printf("IMU %s: %s (exit %d) after %llu ticks (%llu ms), PWM off "
               "after %llu ticks: %s\n", cases[i].name, fw_stop_name(stop),
               fw_exit_code(stop), (unsigned long long)to_stop,
               (unsigned long long)to_stop * 20, (unsigned long long)to_off,
               rt.state.stop_text);
        if (stop != cases[i].stop)
            fail_msg("%s: stop %s, want %s: %s", cases[i].name,
                     fw_stop_name(stop), fw_stop_name(cases[i].stop),
                     rt.state.stop_text);
        assert_int_equal(fw_exit_code(stop), cases[i].exit_code);
        assert_non_null(strstr(rt.state.stop_text, cases[i].needle));
        assert_non_null(strstr(rt.state.stop_text, "fix:"));
        want = cases[i].when == LIMIT ? lim : cases[i].when == LIMIT1 ?
               lim + 1 : cases[i].when == FIRST ? 1 : ready;
        assert_int_equal(to_stop, want);
        assert_int_equal(to_off, want + 11);  /* 0.2 s rest hold, then off */
        if (cases[i].at < ready)
            assert_int_equal(rt.stats.decisions, 0);  /* it never walked */
        assert_true(b.saw_rest_after_stop);
        assert_true(all_channels_off());
        fw_close(&rt);
    }
}

/* The frozen-data limit of fw_safety.h's derivation, at the settings the
 * IMU file allows. */
static void test_imu_stale_limit(void **state)
{
    (void)state;
    /* defaults: 4 g, 44 Hz, 100 Hz sampling: p = 1.2e-4, K = 4, the 0.1 s
     * floor: 5 ticks */
    assert_int_equal(fw_imu_stale_limit(8192.0, 44, 100, 50.0), 5);
    /* the quietest: 16 g and 5 Hz */
    assert_int_equal(fw_imu_stale_limit(2048.0, 5, 1000, 50.0), 19);
    /* sampling slower than the loop: 13 ticks a sample, K = 4 */
    assert_int_equal(fw_imu_stale_limit(8192.0, 44, 4, 50.0), 13 * 4);
    /* the floor follows the loop rate: 0.1 s */
    assert_int_equal(fw_imu_stale_limit(16384.0, 260, 1000, 200.0), 20);
    printf("frozen-data limit: defaults %u, 16 g 5 Hz %u, 4 Hz sampling %u "
           "ticks\n", fw_imu_stale_limit(8192.0, 44, 100, 50.0),
           fw_imu_stale_limit(2048.0, 5, 1000, 50.0),
           fw_imu_stale_limit(8192.0, 44, 4, 50.0));
}

/* The watch on its own: zeros before the chip's first sample are the
 * registers' power-on value (frozen data, named zeros), after it a reset;
 * all ones never; any change restarts the count. */
static void test_imu_watch(void **state)
{
    static const int16_t zero[6] = {0, 0, 0, 0, 0, 0};
    static const int16_t ones[6] = {-1, -1, -1, -1, -1, -1};
    int16_t s[6] = {10, -20, 8192, 3, -4, 5};
    char why[512];
    fw_imu_watch w;
    unsigned i;
    (void)state;
    fw_imu_watch_init(&w, 5);
    for (i = 0; i < 5; i++)
        assert_int_equal(fw_imu_watch_read(&w, zero, why, sizeof why),
                         FW_STOP_NONE);
    assert_int_equal(fw_imu_watch_read(&w, zero, why, sizeof why),
                     FW_STOP_IMU_STUCK);
    assert_non_null(strstr(why, "never sampled"));
    fw_imu_watch_init(&w, 5);
    for (i = 0; i < 100; i++) {              /* one count changes: live */
        s[i % 6] ^= 1;
        assert_int_equal(fw_imu_watch_read(&w, s, why, sizeof why),
                         FW_STOP_NONE);
    }
    for (i = 0; i < 4; i++)
        assert_int_equal(fw_imu_watch_read(&w, s, why, sizeof why),
                         FW_STOP_NONE);
    s[5]++;                                  /* a change: counting anew */
    for (i = 0; i < 5; i++)
        assert_int_equal(fw_imu_watch_read(&w, s, why, sizeof why),
                         FW_STOP_NONE);
    assert_int_equal(fw_imu_watch_read(&w, s, why, sizeof why),
                     FW_STOP_IMU_FROZEN);
    fw_imu_watch_init(&w, 5);
    assert_int_equal(fw_imu_watch_read(&w, s, why, sizeof why), FW_STOP_NONE);
    assert_int_equal(fw_imu_watch_read(&w, zero, why, sizeof why),
                     FW_STOP_IMU_STUCK);
    assert_non_null(strstr(why, "after it sampled"));
    fw_imu_watch_init(&w, 5);
    assert_int_equal(fw_imu_watch_read(&w, ones, why, sizeof why),
                     FW_STOP_IMU_STUCK);
    assert_non_null(strstr(why, "all ones"));
}

int fw_test_loop(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_greedy_run),
        cmocka_unit_test(test_tilt_stop),
        cmocka_unit_test(test_tilt_wait_level_resumes),
        cmocka_unit_test(test_imu_failure),
        cmocka_unit_test(test_transient_i2c_error_rides_through),
        cmocka_unit_test(test_pwm_failure),
        cmocka_unit_test(test_signal_stop),
        cmocka_unit_test(test_overrun_stop),
        cmocka_unit_test(test_core_refusal_is_its_own_stop),
        cmocka_unit_test(test_policy_unchanged_when_greedy),
        cmocka_unit_test(test_checkpoint_resume_and_bak),
        cmocka_unit_test(test_episode_limit_ends_the_run),
        cmocka_unit_test(test_exploration_floor),
        cmocka_unit_test(test_bad_policy_refused),
        cmocka_unit_test(test_uncalibrated_servos_refused_on_a_real_bus),
        cmocka_unit_test(test_missing_imu_at_start),
        cmocka_unit_test(test_imu_start_up_refused),
        cmocka_unit_test(test_imu_data_faults),
        cmocka_unit_test(test_imu_stale_limit),
        cmocka_unit_test(test_imu_watch),
    };
    return cmocka_run_group_tests_name("firmware loop and safety", tests, NULL, NULL);
}
