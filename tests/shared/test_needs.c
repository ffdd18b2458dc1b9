/* test_needs.c - spec 1: wave, need values, dominance, self-realization;
 * the deterministic exp; state keys. */
#include <math.h>

#include "test_core.h"

/* The spec's formula evaluated independently with libm exp. */
static double ref_wave(double x, double L, double k)
{
    double s0, slo, shi;

    if (x < 0.0)
        return 1.0;
    if (x > L)
        return 0.0;
    s0 = 1.0 / (1.0 + exp(-k * (L / 2.0 - x)));
    slo = 1.0 / (1.0 + exp(k * L / 2.0));
    shi = 1.0 / (1.0 + exp(-k * L / 2.0));
    return (s0 - slo) / (shi - slo);
}

static void test_exp_matches_libm(void **state)
{
    double z;

    (void)state;
    assert_true(nl_exp(0.0) == 1.0);
    for (z = -700.0; z <= 700.0; z += 0.37) {
        double want = exp(z), got = nl_exp(z);
        assert_true(fabs(got - want) <= 4e-16 * want);
    }
    assert_true(nl_exp(-800.0) == 0.0);
    assert_true(isinf(nl_exp(800.0)));
    assert_true(fabs(nl_logistic(0.0) - 0.5) < 1e-16);
}

static void test_wave_endpoints_and_midpoint(void **state)
{
    double Ls[3] = { 1.0, 1.5, 2.0 }, ks[3] = { 10.0, 1.0, 30.0 };
    int i, j;

    (void)state;
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++) {
            double L = Ls[i], k = ks[j];
            assert_true(nl_wave(0.0, L, k) == 1.0);
            assert_true(nl_wave(L, L, k) == 0.0);
            assert_true(fabs(nl_wave(L / 2.0, L, k) - 0.5) < 1e-12);
            assert_true(nl_wave(-0.1, L, k) == 1.0);
            assert_true(nl_wave(L + 0.1, L, k) == 0.0);
        }
}

static void test_wave_values_and_decreasing(void **state)
{
    double L = 1.5, k = 10.0, prev = 2.0, x;
    int n;

    (void)state;
    for (n = 0; n <= 300; n++) {
        double w;
        x = L * n / 300.0;
        w = nl_wave(x, L, k);
        assert_true(fabs(w - ref_wave(x, L, k)) < 1e-13);
        assert_true(w < prev);   /* strictly decreasing */
        assert_true(w >= 0.0 && w <= 1.0);
        prev = w;
    }
    /* A value by hand: L = 1, k = 10, x = 0.25: s(2.5) = 0.924141819...,
     * s(-5) = 0.006692850..., s(5) = 0.993307149... */
    assert_true(fabs(nl_wave(0.25, 1.0, 10.0) -
                     (0.9241418199787566 - 0.0066928509242848554) /
                         (0.9933071490757153 - 0.0066928509242848554)) < 1e-12);
}

static void test_needs_values(void **state)
{
    double L[2] = { 1.0, 1.5 }, x[2] = { 0.2, 0.3 };
    double c = 1.0 + 0.8 * 0.3;
    nl_needs n;

    (void)state;
    assert_int_equal(nl_needs_eval(x, 2, L, 0.8, 10.0, &n), NL_OK);
    assert_int_equal(n.levels, 2);
    assert_true(fabs(n.c - c) < 1e-15);
    assert_true(fabs(n.value[0] - ref_wave(0.2, 1.0, 10.0)) < 1e-13);
    assert_true(fabs(n.value[1] - ref_wave(0.3, 1.5, 10.0) *
                                      (1.0 - ref_wave(c * 0.2, 1.0, 10.0))) < 1e-13);
    /* x_1 = 0.2 is far from satisfied: basic dominates. */
    assert_int_equal(n.dominant, 0);
    /* Basic satisfied, growth not: growth dominates. */
    x[0] = 0.9;
    x[1] = 0.1;
    assert_int_equal(nl_needs_eval(x, 2, L, 0.8, 10.0, &n), NL_OK);
    assert_true(n.value[1] > n.value[0]);
    assert_int_equal(n.dominant, 1);
    /* Unused levels are 0. */
    assert_true(n.value[2] == 0.0 && n.value[3] == 0.0);
}

static void test_needs_four_levels(void **state)
{
    double L[4] = { 1.0, 1.5, 2.0, 2.5 }, x[4] = { 0.9, 1.2, 0.5, 0.4 };
    double c = 1.0 + 0.5 * 0.4, inhibit = 1.0;
    nl_needs n;
    int lv, m;

    (void)state;
    assert_int_equal(nl_needs_eval(x, 4, L, 0.5, 10.0, &n), NL_OK);
    for (lv = 0; lv < 4; lv++) {
        double want = ref_wave(x[lv], L[lv], 10.0);
        inhibit = 1.0;
        for (m = 0; m < lv; m++)
            inhibit *= 1.0 - ref_wave(c * x[m], L[m], 10.0);
        assert_true(fabs(n.value[lv] - want * inhibit) < 1e-13);
    }
    assert_int_equal(n.dominant, 2);   /* level 2 (x = 0.5 of 2.0) */
}

