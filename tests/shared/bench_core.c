/*
 * bench_core.c - cost of one decision (decide + the update of the previous
 * behaviour, i.e. one nl_act call that starts a behaviour) with N states
 * already stored in each M table, and the memory per M-table entry.
 *
 * Run under callgrind with --instr-atstart=no --collect-atstart=no (see
 * mk/core.mk): the prefill runs uninstrumented, then only the deciding
 * nl_act calls are collected (CALLGRIND_TOGGLE_COLLECT around each).
 * Usage: bench_core N_STATES [explore|exploit]
 *   explore: episode E/2 of E (r = 0.45: compositions and library lookups)
 *   exploit: episode >= E (r = 0: greedy argmax or b1 only)
 * Prints "measured_calls <n>" for the make recipe, which divides
 * callgrind's instruction total by it.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <valgrind/callgrind.h>

#include "nl.h"
#include "nl_internal.h"

/* The paper's quadruped primitive set: each of 12 motors -d, 0, +d. */
#define BENCH_P 531441u
#define BENCH_EPISODES 200u
/* Deciding calls measured per run. */
#define BENCH_DECISIONS 20000u
/* Share of decisions in an already stored state (the rest are new). */
#define BENCH_HIT_PERCENT 90u
/* Steps per episode: long, so r stays near its starting value. */
#define BENCH_EPISODE_STEPS 20000u

static uint64_t rng_state = 0x853c49e6748fea9bull;

static uint64_t next64(void)   /* splitmix64 */
{
    uint64_t z = (rng_state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

static double unit(void)
{
    return (double)(next64() >> 11) * (1.0 / 9007199254740992.0);
}

static uint64_t state_key(uint32_t i)   /* the i-th stored state */
{
    uint64_t z = (uint64_t)i * 0x9e3779b97f4a7c15ull + 12345u;
    z = (z ^ (z >> 31)) * 0xbf58476d1ce4e5b9ull;
    return z ^ (z >> 29);
}

int main(int argc, char **argv)
{
    uint32_t n_states, i, lv, measured = 0, steps = 0;
    int new_episode = 1;
    int exploit;
    nl_params p, p2;
    nl_agent *a;
    size_t size;
    void *mem;
    double x[2];

    if (argc < 2) {
        fprintf(stderr, "usage: bench_core N_STATES [explore|exploit]\n");
        return 2;
    }
    n_states = (uint32_t)strtoul(argv[1], NULL, 10);
    exploit = argc > 2 && strcmp(argv[2], "exploit") == 0;
    nl_params_default(&p, BENCH_P, BENCH_EPISODES);
    /* A table holds table_capacity / 2 states: room for the prefill and
     * for the states and entries the measured decisions add. */
    p.table_capacity = 2u * (n_states + 2u * BENCH_DECISIONS) + 64u;
    size = nl_agent_size(&p);
    mem = malloc(size);
    if (mem == NULL || nl_agent_init(mem, size, &p, 1u, &a) != NL_OK) {
        fprintf(stderr, "bench_core: cannot place the agent (%zu bytes)\n", size);
        return 1;
    }
    /* Memory per entry from the public API: the size's slope in
     * table_capacity, per level. */
    p2 = p;
    p2.table_capacity = p.table_capacity + 300000u;
    printf("bytes per M-table entry: %.2f (target <= 24; entry 16 B + "
           "state slots; a table holds up to table_capacity/2 states)\n",
           (double)(nl_agent_size(&p2) - size) / (300000.0 * p.levels));

    /* Prefill every level: n_states states, 1-3 behaviours each. */
    for (lv = 0; lv < p.levels; lv++)
        for (i = 0; i < n_states; i++) {
            uint32_t k, nb = 1u + (uint32_t)(next64() % 3u);
            for (k = 0; k < nb; k++)
                nl__table_learn(&a->tab[lv], state_key(i),
                                (uint32_t)(next64() % BENCH_P),
                                unit() - 0.5, 1.0, 0);
        }
    for (i = 0; i < (exploit ? BENCH_EPISODES : BENCH_EPISODES / 2u); i++) {
        nl_begin_episode(a);
        nl_end_episode(a, 0, x, 0);
    }

    CALLGRIND_START_INSTRUMENTATION;
    nl_begin_episode(a);
    while (measured < BENCH_DECISIONS) {
        const nl_decision *d = nl_last_decision(a);
        uint64_t key;
        int decides = new_episode || d->position >= d->length;
        if (next64() % 100u < BENCH_HIT_PERCENT)
            key = state_key((uint32_t)(next64() % (n_states ? n_states : 1u)));
        else
            key = next64();
        x[0] = unit();
        x[1] = 1.5 * unit();
        if (decides) {
            CALLGRIND_TOGGLE_COLLECT;
            (void)nl_act(a, key, x);
            CALLGRIND_TOGGLE_COLLECT;
            measured++;
            new_episode = 0;
        } else {
            (void)nl_act(a, key, x);
        }
        steps++;
        if (steps % BENCH_EPISODE_STEPS == 0u) {
            nl_end_episode(a, key, x, 0);
            nl_begin_episode(a);
            new_episode = 1;
        }
    }
    CALLGRIND_STOP_INSTRUMENTATION;
    printf("mode %s: r = %.3f, %u stored states per table, %u primitives, "
           "library %u, composed %llu of %llu decisions, table_full %llu\n",
           exploit ? "exploit" : "explore", nl_last_decision(a)->r, n_states,
           BENCH_P, nl_library_count(a),
           (unsigned long long)nl_agent_stats(a)->composed,
           (unsigned long long)nl_agent_stats(a)->decisions,
           (unsigned long long)(nl_agent_stats(a)->table_full[0] +
                                nl_agent_stats(a)->table_full[1]));
    printf("measured_calls %u\n", measured);
    free(mem);
    return 0;
}
