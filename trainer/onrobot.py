"""``needsbot onrobot``: learning on the floor, in SITL: does the firmware's
``--learn`` recover what the simulation got wrong?

    needsbot onrobot --robots slow,combined --episodes 100 --out docs/results/quadruped/on-robot

For every (sim-trained policy, robot of sim/quadruped/robots.ini) pair, the
firmware binary runs on the PyBullet robot through the SITL bridge, one
firmware run per episode, as a person runs it on the floor: start the
daemon, let it walk one episode (``[loop] max_episodes = 1``), carry the
robot back, start it again.  Every episode is a fresh body of that robot,
drawn from the episode's own seed (the randomisation changes the physics
and the chips' data, never what the firmware is told).  Three phases:

* ``before``: ``--before`` greedy runs of the policy trained in simulation
  (no ``--learn``: each run starts from the policy file);
* ``learn``: ``--episodes`` runs with ``--learn``; the first loads the
  policy, every later one resumes from the checkpoint the previous run
  saved at its stop (``[paths] checkpoint``), so what the robot learnt
  carries across the restarts;
* ``after``: ``--after`` greedy runs of the last checkpoint.

Each episode is judged by the simulator's ground truth, as the trainer
judges its own (trainer/quadruped.py): success when the torso is
``goal_m`` (policy.ini, 1.0 m) ahead of where the first primitive started,
at the end of a primitive, before any fall; a fall is the torso below half
its standing height or the firmware's tilt stop (which ends the run and
scores the episode as failed for the learner).  The firmware ends its
episode by its own measure (range progress of ``success_distance_m`` or
``episode_actions`` primitives); speed is the forward distance at that end
over its walking time.

Nothing lost across restarts: before each learning run after the first,
the checkpoint's bytes are checked against the SHA-256 the previous row
recorded; after it, the firmware's log must say it resumed from that
checkpoint (not its ``.bak`` or the policy) and the agent's episode counter
must be one more than before.  Each row says whether all held
(``restart_ok``).

Files: OUT/episodes.csv (one row per episode, appended and fsynced, so an
interrupted experiment continues where it stopped: a recorded episode is
never run again; a learning run whose row was not written is rolled back
to the checkpoint the CSV describes and run again), OUT/onrobot.png (the
success rate in a sliding window and the speed per learning episode, one
line per policy seed, one column per robot), OUT/report.md and
OUT/summary.json.  WORK (default build/onrobot) holds each pair's
checkpoint, its copy as of the last row, and the last run's firmware log.
"""
from __future__ import annotations

import argparse
import csv
import hashlib
import io
import os
import re
import sys
import time
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from needsbot.trainer import experiment as ex

ROOT = Path(__file__).resolve().parents[1]
#: the policies trained in simulation of the SITL fixtures and the README
DEFAULT_POLICIES = ",".join(str(ROOT / "docs" / "results" / "quadruped" / "runs" /
                                f"nl-seed{s}" / "policy.nlp") for s in (1, 2, 3))
#: every phase's episodes draw their robots from seeds of their own range,
#: the same for every policy, so every policy meets the same drawn robots
SEED_BASE = {"before": 500_000, "learn": 600_000, "after": 700_000}
PHASES = ("before", "learn", "after")
COLUMNS = ("robot", "policy", "phase", "episode", "env_seed", "success", "fell", "tilt_stop",
           "distance_m", "time_s", "speed_m_s", "actions", "fw_exit", "fw_end",
           "fw_progress_m", "loaded_from", "agent_episode", "restart_ok", "checkpoint_sha",
           "wall_s")
#: the firmware's start-up as the trainer runs it (nl_ctl's defaults)
REST_HOLD_S, BIAS_S = 0.5, 1.0


