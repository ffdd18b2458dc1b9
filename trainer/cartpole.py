"""``needsbot train cartpole``: train one learner on the paper's cart-pole
task (needs-learning paper section 3, spec section 4).

    needsbot train cartpole --algo nl --episodes 5000 --seed 0 \\
        --engine native --out runs/cartpole/nl-0

Writes ``OUT/episodes.csv`` (one row per episode; no timings, so the same
settings give the same bytes), ``OUT/summary.json``, ``OUT/config.toml``
(every setting used, loadable with ``--config``) and ``OUT/policy.nlp`` (the
trained agent in the core's policy format).

Ctrl-C stops at the next whole chunk of episodes (no episode is ever cut),
saves the agent and the finished episodes (``OUT/checkpoint.npz``, then
``OUT/policy.nlp``) and exits with status 130; ``--resume OUT`` continues
to the very bytes an uninterrupted run writes (the task RNG is drawn past
the finished episodes' start states, the agent's RNG is in policy.nlp).

Every algorithm parameter of the spec, the task and the discretiser is an
option; ``--config FILE.toml`` sets any of them by their option name with
underscores (``r_max = 0.9``, ``lambda = 0.2``, ``theta_bins = 8``; tables
like ``[nl]`` only group keys).  Command-line options win over the file.
A bad value stops the command before anything runs, naming the option.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any, Dict, Optional, Sequence

import numpy as np

from needsbot.sim.cartpole import (GYM_THETA_LIMIT, GYM_X_LIMIT, LOG_FIELDS, N_ACTIONS,
                                   STATE_VARS, EpisodeLog, TaskConfig, make_engine)
from needsbot.trainer import experiment as ex
from needsbot.core.nl import NeedsAgent, NeedsParams, QAgent, QLParams

WINDOW = 500  # episodes per success-rate window (the reporting unit)

_NL_DEFAULT = NeedsParams(n_primitives=N_ACTIONS, episodes=5000)
_QL_DEFAULT = QLParams(n_actions=N_ACTIONS, episodes=5000)
_TASK_DEFAULT = TaskConfig()

# (dest, type, default, help): the needs learner (spec section 2).
NL_OPTIONS = (
    ("r_max", float, _NL_DEFAULT.r_max,
     "maximum exploration probability r_max; r = r_max (1 - e/E) (spec 2 step 1)"),
    ("lambda", float, _NL_DEFAULT.lambda_,
     "complexity decay: composing behaviours of total length l has probability "
     "r * lambda^(l-2) (spec 2 step 4)"),
    ("len_max", int, _NL_DEFAULT.len_max, "longest composed behaviour, in primitives"),
    ("phi", float, _NL_DEFAULT.phi,
     "failure penalty subtracted from the improvement delta (spec 2 step 8)"),
    ("beta", float, _NL_DEFAULT.beta,
     "M-table update rate; 1 stores the latest delta (paper), < 1 averages"),
    ("alpha", float, _NL_DEFAULT.alpha,
     "self-realization inhibition base: c = 1 + alpha * x_growth (spec 1)"),
    ("k", float, _NL_DEFAULT.k, "steepness of the need wave (spec 1)"),
    ("library_capacity", int, _NL_DEFAULT.library_capacity,
     "composed behaviours the library can hold"),
    ("table_capacity", int, _NL_DEFAULT.table_capacity,
     "entries per M table (per need level)"),
    ("nl_options", int, _NL_DEFAULT.options,
     "NL_OPT_* bit flags of shared/nl.h (0 = the spec exactly)"),
)
# The Q-learning baseline (spec section 3).
QL_OPTIONS = (
    ("eta", float, _QL_DEFAULT.eta, "Q-learning rate"),
    ("gamma", float, _QL_DEFAULT.gamma, "Q-learning discount"),
    ("epsilon", float, _QL_DEFAULT.epsilon,
     "initial random-action probability, decaying linearly to 0"),
    ("q_capacity", int, _QL_DEFAULT.table_capacity, "Q-table entries (state, action)"),
)
_UNITS = {"x": "m", "x_dot": "m/s", "theta": "rad", "theta_dot": "rad/s"}
# The task and discretiser (sim/cartpole.py, sim/native/cp_task.h).
TASK_OPTIONS = (
    ("success_x", float, _TASK_DEFAULT.success_x, "success when the cart reaches x >= this (m)"),
    ("fail_theta", float, _TASK_DEFAULT.fail_theta, "failure when |pole angle| > this (rad)"),
    ("fail_x", float, _TASK_DEFAULT.fail_x, "failure when |x| > this: off the track (m)"),
    ("max_actions", int, _TASK_DEFAULT.max_actions, "actions per episode at most"),
    ("init_range", float, _TASK_DEFAULT.init_range,
     "initial state variables uniform in [-init_range, init_range)"),
    ("L_growth", float, _TASK_DEFAULT.L_growth,
     "top of the growth variable x2 = L_growth * x / success_x (spec L_2)"),
    ("basic_lookahead", float, _TASK_DEFAULT.basic_lookahead,
     "beyond the paper: basic x1 uses theta + T * theta_dot (s; 0 = spec)"),
    ("growth_lookahead", float, _TASK_DEFAULT.growth_lookahead,
     "beyond the paper: growth x2 uses x + T * x_dot (s; 0 = spec)"),
    ("growth_origin", float, _TASK_DEFAULT.growth_origin,
     "beyond the paper: x where growth x2 = 0 (m, <= 0; 0 = spec)"),
    ("growth_stretch", float, _TASK_DEFAULT.growth_stretch,
     "beyond the paper: x2 reaches L_growth at origin + stretch * (success_x - "
     "origin) (1 = spec)"),
    ("step_reward", float, _TASK_DEFAULT.step_reward, "Q-learning reward per action"),
    ("progress_gain", float, _TASK_DEFAULT.progress_gain,
     "Q-learning reward per metre moved right in one action"),
    ("fail_reward", float, _TASK_DEFAULT.fail_reward, "Q-learning reward added on failure"),
) + tuple(
    item for v in STATE_VARS for item in (
        (f"{v}_bins", int, getattr(_TASK_DEFAULT, f"{v}_bins"),
         f"discretiser cells for {v} (1 ignores it)"),
        (f"{v}_lo", float, getattr(_TASK_DEFAULT, f"{v}_lo"),
         f"discretiser range low end for {v} ({_UNITS[v]})"),
        (f"{v}_hi", float, getattr(_TASK_DEFAULT, f"{v}_hi"),
         f"discretiser range high end for {v} ({_UNITS[v]})"),
    ))
ALL_OPTIONS = NL_OPTIONS + QL_OPTIONS + TASK_OPTIONS


def _flag(dest: str) -> str:
    return "--" + dest.replace("_", "-")


def add_parameter_options(parser: argparse.ArgumentParser) -> None:
    """The spec's and the task's parameters as typed options (shared with
    ``compare cartpole``)."""
    for title, opts in (("needs learning (spec 2)", NL_OPTIONS),
                        ("Q-learning (spec 3)", QL_OPTIONS),
                        ("task and discretiser (spec 4)", TASK_OPTIONS)):
        g = parser.add_argument_group(title)
        for dest, typ, default, help_ in opts:
            g.add_argument(_flag(dest), dest=dest, type=typ, default=default,
                           metavar=typ.__name__.upper(), help=help_)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="needsbot train cartpole",
        description="Train needs learning (nl) or Q-learning (ql) on the paper's "
                    "cart-pole task: push the cart to x >= 0.5 m without the pole "
                    "leaning past 0.2 rad.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--algo", choices=("nl", "ql"), default="nl",
                   help="learner: needs learning or the Q-learning baseline")
    p.add_argument("--episodes", type=int, default=5000,
                   help="training episodes (also E of the exploration schedules)")
    p.add_argument("--seed", type=int, default=0,
                   help="run seed: agent RNG and the task's initial states")
    p.add_argument("--engine", choices=("native", "gym"), default="native",
                   help="native: episodes in C; gym: a Gymnasium env stepped from Python")
    p.add_argument("--out", type=str, default=None,
                   help="output directory (required unless --resume)")
    p.add_argument("--resume", type=str, default=None,
                   help="continue the run Ctrl-C stopped in this directory (its "
                        "config.toml gives every setting)")
    p.add_argument("--config", type=str, default=None,
                   help="TOML file of option values (keys: option names with underscores)")
    p.add_argument("--no-progress", dest="progress", action="store_false",
                   help="hide the progress bar")
    add_parameter_options(p)
    return p


# ---- settings -> objects ----------------------------------------------------------

def settings_from_args(ns: argparse.Namespace) -> Dict[str, Any]:
    """Every setting of one run as a plain (picklable, TOML-able) dict."""
    keys = ["algo", "episodes", "seed", "engine"] + [o[0] for o in ALL_OPTIONS]
    return {k: getattr(ns, k) for k in keys}


def default_settings(**over) -> Dict[str, Any]:
    """The paper-default settings of one run, with overrides."""
    ns = build_parser().parse_args(["--out", "-"])
    s = settings_from_args(ns)
    for k, v in over.items():
        if k not in s:
            raise ex.ConfigError(f"unknown setting {k!r}; valid: {', '.join(sorted(s))}")
        s[k] = v
    return s


def needs_params(s: Dict[str, Any]) -> NeedsParams:
    return NeedsParams(n_primitives=N_ACTIONS, episodes=s["episodes"], r_max=s["r_max"],
                       lambda_=s["lambda"], len_max=s["len_max"], phi=s["phi"],
                       beta=s["beta"], alpha=s["alpha"], k=s["k"],
                       library_capacity=s["library_capacity"],
                       table_capacity=s["table_capacity"], options=s["nl_options"],
                       L=(1.0, s["L_growth"]))


def ql_params(s: Dict[str, Any]) -> QLParams:
    return QLParams(n_actions=N_ACTIONS, episodes=s["episodes"], eta=s["eta"],
                    gamma=s["gamma"], epsilon=s["epsilon"], table_capacity=s["q_capacity"])


def task_config(s: Dict[str, Any]) -> TaskConfig:
    return TaskConfig(**{o[0]: s[o[0]] for o in TASK_OPTIONS})


_FIELD_TO_OPTION = {"lambda_": "lambda", "options": "nl_options", "L": "L_growth"}
_QL_FIELD_TO_OPTION = {"table_capacity": "q_capacity"}


def validate_settings(s: Dict[str, Any]) -> None:
    """Raise ValueError naming the bad option (and the fix) for any setting
    the core or the task would reject."""
    if s["algo"] not in ("nl", "ql"):
        raise ValueError(f"--algo {s['algo']!r}: choose nl or ql")
    if s["engine"] not in ("native", "gym"):
        raise ValueError(f"--engine {s['engine']!r}: choose native or gym")
    if not isinstance(s["episodes"], int) or not 1 <= s["episodes"] < 2 ** 32:
        raise ValueError(f"--episodes {s['episodes']!r}: must be an integer >= 1")
    if not isinstance(s["seed"], int) or not 0 <= s["seed"] < 2 ** 64:
        raise ValueError(f"--seed {s['seed']!r}: must be an integer in 0 .. 2^64-1")
    bad = task_config(s).field_problems()
    if bad:
        raise ValueError("; ".join(f"{_flag(k)}: {why}" for k, why in bad.items()))
    for make, fields, fmap in ((needs_params, NeedsParams._C_FIELDS + ("L",), _FIELD_TO_OPTION),
                               (ql_params, QLParams._C_FIELDS, _QL_FIELD_TO_OPTION)):
        try:
            make(s).to_c()
        except ValueError as e:
            # needsbot.core.nl names the params field ("NeedsParams.lambda_ = 2 ..."):
            # say which command-line option that is.
            msg = str(e)
            for field in sorted(fields, key=len, reverse=True):
                if f"Params.{field} =" in msg:
                    raise ValueError(f"{_flag(fmap.get(field, field))}: {msg}") from None
            raise
    if s["engine"] == "gym":
        if s["fail_theta"] > GYM_THETA_LIMIT or s["fail_x"] > GYM_X_LIMIT:
            raise ValueError(f"--engine gym needs --fail-theta <= {GYM_THETA_LIMIT:.4f} and "
                             f"--fail-x <= {GYM_X_LIMIT} (Gymnasium ends episodes there); "
                             "use --engine native")


def make_agent(s: Dict[str, Any]):
    if s["algo"] == "nl":
        return NeedsAgent(needs_params(s), seed=s["seed"])
    return QAgent(ql_params(s), seed=s["seed"])


# ---- training ------------------------------------------------------------------------

def train(s: Dict[str, Any], show_progress: bool = False, desc: Optional[str] = None):
    """Run one training: returns (EpisodeLog, agent).  Deterministic in s."""
    validate_settings(s)
    agent = make_agent(s)
    log = EpisodeLog(s["episodes"])
    run_episodes(s, agent, log, 0, show_progress, desc)
    return log, agent


def run_episodes(s: Dict[str, Any], agent, log: EpisodeLog, first: int,
                 show_progress: bool = False, desc: Optional[str] = None,
                 stop=None) -> int:
    """Train ``agent`` on episodes ``first`` .. ``s["episodes"] - 1`` (the
    first ``first`` are done: their start states are drawn past), filling
    ``log``; ``stop()`` is asked between chunks of whole episodes.  Returns
    the episodes done (all of them unless stop() said stop)."""
    engine = make_engine(s["engine"], task_config(s), s["seed"])
    engine.skip(first)
    n = s["episodes"]
    chunk = max(1, min(1000, n // 100)) if s["engine"] == "native" else 1
    bar = ex.progress(n, desc or f"{s['algo']} seed {s['seed']}", enabled=show_progress)
    bar.update(first)
    done = first
    try:
        while done < n and not (stop is not None and stop()):
            k = min(chunk, n - done)
            engine.run(agent, log, done, k)
            done += k
            bar.update(k)
            if done % max(chunk, 50) == 0 or done == n:
                bar.set_postfix(successes=int(log["success"][:done].sum()), refresh=False)
    finally:
        bar.close()
        close = getattr(engine, "close", None)
        if close:
            close()
    return done


def save_checkpoint(out: Path, log: EpisodeLog, agent, done: int) -> None:
    """A stopped run: the log of its ``done`` finished episodes
    (checkpoint.npz), then the agent (policy.nlp), each replaced atomically;
    a kill between the two leaves more episodes in the log than in the
    agent, which --resume cuts back."""
    import io
    buf = io.BytesIO()
    np.savez(buf, episodes_done=np.int64(done),
             **{name: arr[:done] for name, arr in log.arrays.items()})
    ex.write_atomic(out / "checkpoint.npz", buf.getvalue())
    agent.save(str(out / "policy.nlp"))


def load_checkpoint(s: Dict[str, Any], out: Path):
    """(EpisodeLog with the finished episodes, agent, episodes done) of a
    run save_checkpoint stopped; ValueError naming the file and the fix."""
    from needsbot.core.nl import PolicyError, load_policy
    ck, pol = out / "checkpoint.npz", out / "policy.nlp"
    fix = f"start afresh: needsbot train cartpole --config {out / 'config.toml'} --out NEW_DIR"
    try:
        agent = load_policy(pol)
        with np.load(ck) as z:
            done = int(z["episodes_done"])
            arrays = {name: z[name] for name, _, _ in LOG_FIELDS}
    except FileNotFoundError as e:
        raise ValueError(f"--resume {out}: {Path(e.filename).name} is missing: not a stopped "
                         f"cart-pole run; {fix}") from None
    except (PolicyError, OSError, KeyError, ValueError) as e:
        raise ValueError(f"--resume {out}: the checkpoint does not load ({e}); {fix}") from None
    want = "needs" if s["algo"] == "nl" else "ql"
    if agent.kind != want or agent.episode > done:
        raise ValueError(f"--resume {out}: policy.nlp ({agent.kind}, {agent.episode} episodes) "
                         f"does not match checkpoint.npz ({s['algo']}, {done} episodes); {fix}")
    done = agent.episode            # a kill after checkpoint.npz, before policy.nlp
    log = EpisodeLog(s["episodes"])
    for name, arr in arrays.items():
        log.arrays[name][:done] = arr[:done]
    return log, agent, done


def episode_columns(log: EpisodeLog, algo: str) -> Dict[str, Any]:
    """The columns of episodes.csv."""
    a = log.arrays
    n = log.capacity
    cols: Dict[str, Any] = {
        "episode": range(n),
        "success": a["success"], "actions": a["actions"],
        "final_x": a["final_x"], "fell": a["fell"],
    }
    if algo == "nl":
        d = np.maximum(a["decisions"], 1).astype(np.float64)
        cols["decisions"] = a["decisions"]
        cols["share_basic"] = [f"{v:.6f}" for v in a["decisions_basic"] / d]
        cols["share_growth"] = [f"{v:.6f}" for v in a["decisions_growth"] / d]
        cols["library"] = a["library"]
        cols["m_basic"] = a["table_basic"]
        cols["m_growth"] = a["table_growth"]
    else:
        cols["q_entries"] = a["table_basic"]
    return cols


def run_summary(log_arrays: Dict[str, np.ndarray], s: Dict[str, Any]) -> Dict[str, Any]:
    """summary.json of one run (no timings)."""
    a = log_arrays
    succ = a["success"].astype(bool)
    n = len(succ)
    last = succ[max(0, n - WINDOW):]
    out = {
        "algo": s["algo"], "engine": s["engine"], "seed": s["seed"], "episodes": n,
        "first_success": ex.first_success(succ),
        "successes": int(succ.sum()),
        "falls": int(a["fell"].sum()),
        "action_limit": int((~succ & (a["fell"] == 0)).sum()),
        "mean_actions_success": ex.mean_or_none(a["actions"][succ]),
        "mean_final_x": float(np.mean(a["final_x"])) if n else None,
        "success_rate_last_window": float(last.mean()) if n else None,
        "window": WINDOW,
        "success_rate_per_window": [
            {"start": w, "end": min(w + WINDOW, n), "rate": float(succ[w:w + WINDOW].mean())}
            for w in range(0, n, WINDOW)],
    }
    if s["algo"] == "nl":
        out["final_tables"] = {"library": int(a["library"][-1]), "m_basic": int(a["table_basic"][-1]),
                               "m_growth": int(a["table_growth"][-1])}
        dec = a["decisions"].sum()
        out["share_decisions_basic"] = float(a["decisions_basic"].sum() / dec) if dec else None
    else:
        out["final_tables"] = {"q_entries": int(a["table_basic"][-1])}
    out["settings"] = dict(s)
    return out


def write_run(s: Dict[str, Any], out: Path, log: EpisodeLog,
              episodes_csv: bool = True) -> Dict[str, Any]:
    """A run's results into ``out``: summary.json and (``episodes_csv``)
    episodes.csv; returns the summary.  Deterministic in ``s``."""
    if episodes_csv:
        ex.write_csv(out / "episodes.csv", episode_columns(log, s["algo"]))
    summary = run_summary(log.arrays, s)
    ex.write_json(out / "summary.json", summary)
    return summary


def read_episodes(path: Path) -> Dict[str, np.ndarray]:
    """The arrays the comparisons use (success, fell, actions, final_x) from
    an episodes.csv written by :func:`write_run` (floats are exact: repr)."""
    import csv

    types = {name: dt for name, dt, _ in LOG_FIELDS}
    cols: Dict[str, list] = {"success": [], "fell": [], "actions": [], "final_x": []}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            for k, v in cols.items():
                v.append(row[k])
    return {k: np.array([float(x) for x in v] if k == "final_x" else [int(x) for x in v],
                        dtype=types[k]) for k, v in cols.items()}


def settings_toml(s: Dict[str, Any], per_run: bool = True) -> str:
    """The settings as a TOML file loadable with --config; per_run=False
    leaves out algo and seed, so `compare cartpole --config` takes it too."""
    run_keys = ("algo", "episodes", "seed", "engine") if per_run else ("episodes", "engine")
    lines = ["# needsbot train cartpole --config this-file --out DIR"
             if per_run else
             "# needsbot train cartpole|compare cartpole --config this-file --out DIR", ""]
    groups = (("run", list(run_keys)),
              ("nl", [o[0] for o in NL_OPTIONS]), ("ql", [o[0] for o in QL_OPTIONS]),
              ("task", [o[0] for o in TASK_OPTIONS]))
    for title, keys in groups:
        lines.append(f"[{title}]")
        lines += [f"{k} = {ex.toml_value(s[k])}" for k in keys]
        lines.append("")
    return "\n".join(lines)


def main(argv: Optional[Sequence[str]] = None) -> int:
    with ex.StopRequest() as ctrl_c:    # from here on Ctrl-C only asks to stop
        return _main(argv, ctrl_c)


def _main(argv, ctrl_c) -> int:
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    ns = parser.parse_args(argv)
    if ns.resume:
        out = Path(ns.resume)
        cfg = out / "config.toml"
        if not cfg.is_file():
            parser.error(f"--resume {out}: no config.toml there (not a cart-pole run "
                         f"directory)")
        if (out / "summary.json").is_file() and not (out / "checkpoint.npz").exists():
            print(f"{out}: run already complete")
            return 0
        ns = ex.parse_args_with_config(parser, ["--config", str(cfg), "--out", str(out)],
                                       validate=lambda n: validate_settings(settings_from_args(n)))
        s = settings_from_args(ns)
        try:
            log, agent, first = load_checkpoint(s, out)
        except ValueError as e:
            parser.error(str(e))
        ns.progress = parser.parse_args(argv).progress
    else:
        ns = ex.parse_args_with_config(parser, argv,
                                       validate=lambda n: validate_settings(settings_from_args(n)))
        if not ns.out:
            parser.error("--out DIR is required (or --resume DIR)")
        s = settings_from_args(ns)
        out = Path(ns.out)
        if out.exists() and not out.is_dir():
            parser.error(f"--out {ns.out!r} is a file; give a directory")
        out.mkdir(parents=True, exist_ok=True)
        ex.write_text(out / "config.toml", settings_toml(s))   # first: --resume needs it
        agent, log, first = make_agent(s), EpisodeLog(s["episodes"]), 0
    t0, c0 = time.perf_counter(), time.process_time()
    done = run_episodes(s, agent, log, first, show_progress=ns.progress, stop=ctrl_c)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    if done < s["episodes"]:
        save_checkpoint(out, log, agent, done)
        print(f"{s['algo']} seed {s['seed']} ({s['engine']}): stopped by Ctrl-C after {done} "
              f"of {s['episodes']} episodes; continue with: needsbot train cartpole "
              f"--resume {out}")
        return 130
    summary = write_run(s, out, log)
    agent.save(str(out / "policy.nlp"))
    for stale in (out / "checkpoint.npz", out / "policy.nlp.bak"):
        if stale.exists():
            stale.unlink()
    steps = int(log["actions"][first:].sum())
    print(f"{s['algo']} seed {s['seed']} ({s['engine']}): {summary['successes']} successes, "
          f"{summary['falls']} falls in {s['episodes']} episodes; first success "
          f"{summary['first_success']}; last {WINDOW}: "
          f"{summary['success_rate_last_window']:.3f}; {steps} steps in {cpu:.2f} s CPU "
          f"({wall:.2f} s wall) -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
