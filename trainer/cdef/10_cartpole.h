/* cffi cdef of sim/native/cp_task.h and sim/native/cp_engine.h (the
 * cart-pole task and native engine), read by trainer/_build.py after
 * 00_core.h.  Mirrors the headers declaration for declaration; cffi checks
 * the struct layouts and constants against the real headers when it
 * compiles trainer._nl.  Arrays sized CP_STATE_DIM are spelled [4] (cffi
 * cannot size a field by a "..." constant); sim/cartpole.py asserts the
 * constant. */

/* ---- cp_task.h ------------------------------------------------------------- */
enum cp_state_index { CP_X = 0, CP_X_DOT = 1, CP_THETA = 2, CP_THETA_DOT = 3 };
#define CP_STATE_DIM ...

enum cp_status {
    CP_RUNNING = 0,
    CP_SUCCESS = 1,
    CP_FAILED = 2
};

#define CP_N_ACTIONS ...
#define CP_BINS_MAX ...

typedef struct cp_task {
    double success_x;
    double fail_theta;
    double fail_x;
    uint32_t max_actions;
    double init_range;
    double L_growth;
    double basic_lookahead;
    double growth_lookahead;
    double growth_origin;
    double growth_stretch;
    double step_reward;
    double progress_gain;
    double fail_reward;
    uint32_t bins[4];           /* CP_STATE_DIM */
    double lo[4];
    double hi[4];
} cp_task;

void cp_task_default(cp_task *t);
int cp_task_check(const cp_task *t);
int cp_task_status(const cp_task *t, const double s[4]);
void cp_task_needs_x(const cp_task *t, const double s[4], double x[2]);
void cp_task_bins(const cp_task *t, const double s[4], int32_t bins[4]);
uint64_t cp_task_key(const cp_task *t, const double s[4]);
double cp_task_reward(const cp_task *t, const double s_prev[4],
                      const double s_next[4], int status);

#define CP_TASK_RNG_STREAM ...

typedef struct cp_env {
    cp_task task;
    nl_rng rng;
    double s[4];                /* CP_STATE_DIM */
    uint32_t actions;
} cp_env;

int cp_env_init(cp_env *env, const cp_task *task, uint64_t seed);
void cp_env_reset(cp_env *env);

/* ---- cp_engine.h ----------------------------------------------------------- */
void cp_physics_step(double s[4], int action);

typedef struct cp_episode_log {
    uint32_t capacity;
    uint8_t *success;
    uint8_t *fell;
    uint32_t *actions;
    double *final_x;
    uint32_t *decisions;
    uint32_t *decisions_basic;
    uint32_t *decisions_growth;
    uint32_t *library;
    uint32_t *table_basic;
    uint32_t *table_growth;
} cp_episode_log;

int cp_log_nl_episode(cp_episode_log *log, uint32_t i, const nl_agent *a,
                      const nl_stats *before, int status, uint32_t actions,
                      double final_x);
int cp_log_ql_episode(cp_episode_log *log, uint32_t i, const nl_ql *q,
                      int status, uint32_t actions, double final_x);
int cp_run_nl(cp_env *env, nl_agent *a, uint32_t n, cp_episode_log *log,
              uint32_t first);
int cp_run_ql(cp_env *env, nl_ql *q, uint32_t n, cp_episode_log *log,
              uint32_t first);
