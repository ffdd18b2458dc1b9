/*
 * test_pipe.c - the SITL bus protocol, end to end: a thread speaks
 * the bridge's side (documented in firmware/i2c_pipe.c) in front of an
 * emulated register map, and the real drivers run over the pipe.
 */
#include "fw_test.h"

#include <ctype.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <pthread.h>
#include <unistd.h>

#include "fw_loop.h"
#include "i2c_emu.h"
#include "mpu.h"
#include "pca9685.h"

/* Bridge modes: answer everything; answer HELLO with a wrong version;
 * answer HELLO, then go silent (read on, never answer, never close: a
 * hung bridge); answer until the first TICK, then go silent; answer the
 * first TICK too, then go silent (the next request is an IMU read). */
enum { SERVE_ALL = 0, SERVE_BAD_VERSION, SERVE_SILENT_AFTER_HELLO,
       SERVE_SILENT_AT_TICK, SERVE_SILENT_AFTER_TICK };

/* The bridge side, in C, for this test only (the real one is
 * sim/sitl/bridge.py), until the firmware closes the stream. */
static void serve(int fd, int mode)
{

    FILE *in = fdopen(fd, "r"), *out = fdopen(dup(fd), "w");
    char line[2048];
    i2c_emu e;
    i2c_bus bus;
    unsigned long long t = 0;
    int silent = 0;
    i2c_emu_init(&e);
    i2c_emu_add(&e, I2C_EMU_PCA9685, 0x40);
    /* resets at once, as sim/sitl/bridge.py's model does: the pipe bus
     * has no time between ticks (i2c_delay_us returns at once) */
    i2c_emu_add_mpu(&e, 0x68, 0x70)->reset_us = 0;   /* an MPU-6500 */
    i2c_emu_bus(&e, &bus);
    while (fgets(line, sizeof line, in)) {
        if (mode == SERVE_SILENT_AT_TICK && !strncmp(line, "TICK ", 5))
            silent = 1;
        if (silent)
            continue;
        if (mode == SERVE_SILENT_AFTER_TICK && !strncmp(line, "TICK ", 5))
            silent = 1;         /* after answering this one, below */
        if (!strncmp(line, "HELLO", 5)) {
            fprintf(out, mode == SERVE_BAD_VERSION ? "OK needsbot-sitl 9\n"
                                                   : "OK needsbot-sitl 1\n");
            silent = mode == SERVE_SILENT_AFTER_HELLO;
        } else if (!strncmp(line, "TICK ", 5)) {
            t += strtoull(line + 5, NULL, 10);
            fprintf(out, "OK %llu\n", t);
        } else if (!strncmp(line, "BYE", 3)) {
            fprintf(out, "OK\n");
            fflush(out);
            break;
        } else if (!strncmp(line, "XFER ", 5)) {
            uint8_t bufs[4][80];
            i2c_xfer x[4];
            unsigned n, i, j;
            char *p = line + 5, *q;
            int rc;
            n = (unsigned)strtoul(p, &q, 10);
            for (i = 0; i < n && i < 4; i++) {
                unsigned addr;
                p = q + 1;
                x[i].buf = bufs[i];
                sscanf(p + 1, "%2x", &addr);
                x[i].addr = (uint16_t)addr;
                if (*p == 'R') {
                    x[i].flags = I2C_XFER_READ;
                    x[i].len = (uint16_t)strtoul(p + 4, &q, 10);
                } else {
                    x[i].flags = 0;
                    p += 4;
                    for (j = 0; isxdigit((unsigned char)p[2 * j]); j++) {
                        unsigned v;
                        sscanf(p + 2 * j, "%2x", &v);
                        bufs[i][j] = (uint8_t)v;
                    }
                    x[i].len = (uint16_t)j;
                    q = p + 2 * j;
                }
            }
            rc = i2c_transfer(&bus, x, n);
            if (rc < 0) {
                fprintf(out, "ERR %d\n", -rc);
            } else {
                fprintf(out, "OK");
                for (i = 0; i < n; i++) {
                    if (!(x[i].flags & I2C_XFER_READ))
                        continue;
                    fputc(' ', out);
                    for (j = 0; j < x[i].len; j++)
                        fprintf(out, "%02x", x[i].buf[j]);
                }
                fputc('\n', out);
            }
        } else {
            fprintf(out, "ERR 22\n");
        }
        fflush(out);
    }
    fclose(in);
    fclose(out);
}

