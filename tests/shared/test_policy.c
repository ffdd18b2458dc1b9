/* test_policy.c - policy data: round trips (the decoded agent continues
 * exactly), every rejection path (decode and verify), files: atomic save,
 * .bak kept, and only a good file becomes the .bak.  Kills inside a save:
 * kill_save.c. */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "test_core.h"

typedef struct membuf {
    unsigned char *data;
    size_t len, cap, pos;
} membuf;

static int mem_write(void *ctx, const void *data, size_t n)
{
    membuf *m = (membuf *)ctx;

    if (m->len + n > m->cap) {
        size_t cap = (m->len + n) * 2u;
        unsigned char *d = realloc(m->data, cap);
        if (d == NULL)
            return NL_EIO;
        m->data = d;
        m->cap = cap;
    }
    memcpy(m->data + m->len, data, n);
    m->len += n;
    return NL_OK;
}

static long mem_read(void *ctx, void *data, size_t n)
{
    membuf *m = (membuf *)ctx;
    size_t k = m->len - m->pos;

    if (k > n)
        k = n;
    /* Short reads on purpose: the decoder must loop. */
    if (k > 7u)
        k = 7u;
    memcpy(data, m->data + m->pos, k);
    m->pos += k;
    return (long)k;
}

static nl_params small_params(void)
{
    nl_params p;

    nl_params_default(&p, 5, 50);
    p.library_capacity = 64;
    p.table_capacity = 2048;
    return p;
}

/* Deterministic little task: one step; returns 1 when the episode ends. */
static int step(nl_agent *a, double *x, int t, int32_t *prim)
{
    int32_t bins[2] = { (int32_t)(x[0] * 16.0), (int32_t)(x[1] * 8.0) };
    int32_t pr = nl_act(a, nl_state_key(bins, 2), x);

    assert_true(pr >= 0);
    *prim = pr;
    x[0] += ((double)pr - 2.0) * 0.03;
    x[1] += pr == 3 ? 0.02 : 0.0;
    if (x[1] > 1.5)
        x[1] = 1.5;
    return x[0] < 0.0 || x[0] > 1.0 || t >= 150;
}

static void train(nl_agent *a, int episodes)
{
    int e, t;
    int32_t pr;

    for (e = 0; e < episodes; e++) {
        double x[2] = { 0.3 + 0.05 * (e % 8), 0.0 };
        nl_begin_episode(a);
        for (t = 0; !step(a, x, t, &pr); t++)
            ;
        nl_end_episode(a, 0, x, x[0] < 0.0 || x[0] > 1.0);
    }
}

static membuf encode(uint32_t kind, const void *agent)
{
    membuf m = { NULL, 0, 0, 0 };

    assert_int_equal(nl_policy_encode(kind, agent, mem_write, &m), NL_OK);
    return m;
}

static int decode(membuf *m, uint32_t kind, size_t size_delta, void **out)
{
    nl_policy_info info;
    int rc;
    void *mem;
    size_t size;

    m->pos = 0;
    rc = nl_policy_probe(mem_read, m, &info);
    if (rc != NL_OK)
        size = 1u << 20;
    else
        size = info.agent_size;
    size += size_delta;
    mem = malloc(size);
    assert_non_null(mem);
    m->pos = 0;
    rc = nl_policy_decode(mem_read, m, kind, mem, size, &info, out);
    if (rc != NL_OK)
        free(mem);
    return rc;
}

/* nl_policy_verify over the whole buffer. */
static int verify(membuf *m)
{
    m->pos = 0;
    return nl_policy_verify(mem_read, m, NULL);
}

