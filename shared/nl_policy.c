/*
 * nl_policy.c - the policy format: the whole agent (parameters, RNG state,
 * episode counter, statistics, the behaviour in progress, library, tables)
 * as explicit little-endian bytes, never a struct dump, through caller
 * callbacks (no I/O here).
 *
 * Layout, version 1 (u32/u64 little-endian, f64 = IEEE-754 bits as u64):
 *   header   magic "NBPOLICY" (8 bytes), u32 version, u32 kind,
 *            params (by kind, field by field as in nl.h),
 *            u64 payload_bytes (everything after the header, CRC included)
 *   payload  by kind (see encode_needs / encode_ql below)
 *   trailer  u32 CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320) of
 *            every byte before it, header included.
 * Decoding checks magic, version, kind and params, then the capacity of the
 * caller's block, then reads exactly payload_bytes (short read: truncated),
 * checks the CRC, and only then reports a structure that does not fit
 * (NL_EINVAL), so a damaged file reads as NL_ECRC.
 */
#include <math.h>
#include <string.h>

#include "nl_internal.h"

#define NL_POLICY_VERSION 1u
static const unsigned char NL_POLICY_MAGIC[8] = {
    'N', 'B', 'P', 'O', 'L', 'I', 'C', 'Y'
};

/* ---- CRC-32, 4 bits at a time (16-entry table) ---------------------------- */

static const uint32_t crc_nibble[16] = {
    0x00000000u, 0x1db71064u, 0x3b6e20c8u, 0x26d930acu,
    0x76dc4190u, 0x6b6b51f4u, 0x4db26158u, 0x5005713cu,
    0xedb88320u, 0xf00f9344u, 0xd6d6a3e8u, 0xcb61b38cu,
    0x9b64c2b0u, 0x86d3d2d4u, 0xa00ae278u, 0xbdbdf21cu
};

/* Running CRC-32 register (start 0xFFFFFFFF, final value = ~reg). */
static uint32_t crc_update(uint32_t reg, const unsigned char *p, size_t n)
{
    while (n--) {
        reg ^= *p++;
        reg = (reg >> 4) ^ crc_nibble[reg & 15u];
        reg = (reg >> 4) ^ crc_nibble[reg & 15u];
    }
    return reg;
}

uint32_t nl_crc32(const void *data, size_t n)
{
    return ~crc_update(0xffffffffu, (const unsigned char *)data, n);
}

/* ---- writer ------------------------------------------------------------------ */

typedef struct writer {
    nl_write_fn fn;      /* NULL: count only */
    void *ctx;
    uint32_t crc;
    uint64_t bytes;
    int status;
    size_t fill;
    unsigned char buf[512];
} writer;

static void w_flush(writer *w)
{
    if (w->fill > 0u && w->status == NL_OK && w->fn != NULL) {
        int rc = w->fn(w->ctx, w->buf, w->fill);
        if (rc < 0)
            w->status = rc;
    }
    w->fill = 0;
}

static void w_bytes(writer *w, const void *data, size_t n)
{
    const unsigned char *p = (const unsigned char *)data;

    w->crc = crc_update(w->crc, p, n);
    w->bytes += n;
    if (w->fn == NULL)
        return;
    while (n > 0u) {
        size_t k = sizeof w->buf - w->fill;
        if (k > n)
            k = n;
        memcpy(w->buf + w->fill, p, k);
        w->fill += k;
        p += k;
        n -= k;
        if (w->fill == sizeof w->buf)
            w_flush(w);
    }
}

static void w_u32(writer *w, uint32_t v)
{
    unsigned char b[4];
    unsigned i;

    for (i = 0; i < 4u; i++)
        b[i] = (unsigned char)(v >> (8u * i));
    w_bytes(w, b, 4);
}

static void w_u64(writer *w, uint64_t v)
{
    unsigned char b[8];
    unsigned i;

    for (i = 0; i < 8u; i++)
        b[i] = (unsigned char)(v >> (8u * i));
    w_bytes(w, b, 8);
}

