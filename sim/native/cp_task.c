/*
 * cp_task.c - the paper's cart-pole task: status, satisfaction variables,
 * discretiser, Q-learning reward, initial states.  See cp_task.h.
 */
#include "cp_task.h"

#include <math.h>
#include <stddef.h>

void cp_task_default(cp_task *t)
{
    if (t == NULL)
        return;
    t->success_x = 0.5;     /* paper: 0.5 units to the right */
    t->fail_theta = 0.2;    /* paper: the angle deviates at most 0.2 */
    t->fail_x = 2.4;        /* Gymnasium's x_threshold: the track's end */
    t->max_actions = 1000;  /* paper: up to 1000 actions per iteration */
    t->init_range = 0.05;   /* Gymnasium's reset: uniform(-0.05, 0.05) */
    t->L_growth = 1.5;      /* spec: L_2 = 1 + 0.5 * 1 */
    t->basic_lookahead = 0.0;  /* spec 4: the angle itself */
    t->growth_lookahead = 0.0; /* spec 4: the position itself */
    t->growth_origin = 0.0;    /* spec 4: x2 = 1.5 x / 0.5 */
    t->growth_stretch = 1.0;
    t->step_reward = -0.1;  /* paper: -0.1 per action */
    t->progress_gain = 300.0; /* paper: d x 300 for moving distance d */
    t->fail_reward = -200.0;  /* paper: -200 for falling */
    /* Default discretiser: 6 * 6 * 8 * 8 = 2304 cells.  The position range
     * covers the start (0) to just past the goal (0.5); the velocity and
     * rate ranges cover what a cart that has not yet fallen reaches in the
     * 0.5 m run (about 1 m/s, 1.5 rad/s); the angle range is the failure
     * band itself. */
    t->bins[CP_X] = 6;
    t->lo[CP_X] = -0.6;
    t->hi[CP_X] = 0.6;
    t->bins[CP_X_DOT] = 6;
    t->lo[CP_X_DOT] = -1.5;
    t->hi[CP_X_DOT] = 1.5;
    t->bins[CP_THETA] = 8;
    t->lo[CP_THETA] = -0.2;
    t->hi[CP_THETA] = 0.2;
    t->bins[CP_THETA_DOT] = 8;
    t->lo[CP_THETA_DOT] = -2.0;
    t->hi[CP_THETA_DOT] = 2.0;
}

int cp_task_check(const cp_task *t)
{
    uint32_t i;

    if (t == NULL)
        return NL_EINVAL;
    if (!isfinite(t->success_x) || !(t->success_x > 0.0))
        return NL_EINVAL;
    if (!isfinite(t->fail_theta) || !(t->fail_theta > 0.0))
        return NL_EINVAL;
    if (!isfinite(t->fail_x) || !(t->fail_x > t->success_x))
        return NL_EINVAL;
    if (t->max_actions < 1)
        return NL_EINVAL;
    if (!isfinite(t->init_range) || t->init_range < 0.0 ||
        !(t->init_range < t->fail_theta))
        return NL_EINVAL;
    if (!isfinite(t->L_growth) || !(t->L_growth > 0.0))
        return NL_EINVAL;
    /* 10 s = 500 steps ahead: far past any useful horizon, only a guard
     * against typos. */
    if (!(t->basic_lookahead >= 0.0 && t->basic_lookahead <= 10.0) ||
        !(t->growth_lookahead >= 0.0 && t->growth_lookahead <= 10.0))
        return NL_EINVAL;
    if (!(t->growth_origin >= -t->fail_x && t->growth_origin <= 0.0))
        return NL_EINVAL;
    if (!(t->growth_stretch >= 1.0 && t->growth_stretch <= 100.0))
        return NL_EINVAL;
    if (!isfinite(t->step_reward) || !isfinite(t->progress_gain) ||
        !isfinite(t->fail_reward))
        return NL_EINVAL;
    for (i = 0; i < CP_STATE_DIM; i++) {
        if (t->bins[i] < 1 || t->bins[i] > CP_BINS_MAX)
            return NL_EINVAL;
        if (!isfinite(t->lo[i]) || !isfinite(t->hi[i]) || !(t->lo[i] < t->hi[i]))
            return NL_EINVAL;
    }
    return NL_OK;
}