static void test_needs_round_trip_continues(void **state)
{
    nl_params p = small_params();
    nl_agent *a = new_agent(&p, 11), *b;
    membuf m, m2;
    void *out;
    double xa[2] = { 0.5, 0.0 }, xb[2] = { 0.5, 0.0 };
    int32_t pa, pb;
    int t, e;

    (void)state;
    train(a, 20);
    assert_true(nl_library_count(a) > 0u);
    assert_true(nl_table_count(a, 0) > 0u && nl_table_count(a, 1) > 0u);
    /* Save mid-episode, inside a behaviour. */
    nl_begin_episode(a);
    for (t = 0; t < 7; t++)
        step(a, xa, t, &pa);
    m = encode(NL_KIND_NEEDS, a);
    assert_int_equal(decode(&m, NL_KIND_NEEDS, 0, &out), NL_OK);
    b = (nl_agent *)out;
    assert_memory_equal(nl_agent_params(a), nl_agent_params(b), sizeof(nl_params));
    assert_memory_equal(nl_agent_stats(a), nl_agent_stats(b), sizeof(nl_stats));
    assert_memory_equal(nl_last_decision(a), nl_last_decision(b), sizeof(nl_decision));
    assert_int_equal(nl_library_count(a), nl_library_count(b));
    /* Re-encoding the decoded agent gives the same bytes. */
    m2 = encode(NL_KIND_NEEDS, b);
    assert_int_equal(m.len, m2.len);
    assert_memory_equal(m.data, m2.data, m.len);
    free(m2.data);
    /* Both continue identically: the rest of this episode, then more. */
    memcpy(xb, xa, sizeof xa);
    for (t = 7;; t++) {
        int ea = step(a, xa, t, &pa), eb = step(b, xb, t, &pb);
        assert_int_equal(pa, pb);
        assert_int_equal(ea, eb);
        if (ea)
            break;
    }
    nl_end_episode(a, 0, xa, 1);
    nl_end_episode(b, 0, xb, 1);
    for (e = 0; e < 10; e++) {
        double x1[2] = { 0.5, 0.0 }, x2[2] = { 0.5, 0.0 };
        nl_begin_episode(a);
        nl_begin_episode(b);
        for (t = 0;; t++) {
            int ea = step(a, x1, t, &pa), eb = step(b, x2, t, &pb);
            assert_int_equal(pa, pb);
            if (ea || eb)
                break;
        }
        nl_end_episode(a, 0, x1, 0);
        nl_end_episode(b, 0, x2, 0);
    }
    assert_memory_equal(nl_agent_stats(a), nl_agent_stats(b), sizeof(nl_stats));
    free(m.data);
    free(out);
    free_agent(a);
}

/* The exploration cap is part of the saved agent; the floor is not (the
 * firmware sets it at every start): a loaded agent past its schedule's end
 * explores with r = 0 again. */
static void test_exploration_floor_not_saved(void **state)
{
    nl_params p = small_params();
    nl_agent *a = new_agent(&p, 3), *b;
    double x[2] = { 0.5, 0.0 };
    membuf m;
    void *out;

    (void)state;
    train(a, (int)p.episodes + 2);
    nl_set_exploration_floor(a, 0.2);
    nl_set_exploration_cap(a, 0.5);
    nl_begin_episode(a);
    nl_act(a, 1, x);
    assert_true(nl_last_decision(a)->r == 0.2);
    nl_end_episode(a, 0, x, 0);
    m = encode(NL_KIND_NEEDS, a);
    assert_int_equal(decode(&m, NL_KIND_NEEDS, 0, &out), NL_OK);
    b = (nl_agent *)out;
    nl_begin_episode(b);
    nl_act(b, 1, x);
    assert_true(nl_last_decision(b)->r == 0.0);
    nl_set_exploration_cap(b, 0.1);    /* the file's cap 0.5, replaced */
    nl_set_exploration_floor(b, 0.2);
    nl_end_episode(b, 0, x, 0);
    nl_begin_episode(b);
    nl_act(b, 1, x);
    assert_true(nl_last_decision(b)->r == 0.1);
    free(m.data);
    free(out);
    free_agent(a);
}

static void test_ql_round_trip(void **state)
{
    nl_ql_params p;
    nl_ql *q, *r;
    membuf m;
    void *out;
    int e, t;
    double v, w;

    (void)state;
    nl_ql_params_default(&p, 3, 40);
    p.table_capacity = 512;
    q = new_ql(&p, 12);
    for (e = 0; e < 10; e++) {
        nl_ql_begin_episode(q);
        for (t = 0; t < 20; t++)
            nl_ql_act(q, (uint64_t)(t % 7), -0.1);
        nl_ql_end_episode(q, 3, -200.0, 1);
    }
    m = encode(NL_KIND_QL, q);
    assert_int_equal(decode(&m, NL_KIND_QL, 0, &out), NL_OK);
    r = (nl_ql *)out;
    assert_int_equal(nl_ql_table_count(q), nl_ql_table_count(r));
    assert_int_equal(nl_ql_episode(q), nl_ql_episode(r));
    assert_int_equal(nl_ql_lookup(q, 1, 0, &v), nl_ql_lookup(r, 1, 0, &w));
    nl_ql_begin_episode(q);
    nl_ql_begin_episode(r);
    for (t = 0; t < 200; t++)
        assert_int_equal(nl_ql_act(q, (uint64_t)(t % 9), 0.5),
                         nl_ql_act(r, (uint64_t)(t % 9), 0.5));
    free(m.data);
    free(out);
    free_agent(q);
}