typedef struct bridge { int fd, mode, listen_fd; pthread_t th; } bridge;

static void *serve_thread(void *arg)
{
    bridge *b = arg;
    serve(b->fd, b->mode);
    return NULL;
}

/* A bridge listening on a UNIX socket (as sim/sitl/bridge.py does): one
 * connection, served. */
static void *accept_thread(void *arg)
{
    bridge *b = arg;
    int fd = accept(b->listen_fd, NULL, NULL);
    if (fd >= 0)
        serve(fd, b->mode);
    return NULL;
}

static bridge bridges[2];

static bridge *start_bridge(int *fd, int mode, int slot)
{
    int sv[2];
    bridge *b = &bridges[slot];
    assert_int_equal(socketpair(AF_UNIX, SOCK_STREAM, 0, sv), 0);
    b->fd = sv[1];
    b->mode = mode;
    assert_int_equal(pthread_create(&b->th, NULL, serve_thread, b), 0);
    *fd = sv[0];
    return b;
}

static void test_pipe_drivers(void **state)
{
    i2c_bus bus;
    pca9685 p;
    mpu m;
    nl_imu_cfg c;
    int16_t counts[6];
    uint8_t v;
    int fd;
    bridge *b = start_bridge(&fd, SERVE_ALL, 0);
    (void)state;
    assert_int_equal(i2c_pipe_open(&bus, fd, fd, 1), 0);
    assert_true(i2c_is_pipe(&bus));
    assert_int_equal(pca9685_init(&p, &bus, 0x40, 25e6, 50.0), 0);
    assert_int_equal(i2c_read_u8(&bus, 0x40, PCA9685_REG_PRE_SCALE, &v), 0);
    assert_int_equal(v, 121);
    assert_int_equal(pca9685_set_pulse_us(&p, 3, 1500.0), 0);
    assert_int_equal(i2c_read_u8(&bus, 0x40, PCA9685_REG_LED0_ON_L + 14, &v), 0);
    assert_int_equal(v, 0x33);                       /* OFF_L of 307 */
    nl_imu_cfg_default(&c);
    assert_int_equal(mpu_init(&m, &bus, &c), 0);
    assert_int_equal(m.type, NL_IMU_TYPE_MPU6500);
    assert_int_equal(mpu_read(&m, counts), 0);       /* 14 bytes as hex */
    assert_int_equal(i2c_read_u8(&bus, 0x55, 0, &v), -ENXIO);  /* no device */
    assert_int_equal(i2c_pipe_tick(&bus, 20000000), 0);
    assert_int_equal(i2c_pipe_bye(&bus, "test done\nwith a newline"), 0);
    i2c_close(&bus);
    assert_int_equal(pthread_join(b->th, NULL), 0);
}

static void test_pipe_version_and_eof(void **state)
{
    i2c_bus bus;
    uint8_t v;
    int fd;
    bridge *b = start_bridge(&fd, SERVE_BAD_VERSION, 0);
    (void)state;
    assert_int_equal(i2c_pipe_open(&bus, fd, fd, 1), -EPROTO);  /* closes fd */
    pthread_join(b->th, NULL);
    /* a bridge that goes away: an error, not a hang */
    b = start_bridge(&fd, SERVE_ALL, 1);
    assert_int_equal(i2c_pipe_open(&bus, fd, fd, 1), 0);
    assert_int_equal(i2c_pipe_bye(&bus, "bye"), 0);
    pthread_join(b->th, NULL);
    assert_true(i2c_read_u8(&bus, 0x40, 0, &v) < 0);
    i2c_close(&bus);
}

/* A bridge that answers HELLO and then goes silent without closing: the
 * call fails with -ETIMEDOUT after the bus's timeout instead of blocking
 * for ever, and the bus stays failed (the stream is out of step). */
