"""``needsbot train quadruped``: train one learner on the PyBullet
quadruped (paper section 4.1, spec section 4).

    needsbot train quadruped --algo nl --episodes 200 --seed 0 \\
        --primitives leg --out runs/quad/nl-0

Task: walk 1.0 m forward (ground truth) within 1000 actions without a fall
(torso centre below half its standing height).  Every episode runs the
firmware's controller (shared/nl_ctl.c) tick by tick on the simulated body:
its start-up at the rest pose, the IMU path from MPU counts, progress from
the range sensor, the sensing of shared/nl_quad.c (x = (basic, growth) and
the state key, from what the robot senses and the joint targets it
commanded), the decision, the joint limits and the PCA9685's pulse counts.
One action is one primitive of the chosen set, held for the set's
``ticks`` control ticks of 20 ms.

Writes into OUT:

* ``episodes.csv``: one row per episode (success, fell, actions, final
  distance, lateral offset, time, shares of actions under each dominant
  need, ...); no wall-clock times, so a run is reproducible byte for byte;
* ``summary.json``: settings, primitive set and sensing settings, results;
* ``policy.nlp``: the whole agent in the core's policy format (firmware-
  loadable), and ``policy.ini``: the primitive set and sensing settings
  it was trained with (nl_quad_task_set keys), so ``trainer evaluate`` and
  the firmware rebuild the same sensing;
* ``training.png``: per-episode actions of successes, final distance, falls;
* ``checkpoint.json``: how far the run got (for ``--resume``).

Ctrl-C stops the run at the next action: the episode it cut is dropped
(the agent, RNG included, goes back to where that episode began), the
state of the last finished episode is saved (policy.nlp and episodes.csv,
each replaced atomically, a second Ctrl-C changes nothing) and the command
exits with status 130; ``--resume OUT`` then continues to the very bytes an
uninterrupted run of the same settings writes: every episode's randomness
comes from its own seed (run seed x 100003 + episode), the agent's from
policy.nlp.  The ``interrupted`` column is kept for the file format; it is
0 in every row since no cut episode is written.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from needsbot.trainer import experiment as ex
from needsbot.core.ctl import HOLD, LIMIT
from needsbot.core.nl import NeedsAgent, NeedsParams, QAgent, QLParams
from needsbot.core._nl import ffi, lib
from needsbot.sim.quadruped import SIM_OPTIONS

GOAL_M = 1.0
MAX_ACTIONS = 1000

# (dest, type, default, help)
RUN_OPTIONS = (
    ("max_actions", int, MAX_ACTIONS, "actions per episode at most (paper: 1000)"),
    ("ticks", int, 0, "control ticks (20 ms) per primitive; 0 = the set's default "
                      "(paper 1, leg 4)"),
    ("imu_noise", float, 0.0, "std of IMU noise on every tick's sample (rad/s; "
                              "accelerations 10x in m/s^2)"),
    ("servo_calibration", str, "default", "servo calibration INI the pulse counts go "
                                          "through (default: shared/servo_calibration.ini)"),
    ("robots", str, "random", "robots drawn per episode: a [robot.NAME] of "
                              "sim/quadruped/robots.ini (random: the training distribution), "
                              "FILE:NAME, or none (robot.ini's robot, as before)"),
    ("checkpoint_every", int, 25, "save policy and CSV every this many episodes"),
)
# The simulator options of the heading's work (sim/quadruped/__init__.py
# SIM_OPTIONS; QuadrupedBody's docstring says what each does), on by
# default since the gait set senses the heading; --no-stand-anchors etc.
# give the simulator of the committed leg-set runs (docs/results/quadruped/
# leg-set: their settings.json and policy.ini record them off, and
# `evaluate` reads them from there).
SIM_HELP = {
    "stand_anchors": "feet grip where they touch down (Bullet friction anchors; contacts "
                     "dropped at each reset): the standing robot no longer creeps round",
    "gyro_mean_rate": "the simulated gyro reports each tick's mean rate, not the "
                      "instantaneous one",
    "imu_noise_floor": "a live IMU chip's noise on every sample (needed in SITL with "
                       "--stand-anchors: the firmware stops on frozen samples)",
}
NL_OPTIONS = (
    ("r_max", float, 0.9, "maximum exploration probability r_max (spec 2 step 1)"),
    ("lambda", float, 0.2, "complexity decay lambda: compose with prob r lambda^(l-2)"),
    ("len_max", int, 32, "longest composed behaviour (primitives)"),
    ("phi", float, 1.0, "failure penalty in delta (spec 2 step 8)"),
    ("beta", float, 1.0, "M update rate; 1 stores the latest delta (paper)"),
    ("alpha", float, 0.8, "self-realization inhibition base"),
    ("k", float, 10.0, "need-wave steepness"),
    ("library_capacity", int, 4096, "composed behaviours the library holds"),
    ("table_capacity", int, 1 << 16, "M entries per need level"),
)
QL_OPTIONS = (
    ("eta", float, 0.8, "Q-learning rate"),
    ("gamma", float, 0.8, "Q-learning discount"),
    ("epsilon", float, 0.9, "initial random-action probability (linear decay to 0)"),
    ("q_capacity", int, 1 << 16, "Q-table entries"),
)
# Sensing / primitive-set overrides; None keeps the set's default (see
# shared/nl_quad.h nl_quad_sense_default, nl_quad_primset_default).
SENSE_OPTIONS = ("tilt_limit_rad", "roll_bins", "roll_max_rad", "pitch_bins", "pitch_max_rad",
                 "rate_bins", "rate_max_rad_s", "height_bins", "foot_x_bins", "foot_x_max_m",
                 "foot_lift", "lift_threshold_m", "progress_bins", "fall_ratio",
                 "heading_bins", "heading_max_rad", "heading_limit_rad")
PRIM_OPTIONS = ("step_rad", "stride_m", "lift_m", "push_m")
_INT_SENSE = {"roll_bins", "pitch_bins", "rate_bins", "height_bins", "foot_x_bins",
              "foot_lift", "progress_bins", "heading_bins"}


def _flag(dest: str) -> str:
    return "--" + dest.replace("_", "-")


def add_parameter_options(p: argparse.ArgumentParser) -> None:
    """Every task / learner option (shared with compare quadruped)."""
    p.add_argument("--algo", choices=("nl", "ql"), default="nl",
                   help="learner: needs learning or the Q-learning baseline")
    p.add_argument("--episodes", type=int, default=200,
                   help="training episodes (also E of the exploration schedules)")
    p.add_argument("--primitives", choices=("leg", "paper", "gait"), default="gait",
                   help="primitive set: leg (8 leg-level steps, gaits by composition), "
                        "paper (each of 12 motors -d/0/+d: 3^12) or gait (3 phase-locked "
                        "trot half-cycles that steer)")
    g = p.add_argument_group("task and simulation")
    for dest, typ, default, help_ in RUN_OPTIONS:
        g.add_argument(_flag(dest), dest=dest, type=typ, default=default,
                       metavar=typ.__name__.upper(), help=f"{help_} (default: {default})")
    for dest in SIM_OPTIONS:
        g.add_argument(_flag(dest), dest=dest, action=argparse.BooleanOptionalAction,
                       default=True, help=SIM_HELP[dest])
    for title, opts in (("needs learning (spec 2)", NL_OPTIONS),
                        ("Q-learning (spec 3)", QL_OPTIONS)):
        g = p.add_argument_group(title)
        for dest, typ, default, help_ in opts:
            g.add_argument(_flag(dest), dest=dest, type=typ, default=default,
                           metavar=typ.__name__.upper(), help=f"{help_} (default: {default})")
    g = p.add_argument_group("sensing and primitive set (default: the set's own, "
                             "see shared/nl_quad.h)")
    for dest in SENSE_OPTIONS:
        g.add_argument(_flag(dest), dest=dest, type=int if dest in _INT_SENSE else float,
                       default=None, help=f"nl_quad_sense_cfg.{dest}")
    for dest in PRIM_OPTIONS:
        g.add_argument(_flag(dest), dest=dest, type=float, default=None,
                       help=f"nl_quad_primset.{dest}")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="needsbot train quadruped",
        description="Train needs learning (nl) or Q-learning (ql) to walk the PyBullet "
                    "quadruped 1.0 m forward without falling.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--seed", type=int, default=0, help="run seed: agent RNG and env noise")
    p.add_argument("--out", type=str, default=None,
                   help="output directory (required unless --resume)")
    p.add_argument("--resume", type=str, default=None,
                   help="continue the interrupted run in this directory")
    p.add_argument("--config", type=str, default=None,
                   help="TOML file of option values (keys: option names with underscores)")
    p.add_argument("--no-progress", dest="progress", action="store_false",
                   help="hide the progress bar")
    p.add_argument("--no-plot", dest="plot", action="store_false",
                   help="skip training.png")
    add_parameter_options(p)
    return p


SETTING_KEYS = (["algo", "episodes", "seed", "primitives"] + [o[0] for o in RUN_OPTIONS]
                + list(SIM_OPTIONS)
                + [o[0] for o in NL_OPTIONS] + [o[0] for o in QL_OPTIONS]
                + list(SENSE_OPTIONS) + list(PRIM_OPTIONS))


def settings_from_args(ns) -> Dict[str, Any]:
    return {k: getattr(ns, k) for k in SETTING_KEYS}


def default_settings(**over) -> Dict[str, Any]:
    """Default settings of one run, with overrides (unknown key: error)."""
    s = settings_from_args(build_parser().parse_args([]))
    for k, v in over.items():
        if k not in s:
            raise ex.ConfigError(f"unknown setting {k!r}; valid: {', '.join(sorted(s))}")
        s[k] = v
    return s


def sense_overrides(s) -> Dict[str, Any]:
    return {k: s[k] for k in SENSE_OPTIONS if s.get(k) is not None}


def sim_options(s) -> Dict[str, bool]:
    """The simulator options of settings ``s`` (off where a settings.json
    written before they existed has none)."""
    return {k: bool(s.get(k, False)) for k in SIM_OPTIONS}


def sim_options_ini(tr: Dict[str, str]) -> Dict[str, bool]:
    """The simulator options a policy.ini [trainer] section records (0 or
    1; a policy.ini written before they existed has none: off)."""
    out = {}
    for k in SIM_OPTIONS:
        v = str(tr.get(k, "0")).strip().lower()
        if v not in ("0", "1"):
            raise ValueError(f"policy.ini [trainer] {k} = {v!r}: must be 0 or 1")
        out[k] = v == "1"
    return out


def prim_overrides(s) -> Dict[str, Any]:
    out = {k: s[k] for k in PRIM_OPTIONS if s.get(k) is not None}
    if s.get("ticks"):
        out["ticks"] = s["ticks"]
    return out


# ---- the run ---------------------------------------------------------------------

class Task:
    """The robot (body + the firmware's controller, through the Gymnasium
    env) with the sensing and primitive set of one settings dict; ``agent``
    (a NeedsAgent) is the one the controller decides with."""

    def __init__(self, s: Dict[str, Any], agent=None, render_mode=None, robot_ini=None):
        from needsbot.sim.quadruped.env import QuadrupedEnv
        from needsbot.core.task import PrimitiveSet, Sensing
        from needsbot.core.robot import load_robot

        robot = load_robot(robot_ini)
        self.prims = PrimitiveSet(robot, s["primitives"], prim_overrides(s))
        self.sensing = Sensing(robot, s["primitives"], sense_overrides(s))
        self.env = QuadrupedEnv(robot_ini=robot_ini, render_mode=render_mode,
                                action_ticks=self.prims.ticks, max_actions=s["max_actions"],
                                goal_m=self.sensing.c.goal_m,
                                fall_ratio=self.sensing.c.fall_ratio,
                                imu_noise=s["imu_noise"],
                                servo_calibration=calibration_path(s["servo_calibration"]),
                                sensing=self.sensing, primitives=self.prims,
                                agent=agent if s["algo"] == "nl" else None,
                                robots=s.get("robots", "none"), **sim_options(s))
        self.robot = self.env.robot

    def close(self):
        self.env.close()


def calibration_path(value: str) -> str:
    """The servo_calibration setting as a path ("default": the package's)."""
    from needsbot.core.servo import DEFAULT_CALIBRATION
    return str(DEFAULT_CALIBRATION) if value == "default" else str(value)


def needs_params(s, n_primitives: int) -> NeedsParams:
    return NeedsParams(n_primitives=n_primitives, episodes=s["episodes"], r_max=s["r_max"],
                       lambda_=s["lambda"], len_max=s["len_max"], phi=s["phi"], beta=s["beta"],
                       alpha=s["alpha"], k=s["k"], library_capacity=s["library_capacity"],
                       table_capacity=s["table_capacity"])


def ql_params(s, n_actions: int) -> QLParams:
    return QLParams(n_actions=n_actions, episodes=s["episodes"], eta=s["eta"],
                    gamma=s["gamma"], epsilon=s["epsilon"], table_capacity=s["q_capacity"])


def make_agent(s, n_primitives: int):
    if s["algo"] == "nl":
        return NeedsAgent(needs_params(s, n_primitives), seed=s["seed"])
    return QAgent(ql_params(s, n_primitives), seed=s["seed"])


def validate_settings(s: Dict[str, Any]) -> None:
    """ValueError naming the option for anything the core, sensing or the
    primitive set would reject."""
    if s["algo"] not in ("nl", "ql"):
        raise ValueError(f"--algo {s['algo']!r}: choose nl or ql")
    if s["primitives"] not in ("leg", "paper", "gait"):
        raise ValueError(f"--primitives {s['primitives']!r}: choose leg, paper or gait")
    if not isinstance(s["episodes"], int) or s["episodes"] < 1:
        raise ValueError(f"--episodes {s['episodes']!r}: must be an integer >= 1")
    if not isinstance(s["seed"], int) or s["seed"] < 0:
        raise ValueError(f"--seed {s['seed']!r}: must be an integer >= 0")
    if s["max_actions"] < 1:
        raise ValueError("--max-actions must be >= 1")
    if s["ticks"] < 0:
        raise ValueError("--ticks must be >= 0 (0 = the set's default)")
    from needsbot.sim.quadruped.robots import resolve_one
    resolve_one(s.get("robots", "none"))
    from needsbot.core.servo import ServoCalibration
    try:
        ServoCalibration(calibration_path(s["servo_calibration"]))
    except (FileNotFoundError, ValueError) as e:
        raise ValueError(f"--servo-calibration {s['servo_calibration']!r}: {e}") from None
    from needsbot.core.robot import load_robot
    from needsbot.core.task import PrimitiveSet, Sensing
    robot = load_robot()
    try:
        prims = PrimitiveSet(robot, s["primitives"], prim_overrides(s))
        Sensing(robot, s["primitives"], sense_overrides(s))
    except ValueError as e:
        raise ValueError(f"sensing / primitive options: {e}") from None
    try:
        (needs_params if s["algo"] == "nl" else ql_params)(s, prims.count).to_c()
    except ValueError as e:
        raise ValueError(f"learner options: {e}") from None


COLUMNS = ("episode", "success", "fell", "interrupted", "actions", "final_distance_m",
           "final_progress_m", "final_y_m", "time_s", "basic_share", "growth_share",
           "decisions", "composed", "library")


def run_episode(task: Task, agent, algo: str, env_seed: Optional[int],
                record: Optional[list] = None, frames: Optional[list] = None,
                frame_every: int = 0, stop_flag=None,
                max_frames: Optional[int] = None) -> Dict[str, Any]:
    """One episode, tick by tick as the firmware runs it: the body and the
    controller (shared/nl_ctl.h: start-up, IMU filter, range progress,
    sensing, the needs agent's decision or the Q-learner's primitive, limits,
    pulse counts); the simulator judges ground truth (a fall, success at
    goal_m) and the controller's action limit truncates.  Returns the
    episode's row (without 'episode'), or None when ``stop_flag()`` said
    stop before the episode ended (the agent is then mid-episode: the caller
    drops it).  ``record`` gets (t, x, y, z, roll, pitch, targets...) per
    action; ``frames`` RGB frames every ``frame_every`` actions
    (``max_frames`` at most)."""
    env = task.env
    ctl, c = env.controller, env.controller.c
    env.start(env_seed)
    needs_out = ffi.new("nl_needs *")
    L = ffi.new("double[2]", [1.0, 1.5])
    dom = [0, 0]
    decisions = composed = 0
    if algo == "nl":
        dec_ptr = lib.nl_last_decision(agent._a)
    else:
        agent.begin_episode()
        reward = progress = 0.0
    tick, truth = env.tick, env.body.truth
    ticks_dt = task.prims.ticks * env.control_dt
    t = 0.0
    n = 0
    x_m, y_m, _, fell, success = truth()
    while True:
        # a primitive is due at this tick
        if algo == "nl":
            ctl.decide()
            if dec_ptr.decided:
                decisions += 1
                composed += dec_ptr.composed
            dom[dec_ptr.needs.dominant] += 1
        else:
            ctl.apply(agent.act(c.key, reward))
            lib.nl_needs_eval(c.x, 2, L, 0.8, 10.0, needs_out)
            dom[needs_out.dominant] += 1
        status = tick()
        while status == HOLD:
            status = tick()
        n += 1
        t += ticks_dt
        x_m, y_m, z_m, fell, success = truth()
        if algo != "nl":
            reward = lib.nl_quad_ql_reward(c.progress_m - progress, fell)
            progress = c.progress_m
        if record is not None:
            record.append((t, x_m, y_m, z_m, c.obs.roll, c.obs.pitch, *c.targets))
        if frames is not None and frame_every and n % frame_every == 0 and \
                (max_frames is None or len(frames) < max_frames):
            frames.append(env.render_frame())
        if fell or success or status == LIMIT:
            break
        if stop_flag is not None and stop_flag():
            return None     # cut: the caller drops this episode, unlearnt
    if algo == "nl":
        ctl.end_episode(fell)
    else:
        agent.end_episode(c.key, reward, terminal=bool(fell or success))
    total = max(1, sum(dom))
    row = {"success": int(bool(success)), "fell": int(fell),
           "interrupted": 0, "actions": n,
           "final_distance_m": float(x_m), "final_progress_m": float(c.progress_m),
           "final_y_m": float(y_m), "time_s": float(t),
           "basic_share": dom[0] / total, "growth_share": dom[1] / total,
           "decisions": decisions, "composed": composed,
           "library": agent.library_count if algo == "nl" else 0}
    return row


def summarize(rows: List[Dict[str, Any]]) -> Dict[str, Any]:
    if not rows:
        return {"episodes": 0}
    succ = np.array([r["success"] for r in rows])
    acts = np.array([r["actions"] for r in rows])
    dist = np.array([r["final_distance_m"] for r in rows])
    fell = np.array([r["fell"] for r in rows])
    last = rows[-max(1, len(rows) // 10):]
    return {
        "episodes": len(rows),
        "successes": int(succ.sum()),
        "first_success": ex.first_success(succ),
        "mean_actions_of_successes": ex.mean_or_none(acts[succ == 1]),
        "falls": int(fell.sum()),
        "mean_final_distance_m": float(dist.mean()),
        "max_final_distance_m": float(dist.max()),
        "last_10pct_success_rate": float(np.mean([r["success"] for r in last])),
        "last_10pct_mean_distance_m": float(np.mean([r["final_distance_m"] for r in last])),
        "growth_share": float(np.mean([r["growth_share"] for r in rows])),
        "basic_share": float(np.mean([r["basic_share"] for r in rows])),
    }


def _write_rows(out: Path, rows):
    ex.write_csv(out / "episodes.csv", {c: [r[c] for r in rows] for c in COLUMNS},
                 atomic=True)


def _checkpoint(out: Path, agent, rows) -> None:
    """episodes.csv, then policy.nlp (each replaced atomically): a kill
    between the two leaves more rows than the policy's episodes, which
    --resume cuts back (the episodes are recomputed to the same rows)."""
    _write_rows(out, rows)
    agent.save(out / "policy.nlp")


def _read_rows(path: Path) -> List[Dict[str, Any]]:
    import csv
    rows = []
    with open(path) as f:
        for r in csv.DictReader(f):
            rows.append({c: (float(r[c]) if c.endswith(("_m", "_s", "_share")) else int(r[c]))
                         for c in COLUMNS})
    return rows


def plot_training(rows, path: Path, title: str = "") -> None:
    """Figure-8-style curves of one run: actions of successful episodes,
    final distance per episode, falls (cumulative)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ep = np.arange(len(rows))
    succ = np.array([r["success"] for r in rows], bool)
    acts = np.array([r["actions"] for r in rows], float)
    fig, ax = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    ax[0].bar(ep[succ], acts[succ], width=1.0, color="tab:green")
    ax[0].set_ylabel("actions\n(successes)")
    ax[1].plot(ep, [r["final_distance_m"] for r in rows], lw=0.8)
    ax[1].axhline(GOAL_M, color="grey", ls="--", lw=0.8)
    ax[1].set_ylabel("final distance (m)")
    ax[2].plot(ep, np.cumsum([r["fell"] for r in rows]), color="tab:red")
    ax[2].set_ylabel("falls (cumulative)")
    ax[2].set_xlabel("episode")
    if title:
        ax[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def train(s: Dict[str, Any], out: Path, progress: bool = True, resume: bool = False,
          plot: bool = True, stop_flag=None) -> Dict[str, Any]:
    """Train (or resume) one run into ``out``; returns the summary dict.

    Stops early, keeping the state of the last finished episode (see the
    module doc), when Ctrl-C arrives (main thread, SIGINT not ignored) or
    ``stop_flag()`` returns True (polled after every action)."""
    with ex.StopRequest() as ctrl_c:
        stop = ctrl_c if stop_flag is None else (lambda: ctrl_c() or stop_flag())
        return _train(s, out, progress, resume, plot, stop)


def _train(s, out: Path, progress: bool, resume: bool, plot: bool, stop) -> Dict[str, Any]:
    from needsbot.core.task import write_task_ini

    from needsbot.core.robot import load_robot
    from needsbot.core.task import PrimitiveSet

    out.mkdir(parents=True, exist_ok=True)
    policy = out / "policy.nlp"
    rows: List[Dict[str, Any]] = []
    if resume:
        agent = (NeedsAgent if s["algo"] == "nl" else QAgent).load(policy)
        if (out / "episodes.csv").exists():
            rows = _read_rows(out / "episodes.csv")
        if len(rows) > agent.episode:   # killed between episodes.csv and policy.nlp
            rows = rows[:agent.episode]
        if agent.episode != len(rows):
            raise ValueError(f"{out}: policy.nlp has {agent.episode} episodes but episodes.csv "
                             f"{len(rows)}: the checkpoint is inconsistent; start afresh")
    else:
        ex.write_json(out / "settings.json", s)     # first: --resume needs it
        agent = make_agent(s, PrimitiveSet(load_robot(), s["primitives"],
                                           prim_overrides(s)).count)
        _checkpoint(out, agent, rows)
    task = Task(s, agent)
    ex.write_json(out / "settings.json", s)
    write_task_ini(out / "policy.ini", task.sensing, task.prims,
                   extra={"trainer": {"algo": s["algo"], "seed": s["seed"],
                                      "episodes": s["episodes"],
                                      "servo_calibration": s["servo_calibration"],
                                      "robots": s.get("robots", "none"),
                                      **{k: int(v) for k, v in sim_options(s).items()}}})
    t0 = time.time()
    bar = ex.progress(s["episodes"], f"quadruped {s['algo']} seed {s['seed']}",
                      enabled=progress)
    bar.update(len(rows))
    interrupted = False
    try:
        for e in range(len(rows), s["episodes"]):
            if stop():
                interrupted = True
                break
            start = agent.to_bytes()    # the agent as this episode begins (RNG included)
            row = run_episode(task, agent, s["algo"], env_seed=s["seed"] * 100003 + e,
                              stop_flag=stop)
            if row is None:             # cut by Ctrl-C: dropped, the agent restored
                agent = type(agent).from_bytes(start)
                interrupted = True
                break
            row["episode"] = e
            rows.append(row)
            bar.update(1)
            n_succ = sum(r["success"] for r in rows)
            bar.set_postfix(succ=n_succ, falls=sum(r["fell"] for r in rows),
                            dist=f"{row['final_distance_m']:.2f}")
            if s["checkpoint_every"] and (e + 1) % s["checkpoint_every"] == 0:
                _checkpoint(out, agent, rows)
    finally:
        bar.close()
    _checkpoint(out, agent, rows)
    for bak in (out / "policy.nlp.bak",):
        if bak.exists():
            bak.unlink()
    summary = {
        "task": "quadruped", "algo": s["algo"], "seed": s["seed"],
        "primitive_set": s["primitives"], "primitive_count": task.prims.count,
        "primitive_settings": task.prims.settings(), "sense_settings": task.sensing.settings(),
        "state_keys_possible": task.sensing.key_count,
        "robot_ini": task.robot.path, "settings": s,
        "complete": len(rows) >= s["episodes"] and not interrupted,
        "results": summarize(rows),
        "wall_time_s_this_session": time.time() - t0,
    }
    if s["algo"] == "nl":
        summary["results"]["library"] = agent.library_count
        summary["results"]["m_entries"] = [agent.table_count(0), agent.table_count(1)]
    else:
        summary["results"]["q_entries"] = agent.table_count() if callable(agent.table_count) else agent.table_count
    ex.write_json(out / "summary.json", summary)
    ex.write_json(out / "checkpoint.json", {"episodes_done": len(rows),
                                            "complete": summary["complete"]})
    if plot and rows:
        plot_training(rows, out / "training.png",
                      f"{s['algo']} / {s['primitives']} primitives, seed {s['seed']}")
    task.close()
    return summary


def main(argv: Optional[Sequence[str]] = None) -> int:
    with ex.StopRequest() as ctrl_c:    # from here on Ctrl-C only asks to stop
        return _main(argv, ctrl_c)


def _main(argv, ctrl_c) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    ns = parser.parse_args(argv)
    if ns.resume:
        out = Path(ns.resume)
        try:
            s = json.loads((out / "settings.json").read_text())
        except FileNotFoundError:
            parser.error(f"--resume {out}: no settings.json there (not a quadruped run "
                         f"directory)")
        done = json.loads((out / "checkpoint.json").read_text()) \
            if (out / "checkpoint.json").exists() else {}
        if done.get("complete"):
            print(f"{out}: run already complete ({done['episodes_done']} episodes)")
            return 0
        resume = True
    else:
        ns = ex.parse_args_with_config(parser, argv,
                                       validate=lambda n: validate_settings(settings_from_args(n)))
        if not ns.out:
            parser.error("--out DIR is required (or --resume DIR)")
        out = Path(ns.out)
        s = settings_from_args(ns)
        resume = False
    summary = train(s, out, progress=ns.progress, resume=resume, plot=ns.plot,
                    stop_flag=ctrl_c)
    r = summary["results"]
    state = "complete" if summary["complete"] else (
        f"stopped by Ctrl-C after {r['episodes']} finished episodes (a cut episode is "
        f"dropped); continue with: needsbot train quadruped --resume {out}")
    print(f"quadruped {s['algo']} ({s['primitives']} primitives) seed {s['seed']}: "
          f"{r.get('successes', 0)}/{r['episodes']} successes, first at "
          f"{r.get('first_success')}, falls {r.get('falls', 0)}, mean final distance "
          f"{r.get('mean_final_distance_m', float('nan')):.3f} m [{state}] -> {out}")
    return 0 if summary["complete"] else 130


if __name__ == "__main__":
    sys.exit(main())
