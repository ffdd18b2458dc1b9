/*
 * fuzz_pipe.c - libFuzzer target for the SITL pipe protocol's client
 * (firmware/i2c_pipe.c: the firmware's side of "needsbot-sitl 1"; the
 * peer is sim/sitl/bridge.py), fed the bridge's replies.
 *
 * Input: a first line of operations, one character each (at most
 * FUZZ_PIPE_OPS; others are skipped), then the byte stream the bridge
 * sends, read through a pipe that ends where the input does:
 *   r  i2c_read_reg 0x68 0x3b, 14 bytes (the MPU-6050's burst)
 *   1  i2c_read_u8 0x29 0xc0 (one byte)
 *   m  four messages: W40:00, R68:3, W29:c0, R68:80 (the longest read)
 *   w  i2c_write_reg 0x40 0x06, 64 bytes (the PCA9685's channels)
 *   t  i2c_pipe_tick 20 ms
 *   b  i2c_pipe_bye
 * after i2c_pipe_open's HELLO.
 *
 * Every call must return 0 or a negative errno of the kernel's range
 * (-4095..-1).  The replies are checked against the protocol
 * (i2c_pipe.c's header) line by line, one line per request while the
 * stream works: a call that returned 0 had an "OK" reply, and an XFER's
 * read bytes are exactly the hex the reply holds ("OK", a space, one
 * group per read after one or more spaces, nothing after the last); an errno the bridge sent came as "ERR <1..4095>".  Once
 * the stream fails (out of protocol, end of stream), i2c_pipe_error names
 * the failure and every later call returns it, reading nothing more.
 */
#define _POSIX_C_SOURCE 200809L
#define FUZZ_NAME "fuzz_pipe"
#include "fuzz.h"

#include <fcntl.h>
#include <unistd.h>

#include "i2c.h"

/* Operations per input: enough for a start-up and a few ticks. */
#define FUZZ_PIPE_OPS 32
/* What a pipe holds without a reader (Linux: 64 KiB); longer inputs are
 * skipped (-max_len keeps them far below). */
#define FUZZ_PIPE_MAX 60000
/* Linux's MAX_ERRNO. */
#define ERRNO_MAX 4095

static int null_fd = -1;

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    null_fd = open("/dev/null", O_WRONLY);
    if (null_fd < 0) {
        perror("fuzz_pipe: /dev/null");
        exit(2);
    }
    return 0;
}

/* The reply lines of the input (after the operations line). */
typedef struct lines {
    const uint8_t *p;
    size_t left;
} lines;

/* The next line (without '\n'), or NULL at the end of the input. */
static const uint8_t *next_line(lines *l, size_t *len)
{
    const uint8_t *s = l->p, *nl;
    if (!l->left)
        return NULL;
    nl = memchr(s, '\n', l->left);
    if (!nl) {                   /* unterminated: the firmware never sees it */
        l->left = 0;
        return NULL;
    }
    *len = (size_t)(nl - s);
    l->p = nl + 1;
    l->left -= *len + 1;
    return s;
}

static int hexval(int ch)
{
    if (ch >= '0' && ch <= '9') return ch - '0';
    if (ch >= 'a' && ch <= 'f') return ch - 'a' + 10;
    if (ch >= 'A' && ch <= 'F') return ch - 'A' + 10;
    return -1;
}

/* An "OK" line: "OK" alone or "OK " and the rest. */
static int is_ok(const uint8_t *s, size_t n)
{
    return n >= 2 && s[0] == 'O' && s[1] == 'K' && (n == 2 || s[2] == ' ');
}

/* The errno of an "ERR <decimal>" line, 0 if it is none. */
static int err_of(const uint8_t *s, size_t n)
{
    size_t i;
    long e = 0;
    if (n < 5 || memcmp(s, "ERR ", 4))
        return 0;
    for (i = 4; i < n; i++) {
        if (s[i] < '0' || s[i] > '9' || e > ERRNO_MAX)
            return 0;
        e = e * 10 + (s[i] - '0');
    }
    return e >= 1 && e <= ERRNO_MAX ? (int)e : 0;
}

/* An XFER reply that returned 0: "OK", then per read message spaces and
 * exactly its bytes in hex (bufs[i], lens[i]), then the end. */
static void check_reads(const uint8_t *s, size_t n, uint8_t *const bufs[],
                        const unsigned lens[], unsigned reads)
{
    size_t pos = n > 2 ? 3 : 2;  /* after "OK" and its space */
    unsigned i, j;
    CHECK(is_ok(s, n), "XFER accepted a reply that is not OK");
    for (i = 0; i < reads; i++) {
        while (pos < n && s[pos] == ' ')
            pos++;
        for (j = 0; j < lens[i]; j++) {
            int hi, lo;
            CHECK(pos + 2 <= n, "XFER accepted a short reply");
            hi = hexval(s[pos]);
            lo = hexval(s[pos + 1]);
            CHECK(hi >= 0 && lo >= 0, "XFER accepted a reply that is not hex");
            CHECK(bufs[i][j] == (uint8_t)(hi << 4 | lo),
                  "read %u byte %u: 0x%02x, the reply says 0x%x%x", i, j,
                  bufs[i][j], hi, lo);
            pos += 2;
        }
    }
    CHECK(pos == n, "XFER accepted %zu bytes after the data", n - pos);
}

