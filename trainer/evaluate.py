"""``needsbot evaluate POLICY``: run a quadruped policy greedily and
measure its gait.

    needsbot evaluate runs/quad/nl-0/policy.nlp --episodes 20

Loads POLICY (the core's policy file) and the ``policy.ini`` beside it (the
primitive set and sensing it was trained with), runs ``--episodes``
episodes with exploration 0 (needs learning: exploration cap 0; Q-learning:
its epsilon schedule has reached 0 at the end of training, and is run
greedy) with the same env seed handling as training, and reports per
episode and overall:

* forward speed (m/s): forward distance / time of the episode;
* lateral drift per 175 mm forward (mm): the largest sideways offset from
  the start line while the body covers its first 175 mm (the paper's
  Figure 10 measure; paper: 25 mm), and the final sideways offset as a
  percentage of the forward distance;
* roll and pitch amplitude (deg): half the peak-to-peak range after the
  first second; the torso's height swing (mm, the paper's "pitching");
* falls;
* gait cycle frequency (Hz): the strongest non-zero frequency of the
  commanded front-left hip target.

Writes OUT (default: POLICY's directory / eval): ``evaluation.json``,
``trajectory.png`` (Figure-10 style x/y/z over time of the first episode)
and ``gait.gif`` (the first episode, 480x360 by default, the camera
following the body; rendered offscreen with PyBullet's tiny renderer).

**Robustness** (``--robots SPEC``, e.g. ``--robots robustness``, the named
set of sim/quadruped/robots.ini): the policy runs ``--episodes`` episodes
on every robot SPEC names (reloaded for each, so no robot learns from
another) and so does the open-loop trot (sim/quadruped/gaits.py Trot, the
reference of compare quadruped) with the same episode seeds, hence the same
drawn robots; printed as a table (success with its Wilson 95 % interval,
falls, speed and final sideways offset with t intervals) and written to
OUT/robustness.json and robustness.md; ``--gif-each`` adds one
gait-ROBOT.gif per robot.  Note: a needs-learning agent keeps updating its M
tables while it runs (the algorithm learns online); the policy file is not
changed.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from needsbot.trainer import experiment as ex
from needsbot.core.nl import NeedsAgent, PolicyError, load_policy

DRIFT_WINDOW_M = 0.175


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="needsbot evaluate",
        description="Run a quadruped policy greedily; report speed, drift, roll/pitch, "
                    "falls and gait frequency; write a trajectory plot and a GIF.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("policy", help="policy file (policy.nlp) written by trainer quadruped")
    p.add_argument("--episodes", type=int, default=20, help="evaluation episodes")
    p.add_argument("--seed", type=int, default=None,
                   help="env seed base (default: the training seed from policy.ini)")
    p.add_argument("--settings", type=str, default=None,
                   help="policy.ini with the primitive set and sensing (default: beside POLICY)")
    p.add_argument("--out", type=str, default=None, help="output directory (default: "
                                                         "POLICY's directory/eval)")
    p.add_argument("--imu-noise", type=float, default=0.0,
                   help="IMU noise std for a robustness check (rad, rad/s)")
    p.add_argument("--robots", type=str, default=None,
                   help="robustness table over these robots of sim/quadruped/robots.ini: a "
                        "set (robustness), robots (nominal,weak), or FILE:NAME; default: "
                        "one evaluation on robot.ini's robot")
    p.add_argument("--no-trot", dest="trot", action="store_false",
                   help="with --robots: skip the open-loop trot's column")
    p.add_argument("--gif-each", action="store_true",
                   help="with --robots: one gait-ROBOT.gif per robot")
    p.add_argument("--gif-size", type=str, default="480x360",
                   help="GIF frame size WIDTHxHEIGHT (pixels)")
    p.add_argument("--max-actions", type=int, default=1000, help="actions per episode at most")
    p.add_argument("--no-gif", dest="gif", action="store_false", help="skip gait.gif")
    p.add_argument("--no-plot", dest="plot", action="store_false", help="skip trajectory.png")
    p.add_argument("--gif-frames", type=int, default=60, help="most frames in the GIF")
    p.add_argument("--no-progress", dest="progress", action="store_false",
                   help="hide the progress bar")
    return p


def load_agent(path: Path):
    agent = load_policy(path)
    if isinstance(agent, NeedsAgent):
        agent.set_exploration_cap(0.0)
        return agent, "nl"
    return agent, "ql"


def gait_frequency(t: np.ndarray, signal: np.ndarray) -> Optional[float]:
    """Strongest non-zero frequency (Hz) of a uniformly sampled signal."""
    if len(signal) < 8:
        return None
    dt = float(np.median(np.diff(t)))
    s = signal - signal.mean()
    if not np.any(np.abs(s) > 1e-9):
        return 0.0
    spec = np.abs(np.fft.rfft(s))
    freqs = np.fft.rfftfreq(len(s), dt)
    spec[0] = 0.0
    return float(freqs[int(np.argmax(spec))])


def episode_metrics(rec: np.ndarray, row: Dict[str, Any]) -> Dict[str, Any]:
    t, x, y, z, roll, pitch = (rec[:, i] for i in range(6))
    hip = rec[:, 6 + 1]  # fl_hip target
    settle = t >= 1.0
    if settle.sum() < 4:
        settle = np.ones_like(t, bool)
    reached = bool((x >= DRIFT_WINDOW_M).any())
    if reached:
        end = int(np.argmax(x >= DRIFT_WINDOW_M))
        drift = float(np.max(np.abs(y[:end + 1])))
    else:
        drift = None
    dist = float(x[-1])
    return {
        "success": row["success"], "fell": row["fell"], "actions": row["actions"],
        "time_s": float(t[-1]), "distance_m": dist,
        "speed_m_s": dist / float(t[-1]) if t[-1] > 0 else 0.0,
        "drift_mm_per_175mm": None if drift is None else 1000.0 * drift,
        "final_lateral_pct": 100.0 * abs(float(y[-1])) / dist if dist > 0.05 else None,
        "roll_amp_deg": math.degrees(0.5 * float(np.ptp(roll[settle]))),
        "pitch_amp_deg": math.degrees(0.5 * float(np.ptp(pitch[settle]))),
        "height_swing_mm": 1000.0 * float(np.ptp(z[settle])),
        "gait_hz": gait_frequency(t, hip),
    }


def _stat(values):
    v = [x for x in values if x is not None]
    return ex.mean_ci(v) if v else {"mean": None, "n": 0}


METRICS = ("speed_m_s", "drift_mm_per_175mm", "final_lateral_pct", "roll_amp_deg",
           "pitch_amp_deg", "height_swing_mm", "gait_hz")


def metrics_summary(per: List[Dict[str, Any]]) -> Dict[str, Any]:
    """Falls, successes and the mean [95% CI] of every gait metric over the
    episodes ``per`` (each from :func:`episode_metrics`)."""
    out: Dict[str, Any] = {"falls": int(sum(p["fell"] for p in per)),
                           "successes": int(sum(p["success"] for p in per))}
    for key in METRICS:
        out[key] = _stat(p[key] for p in per)
    return out


#: GIF frame size (pixels): large enough to judge a gait by eye
GIF_SIZE = (480, 360)


def _policy_task(policy: Path, settings: Optional[Path], seed: Optional[int],
                 max_actions: int, imu_noise: float, robots, render: bool):
    """The policy's agent and a Task with its sensing and primitive set
    (policy.ini) on ``robots`` (a RobotSpec, a spec string or None); the
    seed base of its evaluation episodes."""
    from needsbot.core.robot import load_robot
    from needsbot.core.task import read_task_ini
    from needsbot.trainer.quadruped import Task, default_settings, sim_options_ini

    from needsbot.core.nl import policy_info
    from needsbot.core.task import check_policy

    policy = Path(policy)
    settings = Path(settings) if settings else policy.parent / "policy.ini"
    # Every check before anything runs or is written (a bad file leaves no folder).
    info = policy_info(policy)
    sensing, prims, extra = read_task_ini(settings, load_robot())
    tr = extra.get("trainer", {})
    check_policy(info, prims, policy, settings, tr)
    agent, algo = load_agent(policy)
    seed = int(tr.get("seed", 0)) if seed is None else seed
    s = default_settings(algo=algo, primitives=prims.name, max_actions=max_actions,
                         servo_calibration=tr.get("servo_calibration", "default"),
                         imu_noise=imu_noise, seed=seed, **sim_options_ini(tr))
    for k, v in prims.settings().items():
        if k in ("step_rad", "stride_m", "lift_m", "push_m"):
            s[k] = v
    s["ticks"] = prims.ticks
    for k, v in sensing.settings().items():
        if k in s:
            s[k] = v
    s["robots"] = robots
    task = Task(s, agent, render_mode="rgb_array" if render else None)
    # evaluation episodes continue the training seed sequence past its end
    base = seed * 100003 + int(tr.get("episodes", 0))
    return agent, algo, prims, task, base


def _run_policy(task, agent, algo, prims, episodes: int, base: int, frames, bar,
                max_frames: Optional[int] = None):
    """``episodes`` episodes (seeds base + e); per-episode metrics and the
    first episode's record (its frames into ``frames`` unless None)."""
    from needsbot.trainer.quadruped import run_episode

    per: List[Dict[str, Any]] = []
    first_rec = None
    for e in range(episodes):
        rec: list = []
        want_frames = frames is not None and e == 0
        row = run_episode(task, agent, algo, env_seed=base + e, record=rec,
                          frames=frames if want_frames else None,
                          frame_every=max(1, 10 // prims.ticks) if want_frames else 0,
                          max_frames=max_frames)
        r = np.array(rec)
        per.append(episode_metrics(r, row))
        if first_rec is None:
            first_rec = r
        bar.update(1)
    return per, first_rec


def _gif_fps(prims, control_dt: float) -> int:
    return max(1, int(round(1.0 / (prims.ticks * control_dt * max(1, 10 // prims.ticks)))))


def evaluate(policy: Path, episodes: int = 20, seed: Optional[int] = None,
             settings: Optional[Path] = None, out: Optional[Path] = None,
             imu_noise: float = 0.0, max_actions: int = 1000, gif: bool = True,
             plot: bool = True, gif_frames: int = 60, progress: bool = True,
             robots=None, gif_size=GIF_SIZE) -> Dict[str, Any]:
    """One evaluation of ``policy`` (on robot.ini's robot, or on the one
    robot ``robots`` names); writes evaluation.json, trajectory.png and
    gait.gif into ``out``; returns the summary."""
    policy = Path(policy)
    out = Path(out) if out else policy.parent / "eval"
    agent, algo, prims, task, base = _policy_task(policy, settings, seed, max_actions,
                                                  imu_noise, robots, gif)
    task.env.render_size = tuple(gif_size)
    frames: List[np.ndarray] = []
    bar = ex.progress(episodes, "evaluate", enabled=progress)
    per, first_rec = _run_policy(task, agent, algo, prims, episodes, base,
                                 frames if gif else None, bar, gif_frames)
    bar.close()
    task.close()
    out.mkdir(parents=True, exist_ok=True)
    summary = {
        "policy": str(policy), "algo": algo, "primitive_set": prims.name,
        "episodes": episodes, "seed_base": base, "imu_noise": imu_noise,
        **metrics_summary(per),
        "per_episode": per,
        "paper": {"speed_m_s": 0.058, "drift_mm_per_175mm": 25, "falls": 0},
    }
    ex.write_json(out / "evaluation.json", summary)
    if plot and first_rec is not None:
        plot_trajectory(first_rec, out / "trajectory.png",
                        f"{algo} / {prims.name} primitives: episode 0")
    if gif and frames:
        write_gif(frames[:gif_frames], out / "gait.gif",
                  fps=_gif_fps(prims, task.env.control_dt))
    return summary


# ---- robustness: a policy and the trot over named robots ----------------------------

def wilson(k: int, n: int, z: float = 1.959964) -> Dict[str, Any]:
    """Success rate k/n with its Wilson score interval (z = 1.96: 95 %),
    which stays inside [0, 1] and is not empty at 0/n or n/n."""
    if n == 0:
        return {"rate": None, "ci_low": None, "ci_high": None, "n": 0}
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return {"rate": p, "ci_low": max(0.0, c - h), "ci_high": min(1.0, c + h), "n": n}


def _cell(per: List[Dict[str, Any]]) -> Dict[str, Any]:
    """One table cell: success (Wilson), falls, speed and final sideways
    offset (t intervals) of a controller's episodes on one robot."""
    n = len(per)
    k = int(sum(p["success"] for p in per))
    return {"episodes": n, "success": wilson(k, n), "falls": int(sum(p["fell"] for p in per)),
            "speed_m_s": _stat(p["speed_m_s"] for p in per),
            # an offset is >= 0: its t interval clipped there
            "final_lateral_pct": ex.mean_ci([p["final_lateral_pct"] for p in per
                                             if p["final_lateral_pct"] is not None],
                                            bounds=(0.0, math.inf))}


def _trot_run(robot, episodes: int, base: int, max_ticks: int, frames, size, bar,
              max_frames: int, imu_noise: float = 0.0, sim: Optional[Dict[str, bool]] = None):
    """The open-loop trot on ``robot`` (50 Hz ticks, ``max_ticks`` at most),
    episode seeds base + e as the policy's, on the simulator the policy ran
    on (``sim``: its simulator options, SIM_OPTIONS)."""
    from needsbot.sim.quadruped.env import QuadrupedEnv
    from needsbot.sim.quadruped.gaits import REFERENCE_TROT, Trot
    from needsbot.trainer import rollout

    env = QuadrupedEnv(action_ticks=1, max_actions=max_ticks, robots=robot,
                       imu_noise=imu_noise,
                       render_mode="rgb_array" if frames is not None else None,
                       render_size=size, **(sim or {}))
    trot = Trot(env.robot, **REFERENCE_TROT)

    def act(obs, n):
        if frames is not None and n % 8 == 0 and len(frames) < max_frames:
            frames.append(env.render_frame())
        return trot.targets(n * env.control_dt)

    per = []
    for e in range(episodes):
        per.append(rollout.episode(env, act, base + e))
        frames = None   # frames of the first episode only
        bar.update(1)
    env.close()
    return per


def robustness(policy: Path, robots: str, episodes: int = 10, seed: Optional[int] = None,
               settings: Optional[Path] = None, out: Optional[Path] = None,
               max_actions: int = 1000, trot: bool = True, gif_each: bool = False,
               gif_frames: int = 60, gif_size=GIF_SIZE,
               progress: bool = True, imu_noise: float = 0.0) -> Dict[str, Any]:
    """The policy (and the trot) over every robot ``robots`` names:
    writes robustness.json and robustness.md into ``out``; returns the
    table's data.  ``imu_noise``: for robots that do not set theirs."""
    from needsbot.sim.quadruped import SIM_OPTIONS
    from needsbot.sim.quadruped.gaits import REFERENCE_TROT
    from needsbot.sim.quadruped.robots import resolve, spec_name

    policy = Path(policy)
    out = Path(out) if out else policy.parent / "eval"
    specs = resolve(robots)
    bar = ex.progress(len(specs) * episodes * (2 if trot else 1), "robustness",
                      enabled=progress)
    rows = []
    for spec in specs:
        name = spec_name(spec)
        agent, algo, prims, task, base = _policy_task(policy, settings, seed, max_actions,
                                                      imu_noise, spec, gif_each)
        out.mkdir(parents=True, exist_ok=True)     # the policy passed its checks
        task.env.render_size = tuple(gif_size)
        frames: Optional[List[np.ndarray]] = [] if gif_each else None
        per, _ = _run_policy(task, agent, algo, prims, episodes, base, frames, bar,
                             gif_frames)
        control_dt = task.env.control_dt
        sim = {k: bool(getattr(task.env.body, k)) for k in SIM_OPTIONS}
        task.close()
        if frames:
            write_gif(frames[:gif_frames], out / f"gait-{name}.gif",
                      fps=_gif_fps(prims, control_dt))
        row = {"robot": name, "description": spec.describe() if spec else "robot.ini",
               "policy": _cell(per), "policy_episodes": per}
        if trot:
            tframes: Optional[List[np.ndarray]] = [] if gif_each else None
            tper = _trot_run(spec, episodes, base, max_actions * prims.ticks, tframes,
                             gif_size, bar, gif_frames, imu_noise, sim)
            if tframes:
                write_gif(tframes[:gif_frames], out / f"trot-{name}.gif",
                          fps=int(round(1.0 / (8 * control_dt))))
            row["trot"] = _cell(tper)
            row["trot_episodes"] = tper
        rows.append(row)
    bar.close()
    table = {"policy": str(policy), "algo": algo, "primitive_set": prims.name,
             "robots": robots, "episodes_per_robot": episodes, "seed_base": base,
             "trot": dict(REFERENCE_TROT) if trot else None, "rows": rows}
    ex.write_json(out / "robustness.json", table)
    (out / "robustness.md").write_text(format_robustness(table) + "\n")
    return table


def _fmt_cell(c: Dict[str, Any]) -> str:
    s = c["success"]
    succ = (f"{100 * s['rate']:.0f}% [{100 * s['ci_low']:.0f}, {100 * s['ci_high']:.0f}]"
            if s["rate"] is not None else "n/a")
    return (f"{succ} / {c['falls']} / {ex.fmt_ci(c['speed_m_s'], 3)} / "
            f"{ex.fmt_ci(c['final_lateral_pct'], 0)}%")


def format_robustness(t: Dict[str, Any]) -> str:
    """The robustness table as Markdown: per robot success [95 % CI] /
    falls / speed m/s [CI] / final sideways offset % [CI]."""
    trot = t.get("trot") is not None
    head = (f"Robustness of {t['policy']} ({t['algo']}, {t['primitive_set']} primitives), "
            f"{t['episodes_per_robot']} episodes per robot (seeds from {t['seed_base']}), "
            f"robots {t['robots']}:\n\n"
            "success [95% CI] / falls / speed m/s [95% CI] / final sideways offset % of "
            "distance [95% CI]\n")
    lines = [head, "| robot | learnt gait | open-loop trot |" if trot else
             "| robot | learnt gait |", "|---|---|---|" if trot else "|---|---|"]
    for r in t["rows"]:
        cells = [f"{r['robot']} ({r['description']})", _fmt_cell(r["policy"])]
        if trot:
            cells.append(_fmt_cell(r["trot"]))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot_trajectory(rec: np.ndarray, path: Path, title: str = "") -> None:
    """Figure-10 style: x (forward), y (sideways), z (height) over time."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = rec[:, 0]
    fig, ax = plt.subplots(3, 1, figsize=(6, 6), sharex=True)
    for a, i, lab in zip(ax, (1, 2, 3), ("x forward (mm)", "y sideways (mm)", "z height (mm)")):
        a.plot(t, 1000 * rec[:, i], lw=1)
        a.set_ylabel(lab)
        a.grid(alpha=0.3)
    ax[2].set_xlabel("time (s)")
    if title:
        ax[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def write_gif(frames: List[np.ndarray], path: Path, fps: int = 10) -> None:
    import imageio.v2 as imageio

    imageio.mimsave(path, [np.asarray(f) for f in frames], duration=1.0 / fps, loop=0)


#: below this greedy speed (m/s) a policy is reported as not walking forward
WALKS_MIN_SPEED = 0.02


def format_summary(s: Dict[str, Any]) -> str:
    def f(key, digits=3):
        return ex.fmt_ci(s[key], digits)
    speed = (s.get("speed_m_s") or {}).get("mean")
    note = []
    if speed is not None and speed < WALKS_MIN_SPEED:
        note = [f"  note: this policy does not walk forward greedily ({speed:+.3f} m/s): the "
                f"learner can end its training in a loop of behaviours that stalls or walks "
                f"backward (docs/results/quadruped/README.md says how often); train another "
                f"seed (make train TRAIN_SEED=N) or for more episodes"]
    return "\n".join([
        f"evaluation of {s['policy']} ({s['algo']}, {s['primitive_set']} primitives), "
        f"{s['episodes']} episodes, exploration 0:",
        f"  successes          {s['successes']}/{s['episodes']}",
        f"  falls              {s['falls']}   (paper: 0)",
        f"  forward speed      {f('speed_m_s')} m/s   (paper: 0.058; goal 0.10)",
        f"  drift per 175 mm   {f('drift_mm_per_175mm', 1)} mm   (paper: 25 mm)",
        f"  final lateral      {f('final_lateral_pct', 1)} % of distance   (goal <= 10 %)",
        f"  roll amplitude     {f('roll_amp_deg', 2)} deg",
        f"  pitch amplitude    {f('pitch_amp_deg', 2)} deg",
        f"  height swing       {f('height_swing_mm', 1)} mm",
        f"  gait frequency     {f('gait_hz', 2)} Hz   (paper: 8 cycles in 3 s = 2.7 Hz)",
    ] + note)


def main(argv: Optional[Sequence[str]] = None) -> int:
    ns = build_parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    if ns.episodes < 1:
        build_parser().error("--episodes must be >= 1")
    try:
        w, h = (int(v) for v in ns.gif_size.lower().split("x"))
        if w < 16 or h < 16:
            raise ValueError
    except ValueError:
        build_parser().error(f"--gif-size {ns.gif_size!r}: write WIDTHxHEIGHT, e.g. 480x360")
    try:
        if ns.robots is not None:
            t = robustness(Path(ns.policy), ns.robots, ns.episodes, ns.seed, ns.settings,
                           Path(ns.out) if ns.out else None, ns.max_actions, ns.trot,
                           ns.gif_each, ns.gif_frames, (w, h), ns.progress, ns.imu_noise)
            print(format_robustness(t))
            return 0
        s = evaluate(Path(ns.policy), ns.episodes, ns.seed, ns.settings,
                     Path(ns.out) if ns.out else None, ns.imu_noise, ns.max_actions,
                     ns.gif, ns.plot, ns.gif_frames, ns.progress, gif_size=(w, h))
    except (PolicyError, FileNotFoundError, ValueError) as e:
        print(f"evaluate: {e}", file=sys.stderr)
        return 1
    print(format_summary(s))
    return 0


if __name__ == "__main__":
    sys.exit(main())
