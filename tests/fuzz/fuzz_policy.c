/*
 * fuzz_policy.c - libFuzzer target for the core's policy decoder
 * (shared/nl_policy.c): any byte string, however corrupt or hostile, must
 * make nl_policy_probe / nl_policy_decode / nl_policy_verify return a
 * status without crashing,
 * hanging, or touching memory outside the caller's block; an agent the
 * decoder accepts must be usable (nl_act / nl_ql_act / end_episode) and
 * must still encode into a policy the decoder accepts; nl_policy_verify
 * (header + CRC, no block) must agree with the decoder, apart from the
 * structure errors only a decode finds (NL_EINVAL after the CRC).
 *
 * Each input is run twice: as given, and (when its header declares a
 * payload that fits in the input) with the CRC-32 trailer recomputed, so
 * mutations reach the structure checks behind the CRC instead of all
 * stopping at NL_ECRC.
 *
 * The harness may allocate (it is not the core): the agent block is
 * malloc'ed at exactly info.agent_size bytes, starting at a misaligned
 * address chosen by the input, so ASan flags the first byte past it.
 * Checks that fail call abort() with a message, which libFuzzer reports
 * as a crash and saves as crash-<sha1>.
 */
#define _POSIX_C_SOURCE 200809L
#define FUZZ_NAME "fuzz_policy"
#include "fuzz.h"

#include "nl.h"

/* Largest agent block the harness allocates (bytes).  Headers may declare
 * tables of up to 2^30 entries (24 GB); above this they are skipped after
 * probing, which keeps every run well under -rss_limit_mb=1024 even with
 * two blocks live (decode + re-decode). */
#ifndef FUZZ_AGENT_MAX
#define FUZZ_AGENT_MAX ((size_t)64 << 20)
#endif

/* Steps of nl_act / nl_ql_act run on a decoded agent, split over the
 * episode it was saved in and one fresh episode. */
#ifndef FUZZ_STEPS
#define FUZZ_STEPS 24
#endif

/* Header bytes before the payload: magic 8, version 4, kind 4, params,
 * payload_bytes 8.  Needs params: 3 u32 + 2 f64 (k, alpha) + NL_MAX_LEVELS
 * f64 (L) + 4 f64 (r_max, lambda, phi, beta) + 4 u32; Q params: 2 u32 +
 * 3 f64 + 1 u32 (field lists of nl_policy.c w_params / w_ql_params). */
#define FUZZ_HDR_FIXED (8u + 4u + 4u + 8u)
#define FUZZ_HDR_NEEDS (FUZZ_HDR_FIXED + 3u * 4u + 2u * 8u + \
                        NL_MAX_LEVELS * 8u + 4u * 8u + 4u * 4u)
#define FUZZ_HDR_QL (FUZZ_HDR_FIXED + 2u * 4u + 3u * 8u + 4u)


/* ---- in-memory read / write callbacks ------------------------------------- */

typedef struct src {
    const uint8_t *data;
    size_t size, pos;
    unsigned chunk;   /* reads return at most chunk bytes (1..16): the
                         decoder must loop over short reads */
    size_t fail_at;   /* a read reaching this offset fails with NL_EIO
                         (SIZE_MAX: never) */
} src;

static long src_read(void *ctx, void *out, size_t n)
{
    src *s = (src *)ctx;
    size_t k = s->size - s->pos;

    if (s->fail_at != SIZE_MAX && s->pos + n > s->fail_at) {
        if (s->pos >= s->fail_at)
            return NL_EIO;
        n = s->fail_at - s->pos;   /* a short read up to the failure */
    }
    if (k > n)
        k = n;
    if (k > s->chunk)
        k = s->chunk;
    memcpy(out, s->data + s->pos, k);
    s->pos += k;
    return (long)k;
}

typedef struct sink {
    uint8_t *data;
    size_t len, cap;
} sink;

static int sink_write(void *ctx, const void *data, size_t n)
{
    sink *s = (sink *)ctx;

    if (s->len + n > s->cap) {
        size_t cap = (s->len + n) * 2u;
        uint8_t *d = realloc(s->data, cap);
        if (d == NULL)
            return NL_EIO;
        s->data = d;
        s->cap = cap;
    }
    memcpy(s->data + s->len, data, n);
    s->len += n;
    return NL_OK;
}

/* ---- small deterministic generator for the act inputs (xorshift64) ------- */

