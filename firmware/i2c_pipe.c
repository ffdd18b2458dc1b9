/*
 * i2c_pipe.c - the SITL bus: every I2C transaction goes over a byte stream
 * to a bridge process that emulates the devices from a simulated body.
 *
 * Protocol "needsbot-sitl 1": ASCII lines ending in '\n', one request from
 * the firmware, then exactly one reply from the bridge.  Hex is lowercase
 * or uppercase, two digits per byte.
 *
 *   HELLO needsbot-sitl 1            -> OK needsbot-sitl 1
 *   XFER <n> <m1> ... <mn>           -> OK [<r1> <r2> ...] | ERR <errno>
 *       message mi: W<aa>:<hex bytes>   write, aa = 7-bit address in hex
 *                   R<aa>:<len>         read len (decimal) bytes
 *       reply ri: the hex bytes of each R message, in order
 *       ERR 6 (ENXIO) = no device at that address; ERR 5 (EIO) = bus error
 *   TICK <dt_ns>                     -> OK <sim_time_ns>
 *       advance the simulation by dt_ns (lockstep: the firmware's clock is
 *       the bridge's; nothing moves between ticks)
 *   BYE <reason text>                -> OK   (then the firmware closes)
 *
 * Example: reading the MPU-6050 burst at 0x68
 *   XFER 2 W68:3b R68:14
 *   OK 00100020400009c4ff00010002
 *
 * A reply holds exactly what its request asks for: the XFER's read bytes
 * (one group per R message, each group after one or more spaces, nothing
 * after the last), an ERR's errno in decimal, 1..4095.  Anything else is
 * out of protocol (-EPROTO).
 *
 * A reply must start arriving within the bus's timeout (I2C_PIPE_TIMEOUT_MS,
 * i2c_pipe_set_timeout): a bridge that stops answering without closing the
 * stream fails the call with -ETIMEDOUT instead of blocking the loop for
 * ever.  After a timeout, an end of stream or a reply that breaks the
 * protocol the stream is out of step (a late reply would answer the next
 * request), so the bus stays failed: every later call returns that same
 * error at once (i2c_pipe_error).
 */
#include "i2c.h"

#include <errno.h>
#include <limits.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

/* Longest line: XFER + 4 messages of 80 bytes as hex + separators. */
#define PIPE_LINE_MAX 1024
/* Largest errno an ERR reply may carry: Linux's MAX_ERRNO. */
#define PIPE_ERRNO_MAX 4095

typedef struct pipe_ctx {
    int rfd, wfd, own;
    unsigned timeout_ms;  /* a reply's wait; 0 = for ever */
    int failed;           /* 0, or the negative errno that broke the stream */
    char rbuf[PIPE_LINE_MAX];
    size_t rlen;        /* bytes buffered in rbuf */
} pipe_ctx;

static long elapsed_ms(const struct timespec *t0)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (long)(t.tv_sec - t0->tv_sec) * 1000L +
           (t.tv_nsec - t0->tv_nsec) / 1000000L;
}

/* Wait until rfd has bytes (or end of stream, or an error: the read that
 * follows tells which) for at most timeout_ms, signals included.  0 or
 * -ETIMEDOUT or a negative errno of poll. */
static int wait_readable(pipe_ctx *c)
{
    struct timespec t0;
    long left = (long)c->timeout_ms;
    if (c->timeout_ms == 0)
        return 0;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (;;) {
        struct pollfd p;
        int n;
        p.fd = c->rfd;
        p.events = POLLIN;
        p.revents = 0;
        n = poll(&p, 1, (int)left);
        if (n > 0)
            return 0;
        if (n == 0)
            return -ETIMEDOUT;
        if (errno != EINTR)
            return -errno;
        left = (long)c->timeout_ms - elapsed_ms(&t0);
        if (left <= 0)
            return -ETIMEDOUT;
    }
}

static int pipe_send(pipe_ctx *c, const char *line, size_t n)
{
    while (n) {
        ssize_t w = write(c->wfd, line, n);
        if (w < 0) {
            if (errno == EINTR)
                continue;
            return -errno;
        }
        line += w;
        n -= (size_t)w;
    }
    return 0;
}

