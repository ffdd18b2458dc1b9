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

/* PCG32 stream selector of every needs agent's / Q agent's RNG:
 * nl_agent_init calls nl_rng_seed(rng, seed, NL_AGENT_RNG_STREAM),
 * nl_ql_init nl_rng_seed(rng, seed, NL_QL_RNG_STREAM). */
#define NL_AGENT_RNG_STREAM 0x6e6565647362ull   /* "needsb" */
#define NL_QL_RNG_STREAM 0x716c6561726eull      /* "qlearn" */

/* Seed as PCG32's reference srandom: state = 0, inc = 2 stream + 1, one
 * step, state += seed, one step.  Clears any script. */
void nl_rng_seed(nl_rng *rng, uint64_t seed, uint64_t stream);
/* Next 32 random bits (PCG32 XSH-RR), or the next scripted value. */
uint32_t nl_rng_u32(nl_rng *rng);
/* Uniform integer in [0, n), n >= 1, unbiased (Lemire's method with
 * rejection: x = u32, m = x n, redraw while (m mod 2^32) < 2^32 mod n;
 * result m >> 32).  n <= 1 returns 0 and draws nothing. */
uint32_t nl_rng_below(nl_rng *rng, uint32_t n);
/* Uniform double in [0, 1): nl_rng_u32() * 2^-32 (exact). */
double nl_rng_unit(nl_rng *rng);
/* Test seam: the next n values of nl_rng_u32 come from values[] (caller
 * storage, must outlive its use), then PCG32 resumes where it was.  NULL
 * removes a script.  Draw values for nl_rng_below(n) = j with
 * x = ceil(j * 2^32 / n) when 2^32 mod n is 0 (n a power of two), else
 * pick x with (x * n) >> 32 == j and (uint32_t)(x * n) >= 2^32 mod n. */
void nl_rng_script(nl_rng *rng, const uint32_t *values, uint32_t n);

/* ---- spec 1: wave model and needs ------------------------------------------ */

/* Raw wave w(x; L) with steepness k: 1 for x < 0, 0 for x > L, strictly
 * decreasing in between, w(0) = 1 and w(L) = 0 exactly, w(L/2) = 0.5 to
 * within 1e-15 (rounding of the logistic).  L > 0, k > 0. */
double nl_wave(double x, double L, double k);
/* Exactly (every operation in this order, IEEE double, no FMA):
 *   half = L * 0.5;  lo = nl_logistic(-(k * half));
 *   span = nl_logistic(k * half) - lo;
 *   w = (nl_logistic(k * (half - x)) - lo) / span, clamped to [0, 1];
 * with nl_logistic(z) = 1.0 / (1.0 + nl_exp(-z)). */

/* e^z, deterministic: the same bits on every IEEE-754 target (libm exp()
 * is not: glibc picks an FMA or non-FMA path by CPU at run time).  Cody-Waite
 * reduction z = n ln2 + r (n = floor(z / ln2 + 0.5), ln2 split in two
 * parts), Taylor series of e^r to degree 13 in Horner order, then
 * ldexp(., n).  Relative error below 1e-15.  +inf above 709.78, 0 below
 * -745.2, NaN for NaN. */
double nl_exp(double z);
/* The logistic s(z) = 1 / (1 + nl_exp(-z)). */
double nl_logistic(double z);

typedef struct nl_needs {
    uint32_t levels;               /* K */
    double value[NL_MAX_LEVELS];   /* N_n in [0, 1], larger = needed more */
    double c;                      /* self-realization factor 1 + alpha x_K */
    uint32_t dominant;             /* argmax N_n, ties to the lower level */
} nl_needs;

