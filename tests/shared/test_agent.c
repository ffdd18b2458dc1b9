/* test_agent.c - spec 2 through the public API: exploration and
 * composition on a scripted RNG, library reuse and the full library, the
 * M update with beta and phi, the dominant need's table, a full table,
 * the r schedule, determinism, errors. */
#include <math.h>
#include <string.h>

#include "test_core.h"

#define P 4u   /* primitives in these tests */

static nl_params params(void)
{
    nl_params p;

    nl_params_default(&p, P, 10);
    p.library_capacity = 16;
    p.table_capacity = 64;
    return p;
}

/* Script: a decision's three draws (b1, b2, u) with n_A behaviours. */
static void script3(uint32_t *s, uint32_t b1, uint32_t b2, double u,
                    uint32_t n_a)
{
    s[0] = script_below(b1, n_a);
    s[1] = script_below(b2, n_a);
    s[2] = script_unit(u);
}

/* nl_act that must decide, then the rest of its behaviour; prims[] gets
 * all primitives; returns the behaviour length. */
static uint32_t run(nl_agent *a, uint64_t key, const double *x,
                    uint32_t *prims)
{
    const nl_decision *d;
    uint32_t i, len;
    int32_t pr = nl_act(a, key, x);

    assert_true(pr >= 0);
    d = nl_last_decision(a);
    assert_int_equal(d->decided, 1);
    len = d->length;
    prims[0] = (uint32_t)pr;
    for (i = 1; i < len; i++) {
        pr = nl_act(a, key, x);
        assert_true(pr >= 0);
        assert_int_equal(nl_last_decision(a)->decided, 0);
        assert_int_equal(nl_last_decision(a)->position, i + 1u);
        prims[i] = (uint32_t)pr;
    }
    return len;
}

static void test_scripted_exploration_and_composition(void **state)
{
    nl_params p = params();
    nl_agent *a = new_agent(&p, 1);
    uint32_t s[12], prims[8];
    double x0[2] = { 0.2, 0.0 }, x1[2] = { 0.4, 0.0 }, xf[2] = { 0.1, 0.0 };
    const nl_decision *d;
    double v;
    uint32_t b;

    (void)state;
    script3(s, 1, 2, 0.5, P);        /* u 0.5 < p = 0.9: compose 1 2 */
    script3(s + 3, 3, 0, 0.95, P + 1u); /* no compose, no M: b1 = 3 */
    script3(s + 6, 0, 1, 0.99, P + 1u); /* no compose, M has s: argmax */
    nl_rng_script(nl_agent_rng(a), s, 9);
    assert_int_equal(nl_begin_episode(a), NL_OK);

    assert_int_equal(run(a, 100, x0, prims), 2);
    d = nl_last_decision(a);
    assert_int_equal(d->composed, 1);
    assert_int_equal(d->greedy, 0);
    assert_int_equal(d->behaviour, P);
    assert_true(d->r == 0.9);
    assert_int_equal(d->needs.dominant, 0);
    assert_int_equal(prims[0], 1);
    assert_int_equal(prims[1], 2);
    assert_int_equal(nl_library_count(a), 1);
    assert_int_equal(nl_behaviour_length(a, P), 2);

    /* Next decision finishes behaviour P: delta = 0.4 - 0.2. */
    assert_int_equal(run(a, 102, x1, prims), 1);
    d = nl_last_decision(a);
    assert_int_equal(d->composed, 0);
    assert_int_equal(d->greedy, 0);
    assert_int_equal(d->behaviour, 3);
    assert_int_equal(prims[0], 3);
    assert_int_equal(nl_table_lookup(a, 0, 100, P, &v), NL_OK);
    assert_true(v == (0.4 - 0.2) - 0.0);

    /* Back in state 100: M_0 knows it, the best is behaviour P. */
    assert_int_equal(run(a, 100, x0, prims), 2);
    d = nl_last_decision(a);
    assert_int_equal(d->greedy, 1);
    assert_int_equal(d->behaviour, P);
    assert_int_equal(nl_table_lookup(a, 0, 102, 3, &v), NL_OK);
    assert_true(v == (0.2 - 0.4) - 0.0);

    /* Failure: delta = (0.1 - 0.2) - phi, stored (beta = 1). */
    assert_int_equal(nl_end_episode(a, 100, xf, 1), NL_OK);
    assert_int_equal(nl_table_lookup(a, 0, 100, P, &v), NL_OK);
    assert_true(v == (0.1 - 0.2) - 1.0);
    assert_int_equal(nl_table_best(a, 0, 100, &b, &v), NL_OK);
    assert_int_equal(b, P);
    assert_int_equal(nl_agent_stats(a)->episode, 1);
    assert_int_equal(nl_agent_stats(a)->decisions, 3);
    assert_int_equal(nl_agent_stats(a)->composed, 1);
    assert_int_equal(nl_agent_stats(a)->decisions_by_need[0], 3);
    assert_int_equal(nl_table_count(a, 0), 2);
    assert_int_equal(nl_table_states(a, 0), 2);
    free_agent(a);
}

