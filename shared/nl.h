/*
 * nl.h - the needsbot needs-learning core (and the paper's Q-learning
 * baseline), portable C99, libc + libm only, no I/O, no allocation.
 *
 * This header is the manual.  The algorithm is the one fixed by
 * needs-learning-spec.md sections 1-3 (wave model, needs, coping
 * behaviours, M tables, Q-learning); section numbers below refer to it.
 *
 * Conventions
 *   - Every public name starts with nl_ / NL_.
 *   - Functions that can fail return an int status: NL_OK (0) or a negative
 *     NL_E* code; nl_strerror() turns it into a message a user can act on.
 *   - Memory: the caller owns all storage.  nl_agent_size() says how many
 *     bytes a configuration needs; nl_agent_init() places the agent and all
 *     its tables inside the caller's block and never allocates.  An agent
 *     is freed by freeing (or reusing) that block.
 *   - Determinism: every random draw comes from the PCG32 generator inside
 *     the agent.  The same parameters, seed and inputs give the same
 *     decisions bit for bit on x86-64, aarch64 and armhf (build with
 *     -ffp-contract=off).
 *   - Behaviour ids: 0 .. P-1 are the P primitives (implicit, never stored);
 *     P + i is the i-th composed behaviour in the library.
 *   - Levels are 0-based in the API: level 0 is the basic need (spec n = 1),
 *     level K-1 the top (growth) need.
 */
#ifndef NL_H
#define NL_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ---- capacities (compile-time tunables) -------------------------------- */

/* Most need levels an agent can have (spec: K = 1..4). */
#ifndef NL_MAX_LEVELS
#define NL_MAX_LEVELS 4
#endif

/* Longest coping behaviour any agent can hold; params.len_max <= this. */
#ifndef NL_LEN_MAX_CAP
#define NL_LEN_MAX_CAP 64
#endif

/* ---- status codes -------------------------------------------------------- */

enum nl_status {
    NL_OK = 0,
    NL_EINVAL = -1,     /* a parameter or argument is out of range */
    NL_ESPACE = -2,     /* caller's memory block too small or misaligned */
    NL_EIO = -3,        /* a file could not be opened, read, written or synced */
    NL_ETRUNC = -4,     /* policy data ends before its declared length */
    NL_ECRC = -5,       /* policy data fails its CRC-32 check */
    NL_EVERSION = -6,   /* policy data has a format version we cannot read */
    NL_EMAGIC = -7,     /* not a needsbot policy file (wrong magic number) */
    NL_ECAPACITY = -8,  /* policy needs more memory than the block offered */
    NL_EKIND = -9,      /* policy holds another kind of agent than asked for */
    NL_ESTATE = -10     /* call out of order (e.g. act before begin_episode) */
};

/* Message for a status code: static string, never NULL, names the problem
 * and the fix. */
const char *nl_strerror(int status);

/* ---- RNG: PCG32 (O'Neill), state inside each agent ------------------------ */

typedef struct nl_rng {
    uint64_t state;
    uint64_t inc;
    /* Test seam: when script != NULL, nl_rng_u32 returns script[pos++]
     * until script_len values are used, then falls back to PCG32.  Never
     * saved in a policy file. */
    const uint32_t *script;
    uint32_t script_len;
    uint32_t script_pos;
} nl_rng;

void nl_rng_seed(nl_rng *rng, uint64_t seed, uint64_t stream);
uint32_t nl_rng_u32(nl_rng *rng);
/* Uniform integer in [0, n), n >= 1, unbiased (Lemire's method with
 * rejection). */
uint32_t nl_rng_below(nl_rng *rng, uint32_t n);
/* Uniform double in [0, 1): nl_rng_u32() * 2^-32. */
double nl_rng_unit(nl_rng *rng);

/* ---- spec 1: wave model and needs ------------------------------------------ */

/* Raw wave w(x; L) with steepness k: 1 for x < 0, 0 for x > L, strictly
 * decreasing in between, w(0) = 1, w(L/2) = 0.5, w(L) = 0.  L > 0, k > 0. */