/* Need values for satisfaction variables x[0..levels-1] (x[n] in
 * [0, L[n]]), wave limits L[], inhibition base alpha, steepness k.
 * Exactly: c = 1 + alpha * x[K-1]; N_0 = w(x[0]; L[0]); for n >= 1,
 * inhibit = 1.0, then inhibit = inhibit * (1 - w(c * x[m]; L[m])) for
 * m = 0 .. n-1 in order, N_n = w(x[n]; L[n]) * inhibit; dominant = the
 * first n with the largest N_n (ties to the lower level).  value[n] for
 * n >= K is 0.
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

/* Behaviour id of a composed behaviour that was executed but not stored
 * (library full, spec step 5): its outcome goes into no M table. */
#define NL_BEHAVIOUR_NONE 0xFFFFFFFFu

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
    uint32_t table_capacity;    /* M entries per level (state, behaviour),
                                   1 .. 2^30; a table also holds at most
                                   about table_capacity / 2 distinct states
                                   (24 bytes per entry in all) */
    uint32_t options;           /* NL_OPT_* flags, 0 = the spec */
} nl_params;

/* Fill *p with the spec defaults for P primitives and E episodes, K = 2,
 * table_capacity 1 << 16. */
void nl_params_default(nl_params *p, uint32_t n_primitives, uint32_t episodes);

/* NL_OK if every field is in range, else NL_EINVAL: levels 1..NL_MAX_LEVELS,
 * P >= 1, E >= 1, k > 0, alpha >= 0, L[0..K) > 0 (all finite), r_max and
 * lambda in [0, 1], phi >= 0, beta in (0, 1], len_max 1..NL_LEN_MAX_CAP,
 * library_capacity <= 2^24 with P + library_capacity < 2^31,
 * table_capacity 1..2^30, options == 0 (no flags defined yet). */
int nl_params_check(const nl_params *p);

/* Bytes of caller storage an agent with these params needs (aligned to 16
 * by the caller or not: init aligns inside the block).  0 if the params
 * fail nl_params_check, or (32-bit targets) the tables would pass 2 GB. */
size_t nl_agent_size(const nl_params *p);

typedef struct nl_agent nl_agent;

/* Place a fresh agent (empty library and tables, episode 0) in mem.
 * mem: caller-owned, size bytes >= nl_agent_size(p), outlives the agent.
 * Returns NL_OK and *out, NL_EINVAL for bad params, NL_ESPACE if too small. */
int nl_agent_init(void *mem, size_t size, const nl_params *p, uint64_t seed,
                  nl_agent **out);

/* Start an episode: sets r = r_max (1 - e / E) for the agent's episode
 * counter e (capped by nl_set_exploration_cap) and clears the current
 * behaviour.  Called inside an episode, it drops the behaviour in progress
 * without scoring it (no M update).  NL_OK (NL_EINVAL for NULL). */
int nl_begin_episode(nl_agent *a);

/*
 * The decision (spec 2 steps 1-6), exactly:
 *   r = r_max * (1.0 - (double)e / (double)E), 0 if negative, then
 *       max(r, lowest) under nl_set_exploration_floor, then min(r, cap)
 *       under nl_set_exploration_cap (set at begin_episode);
 *   needs from x as nl_needs_eval with the params L, alpha, k; D dominant;
 *   RNG draws, always these three in this order:
 *       b1 = nl_rng_below(n_A), b2 = nl_rng_below(n_A), u = nl_rng_unit()
 *       with n_A = P + nl_library_count() (composed behaviour i = P + i;
       nl_rng_below(1) draws nothing, so with n_A = 1 only u is drawn);
 *   l = len(b1) + len(b2); if l <= len_max: h = 1.0 multiplied (l - 2)
 *       times by lambda, p = r * h, and if u < p: b = b1 followed by b2
 *       (an existing composed behaviour with the same primitives is
 *       reused, else b is stored if the library has room, else executed
 *       as NL_BEHAVIOUR_NONE and stats.library_full counted);
 *   otherwise the best of M_D(s, .) (ties: first stored) if M_D has s,
 *       else b1.
 * The update (steps 8-9) when the behaviour ends:
 *   delta = (x_end[D] - x_start[D]) - phi * failed   (failed 0.0 or 1.0)
 *   M_D(s, b) = delta if absent, else M + beta * (delta - M), where
 *   beta == 1.0 stores delta exactly.  A full table stores nothing new
 *   and counts stats.table_full[D].
 */

