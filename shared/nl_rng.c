/*
 * nl_rng.c - PCG32 (O'Neill, "PCG: a family of simple fast space-efficient
 * statistically good algorithms for random number generation", 2014),
 * XSH-RR output, 64-bit state, per-agent stream; plus the scripted test seam.
 * Integer arithmetic only, so it is bit-identical on every target.
 */
#include "nl.h"

/* PCG32 LCG multiplier (the reference implementation's constant). */
#define NL_PCG_MULT 6364136223846793005ull

static uint32_t pcg_step(nl_rng *rng)
{
    uint64_t old = rng->state;
    uint32_t xorshifted, rot;

    rng->state = old * NL_PCG_MULT + rng->inc;
    xorshifted = (uint32_t)(((old >> 18) ^ old) >> 27);
    rot = (uint32_t)(old >> 59);
    return (xorshifted >> rot) | (xorshifted << ((32u - rot) & 31u));
}

void nl_rng_seed(nl_rng *rng, uint64_t seed, uint64_t stream)
{
    rng->script = NULL;
    rng->script_len = 0;
    rng->script_pos = 0;
    rng->state = 0u;
    rng->inc = (stream << 1) | 1u;   /* the increment must be odd */
    (void)pcg_step(rng);
    rng->state += seed;
    (void)pcg_step(rng);
}

uint32_t nl_rng_u32(nl_rng *rng)
{
    if (rng->script != NULL && rng->script_pos < rng->script_len)
        return rng->script[rng->script_pos++];
    return pcg_step(rng);
}

void nl_rng_script(nl_rng *rng, const uint32_t *values, uint32_t n)
{
    rng->script = values;
    rng->script_len = values != NULL ? n : 0u;
    rng->script_pos = 0;
}

uint32_t nl_rng_below(nl_rng *rng, uint32_t n)
{
    /* Lemire, "Fast random integer generation in an interval" (2019):
     * the high word of x * n, rejecting the low words below 2^32 mod n. */
    uint64_t m;
    uint32_t low;

    if (n <= 1u)
        return 0u;   /* n = 1: the only value; n = 0 is a caller error */
    m = (uint64_t)nl_rng_u32(rng) * n;
    low = (uint32_t)m;
    if (low < n) {
        uint32_t threshold = (uint32_t)(0u - n) % n;   /* 2^32 mod n */
        while (low < threshold) {
            m = (uint64_t)nl_rng_u32(rng) * n;
            low = (uint32_t)m;
        }
    }
    return (uint32_t)(m >> 32);
}

double nl_rng_unit(nl_rng *rng)
{
    /* 2^-32: every u32 maps exactly to a double in [0, 1). */
    return (double)nl_rng_u32(rng) * (1.0 / 4294967296.0);
}