static void test_pipe_silent_bridge_times_out(void **state)
{
    i2c_bus bus;
    uint8_t v;
    int fd;
    bridge *b = start_bridge(&fd, SERVE_SILENT_AFTER_HELLO, 0);
    (void)state;
    assert_int_equal(i2c_pipe_open(&bus, fd, fd, 1), 0);
    assert_int_equal(i2c_pipe_timeout(&bus), I2C_PIPE_TIMEOUT_MS);
    assert_true(I2C_PIPE_TIMEOUT_MS >= 1000u && I2C_PIPE_TIMEOUT_MS <= 10000u);
    /* a short wait here: the outcome does not depend on it (the peer
     * never answers), only the test's run time does */
    assert_int_equal(i2c_pipe_set_timeout(&bus, 20), 0);
    assert_int_equal(i2c_pipe_error(&bus), 0);
    assert_int_equal(i2c_read_u8(&bus, 0x68, 0x75, &v), -ETIMEDOUT);
    assert_int_equal(i2c_pipe_error(&bus), -ETIMEDOUT);
    /* every later call fails at once with the same error */
    assert_int_equal(i2c_pipe_tick(&bus, 20000000), -ETIMEDOUT);
    assert_int_equal(i2c_pipe_bye(&bus, "bye"), -ETIMEDOUT);
    assert_int_equal(i2c_pipe_set_timeout(&bus, (unsigned)-1), -EINVAL);
    i2c_close(&bus);                    /* the bridge sees the end, exits */
    assert_int_equal(pthread_join(b->th, NULL), 0);
}

/* One read of 2 bytes on a bus whose bridge sends `replies` (after its
 * HELLO answer) and then closes: what the read returns, and the bus's
 * stream error after it (the firmware's requests go to /dev/null). */
static int read_with_replies(const char *replies, size_t n, int *stream_err,
                             int *next)
{
    i2c_bus bus;
    uint8_t v[2];
    int fds[2], out = open("/dev/null", O_WRONLY), rc;
    static const char hello[] = "OK needsbot-sitl 1\n";
    assert_true(out >= 0);
    assert_int_equal(pipe(fds), 0);
    assert_int_equal(write(fds[1], hello, sizeof hello - 1), sizeof hello - 1);
    assert_int_equal(write(fds[1], replies, n), (ssize_t)n);
    close(fds[1]);
    assert_int_equal(i2c_pipe_open(&bus, fds[0], out, 0), 0);
    rc = i2c_read_reg(&bus, 0x68, 0x3b, v, sizeof v);
    *stream_err = i2c_pipe_error(&bus);
    *next = i2c_read_reg(&bus, 0x68, 0x3b, v, sizeof v);
    i2c_close(&bus);
    close(fds[0]);
    close(out);
    return rc;
}

/* Replies out of protocol (found by the pipe fuzzer, tests/fuzz/
 * fuzz_pipe.c): each fails the stream with -EPROTO, and the next call
 * returns the same at once (it would read the reply meant for another
 * request).  An errno the bridge sends is returned as it is. */
static void test_pipe_out_of_protocol_replies(void **state)
{
    static const struct {
        const char *text;
        size_t n;
        int rc, failed;
    } cases[] = {
        /* atoi overflowed: -1215752191 came back as an "errno" */
        {"ERR 99999999999\nOK 0102\n", 24, -EPROTO, -EPROTO},
        {"ERR 0\nOK 0102\n", 14, -EPROTO, -EPROTO},
        {"ERR -5\nOK 0102\n", 15, -EPROTO, -EPROTO},
        /* more bytes than asked: accepted before */
        {"OK 0102 ff\nOK 0102\n", 19, -EPROTO, -EPROTO},
        /* a NUL hid the rest of the line */
        {"OK 0102\0ff\nOK 0102\n", 19, -EPROTO, -EPROTO},
        /* malformed data: the stream stayed up, out of step, before */
        {"OK 01zz\nOK 0102\n", 16, -EPROTO, -EPROTO},
        /* the bridge's own answers */
        {"ERR 6\nOK 0102\n", 14, -ENXIO, 0},
        {"OK 0102\nOK 0102\n", 16, 0, 0},
    };
    size_t i;
    (void)state;
    for (i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        int err, next, rc = read_with_replies(cases[i].text, cases[i].n,
                                              &err, &next);
        if (rc != cases[i].rc || err != cases[i].failed ||
            next != (cases[i].failed ? cases[i].failed : 0))
            fail_msg("case %zu: read %d (expected %d), stream %d (expected "
                     "%d), next read %d", i, rc, cases[i].rc, err,
                     cases[i].failed, next);
    }
}