class OnRobotError(RuntimeError):
    """A bad argument or an experiment that cannot go on (the message says
    why and the fix)."""


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="needsbot onrobot",
        description="On-robot learning in SITL: the firmware's --learn, one run per "
                    "episode with the checkpoint carried across restarts, on robots the "
                    "sim-trained policy was not trained for; success and speed per "
                    "episode before, during and after.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--policies", type=str, default=DEFAULT_POLICIES,
                   help="sim-trained policy.nlp files (policy.ini beside each), comma-separated")
    p.add_argument("--robots", type=str, default="slow,combined",
                   help="robots of sim/quadruped/robots.ini, comma-separated (FILE:NAME for "
                        "another file)")
    p.add_argument("--before", type=int, default=10,
                   help="greedy episodes of the sim-trained policy per pair, before learning")
    p.add_argument("--episodes", type=int, default=100,
                   help="on-robot learning episodes per pair (firmware --learn, one run each)")
    p.add_argument("--after", type=int, default=10,
                   help="greedy episodes of the last checkpoint per pair, after learning")
    p.add_argument("--exploration-cap", type=float, default=0.1,
                   help="the firmware's [learn] exploration_cap while learning")
    p.add_argument("--exploration-floor", type=float, default=0.0,
                   help="the firmware's [learn] exploration_floor while learning: the "
                        "exploration probability at least this (then the cap), also past the "
                        "training schedule's end, where it is 0; 0 = the schedule alone")
    p.add_argument("--max-actions", type=int, default=1000,
                   help="[learn] episode_actions: primitives after which an episode ends")
    p.add_argument("--window", type=int, default=20,
                   help="episodes of the sliding success window (plot; 'after learning' "
                        "and 'episodes to 80%%' in the report)")
    p.add_argument("--firmware", type=str, default=str(ROOT / "build" / "firmware" / "host" /
                                                        "needsbotd"),
                   help="the firmware binary (make firmware)")
    p.add_argument("--out", type=str, required=True,
                   help="results folder: episodes.csv, onrobot.png, report.md, summary.json")
    p.add_argument("--work", type=str, default=str(ROOT / "build" / "onrobot"),
                   help="work folder: checkpoints and the last firmware log of each pair")
    p.add_argument("--report-only", action="store_true",
                   help="write the plot and report from OUT/episodes.csv; run nothing")
    p.add_argument("--no-progress", dest="progress", action="store_false",
                   help="no progress bar")
    return p


# ---- one firmware run = one episode -------------------------------------------------

def sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def agent_episode(path: Path) -> int:
    """The episode counter of the needs agent in a policy or checkpoint file."""
    from needsbot.core.nl import NeedsAgent
    return NeedsAgent.load(path).episode


def write_firmware_config(path: Path, policy: Path, task: Path, checkpoint: Path,
                          exploration_cap: float, exploration_floor: float, max_actions: int,
                          goal_m: float) -> None:
    """The firmware's needsbot.ini for one SITL episode: the bridge's bus with
    the range sensor, the shipped start-up (the trainer's), one episode per
    run, the tilt stop ending the run."""
    # the key only when set: a default run's file has the firmware's default
    floor = f"exploration_floor = {exploration_floor!r}\n" if exploration_floor > 0 else ""
    text = f"""; needsbot onrobot: one on-robot episode per firmware run (SITL)
[bus]
i2c = stdio
range_sensor = vl53l0x
[loop]
log_interval_s = 3600
max_episodes = 1
bias_s = {BIAS_S!r}
[safety]
rest_hold_s = {REST_HOLD_S!r}
after_stop = exit
[paths]
robot = {ROOT / 'shared' / 'robot.ini'}
calibration = {ROOT / 'shared' / 'servo_calibration.ini'}
imu = {ROOT / 'shared' / 'imu.ini'}
policy = {policy}
task = {task}
checkpoint = {checkpoint}
[learn]
growth_source = range
exploration_cap = {exploration_cap!r}
{floor}episode_actions = {max_actions}
success_distance_m = {goal_m!r}
"""
    ex.write_text(path, text)


_END = re.compile(r"episode end: (ok|failed) after (\d+) actions, progress (-?[0-9.]+) m")


def parse_log(text: str, checkpoint: Path) -> Dict[str, Any]:
    """What the firmware's log says about its episode and where its agent
    came from (fw_loop.c, fw_agent.c)."""
    m = _END.search(text)
    if f"resuming from checkpoint {checkpoint}" in text:
        loaded = "checkpoint"
    elif f"resuming from backup checkpoint {checkpoint}.bak" in text:
        loaded = "bak"
    elif "loaded policy " in text:
        loaded = "policy"
    else:
        loaded = "none"
    return {"fw_end": m.group(1) if m else "none", "fw_actions": int(m.group(2)) if m else 0,
            "fw_progress_m": float(m.group(3)) if m else float("nan"),
            "tilt_stop": int("safe stop: tilt beyond the limit" in text),
            "loaded_from": loaded}


