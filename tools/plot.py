"""Plots from a training run or a firmware log (``needsbot plot --help``).

    needsbot plot runs/20261214-1700/      training curves (episodes.csv)
    needsbot plot runs/compare/            one line per run below it
    needsbot plot needsbot-log.csv         roll/pitch and tick timing

Training run folder: ``episodes.csv`` with the columns episode, success,
actions, fell and final_x or final_distance (others are ignored).  A folder
without one is searched one and two levels down (a compare folder's
``runs/*/``) and every run found is drawn.

Firmware log (``needsbotd --log-csv FILE``), the columns read (others are
ignored; angles in radians as everywhere in the project):

    t_s (or time_s)          seconds since start
    roll, pitch              rad, the attitude filter's output
    period_us (or period_ms) measured tick period (jitter = |period - median|)
    cpu_us                   optional: CPU time of the tick
    episode                  optional: drawn as markers where it changes

The PNG goes beside the input (RUN_DIR/plots/training.png, LOG.png) unless
``--out`` says otherwise; a short numeric summary is printed too.
"""
from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path
from typing import Dict, List

import numpy as np


class PlotInputError(ValueError):
    pass


def _value(text: str) -> float:
    t = text.strip()
    low = t.lower()
    if low in ("true", "yes"):
        return 1.0
    if low in ("false", "no", ""):
        return 0.0 if low else math.nan
    return float(t)


def read_csv(path: Path) -> Dict[str, np.ndarray]:
    """Numeric columns of a CSV (non-numeric columns are dropped)."""
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    if not rows:
        raise PlotInputError(f"{path}: empty file")
    header = [h.strip() for h in rows[0]]
    cols: Dict[str, np.ndarray] = {}
    for i, name in enumerate(header):
        try:
            cols[name] = np.array([_value(r[i]) for r in rows[1:] if len(r) > i], dtype=float)
        except ValueError:
            continue
    if not rows[1:]:
        raise PlotInputError(f"{path}: a header but no data rows")
    return cols


def _need(cols, names, path, what):
    for n in names:
        if n in cols:
            return cols[n]
    raise PlotInputError(f"{path}: no {' or '.join(names)} column ({what}); the columns are: "
                         + ", ".join(cols))


def find_runs(target: Path) -> List[Path]:
    if (target / "episodes.csv").is_file():
        return [target / "episodes.csv"]
    found = sorted(target.glob("*/episodes.csv")) + sorted(target.glob("*/*/episodes.csv"))
    if not found:
        raise PlotInputError(f"{target}: no episodes.csv here or one or two folders below: give a run "
                             "folder of `needsbot ...` or a firmware --log-csv file")
    return found


def rolling(x: np.ndarray, w: int) -> np.ndarray:
    if len(x) == 0:
        return x
    w = max(1, min(w, len(x)))
    c = np.cumsum(np.insert(x, 0, 0.0))
    out = np.empty(len(x))
    for i in range(len(x)):
        lo = max(0, i + 1 - w)
        out[i] = (c[i + 1] - c[lo]) / (i + 1 - lo)
    return out


def plot_training(files: List[Path], out: Path, window: int = 10) -> str:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    (a_succ, a_act), (a_dist, a_fall) = axes
    lines = []
    for f in files:
        c = read_csv(f)
        ep = _need(c, ["episode"], f, "episode number")
        label = f.parent.name if len(files) > 1 else None
        succ = _need(c, ["success"], f, "1 when the episode reached the goal")
        a_succ.plot(ep, rolling(succ, window), label=label)
        if "actions" in c:
            act = c["actions"].copy()
            a_act.plot(ep, act, lw=0.6, alpha=0.5, color=a_succ.lines[-1].get_color())
            s = succ > 0.5
            a_act.plot(ep[s], act[s], ".", ms=3, color=a_succ.lines[-1].get_color())
        dist = next((c[k] for k in ("final_distance", "final_x") if k in c), None)
        if dist is not None:
            a_dist.plot(ep, dist, lw=0.8, color=a_succ.lines[-1].get_color())
        falls = c.get("fell")
        if falls is not None:
            a_fall.plot(ep, np.cumsum(falls > 0.5), color=a_succ.lines[-1].get_color())
        n = len(ep)
        last = slice(max(0, n - window), n)
        lines.append(f"{f}: {n} episodes, success {succ.mean():.2f} overall, {succ[last].mean():.2f} in the "
                     f"last {min(window, n)}" + (f", falls {int((falls > 0.5).sum())}" if falls is not None else "")
                     + (f", final distance last {dist[-1]:.3f}" if dist is not None else ""))
    a_succ.set(title=f"success rate (rolling {window})", ylim=(-0.05, 1.05))
    a_act.set(title="actions per episode (dots: successes)")
    a_dist.set(title="final distance / position per episode", xlabel="episode")
    a_fall.set(title="falls (cumulative)", xlabel="episode")
    if len(files) > 1 and len(files) <= 12:
        a_succ.legend(fontsize=7)
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return "\n".join(lines)


