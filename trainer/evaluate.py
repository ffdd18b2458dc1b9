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
and ``gait.gif`` (the first episode, rendered offscreen with PyBullet's
tiny renderer; small).  Note: a needs-learning agent keeps updating its M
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


def evaluate(policy: Path, episodes: int = 20, seed: Optional[int] = None,
             settings: Optional[Path] = None, out: Optional[Path] = None,
             imu_noise: float = 0.0, max_actions: int = 1000, gif: bool = True,
             plot: bool = True, gif_frames: int = 60, progress: bool = True) -> Dict[str, Any]:
    from needsbot.core.robot import load_robot
    from needsbot.core.task import read_task_ini
    from needsbot.trainer.quadruped import Task, default_settings, run_episode

    from needsbot.core.nl import policy_info
    from needsbot.core.task import check_policy

    policy = Path(policy)
    settings = Path(settings) if settings else policy.parent / "policy.ini"
    out = Path(out) if out else policy.parent / "eval"
    # Every check before anything runs or is written (a bad file leaves no folder).
    info = policy_info(policy)
    robot = load_robot()
    sensing, prims, extra = read_task_ini(settings, robot)
    tr = extra.get("trainer", {})
    check_policy(info, prims, policy, settings, tr)
    agent, algo = load_agent(policy)
    seed = int(tr.get("seed", 0)) if seed is None else seed
    s = default_settings(algo=algo, primitives=prims.name, max_actions=max_actions,
                         servo_calibration=tr.get("servo_calibration", "default"),
                         imu_noise=imu_noise, seed=seed)
    for k, v in prims.settings().items():
        if k in ("step_rad", "stride_m", "lift_m", "push_m"):
            s[k] = v
    s["ticks"] = prims.ticks
    for k, v in sensing.settings().items():
        if k in s:
            s[k] = v
    task = Task(s, agent, render_mode="rgb_array" if gif else None)
    # evaluation episodes continue the training seed sequence past its end
    base = seed * 100003 + int(tr.get("episodes", 0))
    per: List[Dict[str, Any]] = []
    first_rec = None
    frames: List[np.ndarray] = []
    bar = ex.progress(episodes, "evaluate", enabled=progress)
    for e in range(episodes):
        rec: list = []
        want_frames = gif and e == 0
        row = run_episode(task, agent, algo, env_seed=base + e, record=rec,
                          frames=frames if want_frames else None,
                          frame_every=max(1, 10 // prims.ticks) if want_frames else 0)
        r = np.array(rec)
        per.append(episode_metrics(r, row))
        if first_rec is None:
            first_rec = r
        bar.update(1)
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
        write_gif(frames[:gif_frames], out / "gait.gif", fps=max(1, int(round(
            1.0 / (prims.ticks * task.env.control_dt * max(1, 10 // prims.ticks))))))
    return summary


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
        s = evaluate(Path(ns.policy), ns.episodes, ns.seed, ns.settings,
                     Path(ns.out) if ns.out else None, ns.imu_noise, ns.max_actions,
                     ns.gif, ns.plot, ns.gif_frames, ns.progress)
    except (PolicyError, FileNotFoundError, ValueError) as e:
        print(f"evaluate: {e}", file=sys.stderr)
        return 1
    print(format_summary(s))
    return 0


if __name__ == "__main__":
    sys.exit(main())
