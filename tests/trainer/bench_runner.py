"""Runner benchmark (make bench-runner): how the experiment runner scales on
this machine, measured side by side in one run.

Workload: short runs of `needsbot compare quadruped` (its own job: training
and a greedy evaluation on the PyBullet robot), the same runs for every
measurement.  For each backend (the local process pool, a local Ray
instance) and 1 and 2 workers: runs/s once the workers are warm (a warm-up
batch first, so process start and imports are not counted; Ray's start-up
is printed apart).  Goals: >= 1.8x from 1 to 2 workers; Ray within 10% of
the local pool (its overhead per run printed).  Prints the figures; exits 0
either way (speed is machine-dependent: reported, not asserted).
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

from needsbot.trainer import compare_quadruped as cq
from needsbot.trainer import quadruped as tq
from needsbot.trainer import runner


def _runs(tag: str, n: int, episodes: int, max_actions: int, eval_episodes: int):
    return [runner.Run(f"{tag}-{i}", cq.JOB,
                       {"settings": tq.default_settings(episodes=episodes, seed=i % 4,
                                                        max_actions=max_actions,
                                                        algo="nl" if i % 2 else "ql"),
                        "eval_episodes": eval_episodes}) for i in range(n)]


def _measure(backend, tmp: Path, tag: str, n: int, a) -> float:
    """runs/s of n runs on a warm backend."""
    store = runner.RunStore(tmp / tag)
    warm = runner.run_all(_runs(tag + "-warm", backend.workers, a.episodes, a.max_actions,
                                a.eval_episodes), store, backend, show_progress=False)
    t0 = time.perf_counter()
    rep = runner.run_all(_runs(tag, n, a.episodes, a.max_actions, a.eval_episodes), store,
                         backend, show_progress=False)
    wall = time.perf_counter() - t0
    if not (rep.complete() and warm.complete()):
        raise SystemExit(f"bench-runner: runs failed: {rep.failed or warm.failed}")
    return n / wall


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    # 20, not fewer: with 6 runs (3 waves of 2) the last wave's uneven
    # runs cost 2 workers 7% here (1.74x against 1.87x, one quiet run each);
    # a 20-seed compare is 40 runs.
    p.add_argument("--runs", type=int, default=20, help="measured runs per figure")
    p.add_argument("--repeats", type=int, default=2,
                   help="interleaved repetitions of the four figures (the best is kept)")
    p.add_argument("--episodes", type=int, default=3, help="training episodes per run")
    p.add_argument("--max-actions", type=int, default=60, help="actions per episode at most")
    p.add_argument("--eval-episodes", type=int, default=1, help="greedy episodes per run")
    a = p.parse_args(argv)
    print(f"bench-runner: {a.runs} short `compare quadruped` runs per figure ({a.episodes} "
          f"training episodes of <= {a.max_actions} actions, {a.eval_episodes} greedy), "
          f"warm workers; {os.cpu_count()} CPUs here")
    rate = {}
    print(f"  load average before: {os.getloadavg()[0]:.1f} (other work on this machine "
          f"lowers every figure, and the 2-worker ones most)")
    with tempfile.TemporaryDirectory(prefix="needsbot-bench-") as d:
        tmp = Path(d)
        # Interleaved, twice, best of the two: the load of other work drifts.
        for rep in range(a.repeats):
            for workers in (1, 2):
                b = runner.LocalBackend(workers)
                try:
                    r = _measure(b, tmp, f"local{workers}-{rep}", a.runs, a)
                finally:
                    b.close()
                rate["local", workers] = max(r, rate.get(("local", workers), 0.0))
                try:
                    t0 = time.perf_counter()
                    b = runner.RayBackend(workers, None)
                    start = time.perf_counter() - t0
                except runner.BackendUnavailable as e:
                    print(f"  ray: not measured: {e}")
                    continue
                try:
                    r = _measure(b, tmp, f"ray{workers}-{rep}", a.runs, a)
                finally:
                    b.close()
                rate["ray", workers] = max(r, rate.get(("ray", workers), 0.0))
                print(f"  (a local Ray instance with {workers} CPU{'s' if workers > 1 else ''} "
                      f"started in {start:.1f} s)")
    print(f"  load average after: {os.getloadavg()[0]:.1f}")
    for (backend, workers), r in sorted(rate.items()):
        print(f"  {backend:5s} {workers} worker{'s' if workers > 1 else ' '}: {r:.3f} runs/s "
              f"({1 / r:.2f} s per run)")
    for backend in ("local", "ray"):
        if (backend, 2) in rate:
            s = rate[backend, 2] / rate[backend, 1]
            print(f"  {backend}: 2 workers / 1 worker = {s:.2f}x  (goal >= 1.8x: "
                  f"{'met' if s >= 1.8 else 'NOT met'})")
    for workers in (1, 2):
        if ("ray", workers) in rate:
            r, l = rate["ray", workers], rate["local", workers]
            over = (1 / r - 1 / l) * workers      # extra worker-seconds per run
            print(f"  ray / local pool, {workers} worker{'s' if workers > 1 else ''}: "
                  f"{r / l:.3f}x the runs/s, {over * 1000:+.0f} ms per run  (goal: within "
                  f"10%: {'met' if r / l >= 0.9 else 'NOT met'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
