/*
 * nl_agent.c - spec section 2: the coping-behaviour library, the M tables
 * and the decision/update procedure (steps 1-9), in caller storage.
 */
#include <string.h>

#include "nl_internal.h"

/* Base of the polynomial sequence hash H(s) = sum (s_i + 1) B^(n-1-i)
 * mod 2^64, composable: H(a b) = H(a) B^len(b) + H(b).  Odd, so every
 * power is odd and invertible; the FNV-64 prime is a well-mixed choice. */
#define NL_HASH_BASE 0x100000001b3ull

/* Largest library capacity: keeps the index (2 slots per behaviour, power
 * of two) and every id far below 2^31. */
#define NL_LIBRARY_CAPACITY_MAX (1u << 24)

/* Alignment of every block inside the caller's memory: covers uint64_t and
 * double on every target. */
#define NL_ALIGN 16u

static size_t align_up(size_t n)
{
    return (n + (NL_ALIGN - 1u)) & ~(size_t)(NL_ALIGN - 1u);
}

void nl_params_default(nl_params *p, uint32_t n_primitives, uint32_t episodes)
{
    uint32_t n;

    memset(p, 0, sizeof *p);
    p->levels = 2;
    p->n_primitives = n_primitives;
    p->episodes = episodes;
    p->k = 10.0;
    p->alpha = 0.8;
    for (n = 0; n < NL_MAX_LEVELS; n++)
        p->L[n] = 1.0 + 0.5 * (double)n;
    p->r_max = 0.9;
    p->lambda = 0.2;
    p->phi = 1.0;
    p->beta = 1.0;
    p->len_max = 32;
    p->library_capacity = 4096;
    p->table_capacity = 1u << 16;
    p->options = NL_OPT_NONE;
}

static int finite(double v)
{
    return v == v && v <= 1.7976931348623157e308 &&
           v >= -1.7976931348623157e308;
}

int nl_params_check(const nl_params *p)
{
    uint32_t n;

    if (p == NULL)
        return NL_EINVAL;
    if (p->levels < 1u || p->levels > NL_MAX_LEVELS)
        return NL_EINVAL;
    if (p->n_primitives < 1u || p->episodes < 1u)
        return NL_EINVAL;
    if (!finite(p->k) || p->k <= 0.0 || !finite(p->alpha) || p->alpha < 0.0)
        return NL_EINVAL;
    for (n = 0; n < p->levels; n++)
        if (!finite(p->L[n]) || p->L[n] <= 0.0)
            return NL_EINVAL;
    if (!finite(p->r_max) || p->r_max < 0.0 || p->r_max > 1.0)
        return NL_EINVAL;
    if (!finite(p->lambda) || p->lambda < 0.0 || p->lambda > 1.0)
        return NL_EINVAL;
    if (!finite(p->phi) || p->phi < 0.0)
        return NL_EINVAL;
    if (!finite(p->beta) || p->beta <= 0.0 || p->beta > 1.0)
        return NL_EINVAL;
    if (p->len_max < 1u || p->len_max > NL_LEN_MAX_CAP)
        return NL_EINVAL;
    if (p->library_capacity > NL_LIBRARY_CAPACITY_MAX)
        return NL_EINVAL;
    if ((uint64_t)p->n_primitives + p->library_capacity >= NL_ID_LIMIT)
        return NL_EINVAL;
    if (p->table_capacity < 1u || p->table_capacity > NL_TABLE_CAPACITY_MAX)
        return NL_EINVAL;
    if (p->options != NL_OPT_NONE)
        return NL_EINVAL;
    return NL_OK;
}

static uint32_t index_slots(uint32_t capacity)
{
    uint32_t n = 2;

    while (n < 2u * capacity)
        n <<= 1;
    return n;
}

/* Layout inside the (aligned) block: agent, library, index, tables.
 * Computed in 64 bits: returns 0 if it does not fit in size_t. */
