"""``needsbot compare quadruped``: needs learning vs Q-learning on the
PyBullet quadruped over many seeds (paper section 4.1, Figure 8), with a
hand-made open-loop trot as the reference.

    needsbot compare quadruped --seeds 20 --jobs 2 --out docs/results/quadruped
    needsbot compare quadruped --seeds 20 --backend ray --address auto --out OUT

Seed i of both learners uses run seed ``seed_base + i``.  Every run trains
``--episodes`` (200) episodes into ``RUNS/ALGO-seedS/`` (``--runs``, default
``OUT/runs``: episodes.csv, summary.json, policy.nlp, policy.ini), then its
policy is evaluated greedily for ``--eval-episodes`` episodes (speed,
drift, falls) into its ``eval/``.  The runs go to a process pool or to Ray
(needsbot.trainer.runner: the same results either way); a finished run's
folder is kept and skipped by the same command, so an interrupted
comparison continues where it stopped.

Writes ``OUT/summary.json`` (per learner: successes, first success, mean
actions of successes, falls, final distance, each per seed and as a mean
with a 95% t-interval across seeds; the greedy evaluation; the trot
reference), ``OUT/fig8a_actions.png`` (actions of successful episodes),
``OUT/fig8b_distance.png`` (final distance per episode),
``OUT/fig8c_falls.png`` (falls per episode), each a mean over seeds with a
95% band, ``OUT/report.md``, and ``OUT/gait.gif`` + ``OUT/trajectory.png``
of the best learnt gait (the needs-learning seed fastest without a fall).
"""
from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from needsbot.trainer import experiment as ex
from needsbot.trainer import quadruped as tq
from needsbot.trainer import runner

ALGOS = ("nl", "ql")
NAMES = {"nl": "needs learning", "ql": "Q-learning", "trot": "open-loop trot (hand-made)"}
COLORS = {"nl": "tab:blue", "ql": "tab:orange"}
SMOOTH = 10  # episodes per moving-average window in the figures


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="needsbot compare quadruped",
        description="Needs learning vs Q-learning on the PyBullet quadruped over many seeds: "
                    "Figure 8 plots with 95% bands, summary.json, report.md, the best gait's "
                    "GIF, and an open-loop trot as the reference.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--seeds", type=int, default=20, help="seeds per learner")
    p.add_argument("--seed-base", type=int, default=0, help="first run seed")
    p.add_argument("--algos", type=ex.csv_list(str, name="learners"), default=list(ALGOS),
                   help="learners to run, comma-separated (nl, ql)")
    p.add_argument("--eval-episodes", type=int, default=5,
                   help="greedy evaluation episodes per trained policy")
    p.add_argument("--eval-robots", type=ex.csv_list(str, name="robots"), default=[],
                   help="also evaluate each policy greedily on these robots of "
                        "sim/quadruped/robots.ini (comma-separated, e.g. bumpy), "
                        "--eval-episodes each, with the learners' paired difference in "
                        "falls per seed")
    p.add_argument("--out", type=str, required=True, help="output directory")
    p.add_argument("--runs", type=str, default=None,
                   help="folder of the run folders (default: OUT/runs)")
    p.add_argument("--title", type=str, default="Quadruped: needs learning vs Q-learning",
                   help="title of the figures and the report")
    p.add_argument("--no-gif", dest="gif", action="store_false", help="skip the best gait's GIF")
    p.add_argument("--no-progress", dest="progress", action="store_false",
                   help="hide the progress bar")
    runner.add_options(p)
    tq.add_parameter_options(p)
    p.set_defaults(algo="nl", seed=0)
    return p


def _settings(ns, algo: str, seed: int) -> Dict[str, Any]:
    s = tq.settings_from_args(ns)
    s["algo"], s["seed"] = algo, seed
    return s


JOB = "needsbot.trainer.compare_quadruped:run_job"