static void test_dominance_ties(void **state)
{
    double L[4] = { 1.0, 1.5, 2.0, 2.5 };
    double x2[2] = { 1.0, 1.5 };            /* all satisfied: N = 0, 0 */
    double x4[4] = { 1.0, 1.5, 2.0, 2.5 };
    double x4b[4] = { 1.0, 1.5, 2.0, 2.5 };
    nl_needs n;

    (void)state;
    assert_int_equal(nl_needs_eval(x2, 2, L, 0.8, 10.0, &n), NL_OK);
    assert_true(n.value[0] == 0.0 && n.value[1] == 0.0);
    assert_int_equal(n.dominant, 0);        /* tie -> lower level */
    assert_int_equal(nl_needs_eval(x4, 4, L, 0.8, 10.0, &n), NL_OK);
    assert_int_equal(n.dominant, 0);
    /* Levels 0 and 1 satisfied, 2 and 3 tie at the top value only if
     * equal: make level 2 unsatisfied, 3 satisfied -> 2. */
    x4b[2] = 0.0;
    assert_int_equal(nl_needs_eval(x4b, 4, L, 0.8, 10.0, &n), NL_OK);
    assert_int_equal(n.dominant, 2);
    /* K = 1: always level 0. */
    assert_int_equal(nl_needs_eval(x2, 1, L, 0.8, 10.0, &n), NL_OK);
    assert_int_equal(n.dominant, 0);
}

static void test_self_realization(void **state)
{
    double L[3] = { 1.0, 1.5, 2.0 }, x[3] = { 0.6, 0.3, 0.0 };
    nl_needs a, b;

    (void)state;
    /* c = 1 when the growth variable is 0 (the raw wave). */
    assert_int_equal(nl_needs_eval(x, 3, L, 0.8, 10.0, &a), NL_OK);
    assert_true(a.c == 1.0);
    assert_true(fabs(a.value[1] - ref_wave(0.3, 1.5, 10.0) *
                                      (1.0 - ref_wave(0.6, 1.0, 10.0))) < 1e-13);
    /* Progress on the top level raises c, compressing the lower curves:
     * less inhibition of level 1 at the same x_0, x_1. */
    x[2] = 1.0;
    assert_int_equal(nl_needs_eval(x, 3, L, 0.8, 10.0, &b), NL_OK);
    assert_true(fabs(b.c - 1.8) < 1e-15);
    assert_true(b.value[1] > a.value[1]);
    assert_true(b.value[0] == a.value[0]);   /* N_1 has no c */
    /* alpha = 0: no self-realization. */
    assert_int_equal(nl_needs_eval(x, 3, L, 0.0, 10.0, &b), NL_OK);
    assert_true(b.c == 1.0);
}

static void test_needs_rejects(void **state)
{
    double L[2] = { 1.0, 1.5 }, bad[2] = { 1.0, 0.0 }, x[2] = { 0, 0 };
    nl_needs n;

    (void)state;
    assert_int_equal(nl_needs_eval(x, 0, L, 0.8, 10.0, &n), NL_EINVAL);
    assert_int_equal(nl_needs_eval(x, 5, L, 0.8, 10.0, &n), NL_EINVAL);
    assert_int_equal(nl_needs_eval(x, 2, bad, 0.8, 10.0, &n), NL_EINVAL);
    assert_int_equal(nl_needs_eval(x, 2, L, 0.8, 0.0, &n), NL_EINVAL);
    assert_int_equal(nl_needs_eval(NULL, 2, L, 0.8, 10.0, &n), NL_EINVAL);
    assert_int_equal(nl_needs_eval(x, 2, L, 0.8, 10.0, NULL), NL_EINVAL);
}

static void test_state_key(void **state)
{
    int32_t a[3] = { 1, 2, 3 }, b[3] = { 1, 2, 3 }, c[3] = { 3, 2, 1 };
    int32_t d[3] = { 1, 2, 4 };

    (void)state;
    assert_true(nl_state_key(a, 3) == nl_state_key(b, 3));
    assert_true(nl_state_key(a, 3) != nl_state_key(c, 3));
    assert_true(nl_state_key(a, 3) != nl_state_key(d, 3));
    assert_true(nl_state_key(a, 2) != nl_state_key(a, 3));
}

int test_needs_group(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_exp_matches_libm),
        cmocka_unit_test(test_wave_endpoints_and_midpoint),
        cmocka_unit_test(test_wave_values_and_decreasing),
        cmocka_unit_test(test_needs_values),
        cmocka_unit_test(test_needs_four_levels),
        cmocka_unit_test(test_dominance_ties),
        cmocka_unit_test(test_self_realization),
        cmocka_unit_test(test_needs_rejects),
        cmocka_unit_test(test_state_key),
    };
    return cmocka_run_group_tests_name("core: needs", tests, NULL, NULL);
}