static size_t layout(const nl_params *p, size_t *off_lib, size_t *off_index,
                     size_t off_tab[NL_MAX_LEVELS])
{
    uint64_t off = align_up(sizeof(struct nl_agent)), tb;
    uint32_t n;

    *off_lib = (size_t)off;
    off += align_up((size_t)p->library_capacity * sizeof(nl_compo));
    *off_index = (size_t)off;
    off += align_up((size_t)index_slots(p->library_capacity) * sizeof(uint32_t));
    tb = (uint64_t)align_up(nl__table_bytes(p->table_capacity));
    for (n = 0; n < p->levels; n++) {
        off_tab[n] = (size_t)off;
        off += tb;
    }
    off += NL_ALIGN - 1u;   /* room to align the block's start */
    if (off > (uint64_t)(size_t)-1)
        return 0;
    return (size_t)off;
}

size_t nl_agent_size(const nl_params *p)
{
    size_t a, b, t[NL_MAX_LEVELS];

    if (nl_params_check(p) != NL_OK)
        return 0;
    /* 32-bit size_t: table_capacity near the maximum may not fit. */
    if (sizeof(size_t) < 8u &&
        (uint64_t)p->table_capacity * 24u * p->levels > 0x7fffffffu)
        return 0;
    return layout(p, &a, &b, t);
}

void nl__agent_derive(nl_agent *a)
{
    uint32_t n;

    for (n = 0; n < NL_MAX_LEVELS; n++)
        nl__wave_consts(n < a->p.levels ? a->p.L[n] : 1.0, a->p.k, &a->wc[n]);
    a->hpow[0] = 1u;
    for (n = 1; n <= NL_LEN_MAX_CAP; n++)
        a->hpow[n] = a->hpow[n - 1u] * NL_HASH_BASE;
}

int nl_agent_init(void *mem, size_t size, const nl_params *p, uint64_t seed,
                  nl_agent **out)
{
    size_t need, off_lib, off_index, off_tab[NL_MAX_LEVELS], shift;
    unsigned char *base;
    nl_agent *a;
    uint32_t n, slots;

    if (mem == NULL || out == NULL || nl_params_check(p) != NL_OK)
        return NL_EINVAL;
    need = nl_agent_size(p);
    if (need == 0)
        return NL_EINVAL;
    if (size < need)
        return NL_ESPACE;
    (void)layout(p, &off_lib, &off_index, off_tab);
    shift = (size_t)((NL_ALIGN - ((uintptr_t)mem & (NL_ALIGN - 1u))) &
                     (NL_ALIGN - 1u));
    base = (unsigned char *)mem + shift;
    a = (nl_agent *)(void *)base;
    memset(a, 0, sizeof *a);
    a->p = *p;
    nl_rng_seed(&a->rng, seed, NL_AGENT_RNG_STREAM);
    a->cap = -1.0;
    a->floor_r = 0.0;
    a->r = 0.0;
    a->cur_id = NL_BEHAVIOUR_NONE;
    nl__agent_derive(a);
    a->lib = (nl_compo *)(void *)(base + off_lib);
    a->lib_count = 0;
    a->lib_index = (uint32_t *)(void *)(base + off_index);
    slots = index_slots(p->library_capacity);
    a->lib_index_mask = slots - 1u;
    for (n = 0; n < slots; n++)
        a->lib_index[n] = NL_NIL;
    for (n = 0; n < p->levels; n++)
        nl__table_place(&a->tab[n], base + off_tab[n], p->table_capacity);
    a->last.behaviour = NL_BEHAVIOUR_NONE;
    *out = a;
    return NL_OK;
}

/* ---- library ---------------------------------------------------------------- */

static uint32_t behaviour_len(const nl_agent *a, uint32_t b)
{
    if (b < a->p.n_primitives)
        return 1u;
    return a->lib[b - a->p.n_primitives].len;
}

