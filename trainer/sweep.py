"""Sweeps of learner settings, for any task: the stages of a TOML spec run in
order through needsbot.trainer.runner (``needsbot sweep cartpole``,
``needsbot sweep quadruped``).  Every configuration tried is written down,
good or bad.

The spec is a TOML file of stages:

    [[stage]]                 # explicit configurations
    name = "paper"
    seeds = 20
    configs = [ { label = "paper defaults" },
                { label = "lambda 0.5", lambda = 0.5 } ]

    [[stage]]                 # one parameter at a time around a base
    name = "around-best"
    kind = "one-at-a-time"
    base = { basic_lookahead = 0.15, theta_bins = 4 }
    vary = { lambda = [0.1, 0.4], beta = [0.1, 0.5] }

    [[stage]]                 # the best so far on other seeds (a check)
    name = "held-out"
    seed_base = 1000
    kind = "one-at-a-time"
    base = "best"
    vary = {}

    [[stage]]                 # random combinations (seeded)
    name = "random"
    kind = "random"
    samples = 100
    sample_seed = 1
    space = { lambda = [0.05, 0.2], len_max = [2, 3, 32] }
    fixed = { len_max = 3 }

Keys inside configurations are the options of ``needsbot train TASK``
(underscored); everything not set stays at its default.  ``base = "best"``
starts from the best configuration of the stages so far (``"best:STAGE"``:
of that stage); best = most seeds at the goal (success in >= 95% of the
last window of episodes), then the highest worst seed, then the highest
mean.  ``seed_base`` in a stage runs it on other seeds (a held-out check;
such rows never count as best).

Every run has its own folder ``RUNS/<hash>`` (``--runs``, default
``OUT/runs``), named by a hash of its job and settings: a sweep that is run
again, interrupted or with stages added, skips every run it finished
before.  Writes ``OUT/sweeps.json`` (every configuration, its settings and
statistics), ``OUT/sweeps.md`` (the tables) and ``OUT/best.toml`` (the best
configuration, loadable with ``--config``).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import random
import shlex
import sys
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from needsbot.trainer import experiment as ex
from needsbot.trainer import runner

GOAL = 0.95
LEARNER_NAMES = {"nl": "needs-learning", "ql": "Q-learning"}


class SweepTask:
    """What a sweep needs to know of a task.

    ``defaults``: the settings of one run (every key); ``check(s)`` raises
    ValueError for bad settings; ``job``: the runner job of one run;
    ``per_seed(run_dir)``: that run's {"last", "successes", "first",
    "falls"} (+ any ``extra`` keys); ``extra``: [(key, column header,
    format)] of further per-configuration means shown in sweeps.md;
    ``best_toml(s)``: the settings as a --config file; ``window``: episodes
    of the "last" success rate; ``title``: the task's name in sweeps.md;
    ``job_settings(s)``: what the job gets for a run's settings (default:
    the settings).
    """

    def __init__(self, name: str, title: str, defaults: Dict[str, Any],
                 check: Callable[[Dict[str, Any]], None], job: str,
                 per_seed: Callable[[Path], Dict[str, Any]], best_toml: Callable[[Dict], str],
                 window: int, extra: Sequence[Tuple[str, str, str]] = (),
                 job_settings: Callable[[Dict[str, Any]], Dict[str, Any]] = dict):
        self.name, self.title, self.defaults, self.check = name, title, defaults, check
        self.job, self.per_seed, self.best_toml = job, per_seed, best_toml
        self.window, self.extra, self.job_settings = window, tuple(extra), job_settings


def _stats(per_seed: List[Dict[str, Any]], episodes: int, extra) -> Dict[str, Any]:
    last = [r["last"] for r in per_seed]
    first = [episodes if r["first"] is None else r["first"] for r in per_seed]
    st = ex.mean_ci(last, bounds=(0.0, 1.0))
    out = {"seeds": len(per_seed), "last_rate": st["mean"],
           "last_ci": [st["ci_low"], st["ci_high"]],
           "last_min": min(last), "seeds_at_goal": sum(v >= GOAL for v in last),
           "successes_mean": float(np.mean([r["successes"] for r in per_seed])),
           "first_median": float(np.median(first)),
           "never": sum(r["first"] is None for r in per_seed),
           "last_per_seed": last}
    for key, _, _ in extra:
        vals = [r[key] for r in per_seed if r.get(key) is not None]
        out[key] = float(np.mean(vals)) if vals else None
    return out


def _score(st) -> tuple:
    return (st["seeds_at_goal"], st["last_min"], st["last_rate"])


def run_name(job: str, settings: Dict[str, Any]) -> str:
    """The folder name of a sweep run: a hash of what it computes."""
    text = json.dumps([job, ex.to_jsonable(settings)], sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


class Sweep:
    def __init__(self, task: SweepTask, episodes: int, seed_base: int, store: runner.RunStore,
                 backend, job: Optional[str] = None, show_progress: bool = True,
                 retries: int = 2):
        self.task, self.episodes, self.seed_base = task, episodes, seed_base
        self.store, self.backend, self.show_progress, self.retries = (
            store, backend, show_progress, retries)
        self.job = job or task.job
        self.rows: List[Dict[str, Any]] = []
        self.defaults = task.defaults
        self.reports: List[runner.RunReport] = []

    def settings(self, over: Dict[str, Any], seed: int) -> Dict[str, Any]:
        s = dict(self.defaults)
        for k, v in over.items():
            if k not in s or k in ("algo", "seed", "engine"):
                raise ex.ConfigError(f"sweep: unknown setting {k!r}; use option names of "
                                     f"`needsbot train {self.task.name}` (underscored)")
            s[k] = type(s[k])(v) if isinstance(s[k], float) and isinstance(v, int) else v
        s["seed"] = seed
        self.task.check(s)
        return s

    def run(self, stage: str, configs: List[Dict[str, Any]], seeds: int,
            seed_base: Optional[int] = None) -> runner.RunReport:
        """Run one stage; adds its rows unless a run failed or Ctrl-C stopped it."""
        base = self.seed_base if seed_base is None else seed_base
        grid: List[List[runner.Run]] = []
        for c in configs:
            over = {k: v for k, v in c.items() if k != "label"}
            row = []
            for i in range(seeds):
                s = self.task.job_settings(self.settings(over, base + i))
                row.append(runner.Run(run_name(self.job, s), self.job, s))
            grid.append(row)
        unique = list({r.name: r for row in grid for r in row}.values())
        report = runner.run_all(unique, self.store, self.backend, stage, self.show_progress,
                                self.retries)
        self.reports.append(report)
        if not report.complete():
            return report
        for c, row in zip(configs, grid):
            over = {k: v for k, v in c.items() if k != "label"}
            per = [self.task.per_seed(self.store.path(r)) for r in row]
            self.rows.append({"stage": stage, "label": c.get("label", _label(over)),
                              "set": over, "seed_base": base,
                              **_stats(per, self.episodes, self.task.extra)})
        return report

    def best(self, stage: Optional[str] = None) -> Optional[Dict[str, Any]]:
        """The best configuration run on the default seeds (held-out seed
        sets only check, they do not select), of one stage or of all."""
        rows = [r for r in self.rows if r["seed_base"] == self.seed_base
                and (stage is None or r["stage"] == stage)]
        return max(rows, key=_score) if rows else None


def _label(over: Dict[str, Any]) -> str:
    return ", ".join(f"{k}={v}" for k, v in over.items()) or "paper defaults"


def stage_configs(stage: Dict[str, Any], sweep: Sweep) -> List[Dict[str, Any]]:
    kind = stage.get("kind", "list")
    if kind == "list":
        return list(stage["configs"])
    base = stage.get("base", {})
    if isinstance(base, str):  # "best" or "best:STAGE"
        b = sweep.best(base.partition(":")[2] or None)
        if b is None:
            raise ex.ConfigError(f"sweep: base = {base!r} before any such configuration ran")
        base = dict(b["set"])
    base = {**base, **stage.get("fixed", {})}
    if kind == "one-at-a-time":
        out = [dict(base, label="base: " + _label(base))]
        for k, vals in stage["vary"].items():
            for v in vals:
                if base.get(k, sweep.defaults.get(k)) != v:   # not the base itself
                    out.append(dict(base, **{k: v}, label=f"base with {k}={v}"))
        return out
    if kind == "random":
        rnd = random.Random(stage.get("sample_seed", 0))
        out = []
        for _ in range(int(stage["samples"])):
            c = dict(base)
            for k, vals in stage["space"].items():
                c[k] = rnd.choice(vals)
            out.append(c)
        return out
    raise ex.ConfigError(f"sweep stage {stage.get('name')!r}: unknown kind {kind!r} "
                         "(list, one-at-a-time, random)")


def _fmt_rate(r) -> str:
    lo, hi = r["last_ci"]
    ci = f" [{lo:.3f}, {hi:.3f}]" if lo is not None else ""
    return f"{r['last_rate']:.3f}{ci}"


def sweeps_md(rows: List[Dict[str, Any]], task: SweepTask, episodes: int, command: str,
              algo: str = "nl") -> str:
    W = task.window
    lines = [f"# {task.title} {LEARNER_NAMES[algo]} sweeps", "",
             f"Every configuration tried, {episodes} episodes per run. Goal: success in >= "
             f"{GOAL:.0%} of the last {W} episodes in every seed. *last {W}*: mean "
             "over seeds of each seed's success rate in its last window [95% t-interval]; "
             "*min*: the worst seed; *at goal*: seeds meeting the bar. Settings not listed "
             "are the paper defaults.", "",
             "Command:", "", f"    {command}", ""]
    stages: Dict[str, List[Dict[str, Any]]] = {}
    for r in rows:
        stages.setdefault(r["stage"], []).append(r)
    for name, rs in stages.items():
        lines += [f"## {name}", "", ex.md_table(
            ["configuration", "seeds", f"last {W}", "min", "at goal", "successes/run",
             "median first success"] + [h for _, h, _ in task.extra],
            [[r["label"], r["seeds"], _fmt_rate(r), f"{r['last_min']:.3f}",
              f"{r['seeds_at_goal']}/{r['seeds']}", f"{r['successes_mean']:.0f}",
              f"{r['first_median']:.0f}"]
             + ["n/a" if r[k] is None else format(r[k], f) for k, _, f in task.extra]
             for r in sorted(rs, key=_score, reverse=True)]), ""]
    return "\n".join(lines)


def build_parser(task_name: str, description: str, episodes: int) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=f"needsbot sweep {task_name}", description=description,
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--spec", required=True,
                   help="TOML file of sweep stages (see needsbot.trainer.sweep)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--runs", type=str, default=None,
                   help="folder of the run folders (default: OUT/runs)")
    p.add_argument("--episodes", type=int, default=episodes, help="episodes per run")
    p.add_argument("--seed-base", type=int, default=0, help="first run seed")
    p.add_argument("--algo", choices=("nl", "ql"), default="nl",
                   help="learner swept (ql: a reference for the Q-learning baseline)")
    p.add_argument("--seeds", type=int, default=None,
                   help="seeds per configuration (overrides each stage's `seeds`)")
    p.add_argument("--no-progress", dest="progress", action="store_false",
                   help="hide the progress bar")
    runner.add_options(p)
    return p


def main(task_for: Callable[[argparse.Namespace], SweepTask], parser: argparse.ArgumentParser,
         argv: Sequence[str], job_for: Optional[Callable[[argparse.Namespace], str]] = None
         ) -> int:
    """A sweep command: ``task_for(ns)`` gives the task for the parsed
    options; ``job_for(ns)`` may pick another job than the task's."""
    ns = parser.parse_args(list(argv))
    prog = parser.prog.replace("needsbot ", "")
    try:
        runner.validate_options(ns)
    except ValueError as e:
        parser.error(str(e))
    try:
        with open(ns.spec, "rb") as f:
            spec = ex.tomllib.load(f)
    except (OSError, ex.tomllib.TOMLDecodeError) as e:
        print(f"{prog}: cannot read spec {ns.spec!r}: {e}", file=sys.stderr)
        return 2
    out = Path(ns.out)
    command = parser.prog + " " + shlex.join(argv)
    try:
        task = task_for(ns)
        backend = runner.backend_from_args(ns)
    except (ex.ConfigError, ValueError, runner.BackendUnavailable) as e:
        print(f"{prog}: {e}", file=sys.stderr)
        return 2
    store = runner.RunStore(ns.runs or out / "runs")
    sweep = Sweep(task, ns.episodes, ns.seed_base, store, backend,
                  job_for(ns) if job_for else None, ns.progress, ns.retries)
    try:
        for stage in spec.get("stage", []):
            name = stage.get("name", "stage")
            configs = stage_configs(stage, sweep)
            seeds = ns.seeds or int(stage.get("seeds", 20))
            report = sweep.run(name, configs, seeds, stage.get("seed_base"))
            print(runner.summary_line(name, report, store), flush=True)
            if not report.complete():
                print(f"{prog}: stage {name!r} did not finish; nothing written (the "
                      f"finished runs are kept: the same command continues)", file=sys.stderr)
                return 130 if report.interrupted else 1
            b = max((r for r in sweep.rows if r["stage"] == name), key=_score)
            print(f"{name}: {len(configs)} configurations x {seeds} seeds; best "
                  f"{b['label']}: last-{task.window} {b['last_rate']:.3f}, min "
                  f"{b['last_min']:.3f}, at goal {b['seeds_at_goal']}/{b['seeds']}", flush=True)
    except runner.RunConflict as e:
        print(f"{prog}: {e}", file=sys.stderr)
        return 2
    except (ex.ConfigError, ValueError, KeyError) as e:
        print(f"{prog}: spec {ns.spec}: {e}", file=sys.stderr)
        return 2
    finally:
        backend.close()
    best = sweep.best()
    ex.write_json(out / "sweeps.json", {"algo": ns.algo, "episodes": ns.episodes, "goal": GOAL,
                                        "window": task.window, "rows": sweep.rows,
                                        "best": best})
    ex.write_text(out / "sweeps.md", sweeps_md(sweep.rows, task, ns.episodes, command,
                                               ns.algo))
    if best is not None:
        ex.write_text(out / "best.toml", task.best_toml(sweep.settings(best["set"], 0)))
    return 0