double nl_wave(double x, double L, double k);

typedef struct nl_needs {
    uint32_t levels;               /* K */
    double value[NL_MAX_LEVELS];   /* N_n in [0, 1], larger = needed more */
    double c;                      /* self-realization factor 1 + alpha x_K */
    uint32_t dominant;             /* argmax N_n, ties to the lower level */
} nl_needs;

/* Need values for satisfaction variables x[0..levels-1] (x[n] in
 * [0, L[n]]), wave limits L[], inhibition base alpha, steepness k.
 * Returns NL_OK or NL_EINVAL (levels not in 1..NL_MAX_LEVELS, L <= 0,
 * k <= 0, NULL pointer). */
int nl_needs_eval(const double *x, uint32_t levels, const double *L,
                  double alpha, double k, nl_needs *out);

/* ---- state keys -------------------------------------------------------------- */

/* A 64-bit state key from n discretised bin indices (a fixed, portable
 * hash; tasks may also build keys their own way). */
uint64_t nl_state_key(const int32_t *bins, uint32_t n);

/* ---- spec 2: the needs-learning agent -------------------------------------- */

/* Named changes beyond the spec (bit flags in nl_params.options).  0, the
 * default, is the spec exactly. */
#define NL_OPT_NONE 0u

typedef struct nl_params {
    uint32_t levels;            /* K, 1..NL_MAX_LEVELS (paper: 2) */
    uint32_t n_primitives;      /* P, the task's primitive count, >= 1 */
    uint32_t episodes;          /* E, episodes of the exploration schedule */
    double k;                   /* wave steepness (10) */
    double alpha;               /* self-realization inhibition base (0.8) */
    double L[NL_MAX_LEVELS];    /* wave limits L_n = 1 + 0.5 n (0-based) */
    double r_max;               /* maximum exploration probability (0.9) */
    double lambda;              /* complexity decay h(l) = lambda^(l-2) (0.2) */
    double phi;                 /* failure penalty in delta (1.0) */
    double beta;                /* M update rate; 1 = store the value (1.0) */
    uint32_t len_max;           /* longest composed behaviour (32) */
    uint32_t library_capacity;  /* composed behaviours the library holds (4096) */
    uint32_t table_capacity;    /* M entries per level (state, behaviour) */
    uint32_t options;           /* NL_OPT_* flags, 0 = the spec */
} nl_params;

/* Fill *p with the spec defaults for P primitives and E episodes, K = 2,
 * table_capacity 1 << 16. */
void nl_params_default(nl_params *p, uint32_t n_primitives, uint32_t episodes);

/* NL_OK if every field is in range, else NL_EINVAL. */
int nl_params_check(const nl_params *p);

/* Bytes of caller storage an agent with these params needs (aligned to 16
 * by the caller or not: init aligns inside the block).  0 if the params
 * fail nl_params_check. */
size_t nl_agent_size(const nl_params *p);

typedef struct nl_agent nl_agent;

/* Place a fresh agent (empty library and tables, episode 0) in mem.
 * mem: caller-owned, size bytes >= nl_agent_size(p), outlives the agent.
 * Returns NL_OK and *out, NL_EINVAL for bad params, NL_ESPACE if too small. */
int nl_agent_init(void *mem, size_t size, const nl_params *p, uint64_t seed,
                  nl_agent **out);

/* Start an episode: sets r = r_max (1 - e / E) for the agent's episode
 * counter e (capped by nl_set_exploration_cap) and clears the current
 * behaviour.  NL_OK. */
int nl_begin_episode(nl_agent *a);

/* One step.  (state_key, x) is the state the agent is in now (x has
 * `levels` values).  If the current behaviour still has primitives, return
 * the next one.  Otherwise first finish the previous behaviour (spec 2
 * steps 8-9 with failed = 0, when there was one), then decide afresh in
 * this state (steps 1-6) and return its first primitive.
 * Returns a primitive id in [0, P) or a negative status (NL_ESTATE outside
 * an episode, NL_EINVAL for NULL x). */
