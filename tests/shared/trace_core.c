/*
 * trace_core.c - a fixed-seed decision trace of the core, printed with %a
 * so every bit shows.  `make test-core-trace` runs it on x86-64, aarch64
 * and armhf (qemu-user) and fails unless the three outputs are identical.
 *
 * Contents: nl_exp / nl_wave / needs on a grid; 3000+ needs-agent
 * decisions on a scripted task (inputs a pure function of the previous
 * primitives, integer arithmetic only); Q-learning actions and values; the
 * CRC of both encoded policies.
 */
#include <stdio.h>

#include "nl.h"

/* Storage for the agents (static: the trace itself must not allocate
 * differently per target; 8 MB covers both configurations). */
static unsigned char block_a[1u << 22];
static unsigned char block_q[1u << 20];

typedef struct crc_ctx {
    uint32_t bytes;
    unsigned char buf[1u << 22];
} crc_ctx;
static crc_ctx enc;

static int to_buf(void *ctx, const void *data, size_t n)
{
    crc_ctx *c = (crc_ctx *)ctx;
    const unsigned char *p = (const unsigned char *)data;
    size_t i;

    if (c->bytes + n > sizeof c->buf)
        return NL_EIO;
    for (i = 0; i < n; i++)
        c->buf[c->bytes + i] = p[i];
    c->bytes += (uint32_t)n;
    return NL_OK;
}

static void grid(void)
{
    double L[2] = { 1.0, 1.5 };
    int i, j;

    for (i = -40; i <= 40; i++) {
        double z = i * 17.77;
        printf("exp %a %a\n", z, nl_exp(z));
    }
    for (i = 0; i <= 64; i++) {
        double x = 1.5 * i / 64.0;
        printf("wave %a %a %a\n", x, nl_wave(x, 1.0, 10.0), nl_wave(x, 1.5, 10.0));
    }
    for (i = 0; i <= 10; i++)
        for (j = 0; j <= 10; j++) {
            double x[2] = { i / 10.0, 1.5 * j / 10.0 };
            nl_needs n;
            nl_needs_eval(x, 2, L, 0.8, 10.0, &n);
            printf("needs %a %a -> %a %a c %a D %u\n", x[0], x[1],
                   n.value[0], n.value[1], n.c, n.dominant);
        }
}

static void needs_trace(double beta, double lambda, uint64_t seed)
{
    nl_params p;
    nl_agent *a;
    uint32_t decisions = 0;
    int e, t;

    nl_params_default(&p, 27, 60);   /* 3^3 primitives */
    p.table_capacity = 20000;
    p.library_capacity = 300;
    p.beta = beta;
    p.lambda = lambda;
    printf("needs run: beta %a lambda %a seed %lu\n", beta, lambda,
           (unsigned long)seed);
    if (nl_agent_init(block_a, sizeof block_a, &p, seed, &a) != NL_OK) {
        printf("init failed\n");
        return;
    }
    for (e = 0; e < 60; e++) {
        /* Positions in integer units so the task itself is exact. */
        int32_t height = 600, dist = 0;
        int failed = 0;
        double x[2];
        nl_begin_episode(a);
        for (t = 0; t < 300; t++) {
            int32_t bins[2] = { height / 50, dist / 40 };
            int32_t prim;
            x[0] = height / 1000.0;
            x[1] = 1.5 * dist / 1000.0;
            prim = nl_act(a, nl_state_key(bins, 2), x);
            if (nl_last_decision(a)->decided) {
                const nl_decision *d = nl_last_decision(a);
                decisions++;
                printf("d %d %d b %u len %u c%d g%d N %a %a c %a D %u r %a\n",
                       e, t, d->behaviour, d->length, d->composed, d->greedy,
                       d->needs.value[0], d->needs.value[1], d->needs.c,
                       d->needs.dominant, d->r);
            }
            height += (prim % 3) * 40 - 45;
            dist += (prim / 9) * 9 - 6;
            if (height > 1000)
                height = 1000;
            if (dist < 0)
                dist = 0;
            if (dist > 1000)
                dist = 1000;
            if (height < 0) {
                failed = 1;
                height = 0;
                break;
            }
            if (dist >= 1000)
                break;
        }
        x[0] = height / 1000.0;
        x[1] = 1.5 * dist / 1000.0;
        nl_end_episode(a, 0, x, failed);
    }
    printf("needs decisions %u library %u M0 %u M1 %u composed %lu\n",
           decisions, nl_library_count(a), nl_table_count(a, 0),
           nl_table_count(a, 1), (unsigned long)nl_agent_stats(a)->composed);
    enc.bytes = 0;
    nl_policy_encode(NL_KIND_NEEDS, a, to_buf, &enc);
    /* CRC of all but the trailer (over the whole file, trailer included,
     * CRC-32 always gives the constant residue 0x2144df1c). */
    printf("needs policy bytes %u crc %08x\n", enc.bytes,
           (unsigned)nl_crc32(enc.buf, enc.bytes - 4u));
}

static void ql_trace(void)
{
    nl_ql_params p;
    nl_ql *q;
    int e, t;
    double v;

    nl_ql_params_default(&p, 3, 80);
    p.table_capacity = 8192;
    if (nl_ql_init(block_q, sizeof block_q, &p, 7u, &q) != NL_OK) {
        printf("ql init failed\n");
        return;
    }
    for (e = 0; e < 80; e++) {
        int32_t pos = 0, a = -1;
        double reward = 0.0;
        nl_ql_begin_episode(q);
        for (t = 0; t < 100; t++) {
            a = nl_ql_act(q, (uint64_t)(pos + 50), reward);
            pos += a - 1;
            reward = -0.1 + 300.0 * (a - 1) / 100.0;
            if (pos <= -10 || pos >= 10)
                break;
        }
        nl_ql_end_episode(q, (uint64_t)(pos + 50), pos <= -10 ? -200.0 : reward,
                          pos <= -10 || pos >= 10);
        printf("q %d pos %d last %d\n", e, pos, a);
    }
    for (t = 40; t < 60; t++)
        for (e = 0; e < 3; e++)
            if (nl_ql_lookup(q, (uint64_t)t, (uint32_t)e, &v) == NL_OK)
                printf("Q %d %d %a\n", t, e, v);
    enc.bytes = 0;
    nl_policy_encode(NL_KIND_QL, q, to_buf, &enc);
    printf("ql policy bytes %u crc %08x\n", enc.bytes,
           (unsigned)nl_crc32(enc.buf, enc.bytes - 4u));
}

int main(void)
{
    grid();
    needs_trace(1.0, 0.2, 20261214u);
    needs_trace(0.5, 0.5, 7u);
    ql_trace();
    return 0;
}