def judge(trace: List[dict], fw_rows: List[dict], ticks_per_action: int, goal_m: float,
          control_hz: float) -> Dict[str, Any]:
    """Ground truth of the run's episode from the bridge's trace and the
    firmware's per-tick log.  Firmware tick i sees the body after the
    bridge's TICK i+1, trace[i] (tests/firmware/test_sitl.py); the episode
    runs from the first decision's tick to the tick the firmware stopped
    on (its first HOLD row)."""
    first = next((i for i, r in enumerate(fw_rows) if r["decided"] == "1"), None)
    if first is None:
        return {"success": 0, "fell": int(any(r["fell"] for r in trace)), "distance_m": 0.0,
                "time_s": 0.0, "speed_m_s": 0.0, "actions": 0}
    end = next((i for i in range(first, len(fw_rows)) if fw_rows[i]["phase"] not in ("1",)),
               len(fw_rows) - 1)
    end = min(end, len(trace) - 1)
    x0 = trace[first]["x"]
    success = False
    # at each primitive's end, as the trainer's episode loop judges: a fall
    # before the goal ends the chance of success
    for i in range(first + ticks_per_action, end + 1, ticks_per_action):
        if any(trace[j]["fell"] for j in range(i - ticks_per_action + 1, i + 1)):
            break
        if trace[i]["x"] - x0 >= goal_m:
            success = True
            break
    fell = any(trace[j]["fell"] for j in range(first, end + 1))
    walked_s = (end - first) / control_hz
    distance = trace[end]["x"] - x0
    return {"success": int(success), "fell": int(fell), "distance_m": distance,
            "time_s": walked_s, "speed_m_s": distance / walked_s if walked_s > 0 else 0.0,
            "actions": sum(1 for r in fw_rows[first:end] if r["decided"] == "1")}