int cp_task_status(const cp_task *t, const double s[CP_STATE_DIM])
{
    if (fabs(s[CP_THETA]) > t->fail_theta || fabs(s[CP_X]) > t->fail_x)
        return CP_FAILED;
    if (s[CP_X] >= t->success_x)
        return CP_SUCCESS;
    return CP_RUNNING;
}

static double clip(double v, double lo, double hi)
{
    return v < lo ? lo : (v > hi ? hi : v);
}

void cp_task_needs_x(const cp_task *t, const double s[CP_STATE_DIM],
                     double x[2])
{
    double theta = s[CP_THETA], pos = s[CP_X];

    /* Skipped at 0 so the spec reading is exact (theta + 0 * inf is NaN). */
    if (t->basic_lookahead != 0.0)
        theta = theta + t->basic_lookahead * s[CP_THETA_DOT];
    if (t->growth_lookahead != 0.0)
        pos = pos + t->growth_lookahead * s[CP_X_DOT];
    x[0] = clip(1.0 - fabs(theta) / t->fail_theta, 0.0, 1.0);
    if (t->growth_origin == 0.0 && t->growth_stretch == 1.0)
        x[1] = clip(t->L_growth * pos / t->success_x, 0.0, t->L_growth);
    else /* the spec's formula above, operation for operation, otherwise */
        x[1] = clip(t->L_growth * (pos - t->growth_origin) /
                        (t->growth_stretch * (t->success_x - t->growth_origin)),
                    0.0, t->L_growth);
}

void cp_task_bins(const cp_task *t, const double s[CP_STATE_DIM],
                  int32_t bins[CP_STATE_DIM])
{
    uint32_t i;

    for (i = 0; i < CP_STATE_DIM; i++) {
        double n = (double)t->bins[i];
        double u = (s[i] - t->lo[i]) / (t->hi[i] - t->lo[i]) * n;
        int32_t b;

        /* Compare before converting: out-of-range (and NaN) values must not
         * reach the double -> int conversion. */
        if (!(u >= 1.0))
            b = 0;
        else if (u >= n - 1.0)
            b = (int32_t)t->bins[i] - 1;
        else
            b = (int32_t)u; /* 1 <= u < n - 1: truncation is floor */
        bins[i] = b;
    }
}

uint64_t cp_task_key(const cp_task *t, const double s[CP_STATE_DIM])
{
    int32_t bins[CP_STATE_DIM];

    cp_task_bins(t, s, bins);
    return nl_state_key(bins, CP_STATE_DIM);
}

double cp_task_reward(const cp_task *t, const double s_prev[CP_STATE_DIM],
                      const double s_next[CP_STATE_DIM], int status)
{
    double r = t->step_reward + t->progress_gain * (s_next[CP_X] - s_prev[CP_X]);

    if (status == CP_FAILED)
        r += t->fail_reward;
    return r;
}

int cp_env_init(cp_env *env, const cp_task *task, uint64_t seed)
{
    uint32_t i;

    if (env == NULL || cp_task_check(task) != NL_OK)
        return NL_EINVAL;
    env->task = *task;
    nl_rng_seed(&env->rng, seed, CP_TASK_RNG_STREAM);
    env->rng.script = NULL; /* never scripted: plain PCG32 */
    env->rng.script_len = 0;
    env->rng.script_pos = 0;
    for (i = 0; i < CP_STATE_DIM; i++)
        env->s[i] = 0.0;
    env->actions = 0;
    return NL_OK;
}

void cp_env_reset(cp_env *env)
{
    uint32_t i;
    double r = env->task.init_range;

    for (i = 0; i < CP_STATE_DIM; i++)
        env->s[i] = -r + 2.0 * r * nl_rng_unit(&env->rng);
    env->actions = 0;
}
