/*
 * cp_engine.h - the native cart-pole engine: Gymnasium's CartPole-v1
 * equations in C (double precision, same order of operations), running
 * whole training episodes with the needs-learning or Q-learning core.
 *
 * Memory follows PufferLib's pattern: the caller (Python, numpy) owns the
 * per-episode result arrays in a cp_episode_log; C only fills them.  One
 * call runs n episodes and writes entries first .. first + n - 1, so the
 * caller can run a long training in chunks (for a progress bar) with the
 * same results as one call.
 *
 * Per-episode protocol (the Gymnasium engine in sim/cartpole.py follows
 * it step for step):
 *   cp_env_reset; begin the agent's episode;
 *   repeat: decide in the current state, cp_physics_step, count the action,
 *           status = cp_task_status; stop when status != CP_RUNNING or
 *           actions == max_actions;
 *   end the agent's episode in the final state (failed = status ==
 *   CP_FAILED for needs learning; terminal = status != CP_RUNNING for
 *   Q-learning, which bootstraps after the action limit).
 */
#ifndef CP_ENGINE_H
#define CP_ENGINE_H

#include <stdint.h>

#include "cp_task.h"
#include "nl.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Gymnasium CartPole-v1 constants (gymnasium/envs/classic_control/
 * cartpole.py, CartPoleEnv.__init__). */
#define CP_GRAVITY 9.8      /* m/s^2 */
#define CP_MASSCART 1.0     /* kg */
#define CP_MASSPOLE 0.1     /* kg */
#define CP_LENGTH 0.5       /* m, half the pole's length */
#define CP_FORCE_MAG 10.0   /* N, push of one action */
#define CP_TAU 0.02         /* s between state updates (explicit Euler) */

/* One Euler step of Gymnasium's CartPoleEnv.step: action 1 pushes right,
 * anything else left (Gymnasium's `force_mag if action == 1 else
 * -force_mag`).  Updates s in place. */
void cp_physics_step(double s[CP_STATE_DIM], int action);

/* Caller-owned per-episode results; each pointer has at least `capacity`
 * entries.  Entry i describes training episode i (0-based). */
typedef struct cp_episode_log {
    uint32_t capacity;
    uint8_t *success;            /* 1 if the cart reached success_x */
    uint8_t *fell;               /* 1 if the episode ended in failure */
    uint32_t *actions;           /* actions (environment steps) taken */
    double *final_x;             /* cart position at the end (m) */
    uint32_t *decisions;         /* NL: behaviours started; QL: actions */
    uint32_t *decisions_basic;   /* NL: of them with dominant need basic; QL: 0 */
    uint32_t *decisions_growth;  /* NL: with dominant need growth; QL: 0 */
    uint32_t *library;           /* NL: composed behaviours stored; QL: 0 */
    uint32_t *table_basic;       /* NL: M_basic entries; QL: Q entries */
    uint32_t *table_growth;      /* NL: M_growth entries; QL: 0 */
} cp_episode_log;

/* Record one finished needs-learning episode in log entry i: before is a
 * copy of nl_agent_stats taken just before the episode began.  Used by
 * both engines so their logs cannot differ.  NL_OK or NL_EINVAL (i out of
 * capacity, NULL). */
int cp_log_nl_episode(cp_episode_log *log, uint32_t i, const nl_agent *a,
                      const nl_stats *before, int status, uint32_t actions,
                      double final_x);

/* The same for a Q-learning episode. */
int cp_log_ql_episode(cp_episode_log *log, uint32_t i, const nl_ql *q,
                      int status, uint32_t actions, double final_x);

/* Run n needs-learning training episodes of env with agent a (which must
 * have 2 levels and 2 primitives), filling log entries first ..
 * first + n - 1.  Returns NL_OK, NL_EINVAL (NULL, wrong agent shape, log
 * too small), or a negative core status passed through from the agent. */
int cp_run_nl(cp_env *env, nl_agent *a, uint32_t n, cp_episode_log *log,
              uint32_t first);

/* Run n Q-learning training episodes (q must have 2 actions); as above. */
int cp_run_ql(cp_env *env, nl_ql *q, uint32_t n, cp_episode_log *log,
              uint32_t first);

#ifdef __cplusplus
}
#endif

#endif /* CP_ENGINE_H */