def plot_firmware_log(path: Path, out: Path) -> str:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    c = read_csv(path)
    t = _need(c, ["t_s", "time_s"], path, "seconds since start")
    roll = np.degrees(_need(c, ["roll"], path, "roll in rad"))
    pitch = np.degrees(_need(c, ["pitch"], path, "pitch in rad"))
    if "period_us" in c:
        period_ms = c["period_us"] / 1000.0
    else:
        period_ms = _need(c, ["period_ms"], path, "tick period")
    valid = period_ms[np.isfinite(period_ms) & (period_ms > 0)]
    nominal = float(np.median(valid)) if len(valid) else math.nan
    jitter = np.abs(valid - nominal)
    p99 = float(np.percentile(jitter, 99)) if len(valid) else math.nan
    # Ticks noticeably late.  (The firmware's own "overruns" count ticks
    # whose work ended past the deadline, which a period alone cannot show.)
    long_ticks = int((valid > 1.25 * nominal).sum()) if len(valid) else 0
    longest = float(valid.max()) if len(valid) else math.nan
    has_cpu = "cpu_us" in c
    fig, axes = plt.subplots(3 if has_cpu else 2, 1, figsize=(11, 8 if has_cpu else 6), sharex=True)
    axes[0].plot(t, roll, label="roll")
    axes[0].plot(t, pitch, label="pitch")
    axes[0].set(ylabel="deg", title="attitude")
    axes[0].legend()
    if "episode" in c and len(c["episode"]) > 1:
        changes = t[1:][np.diff(c["episode"]) != 0]
        for x in changes:
            axes[0].axvline(x, color="grey", lw=0.5, alpha=0.5)
    axes[1].plot(t, period_ms, lw=0.6)
    axes[1].axhline(nominal, color="k", lw=0.5, ls="--")
    axes[1].set(ylabel="ms", title=f"tick period: median {nominal:.3f} ms, p99 jitter {p99:.3f} ms, "
                                   f"longest {longest:.2f} ms, {long_ticks} long ticks (> 1.25 x median)")
    if has_cpu:
        axes[2].plot(t, c["cpu_us"] / 1000.0, lw=0.6)
        axes[2].set(ylabel="ms", title="CPU time per tick")
    axes[-1].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return (f"{path}: {len(t)} ticks over {t[-1] - t[0]:.2f} s; roll {roll.min():+.1f}..{roll.max():+.1f} deg, "
            f"pitch {pitch.min():+.1f}..{pitch.max():+.1f} deg; period median {nominal:.3f} ms, "
            f"p99 jitter {p99:.3f} ms, longest {longest:.2f} ms, {long_ticks} long ticks (> 1.25 x median)")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="needsbot plot", description=__doc__.split("\n\n")[0],
                                epilog="Input formats: see the module docstring (tools/plot.py).")
    p.add_argument("input", help="a training run folder (episodes.csv), a compare folder, or a firmware log CSV")
    p.add_argument("--out", default=None, help="PNG to write (default: beside the input)")
    p.add_argument("--window", type=int, default=10, help="episodes in the rolling success rate (default 10)")
    return p


def main(argv=None, out=sys.stdout) -> int:
    args = build_parser().parse_args(argv)
    target = Path(args.input)
    try:
        if target.is_dir():
            files = find_runs(target)
            png = Path(args.out) if args.out else target / "plots" / "training.png"
            summary = plot_training(files, png, args.window)
        elif target.is_file():
            with open(target, encoding="utf-8") as f:
                header = f.readline()
            names = [h.strip() for h in header.split(",")]
            if "episode" in names and "success" in names:
                png = Path(args.out) if args.out else target.with_suffix(".png")
                summary = plot_training([target], png, args.window)
            else:
                png = Path(args.out) if args.out else target.with_suffix(".png")
                summary = plot_firmware_log(target, png)
        else:
            raise PlotInputError(f"{target}: no such file or folder")
    except (PlotInputError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(summary, file=out)
    print(f"wrote {png}", file=out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