/* Read one reply line into out (without '\n'); 0 or negative errno. */
static int pipe_recv(pipe_ctx *c, char *out, size_t cap)
{
    for (;;) {
        char *nl = memchr(c->rbuf, '\n', c->rlen);
        ssize_t r;
        if (nl) {
            size_t n = (size_t)(nl - c->rbuf);
            /* A NUL would end the line early for the parsing below, the
             * rest of it unseen: no line of the protocol holds one. */
            if (n >= cap || memchr(c->rbuf, 0, n))
                return -EPROTO;
            memcpy(out, c->rbuf, n);
            out[n] = 0;
            memmove(c->rbuf, nl + 1, c->rlen - n - 1);
            c->rlen -= n + 1;
            return 0;
        }
        if (c->rlen == sizeof c->rbuf)
            return -EPROTO; /* line too long */
        if ((r = wait_readable(c)) < 0)
            return (int)r;
        r = read(c->rfd, c->rbuf + c->rlen, sizeof c->rbuf - c->rlen);
        if (r < 0) {
            if (errno == EINTR)
                continue;
            return -errno;
        }
        if (r == 0)
            return -EPIPE; /* bridge went away */
        c->rlen += (size_t)r;
    }
}

static int hexval(int ch)
{
    if (ch >= '0' && ch <= '9') return ch - '0';
    if (ch >= 'a' && ch <= 'f') return ch - 'a' + 10;
    if (ch >= 'A' && ch <= 'F') return ch - 'A' + 10;
    return -1;
}

/* Send line, read the reply; if it starts with "OK", *rest points after
 * "OK" (and a space).  ERR n -> -n (the bridge's answer: the stream is
 * fine).  0 or negative errno; a failure of the stream itself (write or
 * read error, end of stream, timeout, a reply that is neither) is kept in
 * c->failed and returned by every later call. */
static int pipe_call(pipe_ctx *c, const char *line, size_t n, char *reply,
                     size_t cap, const char **rest)
{
    int rc;
    if (c->failed)
        return c->failed;
    rc = pipe_send(c, line, n);
    if (rc == 0)
        rc = pipe_recv(c, reply, cap);
    if (rc < 0)
        return c->failed = rc;
    if (strncmp(reply, "OK", 2) == 0 && (reply[2] == 0 || reply[2] == ' ')) {
        *rest = reply[2] ? reply + 3 : reply + 2;
        return 0;
    }
    if (strncmp(reply, "ERR ", 4) == 0) {
        /* A decimal errno the kernel could give (1..4095: the range
         * Linux keeps for them); anything else is out of protocol. */
        const char *d = reply + 4;
        int e = 0;
        while (*d >= '0' && *d <= '9' && e <= PIPE_ERRNO_MAX)
            e = e * 10 + (*d++ - '0');
        if (d > reply + 4 && *d == 0 && e >= 1 && e <= PIPE_ERRNO_MAX)
            return -e;
    }
    return c->failed = -EPROTO;
}

static int pipe_transfer(void *ctx, i2c_xfer *msgs, unsigned n)
{
    pipe_ctx *c = ctx;
    char line[PIPE_LINE_MAX], reply[PIPE_LINE_MAX];
    const char *p;
    size_t pos;
    unsigned i, j;
    int rc;
    pos = (size_t)snprintf(line, sizeof line, "XFER %u", n);
    for (i = 0; i < n; i++) {
        if (msgs[i].flags & I2C_XFER_READ) {
            pos += (size_t)snprintf(line + pos, sizeof line - pos, " R%02x:%u",
                                    msgs[i].addr, msgs[i].len);
        } else {
            pos += (size_t)snprintf(line + pos, sizeof line - pos, " W%02x:",
                                    msgs[i].addr);
            for (j = 0; j < msgs[i].len; j++)
                pos += (size_t)snprintf(line + pos, sizeof line - pos, "%02x",
                                        msgs[i].buf[j]);
        }
    }
    line[pos++] = '\n';
    rc = pipe_call(c, line, pos, reply, sizeof reply, &p);
    if (rc < 0)
        return rc;
    for (i = 0; i < n; i++) {
        if (!(msgs[i].flags & I2C_XFER_READ))
            continue;
        while (*p == ' ')
            p++;
        for (j = 0; j < msgs[i].len; j++) {
            int hi = hexval(p[0]), lo = hi < 0 ? -1 : hexval(p[1]);
            if (hi < 0 || lo < 0)
                return c->failed = -EPROTO; /* short or malformed data */
            msgs[i].buf[j] = (uint8_t)(hi << 4 | lo);
            p += 2;
        }
    }
    /* Exactly the bytes asked for: more is a reply to another request. */
    if (*p)
        return c->failed = -EPROTO;
    return 0;
}

static void pipe_close(void *ctx)
{
    pipe_ctx *c = ctx;
    if (!c)
        return;
    if (c->own) {
        close(c->rfd);
        if (c->wfd != c->rfd)
            close(c->wfd);
    }
    free(c);
}