static void test_composition_reuse_and_complexity(void **state)
{
    nl_params p = params();
    nl_agent *a = new_agent(&p, 2);
    uint32_t s[15], prims[8], want[6] = { 1, 2, 1, 2, 1, 2 };
    double x[2] = { 0.2, 0.0 }, r, h2, h4;
    const nl_decision *d;

    (void)state;
    /* Episode e = 1 of E = 10: r = 0.9 (1 - 0.1). */
    nl_begin_episode(a);
    nl_end_episode(a, 0, x, 0);
    r = 0.9 * (1.0 - 1.0 / 10.0);
    h2 = 1.0 * 0.2 * 0.2;             /* lambda^(4-2) */
    h4 = 1.0 * 0.2 * 0.2 * 0.2 * 0.2; /* lambda^(6-2) */
    script3(s, 1, 2, 0.0, P);          /* compose 1 2 -> P */
    script3(s + 3, 1, 2, 0.0, P + 1u); /* same sequence: reused */
    script3(s + 6, P, P, r * h2 * 0.99, P + 1u);     /* u < p: 1 2 1 2 */
    script3(s + 9, P, P + 1u, r * h4 * 0.99, P + 2u); /* 1 2 1 2 1 2 */
    script3(s + 12, P, P + 1u, r * h4 * 1.01, P + 3u); /* u > p */
    nl_rng_script(nl_agent_rng(a), s, 15);
    nl_begin_episode(a);
    assert_int_equal(run(a, 5, x, prims), 2);
    assert_int_equal(nl_last_decision(a)->behaviour, P);
    assert_int_equal(run(a, 6, x, prims), 2);
    assert_int_equal(nl_last_decision(a)->behaviour, P);
    assert_int_equal(nl_library_count(a), 1);
    assert_int_equal(run(a, 7, x, prims), 4);
    d = nl_last_decision(a);
    assert_int_equal(d->composed, 1);
    assert_int_equal(d->behaviour, P + 1u);
    assert_memory_equal(prims, want, 4 * sizeof *prims);
    assert_int_equal(run(a, 8, x, prims), 6);
    assert_int_equal(nl_last_decision(a)->behaviour, P + 2u);
    assert_memory_equal(prims, want, 6 * sizeof *prims);
    assert_int_equal(nl_behaviour_primitives(a, P + 2u, prims, 8), 6);
    assert_memory_equal(prims, want, 6 * sizeof *prims);
    /* u just above p: no composition; state 9 unknown -> b1 = P. */
    assert_int_equal(run(a, 9, x, prims), 2);
    d = nl_last_decision(a);
    assert_int_equal(d->composed, 0);
    assert_int_equal(d->behaviour, P);
    assert_int_equal(nl_library_count(a), 3);
    assert_int_equal(nl_agent_stats(a)->composed, 4);
    free_agent(a);
}

static void test_len_max(void **state)
{
    nl_params p = params();
    nl_agent *a;
    uint32_t s[6], prims[8];
    double x[2] = { 0.2, 0.0 };

    (void)state;
    p.len_max = 3;
    a = new_agent(&p, 3);
    script3(s, 1, 2, 0.0, P);
    script3(s + 3, P, P, 0.0, P + 1u);  /* 2 + 2 > len_max: not composed */
    nl_rng_script(nl_agent_rng(a), s, 6);
    nl_begin_episode(a);
    assert_int_equal(run(a, 1, x, prims), 2);
    assert_int_equal(run(a, 2, x, prims), 2);
    assert_int_equal(nl_last_decision(a)->composed, 0);
    assert_int_equal(nl_last_decision(a)->behaviour, P);   /* b1 */
    assert_int_equal(nl_library_count(a), 1);
    free_agent(a);
}

