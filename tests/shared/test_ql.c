/* test_ql.c - spec 3: the Q-learning update against a hand computation,
 * the epsilon schedule and draw order, the greedy [reading], the max over
 * s', terminal states, a full table, errors. */
#include "test_core.h"

static nl_ql_params qparams(double epsilon)
{
    nl_ql_params p;

    nl_ql_params_default(&p, 2, 10);
    p.epsilon = epsilon;
    p.table_capacity = 64;
    return p;
}

enum { SA = 11, SB = 12, SC = 13 };

static void test_update_by_hand(void **state)
{
    nl_ql_params p = qparams(0.0);   /* greedy apart from unseen states */
    nl_ql *q = new_ql(&p, 1);
    uint32_t s[4];
    double v, qa0, qb1, qa1, qb1b, target;

    (void)state;
    /* Episode 0: A and B unseen -> random actions (u, then below). */
    s[0] = script_unit(0.5);
    s[1] = script_below(0, 2);
    s[2] = script_unit(0.5);
    s[3] = script_below(1, 2);
    nl_rng_script(nl_ql_rng(q), s, 4);
    assert_int_equal(nl_ql_begin_episode(q), NL_OK);
    assert_int_equal(nl_ql_act(q, SA, 123.0 /* ignored */), 0);
    assert_int_equal(nl_ql_act(q, SB, -0.1), 1);
    /* Q(A,0) = 0 + 0.8 (-0.1 + 0.8 * 0 - 0) = -0.08 */
    qa0 = 0.0 + 0.8 * ((-0.1 + 0.8 * 0.0) - 0.0);
    assert_int_equal(nl_ql_lookup(q, SA, 0, &v), NL_OK);
    assert_true(v == qa0);
    assert_true(v > -0.0800001 && v < -0.0799999);
    /* Terminal: Q(B,1) = 0.8 * 100, no bootstrap. */
    assert_int_equal(nl_ql_end_episode(q, SC, 100.0, 1), NL_OK);
    qb1 = 0.0 + 0.8 * ((100.0 + 0.8 * 0.0) - 0.0);
    assert_int_equal(nl_ql_lookup(q, SB, 1, &v), NL_OK);
    assert_true(v == qb1);
    assert_true(v == 80.0);
    assert_int_equal(nl_ql_episode(q), 1);

    /* Episode 1 (no script: only u is drawn when greedy).  A: its only
     * stored action is negative, action 1 is unstored (Q = 0) -> 1. */
    nl_ql_begin_episode(q);
    assert_int_equal(nl_ql_act(q, SA, 0.0), 1);
    /* B: best stored 80 -> 1; Q(A,1) = 0.8 (5 + 0.8 * 80) = 55.2 */
    assert_int_equal(nl_ql_act(q, SB, 5.0), 1);
    qa1 = 0.0 + 0.8 * ((5.0 + 0.8 * qb1) - 0.0);
    assert_int_equal(nl_ql_lookup(q, SA, 1, &v), NL_OK);
    assert_true(v == qa1);
    assert_true(v > 55.19999 && v < 55.20001);
    /* Action limit (not terminal): bootstrap from A, max = 55.2:
     * Q(B,1) = 80 + 0.8 (-200 + 0.8 * 55.2 - 80) = -108.672 */
    assert_int_equal(nl_ql_end_episode(q, SA, -200.0, 0), NL_OK);
    target = -200.0 + 0.8 * qa1;
    qb1b = qb1 + 0.8 * (target - qb1);
    assert_int_equal(nl_ql_lookup(q, SB, 1, &v), NL_OK);
    assert_true(v == qb1b);
    assert_true(v > -108.67201 && v < -108.67199);
    assert_int_equal(nl_ql_table_count(q), 3);
    assert_int_equal(nl_ql_table_states(q), 2);
    free_agent(q);
}

static void test_max_over_next_state(void **state)
{
    nl_ql_params p = qparams(0.0);
    nl_ql *q = new_ql(&p, 2);
    uint32_t s[2];
    double v;

    (void)state;
    /* Make Q(B,1) negative with B's action 0 unstored. */
    s[0] = script_unit(0.5);
    s[1] = script_below(1, 2);
    nl_rng_script(nl_ql_rng(q), s, 2);
    nl_ql_begin_episode(q);
    assert_int_equal(nl_ql_act(q, SB, 0.0), 1);
    nl_ql_end_episode(q, SC, -10.0, 1);     /* Q(B,1) = -8 */
    /* Q(A, a) bootstraps from B: max = 0 (action 0 unstored), not -8. */
    nl_ql_begin_episode(q);
    s[0] = script_unit(0.5);
    s[1] = script_below(0, 2);
    nl_rng_script(nl_ql_rng(q), s, 2);
    assert_int_equal(nl_ql_act(q, SA, 0.0), 0);   /* unseen: random */
    /* B: greedy [reading]: -8 stored, 0 unstored -> action 0 */
    assert_int_equal(nl_ql_act(q, SB, 1.0), 0);
    assert_int_equal(nl_ql_lookup(q, SA, 0, &v), NL_OK);
    assert_true(v == 0.0 + 0.8 * ((1.0 + 0.8 * 0.0) - 0.0));
    /* All of B's actions stored and negative: max is the best stored. */
    nl_ql_end_episode(q, SC, -5.0, 1);       /* Q(B,0) = -4 */
    nl_ql_begin_episode(q);
    assert_int_equal(nl_ql_act(q, SA, 0.0), 0);   /* Q(A,0) = 0.8 > 0 */
    assert_int_equal(nl_ql_act(q, SB, 0.0), 0);   /* -4 beats -8 */
    assert_int_equal(nl_ql_lookup(q, SA, 0, &v), NL_OK);
    assert_true(v == 0.8 + 0.8 * ((0.0 + 0.8 * -4.0) - 0.8));
    assert_int_equal(nl_ql_lookup(q, SC, 0, &v), NL_EINVAL);   /* never stored */
    free_agent(q);
}

