/*
 * nl_table.c - the sparse (state, behaviour) -> value table behind the M
 * tables and the Q table: an open-addressing hash of 64-bit state keys
 * (linear probing) whose slots point to per-state lists in an append-only
 * entry pool.  The list head is kept as the state's best entry, so the
 * argmax over a state's behaviours never scans the table; a lookup walks
 * only that state's list.  The last entry of a list holds NL_TAIL_BIT |
 * slot instead of an end marker, so an entry finds its state by walking to
 * its list's end (nl_table_entry needs no per-entry key).  Caller storage,
 * no allocation.
 *
 * Memory: 16 bytes per pool entry + 12 bytes per state slot, with
 * 2/3 slot per entry = 24 bytes per entry (NL_TABLE_SLOTS_NUM/DEN).
 */
#include <math.h>

#include "nl_internal.h"

/* Fibonacci hashing constant, 2^64 / golden ratio (odd). */
#define NL_TABLE_MIX 0x9e3779b97f4a7c15ull

static uint32_t home_slot(const nl_table *t, uint64_t key)
{
    uint64_t h = (key ^ (key >> 32)) * NL_TABLE_MIX;
    /* Map the high 32 bits onto [0, slots) without a division. */
    return (uint32_t)(((h >> 32) * (uint64_t)t->slots) >> 32);
}

uint32_t nl__table_slots(uint32_t capacity)
{
    uint64_t s = (uint64_t)capacity * NL_TABLE_SLOTS_NUM / NL_TABLE_SLOTS_DEN;
    return s < 2u ? 2u : (uint32_t)s;   /* >= 2: one slot always stays empty */
}

size_t nl__table_bytes(uint32_t capacity)
{
    size_t slots = nl__table_slots(capacity);
    size_t b = slots * sizeof(uint64_t) + slots * sizeof(uint32_t);

    b = (b + 7u) & ~(size_t)7u;
    return b + (size_t)capacity * sizeof(nl_tentry);
}

void nl__table_place(nl_table *t, void *mem, uint32_t capacity)
{
    unsigned char *m = (unsigned char *)mem;
    uint32_t i, slots = nl__table_slots(capacity);
    size_t off;

    t->capacity = capacity;
    t->slots = slots;
    /* 3/4 load keeps linear probing at a few probes on average; at least
     * one slot stays empty so every probe sequence ends. */
    t->max_states = slots - slots / 4u;
    if (t->max_states >= slots)
        t->max_states = slots - 1u;
    t->count = 0;
    t->states = 0;
    t->full = 0;
    t->keys = (uint64_t *)(void *)m;
    t->heads = (uint32_t *)(void *)(m + (size_t)slots * sizeof(uint64_t));
    off = (size_t)slots * (sizeof(uint64_t) + sizeof(uint32_t));
    off = (off + 7u) & ~(size_t)7u;
    t->pool = (nl_tentry *)(void *)(m + off);
    for (i = 0; i < slots; i++) {
        t->keys[i] = 0;
        t->heads[i] = NL_NIL;
    }
}

uint32_t nl__table_find(const nl_table *t, uint64_t key)
{
    uint32_t i = home_slot(t, key);

    while (t->heads[i] != NL_NIL) {
        if (t->keys[i] == key)
            return i;
        if (++i == t->slots)
            i = 0;
    }
    return NL_NIL;
}

const nl_tentry *nl__table_best(const nl_table *t, uint64_t key)
{
    uint32_t s = nl__table_find(t, key);

    return s == NL_NIL ? NULL : &t->pool[t->heads[s]];
}

int nl__table_get(const nl_table *t, uint64_t key, uint32_t b, double *value)
{
    uint32_t s = nl__table_find(t, key), e;

    if (s == NL_NIL)
        return 0;
    for (e = t->heads[s]; !(e & NL_TAIL_BIT); e = t->pool[e].next)
        if (t->pool[e].behaviour == b) {
            *value = t->pool[e].value;
            return 1;
        }
    return 0;
}

/* a beats b: larger value, ties to the lower pool index (stored first). */
static int better(const nl_tentry *pool, uint32_t a, uint32_t b)
{
    return pool[a].value > pool[b].value ||
           (pool[a].value == pool[b].value && a < b);
}

/* The head's value dropped: find the best of the list, move it to the front. */
static void rescan(nl_table *t, uint32_t slot)
{
    nl_tentry *pool = t->pool;
    uint32_t head = t->heads[slot], best = head, best_pred = NL_NIL;
    uint32_t pred = head, e = pool[head].next;

    while (!(e & NL_TAIL_BIT)) {
        if (better(pool, e, best)) {
            best = e;
            best_pred = pred;
        }
        pred = e;
        e = pool[e].next;
    }
    if (best != head) {
        pool[best_pred].next = pool[best].next;
        pool[best].next = head;
        t->heads[slot] = best;
    }
}