static void test_rejections(void **state)
{
    nl_params p = small_params();
    nl_agent *a = new_agent(&p, 13);
    membuf m, c;
    void *out = NULL;
    size_t cut, i;
    const size_t offsets[4] = { 100, 0, 0, 0 };

    (void)state;
    train(a, 5);
    m = encode(NL_KIND_NEEDS, a);
    c.data = malloc(m.len);
    c.cap = m.len;

    /* Truncated anywhere (after the magic: below it a prefix of the magic
     * is still "truncated"). */
    for (cut = 0; cut < m.len; cut += cut < 200u ? 1u : 61u) {
        memcpy(c.data, m.data, cut);
        c.len = cut;
        assert_int_equal(decode(&c, 0, 0, &out), NL_ETRUNC);
        assert_int_equal(verify(&c), NL_ETRUNC);
    }
    assert_true(m.len > 200u);
    memcpy(c.data, m.data, m.len);
    c.len = m.len - 1u;
    assert_int_equal(decode(&c, 0, 0, &out), NL_ETRUNC);
    assert_int_equal(verify(&c), NL_ETRUNC);

    /* One flipped byte in the payload or the CRC itself. */
    (void)offsets;
    for (i = 150; i < m.len; i += 97u) {
        memcpy(c.data, m.data, m.len);
        c.len = m.len;
        c.data[i] ^= 0x10u;
        assert_int_equal(decode(&c, 0, 0, &out), NL_ECRC);
        assert_int_equal(verify(&c), NL_ECRC);
    }
    memcpy(c.data, m.data, m.len);
    c.data[m.len - 1u] ^= 0x01u;
    assert_int_equal(decode(&c, 0, 0, &out), NL_ECRC);
    assert_int_equal(verify(&c), NL_ECRC);

    /* Wrong version (bytes 8..11). */
    memcpy(c.data, m.data, m.len);
    c.data[8] = 2;
    assert_int_equal(decode(&c, 0, 0, &out), NL_EVERSION);
    assert_int_equal(verify(&c), NL_EVERSION);
    /* Wrong magic. */
    memcpy(c.data, m.data, m.len);
    c.data[0] = 'X';
    assert_int_equal(decode(&c, 0, 0, &out), NL_EMAGIC);
    assert_int_equal(verify(&c), NL_EMAGIC);
    /* Capacity too small (one byte short of info.agent_size). */
    memcpy(c.data, m.data, m.len);
    assert_int_equal(decode(&c, 0, (size_t)-1, &out), NL_ECAPACITY);
    /* Wrong kind asked for, and an unknown kind. */
    assert_int_equal(decode(&c, NL_KIND_QL, 0, &out), NL_EKIND);
    c.data[12] = 9;
    assert_int_equal(decode(&c, 0, 0, &out), NL_EKIND);
    assert_int_equal(verify(&c), NL_EKIND);
    /* The original still decodes (the checks above were the only cause). */
    memcpy(c.data, m.data, m.len);
    assert_int_equal(verify(&c), NL_OK);
    assert_int_equal(decode(&c, NL_KIND_NEEDS, 0, &out), NL_OK);
    free(out);

    /* Every status has its own message. */
    {
        int codes[] = { NL_OK, NL_EINVAL, NL_ESPACE, NL_EIO, NL_ETRUNC,
                        NL_ECRC, NL_EVERSION, NL_EMAGIC, NL_ECAPACITY,
                        NL_EKIND, NL_ESTATE };
        size_t n = sizeof codes / sizeof codes[0], j;
        for (i = 0; i < n; i++) {
            assert_non_null(nl_strerror(codes[i]));
            assert_true(strlen(nl_strerror(codes[i])) > 5u);
            for (j = 0; j < i; j++)
                assert_string_not_equal(nl_strerror(codes[i]),
                                        nl_strerror(codes[j]));
        }
        assert_non_null(nl_strerror(-99));
    }
    free(c.data);
    free(m.data);
    free_agent(a);
}