static void test_epsilon_schedule_and_draws(void **state)
{
    nl_ql_params p = qparams(0.9);
    nl_ql *q = new_ql(&p, 3);
    uint32_t s[4];
    nl_rng *g = nl_ql_rng(q);
    int e;

    (void)state;
    /* Store Q(A,1) = 0.8 > 0 so A has a greedy choice. */
    nl_ql_begin_episode(q);
    s[0] = script_unit(0.1);
    s[1] = script_below(1, 2);
    nl_rng_script(g, s, 2);
    nl_ql_act(q, SA, 0.0);
    nl_ql_end_episode(q, SC, 1.0, 1);
    for (e = 1; e < 5; e++) {
        nl_ql_begin_episode(q);
        nl_ql_end_episode(q, SC, 0.0, 1);
    }
    /* Episode 5 of 10: epsilon_e = 0.9 (1 - 0.5) = 0.45. */
    nl_ql_begin_episode(q);
    s[0] = script_unit(0.46);        /* greedy: one draw only */
    s[1] = script_unit(0.44);        /* explore: u then below */
    s[2] = script_below(0, 2);
    nl_rng_script(g, s, 3);
    assert_int_equal(nl_ql_act(q, SA, 0.0), 1);
    assert_int_equal(g->script_pos, 1);
    assert_int_equal(nl_ql_act(q, SA, 0.0), 0);
    assert_int_equal(g->script_pos, 3);
    nl_ql_end_episode(q, SC, 0.0, 1);
    free_agent(q);
}

static void test_full_q_table(void **state)
{
    nl_ql_params p = qparams(0.5);
    nl_ql *q;
    int e, t;

    (void)state;
    p.table_capacity = 6;
    q = new_ql(&p, 4);
    for (e = 0; e < 20; e++) {
        nl_ql_begin_episode(q);
        for (t = 0; t < 30; t++)
            assert_true(nl_ql_act(q, (uint64_t)(e * 100 + t), -0.1) >= 0);
        nl_ql_end_episode(q, 0, -200.0, 1);
    }
    assert_true(nl_ql_table_full(q) > 0u);
    assert_true(nl_ql_table_count(q) <= 6u);
    assert_int_equal(nl_ql_episode(q), 20);
    free_agent(q);
}

static void test_ql_errors(void **state)
{
    nl_ql_params p = qparams(0.5), bad;
    nl_ql *q = new_ql(&p, 5);
    static unsigned char small[32];
    nl_ql *r;

    (void)state;
    assert_int_equal(nl_ql_act(q, 1, 0.0), NL_ESTATE);
    assert_int_equal(nl_ql_end_episode(q, 1, 0.0, 1), NL_ESTATE);
    assert_int_equal(nl_ql_init(small, sizeof small, &p, 1, &r), NL_ESPACE);
    bad = p; bad.n_actions = 0;
    assert_int_equal(nl_ql_params_check(&bad), NL_EINVAL);
    assert_int_equal(nl_ql_size(&bad), 0);
    bad = p; bad.eta = 0.0;
    assert_int_equal(nl_ql_params_check(&bad), NL_EINVAL);
    bad = p; bad.gamma = 1.5;
    assert_int_equal(nl_ql_params_check(&bad), NL_EINVAL);
    bad = p; bad.epsilon = -0.1;
    assert_int_equal(nl_ql_params_check(&bad), NL_EINVAL);
    assert_true(nl_ql_get_params(q)->eta == 0.8);
    free_agent(q);
}

int test_ql_group(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_update_by_hand),
        cmocka_unit_test(test_max_over_next_state),
        cmocka_unit_test(test_epsilon_schedule_and_draws),
        cmocka_unit_test(test_full_q_table),
        cmocka_unit_test(test_ql_errors),
    };
    return cmocka_run_group_tests_name("core: q-learning", tests, NULL, NULL);
}
