/*
 * cp_engine.c - native cart-pole engine: Gymnasium's CartPole-v1 physics
 * and whole training episodes with the core.  See cp_engine.h.
 */
#include "cp_engine.h"

#include <math.h>
#include <stddef.h>

void cp_physics_step(double s[CP_STATE_DIM], int action)
{
    /* Derived constants exactly as CartPoleEnv.__init__ computes them (in
     * double, same operand order), so every rounding matches. */
    const double total_mass = CP_MASSPOLE + CP_MASSCART;
    const double polemass_length = CP_MASSPOLE * CP_LENGTH;
    double x = s[CP_X], x_dot = s[CP_X_DOT];
    double theta = s[CP_THETA], theta_dot = s[CP_THETA_DOT];
    double force = action == 1 ? CP_FORCE_MAG : -CP_FORCE_MAG;
    double costheta = cos(theta);
    double sintheta = sin(theta);
    double temp, thetaacc, xacc;

    /* CartPoleEnv.step, expression by expression (np.square(v) is v * v;
     * Python evaluates a * b * c as (a * b) * c, as C does). */
    temp = (force + polemass_length * (theta_dot * theta_dot) * sintheta) /
           total_mass;
    thetaacc = (CP_GRAVITY * sintheta - costheta * temp) /
               (CP_LENGTH * (4.0 / 3.0 - CP_MASSPOLE * (costheta * costheta) /
                                             total_mass));
    xacc = temp - polemass_length * thetaacc * costheta / total_mass;

    /* kinematics_integrator == "euler" */
    x = x + CP_TAU * x_dot;
    x_dot = x_dot + CP_TAU * xacc;
    theta = theta + CP_TAU * theta_dot;
    theta_dot = theta_dot + CP_TAU * thetaacc;

    s[CP_X] = x;
    s[CP_X_DOT] = x_dot;
    s[CP_THETA] = theta;
    s[CP_THETA_DOT] = theta_dot;
}

static int log_ok(const cp_episode_log *log, uint32_t i)
{
    return log != NULL && i < log->capacity && log->success != NULL &&
           log->fell != NULL && log->actions != NULL && log->final_x != NULL &&
           log->decisions != NULL && log->decisions_basic != NULL &&
           log->decisions_growth != NULL && log->library != NULL &&
           log->table_basic != NULL && log->table_growth != NULL;
}

static void log_common(cp_episode_log *log, uint32_t i, int status,
                       uint32_t actions, double final_x)
{
    log->success[i] = status == CP_SUCCESS;
    log->fell[i] = status == CP_FAILED;
    log->actions[i] = actions;
    log->final_x[i] = final_x;
}

int cp_log_nl_episode(cp_episode_log *log, uint32_t i, const nl_agent *a,
                      const nl_stats *before, int status, uint32_t actions,
                      double final_x)
{
    const nl_stats *now;

    if (!log_ok(log, i) || a == NULL || before == NULL)
        return NL_EINVAL;
    now = nl_agent_stats(a);
    log_common(log, i, status, actions, final_x);
    /* An episode makes at most max_actions decisions, so the differences
     * fit in 32 bits. */
    log->decisions[i] = (uint32_t)(now->decisions - before->decisions);
    log->decisions_basic[i] =
        (uint32_t)(now->decisions_by_need[0] - before->decisions_by_need[0]);
    log->decisions_growth[i] =
        (uint32_t)(now->decisions_by_need[1] - before->decisions_by_need[1]);
    log->library[i] = nl_library_count(a);
    log->table_basic[i] = nl_table_count(a, 0);
    log->table_growth[i] = nl_table_count(a, 1);
    return NL_OK;
}

int cp_log_ql_episode(cp_episode_log *log, uint32_t i, const nl_ql *q,
                      int status, uint32_t actions, double final_x)
{
    if (!log_ok(log, i) || q == NULL)
        return NL_EINVAL;
    log_common(log, i, status, actions, final_x);
    log->decisions[i] = actions;
    log->decisions_basic[i] = 0;
    log->decisions_growth[i] = 0;
    log->library[i] = 0;
    log->table_basic[i] = nl_ql_table_count(q);
    log->table_growth[i] = 0;
    return NL_OK;
}

static int range_ok(const cp_env *env, uint32_t n, const cp_episode_log *log,
                    uint32_t first)
{
    return env != NULL && log != NULL && first <= log->capacity &&
           n <= log->capacity - first && (n == 0 || log_ok(log, first));
}

int cp_run_nl(cp_env *env, nl_agent *a, uint32_t n, cp_episode_log *log,
              uint32_t first)
{
    const nl_params *p;
    uint32_t e;

    if (a == NULL || !range_ok(env, n, log, first))
        return NL_EINVAL;
    p = nl_agent_params(a);
    if (p->levels != 2 || p->n_primitives != CP_N_ACTIONS)
        return NL_EINVAL;
    for (e = 0; e < n; e++) {
        const cp_task *t = &env->task;
        nl_stats before = *nl_agent_stats(a);
        double x[2];
        int status = CP_RUNNING;
        int rc;

        cp_env_reset(env);
        rc = nl_begin_episode(a);
        if (rc != NL_OK)
            return rc;
        do {
            int32_t prim;

            cp_task_needs_x(t, env->s, x);
            prim = nl_act(a, cp_task_key(t, env->s), x);
            if (prim < 0)
                return (int)prim;
            cp_physics_step(env->s, (int)prim);
            env->actions++;
            status = cp_task_status(t, env->s);
        } while (status == CP_RUNNING && env->actions < t->max_actions);
        cp_task_needs_x(t, env->s, x);
        rc = nl_end_episode(a, cp_task_key(t, env->s), x, status == CP_FAILED);
        if (rc != NL_OK)
            return rc;
        cp_log_nl_episode(log, first + e, a, &before, status, env->actions,
                          env->s[CP_X]);
    }
    return NL_OK;
}

int cp_run_ql(cp_env *env, nl_ql *q, uint32_t n, cp_episode_log *log,
              uint32_t first)
{
    uint32_t e;

    if (q == NULL || !range_ok(env, n, log, first))
        return NL_EINVAL;
    if (nl_ql_get_params(q)->n_actions != CP_N_ACTIONS)
        return NL_EINVAL;
    for (e = 0; e < n; e++) {
        const cp_task *t = &env->task;
        double reward = 0.0; /* ignored by the first nl_ql_act */
        int status = CP_RUNNING;
        int rc;

        cp_env_reset(env);
        rc = nl_ql_begin_episode(q);
        if (rc != NL_OK)
            return rc;
        do {
            double prev[CP_STATE_DIM];
            int32_t act;
            uint32_t i;

            act = nl_ql_act(q, cp_task_key(t, env->s), reward);
            if (act < 0)
                return (int)act;
            for (i = 0; i < CP_STATE_DIM; i++)
                prev[i] = env->s[i];
            cp_physics_step(env->s, (int)act);
            env->actions++;
            status = cp_task_status(t, env->s);
            reward = cp_task_reward(t, prev, env->s, status);
        } while (status == CP_RUNNING && env->actions < t->max_actions);
        rc = nl_ql_end_episode(q, cp_task_key(t, env->s), reward,
                               status != CP_RUNNING);
        if (rc != NL_OK)
            return rc;
        cp_log_ql_episode(log, first + e, q, status, env->actions,
                          env->s[CP_X]);
    }
    return NL_OK;
}