/* Recompute m's CRC-32 trailer over everything before it. */
static void fix_crc(membuf *m)
{
    uint32_t crc = nl_crc32(m->data, m->len - 4u);
    m->data[m->len - 4u] = (unsigned char)crc;
    m->data[m->len - 3u] = (unsigned char)(crc >> 8);
    m->data[m->len - 2u] = (unsigned char)(crc >> 16);
    m->data[m->len - 1u] = (unsigned char)(crc >> 24);
}

/* A CRC-consistent file whose structure is wrong is refused too. */
static void test_consistent_but_invalid(void **state)
{
    nl_ql_params p;
    nl_ql *q;
    membuf m;
    void *out = NULL;
    size_t off;

    (void)state;
    nl_ql_params_default(&p, 2, 10);
    p.table_capacity = 16;
    q = new_ql(&p, 14);
    nl_ql_begin_episode(q);
    nl_ql_act(q, 5, 0.0);
    nl_ql_end_episode(q, 6, 1.0, 1);
    m = encode(NL_KIND_QL, q);
    /* The single pool entry is the last 16 bytes before the CRC: set its
     * action to 7 (>= n_actions) and fix the CRC. */
    off = m.len - 4u - 8u;
    m.data[off] = 7;
    fix_crc(&m);
    assert_int_equal(decode(&m, 0, 0, &out), NL_EINVAL);
    /* (verify reads header and CRC only, as nl.h says: this passes it) */
    assert_int_equal(verify(&m), NL_OK);
    /* A list that loops onto itself (next = its own index 0): refused,
     * not followed forever. */
    m.data[off] = 0;
    memset(m.data + m.len - 8u, 0, 4);
    fix_crc(&m);
    assert_int_equal(decode(&m, 0, 0, &out), NL_EINVAL);
    free(m.data);
    /* A value that is no number (found by the policy fuzzer: a NaN value
     * in a needs table let learning put a worse entry at the head of its
     * list, and the agent's next save did not load): NaN and -infinity in
     * the pool entry's value (the 8 bytes before its action) refused. */
    {
        static const unsigned char not_finite[2][8] = {
            {0, 0, 0, 0, 0, 0, 0xf8, 0x7f},   /* NaN */
            {0, 0, 0, 0, 0, 0, 0xf0, 0xff},   /* -infinity */
        };
        int k;
        for (k = 0; k < 2; k++) {
            m = encode(NL_KIND_QL, q);
            assert_int_equal(decode(&m, 0, 0, &out), NL_OK);
            free(out);
            out = NULL;
            memcpy(m.data + m.len - 4u - 16u, not_finite[k], 8);
            fix_crc(&m);
            assert_int_equal(decode(&m, 0, 0, &out), NL_EINVAL);
            free(m.data);
        }
    }
    free_agent(q);
}

/* The needs agent's exploration cap and probability, read right after
 * its RNG state (header 132 bytes: magic, version, kind, the params of
 * w_params, payload_bytes; then the RNG's 16): NaN or infinite there is
 * refused like a table value (nothing compares above NaN). */
static void test_needs_state_not_finite_refused(void **state)
{
    static const unsigned char nan_bits[8] = {0, 0, 0, 0, 0, 0, 0xf8, 0x7f};
    static const unsigned char inf_bits[8] = {0, 0, 0, 0, 0, 0, 0xf0, 0x7f};
    const size_t cap_at = 132u + 16u, r_at = cap_at + 8u;
    nl_params p = small_params();
    nl_agent *a = new_agent(&p, 5);
    membuf m;
    void *out = NULL;

    (void)state;
    train(a, 3);
    m = encode(NL_KIND_NEEDS, a);
    assert_int_equal(decode(&m, NL_KIND_NEEDS, 0, &out), NL_OK);
    free(out);
    out = NULL;
    memcpy(m.data + cap_at, nan_bits, 8);
    fix_crc(&m);
    assert_int_equal(decode(&m, NL_KIND_NEEDS, 0, &out), NL_EINVAL);
    free(m.data);
    m = encode(NL_KIND_NEEDS, a);
    memcpy(m.data + r_at, inf_bits, 8);
    fix_crc(&m);
    assert_int_equal(decode(&m, NL_KIND_NEEDS, 0, &out), NL_EINVAL);
    free(m.data);
    free_agent(a);
}