int32_t nl_act(nl_agent *a, uint64_t state_key, const double *x);

/* End the episode in (state_key, x): finishes the current behaviour with
 * `failed` (1 if the episode ended in failure, spec step 8) and increments
 * the episode counter.  NL_OK or NL_ESTATE. */
int nl_end_episode(nl_agent *a, uint64_t state_key, const double *x,
                   int failed);

/* Cap the exploration probability r at `cap` from the next episode on
 * (robot learning).  A negative cap removes the cap. */
void nl_set_exploration_cap(nl_agent *a, double cap);

/* What the last nl_act did (valid after nl_act). */
typedef struct nl_decision {
    int decided;           /* 1 if that call started a new behaviour */
    int composed;          /* 1 if the behaviour came from composition (step 5) */
    int greedy;            /* 1 if it was the argmax of M_D (step 6) */
    uint32_t behaviour;    /* behaviour id being executed */
    uint32_t length;       /* its number of primitives */
    uint32_t position;     /* primitives of it already returned */
    double r;              /* exploration probability this episode */
    nl_needs needs;        /* needs at the decision */
} nl_decision;
const nl_decision *nl_last_decision(const nl_agent *a);

typedef struct nl_stats {
    uint32_t episode;                        /* episodes finished */
    uint64_t decisions;                      /* behaviours started */
    uint64_t decisions_by_need[NL_MAX_LEVELS];
    uint64_t composed;                       /* step 5 taken */
    uint64_t library_full;                   /* new behaviour not stored: library full */
    uint64_t table_full[NL_MAX_LEVELS];      /* M entry not stored: table full */
} nl_stats;
const nl_stats *nl_agent_stats(const nl_agent *a);

const nl_params *nl_agent_params(const nl_agent *a);

/* Library and tables, read-only (inspection tools, tests). */
uint32_t nl_library_count(const nl_agent *a);  /* composed behaviours stored */
/* Length of behaviour b (1 for a primitive), 0 if b does not exist. */
uint32_t nl_behaviour_length(const nl_agent *a, uint32_t b);
/* Copy up to cap primitives of b into out; returns its length (0: none). */
uint32_t nl_behaviour_primitives(const nl_agent *a, uint32_t b,
                                 uint32_t *out, uint32_t cap);
uint32_t nl_table_count(const nl_agent *a, uint32_t level);   /* entries */
uint32_t nl_table_states(const nl_agent *a, uint32_t level);  /* distinct states */
/* Entry `index` (0 .. count-1, storage order) of M_level. */
int nl_table_entry(const nl_agent *a, uint32_t level, uint32_t index,
                   uint64_t *state_key, uint32_t *behaviour, double *value);
/* M_level(state, behaviour): NL_OK and *value, or NL_EINVAL if absent. */
int nl_table_lookup(const nl_agent *a, uint32_t level, uint64_t state_key,
                    uint32_t behaviour, double *value);
/* Argmax of M_level(state, .), ties to the first stored: NL_OK, or
 * NL_EINVAL when the state has no entry. */
int nl_table_best(const nl_agent *a, uint32_t level, uint64_t state_key,
                  uint32_t *behaviour, double *value);

/* ---- spec 3: the Q-learning baseline --------------------------------------- */

typedef struct nl_ql_params {
    uint32_t n_actions;        /* primitive actions, >= 1 */
    uint32_t episodes;         /* E of the epsilon schedule */
    double eta;                /* learning rate (0.8) */
    double gamma;              /* discount (0.8) */
    double epsilon;            /* initial random-action probability (0.9) */
    uint32_t table_capacity;   /* Q entries (state, action) */
} nl_ql_params;

void nl_ql_params_default(nl_ql_params *p, uint32_t n_actions,
                          uint32_t episodes);
int nl_ql_params_check(const nl_ql_params *p);
size_t nl_ql_size(const nl_ql_params *p);

typedef struct nl_ql nl_ql;