static void test_full_library(void **state)
{
    nl_params p = params();
    nl_agent *a;
    uint32_t s[9], prims[8];
    double x[2] = { 0.2, 0.0 }, x2[2] = { 0.3, 0.0 };

    (void)state;
    p.library_capacity = 1;
    a = new_agent(&p, 4);
    script3(s, 1, 2, 0.0, P);
    script3(s + 3, 2, 3, 0.0, P + 1u);   /* new, library full */
    script3(s + 6, 0, 0, 0.99, P + 1u);
    nl_rng_script(nl_agent_rng(a), s, 9);
    nl_begin_episode(a);
    assert_int_equal(run(a, 1, x, prims), 2);
    assert_int_equal(nl_table_count(a, 0), 0);
    assert_int_equal(run(a, 2, x, prims), 2);
    assert_int_equal(nl_table_count(a, 0), 1);   /* M_0(1, P) */
    /* Executed although not stored. */
    assert_int_equal(prims[0], 2);
    assert_int_equal(prims[1], 3);
    assert_int_equal(nl_last_decision(a)->composed, 1);
    assert_int_equal(nl_last_decision(a)->behaviour, NL_BEHAVIOUR_NONE);
    assert_int_equal(nl_library_count(a), 1);
    assert_int_equal(nl_agent_stats(a)->library_full, 1);
    /* Its outcome goes into no table. */
    assert_int_equal(run(a, 3, x2, prims), 1);
    assert_int_equal(nl_table_count(a, 0), 1);
    assert_int_equal(nl_table_count(a, 1), 0);
    free_agent(a);
}

static void test_m_update_beta_and_dominant_table(void **state)
{
    nl_params p = params();
    nl_agent *a;
    uint32_t s[12], prims[8];
    double x02[2] = { 0.2, 0.0 }, x06[2] = { 0.6, 0.0 }, x03[2] = { 0.3, 0.0 };
    double d1 = (0.6 - 0.2) - 0.0, d2 = (0.3 - 0.2) - 0.0, v;

    (void)state;
    p.beta = 0.5;
    a = new_agent(&p, 5);
    script3(s, 3, 0, 0.99, P);     /* s7: b1 = 3 */
    script3(s + 3, 0, 0, 0.99, P); /* s8: b1 = 0 */
    script3(s + 6, 1, 1, 0.99, P); /* s7 again: greedy 3 */
    script3(s + 9, 1, 1, 0.99, P);
    nl_rng_script(nl_agent_rng(a), s, 12);
    nl_begin_episode(a);
    run(a, 7, x02, prims);
    assert_int_equal(nl_last_decision(a)->needs.dominant, 0);
    run(a, 8, x06, prims);           /* stores M_0(7, 3) = d1 */
    /* At x = (0.6, 0) the growth need dominates: N_2 = 1 - w(0.6) > w(0.6). */
    assert_int_equal(nl_last_decision(a)->needs.dominant, 1);
    assert_int_equal(nl_table_lookup(a, 0, 7, 3, &v), NL_OK);
    assert_true(v == d1);
    run(a, 7, x02, prims);           /* stores M_1(8, 0) = 0 - 0 */
    assert_int_equal(nl_last_decision(a)->greedy, 1);
    assert_int_equal(nl_last_decision(a)->behaviour, 3);
    assert_int_equal(nl_table_lookup(a, 1, 8, 0, &v), NL_OK);
    assert_true(v == 0.0);
    assert_int_equal(nl_table_lookup(a, 0, 8, 0, &v), NL_EINVAL);
    run(a, 9, x03, prims);           /* M_0(7, 3) += beta (d2 - M) */
    assert_int_equal(nl_table_lookup(a, 0, 7, 3, &v), NL_OK);
    assert_true(v == d1 + 0.5 * (d2 - d1));
    assert_int_equal(nl_agent_stats(a)->decisions_by_need[1], 1);
    free_agent(a);
}

/* A small deterministic task driving an agent: returns a checksum of the
 * primitives chosen. */