/* One step.  (state_key, x) is the state the agent is in now (x has
 * `levels` values).  If the current behaviour still has primitives, return
 * the next one.  Otherwise first finish the previous behaviour (spec 2
 * steps 8-9 with failed = 0, when there was one), then decide afresh in
 * this state (steps 1-6) and return its first primitive.
 * Returns a primitive id in [0, P) or a negative status (NL_ESTATE outside
 * an episode, NL_EINVAL for NULL a or x, or a NaN in x; nothing changes). */
int32_t nl_act(nl_agent *a, uint64_t state_key, const double *x);

/* End the episode in (state_key, x): finishes the current behaviour with
 * `failed` (1 if the episode ended in failure, spec step 8) and increments
 * the episode counter.  delta uses x only: state_key is not needed (kept
 * for symmetry with nl_act).  NL_OK, NL_ESTATE outside an episode, NL_EINVAL
 * for NULL x or a NaN in x (the episode then stays open). */
int nl_end_episode(nl_agent *a, uint64_t state_key, const double *x,
                   int failed);

/* Cap the exploration probability r at `cap` from the next episode on
 * (robot learning).  A negative cap removes the cap. */
void nl_set_exploration_cap(nl_agent *a, double cap);

/* Keep the exploration probability at least `lowest` from the next episode
 * on, before the cap: r = min(max(r_max (1 - e / E), lowest), cap).  For
 * learning on past the schedule's E episodes (robot learning from a
 * policy trained in simulation), where the schedule's r is 0 and the agent
 * composes nothing new.  Not saved in policy files (the firmware sets it
 * at every start, as the cap); 0 or less (the default): the schedule
 * alone. */
void nl_set_exploration_floor(nl_agent *a, double lowest);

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

/* The agent's RNG (for example to script draws in tests with
 * nl_rng_script).  Reseeding it changes all later decisions. */
nl_rng *nl_agent_rng(nl_agent *a);

/* Library and tables, read-only (inspection tools, tests). */
uint32_t nl_library_count(const nl_agent *a);  /* composed behaviours stored */
/* Length of behaviour b (1 for a primitive), 0 if b does not exist. */
uint32_t nl_behaviour_length(const nl_agent *a, uint32_t b);
/* Copy up to cap primitives of b into out; returns its length (0: none). */
uint32_t nl_behaviour_primitives(const nl_agent *a, uint32_t b,
                                 uint32_t *out, uint32_t cap);
uint32_t nl_table_count(const nl_agent *a, uint32_t level);   /* entries */
uint32_t nl_table_states(const nl_agent *a, uint32_t level);  /* distinct states */
/* Entry `index` (0 .. count-1, storage order = the order entries were
 * first stored) of M_level: NL_OK, or NL_EINVAL past the end.  O(entries
 * of that state) per call. */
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
    uint32_t table_capacity;   /* Q entries (state, action), 1 .. 2^30; at most
                                  about table_capacity / 2 distinct states */
} nl_ql_params;

/* Fill *p with the spec defaults (eta 0.8, gamma 0.8, epsilon 0.9) for
 * n_actions actions and E = episodes, table_capacity 1 << 16. */
void nl_ql_params_default(nl_ql_params *p, uint32_t n_actions,
                          uint32_t episodes);
/* NL_OK if every field is in range (n_actions >= 1, episodes >= 1, eta in
 * (0, 1], gamma and epsilon in [0, 1], table_capacity 1 .. 2^30), else
 * NL_EINVAL. */
int nl_ql_params_check(const nl_ql_params *p);
/* Bytes of caller storage a Q agent needs (init aligns inside); 0 if the
 * params fail nl_ql_params_check. */
size_t nl_ql_size(const nl_ql_params *p);

typedef struct nl_ql nl_ql;