static uint64_t behaviour_hash(const nl_agent *a, uint32_t b)
{
    if (b < a->p.n_primitives)
        return (uint64_t)b + 1u;
    return a->lib[b - a->p.n_primitives].hash;
}

/* Write the primitives of b (known to exist) to out; returns the count.
 * Depth-first over the (left, right) tree with an explicit stack: a
 * behaviour of length l has fewer than l pending right halves. */
static uint32_t expand(const nl_agent *a, uint32_t b, uint32_t *out)
{
    uint32_t stack[NL_LEN_MAX_CAP + 1u];
    uint32_t sp = 0, n = 0, P = a->p.n_primitives;

    stack[sp++] = b;
    while (sp > 0u) {
        uint32_t x = stack[--sp];
        while (x >= P) {
            const nl_compo *c = &a->lib[x - P];
            stack[sp++] = c->right;
            x = c->left;
        }
        out[n++] = x;
    }
    return n;
}

static uint32_t index_home(const nl_agent *a, uint64_t h)
{
    return (uint32_t)((h * 0x9e3779b97f4a7c15ull) >> 32) & a->lib_index_mask;
}

/* Find the composed behaviour with hash h and primitives seq[0..len): its
 * library index or NL_NIL; *slot gets the empty index slot ending the probe. */
static uint32_t library_find(nl_agent *a, uint64_t h, const uint32_t *seq,
                             uint32_t len, uint32_t *slot)
{
    uint32_t i = index_home(a, h), c;

    while ((c = a->lib_index[i]) != NL_NIL) {
        const nl_compo *e = &a->lib[c];
        if (e->hash == h && e->len == len &&
            expand(a, a->p.n_primitives + c, a->scratch) == len &&
            memcmp(a->scratch, seq, len * sizeof *seq) == 0)
            return c;
        i = (i + 1u) & a->lib_index_mask;
    }
    *slot = i;
    return NL_NIL;
}

int nl__library_rebuild(nl_agent *a)
{
    uint32_t i, P = a->p.n_primitives, slot;

    if (a->lib_count > a->p.library_capacity)
        return NL_EINVAL;
    for (i = 0; i <= a->lib_index_mask; i++)
        a->lib_index[i] = NL_NIL;
    for (i = 0; i < a->lib_count; i++) {
        nl_compo *c = &a->lib[i];
        uint32_t l;
        if (c->left >= P + i || c->right >= P + i)
            return NL_EINVAL;   /* must be built from earlier behaviours */
        l = behaviour_len(a, c->left) + behaviour_len(a, c->right);
        if (l > a->p.len_max)
            return NL_EINVAL;
        c->len = l;
        c->pad_ = 0;
        c->hash = behaviour_hash(a, c->left) *
                      a->hpow[behaviour_len(a, c->right)] +
                  behaviour_hash(a, c->right);
        expand(a, P + i, a->buf);
        if (library_find(a, c->hash, a->buf, l, &slot) != NL_NIL)
            return NL_EINVAL;   /* a duplicate sequence */
        a->lib_index[slot] = i;
    }
    return NL_OK;
}

/* ---- decision and update ------------------------------------------------------ */

/* Steps 8-9 for the current behaviour, ending in x (failed 0/1). */
static void finish_behaviour(nl_agent *a, const double *x, int failed)
{
    uint32_t D = a->cur_need;
    double delta;

    a->has_cur = 0;
    if (a->cur_id == NL_BEHAVIOUR_NONE)
        return;   /* composed but not stored (library full): no M entry */
    delta = (x[D] - a->start_x) - a->p.phi * (failed ? 1.0 : 0.0);
    (void)nl__table_learn(&a->tab[D], a->start_key, a->cur_id, delta,
                          a->p.beta, 0);
    a->stats.table_full[D] = a->tab[D].full;
}