/* Test hook: counts the ticks run. */
static void sitl_tick_hook(fw_runtime *r, void *user)
{
    (void)r;
    ++*(int *)user;
}

/* The loop on a bridge that answers the start-up, then goes silent at the
 * first TICK (mode SERVE_SILENT_AT_TICK) or at the first IMU read after it
 * (SERVE_SILENT_AFTER_TICK): it stops with the bridge stop reason (not an
 * IMU failure), a message that names the bridge and the fix, exit 7. */
static void run_loop_on_silent_bridge(int mode, int ticks_expected)
{
    static fw_runtime rt;
    struct sockaddr_un sa;
    fw_config c;
    char spec[200], err[1024] = "";
    const char *sock = fw_test_path("silent.sock");
    int lfd, ticks = 0;
    bridge *b = &bridges[0];
    assert_true(strlen(sock) < sizeof sa.sun_path);
    unlink(sock);
    lfd = socket(AF_UNIX, SOCK_STREAM, 0);
    assert_true(lfd >= 0);
    memset(&sa, 0, sizeof sa);
    sa.sun_family = AF_UNIX;
    strcpy(sa.sun_path, sock);
    assert_int_equal(bind(lfd, (struct sockaddr *)&sa, sizeof sa), 0);
    assert_int_equal(listen(lfd, 1), 0);
    snprintf(spec, sizeof spec, "[bus]\ni2c = unix:%s\n", sock);
    fw_test_load_config(&c, fw_test_setup("silent.ini", spec));
    b->fd = -1;
    b->mode = mode;
    b->listen_fd = lfd;
    assert_int_equal(pthread_create(&b->th, NULL, accept_thread, b), 0);
    if (fw_open(&rt, &c, FW_CLOCK_VIRTUAL, NULL, err, sizeof err) != 0)
        fail_msg("fw_open: %s", err);
    assert_int_equal(rt.cfg.clock_mode, FW_CLOCK_SITL);
    assert_int_equal(i2c_pipe_set_timeout(&rt.dev.bus.bus, 20), 0);
    rt.test.tick_hook = sitl_tick_hook;
    rt.test.hook_user = &ticks;
    assert_int_equal(fw_run(&rt), FW_STOP_BRIDGE);
    assert_int_equal(fw_exit_code(FW_STOP_BRIDGE), 7);
    assert_int_equal(ticks, ticks_expected);
    printf("stop: %s\n", rt.state.stop_text);
    assert_non_null(strstr(rt.state.stop_text, "the bridge on sitl-unix:"));
    assert_non_null(strstr(rt.state.stop_text, "silent.sock did not answer within "
                                         "0.02 s"));
    assert_non_null(strstr(rt.state.stop_text, "fix:"));
    fw_close(&rt);
    assert_int_equal(pthread_join(b->th, NULL), 0);
    close(lfd);
    unlink(sock);
}

static void test_loop_stops_on_silent_bridge(void **state)
{
    (void)state;
    run_loop_on_silent_bridge(SERVE_SILENT_AT_TICK, 0);
    run_loop_on_silent_bridge(SERVE_SILENT_AFTER_TICK, 1);
}

int fw_test_pipe(void)
{
    /* qemu-user on this project's CI machine hangs in any second thread or
     * forked child (even a bare pthread_create), so the cross runs leave
     * this group out; the protocol is plain text, the same on every arch,
     * and the host run checks it. */
    if (getenv("NEEDSBOT_QEMU")) {
        printf("SKIP: firmware SITL pipe bus group under qemu-user (threads "
               "and fork hang there); checked by the host run\n");
        return 0;
    }
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pipe_drivers),
        cmocka_unit_test(test_pipe_version_and_eof),
        cmocka_unit_test(test_pipe_silent_bridge_times_out),
        cmocka_unit_test(test_pipe_out_of_protocol_replies),
        cmocka_unit_test(test_loop_stops_on_silent_bridge),
    };
    return cmocka_run_group_tests_name("firmware SITL pipe bus", tests, NULL, NULL);
}