def run_job(job: Dict[str, Any], out: Path) -> None:
    """One training run and its greedy evaluations (in a runner worker):
    ``job`` = {"settings": the run's settings, "eval_episodes": N,
    "eval_robots": names}: on robot.ini's robot into ``eval/``, on each
    named robot into ``eval-NAME/``."""
    from needsbot.trainer.evaluate import evaluate

    if not tq.train(job["settings"], out, progress=False, plot=False)["complete"]:
        # stopped early (a SIGINT reached the worker): never a finished run folder
        raise RuntimeError("training stopped before its last episode (SIGINT in the worker)")
    if job["eval_episodes"] > 0:
        ev = evaluate(out / "policy.nlp", episodes=job["eval_episodes"], out=out / "eval",
                      gif=False, plot=False, progress=False)
        # the worker's temporary path means nothing once the folder is moved
        ex.write_json(out / "eval" / "evaluation.json", dict(ev, policy="../policy.nlp"))
        for name in job.get("eval_robots", []):
            ev = evaluate(out / "policy.nlp", episodes=job["eval_episodes"],
                          out=out / f"eval-{name}", gif=False, plot=False, progress=False,
                          robots=name)
            ex.write_json(out / f"eval-{name}" / "evaluation.json",
                          dict(ev, policy="../policy.nlp"))


def planned_runs(ns) -> List[runner.Run]:
    return [runner.Run(f"{a}-seed{ns.seed_base + i}", JOB,
                       dict({"settings": _settings(ns, a, ns.seed_base + i),
                             "eval_episodes": ns.eval_episodes},
                            # only when asked: the run folders of comparisons
                            # made without it stay finished
                            **({"eval_robots": list(ns.eval_robots)}
                               if ns.eval_robots else {})))
            for i in range(ns.seeds) for a in ns.algos]


def load_run(store: runner.RunStore, run: runner.Run) -> Dict[str, Any]:
    """A finished run's summary, evaluation and episode rows from its folder."""
    d = store.path(run)
    ev = d / "eval" / "evaluation.json"
    s = run.settings["settings"]
    robots = {name: ex.read_json(d / f"eval-{name}" / "evaluation.json")
              for name in run.settings.get("eval_robots", [])}
    return {"algo": s["algo"], "seed": s["seed"], "summary": ex.read_json(d / "summary.json"),
            "eval": ex.read_json(ev) if ev.exists() else None, "eval_robots": robots,
            "rows": tq._read_rows(d / "episodes.csv"), "dir": str(d)}


# ---- the reference -----------------------------------------------------------------

def reference_trot(episodes: int, max_ticks: int, seed_base: int = 0,
                   sim: Optional[Dict[str, bool]] = None) -> Dict[str, Any]:
    """The hand-made open-loop trot run like an evaluation (50 Hz ticks) on
    robot.ini's robot, with the learners' simulator options ``sim``."""
    from needsbot.sim.quadruped.env import QuadrupedEnv
    from needsbot.sim.quadruped.gaits import REFERENCE_TROT, Trot
    from needsbot.trainer import rollout
    from needsbot.trainer.evaluate import _stat

    # Up to the learners' time budget (max_ticks control ticks).
    env = QuadrupedEnv(action_ticks=1, max_actions=max_ticks, **(sim or {}))
    trot = Trot(env.robot, **REFERENCE_TROT)
    ev = rollout.evaluate(env, lambda obs, n: trot.targets(n * env.control_dt), episodes,
                          seed_base)
    env.close()
    per = ev.pop("per_episode")
    return {"gait": "trot 3.0 Hz, stride 0.06 m, lift 0.025 m", **ev,
            "time_to_goal_s": _stat(p["time_s"] for p in per if p["success"])}


# ---- summaries --------------------------------------------------------------------------

def _matrix(runs, key, episodes, only_success=False):
    m = np.full((len(runs), episodes), np.nan)
    for i, r in enumerate(runs):
        for j, row in enumerate(r["rows"][:episodes]):
            if only_success and not row["success"]:
                continue
            m[i, j] = row[key]
    return m


