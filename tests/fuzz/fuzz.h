/*
 * fuzz.h - what the file and wire harnesses share (tests/fuzz/fuzz_*.c):
 * checks that abort (libFuzzer reports an abort as a crash and saves the
 * input), the input as a stdio stream, a small deterministic generator
 * seeded from the input, and the check of a loader's error message.
 *
 * The harnesses may allocate and do I/O (they are not the core); each
 * loader runs on exactly the input's bytes, through fmemopen, the way it
 * reads a file.
 */
#ifndef FUZZ_H
#define FUZZ_H

#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define CHECK(cond, ...)                                                   \
    do {                                                                   \
        if (!(cond)) {                                                     \
            fprintf(stderr, "%s: check failed: %s (%s:%d): ", FUZZ_NAME,   \
                    #cond, __FILE__, __LINE__);                            \
            fprintf(stderr, __VA_ARGS__);                                  \
            fputc('\n', stderr);                                           \
            abort();                                                       \
        }                                                                  \
    } while (0)

/* libFuzzer's entry points (the harness defines the first, may define the
 * second). */
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerInitialize(int *argc, char ***argv);

/* The name the loaders see for the input (messages must start with it). */
#define FUZZ_FILE "fuzz.ini"

/* data[0..size) as a read-only stream (fmemopen: its bytes, NULs
 * included, then end of file); aborts if it cannot be made. */
static inline FILE *fuzz_stream(const uint8_t *data, size_t size)
{
    /* fmemopen wants a buffer of at least one byte; an empty input reads
     * as end of file at once either way. */
    static char empty[1];
    FILE *f = fmemopen(size ? (void *)data : empty, size ? size : 1, "r");
    CHECK(f != NULL, "fmemopen: %s", strerror(errno));
    if (!size)
        (void)getc(f);
    return f;
}

/* xorshift64, seeded from the input (FNV-1a), so a crash reproduces from
 * the saved file alone. */
static inline uint64_t fuzz_seed(const uint8_t *data, size_t size)
{
    uint64_t h = 1469598103934665603ULL;
    size_t i;
    for (i = 0; i < size; i++)
        h = (h ^ data[i]) * 1099511628211ULL;
    return h | 1u;
}

static inline uint64_t fuzz_next(uint64_t *s)
{
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    return *s;
}

/* Uniform in [lo, hi). */
static inline double fuzz_uniform(uint64_t *s, double lo, double hi)
{
    return lo + (hi - lo) * ((double)(fuzz_next(s) >> 11) * 0x1p-53);
}

/* A loader's return and message: 0, or one of the statuses it documents
 * (-EINVAL bad text, -EIO read error, -ENOMEM), with a message of one
 * line that names the input, inside its buffer. */
static inline void fuzz_check_status(int rc, const char *err, size_t cap)
{
    size_t n = strnlen(err, cap);
    CHECK(rc == 0 || rc == -EINVAL || rc == -EIO || rc == -ENOMEM,
          "status %d", rc);
    CHECK(n < cap, "message not terminated");
    if (rc == 0)
        return;
    CHECK(n > 0, "status %d without a message", rc);
    CHECK(!strncmp(err, FUZZ_FILE, strlen(FUZZ_FILE)),
          "message does not name the file: %s", err);
}

#endif /* FUZZ_H */