int nl_ql_init(void *mem, size_t size, const nl_ql_params *p, uint64_t seed,
               nl_ql **out);
int nl_ql_begin_episode(nl_ql *q);
/* One step in state_key.  reward: the reward of the previous action of this
 * episode (ignored on the first call).  Updates Q(s_prev, a_prev) with a
 * bootstrap from state_key, then picks an action epsilon-greedily.
 * Returns an action in [0, n_actions) or a negative status. */
int32_t nl_ql_act(nl_ql *q, uint64_t state_key, double reward);
/* Last update of the episode: terminal = 1 (success or failure) means no
 * bootstrap; 0 (action limit) bootstraps from state_key.  Increments the
 * episode counter. */
int nl_ql_end_episode(nl_ql *q, uint64_t state_key, double reward,
                      int terminal);
const nl_ql_params *nl_ql_get_params(const nl_ql *q);
uint32_t nl_ql_episode(const nl_ql *q);
uint32_t nl_ql_table_count(const nl_ql *q);
uint64_t nl_ql_table_full(const nl_ql *q);
/* Q(s, a): NL_OK and *value, NL_EINVAL if not stored (its value is 0). */
int nl_ql_lookup(const nl_ql *q, uint64_t state_key, uint32_t action,
                 double *value);

/* ---- policy data: the whole agent, versioned, little-endian, CRC-32 -------- */

#define NL_KIND_NEEDS 1u
#define NL_KIND_QL 2u

typedef struct nl_policy_info {
    uint32_t version;          /* format version of the data */
    uint32_t kind;             /* NL_KIND_NEEDS or NL_KIND_QL */
    nl_params nl;              /* kind == NL_KIND_NEEDS */
    nl_ql_params ql;           /* kind == NL_KIND_QL */
    size_t agent_size;         /* bytes nl_*_init needs for it */
    uint64_t payload_bytes;    /* bytes after the header, CRC included */
} nl_policy_info;

/* Streaming callbacks so the core stays free of I/O: write n bytes and
 * return 0 or a negative status; read up to n bytes and return the count
 * read (0 at end) or a negative status. */
typedef int (*nl_write_fn)(void *ctx, const void *data, size_t n);
typedef long (*nl_read_fn)(void *ctx, void *data, size_t n);

/* Encode agent (an nl_agent* or nl_ql*, by kind) through write. */
int nl_policy_encode(uint32_t kind, const void *agent, nl_write_fn write,
                     void *ctx);
/* Read and check only the header: NL_OK and *info, or NL_ETRUNC,
 * NL_EMAGIC, NL_EVERSION, NL_EINVAL (bad params inside). */
int nl_policy_probe(nl_read_fn read, void *ctx, nl_policy_info *info);
/* Decode a whole policy into mem (size bytes): NL_OK and *agent_out, or
 * NL_ETRUNC, NL_ECRC, NL_EMAGIC, NL_EVERSION, NL_ECAPACITY (size <
 * info.agent_size), NL_EKIND (expect_kind != 0 and differs).  On error the
 * block holds no usable agent. */
int nl_policy_decode(nl_read_fn read, void *ctx, uint32_t expect_kind,
                     void *mem, size_t size, nl_policy_info *info,
                     void **agent_out);

/* ---- policy files (nl_policy_io.c: POSIX file I/O, kept apart) ------------- */

/* Atomic save: write path.tmp, fsync, keep the old file as path.bak,
 * rename over path, fsync the directory.  NL_OK or NL_EIO. */
int nl_policy_save(const char *path, uint32_t kind, const void *agent);
/* Header of a policy file (to size the block before loading). */
int nl_policy_file_info(const char *path, nl_policy_info *info);
/* Load a policy file into mem; codes as nl_policy_decode, plus NL_EIO. */
int nl_policy_load(const char *path, uint32_t expect_kind, void *mem,
                   size_t size, nl_policy_info *info, void **agent_out);

#ifdef __cplusplus
}
#endif

#endif /* NL_H */