static void w_f64(writer *w, double v)
{
    uint64_t u;

    memcpy(&u, &v, sizeof u);
    w_u64(w, u);
}

/* ---- reader ------------------------------------------------------------------ */

typedef struct reader {
    nl_read_fn fn;
    void *ctx;
    uint32_t crc;
    uint64_t left;       /* payload bytes left (CRC excluded); UINT64_MAX: header */
    int status;          /* NL_ETRUNC / read error: stops reading */
    int bad;             /* structure error, reported after the CRC */
} reader;

static void r_raw(reader *r, unsigned char *p, size_t n)
{
    while (n > 0u && r->status == NL_OK) {
        long got = r->fn(r->ctx, p, n);
        if (got < 0) {
            r->status = (int)got;
        } else if (got == 0) {
            r->status = NL_ETRUNC;
        } else {
            p += (size_t)got;
            n -= (size_t)got;
        }
    }
    if (n > 0u)
        memset(p, 0, n);
}

static void r_bytes(reader *r, void *data, size_t n)
{
    unsigned char *p = (unsigned char *)data;

    if (r->left != UINT64_MAX) {
        if (n > r->left) {   /* the structure wants more than declared */
            r->bad = 1;
            memset(p, 0, n);
            return;
        }
        r->left -= n;
    }
    r_raw(r, p, n);
    r->crc = crc_update(r->crc, p, n);
}