class Pair:
    """One (policy, robot): its files and the body its episodes run on."""

    def __init__(self, policy: Path, robot: str, work: Path, args):
        from needsbot.core.robot import load_robot
        from needsbot.core.task import read_task_ini
        from needsbot.trainer.quadruped import sim_options_ini
        robot_ini = load_robot()
        self.policy = policy
        self.robot = robot
        self.name = policy_name(policy)
        self.task = policy.parent / "policy.ini"
        sensing, prims, extra = read_task_ini(self.task, robot_ini)
        self.ticks = prims.ticks
        self.goal_m = float(sensing.settings().get("goal_m", 1.0))
        self.sim_options = sim_options_ini(extra.get("trainer", {}))
        self.control_hz = robot_ini.control_hz
        self.dir = work / f"{robot}-{self.name}"
        self.dir.mkdir(parents=True, exist_ok=True)
        self.checkpoint = self.dir / "checkpoint.nlp"
        self.committed = self.dir / "committed.nlp"    # the checkpoint the CSV describes
        self.after_policy = self.dir / "after.nlp"
        self.args = args

    def config(self, phase: str) -> Path:
        """The firmware config of a phase's runs."""
        policy = {"before": self.policy, "learn": self.policy,
                  "after": self.after_policy}[phase]
        path = self.dir / f"{phase}.ini"
        write_firmware_config(path, policy, self.task, self.checkpoint,
                              self.args.exploration_cap, self.args.exploration_floor,
                              self.args.max_actions, self.goal_m)
        return path

    def run(self, body, phase: str, episode: int) -> Dict[str, Any]:
        """One firmware run of one episode on a fresh body; its CSV row."""
        from needsbot.core.servo import ServoCalibration
        from needsbot.sim.sitl.bridge import run_firmware
        seed = SEED_BASE[phase] + episode
        body.reset(seed)
        log, fw_csv = self.dir / "firmware.log", self.dir / "firmware.csv"
        trace: list = []
        t0 = time.monotonic()
        res = run_firmware(self.args.firmware, self.config(phase), body,
                           ServoCalibration(ROOT / "shared" / "servo_calibration.ini"),
                           extra_args=["--log-csv", str(fw_csv)] +
                                      (["--learn"] if phase == "learn" else []),
                           range_addr=0x29, trace=trace, log_path=log)
        wall = time.monotonic() - t0
        text = log.read_text(errors="replace")
        if res["exit_code"] not in (0, 3):      # an episode's end or the tilt stop
            raise OnRobotError(f"{self.robot}/{self.name} {phase} episode {episode}: the "
                               f"firmware stopped with exit {res['exit_code']} ({res['bye']}); "
                               f"its log: {log}; fix: what the log's last lines name")
        with open(fw_csv) as f:
            fw_rows = list(csv.DictReader(f))
        row = {"robot": self.robot, "policy": self.name, "phase": phase, "episode": episode,
               "env_seed": seed, "fw_exit": res["exit_code"], "wall_s": round(wall, 3)}
        row.update(judge(trace, fw_rows, self.ticks, self.goal_m, self.control_hz))
        info = parse_log(text, self.checkpoint)
        row.update({k: info[k] for k in ("fw_end", "fw_progress_m", "tilt_stop",
                                          "loaded_from")})
        row["fell"] = int(row["fell"] or info["tilt_stop"])
        if row["fell"]:
            row["success"] = 0
        row.update({"agent_episode": "", "restart_ok": "", "checkpoint_sha": ""})
        return row

    # ---- the learning phase's checkpoint, consistent with the CSV ----------------
    def prepare_learn(self, done: List[dict]) -> Optional[Tuple[str, int]]:
        """Make the checkpoint the state the CSV's learning rows describe
        (rolling back a run whose row was never written); return its
        (SHA-256, agent episode), None before the first learning run."""
        if not done:
            for f in (self.checkpoint, Path(f"{self.checkpoint}.bak"), self.committed):
                if f.exists():
                    f.unlink()
            return None
        want = done[-1]["checkpoint_sha"]
        if not (self.checkpoint.exists() and sha256(self.checkpoint) == want):
            if self.committed.exists() and sha256(self.committed) == want:
                print(f"onrobot: {self.robot}/{self.name}: learning episode {len(done)} ran "
                      f"but was not recorded; rolled the checkpoint back to episode "
                      f"{len(done) - 1}'s and running it again", file=sys.stderr)
                ex.write_atomic(self.checkpoint, self.committed.read_bytes())
            else:
                raise OnRobotError(f"{self.checkpoint}: not the checkpoint the last "
                                   f"learning row of {self.robot}/{self.name} recorded (SHA-256 "
                                   f"{want[:12]}...); fix: remove that pair's rows from "
                                   f"episodes.csv and its folder {self.dir}, then run again")
        ex.write_atomic(self.committed, self.checkpoint.read_bytes())
        return want, int(done[-1]["agent_episode"])

    def prepare_after(self, sha: str) -> None:
        """The greedy policy of the after phase: the last learning run's
        checkpoint (the one the CSV's last learning row recorded)."""
        if not (self.after_policy.exists() and sha256(self.after_policy) == sha):
            ex.write_atomic(self.after_policy, self.checkpoint.read_bytes())

    def finish_learn(self, row: Dict[str, Any], before: Optional[Tuple[str, int]]) -> None:
        """The learning row's checkpoint state and the restart check."""
        if not self.checkpoint.exists():
            raise OnRobotError(f"{self.checkpoint}: the learning run saved no checkpoint; "
                               f"fix: see {self.dir / 'firmware.log'}")
        ep = agent_episode(self.checkpoint)
        row["agent_episode"] = ep
        row["checkpoint_sha"] = sha256(self.checkpoint)
        if before is None:
            row["restart_ok"] = int(row["loaded_from"] == "policy" and
                                    ep == agent_episode(self.policy) + 1)
        else:
            row["restart_ok"] = int(row["loaded_from"] == "checkpoint" and ep == before[1] + 1)


def policy_name(policy: Path) -> str:
    """A policy's name in the tables: its run folder's (nl-seed1)."""
    return policy.parent.name


# ---- the results file -------------------------------------------------------------

def read_rows(path: Path) -> List[dict]:
    """The recorded episodes; a torn last line (a kill mid-write) is cut off."""
    if not path.exists():
        return []
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        data = data[:data.rfind(b"\n") + 1]
        with open(path, "r+b") as f:
            f.truncate(len(data))
    rows = list(csv.DictReader(io.StringIO(data.decode())))
    if rows and tuple(rows[0]) != COLUMNS:
        raise OnRobotError(f"{path}: columns {list(rows[0])} are not this version's; fix: "
                           f"move the file away and run again")
    return rows


