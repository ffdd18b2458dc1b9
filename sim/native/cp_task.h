/*
 * cp_task.h - the paper's cart-pole task (needs-learning paper section 3,
 * spec section 4), shared by both engines.
 *
 * Everything that defines the task and is not the physics lives here: the
 * success and failure tests, the initial-state draw, the two satisfaction
 * variables x[] of the needs learner, the state discretiser (state key)
 * used by both learners, and the Q-learning reward.  The Gymnasium engine
 * (sim/cartpole.py, stepping a real gymnasium env from Python) and the
 * native engine (cp_engine.c) both call these functions, so the two
 * engines cannot drift apart.
 *
 * State vector s[4], Gymnasium's order and units:
 *   s[CP_X]         cart position (m), 0 = the origin, + = right
 *   s[CP_X_DOT]     cart velocity (m/s)
 *   s[CP_THETA]     pole angle from upright (rad), + = leaning right
 *   s[CP_THETA_DOT] pole angular velocity (rad/s)
 *
 * All functions are pure except cp_env_reset (which advances env->rng);
 * no allocation, no I/O.
 */
#ifndef CP_TASK_H
#define CP_TASK_H

#include <stdint.h>

#include "nl.h"

#ifdef __cplusplus
extern "C" {
#endif

/* State vector indices. */
enum cp_state_index { CP_X = 0, CP_X_DOT = 1, CP_THETA = 2, CP_THETA_DOT = 3 };
#define CP_STATE_DIM 4

/* Episode status after a step. */
enum cp_status {
    CP_RUNNING = 0,   /* neither success nor failure yet */
    CP_SUCCESS = 1,   /* x >= success_x (and not failed) */
    CP_FAILED = 2     /* |theta| > fail_theta or |x| > fail_x */
};

/* Primitive actions, Gymnasium's: 0 = push left, 1 = push right. */
#define CP_N_ACTIONS 2u

/* Most bins one state variable may have (keys stay far from collisions:
 * 64^4 = 2^24 cells hashed into 64 bits). */
#ifndef CP_BINS_MAX
#define CP_BINS_MAX 64u
#endif

/* Task parameters.  cp_task_default() fills the paper's task and the
 * project's default discretiser; cp_task_check() validates. */
typedef struct cp_task {
    /* -- paper section 3 / spec section 4 -- */
    double success_x;      /* success when x >= this (m); paper 0.5 */
    double fail_theta;     /* failure when |theta| > this (rad); paper 0.2 */
    double fail_x;         /* failure when |x| > this (m): off the track, Gym's 2.4 */
    uint32_t max_actions;  /* actions per episode at most; paper 1000 */
    double init_range;     /* initial state: each of s[0..3] uniform in
                              [-init_range, +init_range); Gym's reset uses 0.05 */
    /* -- satisfaction variables (spec section 4) --
     * x[0] = 1 - |theta| / fail_theta, clipped to [0, 1]
     * x[1] = L_growth * x / success_x,  clipped to [0, L_growth]  */
    double L_growth;       /* top of the growth variable; spec L_2 = 1.5 */
    /* Beyond the paper (0 = spec 4 exactly): the satisfaction variables
     * may look ahead along the current velocity, using
     *   theta + basic_lookahead * theta_dot   in place of theta   (x[0])
     *   x + growth_lookahead * x_dot          in place of x       (x[1])
     * Why: Gymnasium's explicit Euler step moves theta and x by the OLD
     * velocities, so one action changes neither in the next state; only
     * a look-ahead makes the improvement of a one-primitive behaviour
     * depend on the action.  Seconds, >= 0. */
    double basic_lookahead;
    double growth_lookahead;
    /* Beyond the paper (defaults 0 and 1 = spec): the growth variable's
     * scale,
     *   x[1] = L_growth * (x - growth_origin) / span,
     *   span = growth_stretch * (success_x - growth_origin),
     * clipped to [0, L_growth].  The spec (origin 0, stretch 1) leaves
     * x[1] = 0, no growth signal at all, anywhere left of the start, and
     * saturates the growth need before the goal (w(x2; 1.5) < 0.05 from
     * x = 0.4 m on, so the basic need rules the last 0.1 m); a negative
     * origin and a stretch > 1 change both.  growth_origin in [-fail_x, 0]
     * (m), growth_stretch in [1, 100]. */
    double growth_origin;
    double growth_stretch;
    /* -- Q-learning reward per action (spec sections 3 and 4) -- */
    double step_reward;     /* every action: -0.1 */
    double progress_gain;   /* times the cart's displacement this step (m): 300 */
    double fail_reward;     /* added on failure: -200 */
    /* -- state discretiser, shared by both learners --
     * Variable i is cut into bins[i] equal cells over [lo[i], hi[i]];
     * values below lo fall in the first cell, above hi in the last.
     * bins[i] = 1 ignores the variable. */
    uint32_t bins[CP_STATE_DIM];
    double lo[CP_STATE_DIM];
    double hi[CP_STATE_DIM];
} cp_task;

/* Fill *t with the paper's task and the default discretiser:
 *   x          6 bins over [-0.6, 0.6] m
 *   x_dot      6 bins over [-1.5, 1.5] m/s
 *   theta      8 bins over [-0.2, 0.2] rad
 *   theta_dot  8 bins over [-2.0, 2.0] rad/s
 * (sim/cartpole.py documents the same table). */
void cp_task_default(cp_task *t);

/* NL_OK if every field is in range, else NL_EINVAL:
 * success_x > 0, fail_theta > 0, fail_x > success_x, 1 <= max_actions,
 * 0 <= init_range < fail_theta, L_growth > 0, lookaheads in [0, 10] s,
 * -fail_x <= growth_origin <= 0, 1 <= growth_stretch <= 100,
 * finite rewards,
 * 1 <= bins[i] <= CP_BINS_MAX, lo[i] < hi[i]. */
int cp_task_check(const cp_task *t);

/* Status of state s: CP_FAILED is tested first, so a state that is both
 * past success_x and failed counts as a failure. */
int cp_task_status(const cp_task *t, const double s[CP_STATE_DIM]);

/* The needs learner's satisfaction variables for state s: x[0] basic (pole
 * angle, in [0, 1]), x[1] growth (cart position, in [0, L_growth]); with
 * the look-aheads above when they are nonzero. */
void cp_task_needs_x(const cp_task *t, const double s[CP_STATE_DIM],
                     double x[2]);

/* Cell index of every state variable (bins[i] in [0, t->bins[i])). */
void cp_task_bins(const cp_task *t, const double s[CP_STATE_DIM],
                  int32_t bins[CP_STATE_DIM]);

/* The discretised state as a core state key (nl_state_key of the bins). */
uint64_t cp_task_key(const cp_task *t, const double s[CP_STATE_DIM]);

/* Q-learning reward of the action that took the cart from s_prev to s_next
 * with resulting status (cp_task_status(s_next)):
 *   step_reward + progress_gain * (x_next - x_prev) + fail_reward * failed. */
double cp_task_reward(const cp_task *t, const double s_prev[CP_STATE_DIM],
                      const double s_next[CP_STATE_DIM], int status);

/* ---- an environment instance: task + task RNG + current state ----------- */

/* The RNG here draws only initial states: it is seeded from the run seed
 * on its own stream (CP_TASK_RNG_STREAM), apart from the agent's RNG, so
 * both learners of a seed face the same sequence of initial states. */
#define CP_TASK_RNG_STREAM 0x63617274706f6c65ull /* "cartpole" in ASCII */

typedef struct cp_env {
    cp_task task;
    nl_rng rng;                 /* initial-state generator */
    double s[CP_STATE_DIM];     /* current state */
    uint32_t actions;           /* actions taken this episode */
} cp_env;

/* Check task and set up env (caller-owned) with the task RNG seeded from
 * seed.  NL_OK or NL_EINVAL (bad task or NULL). */
int cp_env_init(cp_env *env, const cp_task *task, uint64_t seed);

/* New episode: draw s[0..3] in this order, each
 * -init_range + 2 init_range * nl_rng_unit(), and zero the action count.
 * The Gymnasium engine copies env->s into env.unwrapped.state. */
void cp_env_reset(cp_env *env);

#ifdef __cplusplus
}
#endif

#endif /* CP_TASK_H */