/* Run operation op; the read buffers and their lengths for the check. */
static int run_op(i2c_bus *bus, int op, uint8_t *bufs[], unsigned lens[],
                  unsigned *reads)
{
    static uint8_t r14[14], r1[1], r3[3], r80[80], w64[64], w1[1] = {0},
                   w2[1] = {0xc0};
    i2c_xfer x[4];
    *reads = 0;
    switch (op) {
    case 'r':
        bufs[0] = r14; lens[0] = sizeof r14; *reads = 1;
        return i2c_read_reg(bus, 0x68, 0x3b, r14, sizeof r14);
    case '1':
        bufs[0] = r1; lens[0] = 1; *reads = 1;
        return i2c_read_u8(bus, 0x29, 0xc0, r1);
    case 'm':
        x[0].addr = 0x40; x[0].flags = 0; x[0].len = 1; x[0].buf = w1;
        x[1].addr = 0x68; x[1].flags = I2C_XFER_READ; x[1].len = 3; x[1].buf = r3;
        x[2].addr = 0x29; x[2].flags = 0; x[2].len = 1; x[2].buf = w2;
        x[3].addr = 0x68; x[3].flags = I2C_XFER_READ; x[3].len = 80; x[3].buf = r80;
        bufs[0] = r3; lens[0] = 3; bufs[1] = r80; lens[1] = 80; *reads = 2;
        return i2c_transfer(bus, x, 4);
    case 'w':
        return i2c_write_reg(bus, 0x40, 0x06, w64, sizeof w64);
    case 't':
        return i2c_pipe_tick(bus, 20000000u);
    case 'b':
        return i2c_pipe_bye(bus, "fuzz\nBYE again");
    default:
        return 1;                /* not an operation */
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const uint8_t *ops_end = memchr(data, '\n', size), *line;
    size_t nops = ops_end ? (size_t)(ops_end - data) : size, i, len;
    lines l;
    i2c_bus bus;
    int fds[2], rc, failed = 0, done = 0;
    ssize_t w;
    if (size > FUZZ_PIPE_MAX)
        return 0;
    l.p = ops_end ? ops_end + 1 : data + size;
    l.left = size - (size_t)(l.p - data);
    CHECK(pipe(fds) == 0, "pipe: %s", strerror(errno));
    w = l.left ? write(fds[1], l.p, l.left) : 0;
    CHECK(w == (ssize_t)l.left, "write: %s", strerror(errno));
    close(fds[1]);

    memset(&bus, 0, sizeof bus);
    rc = i2c_pipe_open(&bus, fds[0], null_fd, 0);
    CHECK(rc <= 0 && rc >= -ERRNO_MAX, "open: %d", rc);
    line = next_line(&l, &len);
    if (rc == 0)
        CHECK(line && len == 18 && !memcmp(line, "OK needsbot-sitl 1", 18),
              "HELLO accepted another reply");
    else if (line && err_of(line, len))
        CHECK(rc == -err_of(line, len) || rc == -EPROTO, "HELLO: %d", rc);
    if (rc < 0) {
        close(fds[0]);
        return 0;
    }
    CHECK(i2c_is_pipe(&bus) && i2c_pipe_error(&bus) == 0, "fresh bus");
    for (i = 0; i < nops && done < FUZZ_PIPE_OPS; i++) {
        uint8_t *bufs[2];
        unsigned lens[2], reads;
        int op = data[i];
        rc = run_op(&bus, op, bufs, lens, &reads);
        if (rc == 1)
            continue;
        done++;
        CHECK(rc <= 0 && rc >= -ERRNO_MAX, "op %c: %d", op, rc);
        if (failed) {
            CHECK(rc == failed && i2c_pipe_error(&bus) == failed,
                  "op %c after the stream failed (%d): %d", op, failed, rc);
            continue;
        }
        if (i2c_pipe_error(&bus)) {
            failed = i2c_pipe_error(&bus);
            CHECK(rc == failed, "op %c: %d, stream failed with %d", op, rc,
                  failed);
            CHECK(failed == -EPROTO || failed == -EPIPE ||
                  failed == -ETIMEDOUT, "stream failure %d", failed);
            continue;
        }
        line = next_line(&l, &len);
        CHECK(line != NULL, "op %c: an answer without a reply line", op);
        if (rc == 0 && (op == 't' || op == 'b'))
            CHECK(is_ok(line, len), "op %c accepted a reply that is not OK",
                  op);
        else if (rc == 0)
            check_reads(line, len, bufs, lens, reads);
        else
            CHECK(rc == -err_of(line, len), "op %c: %d from a reply that "
                  "says %d", op, rc, err_of(line, len));
    }
    i2c_close(&bus);
    close(fds[0]);
    return 0;
}