static uint64_t next_rand(uint64_t *s)
{
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    return *s;
}

/* Uniform in [lo, hi) (lo, hi small: callers scale the result, so a huge
 * L gives at worst an infinite x, never inf * 0 = NaN). */
static double rand_in(uint64_t *s, double lo, double hi)
{
    return lo + (hi - lo) * ((double)(next_rand(s) >> 11) * 0x1p-53);
}

/* ---- decode helpers -------------------------------------------------------- */

/* Decoded agent in its own block (mem is what to free). */
typedef struct decoded {
    void *mem;
    void *agent;
    nl_policy_info info;
} decoded;

/* Probe, then decode data[0..size) into a block of exactly agent_size
 * bytes starting `misalign` bytes past a malloc'ed address; reads fail
 * from offset fail_at on (SIZE_MAX: never).  Returns the decoder's status
 * (1 if the harness skipped an oversized agent); on NL_OK *out holds the
 * agent. */
static int decode_bytes(const uint8_t *data, size_t size, unsigned misalign,
                        unsigned chunk, size_t fail_at, decoded *out)
{
    src s = { data, size, 0, chunk, fail_at };
    nl_policy_info info, info2;
    uint8_t small[64];
    uint8_t *mem;
    void *agent = (void *)&info;   /* must be reset to NULL by decode */
    int probe_rc, verify_rc, rc;

    memset(out, 0, sizeof *out);
    s.pos = 0;
    verify_rc = nl_policy_verify(src_read, &s, NULL);
    s.pos = 0;
    probe_rc = nl_policy_probe(src_read, &s, &info);
    CHECK(probe_rc <= 0, "probe returned %d", probe_rc);
    if (probe_rc != NL_OK) {
        CHECK(verify_rc == probe_rc, "verify %d after probe %d", verify_rc,
              probe_rc);
        /* The decoder checks the header first, so it fails the same way,
         * and never writes an agent into a block it rejected. */
        s.pos = 0;
        rc = nl_policy_decode(src_read, &s, 0, small, sizeof small, &info2,
                              &agent);
        CHECK(rc == probe_rc, "decode %d after probe %d", rc, probe_rc);
        CHECK(agent == NULL, "agent_out set on failure");
        return rc;
    }
    CHECK(info.kind == NL_KIND_NEEDS || info.kind == NL_KIND_QL,
          "probe accepted kind %u", (unsigned)info.kind);
    CHECK(info.agent_size > 0u, "probe accepted agent_size 0");
    if (info.agent_size > FUZZ_AGENT_MAX)
        return 1;
    /* Header-only rejections: a block one byte short, another kind. */
    s.pos = 0;
    rc = nl_policy_decode(src_read, &s, 0, small,
                          info.agent_size - 1u < sizeof small
                              ? info.agent_size - 1u : sizeof small,
                          &info2, &agent);
    CHECK(rc == NL_ECAPACITY, "short block: %d", rc);
    s.pos = 0;
    rc = nl_policy_decode(src_read, &s,
                          info.kind == NL_KIND_NEEDS ? NL_KIND_QL : NL_KIND_NEEDS,
                          small, sizeof small, &info2, &agent);
    CHECK(rc == NL_EKIND, "wrong expected kind: %d", rc);
    CHECK(agent == NULL, "agent_out set on failure");

    mem = malloc(info.agent_size + misalign);
    if (mem == NULL)
        return 1;
    s.pos = 0;
    rc = nl_policy_decode(src_read, &s, info.kind, mem + misalign,
                          info.agent_size, &info2, &agent);
    CHECK(rc <= 0, "decode returned %d", rc);
    CHECK(rc != NL_ECAPACITY && rc != NL_EKIND && rc != NL_EMAGIC &&
          rc != NL_EVERSION,
          "decode %d on a header probe accepted", rc);
    CHECK(verify_rc == (rc == NL_EINVAL ? NL_OK : rc),
          "verify %d, decode %d", verify_rc, rc);
    CHECK(memcmp(&info, &info2, sizeof info) == 0 || rc != NL_OK,
          "decode info differs from probe info");
    if (rc != NL_OK) {
        CHECK(agent == NULL, "agent_out set on failure %d", rc);
        free(mem);
        return rc;
    }
    CHECK(agent != NULL, "NL_OK without an agent");
    CHECK((uint8_t *)agent >= mem + misalign &&
          (uint8_t *)agent < mem + misalign + info.agent_size,
          "agent outside its block");
    out->mem = mem;
    out->agent = agent;
    out->info = info2;
    return NL_OK;
}