/* Place a fresh Q agent (empty table, episode 0) in mem (caller-owned,
 * size >= nl_ql_size(p)).  NL_OK and *out, NL_EINVAL, or NL_ESPACE. */
int nl_ql_init(void *mem, size_t size, const nl_ql_params *p, uint64_t seed,
               nl_ql **out);
/* Start an episode: epsilon_e for the episode counter e; forgets the
 * previous (s, a).  NL_OK (NL_EINVAL for NULL). */
int nl_ql_begin_episode(nl_ql *q);
/*
 * The Q-learning step, exactly:
 *   epsilon_e = epsilon * (1.0 - (double)e / (double)E), 0 if negative
 *       (set at begin_episode);
 *   update of (s_prev, a_prev) when there is one:
 *       target = R + gamma * maxQ(s)   (terminal at episode end: R)
 *       Q = Q + eta * (target - Q), with Q = 0.0 when absent; eta == 1.0
 *       stores the target exactly; a full table stores nothing new and
 *       counts nl_ql_table_full;
 *   maxQ(s) = 0 for an unseen s; else the best stored value, but 0 when it
 *       is negative and fewer than n_actions actions of s are stored (the
 *       unstored ones have Q = 0);
 *   action, RNG draws in this order: u = nl_rng_unit(); if u < epsilon_e
 *       or s is unseen: a = nl_rng_below(n_actions); else greedy.
 *   [reading] greedy: the best stored action (ties: first stored) if its
 *       value >= 0 or all n_actions are stored, else the lowest-numbered
 *       unstored action (its Q = 0 beats every stored, negative one).
 */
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
/* Inspection: params, episodes finished, Q entries stored. */
const nl_ql_params *nl_ql_get_params(const nl_ql *q);
uint32_t nl_ql_episode(const nl_ql *q);
uint32_t nl_ql_table_count(const nl_ql *q);
uint32_t nl_ql_table_states(const nl_ql *q);   /* distinct states stored */
uint64_t nl_ql_table_full(const nl_ql *q);   /* updates not stored: table full */
/* The agent's RNG (test seam, see nl_rng_script). */
nl_rng *nl_ql_rng(nl_ql *q);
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

/* CRC-32 (IEEE 802.3: reflected polynomial 0xEDB88320, initial and final
 * XOR 0xFFFFFFFF; "123456789" -> 0xCBF43926) of n bytes: the policy
 * trailer is this over every byte before it. */
uint32_t nl_crc32(const void *data, size_t n);

/* Policy data, format version 1 (all integers little-endian, doubles as
 * their IEEE-754 bits): "NBPOLICY", u32 version, u32 kind, the params
 * field by field, u64 payload_bytes, the payload (RNG state, episode
 * counter, statistics, behaviour in progress, library, tables), u32
 * CRC-32.  A decoded agent continues exactly as the saved one would.
 * Decode checks, in order: magic (NL_EMAGIC; a short prefix of it:
 * NL_ETRUNC), version (NL_EVERSION), kind (NL_EKIND), params (NL_EINVAL),
 * block size (NL_ECAPACITY), length (NL_ETRUNC), CRC (NL_ECRC), then the
 * structure (NL_EINVAL: consistent CRC but contents that do not fit,
 * among them a table value, exploration probability or cap that is NaN or
 * infinite). */

/* Encode agent (an nl_agent* or nl_ql*, by kind) through write (called
 * with chunks of up to 512 bytes).  NL_OK, NL_EINVAL (NULL or unknown
 * kind), or the first negative status write returned. */
int nl_policy_encode(uint32_t kind, const void *agent, nl_write_fn write,
                     void *ctx);
/* Read and check only the header: NL_OK and *info, or NL_ETRUNC,
 * NL_EMAGIC, NL_EVERSION, NL_EKIND (unknown kind), NL_EINVAL (bad params
 * inside), or a negative status from read. */