static void test_crc32_check_value(void **state)
{
    (void)state;
    assert_true(nl_crc32("123456789", 9) == 0xcbf43926u);
    assert_true(nl_crc32("", 0) == 0u);
}

static int read_file(const char *path, membuf *m)
{
    FILE *f = fopen(path, "rb");
    long n;

    if (f == NULL)
        return -1;
    fseek(f, 0, SEEK_END);
    n = ftell(f);
    fseek(f, 0, SEEK_SET);
    m->data = malloc((size_t)n + 1u);
    m->len = fread(m->data, 1, (size_t)n, f);
    m->pos = 0;
    fclose(f);
    return 0;
}

static void test_files_atomic_and_bak(void **state)
{
    char dir[] = "/tmp/nl_core_test_XXXXXX";
    char path[256], bak[256], tmp[256];
    nl_params p = small_params();
    nl_agent *a = new_agent(&p, 15);
    membuf first, second, got;
    nl_policy_info info;
    void *mem, *out;
    struct stat st;

    (void)state;
    assert_non_null(mkdtemp(dir));
    snprintf(path, sizeof path, "%s/agent.nlp", dir);
    snprintf(bak, sizeof bak, "%s/agent.nlp.bak", dir);
    snprintf(tmp, sizeof tmp, "%s/agent.nlp.tmp", dir);

    train(a, 3);
    first = encode(NL_KIND_NEEDS, a);
    assert_int_equal(nl_policy_save(path, NL_KIND_NEEDS, a), NL_OK);
    assert_int_equal(stat(bak, &st), -1);     /* nothing to keep yet */
    assert_int_equal(stat(tmp, &st), -1);
    train(a, 3);
    second = encode(NL_KIND_NEEDS, a);
    assert_int_equal(nl_policy_save(path, NL_KIND_NEEDS, a), NL_OK);
    assert_int_equal(stat(tmp, &st), -1);     /* renamed away */
    /* path = the new policy, .bak = the previous one, byte for byte. */
    assert_int_equal(read_file(path, &got), 0);
    assert_int_equal(got.len, second.len);
    assert_memory_equal(got.data, second.data, got.len);
    free(got.data);
    assert_int_equal(read_file(bak, &got), 0);
    assert_int_equal(got.len, first.len);
    assert_memory_equal(got.data, first.data, got.len);
    free(got.data);

    /* Load through the file API. */
    assert_int_equal(nl_policy_file_info(path, &info), NL_OK);
    assert_int_equal(info.kind, NL_KIND_NEEDS);
    assert_int_equal(info.version, 1);
    assert_true(info.nl.table_capacity == p.table_capacity);
    mem = malloc(info.agent_size);
    assert_int_equal(nl_policy_load(path, NL_KIND_NEEDS, mem, info.agent_size,
                                    &info, &out), NL_OK);
    assert_memory_equal(nl_agent_stats(a), nl_agent_stats((nl_agent *)out),
                        sizeof(nl_stats));
    assert_int_equal(nl_policy_load(path, NL_KIND_QL, mem, info.agent_size,
                                    &info, &out), NL_EKIND);
    free(mem);

    /* A failed save (the temp file cannot be created) leaves the policy
     * untouched. */
    assert_int_equal(mkdir(tmp, 0700), 0);
    assert_int_equal(nl_policy_save(path, NL_KIND_NEEDS, a), NL_EIO);
    rmdir(tmp);
    assert_int_equal(read_file(path, &got), 0);
    assert_memory_equal(got.data, second.data, second.len);
    free(got.data);

    /* Missing file, missing directory. */
    {
        char missing[300];
        snprintf(missing, sizeof missing, "%s/none.nlp", dir);
        assert_int_equal(nl_policy_file_info(missing, &info), NL_EIO);
        snprintf(missing, sizeof missing, "%s/no/dir.nlp", dir);
        assert_int_equal(nl_policy_save(missing, NL_KIND_NEEDS, a), NL_EIO);
    }
    unlink(path);
    unlink(bak);
    rmdir(dir);
    free(first.data);
    free(second.data);
    free_agent(a);
}

