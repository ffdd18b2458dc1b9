/*
 * gen_corpus.c - writes the fuzzer's seed policies: real encodings of small
 * trained agents of both kinds, saved at an episode boundary and in the
 * middle of a behaviour, so every branch of the decoder starts from valid
 * bytes.  Run by `make fuzz-corpus` (output committed in tests/fuzz/corpus/policy/);
 * `make test-fuzz` never regenerates it.
 *
 *   gen_corpus OUTDIR
 *
 * Sizes are kept small (tiny tables and libraries) so the whole corpus
 * stays a few KB and each execution is fast.
 */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "nl.h"

typedef struct outfile {
    FILE *f;
} outfile;

static int file_write(void *ctx, const void *data, size_t n)
{
    return fwrite(data, 1, n, ((outfile *)ctx)->f) == n ? NL_OK : NL_EIO;
}

/* Encode agent (of kind) into OUTDIR/name; exits on any failure. */
static void save(const char *dir, const char *name, uint32_t kind,
                 const void *agent)
{
    char path[4096];
    outfile o;

    snprintf(path, sizeof path, "%s/%s", dir, name);
    o.f = fopen(path, "wb");
    if (o.f == NULL) {
        perror(path);
        exit(1);
    }
    if (nl_policy_encode(kind, agent, file_write, &o) != NL_OK ||
        fclose(o.f) != 0) {
        fprintf(stderr, "gen_corpus: cannot write %s\n", path);
        exit(1);
    }
}

/* Caller storage for an agent; exits on failure (a generator, not the core). */
static void *block(size_t size)
{
    void *m = size > 0u ? malloc(size) : NULL;

    if (m == NULL) {
        fprintf(stderr, "gen_corpus: no memory for %zu bytes\n", size);
        exit(1);
    }
    return m;
}

/* A toy walk: x[0] (basic) drifts with the primitive, x[1..] grow slowly;
 * the state key is x binned.  One step; returns 1 when the episode ends. */
static int needs_step(nl_agent *a, uint32_t levels, double *x, int t)
{
    int32_t bins[NL_MAX_LEVELS];
    uint32_t n;
    int32_t prim;

    for (n = 0; n < levels; n++)
        bins[n] = (int32_t)(x[n] * 4.0);
    prim = nl_act(a, nl_state_key(bins, levels), x);
    if (prim < 0) {
        fprintf(stderr, "gen_corpus: nl_act: %s\n", nl_strerror(prim));
        exit(1);
    }
    x[0] += ((double)prim - 1.0) * 0.1;
    for (n = 1; n < levels; n++)
        x[n] += prim == 2 ? 0.05 : 0.0;
    return x[0] < 0.0 || x[0] > 1.0 || t >= 25;
}

/* Needs agent with K levels, P primitives, trained `episodes` episodes; if
 * mid_steps > 0 it is saved after that many steps of one more episode. */
static void gen_needs(const char *dir, const char *name, uint32_t levels,
                      uint32_t prims, int episodes, int mid_steps)
{
    nl_params p;
    nl_agent *a;
    void *mem;
    double x[NL_MAX_LEVELS];
    uint32_t n;
    int e, t;

    nl_params_default(&p, prims, 40);
    p.levels = levels;
    for (n = 0; n < levels; n++)
        p.L[n] = 1.0;
    p.len_max = 6;
    p.library_capacity = 12;
    p.table_capacity = 48;
    mem = block(nl_agent_size(&p));
    if (nl_agent_init(mem, nl_agent_size(&p), &p, 7u + levels, &a) != NL_OK) {
        fprintf(stderr, "gen_corpus: nl_agent_init failed\n");
        exit(1);
    }
    for (e = 0; e <= episodes; e++) {
        int last = e == episodes;
        if (last && mid_steps <= 0)
            break;
        for (n = 0; n < levels; n++)
            x[n] = n == 0 ? 0.3 + 0.1 * (e % 4) : 0.0;
        nl_begin_episode(a);
        for (t = 0; last ? t < mid_steps : !needs_step(a, levels, x, t); t++)
            if (last)
                needs_step(a, levels, x, t);
        if (!last)
            nl_end_episode(a, 0, x, x[0] < 0.0 || x[0] > 1.0);
    }
    save(dir, name, NL_KIND_NEEDS, a);
    free(mem);
}

/* Q agent with n actions, trained `episodes` episodes of 12 steps; if mid
 * is set it is saved inside one more episode. */
static void gen_ql(const char *dir, const char *name, uint32_t actions,
                   int episodes, int mid)
{
    nl_ql_params p;
    nl_ql *q;
    void *mem;
    int e, t;

    nl_ql_params_default(&p, actions, 30);
    p.table_capacity = 40;
    mem = block(nl_ql_size(&p));
    if (nl_ql_init(mem, nl_ql_size(&p), &p, 5, &q) != NL_OK) {
        fprintf(stderr, "gen_corpus: nl_ql_init failed\n");
        exit(1);
    }
    for (e = 0; e < episodes + (mid ? 1 : 0); e++) {
        uint64_t s = 0;
        nl_ql_begin_episode(q);
        for (t = 0; t < 12; t++) {
            int32_t act = nl_ql_act(q, s, -0.1);
            if (act < 0) {
                fprintf(stderr, "gen_corpus: nl_ql_act: %s\n", nl_strerror(act));
                exit(1);
            }
            s = (s * 3u + (uint64_t)act) % 9u;
            if (mid && e == episodes && t == 5)
                break;
        }
        if (!(mid && e == episodes))
            nl_ql_end_episode(q, s, s == 8u ? 1.0 : -1.0, 1);
    }
    save(dir, name, NL_KIND_QL, q);
    free(mem);
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: gen_corpus OUTDIR\n");
        return 2;
    }
    gen_needs(argv[1], "needs-k2-end.nbp", 2, 3, 12, 0);
    gen_needs(argv[1], "needs-k2-mid.nbp", 2, 3, 12, 4);
    gen_needs(argv[1], "needs-k3-mid.nbp", 3, 4, 8, 3);
    gen_needs(argv[1], "needs-k1-fresh.nbp", 1, 2, 0, 0);
    gen_ql(argv[1], "ql-end.nbp", 3, 8, 0);
    gen_ql(argv[1], "ql-mid.nbp", 4, 6, 1);
    return 0;
}