/* Encode the agent, decode the bytes again: the decoder must accept what
 * the encoder writes for any agent it produced, and re-encoding that must
 * give the same bytes. */
static void check_reencode(const decoded *d)
{
    sink e1 = { NULL, 0, 0 }, e2 = { NULL, 0, 0 };
    decoded d2;
    int rc;

    rc = nl_policy_encode(d->info.kind, d->agent, sink_write, &e1);
    CHECK(rc == NL_OK, "encode: %d", rc);
    rc = decode_bytes(e1.data, e1.len, 3u, 16u, SIZE_MAX, &d2);
    CHECK(rc == NL_OK, "re-decode of its own encoding: %d (%s)", rc,
          nl_strerror(rc));
    rc = nl_policy_encode(d2.info.kind, d2.agent, sink_write, &e2);
    CHECK(rc == NL_OK, "second encode: %d", rc);
    CHECK(e1.len == e2.len && memcmp(e1.data, e2.data, e1.len) == 0,
          "encode(decode(encode(a))) differs (%zu vs %zu bytes)", e1.len,
          e2.len);
    free(d2.mem);
    free(e1.data);
    free(e2.data);
}

/* ---- using a decoded agent ------------------------------------------------- */

/* A state key: one stored in table `level` (to reach greedy choices and
 * updates of existing entries), else a random one. */
static uint64_t pick_key_needs(const nl_agent *a, uint32_t level, uint64_t *rs)
{
    uint32_t n = nl_table_count(a, level);
    uint64_t key = next_rand(rs);
    uint32_t b;
    double v;

    if (n > 0u && (key & 3u) != 0u) {
        int rc = nl_table_entry(a, level, (uint32_t)(key >> 8) % n, &key, &b, &v);
        CHECK(rc == NL_OK, "nl_table_entry: %d", rc);
    }
    return key;
}

static void use_needs(nl_agent *a, uint64_t seed)
{
    const nl_params *p = nl_agent_params(a);
    uint32_t P = p->n_primitives, lib = nl_library_count(a), i, n;
    uint32_t prims[NL_LEN_MAX_CAP];
    uint64_t rs = seed | 1u;
    double x[NL_MAX_LEVELS];
    int t, rc;

    /* The library: every behaviour has a length 1..len_max of valid
     * primitives. */
    CHECK(lib <= p->library_capacity, "library %u > capacity", lib);
    for (i = 0; i < lib && i < 64u; i++) {
        uint32_t len = nl_behaviour_length(a, P + i), k;
        CHECK(len >= 2u && len <= p->len_max, "behaviour %u length %u",
              P + i, len);
        CHECK(nl_behaviour_primitives(a, P + i, prims, NL_LEN_MAX_CAP) == len,
              "behaviour %u primitives", P + i);
        for (k = 0; k < len; k++)
            CHECK(prims[k] < P, "behaviour %u primitive %u", P + i, prims[k]);
    }
    for (t = 0; t < FUZZ_STEPS; t++) {
        int32_t prim;
        uint64_t key;
        if (t == FUZZ_STEPS / 2) {
            for (n = 0; n < p->levels; n++)
                x[n] = p->L[n] * rand_in(&rs, -0.25, 1.25);
            rc = nl_end_episode(a, pick_key_needs(a, 0, &rs), x,
                                (int)(next_rand(&rs) & 1u));
            CHECK(rc == NL_OK || rc == NL_ESTATE, "end_episode: %d", rc);
            CHECK(nl_begin_episode(a) == NL_OK, "begin_episode");
        }
        for (n = 0; n < p->levels; n++)
            x[n] = p->L[n] * rand_in(&rs, -0.25, 1.25);
        key = pick_key_needs(a, (uint32_t)(next_rand(&rs) % p->levels), &rs);
        prim = nl_act(a, key, x);
        if (prim == NL_ESTATE) {   /* saved between episodes */
            CHECK(nl_begin_episode(a) == NL_OK, "begin_episode");
            prim = nl_act(a, key, x);
        }
        CHECK(prim >= 0 && (uint32_t)prim < P, "nl_act returned %d (P = %u)",
              (int)prim, P);
    }
    for (n = 0; n < p->levels; n++)
        x[n] = p->L[n] * rand_in(&rs, -0.25, 1.25);
    CHECK(nl_end_episode(a, 0, x, 1) == NL_OK, "final end_episode");
}

