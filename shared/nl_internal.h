/*
 * nl_internal.h - layouts and helpers shared by the core's modules (not
 * part of the API: callers use nl.h only).  Kept C99 and self-contained
 * because the cffi build includes every header in shared/.
 */
#ifndef NL_INTERNAL_H
#define NL_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "nl.h"

/* ---- INI key tables (nl_quad.c, nl_servo.c) ------------------------------ */

/* A whole string as a finite double (strtod; spaces around it allowed,
 * nothing else): 0, or -1 when it is not one (or s is NULL).  In
 * nl_quad.c. */
int nl_ini_number(const char *s, double *out);

/* A check's answer: *section and *key (either pointer may be NULL) get s
 * and k; returns st.  In nl_quad.c. */
int nl_ini_report(int st, const char **section, const char **key,
                  const char *s, const char *k);

/* "No entry" in 32-bit index fields. */
#define NL_NIL 0xFFFFFFFFu

/* Marks the end of a state's entry list: the last entry's next is
 * NL_TAIL_BIT | slot, so an entry finds its state (and key) by walking to
 * the end of its list.  Indices and slots stay below 2^30. */
#define NL_TAIL_BIT 0x80000000u

/* Largest table capacity (entries): keeps every byte count below 2^31 * 24
 * and every index below NL_NIL. */
#define NL_TABLE_CAPACITY_MAX (1u << 30)

/* Behaviour ids (and Q actions) stay below 2^31, so bit 31 of a stored id
 * is free for the policy decoder's visited mark. */
#define NL_ID_LIMIT 0x80000000u

/* State slots per table entry, as a ratio: 2/3 of a slot (12 bytes) per
 * 16-byte entry makes 24 bytes per entry; at most 3/4 of the slots are used
 * (linear probing stays short), so a table holds at most table_capacity / 2
 * distinct states. */
#ifndef NL_TABLE_SLOTS_NUM
#define NL_TABLE_SLOTS_NUM 2u
#endif
#ifndef NL_TABLE_SLOTS_DEN
#define NL_TABLE_SLOTS_DEN 3u
#endif

/* ---- wave constants (per level, fixed by L and k) ------------------------ */

typedef struct nl_wave_consts {
    double L, k, half, lo, span;   /* half = L/2, lo = s(-k half), span = s(k half) - lo */
} nl_wave_consts;

void nl__wave_consts(double L, double k, nl_wave_consts *wc);
double nl__wave_c(double x, const nl_wave_consts *wc);
void nl__needs_c(const double *x, uint32_t levels, const nl_wave_consts *wc,
                 double alpha, nl_needs *out);

/* ---- sparse table: state hash + entry pool ------------------------------- */

typedef struct nl_tentry {
    double value;
    uint32_t behaviour;   /* behaviour id / action */
    uint32_t next;        /* next entry of the same state; the last entry
                             holds NL_TAIL_BIT | its state slot */
} nl_tentry;

/*
 * keys[slot] / heads[slot]: open addressing with linear probing over
 * `slots` state slots; heads[slot] == NL_NIL marks an empty slot, else it
 * is the first entry of the state's list.  Invariant: the head is the
 * state's best entry (largest value, ties to the lowest pool index = the
 * first stored), so argmax is O(1).  The pool is append-only: pool index
 * order is storage order.
 */
typedef struct nl_table {
    uint64_t *keys;
    uint32_t *heads;
    nl_tentry *pool;
    uint32_t capacity;     /* pool entries */
    uint32_t slots;        /* state slots */
    uint32_t max_states;   /* states stored before the table counts as full */
    uint32_t count;        /* entries stored */
    uint32_t states;       /* distinct states stored */
    uint64_t full;         /* entries not stored because the table was full */
} nl_table;

