/* test_table.c - the sparse table behind the M and Q tables (internal
 * API): insert/lookup, the cached best with ties and rescans, full table,
 * memory per entry. */
#include <stdlib.h>

#include "test_core.h"
#include "nl_internal.h"

static nl_table *new_table(uint32_t capacity)
{
    nl_table *t = malloc(sizeof *t);
    void *mem = malloc(nl__table_bytes(capacity));

    assert_non_null(t);
    assert_non_null(mem);
    nl__table_place(t, mem, capacity);
    return t;
}

static void free_table(nl_table *t)
{
    free(t->keys);   /* the block starts with the keys */
    free(t);
}

static uint32_t best_of(const nl_table *t, uint64_t key, double *v)
{
    const nl_tentry *e = nl__table_best(t, key);

    assert_non_null(e);
    if (v)
        *v = e->value;
    return e->behaviour;
}

static void test_insert_lookup(void **state)
{
    nl_table *t = new_table(1000);
    double v;
    uint32_t i;

    (void)state;
    for (i = 0; i < 400; i++)
        assert_int_equal(nl__table_learn(t, (uint64_t)i * 7919u, i % 5u,
                                         (double)i, 1.0, 0), 1);
    assert_int_equal(t->count, 400);
    assert_int_equal(t->states, 400);
    for (i = 0; i < 400; i++) {
        assert_int_equal(nl__table_get(t, (uint64_t)i * 7919u, i % 5u, &v), 1);
        assert_true(v == (double)i);
        assert_int_equal(nl__table_get(t, (uint64_t)i * 7919u, 5u, &v), 0);
    }
    for (i = 0; i < 400; i++) {
        uint64_t key;
        uint32_t b;
        assert_int_equal(nl__table_entry(t, i, &key, &b, &v), NL_OK);
        assert_true(key == (uint64_t)i * 7919u);
        assert_int_equal(b, i % 5u);
        assert_true(v == (double)i);
    }
    assert_int_equal(nl__table_entry(t, 400, NULL, NULL, NULL), NL_EINVAL);
    assert_int_equal(nl__table_get(t, 12345u, 0u, &v), 0);
    assert_null(nl__table_best(t, 12345u));
    /* Key 0 is an ordinary key. */
    assert_int_equal(nl__table_learn(t, 0u, 9u, -1.0, 1.0, 0), 1);
    assert_int_equal(nl__table_get(t, 0u, 9u, &v), 1);
    assert_true(v == -1.0);
    free_table(t);
}

static void test_best_ties_and_rescan(void **state)
{
    nl_table *t = new_table(64);
    uint64_t s = 42u;
    double v;

    (void)state;
    nl__table_learn(t, s, 3u, 0.5, 1.0, 0);
    nl__table_learn(t, s, 2u, 0.5, 1.0, 0);   /* tie: 3 was stored first */
    assert_int_equal(best_of(t, s, &v), 3);
    nl__table_learn(t, s, 7u, 0.7, 1.0, 0);   /* a better new one */
    assert_int_equal(best_of(t, s, &v), 7);
    assert_true(v == 0.7);
    nl__table_learn(t, s, 7u, 0.1, 1.0, 0);   /* best drops: rescan */
    assert_int_equal(best_of(t, s, &v), 3);   /* 3 and 2 tie, 3 first */
    nl__table_learn(t, s, 3u, 0.2, 1.0, 0);   /* drops again */
    assert_int_equal(best_of(t, s, &v), 2);
    nl__table_learn(t, s, 3u, 0.5, 1.0, 0);   /* back to a tie with 2 */
    assert_int_equal(best_of(t, s, &v), 3);   /* stored before 2 */
    nl__table_learn(t, s, 2u, 0.9, 1.0, 0);   /* non-head rises */
    assert_int_equal(best_of(t, s, &v), 2);
    assert_true(v == 0.9);
    nl__table_learn(t, s, 2u, 1.0, 1.0, 0);   /* head rises: stays */
    assert_int_equal(best_of(t, s, &v), 2);
    assert_int_equal(t->count, 3);
    {   /* every entry still finds its state after the moves */
        uint64_t key;
        uint32_t i;
        for (i = 0; i < 3; i++) {
            assert_int_equal(nl__table_entry(t, i, &key, NULL, NULL), NL_OK);
            assert_true(key == s);
        }
    }
    assert_int_equal(nl__table_list_len(t, nl__table_find(t, s)), 3);
    assert_int_equal(nl__table_validate(t, 100u), NL_OK);
    free_table(t);
}