static uint64_t pick_key_ql(uint64_t *rs)
{
    uint64_t key = next_rand(rs);

    /* Small keys collide with the states the seeds stored (0..8). */
    return (key & 3u) != 0u ? (key >> 8) % 12u : key;
}

static void use_ql(nl_ql *q, uint64_t seed)
{
    uint32_t A = nl_ql_get_params(q)->n_actions;
    uint64_t rs = seed | 1u;
    int t, rc;

    for (t = 0; t < FUZZ_STEPS; t++) {
        int32_t act;
        uint64_t key = pick_key_ql(&rs);
        double reward = rand_in(&rs, -2.0, 1.0);
        if (t == FUZZ_STEPS / 2) {
            rc = nl_ql_end_episode(q, key, reward, (int)(next_rand(&rs) & 1u));
            CHECK(rc == NL_OK || rc == NL_ESTATE, "ql end_episode: %d", rc);
            CHECK(nl_ql_begin_episode(q) == NL_OK, "ql begin_episode");
        }
        act = nl_ql_act(q, key, reward);
        if (act == NL_ESTATE) {
            CHECK(nl_ql_begin_episode(q) == NL_OK, "ql begin_episode");
            act = nl_ql_act(q, key, reward);
        }
        CHECK(act >= 0 && (uint32_t)act < A, "nl_ql_act returned %d (A = %u)",
              (int)act, A);
    }
    CHECK(nl_ql_end_episode(q, pick_key_ql(&rs), -1.0, 1) == NL_OK,
          "final ql end_episode");
    CHECK(nl_ql_table_count(q) <= nl_ql_get_params(q)->table_capacity,
          "Q table count past capacity");
}

/* Decode, and on success use the agent and check it round-trips before
 * and after use. */
static void run_one(const uint8_t *data, size_t size, unsigned misalign,
                    unsigned chunk)
{
    decoded d, df;
    uint32_t crc = nl_crc32(data, size);
    int rc, rf;

    rc = decode_bytes(data, size, misalign, chunk, SIZE_MAX, &d);
    /* A read error at an offset the input picks: NL_EIO, or the same result
     * as without it when the decoder was done before that offset. */
    if (size > 0u) {
        rf = decode_bytes(data, size, misalign, chunk, crc % size, &df);
        CHECK(rf == NL_EIO || rf == rc,
              "read error at %zu: %d, without it: %d", (size_t)(crc % size),
              rf, rc);
        if (rf == NL_OK)
            free(df.mem);
    }
    if (rc != NL_OK)
        return;
    check_reencode(&d);
    if (d.info.kind == NL_KIND_NEEDS)
        use_needs((nl_agent *)d.agent, crc);
    else
        use_ql((nl_ql *)d.agent, crc);
    check_reencode(&d);
    free(d.mem);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    src s = { data, size, 0, 16u, SIZE_MAX };
    nl_policy_info info;
    /* Misalignment 0..15 and read chunk 1..16 from the input's length:
     * fixed per input, so a crash reproduces from the saved file. */
    unsigned misalign = (unsigned)(size % 16u);
    unsigned chunk = 1u + (unsigned)((size / 16u) % 16u);

    run_one(data, size, misalign, chunk);

    /* Again with the CRC trailer made valid, if the declared payload ends
     * inside the input. */
    if (nl_policy_probe(src_read, &s, &info) == NL_OK) {
        uint64_t hdr = info.kind == NL_KIND_NEEDS ? FUZZ_HDR_NEEDS : FUZZ_HDR_QL;
        if (info.payload_bytes <= size && hdr <= size - info.payload_bytes) {
            size_t end = (size_t)(hdr + info.payload_bytes);   /* CRC end */
            uint32_t crc = nl_crc32(data, end - 4u);
            uint8_t *copy = malloc(size);
            unsigned i;
            if (copy == NULL)
                return 0;
            memcpy(copy, data, size);
            for (i = 0; i < 4u; i++)
                copy[end - 4u + i] = (uint8_t)(crc >> (8u * i));
            if (memcmp(copy, data, size) != 0)
                run_one(copy, size, misalign, chunk);
            free(copy);
        }
    }
    return 0;
}