static uint64_t drive(nl_agent *a, int episodes, uint32_t *distinct_keys)
{
    uint64_t sum = 1469598103934665603ull;
    int e, t;

    for (e = 0; e < episodes; e++) {
        double x[2] = { 0.5, 0.0 };
        int fail = 0;
        nl_begin_episode(a);
        for (t = 0; t < 200; t++) {
            int32_t bins[2] = { (int32_t)(x[0] * 20.0), (int32_t)(x[1] * 20.0) };
            uint64_t key = nl_state_key(bins, 2);
            int32_t pr = nl_act(a, key, x);
            assert_true(pr >= 0 && (uint32_t)pr < nl_agent_params(a)->n_primitives);
            sum = (sum ^ (uint64_t)pr) * 1099511628211ull;
            x[0] += ((double)pr - 1.5) * 0.02;
            x[1] += (pr & 1) ? 0.01 : 0.0;
            if (x[1] > 1.5)
                x[1] = 1.5;
            if (x[0] < 0.0 || x[0] > 1.0) {
                fail = 1;
                break;
            }
        }
        if (x[0] < 0.0)
            x[0] = 0.0;
        if (x[0] > 1.0)
            x[0] = 1.0;
        nl_end_episode(a, 0, x, fail);
    }
    if (distinct_keys)
        *distinct_keys = nl_table_states(a, 0) + nl_table_states(a, 1);
    return sum;
}

static void test_full_table_keeps_running(void **state)
{
    nl_params p = params();
    nl_agent *a;
    const nl_stats *st;

    (void)state;
    p.table_capacity = 4;
    a = new_agent(&p, 6);
    drive(a, 30, NULL);
    st = nl_agent_stats(a);
    assert_true(st->table_full[0] + st->table_full[1] > 0u);
    assert_true(nl_table_count(a, 0) <= 4u && nl_table_count(a, 1) <= 4u);
    assert_int_equal(st->episode, 30);
    free_agent(a);
}

static void test_determinism(void **state)
{
    nl_params p = params();
    nl_agent *a, *b, *c;
    uint32_t ka, kb;

    (void)state;
    p.table_capacity = 4096;
    p.library_capacity = 256;
    a = new_agent(&p, 77);
    b = new_agent(&p, 77);
    c = new_agent(&p, 78);
    assert_true(drive(a, 40, &ka) == drive(b, 40, &kb));
    assert_int_equal(ka, kb);
    assert_memory_equal(nl_agent_stats(a), nl_agent_stats(b), sizeof(nl_stats));
    assert_true(drive(c, 40, NULL) != drive(a, 40, NULL) ||
                nl_agent_stats(a)->decisions != nl_agent_stats(c)->decisions);
    free_agent(a);
    free_agent(b);
    free_agent(c);
}

/* n episodes without a step (the schedule counts episodes). */
static void pass_episodes(nl_agent *a, int n)
{
    double x[2] = { 0.2, 0.0 };
    int e;

    for (e = 0; e < n; e++) {
        nl_begin_episode(a);
        nl_end_episode(a, 0, x, 0);
    }
}

/* The exploration probability r of the next episode (one step of it). */
static double next_r(nl_agent *a)
{
    double x[2] = { 0.2, 0.0 }, r;

    nl_begin_episode(a);
    assert_true(nl_act(a, 1, x) >= 0);
    r = nl_last_decision(a)->r;
    nl_end_episode(a, 0, x, 0);
    return r;
}

static void test_r_schedule_and_cap(void **state)
{
    nl_params p = params();
    nl_agent *a = new_agent(&p, 8);

    (void)state;
    pass_episodes(a, 5);
    assert_true(next_r(a) == 0.9 * (1.0 - 5.0 / 10.0));
    nl_set_exploration_cap(a, 0.1);
    assert_true(next_r(a) == 0.1);
    nl_set_exploration_cap(a, -1.0);
    pass_episodes(a, 10);
    assert_true(next_r(a) == 0.0);     /* past E: r = 0, never negative */
    free_agent(a);
}

/* The floor keeps exploring past the schedule's end (robot learning from a
 * policy trained in simulation), under the cap (not saved: test_policy.c). */
static void test_exploration_floor(void **state)
{
    nl_params p = params();
    nl_agent *a = new_agent(&p, 8);

    (void)state;
    pass_episodes(a, 12);              /* past E = 10: r = 0 */
    assert_true(next_r(a) == 0.0);
    nl_set_exploration_floor(a, 0.3);
    assert_true(next_r(a) == 0.3);
    nl_set_exploration_cap(a, 0.1);    /* the cap wins */
    assert_true(next_r(a) == 0.1);
    nl_set_exploration_cap(a, -1.0);   /* a NaN or negative floor is none */
    nl_set_exploration_floor(a, NAN);
    assert_true(next_r(a) == 0.0);
    nl_set_exploration_floor(a, -1.0);
    assert_true(next_r(a) == 0.0);
    free_agent(a);
    /* before E a floor below the schedule's r changes nothing */
    a = new_agent(&p, 8);
    nl_set_exploration_floor(a, 0.3);
    assert_true(next_r(a) == 0.9);
    free_agent(a);
}