def append_row(path: Path, row: Dict[str, Any]) -> None:
    """One row, written whole and fsynced (with the header if new)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    if not path.exists() or path.stat().st_size == 0:
        w.writeheader()
    w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
    with open(path, "ab") as f:
        f.write(buf.getvalue().encode())
        f.flush()
        os.fsync(f.fileno())


# ---- the experiment -------------------------------------------------------------

def check_args(a) -> Tuple[List[Path], List[str]]:
    policies = [Path(p).resolve() for p in a.policies.split(",") if p.strip()]
    for p in policies:
        if not p.is_file() or not (p.parent / "policy.ini").is_file():
            raise OnRobotError(f"--policies: {p}: no such policy.nlp with its policy.ini; fix: "
                               f"name policy files written by needsbot train quadruped")
    if len({policy_name(p) for p in policies}) != len(policies):
        raise OnRobotError("--policies: two policies in folders of the same name; fix: one "
                           "policy per run folder name (the tables name them by it)")
    from needsbot.sim.quadruped.robots import RobotsConfigError, resolve_one
    robots = [r.strip() for r in a.robots.split(",") if r.strip()]
    try:
        for r in robots:
            resolve_one(r)
    except RobotsConfigError as e:
        raise OnRobotError(str(e)) from None
    for name in ("before", "episodes", "after"):
        if getattr(a, name) < 0:
            raise OnRobotError(f"--{name} {getattr(a, name)}: negative; fix: 0 or more")
    if a.episodes < 1:
        raise OnRobotError("--episodes 0: nothing learnt; fix: 1 or more (100 for the target)")
    if not 0.0 <= a.exploration_cap <= 1.0:
        raise OnRobotError(f"--exploration-cap {a.exploration_cap}: outside 0..1; fix: a "
                           f"probability")
    if not 0.0 <= a.exploration_floor <= a.exploration_cap:
        raise OnRobotError(f"--exploration-floor {a.exploration_floor}: outside 0.."
                           f"{a.exploration_cap} (the cap); fix: a floor at most "
                           f"--exploration-cap")
    if a.window < 1:
        raise OnRobotError(f"--window {a.window}: fix: 1 or more episodes")
    if not a.report_only and not os.access(a.firmware, os.X_OK):
        raise OnRobotError(f"--firmware {a.firmware}: not an executable; fix: make firmware")
    return policies, robots


def run_experiment(a) -> List[dict]:
    """Every missing episode of every pair, in order; returns all rows."""
    from needsbot.sim.sitl.bridge import EnvBody
    policies, robots = check_args(a)
    # absolute: the firmware reads a config's relative paths from its folder
    out, work = Path(a.out).resolve(), Path(a.work).resolve()
    out.mkdir(parents=True, exist_ok=True)
    path = out / "episodes.csv"
    rows = read_rows(path)
    done = {(r["robot"], r["policy"], r["phase"], int(r["episode"])) for r in rows}
    counts = {"before": a.before, "learn": a.episodes, "after": a.after}
    todo = sum(1 for r in robots for p in policies for ph in PHASES for e in range(counts[ph])
               if (r, policy_name(p), ph, e) not in done)
    bar = ex.progress(todo, "on-robot episodes", enabled=a.progress)
    with ex.StopRequest() as stop:
        for robot in robots:
            body = None
            for policy in policies:
                pair = Pair(policy, robot, work, a)
                for phase in PHASES:
                    for e in range(counts[phase]):
                        if (robot, pair.name, phase, e) in done:
                            continue
                        if stop():
                            bar.close()
                            print("onrobot: stopped by Ctrl-C after the last recorded episode; "
                                  "the same command continues", file=sys.stderr)
                            raise KeyboardInterrupt
                        if body is None:
                            body = EnvBody(robots=robot, **pair.sim_options)
                        learnt = [r for r in rows if (r["robot"], r["policy"], r["phase"])
                                  == (robot, pair.name, "learn")]
                        before = pair.prepare_learn(learnt) if phase != "before" else None
                        if phase == "after":
                            pair.prepare_after(before[0])
                        row = pair.run(body, phase, e)
                        if phase == "learn":
                            pair.finish_learn(row, before)
                        append_row(path, row)
                        rows = read_rows(path)
                        bar.update(1)
            if body is not None:
                body.close()
    bar.close()
    return rows     # as the CSV holds them: a report from it alone is the same


# ---- report -------------------------------------------------------------------

def _series(rows, robot, policy, phase, key) -> np.ndarray:
    sel = sorted((r for r in rows if (r["robot"], r["policy"], r["phase"]) ==
                  (robot, policy, phase)), key=lambda r: int(r["episode"]))
    return np.array([float(r[key]) for r in sel], dtype=np.float64)


def sliding(v: np.ndarray, window: int) -> np.ndarray:
    """Mean over the last ``window`` values at each index (fewer at the start)."""
    c = np.concatenate([[0.0], np.cumsum(v)])
    idx = np.arange(1, v.size + 1)
    lo = np.maximum(0, idx - window)
    return (c[idx] - c[lo]) / (idx - lo)


def episodes_to(success: np.ndarray, rate: float, window: int) -> Optional[int]:
    """Learning episodes until the success rate over the last ``window``
    of them first reaches ``rate`` (None if it never does)."""
    for n in range(window, success.size + 1):
        if success[n - window:n].mean() >= rate - 1e-12:
            return n
    return None


def summarize(rows: List[dict], window: int) -> Dict[str, Any]:
    pairs = sorted({(r["robot"], r["policy"]) for r in rows})
    robots = list(dict.fromkeys(r["robot"] for r in rows))
    out = []
    for robot, policy in sorted(pairs, key=lambda rp: (robots.index(rp[0]), rp[1])):
        s = {"robot": robot, "policy": policy}
        for ph in PHASES:
            succ = _series(rows, robot, policy, ph, "success")
            speed = _series(rows, robot, policy, ph, "speed_m_s")
            fell = _series(rows, robot, policy, ph, "fell")
            s[ph] = {"episodes": int(succ.size),
                     "success": float(succ.mean()) if succ.size else None,
                     "successes": int(succ.sum()), "falls": int(fell.sum()),
                     "speed_m_s": float(speed.mean()) if speed.size else None}
        succ = _series(rows, robot, policy, "learn", "success")
        speed = _series(rows, robot, policy, "learn", "speed_m_s")
        last = slice(max(0, succ.size - window), succ.size)
        s["learn_last"] = {"episodes": int(succ[last].size),
                           "success": float(succ[last].mean()) if succ.size else None,
                           "speed_m_s": float(speed[last].mean()) if speed.size else None}
        s["episodes_to_80"] = episodes_to(succ, 0.8, window)
        ok = _series(rows, robot, policy, "learn", "restart_ok")
        s["restarts"] = {"runs": int(ok.size), "ok": int(ok.sum())}
        s["wall_s_per_episode"] = float(np.mean(np.concatenate(
            [_series(rows, robot, policy, ph, "wall_s") for ph in PHASES])))
        out.append(s)
    return {"window": window, "pairs": out}


def plot(rows: List[dict], path: Path, window: int) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    robots = list(dict.fromkeys(r["robot"] for r in rows))
    policies = sorted({r["policy"] for r in rows})
    fig, axes = plt.subplots(2, len(robots), figsize=(5.2 * len(robots), 6.4), sharex=True,
                             squeeze=False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for col, robot in enumerate(robots):
        a_s, a_v = axes[0][col], axes[1][col]
        for k, policy in enumerate(policies):
            c = colours[k % len(colours)]
            succ = _series(rows, robot, policy, "learn", "success")
            speed = _series(rows, robot, policy, "learn", "speed_m_s")
            if not succ.size:
                continue
            ep = np.arange(1, succ.size + 1)
            a_s.plot(ep, 100 * sliding(succ, window), color=c, lw=1.6, label=policy)
            before = _series(rows, robot, policy, "before", "success")
            if before.size:
                a_s.axhline(100 * before.mean(), color=c, ls=":", lw=1.2)
            a_v.plot(ep, speed, color=c, lw=0.6, alpha=0.45)
            a_v.plot(ep, sliding(speed, window), color=c, lw=1.6)
            vb = _series(rows, robot, policy, "before", "speed_m_s")
            if vb.size:
                a_v.axhline(vb.mean(), color=c, ls=":", lw=1.2)
        a_s.axhline(80, color="grey", ls="--", lw=0.8)
        a_s.set_title(f"robot {robot}")
        a_s.set_ylim(-3, 103)
        a_s.set_ylabel(f"success, last {window} episodes (%)")
        a_v.set_ylabel("forward speed (m/s)")
        a_v.set_xlabel("on-robot learning episode (one firmware run each)")
        for a in (a_s, a_v):
            a.grid(alpha=0.3)
        a_s.legend(fontsize=8, loc="lower right")
    fig.suptitle("Learning on the floor (SITL): dotted = the sim-trained policy before "
                 "learning (greedy), dashed = 80 %; thin = per episode", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _pct(v) -> str:
    return "n/a" if v is None else f"{100 * v:.0f}%"


def _speed(v) -> str:
    return "n/a" if v is None else f"{v:.3f}"


REPORT_HEAD = """# Learning on the floor, in SITL

