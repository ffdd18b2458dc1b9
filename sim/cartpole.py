"""The paper's cart-pole task (needs-learning paper section 3, spec section 4)
on Gymnasium's CartPole-v1 dynamics, with two engines.

## Description

A pole is hinged on a cart that moves along a frictionless track
(Gymnasium's ``CartPole-v1`` physics).  Unlike Gymnasium's balancing task,
the agent must push the cart **0.5 m to the right** while keeping the pole
within **0.2 rad** of upright: a needs learner weighs its basic need (do not
fall) against its growth need (move toward the goal).

## Action space

``Discrete(2)``, Gymnasium's: 0 pushes the cart left, 1 pushes it right
(10 N for 0.02 s, explicit Euler).

## State

The state is Gymnasium's ``(x, x_dot, theta, theta_dot)`` in double
precision (``env.unwrapped.state``); the learners see it only through the
discretiser (a state key) and, for needs learning, the two satisfaction
variables.

## Episode end

| event   | condition                                        | default         |
|---------|--------------------------------------------------|-----------------|
| success | ``x >= success_x``                               | 0.5 m           |
| failure | ``abs(theta) > fail_theta`` or ``abs(x) > fail_x`` | 0.2 rad, 2.4 m |
| limit   | ``max_actions`` actions taken (no 500-step cut)  | 1000            |

Failure is tested before success.  Initial state: each of the four
variables uniform in ``[-init_range, init_range)`` (``init_range`` 0.05, as
Gymnasium's reset), drawn from a task RNG (PCG32 on its own stream, seeded
from the run seed) so both engines and both learners of a seed start every
episode in the same state.  The Gymnasium engine calls ``env.reset()`` and
then overwrites ``env.unwrapped.state`` with that draw.

## Satisfaction variables (needs learning, spec section 4)

| level  | variable                                      | range        |
|--------|-----------------------------------------------|--------------|
| basic  | ``x1 = 1 - abs(theta) / fail_theta``          | clip [0, 1]  |
| growth | ``x2 = L_growth * x / success_x``             | clip [0, 1.5]|

Beyond the paper (default 0 = the spec): ``basic_lookahead`` T_b and
``growth_lookahead`` T_g (seconds) replace theta by ``theta + T_b *
theta_dot`` and x by ``x + T_g * x_dot`` in these formulas, and
``growth_origin`` x0 <= 0 (default 0) and ``growth_stretch`` g >= 1
(default 1) make ``x2 = L_growth * (x - x0) / (g * (success_x - x0))``: the
growth need then also sees progress left of the start (where the spec's x2
is 0), and it does not fade out before the goal (under the spec, w(x2; 1.5)
< 0.05 from x = 0.4 m on, so the basic need rules the last 0.1 m).  Gymnasium's
explicit Euler step moves theta and x by the *old* velocities, so under the
spec's variables a one-primitive behaviour's improvement does not depend on
the action taken; a look-ahead makes it do so.

## Q-learning reward (spec sections 3 and 4)

Per action: ``step_reward`` (-0.1) + ``progress_gain`` (300) times the
cart's displacement this step (m) + ``fail_reward`` (-200) on failure.

## Discretiser (both learners)

Variable ``v`` is cut into ``v_bins`` equal cells over ``[v_lo, v_hi]``;
values outside fall in the end cells; ``v_bins = 1`` ignores ``v``.  The
cell indices are hashed by the core's ``nl_state_key``.

| variable  | bins | lo   | hi  | unit  |
|-----------|------|------|-----|-------|
| x         | 6    | -0.6 | 0.6 | m     |
| x_dot     | 6    | -1.5 | 1.5 | m/s   |
| theta     | 8    | -0.2 | 0.2 | rad   |
| theta_dot | 8    | -2.0 | 2.0 | rad/s |

## Engines

* ``native``: sim/native/cp_engine.c runs whole episodes in C (physics, task
  and the core), filling numpy arrays owned by :class:`EpisodeLog`.
* ``gym``: a real ``gymnasium.make("CartPole-v1")`` env stepped from Python,
  calling the same C task functions (sim/native/cp_task.c) for the state
  key, satisfaction variables, status and reward, so the two engines give
  identical episodes (tests/sim/test_cartpole_engines.py checks it).

The C task and physics are the single source of truth; this module only
moves data.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Dict, Optional

import gymnasium as gym
import numpy as np

from needsbot.core._nl import lib as core_lib
from needsbot.sim._native import ffi, lib

__all__ = ["TaskConfig", "EpisodeLog", "NativeEngine", "GymEngine", "CartPoleTaskEnv", "ENGINES",
           "make_engine", "N_ACTIONS", "STATE_VARS", "LOG_FIELDS"]

N_ACTIONS: int = lib.CP_N_ACTIONS
STATE_VARS = ("x", "x_dot", "theta", "theta_dot")
assert lib.CP_STATE_DIM == len(STATE_VARS), \
    "sim/native/cp_task.h's CP_STATE_DIM no longer matches STATE_VARS"

# Gymnasium CartPole-v1 terminates at these (CartPoleEnv.theta_threshold_radians
# and x_threshold; the gym engine reads them from env.unwrapped, the command
# line checks against these copies before anything runs).
GYM_THETA_LIMIT = 12 * 2 * math.pi / 360
GYM_X_LIMIT = 2.4


def _c_defaults():
    t = ffi.new("cp_task *")
    lib.cp_task_default(t)
    return t


_D = _c_defaults()


@dataclass
class TaskConfig:
    """The task and discretiser (``cp_task``); defaults come from
    ``cp_task_default`` in C (the tables in this module's docstring)."""
    success_x: float = _D.success_x
    fail_theta: float = _D.fail_theta
    fail_x: float = _D.fail_x
    max_actions: int = _D.max_actions
    init_range: float = _D.init_range
    L_growth: float = _D.L_growth
    basic_lookahead: float = _D.basic_lookahead
    growth_lookahead: float = _D.growth_lookahead
    growth_origin: float = _D.growth_origin
    growth_stretch: float = _D.growth_stretch
    step_reward: float = _D.step_reward
    progress_gain: float = _D.progress_gain
    fail_reward: float = _D.fail_reward
    x_bins: int = _D.bins[0]
    x_lo: float = _D.lo[0]
    x_hi: float = _D.hi[0]
    x_dot_bins: int = _D.bins[1]
    x_dot_lo: float = _D.lo[1]
    x_dot_hi: float = _D.hi[1]
    theta_bins: int = _D.bins[2]
    theta_lo: float = _D.lo[2]
    theta_hi: float = _D.hi[2]
    theta_dot_bins: int = _D.bins[3]
    theta_dot_lo: float = _D.lo[3]
    theta_dot_hi: float = _D.hi[3]

    _SCALARS = ("success_x", "fail_theta", "fail_x", "max_actions", "init_range",
                "L_growth", "basic_lookahead", "growth_lookahead", "growth_origin",
                "growth_stretch", "step_reward",
                "progress_gain", "fail_reward")

    def field_problems(self) -> Dict[str, str]:
        """{field: what is wrong and how to fix it}; empty when valid.  The
        C check (cp_task_check) is authoritative; this names the field."""
        bad: Dict[str, str] = {}

        def num(name):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                bad[name] = f"must be a finite number (got {v!r})"
                return None
            return float(v)

        sx, ft, fx = num("success_x"), num("fail_theta"), num("fail_x")
        if sx is not None and not sx > 0:
            bad["success_x"] = f"must be > 0 m (got {sx})"
        if ft is not None and not ft > 0:
            bad["fail_theta"] = f"must be > 0 rad (got {ft})"
        if fx is not None and sx is not None and not fx > sx:
            bad["fail_x"] = f"must be > success_x = {sx} m (got {fx})"
        ma = self.max_actions
        if isinstance(ma, bool) or not isinstance(ma, int) or not 1 <= ma < 2 ** 32:
            bad["max_actions"] = f"must be an integer >= 1 (got {ma!r})"
        ir = num("init_range")
        if ir is not None and ft is not None and not 0 <= ir < ft:
            bad["init_range"] = f"must be in [0, fail_theta = {ft}) (got {ir})"
        lg = num("L_growth")
        if lg is not None and not lg > 0:
            bad["L_growth"] = f"must be > 0 (got {lg})"
        for name in ("basic_lookahead", "growth_lookahead"):
            v = num(name)
            if v is not None and not 0 <= v <= 10:
                bad[name] = f"must be in [0, 10] s (got {v})"
        go = num("growth_origin")
        if go is not None and fx is not None and not -fx <= go <= 0:
            bad["growth_origin"] = f"must be in [-fail_x = {-fx}, 0] m (got {go})"
        gs = num("growth_stretch")
        if gs is not None and not 1 <= gs <= 100:
            bad["growth_stretch"] = f"must be in [1, 100] (got {gs})"
        for name in ("step_reward", "progress_gain", "fail_reward"):
            num(name)
        for v in STATE_VARS:
            b = getattr(self, f"{v}_bins")
            if isinstance(b, bool) or not isinstance(b, int) or not 1 <= b <= lib.CP_BINS_MAX:
                bad[f"{v}_bins"] = f"must be an integer in 1..{lib.CP_BINS_MAX} (got {b!r})"
            lo, hi = num(f"{v}_lo"), num(f"{v}_hi")
            if lo is not None and hi is not None and not lo < hi:
                bad[f"{v}_hi"] = f"must be > {v}_lo = {lo} (got {hi})"
        return bad

    def check(self) -> None:
        """Raise ValueError naming every bad field (and the fix)."""
        bad = self.field_problems()
        if bad:
            raise ValueError("bad task setting: " + "; ".join(
                f"{k} {why}" for k, why in bad.items()))
        if lib.cp_task_check(self._fill()) != lib.NL_OK:  # pragma: no cover
            raise ValueError(f"cp_task_check rejected the task as a whole: {self}")

    def _fill(self):
        t = ffi.new("cp_task *")
        for name in self._SCALARS:
            setattr(t, name, getattr(self, name))
        for i, v in enumerate(STATE_VARS):
            t.bins[i] = getattr(self, f"{v}_bins")
            t.lo[i] = getattr(self, f"{v}_lo")
            t.hi[i] = getattr(self, f"{v}_hi")
        return t

    def to_c(self):
        """A checked ``cp_task *``."""
        self.check()
        return self._fill()

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


# Columns of the per-episode log, (name, numpy dtype, C type).
LOG_FIELDS = (
    ("success", np.uint8, "uint8_t *"),
    ("fell", np.uint8, "uint8_t *"),
    ("actions", np.uint32, "uint32_t *"),
    ("final_x", np.float64, "double *"),
    ("decisions", np.uint32, "uint32_t *"),
    ("decisions_basic", np.uint32, "uint32_t *"),
    ("decisions_growth", np.uint32, "uint32_t *"),
    ("library", np.uint32, "uint32_t *"),
    ("table_basic", np.uint32, "uint32_t *"),
    ("table_growth", np.uint32, "uint32_t *"),
)


class EpisodeLog:
    """Per-episode results: numpy arrays owned here, filled by C through the
    ``cp_episode_log`` struct that points into them (PufferLib style)."""

    def __init__(self, episodes: int):
        self.capacity = int(episodes)
        self.arrays: Dict[str, np.ndarray] = {
            name: np.zeros(self.capacity, dtype=dt) for name, dt, _ in LOG_FIELDS}
        self.c = ffi.new("cp_episode_log *")
        self.c.capacity = self.capacity
        self._keep = []
        for name, _, ctype in LOG_FIELDS:
            arr = self.arrays[name]
            buf = ffi.from_buffer(ctype.replace(" *", "[]"), arr, require_writable=True)
            self._keep.append(buf)
            setattr(self.c, name, ffi.cast(ctype, buf))

    def __getitem__(self, name: str) -> np.ndarray:
        return self.arrays[name]


def _agent_pointer(agent, ctype: str):
    """The C agent inside a needsbot.core.nl NeedsAgent / QAgent."""
    for attr in ("ptr", "_a" if ctype == "nl_agent *" else "_q"):
        p = getattr(agent, attr, None)
        if p is not None:
            return ffi.cast(ctype, p)
    raise TypeError(f"{type(agent).__name__} does not expose its C agent "
                    f"({ctype}); pass a needsbot.core.nl agent")


def _is_needs(agent) -> bool:
    return getattr(agent, "kind", None) == "needs"


def _check(rc: int, what: str) -> None:
    if rc != lib.NL_OK:
        msg = ffi.string(core_lib.nl_strerror(rc)).decode()
        raise RuntimeError(f"{what}: {msg} (status {rc})")


class NativeEngine:
    """Whole episodes in C (sim/native/cp_engine.c)."""

    name = "native"

    def __init__(self, task: TaskConfig, seed: int):
        self.task = task
        self.env = ffi.new("cp_env *")
        _check(lib.cp_env_init(self.env, task.to_c(), seed), "cp_env_init")

    def skip(self, n: int) -> None:
        """Draw past ``n`` episodes' start states (a resumed run: the task RNG
        then stands where it stood after them)."""
        for _ in range(n):
            lib.cp_env_reset(self.env)

    def run(self, agent, log: EpisodeLog, first: int, n: int) -> None:
        """Train ``agent`` for ``n`` episodes, filling log[first:first+n]."""
        if _is_needs(agent):
            rc = lib.cp_run_nl(self.env, _agent_pointer(agent, "nl_agent *"), n,
                               log.c, first)
        else:
            rc = lib.cp_run_ql(self.env, _agent_pointer(agent, "nl_ql *"), n,
                               log.c, first)
        _check(rc, f"native engine, episodes {first}..{first + n - 1}")


class CartPoleTaskEnv(gym.Env):
    """The paper's task as a Gymnasium environment: a real CartPole-v1 for
    the dynamics; the task's start states (its own RNG), episode ends and
    Q-learning reward from the C task functions.  Observations are the
    state (x, x_dot, theta, theta_dot); ``info`` has ``success``, ``fell``
    and ``x``.  ``reset(seed=)`` reseeds the start states.  The gym engine
    drives it; any Gymnasium learner (the PPO baseline) can too."""

    def __init__(self, task: Optional[TaskConfig] = None, seed: int = 0):
        from gymnasium import spaces

        super().__init__()
        task = task or TaskConfig()
        self.gym = gym.make("CartPole-v1", max_episode_steps=task.max_actions)
        self.u = self.gym.unwrapped
        # Gymnasium ends an episode at its own limits: the task's must not be
        # looser, or Gymnasium would stop stepping first.
        if task.fail_theta > self.u.theta_threshold_radians or task.fail_x > self.u.x_threshold:
            self.gym.close()
            raise ValueError(
                f"the gym engine needs fail_theta <= {self.u.theta_threshold_radians:.4f} rad "
                f"and fail_x <= {self.u.x_threshold} m (Gymnasium ends episodes there); "
                "use --engine native for looser limits")
        self.task = task
        self.action_space = spaces.Discrete(N_ACTIONS)
        self.observation_space = spaces.Box(-np.inf, np.inf, (len(STATE_VARS),), np.float64)
        self.env = ffi.new("cp_env *")
        self._task_c = task.to_c()
        self._seed(seed)
        self.s = self.env.s          # double[4] inside cp_env
        self.prev = ffi.new("double[4]")

    def _seed(self, seed: int) -> None:
        _check(lib.cp_env_init(self.env, self._task_c, seed), "cp_env_init")
        self.gym.reset(seed=seed)

    def reset_state(self) -> None:
        """The next episode's start state, in the task and in CartPole-v1."""
        lib.cp_env_reset(self.env)
        self.gym.reset()
        self.u.state = np.array([self.s[i] for i in range(4)], dtype=np.float64)

    def step_status(self, action: int) -> int:
        """One CartPole-v1 step; the task's status after it."""
        self.gym.step(action)
        st = self.u.state
        s = self.s
        s[0], s[1], s[2], s[3] = float(st[0]), float(st[1]), float(st[2]), float(st[3])
        self.env.actions += 1
        return lib.cp_task_status(ffi.addressof(self.env, "task"), s)

    def _obs(self) -> np.ndarray:
        return np.array([self.s[i] for i in range(4)], dtype=np.float64)

    # ---- the Gymnasium API ----------------------------------------------------------
    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        if seed is not None:
            self._seed(seed)
        self.reset_state()
        return self._obs(), {}

    def step(self, action):
        ffi.memmove(self.prev, self.s, ffi.sizeof("double[4]"))
        status = self.step_status(int(action))
        reward = lib.cp_task_reward(ffi.addressof(self.env, "task"), self.prev, self.s, status)
        terminated = status != lib.CP_RUNNING
        truncated = not terminated and self.env.actions >= self.task.max_actions
        return (self._obs(), float(reward), bool(terminated), bool(truncated),
                {"success": status == lib.CP_SUCCESS, "fell": status == lib.CP_FAILED,
                 "x": float(self.s[0])})

    def close(self):
        self.gym.close()


class GymEngine:
    """A real Gymnasium CartPole-v1 env stepped from Python (through
    :class:`CartPoleTaskEnv`); task logic from the C task functions (the
    same calls as the native engine)."""

    name = "gym"

    def __init__(self, task: TaskConfig, seed: int):
        self.task_env = CartPoleTaskEnv(task, seed)
        self.task = task
        self.env = self.task_env.env
        self.s = self.task_env.s
        self._reset = self.task_env.reset_state
        self._step = self.task_env.step_status
        self.x = ffi.new("double[2]")
        self.prev = ffi.new("double[4]")
        self.before = ffi.new("nl_stats *")

    skip = NativeEngine.skip    # the same task RNG (cp_env) draws the start states

    def run(self, agent, log: EpisodeLog, first: int, n: int) -> None:
        if first < 0 or n < 0 or first + n > log.capacity:
            raise ValueError(f"log holds {log.capacity} episodes, asked {first}+{n}")
        task = ffi.addressof(self.env, "task")
        limit = self.task.max_actions
        s, x = self.s, self.x
        if _is_needs(agent):
            ptr = _agent_pointer(agent, "nl_agent *")
            for e in range(first, first + n):
                ffi.memmove(self.before, core_lib.nl_agent_stats(ptr), ffi.sizeof("nl_stats"))
                self._reset()
                agent.begin_episode()
                status = lib.CP_RUNNING
                while True:
                    lib.cp_task_needs_x(task, s, x)
                    action = agent.act(lib.cp_task_key(task, s), x)
                    status = self._step(action)
                    if status != lib.CP_RUNNING or self.env.actions >= limit:
                        break
                lib.cp_task_needs_x(task, s, x)
                agent.end_episode(lib.cp_task_key(task, s), x, status == lib.CP_FAILED)
                _check(lib.cp_log_nl_episode(log.c, e, ptr, self.before, status,
                                             self.env.actions, s[0]), "cp_log_nl_episode")
        else:
            ptr = _agent_pointer(agent, "nl_ql *")
            prev = self.prev
            for e in range(first, first + n):
                self._reset()
                agent.begin_episode()
                reward = 0.0
                status = lib.CP_RUNNING
                while True:
                    action = agent.act(lib.cp_task_key(task, s), reward)
                    ffi.memmove(prev, s, ffi.sizeof("double[4]"))
                    status = self._step(action)
                    reward = lib.cp_task_reward(task, prev, s, status)
                    if status != lib.CP_RUNNING or self.env.actions >= limit:
                        break
                agent.end_episode(lib.cp_task_key(task, s), reward,
                                  status != lib.CP_RUNNING)
                _check(lib.cp_log_ql_episode(log.c, e, ptr, status, self.env.actions,
                                             s[0]), "cp_log_ql_episode")

    def close(self):
        self.task_env.close()


ENGINES = {"native": NativeEngine, "gym": GymEngine}


def make_engine(name: str, task: TaskConfig, seed: int):
    """An engine by name ('native' or 'gym')."""
    try:
        cls = ENGINES[name]
    except KeyError:
        raise ValueError(f"unknown engine {name!r}; choose one of {sorted(ENGINES)}") from None
    return cls(task, seed)