int nl_policy_probe(nl_read_fn read, void *ctx, nl_policy_info *info);
/* Decode a whole policy into mem (size bytes): NL_OK and *agent_out, or
 * NL_ETRUNC, NL_ECRC, NL_EMAGIC, NL_EVERSION, NL_ECAPACITY (size <
 * info.agent_size), NL_EKIND (expect_kind != 0 and differs).  On error the
 * block holds no usable agent. */
int nl_policy_decode(nl_read_fn read, void *ctx, uint32_t expect_kind,
                     void *mem, size_t size, nl_policy_info *info,
                     void **agent_out);

/* Check policy data without decoding it (no memory block needed): the
 * header as nl_policy_probe, then every payload byte through the CRC-32
 * and the trailer.  NL_OK (and *info, if not NULL) when the data is whole
 * and undamaged, i.e. would load; else NL_ETRUNC, NL_ECRC, NL_EMAGIC,
 * NL_EVERSION, NL_EKIND, NL_EINVAL (bad params in the header) or a
 * negative status from read.  The structure checks that only a decode
 * can make (NL_EINVAL after the CRC) are not repeated: data with a good
 * CRC-32 was written whole by nl_policy_encode. */
int nl_policy_verify(nl_read_fn read, void *ctx, nl_policy_info *info);

/* ---- policy files (nl_policy_io.c: POSIX file I/O, kept apart) ------------- */

/* Save agent (kind NL_KIND_NEEDS or NL_KIND_QL) to the file path, keeping
 * the previous good file as path.bak.
 *
 * The rule: a save never removes the last file that loads.  A loader that
 * tries path, then path.bak (the firmware's resume does), finds at every
 * instant of the save -- the process killed or the power cut at any
 * point -- a file that loads and holds either the new agent or the one it
 * found before the save began.  Steps, in this order:
 *   1. write path.tmp (mode 0644), fsync it, close it: the new data is on
 *      disk before any name a loader reads points to it;
 *   2. if path loads (nl_policy_verify: header and CRC-32), it becomes the
 *      .bak: link path to path.bak.tmp, rename that over path.bak (the
 *      .bak is replaced in one step, never missing; path is untouched;
 *      nothing to do when path.bak already is path, as a save killed
 *      between steps 2 and 3 leaves it).
 *      If path is missing or does not load, the existing .bak is kept as
 *      it is: it is the last good file, and replacing it with a damaged
 *      path would leave nothing to load if step 3 never happens;
 *   3. rename path.tmp over path (atomic);
 *   4. fsync the directory, so the new names are on disk before NL_OK.
 * Every name a loader reads only ever points to a file that was fsynced
 * whole (step 1 of this or an earlier save), so any subset of the
 * directory changes reaching the disk before a power cut leaves a good
 * file under path or path.bak.  Where the file system has no hard links
 * (FAT), step 2 renames path over path.bak instead: path is missing until
 * step 3 and path.bak holds the same agent meanwhile.  Stale path.tmp or
 * path.bak.tmp files left by a killed save are replaced by the next one;
 * neither is ever loaded.
 *
 * Returns NL_OK; NL_EIO when a step fails (path.tmp removed; path and
 * path.bak as before, except that on a file system without hard links
 * path may already have become path.bak); NL_EINVAL for NULL, an unknown
 * kind or a path longer than 4087 bytes.  The caller keeps agent. */
int nl_policy_save(const char *path, uint32_t kind, const void *agent);
/* Check a policy file without loading it: nl_policy_verify on its bytes.
 * NL_OK (and *info, if not NULL) when the file would load; its codes,
 * plus NL_EIO (cannot open or read) and NL_EINVAL (path NULL). */
int nl_policy_file_verify(const char *path, nl_policy_info *info);
/* Header of a policy file (to size the block before loading). */
int nl_policy_file_info(const char *path, nl_policy_info *info);
/* Load a policy file into mem; codes as nl_policy_decode, plus NL_EIO. */
int nl_policy_load(const char *path, uint32_t expect_kind, void *mem,
                   size_t size, nl_policy_info *info, void **agent_out);

#ifdef __cplusplus
}
#endif

#endif /* NL_H */