Made by `needsbot onrobot` (trainer/onrobot.py; `make results-onrobot`):
the firmware binary on the PyBullet robot through the SITL bridge, one
firmware run per episode (`[loop] max_episodes = 1`), as a person runs
it on the floor; every episode a fresh body of the robot (robots
{robots} of sim/quadruped/robots.ini), drawn from its own seed.  Per
(policy, robot): {before} greedy runs of the sim-trained policy
(*before*), {episodes} runs with `--learn` ({explore}), each
resuming from the checkpoint the previous one saved at its stop, then
{after} greedy runs of the last checkpoint (*after*).  Success: the torso
1.0 m ahead of where the first primitive started, at a primitive's end,
before a fall (the trainer's rule); a fall or the firmware's tilt stop
fails the episode.  Speed: forward distance / walking time of the
firmware's episode (it ends at 1.0 m of range progress or 1000
primitives).  *Episodes to 80 %*: learning episodes until the success
over the last {window} first reaches 80 %.  *Restarts nothing lost*:
learning runs whose firmware resumed from the checkpoint the previous run
saved, its bytes unchanged, and whose agent's episode counter then went
up by exactly one (the first run: loaded from the policy).

Per-episode rows: [episodes.csv](episodes.csv); the plot:
[onrobot.png](onrobot.png); the numbers: [summary.json](summary.json).