uint32_t nl__table_slots(uint32_t capacity);
/* Bytes of storage for a table of `capacity` entries (multiple of 8). */
size_t nl__table_bytes(uint32_t capacity);
/* Place an empty table in mem (8-byte aligned, nl__table_bytes bytes). */
void nl__table_place(nl_table *t, void *mem, uint32_t capacity);
/* Slot of key, or NL_NIL. */
uint32_t nl__table_find(const nl_table *t, uint64_t key);
/* Best entry of key (the list head), or NULL if the state has none. */
const nl_tentry *nl__table_best(const nl_table *t, uint64_t key);
/* Value of (key, b): 1 and *value, or 0 if absent. */
int nl__table_get(const nl_table *t, uint64_t key, uint32_t b, double *value);
/* Learn (key, b) toward target:
 *   present:  v = (rate == 1) ? target : v + rate * (target - v)
 *   absent:   absent_zero ? the same from v = 0.0 : target
 * Returns 1 if stored, 0 if the table was full (t->full counted). */
int nl__table_learn(nl_table *t, uint64_t key, uint32_t b, double target,
                    double rate, int absent_zero);
/* Entries of the state in slot (walks its list). */
uint32_t nl__table_list_len(const nl_table *t, uint32_t slot);
/* 1 if behaviour b is stored in the list starting at head. */
int nl__table_list_has(const nl_table *t, uint32_t head, uint32_t b);
/* Storage-order entry `index` and its state key (walks to its list end). */
int nl__table_entry(const nl_table *t, uint32_t index, uint64_t *key,
                    uint32_t *b, double *value);
/* Check a decoded table: slots reachable by probing, lists disjoint and
 * covering the pool, heads best, behaviours < id_limit.  NL_OK/NL_EINVAL. */
int nl__table_validate(nl_table *t, uint32_t id_limit);

/* ---- the needs agent ----------------------------------------------------- */

typedef struct nl_compo {
    uint64_t hash;     /* polynomial hash of the primitive sequence */
    uint32_t left;     /* behaviour ids: this = left followed by right */
    uint32_t right;
    uint32_t len;      /* primitives */
    uint32_t pad_;
} nl_compo;

struct nl_agent {
    nl_params p;
    nl_rng rng;
    nl_stats stats;
    nl_decision last;
    nl_wave_consts wc[NL_MAX_LEVELS];
    double cap;             /* exploration cap, < 0: none */
    double floor_r;         /* exploration floor, 0: none (not saved) */
    double r;               /* this episode's exploration probability */
    uint32_t in_episode;
    /* the behaviour being executed */
    uint32_t has_cur;       /* a behaviour was started and not yet scored */
    uint32_t cur_id;        /* its id, NL_BEHAVIOUR_NONE if not stored */
    uint32_t cur_len;
    uint32_t cur_pos;       /* primitives returned */
    uint32_t cur_need;      /* D at its start */
    uint64_t start_key;     /* s at its start */
    double start_x;         /* x_D at its start */
    uint32_t buf[NL_LEN_MAX_CAP];       /* its primitives */
    uint32_t scratch[NL_LEN_MAX_CAP];   /* library equality checks */
    uint64_t hpow[NL_LEN_MAX_CAP + 1];  /* NL_HASH_BASE^i */
    /* library of composed behaviours */
    nl_compo *lib;
    uint32_t lib_count;
    uint32_t *lib_index;    /* open addressing, NL_NIL empty */
    uint32_t lib_index_mask;
    nl_table tab[NL_MAX_LEVELS];
};

/* Rebuild the library hash index from lib[0..lib_count) and the derived
 * fields (len, hash); NL_EINVAL if an entry is inconsistent. */
int nl__library_rebuild(nl_agent *a);
/* Derived constants (wave, hash powers) from a->p. */
void nl__agent_derive(nl_agent *a);

/* ---- the Q-learning agent ------------------------------------------------ */

struct nl_ql {
    nl_ql_params p;
    nl_rng rng;
    uint32_t episode;
    uint32_t in_episode;
    uint32_t has_prev;
    uint32_t prev_action;
    uint64_t prev_key;
    double eps;             /* this episode's epsilon */
    nl_table tab;
};

#endif /* NL_INTERNAL_H */