def learner_summary(runs: List[Dict[str, Any]], episodes: int, ticks_s: float) -> Dict[str, Any]:
    succ = _matrix(runs, "success", episodes)
    fell = _matrix(runs, "fell", episodes)
    dist = _matrix(runs, "final_distance_m", episodes)
    acts = _matrix(runs, "actions", episodes, only_success=True)
    first = [ex.first_success(np.nan_to_num(s)) for s in succ]
    per_seed_actions = [float(np.nanmean(a)) if np.any(~np.isnan(a)) else None for a in acts]
    tail = max(1, episodes // 10)
    out = {
        "seeds": [r["seed"] for r in runs],
        "successes_per_seed": np.nansum(succ, axis=1).tolist(),
        "successes": ex.mean_ci(np.nansum(succ, axis=1)),
        "first_success_per_seed": first,
        "first_success": ex.mean_ci([f for f in first if f is not None]),
        "seeds_never_successful": sum(f is None for f in first),
        "mean_actions_success_per_seed": per_seed_actions,
        "mean_actions_success": ex.mean_ci([a for a in per_seed_actions if a is not None]),
        "falls_per_seed": np.nansum(fell, axis=1).tolist(),
        "falls": ex.mean_ci(np.nansum(fell, axis=1)),
        "seeds_with_no_fall": int(np.sum(np.nansum(fell, axis=1) == 0)),
        "mean_final_distance_m": ex.mean_ci(np.nanmean(dist, axis=1)),
        "last_episodes_success_rate": ex.mean_ci(np.nanmean(succ[:, -tail:], axis=1)),
        "last_episodes": tail,
        "growth_share": ex.mean_ci([np.mean([row["growth_share"] for row in r["rows"]])
                                    for r in runs]),
    }
    evs = [r["eval"] for r in runs if r.get("eval")]
    if evs:
        out["eval"] = {
            "episodes_per_seed": evs[0]["episodes"],
            "falls_per_seed": [e["falls"] for e in evs],
            "seeds_with_eval_fall": sum(e["falls"] > 0 for e in evs),
            "success_rate": ex.mean_ci([e["successes"] / e["episodes"] for e in evs]),
            "speed_m_s": ex.mean_ci([e["speed_m_s"]["mean"] for e in evs]),
            "speed_per_seed": [e["speed_m_s"]["mean"] for e in evs],
            "drift_mm_per_175mm": ex.mean_ci([e["drift_mm_per_175mm"]["mean"] for e in evs
                                              if e["drift_mm_per_175mm"].get("mean") is not None]),
            "final_lateral_pct": ex.mean_ci([e["final_lateral_pct"]["mean"] for e in evs
                                             if e["final_lateral_pct"].get("mean") is not None]),
        }
    return out


def robots_summary(by_algo: Dict[str, List[Dict[str, Any]]],
                   names: Sequence[str]) -> Dict[str, Any]:
    """Per named robot: each learner's greedy falls, successes and speed
    over its seeds, and (both learners run) the paired difference of falls
    per seed, needs learning minus Q-learning, over the seeds both have."""
    out: Dict[str, Any] = {}
    for name in names:
        per: Dict[str, Any] = {}
        falls_by_seed: Dict[str, Dict[int, int]] = {}
        for algo, runs in by_algo.items():
            evs = [(r["seed"], r["eval_robots"].get(name)) for r in runs]
            evs = [(sd, e) for sd, e in evs if e]
            if not evs:
                continue
            falls_by_seed[algo] = {sd: int(e["falls"]) for sd, e in evs}
            per[algo] = {
                "seeds": len(evs), "episodes": sum(int(e["episodes"]) for _, e in evs),
                "falls": sum(int(e["falls"]) for _, e in evs),
                "successes": sum(int(e["successes"]) for _, e in evs),
                "falls_per_seed": [int(e["falls"]) for _, e in evs],
                "speed_m_s": ex.mean_ci([e["speed_m_s"]["mean"] for _, e in evs]),
                "final_lateral_pct": ex.mean_ci([e["final_lateral_pct"]["mean"] for _, e in evs
                                                 if e["final_lateral_pct"].get("mean")
                                                 is not None]),
            }
        entry: Dict[str, Any] = {"learners": per}
        if "nl" in falls_by_seed and "ql" in falls_by_seed:
            both = sorted(set(falls_by_seed["nl"]) & set(falls_by_seed["ql"]))
            d = [falls_by_seed["nl"][sd] - falls_by_seed["ql"][sd] for sd in both]
            entry["falls_nl_minus_ql"] = dict(ex.mean_ci(d), seeds=len(both)) if d else None
        out[name] = entry
    return out


def _band(mat: np.ndarray, width: int):
    """Moving average over `width` episodes per seed, then the mean over
    seeds and a 95% t band (NaN cells ignored)."""
    seeds, n = mat.shape
    sm = np.full_like(mat, np.nan)
    for j in range(n):
        lo = max(0, j - width + 1)
        with np.errstate(all="ignore"):
            sm[:, j] = np.nanmean(mat[:, lo:j + 1], axis=1)
    mean = np.full(n, np.nan)
    lo_b = np.full(n, np.nan)
    hi_b = np.full(n, np.nan)
    for j in range(n):
        st = ex.mean_ci(v for v in sm[:, j] if not np.isnan(v))
        if st["mean"] is not None:
            mean[j] = st["mean"]
            lo_b[j] = st["ci_low"] if st["ci_low"] is not None else st["mean"]
            hi_b[j] = st["ci_high"] if st["ci_high"] is not None else st["mean"]
    return mean, lo_b, hi_b


def make_plots(out: Path, by_algo: Dict[str, List[Dict[str, Any]]], episodes: int, title: str,
               trot: Optional[Dict[str, Any]], action_s: float) -> List[str]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    specs = (("fig8a_actions.png", "actions", True, "actions of successful episodes"),
             ("fig8b_distance.png", "final_distance_m", False, "final distance (m)"),
             ("fig8c_falls.png", "fell", False, "falls per episode (fraction of seeds)"))
    for name, key, only_success, ylabel in specs:
        fig, ax = plt.subplots(figsize=(7, 3.6))
        for algo, runs in by_algo.items():
            m = _matrix(runs, key, episodes, only_success)
            mean, lo, hi = _band(m, SMOOTH)
            ep = np.arange(episodes)
            ax.plot(ep, mean, color=COLORS.get(algo), lw=1.2,
                    label=f"{NAMES[algo]} ({len(runs)} seeds)")
            ax.fill_between(ep, lo, hi, color=COLORS.get(algo), alpha=0.25, lw=0)
        if key == "final_distance_m":
            ax.axhline(tq.GOAL_M, color="grey", ls="--", lw=0.8, label="goal")
        if key == "actions" and trot and trot["time_to_goal_s"].get("mean"):
            # the trot's time to the goal in the learners' actions
            ax.axhline(trot["time_to_goal_s"]["mean"] / action_s, color="green", ls=":", lw=1,
                       label=f"open-loop trot (time to goal / {action_s:g} s)")
        ax.set_xlabel("episode")
        ax.set_ylabel(ylabel)
        ax.set_title(f"{title}\n(moving average over {SMOOTH} episodes, 95% band over seeds)",
                     fontsize=9)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(out / name, dpi=100)
        plt.close(fig)
        files.append(name)
    return files


def _f(st, digits=3, scale=1.0):
    return ex.fmt_ci(st, digits, scale) if st else "n/a"


def report_md(summary: Dict[str, Any], files: List[str], command: str, title: str) -> str:
    L = summary["learners"]
    lines = [f"# {title}", "",
             f"Command: `{command}`", "",
             f"Seeds: {summary['seeds_done']} of {summary['seeds_requested']} requested per "
             f"learner; {summary['episodes']} training episodes each, at most "
             f"{summary['max_actions']} actions; primitive set `{summary['primitive_set']}`. "
             f"Intervals are 95% Student-t intervals across seeds.", ""]
    if summary["seeds_done"] < summary["seeds_requested"]:
        lines += [f"**Incomplete:** only {summary['seeds_done']} seeds finished; run the same "
                  f"command again to finish the rest (finished runs are kept).", ""]
    rows = []
    for algo, st in L.items():
        rows.append([NAMES[algo], _f(st["successes"], 1), _f(st["first_success"], 1),
                     f"{st['seeds_never_successful']}", _f(st["mean_actions_success"], 1),
                     _f(st["falls"], 1), f"{st['seeds_with_no_fall']}",
                     _f(st["mean_final_distance_m"], 3),
                     _f(st["last_episodes_success_rate"], 2)])
    lines += ["## Training (Figure 8)", "",
              ex.md_table(["learner", "successes / run", "first success (episode)",
                           "seeds never successful", "actions of successes",
                           "falls / run", "seeds with no fall", "mean final distance (m)",
                           f"success rate, last {list(L.values())[0]['last_episodes']} episodes"],
                          rows), ""]
    rows = []
    for algo, st in L.items():
        ev = st.get("eval")
        if not ev:
            continue
        rows.append([NAMES[algo], _f(ev["speed_m_s"]), _f(ev["drift_mm_per_175mm"], 1),
                     _f(ev["final_lateral_pct"], 1),
                     f"{sum(ev['falls_per_seed'])} ({ev['seeds_with_eval_fall']} seeds)",
                     _f(ev["success_rate"], 2)])
    t = summary.get("trot")
    if t:
        rows.append([NAMES["trot"] + " (reference)", _f(t["speed_m_s"]),
                     _f(t["drift_mm_per_175mm"], 1), _f(t["final_lateral_pct"], 1),
                     f"{t['falls']}", f"{t['successes']}/{t['episodes']}"])
    rows.append(["paper (needs learning, real robot)", "0.058", "25", "-", "0 (never fell)",
                 "-"])
    ev_n = next((st["eval"]["episodes_per_seed"] for st in L.values() if st.get("eval")), 0)
    lines += ["## Greedy evaluation of the trained policies", "",
              f"Each seed's final policy, exploration 0, {ev_n} episodes per seed; the speed "
              f"is forward distance / episode time.", "",
              ex.md_table(["", "speed (m/s)", "drift per 175 mm (mm)",
                           "final lateral offset (% of distance)", "falls", "success rate"],
                          rows), ""]
    for name, entry in (summary.get("eval_robots") or {}).items():
        rows = []
        for algo, st in entry["learners"].items():
            rows.append([NAMES[algo], f"{st['falls']} in {st['episodes']}",
                         f"{st['successes'] / max(1, st['episodes']):.0%}",
                         _f(st["speed_m_s"]), _f(st["final_lateral_pct"], 1)])
        lines += [f"## Greedy evaluation on the robot `{name}` (sim/quadruped/robots.ini)", "",
                  ex.md_table(["", "falls", "success rate", "speed (m/s)",
                               "final lateral offset (% of distance)"], rows), ""]
        d = entry.get("falls_nl_minus_ql")
        if d:
            lines += [f"Falls per seed, needs learning minus Q-learning, paired by seed over "
                      f"{d['seeds']} seeds: {_f(d, 2)}.", ""]
    if summary.get("best"):
        b = summary["best"]
        shown = " (`gait.gif`, `trajectory.png`)" if "gait.gif" in files else ""
        lines += [f"Best learnt gait: needs learning seed {b['seed']}, "
                  f"{b['speed_m_s']:.3f} m/s over {b['episodes']} greedy episodes, "
                  f"{b['falls']} falls{shown}.", ""]
    lines += ["## Files", ""] + [f"- `{f}`" for f in files] + [""]
    return "\n".join(lines)


def main(argv: Optional[Sequence[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    ns = parser.parse_args(argv)
    bad = [a for a in ns.algos if a not in ALGOS]
    if bad:
        parser.error(f"--algos: unknown learner(s) {', '.join(bad)}; use nl, ql")
    if ns.seeds < 1:
        parser.error("--seeds must be >= 1")
    try:
        runner.validate_options(ns)
        tq.validate_settings(_settings(ns, ns.algos[0], ns.seed_base))
        # before any training: a bad name would only show in the workers'
        # evaluations, after every run had trained
        from needsbot.sim.quadruped.robots import resolve_one
        for name in ns.eval_robots:
            resolve_one(name)
    except ValueError as e:
        parser.error(str(e).replace("--robots", "--eval-robots"))
    out = Path(ns.out)
    out.mkdir(parents=True, exist_ok=True)
    planned = planned_runs(ns)
    t0 = time.time()
    done = runner.run_for_command(ns, planned, out, "compare quadruped", sys.stderr)
    if done is None:
        return 2
    report, store = done
    interrupted = report.interrupted
    results = [load_run(store, r) for r in planned if store.finished(r)]
    by_algo = {a: [r for r in results if r["algo"] == a] for a in ns.algos}
    by_algo = {a: v for a, v in by_algo.items() if v}
    if not by_algo:
        print("compare quadruped: no run finished", file=sys.stderr)
        return 130
    from needsbot.core.robot import load_robot
    from needsbot.core.task import PrimitiveSet
    ticks = PrimitiveSet(load_robot(), ns.primitives,
                         tq.prim_overrides(_settings(ns, "nl", 0))).ticks
    action_s = ticks / load_robot().control_hz
    trot = reference_trot(ns.eval_episodes or 1, ns.max_actions * ticks, ns.seed_base,
                          tq.sim_options(_settings(ns, "nl", 0)))
    summary: Dict[str, Any] = {
        "task": "quadruped", "primitive_set": ns.primitives, "episodes": ns.episodes,
        "max_actions": ns.max_actions, "seeds_requested": ns.seeds,
        "seeds_done": min(len(v) for v in by_algo.values()),
        "action_s": action_s,
        "learners": {a: learner_summary(v, ns.episodes, action_s) for a, v in by_algo.items()},
        "trot": trot,
        "paper": {"speed_m_s": 0.058, "drift_mm_per_175mm": 25, "nl_falls": 0},
        "eval_robots": robots_summary(by_algo, ns.eval_robots),
        "wall_time_s": time.time() - t0,
    }
    files = ["summary.json", "report.md"]
    files += make_plots(out, by_algo, ns.episodes, ns.title, trot, action_s)
    nl_runs = [r for r in by_algo.get("nl", []) if r.get("eval")]
    if nl_runs:
        cands = [r for r in nl_runs if r["eval"]["falls"] == 0] or nl_runs
        best = max(cands, key=lambda r: r["eval"]["speed_m_s"]["mean"] or 0.0)
        summary["best"] = {"seed": best["seed"], "dir": best["dir"],
                           "speed_m_s": best["eval"]["speed_m_s"]["mean"],
                           "falls": best["eval"]["falls"], "episodes": best["eval"]["episodes"]}
        if ns.gif:
            from needsbot.trainer.evaluate import evaluate
            evaluate(Path(best["dir"]) / "policy.nlp", episodes=1, out=out, gif=True, plot=True,
                     progress=False)
            (out / "evaluation.json").rename(out / "best_gait_evaluation.json")
            files += ["gait.gif", "trajectory.png", "best_gait_evaluation.json"]
    files.append("runs/ALGO-seedS/ (episodes.csv, summary.json, policy.nlp, policy.ini, eval/)")
    ex.write_json(out / "summary.json", summary)
    command = "needsbot compare quadruped " + " ".join(shlex.quote(a) for a in argv)
    ex.write_text(out / "report.md", report_md(summary, files, command, ns.title))
    print(report_md(summary, files, command, ns.title))
    return 130 if interrupted else (0 if report.complete() else 1)


if __name__ == "__main__":
    sys.exit(main())