int nl__table_learn(nl_table *t, uint64_t key, uint32_t b, double target,
                    double rate, int absent_zero)
{
    nl_tentry *pool = t->pool;
    uint32_t i = home_slot(t, key), head, e, pred, n;
    double v, old;

    while (t->heads[i] != NL_NIL) {
        if (t->keys[i] == key)
            goto found;
        if (++i == t->slots)
            i = 0;
    }
    /* New state (i is the empty slot ending the probe). */
    if (t->count >= t->capacity || t->states >= t->max_states) {
        t->full++;
        return 0;
    }
    v = target;
    if (absent_zero && rate != 1.0)
        v = 0.0 + rate * (target - 0.0);
    n = t->count++;
    pool[n].value = v;
    pool[n].behaviour = b;
    pool[n].next = NL_TAIL_BIT | i;
    t->keys[i] = key;
    t->heads[i] = n;
    t->states++;
    return 1;

found:
    head = t->heads[i];
    pred = NL_NIL;
    for (e = head; !(e & NL_TAIL_BIT) && pool[e].behaviour != b;
         e = pool[e].next)
        pred = e;
    if (e & NL_TAIL_BIT) {
        /* New behaviour of a known state. */
        if (t->count >= t->capacity) {
            t->full++;
            return 0;
        }
        v = target;
        if (absent_zero && rate != 1.0)
            v = 0.0 + rate * (target - 0.0);
        n = t->count++;
        pool[n].value = v;
        pool[n].behaviour = b;
        if (v > pool[head].value) {   /* n > head: a tie keeps the head */
            pool[n].next = head;
            t->heads[i] = n;
        } else {
            pool[n].next = pool[head].next;
            pool[head].next = n;
        }
        return 1;
    }
    old = pool[e].value;
    v = rate == 1.0 ? target : old + rate * (target - old);
    pool[e].value = v;
    if (e == head) {
        if (v < old)
            rescan(t, i);
    } else if (better(pool, e, head)) {
        pool[pred].next = pool[e].next;
        pool[e].next = head;
        t->heads[i] = e;
    }
    return 1;
}

uint32_t nl__table_list_len(const nl_table *t, uint32_t slot)
{
    uint32_t n = 0, e;

    for (e = t->heads[slot]; !(e & NL_TAIL_BIT); e = t->pool[e].next)
        n++;
    return n;
}

int nl__table_list_has(const nl_table *t, uint32_t head, uint32_t b)
{
    uint32_t e;

    for (e = head; !(e & NL_TAIL_BIT); e = t->pool[e].next)
        if (t->pool[e].behaviour == b)
            return 1;
    return 0;
}

int nl__table_entry(const nl_table *t, uint32_t index, uint64_t *key,
                    uint32_t *b, double *value)
{
    uint32_t e;

    if (index >= t->count)
        return NL_EINVAL;
    /* Walk to the end of the entry's list: it names the state slot. */
    for (e = index; !(t->pool[e].next & NL_TAIL_BIT); e = t->pool[e].next)
        ;
    if (key)
        *key = t->keys[t->pool[e].next & ~NL_TAIL_BIT];
    if (b)
        *b = t->pool[index].behaviour;
    if (value)
        *value = t->pool[index].value;
    return NL_OK;
}

int nl__table_validate(nl_table *t, uint32_t id_limit)
{
    nl_tentry *pool = t->pool;
    uint32_t s, e, states = 0, seen = 0;
    int ok = 1;

    if (t->count > t->capacity || t->states > t->max_states)
        return NL_EINVAL;
    for (s = 0; s < t->slots && ok; s++) {
        uint32_t head = t->heads[s], best, last = NL_NIL;
        if (head == NL_NIL)
            continue;
        states++;
        if (head >= t->count || nl__table_find(t, t->keys[s]) != s) {
            ok = 0;   /* bad head, unreachable by probing, or a duplicate key */
            break;
        }
        best = head;
        for (e = head; !(e & NL_TAIL_BIT); e = pool[e].next) {
            /* A value that is no number would break the head-is-best
             * order of every later update (nothing compares above NaN). */
            if (e >= t->count || (pool[e].behaviour & NL_ID_LIMIT) ||
                pool[e].behaviour >= id_limit || !isfinite(pool[e].value)) {
                ok = 0;   /* bad index, a second visit, a bad id or value */
                break;
            }
            pool[e].behaviour |= NL_ID_LIMIT;   /* visited */
            seen++;
            last = e;
            if (e != head && better(pool, e, best))
                best = e;
        }
        /* The list must end in its own slot, and start with its best. */
        if (ok && (e != (NL_TAIL_BIT | s) || last == NL_NIL || best != head))
            ok = 0;
    }
    /* Clear the marks (only entries below count were marked). */
    for (e = 0; e < t->count; e++)
        pool[e].behaviour &= ~NL_ID_LIMIT;
    if (!ok || states != t->states || seen != t->count)
        return NL_EINVAL;
    return NL_OK;
}