static void test_rates(void **state)
{
    nl_table *t = new_table(16);
    double v;

    (void)state;
    /* absent -> target (M tables) */
    nl__table_learn(t, 1u, 0u, 0.4, 0.5, 0);
    nl__table_get(t, 1u, 0u, &v);
    assert_true(v == 0.4);
    nl__table_learn(t, 1u, 0u, 0.8, 0.5, 0);
    nl__table_get(t, 1u, 0u, &v);
    assert_true(v == 0.4 + 0.5 * (0.8 - 0.4));
    /* absent -> from 0 (Q table) */
    nl__table_learn(t, 2u, 0u, 10.0, 0.8, 1);
    nl__table_get(t, 2u, 0u, &v);
    assert_true(v == 8.0);
    free_table(t);
}

static void test_full_table(void **state)
{
    nl_table *t = new_table(8);   /* 6 slots, at most 5 states */
    uint32_t i, stored = 0;
    double v;

    (void)state;
    for (i = 0; i < 20; i++)
        stored += (uint32_t)nl__table_learn(t, 1000u + i, 1u, 1.0, 1.0, 0);
    assert_int_equal(stored, t->max_states);
    assert_true(t->max_states < t->slots);
    assert_int_equal(t->full, 20u - stored);
    /* Known states still take new behaviours until the pool is full. */
    for (i = 0; i < 20; i++)
        nl__table_learn(t, 1000u, 10u + i, 1.0, 1.0, 0);
    assert_int_equal(t->count, 8);
    assert_int_equal(t->full, 20u - stored + 20u - (8u - stored));
    /* Updates of stored entries still work when full. */
    assert_int_equal(nl__table_learn(t, 1000u, 1u, -3.0, 1.0, 0), 1);
    assert_int_equal(nl__table_get(t, 1000u, 1u, &v), 1);
    assert_true(v == -3.0);
    assert_int_equal(nl__table_validate(t, 100u), NL_OK);
    free_table(t);
}

static void test_many_states(void **state)
{
    uint32_t cap = 200000, i, n = 0;
    nl_table *t = new_table(cap);
    double v;

    (void)state;
    /* Fill to the state limit with random keys, then read all back. */
    for (i = 0; i < t->max_states; i++)
        n += (uint32_t)nl__table_learn(t, (uint64_t)i * 0x9E3779B97F4A7C15ull,
                                       i & 7u, (double)i, 1.0, 0);
    assert_int_equal(n, t->max_states);
    assert_true(t->max_states >= cap / 2u);
    for (i = 0; i < t->max_states; i++) {
        assert_int_equal(nl__table_get(t, (uint64_t)i * 0x9E3779B97F4A7C15ull,
                                       i & 7u, &v), 1);
        assert_true(v == (double)i);
    }
    assert_int_equal(nl__table_validate(t, 8u), NL_OK);
    free_table(t);
}

static void test_bytes_per_entry(void **state)
{
    (void)state;
    /* <= 24 bytes per entry, state slots included. */
    assert_true(nl__table_bytes(1u << 20) <= 24u * (1u << 20));
    assert_true(nl__table_bytes(100000u) <= 24u * 100000u + 8u);
}

int test_table_group(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_insert_lookup),
        cmocka_unit_test(test_best_ties_and_rescan),
        cmocka_unit_test(test_rates),
        cmocka_unit_test(test_full_table),
        cmocka_unit_test(test_many_states),
        cmocka_unit_test(test_bytes_per_entry),
    };
    return cmocka_run_group_tests_name("core: table", tests, NULL, NULL);
}