static uint32_t r_u32(reader *r)
{
    unsigned char b[4];

    r_bytes(r, b, 4);
    return (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 |
           (uint32_t)b[3] << 24;
}

static uint64_t r_u64(reader *r)
{
    unsigned char b[8];
    uint64_t v = 0;
    int i;

    r_bytes(r, b, 8);
    for (i = 7; i >= 0; i--)
        v = v << 8 | b[i];
    return v;
}

static double r_f64(reader *r)
{
    uint64_t u = r_u64(r);
    double v;

    memcpy(&v, &u, sizeof v);
    return v;
}

/* ---- parameters ---------------------------------------------------------------- */

static void w_params(writer *w, const nl_params *p)
{
    uint32_t n;

    w_u32(w, p->levels);
    w_u32(w, p->n_primitives);
    w_u32(w, p->episodes);
    w_f64(w, p->k);
    w_f64(w, p->alpha);
    for (n = 0; n < NL_MAX_LEVELS; n++)
        w_f64(w, p->L[n]);
    w_f64(w, p->r_max);
    w_f64(w, p->lambda);
    w_f64(w, p->phi);
    w_f64(w, p->beta);
    w_u32(w, p->len_max);
    w_u32(w, p->library_capacity);
    w_u32(w, p->table_capacity);
    w_u32(w, p->options);
}

static void r_params(reader *r, nl_params *p)
{
    uint32_t n;

    memset(p, 0, sizeof *p);
    p->levels = r_u32(r);
    p->n_primitives = r_u32(r);
    p->episodes = r_u32(r);
    p->k = r_f64(r);
    p->alpha = r_f64(r);
    for (n = 0; n < NL_MAX_LEVELS; n++)
        p->L[n] = r_f64(r);
    p->r_max = r_f64(r);
    p->lambda = r_f64(r);
    p->phi = r_f64(r);
    p->beta = r_f64(r);
    p->len_max = r_u32(r);
    p->library_capacity = r_u32(r);
    p->table_capacity = r_u32(r);
    p->options = r_u32(r);
}

static void w_ql_params(writer *w, const nl_ql_params *p)
{
    w_u32(w, p->n_actions);
    w_u32(w, p->episodes);
    w_f64(w, p->eta);
    w_f64(w, p->gamma);
    w_f64(w, p->epsilon);
    w_u32(w, p->table_capacity);
}

static void r_ql_params(reader *r, nl_ql_params *p)
{
    memset(p, 0, sizeof *p);
    p->n_actions = r_u32(r);
    p->episodes = r_u32(r);
    p->eta = r_f64(r);
    p->gamma = r_f64(r);
    p->epsilon = r_f64(r);
    p->table_capacity = r_u32(r);
}

/* ---- shared pieces: RNG, table ---------------------------------------------- */

static void w_rng(writer *w, const nl_rng *g)
{
    w_u64(w, g->state);
    w_u64(w, g->inc);
}

static void r_rng(reader *r, nl_rng *g)
{
    g->state = r_u64(r);
    g->inc = r_u64(r);
    g->script = NULL;
    g->script_len = 0;
    g->script_pos = 0;
    if ((g->inc & 1u) == 0u)
        r->bad = 1;
}

/* Table: u32 slots, u32 states, u32 count, u64 full; per stored state in
 * slot order: u32 slot, u64 key, u32 head; per entry in pool order:
 * f64 value, u32 behaviour, u32 next. */
static void w_table(writer *w, const nl_table *t)
{
    uint32_t s, e;

    w_u32(w, t->slots);
    w_u32(w, t->states);
    w_u32(w, t->count);
    w_u64(w, t->full);
    for (s = 0; s < t->slots; s++)
        if (t->heads[s] != NL_NIL) {
            w_u32(w, s);
            w_u64(w, t->keys[s]);
            w_u32(w, t->heads[s]);
        }
    for (e = 0; e < t->count; e++) {
        w_f64(w, t->pool[e].value);
        w_u32(w, t->pool[e].behaviour);
        w_u32(w, t->pool[e].next);
    }
}

/* Reads into a freshly placed (empty) table; structure checks later. */
static void r_table(reader *r, nl_table *t)
{
    uint32_t slots, states, count, i;

    slots = r_u32(r);
    states = r_u32(r);
    count = r_u32(r);
    t->full = r_u64(r);
    if (slots != t->slots || states > t->max_states || count > t->capacity) {
        r->bad = 1;
        return;
    }
    for (i = 0; i < states && !r->bad && r->status == NL_OK; i++) {
        uint32_t s = r_u32(r);
        uint64_t key = r_u64(r);
        uint32_t head = r_u32(r);
        if (s >= t->slots || t->heads[s] != NL_NIL || head >= count) {
            r->bad = 1;
            return;
        }
        t->keys[s] = key;
        t->heads[s] = head;
    }
    t->states = states;
    for (i = 0; i < count && !r->bad && r->status == NL_OK; i++) {
        t->pool[i].value = r_f64(r);
        t->pool[i].behaviour = r_u32(r);
        t->pool[i].next = r_u32(r);
        if ((t->pool[i].next & NL_TAIL_BIT)
                ? (t->pool[i].next & ~NL_TAIL_BIT) >= t->slots
                : t->pool[i].next >= count)
            r->bad = 1;
    }
    t->count = count;
}

/* ---- needs agent payload ---------------------------------------------------------- */

static void w_needs_value(writer *w, const nl_needs *n)
{
    uint32_t i;

    w_u32(w, n->levels);
    for (i = 0; i < NL_MAX_LEVELS; i++)
        w_f64(w, n->value[i]);
    w_f64(w, n->c);
    w_u32(w, n->dominant);
}

static void r_needs_value(reader *r, nl_needs *n)
{
    uint32_t i;

    n->levels = r_u32(r);
    for (i = 0; i < NL_MAX_LEVELS; i++)
        n->value[i] = r_f64(r);
    n->c = r_f64(r);
    n->dominant = r_u32(r);
}

/* rng; f64 cap, f64 r; stats; library (u32 count, then left, right);
 * behaviour in progress; last decision; one table per level. */
static void encode_needs(writer *w, const nl_agent *a)
{
    const nl_stats *s = &a->stats;
    const nl_decision *d = &a->last;
    uint32_t i;

    w_rng(w, &a->rng);
    w_f64(w, a->cap);
    w_f64(w, a->r);
    w_u32(w, s->episode);
    w_u64(w, s->decisions);
    for (i = 0; i < NL_MAX_LEVELS; i++)
        w_u64(w, s->decisions_by_need[i]);
    w_u64(w, s->composed);
    w_u64(w, s->library_full);
    for (i = 0; i < NL_MAX_LEVELS; i++)
        w_u64(w, s->table_full[i]);
    w_u32(w, a->lib_count);
    for (i = 0; i < a->lib_count; i++) {
        w_u32(w, a->lib[i].left);
        w_u32(w, a->lib[i].right);
    }
    w_u32(w, a->in_episode);
    w_u32(w, a->has_cur);
    w_u32(w, a->cur_id);
    w_u32(w, a->cur_len);
    w_u32(w, a->cur_pos);
    w_u32(w, a->cur_need);
    w_u64(w, a->start_key);
    w_f64(w, a->start_x);
    for (i = 0; i < a->cur_len; i++)
        w_u32(w, a->buf[i]);
    w_u32(w, (uint32_t)d->decided);
    w_u32(w, (uint32_t)d->composed);
    w_u32(w, (uint32_t)d->greedy);
    w_u32(w, d->behaviour);
    w_u32(w, d->length);
    w_u32(w, d->position);
    w_f64(w, d->r);
    w_needs_value(w, &d->needs);
    for (i = 0; i < a->p.levels; i++)
        w_table(w, &a->tab[i]);
}

static void decode_needs(reader *r, nl_agent *a)
{
    nl_stats *s = &a->stats;
    nl_decision *d = &a->last;
    uint32_t i, P = a->p.n_primitives, n_ids;

    r_rng(r, &a->rng);
    a->cap = r_f64(r);
    a->r = r_f64(r);
    s->episode = r_u32(r);
    s->decisions = r_u64(r);
    for (i = 0; i < NL_MAX_LEVELS; i++)
        s->decisions_by_need[i] = r_u64(r);
    s->composed = r_u64(r);
    s->library_full = r_u64(r);
    for (i = 0; i < NL_MAX_LEVELS; i++)
        s->table_full[i] = r_u64(r);
    a->lib_count = r_u32(r);
    if (a->lib_count > a->p.library_capacity) {
        a->lib_count = 0;
        r->bad = 1;
        return;
    }
    for (i = 0; i < a->lib_count; i++) {
        a->lib[i].left = r_u32(r);
        a->lib[i].right = r_u32(r);
    }
    if (r->bad || r->status != NL_OK || nl__library_rebuild(a) != NL_OK) {
        r->bad = 1;
        return;
    }
    n_ids = P + a->lib_count;
    a->in_episode = r_u32(r);
    a->has_cur = r_u32(r);
    a->cur_id = r_u32(r);
    a->cur_len = r_u32(r);
    a->cur_pos = r_u32(r);
    a->cur_need = r_u32(r);
    a->start_key = r_u64(r);
    a->start_x = r_f64(r);
    if (!isfinite(a->cap) || !isfinite(a->r) || !isfinite(a->start_x) ||
        a->in_episode > 1u || a->has_cur > 1u || a->cur_len > a->p.len_max ||
        a->cur_pos > a->cur_len || a->cur_need >= a->p.levels ||
        (a->cur_id != NL_BEHAVIOUR_NONE && a->cur_id >= n_ids)) {
        r->bad = 1;
        return;
    }
    for (i = 0; i < a->cur_len; i++) {
        a->buf[i] = r_u32(r);
        if (a->buf[i] >= P)
            r->bad = 1;
    }
    d->decided = (int)r_u32(r);
    d->composed = (int)r_u32(r);
    d->greedy = (int)r_u32(r);
    d->behaviour = r_u32(r);
    d->length = r_u32(r);
    d->position = r_u32(r);
    d->r = r_f64(r);
    r_needs_value(r, &d->needs);
    if (d->needs.levels > NL_MAX_LEVELS ||
        d->needs.dominant >= NL_MAX_LEVELS) {
        r->bad = 1;
        return;
    }
    for (i = 0; i < a->p.levels && !r->bad; i++)
        r_table(r, &a->tab[i]);
}

/* ---- Q-learning payload ---------------------------------------------------------- */

/* rng; u32 episode, in_episode, has_prev, prev_action; u64 prev_key;
 * f64 eps; the table. */
static void encode_ql(writer *w, const nl_ql *q)
{
    w_rng(w, &q->rng);
    w_u32(w, q->episode);
    w_u32(w, q->in_episode);
    w_u32(w, q->has_prev);
    w_u32(w, q->prev_action);
    w_u64(w, q->prev_key);
    w_f64(w, q->eps);
    w_table(w, &q->tab);
}

static void decode_ql(reader *r, nl_ql *q)
{
    r_rng(r, &q->rng);
    q->episode = r_u32(r);
    q->in_episode = r_u32(r);
    q->has_prev = r_u32(r);
    q->prev_action = r_u32(r);
    q->prev_key = r_u64(r);
    q->eps = r_f64(r);
    if (!isfinite(q->eps) || q->in_episode > 1u || q->has_prev > 1u ||
        q->prev_action >= q->p.n_actions) {
        r->bad = 1;
        return;
    }
    r_table(r, &q->tab);
}

/* ---- public ------------------------------------------------------------------------ */

static void encode_payload(writer *w, uint32_t kind, const void *agent)
{
    if (kind == NL_KIND_NEEDS)
        encode_needs(w, (const nl_agent *)agent);
    else
        encode_ql(w, (const nl_ql *)agent);
}

int nl_policy_encode(uint32_t kind, const void *agent, nl_write_fn write,
                     void *ctx)
{
    writer w;
    uint64_t payload;

    if (agent == NULL || write == NULL ||
        (kind != NL_KIND_NEEDS && kind != NL_KIND_QL))
        return NL_EINVAL;
    /* Pass 1 counts the payload bytes for the header. */
    memset(&w, 0, sizeof w);
    encode_payload(&w, kind, agent);
    payload = w.bytes + 4u;   /* + CRC */

    memset(&w, 0, sizeof w);
    w.fn = write;
    w.ctx = ctx;
    w.crc = 0xffffffffu;
    w_bytes(&w, NL_POLICY_MAGIC, sizeof NL_POLICY_MAGIC);
    w_u32(&w, NL_POLICY_VERSION);
    w_u32(&w, kind);
    if (kind == NL_KIND_NEEDS)
        w_params(&w, &((const nl_agent *)agent)->p);
    else
        w_ql_params(&w, &((const nl_ql *)agent)->p);
    w_u64(&w, payload);
    encode_payload(&w, kind, agent);
    w_u32(&w, ~w.crc);
    w_flush(&w);
    return w.status;
}

/* Header into *info; r->crc carries on into the payload. */
static int read_header(reader *r, nl_policy_info *info)
{
    unsigned char magic[8];
    size_t i;

    memset(info, 0, sizeof *info);
    r->crc = 0xffffffffu;
    r->left = UINT64_MAX;
    r->status = NL_OK;
    r->bad = 0;
    /* Magic byte by byte: a short file that starts right is truncated, one
     * that differs is not a policy. */
    for (i = 0; i < sizeof magic; i++) {
        r_bytes(r, &magic[i], 1);
        if (r->status != NL_OK)
            return r->status;
        if (magic[i] != NL_POLICY_MAGIC[i])
            return NL_EMAGIC;
    }
    info->version = r_u32(r);
    if (r->status != NL_OK)
        return r->status;
    if (info->version != NL_POLICY_VERSION)
        return NL_EVERSION;
    info->kind = r_u32(r);
    if (r->status != NL_OK)
        return r->status;
    if (info->kind == NL_KIND_NEEDS) {
        r_params(r, &info->nl);
    } else if (info->kind == NL_KIND_QL) {
        r_ql_params(r, &info->ql);
    } else {
        return NL_EKIND;
    }
    info->payload_bytes = r_u64(r);
    if (r->status != NL_OK)
        return r->status;
    if (info->kind == NL_KIND_NEEDS) {
        if (nl_params_check(&info->nl) != NL_OK)
            return NL_EINVAL;
        info->agent_size = nl_agent_size(&info->nl);
    } else {
        if (nl_ql_params_check(&info->ql) != NL_OK)
            return NL_EINVAL;
        info->agent_size = nl_ql_size(&info->ql);
    }
    if (info->agent_size == 0 || info->payload_bytes < 4u)
        return NL_EINVAL;
    return NL_OK;
}

/* Read what is left of the payload (r->left bytes) into the CRC, then the
 * trailer: NL_OK when the stored CRC-32 matches, NL_ECRC, or NL_ETRUNC /
 * a read error. */
static int read_trailer(reader *r)
{
    unsigned char b[4];
    uint32_t crc, stored;

    while (r->left > 0u && r->status == NL_OK) {
        unsigned char sink[256];
        size_t n = r->left < sizeof sink ? (size_t)r->left : sizeof sink;
        r_bytes(r, sink, n);
    }
    crc = ~r->crc;
    r_raw(r, b, 4);
    if (r->status != NL_OK)
        return r->status;   /* NL_ETRUNC or a read error */
    stored = (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 |
             (uint32_t)b[3] << 24;
    return stored == crc ? NL_OK : NL_ECRC;
}

int nl_policy_probe(nl_read_fn read, void *ctx, nl_policy_info *info)
{
    reader r;
    nl_policy_info tmp;

    if (read == NULL)
        return NL_EINVAL;
    r.fn = read;
    r.ctx = ctx;
    return read_header(&r, info != NULL ? info : &tmp);
}

int nl_policy_verify(nl_read_fn read, void *ctx, nl_policy_info *info)
{
    reader r;
    nl_policy_info tmp, *in = info != NULL ? info : &tmp;
    int rc;

    if (read == NULL)
        return NL_EINVAL;
    r.fn = read;
    r.ctx = ctx;
    rc = read_header(&r, in);
    if (rc != NL_OK)
        return rc;
    r.left = in->payload_bytes - 4u;
    return read_trailer(&r);
}

int nl_policy_decode(nl_read_fn read, void *ctx, uint32_t expect_kind,
                     void *mem, size_t size, nl_policy_info *info,
                     void **agent_out)
{
    reader r;
    nl_policy_info tmp, *in = info != NULL ? info : &tmp;
    void *agent = NULL;
    int rc;

    if (read == NULL || mem == NULL)
        return NL_EINVAL;
    if (agent_out != NULL)
        *agent_out = NULL;
    r.fn = read;
    r.ctx = ctx;
    rc = read_header(&r, in);
    if (rc != NL_OK)
        return rc;
    if (expect_kind != 0u && expect_kind != in->kind)
        return NL_EKIND;
    if (size < in->agent_size)
        return NL_ECAPACITY;
    if (in->kind == NL_KIND_NEEDS) {
        nl_agent *a;
        rc = nl_agent_init(mem, size, &in->nl, 0, &a);
        if (rc != NL_OK)
            return rc;
        r.left = in->payload_bytes - 4u;
        decode_needs(&r, a);
        agent = a;
    } else {
        nl_ql *q;
        rc = nl_ql_init(mem, size, &in->ql, 0, &q);
        if (rc != NL_OK)
            return rc;
        r.left = in->payload_bytes - 4u;
        decode_ql(&r, q);
        agent = q;
    }
    if (r.left > 0u)
        r.bad = 1;   /* declared more than the structure holds */
    rc = read_trailer(&r);
    if (rc != NL_OK)
        return rc;
    if (r.bad)
        return NL_EINVAL;
    if (in->kind == NL_KIND_NEEDS) {
        nl_agent *a = (nl_agent *)agent;
        uint32_t i;
        for (i = 0; i < a->p.levels; i++) {
            if (nl__table_validate(&a->tab[i],
                                   a->p.n_primitives + a->lib_count) != NL_OK)
                return NL_EINVAL;
            a->stats.table_full[i] = a->tab[i].full;
        }
    } else {
        nl_ql *q = (nl_ql *)agent;
        if (nl__table_validate(&q->tab, q->p.n_actions) != NL_OK)
            return NL_EINVAL;
    }
    if (agent_out != NULL)
        *agent_out = agent;
    return NL_OK;
}