static void test_errors_and_memory(void **state)
{
    nl_params p = params();
    nl_agent *a = NULL;
    double x[2] = { 0, 0 };
    static unsigned char small[64];
    nl_params bad;

    (void)state;
    assert_int_equal(nl_agent_init(small, sizeof small, &p, 1, &a),
                     NL_ESPACE);
    a = new_agent(&p, 9);
    assert_int_equal(nl_act(a, 1, x), NL_ESTATE);
    assert_int_equal(nl_end_episode(a, 1, x, 0), NL_ESTATE);
    nl_begin_episode(a);
    assert_int_equal(nl_act(a, 1, NULL), NL_EINVAL);
    {
        double nan_x[2] = { 0.0, 0.0 };
        nan_x[1] = nan_x[1] / nan_x[0];   /* 0/0: NaN at run time */
        assert_int_equal(nl_act(a, 1, nan_x), NL_EINVAL);
        assert_int_equal(nl_end_episode(a, 1, nan_x, 0), NL_EINVAL);
        assert_int_equal(nl_agent_stats(a)->decisions, 0);
    }
    assert_int_equal(nl_behaviour_length(a, P), 0);   /* no such behaviour */
    assert_int_equal(nl_behaviour_length(a, 3), 1);
    free_agent(a);
    assert_int_equal(nl_params_check(&p), NL_OK);
    bad = p; bad.levels = 0;
    assert_int_equal(nl_params_check(&bad), NL_EINVAL);
    assert_int_equal(nl_agent_size(&bad), 0);
    bad = p; bad.levels = 5;
    assert_int_equal(nl_params_check(&bad), NL_EINVAL);
    bad = p; bad.n_primitives = 0;
    assert_int_equal(nl_params_check(&bad), NL_EINVAL);
    bad = p; bad.len_max = NL_LEN_MAX_CAP + 1u;
    assert_int_equal(nl_params_check(&bad), NL_EINVAL);
    bad = p; bad.beta = 0.0;
    assert_int_equal(nl_params_check(&bad), NL_EINVAL);
    bad = p; bad.L[1] = -1.0;
    assert_int_equal(nl_params_check(&bad), NL_EINVAL);
    bad = p; bad.episodes = 0;
    assert_int_equal(nl_params_check(&bad), NL_EINVAL);
    bad = p; bad.options = 1;
    assert_int_equal(nl_params_check(&bad), NL_EINVAL);
    /* The paper's quadruped: 3^12 implicit primitives fit. */
    bad = p; bad.n_primitives = 531441;
    assert_int_equal(nl_params_check(&bad), NL_OK);
}

static void test_table_entry_inspection(void **state)
{
    nl_params p = params();
    nl_agent *a = new_agent(&p, 10);
    uint32_t i, n, b;
    uint64_t key;
    double v, w;

    (void)state;
    drive(a, 5, NULL);
    n = nl_table_count(a, 0);
    assert_true(n > 0u);
    for (i = 0; i < n; i++) {
        assert_int_equal(nl_table_entry(a, 0, i, &key, &b, &v), NL_OK);
        assert_int_equal(nl_table_lookup(a, 0, key, b, &w), NL_OK);
        assert_true(v == w);
    }
    assert_int_equal(nl_table_entry(a, 0, n, &key, &b, &v), NL_EINVAL);
    assert_int_equal(nl_table_entry(a, 4, 0, &key, &b, &v), NL_EINVAL);
    free_agent(a);
}

int test_agent_group(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_scripted_exploration_and_composition),
        cmocka_unit_test(test_composition_reuse_and_complexity),
        cmocka_unit_test(test_len_max),
        cmocka_unit_test(test_full_library),
        cmocka_unit_test(test_m_update_beta_and_dominant_table),
        cmocka_unit_test(test_full_table_keeps_running),
        cmocka_unit_test(test_determinism),
        cmocka_unit_test(test_r_schedule_and_cap),
        cmocka_unit_test(test_exploration_floor),
        cmocka_unit_test(test_errors_and_memory),
        cmocka_unit_test(test_table_entry_inspection),
    };
    return cmocka_run_group_tests_name("core: agent", tests, NULL, NULL);
}
