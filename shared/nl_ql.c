/*
 * nl_ql.c - spec section 3: the tabular Q-learning baseline over the same
 * sparse table as the M tables.  Q of an absent (s, a) is 0 (a
 * zero-initialised table stored sparsely).
 */
#include <string.h>

#include "nl_internal.h"

#define NL_ALIGN 16u

void nl_ql_params_default(nl_ql_params *p, uint32_t n_actions,
                          uint32_t episodes)
{
    memset(p, 0, sizeof *p);
    p->n_actions = n_actions;
    p->episodes = episodes;
    p->eta = 0.8;
    p->gamma = 0.8;
    p->epsilon = 0.9;
    p->table_capacity = 1u << 16;
}

static int in01(double v)
{
    return v >= 0.0 && v <= 1.0;   /* false for NaN */
}

int nl_ql_params_check(const nl_ql_params *p)
{
    if (p == NULL)
        return NL_EINVAL;
    if (p->n_actions < 1u || p->n_actions >= NL_ID_LIMIT || p->episodes < 1u)
        return NL_EINVAL;
    if (!in01(p->eta) || p->eta == 0.0 || !in01(p->gamma) ||
        !in01(p->epsilon))
        return NL_EINVAL;
    if (p->table_capacity < 1u || p->table_capacity > NL_TABLE_CAPACITY_MAX)
        return NL_EINVAL;
    return NL_OK;
}

static size_t ql_struct_bytes(void)
{
    return (sizeof(struct nl_ql) + (NL_ALIGN - 1u)) & ~(size_t)(NL_ALIGN - 1u);
}

size_t nl_ql_size(const nl_ql_params *p)
{
    uint64_t n;

    if (nl_ql_params_check(p) != NL_OK)
        return 0;
    n = (uint64_t)ql_struct_bytes() + nl__table_bytes(p->table_capacity) +
        (NL_ALIGN - 1u);
    if (sizeof(size_t) < 8u && n > 0x7fffffffu)
        return 0;
    return (size_t)n;
}

int nl_ql_init(void *mem, size_t size, const nl_ql_params *p, uint64_t seed,
               nl_ql **out)
{
    size_t need, shift;
    unsigned char *base;
    nl_ql *q;

    if (mem == NULL || out == NULL || nl_ql_params_check(p) != NL_OK)
        return NL_EINVAL;
    need = nl_ql_size(p);
    if (need == 0)
        return NL_EINVAL;
    if (size < need)
        return NL_ESPACE;
    shift = (size_t)((NL_ALIGN - ((uintptr_t)mem & (NL_ALIGN - 1u))) &
                     (NL_ALIGN - 1u));
    base = (unsigned char *)mem + shift;
    q = (nl_ql *)(void *)base;
    memset(q, 0, sizeof *q);
    q->p = *p;
    nl_rng_seed(&q->rng, seed, NL_QL_RNG_STREAM);
    nl__table_place(&q->tab, base + ql_struct_bytes(), p->table_capacity);
    *out = q;
    return NL_OK;
}

int nl_ql_begin_episode(nl_ql *q)
{
    double eps;

    if (q == NULL)
        return NL_EINVAL;
    eps = q->p.epsilon * (1.0 - (double)q->episode / (double)q->p.episodes);
    q->eps = eps < 0.0 ? 0.0 : eps;
    q->in_episode = 1;
    q->has_prev = 0;
    return NL_OK;
}

/* max_a' Q(s', a'): unseen s' -> 0; else the best stored value, or 0 when
 * some action of s' is not stored (its Q is 0) and the best is negative. */
static double max_q(const nl_ql *q, uint64_t key)
{
    uint32_t s = nl__table_find(&q->tab, key);
    double best;

    if (s == NL_NIL)
        return 0.0;
    best = q->tab.pool[q->tab.heads[s]].value;
    if (best < 0.0 && nl__table_list_len(&q->tab, s) < q->p.n_actions)
        return 0.0;
    return best;
}

static void learn(nl_ql *q, double reward, double boot)
{
    /* target = R + gamma max Q(s', .), then Q += eta (target - Q) */
    double target = reward + q->p.gamma * boot;

    (void)nl__table_learn(&q->tab, q->prev_key, q->prev_action, target,
                          q->p.eta, 1);
}

/* Lowest-numbered action not stored in the list starting at head (one
 * exists: fewer than n_actions are stored). */
static uint32_t lowest_unstored(const nl_ql *q, uint32_t head)
{
    uint32_t a = 0;

    while (nl__table_list_has(&q->tab, head, a))
        a++;
    return a;
}

int32_t nl_ql_act(nl_ql *q, uint64_t state_key, double reward)
{
    uint32_t s, action;
    double u;

    if (q == NULL)
        return NL_EINVAL;
    if (!q->in_episode)
        return NL_ESTATE;
    if (q->has_prev)
        learn(q, reward, max_q(q, state_key));
    u = nl_rng_unit(&q->rng);
    s = nl__table_find(&q->tab, state_key);
    if (u < q->eps || s == NL_NIL) {
        action = nl_rng_below(&q->rng, q->p.n_actions);
    } else {
        uint32_t head = q->tab.heads[s];
        const nl_tentry *best = &q->tab.pool[head];
        if (best->value >= 0.0 ||
            nl__table_list_len(&q->tab, s) >= q->p.n_actions)
            action = best->behaviour;
        else
            action = lowest_unstored(q, head);
    }
    q->has_prev = 1;
    q->prev_key = state_key;
    q->prev_action = action;
    return (int32_t)action;
}

int nl_ql_end_episode(nl_ql *q, uint64_t state_key, double reward,
                      int terminal)
{
    if (q == NULL)
        return NL_EINVAL;
    if (!q->in_episode)
        return NL_ESTATE;
    if (q->has_prev)
        learn(q, reward, terminal ? 0.0 : max_q(q, state_key));
    q->has_prev = 0;
    q->in_episode = 0;
    q->episode++;
    return NL_OK;
}

const nl_ql_params *nl_ql_get_params(const nl_ql *q)
{
    return &q->p;
}

uint32_t nl_ql_episode(const nl_ql *q)
{
    return q->episode;
}

uint32_t nl_ql_table_count(const nl_ql *q)
{
    return q->tab.count;
}

uint32_t nl_ql_table_states(const nl_ql *q)
{
    return q->tab.states;
}

uint64_t nl_ql_table_full(const nl_ql *q)
{
    return q->tab.full;
}

nl_rng *nl_ql_rng(nl_ql *q)
{
    return &q->rng;
}

int nl_ql_lookup(const nl_ql *q, uint64_t state_key, uint32_t action,
                 double *value)
{
    if (q == NULL || value == NULL)
        return NL_EINVAL;
    return nl__table_get(&q->tab, state_key, action, value) ? NL_OK
                                                            : NL_EINVAL;
}