![on-robot learning](onrobot.png)

"""


def format_report(summary: Dict[str, Any], a) -> str:
    w = summary["window"]
    rows = []
    for s in summary["pairs"]:
        b, l, af, ll = s["before"], s["learn"], s["after"], s["learn_last"]
        rows.append([s["robot"], s["policy"],
                     f"{_pct(b['success'])} ({b['successes']}/{b['episodes']}) / "
                     f"{_speed(b['speed_m_s'])}",
                     f"{_pct(ll['success'])} / {_speed(ll['speed_m_s'])}",
                     f"{_pct(af['success'])} ({af['successes']}/{af['episodes']}) / "
                     f"{_speed(af['speed_m_s'])}",
                     f"{l['successes']}/{l['episodes']}, {l['falls']} falls",
                     s["episodes_to_80"] if s["episodes_to_80"] is not None else "not reached",
                     f"{s['restarts']['ok']}/{s['restarts']['runs']}",
                     f"{s['wall_s_per_episode']:.1f}"])
    table = ex.md_table(
        ["robot", "policy", "before: greedy success / speed m/s",
         f"learning, last {w} episodes: success / speed", "after: greedy success / speed",
         "learning successes, falls", f"episodes to 80 % (over {w})",
         "restarts nothing lost", "wall s / episode"], rows)
    return table


def write_report(rows: List[dict], a) -> Dict[str, Any]:
    out = Path(a.out)
    summary = summarize(rows, a.window)
    summary["settings"] = {"robots": a.robots, "before": a.before, "episodes": a.episodes,
                           "after": a.after, "exploration_cap": a.exploration_cap,
                           "exploration_floor": a.exploration_floor,
                           "max_actions": a.max_actions, "seed_base": SEED_BASE}
    ex.write_json(out / "summary.json", summary)
    plot(rows, out / "onrobot.png", a.window)
    ex.write_text(out / "report.md", REPORT_HEAD.format(
        robots=a.robots, before=a.before, episodes=a.episodes, after=a.after,
        explore=f"exploration cap {a.exploration_cap:g}, floor {a.exploration_floor:g}",
        window=a.window) + format_report(summary, a) + "\n")
    return summary


def main(argv: Optional[Sequence[str]] = None) -> int:
    a = build_parser().parse_args(argv)
    try:
        if a.report_only:
            check_args(a)
            rows = read_rows(Path(a.out) / "episodes.csv")
            if not rows:
                raise OnRobotError(f"{Path(a.out) / 'episodes.csv'}: no episodes; fix: run "
                                   f"without --report-only first")
        else:
            rows = run_experiment(a)
        summary = write_report(rows, a)
    except OnRobotError as e:
        print(f"onrobot: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    print(format_report(summary, a))
    return 0


if __name__ == "__main__":
    sys.exit(main())