/* Steps 2-6 in (key, x). */
static void decide(nl_agent *a, uint64_t key, const double *x)
{
    nl_decision *d = &a->last;
    uint32_t n_a = a->p.n_primitives + a->lib_count;
    uint32_t b1, b2, l1, l2, D;
    const nl_tentry *best;
    double u, p;

    nl__needs_c(x, a->p.levels, a->wc, a->p.alpha, &d->needs);
    D = d->needs.dominant;
    b1 = nl_rng_below(&a->rng, n_a);
    b2 = nl_rng_below(&a->rng, n_a);
    u = nl_rng_unit(&a->rng);
    l1 = behaviour_len(a, b1);
    l2 = behaviour_len(a, b2);
    d->decided = 1;
    d->composed = 0;
    d->greedy = 0;
    d->r = a->r;
    if (l1 + l2 <= a->p.len_max) {
        uint32_t i;
        p = 1.0;   /* h(l) = lambda^(l-2) by repeated multiplication */
        for (i = 2; i < l1 + l2; i++)
            p = p * a->p.lambda;
        p = a->r * p;
        if (u < p) {
            uint64_t h = behaviour_hash(a, b1) * a->hpow[l2] +
                         behaviour_hash(a, b2);
            uint32_t c, slot = NL_NIL;
            expand(a, b1, a->buf);
            expand(a, b2, a->buf + l1);
            c = library_find(a, h, a->buf, l1 + l2, &slot);
            if (c != NL_NIL) {
                a->cur_id = a->p.n_primitives + c;
            } else if (a->lib_count < a->p.library_capacity) {
                nl_compo *e = &a->lib[a->lib_count];
                e->hash = h;
                e->left = b1;
                e->right = b2;
                e->len = l1 + l2;
                e->pad_ = 0;
                a->lib_index[slot] = a->lib_count;
                a->cur_id = a->p.n_primitives + a->lib_count++;
            } else {
                a->cur_id = NL_BEHAVIOUR_NONE;
                a->stats.library_full++;
            }
            a->cur_len = l1 + l2;
            a->stats.composed++;
            d->composed = 1;
            goto start;
        }
    }
    best = nl__table_best(&a->tab[D], key);
    if (best != NULL) {
        a->cur_id = best->behaviour;
        d->greedy = 1;
    } else {
        a->cur_id = b1;
    }
    a->cur_len = expand(a, a->cur_id, a->buf);

start:
    a->has_cur = 1;
    a->cur_pos = 0;
    a->cur_need = D;
    a->start_key = key;
    a->start_x = x[D];
    a->stats.decisions++;
    a->stats.decisions_by_need[D]++;
    d->behaviour = a->cur_id;
    d->length = a->cur_len;
}

int nl_begin_episode(nl_agent *a)
{
    double r;

    if (a == NULL)
        return NL_EINVAL;
    /* Step 1: r = r_max (1 - e / E), never negative past E, raised to the
     * floor, then capped. */
    r = a->p.r_max * (1.0 - (double)a->stats.episode / (double)a->p.episodes);
    if (r < 0.0)
        r = 0.0;
    if (r < a->floor_r)
        r = a->floor_r;
    if (a->cap >= 0.0 && r > a->cap)
        r = a->cap;
    a->r = r;
    a->in_episode = 1;
    a->has_cur = 0;
    a->cur_len = 0;
    a->cur_pos = 0;
    return NL_OK;
}

/* 1 if x[0..levels) is there and has no NaN (a NaN would poison M). */
static int x_ok(const nl_agent *a, const double *x)
{
    uint32_t n;

    if (x == NULL)
        return 0;
    for (n = 0; n < a->p.levels; n++)
        if (x[n] != x[n])
            return 0;
    return 1;
}