/* Bytes of the file at path equal m. */
static void assert_file_is(const char *path, const membuf *m)
{
    membuf got;

    assert_int_equal(read_file(path, &got), 0);
    assert_int_equal(got.len, m->len);
    assert_memory_equal(got.data, m->data, m->len);
    free(got.data);
}

/* The save rule of nl.h: the previous file becomes the .bak only if it
 * loads; a damaged, truncated or missing file leaves the .bak alone (the
 * firmware's fallback case: it resumed from the .bak). */
static void test_save_keeps_last_good_bak(void **state)
{
    char dir[] = "/tmp/nl_core_test_XXXXXX";
    char path[256], bak[256];
    nl_params p = small_params();
    nl_agent *a = new_agent(&p, 16);
    membuf first, second, third;
    FILE *f;
    nl_policy_info info;

    (void)state;
    assert_non_null(mkdtemp(dir));
    snprintf(path, sizeof path, "%s/agent.nlp", dir);
    snprintf(bak, sizeof bak, "%s/agent.nlp.bak", dir);
    train(a, 2);
    first = encode(NL_KIND_NEEDS, a);
    assert_int_equal(nl_policy_save(path, NL_KIND_NEEDS, a), NL_OK);
    train(a, 2);
    second = encode(NL_KIND_NEEDS, a);
    assert_int_equal(nl_policy_save(path, NL_KIND_NEEDS, a), NL_OK);
    assert_file_is(bak, &first);
    assert_int_equal(nl_policy_file_verify(path, &info), NL_OK);
    assert_int_equal(info.kind, NL_KIND_NEEDS);

    /* path damaged (one byte of the payload): kept out of the .bak */
    f = fopen(path, "r+b");
    assert_non_null(f);
    fseek(f, 200, SEEK_SET);
    fputc(0x5a ^ second.data[200], f);
    fclose(f);
    assert_int_equal(nl_policy_file_verify(path, NULL), NL_ECRC);
    train(a, 2);
    third = encode(NL_KIND_NEEDS, a);
    assert_int_equal(nl_policy_save(path, NL_KIND_NEEDS, a), NL_OK);
    assert_file_is(path, &third);
    assert_file_is(bak, &first);

    /* path truncated (a copy cut short): the same */
    assert_int_equal(truncate(path, 100), 0);
    assert_int_equal(nl_policy_file_verify(path, NULL), NL_ETRUNC);
    assert_int_equal(nl_policy_save(path, NL_KIND_NEEDS, a), NL_OK);
    assert_file_is(path, &third);
    assert_file_is(bak, &first);

    /* path missing: the .bak stays; then a good path rotates again */
    assert_int_equal(unlink(path), 0);
    assert_int_equal(nl_policy_file_verify(path, NULL), NL_EIO);
    assert_int_equal(nl_policy_save(path, NL_KIND_NEEDS, a), NL_OK);
    assert_file_is(bak, &first);
    assert_int_equal(nl_policy_save(path, NL_KIND_NEEDS, a), NL_OK);
    assert_file_is(bak, &third);

    /* a stale .bak.tmp (a save killed between link and rename) is no
     * obstacle */
    {
        char baktmp[256];
        snprintf(baktmp, sizeof baktmp, "%s/agent.nlp.bak.tmp", dir);
        f = fopen(baktmp, "wb");
        assert_non_null(f);
        fclose(f);
        assert_int_equal(nl_policy_save(path, NL_KIND_NEEDS, a), NL_OK);
        assert_int_equal(access(baktmp, F_OK), -1);
    }
    unlink(path);
    unlink(bak);
    rmdir(dir);
    free(first.data);
    free(second.data);
    free(third.data);
    free_agent(a);
}

int test_policy_group(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_needs_round_trip_continues),
        cmocka_unit_test(test_exploration_floor_not_saved),
        cmocka_unit_test(test_ql_round_trip),
        cmocka_unit_test(test_rejections),
        cmocka_unit_test(test_consistent_but_invalid),
        cmocka_unit_test(test_needs_state_not_finite_refused),
        cmocka_unit_test(test_crc32_check_value),
        cmocka_unit_test(test_files_atomic_and_bak),
        cmocka_unit_test(test_save_keeps_last_good_bak),
    };
    return cmocka_run_group_tests_name("core: policy", tests, NULL, NULL);
}