/* The bridge's device models are ready at once and the simulated world
 * moves only on TICK: nothing to wait for. */
static int pipe_delay(void *ctx, uint32_t us)
{
    (void)ctx;
    (void)us;
    return 0;
}

static const i2c_bus_ops pipe_ops = {pipe_transfer, pipe_close, pipe_delay};

int i2c_pipe_open(i2c_bus *bus, int rfd, int wfd, int own_fds)
{
    static const char hello[] = "HELLO needsbot-sitl 1\n";
    char reply[PIPE_LINE_MAX];
    const char *rest;
    pipe_ctx *c;
    int rc;
    if (!bus || rfd < 0 || wfd < 0)
        return -EINVAL;
    c = calloc(1, sizeof *c);
    if (!c)
        return -ENOMEM;
    c->rfd = rfd;
    c->wfd = wfd;
    c->own = own_fds;
    c->timeout_ms = I2C_PIPE_TIMEOUT_MS;
    rc = pipe_call(c, hello, sizeof hello - 1, reply, sizeof reply, &rest);
    if (rc == 0 && strcmp(rest, "needsbot-sitl 1") != 0)
        rc = -EPROTO;
    if (rc < 0) {
        pipe_close(c);
        return rc;
    }
    memset(bus, 0, sizeof *bus);
    bus->ops = &pipe_ops;
    bus->ctx = c;
    snprintf(bus->name, sizeof bus->name, "sitl-pipe");
    return 0;
}

int i2c_pipe_connect(i2c_bus *bus, const char *path)
{
    struct sockaddr_un sa;
    int fd, rc;
    if (!path || strlen(path) >= sizeof sa.sun_path)
        return -EINVAL;
    fd = socket(AF_UNIX, SOCK_STREAM, 0);
    if (fd < 0)
        return -errno;
    memset(&sa, 0, sizeof sa);
    sa.sun_family = AF_UNIX;
    strcpy(sa.sun_path, path);
    if (connect(fd, (struct sockaddr *)&sa, sizeof sa) < 0) {
        rc = -errno;
        close(fd);
        return rc;
    }
    rc = i2c_pipe_open(bus, fd, fd, 1);
    if (rc < 0)
        return rc;
    /* The end of a long path says more than its start. */
    snprintf(bus->name, sizeof bus->name, "sitl-unix:%s%s",
             strlen(path) > 50 ? "..." : "",
             path + (strlen(path) > 50 ? strlen(path) - 50 : 0));
    return 0;
}

int i2c_is_pipe(const i2c_bus *bus)
{
    return bus && bus->ops == &pipe_ops;
}

int i2c_pipe_set_timeout(i2c_bus *bus, unsigned timeout_ms)
{
    if (!i2c_is_pipe(bus) || timeout_ms > INT_MAX)
        return -EINVAL;
    ((pipe_ctx *)bus->ctx)->timeout_ms = timeout_ms;
    return 0;
}

unsigned i2c_pipe_timeout(const i2c_bus *bus)
{
    return i2c_is_pipe(bus) ? ((const pipe_ctx *)bus->ctx)->timeout_ms : 0;
}

int i2c_pipe_error(const i2c_bus *bus)
{
    return i2c_is_pipe(bus) ? ((const pipe_ctx *)bus->ctx)->failed : 0;
}

int i2c_pipe_tick(i2c_bus *bus, uint64_t dt_ns)
{
    char line[64], reply[PIPE_LINE_MAX];
    const char *rest;
    int n;
    if (!i2c_is_pipe(bus))
        return -EINVAL;
    n = snprintf(line, sizeof line, "TICK %llu\n", (unsigned long long)dt_ns);
    return pipe_call(bus->ctx, line, (size_t)n, reply, sizeof reply, &rest);
}

int i2c_pipe_bye(i2c_bus *bus, const char *reason)
{
    char line[256], reply[PIPE_LINE_MAX];
    const char *rest;
    int n;
    size_t i;
    if (!i2c_is_pipe(bus))
        return -EINVAL;
    n = snprintf(line, sizeof line - 1, "BYE %s", reason ? reason : "");
    if (n < 0 || n >= (int)sizeof line - 1)
        n = (int)sizeof line - 2;
    for (i = 4; i < (size_t)n; i++)
        if (line[i] == '\n' || line[i] == '\r')
            line[i] = ' ';
    line[n++] = '\n';
    return pipe_call(bus->ctx, line, (size_t)n, reply, sizeof reply, &rest);
}