int32_t nl_act(nl_agent *a, uint64_t state_key, const double *x)
{
    if (a == NULL || !x_ok(a, x))
        return NL_EINVAL;
    if (!a->in_episode)
        return NL_ESTATE;
    if (a->has_cur && a->cur_pos < a->cur_len) {
        a->last.decided = 0;
        a->last.position = ++a->cur_pos;
        return (int32_t)a->buf[a->cur_pos - 1u];
    }
    if (a->has_cur)
        finish_behaviour(a, x, 0);
    decide(a, state_key, x);
    a->last.position = ++a->cur_pos;
    return (int32_t)a->buf[0];
}

int nl_end_episode(nl_agent *a, uint64_t state_key, const double *x,
                   int failed)
{
    (void)state_key;   /* delta uses x only; kept for the callers' symmetry */
    if (a == NULL || !x_ok(a, x))
        return NL_EINVAL;
    if (!a->in_episode)
        return NL_ESTATE;
    if (a->has_cur)
        finish_behaviour(a, x, failed != 0);
    a->in_episode = 0;
    a->cur_len = 0;
    a->cur_pos = 0;
    a->stats.episode++;
    return NL_OK;
}

void nl_set_exploration_cap(nl_agent *a, double cap)
{
    a->cap = cap < 0.0 ? -1.0 : cap;
}

void nl_set_exploration_floor(nl_agent *a, double lowest)
{
    /* NaN or <= 0: none (a NaN r would make every comparison false). */
    a->floor_r = lowest > 0.0 ? lowest : 0.0;
}

const nl_decision *nl_last_decision(const nl_agent *a)
{
    return &a->last;
}

const nl_stats *nl_agent_stats(const nl_agent *a)
{
    return &a->stats;
}

const nl_params *nl_agent_params(const nl_agent *a)
{
    return &a->p;
}

nl_rng *nl_agent_rng(nl_agent *a)
{
    return &a->rng;
}

uint32_t nl_library_count(const nl_agent *a)
{
    return a->lib_count;
}

uint32_t nl_behaviour_length(const nl_agent *a, uint32_t b)
{
    if (b >= a->p.n_primitives + a->lib_count)
        return 0;
    return behaviour_len(a, b);
}

uint32_t nl_behaviour_primitives(const nl_agent *a, uint32_t b,
                                 uint32_t *out, uint32_t cap)
{
    uint32_t tmp[NL_LEN_MAX_CAP], n, i;

    if (b >= a->p.n_primitives + a->lib_count)
        return 0;
    n = expand(a, b, tmp);
    for (i = 0; i < n && i < cap; i++)
        out[i] = tmp[i];
    return n;
}

uint32_t nl_table_count(const nl_agent *a, uint32_t level)
{
    return level < a->p.levels ? a->tab[level].count : 0u;
}

uint32_t nl_table_states(const nl_agent *a, uint32_t level)
{
    return level < a->p.levels ? a->tab[level].states : 0u;
}

int nl_table_entry(const nl_agent *a, uint32_t level, uint32_t index,
                   uint64_t *state_key, uint32_t *behaviour, double *value)
{
    if (level >= a->p.levels)
        return NL_EINVAL;
    return nl__table_entry(&a->tab[level], index, state_key, behaviour, value);
}

int nl_table_lookup(const nl_agent *a, uint32_t level, uint64_t state_key,
                    uint32_t behaviour, double *value)
{
    if (level >= a->p.levels || value == NULL)
        return NL_EINVAL;
    return nl__table_get(&a->tab[level], state_key, behaviour, value)
               ? NL_OK : NL_EINVAL;
}

int nl_table_best(const nl_agent *a, uint32_t level, uint64_t state_key,
                  uint32_t *behaviour, double *value)
{
    const nl_tentry *e;

    if (level >= a->p.levels)
        return NL_EINVAL;
    e = nl__table_best(&a->tab[level], state_key);
    if (e == NULL)
        return NL_EINVAL;
    if (behaviour)
        *behaviour = e->behaviour;
    if (value)
        *value = e->value;
    return NL_OK;
}
