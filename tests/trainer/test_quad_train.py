"""trainer quadruped / evaluate / compare quadruped: short smoke runs per
learner and primitive set, resume, evaluation of a saved policy."""
import csv
import json

import pytest

from needsbot.trainer import quadruped as tq
from needsbot.cli import main as needsbot_main
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("algo", ["nl", "ql"])
@pytest.mark.parametrize("prims", ["leg", "paper", "gait"])
def test_training_smoke(tmp_path, algo, prims):
    out = tmp_path / f"{algo}-{prims}"
    rc = needsbot_main(["train", "quadruped", "--algo", algo, "--primitives", prims, "--episodes", "3",
                       "--max-actions", "40", "--seed", "1", "--out", str(out),
                       "--no-progress", "--no-plot"])
    assert rc == 0
    rows = _rows(out / "episodes.csv")
    assert len(rows) == 3
    assert set(tq.COLUMNS) == set(rows[0])
    for r in rows:
        assert 1 <= int(r["actions"]) <= 40
        assert abs(float(r["basic_share"]) + float(r["growth_share"]) - 1) < 1e-9
    summary = json.loads((out / "summary.json").read_text())
    assert summary["primitive_set"] == prims and summary["complete"]
    assert summary["primitive_count"] == {"leg": 8, "paper": 3 ** 12, "gait": 3}[prims]
    assert summary["results"]["episodes"] == 3
    assert (out / "policy.nlp").stat().st_size > 0
    ini = (out / "policy.ini").read_text()
    assert "[sense]" in ini and "[primitives]" in ini


def test_same_seed_same_bytes(tmp_path):
    args = ["train", "quadruped", "--episodes", "2", "--max-actions", "30", "--seed", "4",
            "--no-progress", "--no-plot"]
    needsbot_main(args + ["--out", str(tmp_path / "a")])
    needsbot_main(args + ["--out", str(tmp_path / "b")])
    assert (tmp_path / "a" / "episodes.csv").read_bytes() == \
        (tmp_path / "b" / "episodes.csv").read_bytes()


def test_interrupt_and_resume(tmp_path):
    """A stop in the middle of episode 2 drops that episode; --resume then
    writes what an uninterrupted run writes (tests/trainer/test_sigint_resume.py
    does this with real SIGINTs)."""
    s = tq.default_settings(episodes=4, max_actions=30, seed=2)
    tq.train(s, tmp_path / "ref", progress=False, plot=False)
    out = tmp_path / "run"
    calls = {"n": 0}

    def stop():  # "Ctrl-C" in the middle of episode 2
        calls["n"] += 1
        return calls["n"] > 45

    summary = tq.train(s, out, progress=False, plot=False, stop_flag=stop)
    assert not summary["complete"]
    rows = _rows(out / "episodes.csv")
    assert len(rows) == 1 and rows[-1]["interrupted"] == "0"
    rc = needsbot_main(["train", "quadruped", "--resume", str(out), "--no-progress", "--no-plot"])
    assert rc == 0
    rows = _rows(out / "episodes.csv")
    assert [int(r["episode"]) for r in rows] == list(range(4))
    assert json.loads((out / "summary.json").read_text())["complete"]
    for f in ("policy.nlp", "episodes.csv"):
        assert (out / f).read_bytes() == (tmp_path / "ref" / f).read_bytes(), f


def test_resume_after_a_kill_between_the_two_checkpoint_files(tmp_path):
    """A kill after episodes.csv, before policy.nlp: --resume cuts the rows
    back to the policy's episodes and recomputes the rest to the same bytes."""
    s = tq.default_settings(episodes=3, max_actions=20, seed=5)
    tq.train(s, tmp_path / "ref", progress=False, plot=False)
    out = tmp_path / "run"
    calls = {"n": 0}

    def stop():  # stop in episode 1: policy.nlp holds 1 episode
        calls["n"] += 1
        return calls["n"] > 25

    tq.train(s, out, progress=False, plot=False, stop_flag=stop)
    assert len(_rows(out / "episodes.csv")) == 1
    ref_rows = (tmp_path / "ref" / "episodes.csv").read_text().splitlines(keepends=True)
    (out / "episodes.csv").write_text("".join(ref_rows[:3]))     # 2 rows: ahead of policy.nlp
    assert needsbot_main(["train", "quadruped", "--resume", str(out), "--no-progress",
                          "--no-plot"]) == 0
    for f in ("policy.nlp", "episodes.csv"):
        assert (out / f).read_bytes() == (tmp_path / "ref" / f).read_bytes(), f


def test_bad_option_named(capsys):
    with pytest.raises(SystemExit) as e:
        needsbot_main(["train", "quadruped", "--roll-bins", "0", "--out", "x"])
    assert e.value.code == 2
    assert "roll_bins" in capsys.readouterr().err


def test_evaluate_saved_policy(tmp_path):
    out = tmp_path / "run"
    assert needsbot_main(["train", "quadruped", "--episodes", "3", "--max-actions", "60", "--seed", "0",
                         "--out", str(out), "--no-progress", "--no-plot"]) == 0
    rc = needsbot_main(["evaluate", str(out / "policy.nlp"), "--episodes", "2",
                       "--max-actions", "60", "--gif-frames", "5", "--no-progress"])
    assert rc == 0
    ev = json.loads((out / "eval" / "evaluation.json").read_text())
    assert ev["episodes"] == 2 and len(ev["per_episode"]) == 2
    for key in ("speed_m_s", "drift_mm_per_175mm", "roll_amp_deg", "pitch_amp_deg", "gait_hz"):
        assert key in ev
    assert ev["falls"] == sum(p["fell"] for p in ev["per_episode"])
    assert (out / "eval" / "trajectory.png").stat().st_size > 1000
    assert (out / "eval" / "gait.gif").stat().st_size > 1000


def test_evaluate_corrupt_policy(tmp_path, capsys):
    out = tmp_path / "run"
    needsbot_main(["train", "quadruped", "--episodes", "1", "--max-actions", "10", "--out", str(out),
                  "--no-progress", "--no-plot"])
    data = bytearray((out / "policy.nlp").read_bytes())
    data[-5] ^= 0xFF
    (out / "policy.nlp").write_bytes(bytes(data))
    rc = needsbot_main(["evaluate", str(out / "policy.nlp"), "--episodes", "1", "--no-progress"])
    assert rc == 1
    assert "policy" in capsys.readouterr().err


def test_compare_smoke(tmp_path):
    out = tmp_path / "cmp"
    rc = needsbot_main(["compare", "quadruped", "--seeds", "2", "--jobs", "1", "--episodes", "2",
                       "--max-actions", "25", "--eval-episodes", "1", "--out", str(out),
                       "--no-progress"])
    assert rc == 0
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["learners"]) == {"nl", "ql"}
    assert summary["seeds_done"] == 2
    assert len(summary["learners"]["nl"]["falls_per_seed"]) == 2
    assert summary["trot"]["episodes"] == 1
    for f in ("fig8a_actions.png", "fig8b_distance.png", "fig8c_falls.png", "report.md",
              "gait.gif"):
        assert (out / f).stat().st_size > 100, f
    assert "open-loop trot" in (out / "report.md").read_text()
    # the same command again reuses the finished runs
    mtime = (out / "runs" / "nl-seed0" / "policy.nlp").stat().st_mtime_ns
    assert needsbot_main(["compare", "quadruped", "--seeds", "2", "--jobs", "1", "--episodes",
                         "2", "--max-actions", "25", "--eval-episodes", "1", "--out", str(out),
                         "--no-progress", "--no-gif"]) == 0
    assert (out / "runs" / "nl-seed0" / "policy.nlp").stat().st_mtime_ns == mtime


def test_compare_eval_robots(tmp_path):
    """--eval-robots: each run also evaluated on the named robot (its
    eval-NAME/ folder), the report's per-robot falls, and the learners'
    paired difference of falls per seed (NL minus QL), checked against the
    runs' own evaluation files."""
    out = tmp_path / "cmp"
    assert needsbot_main(["compare", "quadruped", "--seeds", "2", "--jobs", "1", "--episodes",
                          "2", "--max-actions", "12", "--eval-episodes", "1", "--eval-robots",
                          "bumpy", "--out", str(out), "--no-progress", "--no-gif"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    bumpy = summary["eval_robots"]["bumpy"]
    falls = {}
    for algo in ("nl", "ql"):
        for seed in (0, 1):
            ev = json.loads((out / "runs" / f"{algo}-seed{seed}" / "eval-bumpy" /
                             "evaluation.json").read_text())
            assert ev["episodes"] == 1
            falls[algo, seed] = ev["falls"]
        assert bumpy["learners"][algo]["falls_per_seed"] == [falls[algo, 0], falls[algo, 1]]
        assert bumpy["learners"][algo]["episodes"] == 2
    d = [falls["nl", s] - falls["ql", s] for s in (0, 1)]
    assert bumpy["falls_nl_minus_ql"]["mean"] == sum(d) / 2
    assert bumpy["falls_nl_minus_ql"]["seeds"] == 2
    assert "on the robot `bumpy`" in (out / "report.md").read_text()


def test_compare_bad_eval_robot_refused_before_training(tmp_path, capsys):
    """A robot name robots.ini does not have is one line naming the option
    and the fix, before any run trains (nothing written)."""
    out = tmp_path / "cmp"
    with pytest.raises(SystemExit) as e:
        needsbot_main(["compare", "quadruped", "--seeds", "1", "--episodes", "1",
                       "--eval-robots", "bumpy,nosuch", "--out", str(out), "--no-progress"])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "--eval-robots nosuch" in err and "fix:" in err and "bumpy" in err
    assert not out.exists()


def test_evaluate_summary_says_when_a_policy_does_not_walk_forward():
    from needsbot.trainer.evaluate import format_summary
    keys = ("speed_m_s", "drift_mm_per_175mm", "final_lateral_pct", "roll_amp_deg",
            "pitch_amp_deg", "height_swing_mm", "gait_hz")
    base = {"policy": "p.nlp", "algo": "nl", "primitive_set": "leg", "episodes": 2,
            "successes": 0, "falls": 0}
    walking = dict(base, **{k: {"mean": 0.1, "n": 2} for k in keys})
    backward = dict(walking, speed_m_s={"mean": -0.019, "n": 2})
    assert "note:" not in format_summary(walking)
    text = format_summary(backward)
    assert "does not walk forward" in text and "-0.019" in text and "TRAIN_SEED=N" in text


def test_bad_servo_calibration_named(tmp_path, capsys):
    """--servo-calibration is read with the firmware's rules; a bad file is
    refused before anything runs, naming the option, the file and the key."""
    from needsbot.trainer.quadruped import default_settings, validate_settings
    with pytest.raises(ValueError, match="--servo-calibration .*not found; fix"):
        validate_settings(default_settings(servo_calibration="/nonexistent/cal.ini"))
    good = (tq.calibration_path("default"))
    bad = tmp_path / "cal.ini"
    bad.write_text(open(good).read().replace("max_us = 2400\n", "", 1))
    with pytest.raises(ValueError, match=r"\[servo.fl_abd\] max_us: key missing"):
        validate_settings(default_settings(servo_calibration=str(bad)))
    validate_settings(default_settings(servo_calibration=good))
    validate_settings(default_settings())
    # the simulator's ground-truth sensor modes are gone
    with pytest.raises(SystemExit):
        needsbot_main(["train", "quadruped", "--sensors", "ideal", "--out", str(tmp_path)])
    assert "--sensors" in capsys.readouterr().err


def test_heading_defaults_and_old_policies_as_trained(tmp_path):
    """The leg set senses the heading only when asked (--heading-bins 3),
    the gait set (the default) always; each run says so in policy.ini and
    settings.json, as it does the simulator options (on by default,
    --no-stand-anchors etc. turn them off).  A policy.ini from before the
    heading has no heading keys nor simulator options and reads with them
    off (its keys as trained)."""
    from needsbot.core.robot import load_robot
    from needsbot.core.task import read_task_ini
    from needsbot.sim.quadruped import SIM_OPTIONS
    plain, out, gait = tmp_path / "plain", tmp_path / "run", tmp_path / "gait"
    off = ["--no-stand-anchors", "--no-gyro-mean-rate", "--no-imu-noise-floor"]
    short = ["--episodes", "1", "--max-actions", "20", "--seed", "0", "--no-progress",
             "--no-plot"]
    assert needsbot_main(["train", "quadruped", *short, "--primitives", "leg", *off,
                          "--out", str(plain)]) == 0
    sensing_plain, _, extra = read_task_ini(plain / "policy.ini", load_robot())
    assert sensing_plain.c.heading_bins == 1 and sensing_plain.c.heading_limit_rad == 0.0
    assert tq.sim_options_ini(extra["trainer"]) == {k: False for k in SIM_OPTIONS}
    settings = json.loads((plain / "settings.json").read_text())
    assert settings["heading_bins"] is None and not any(settings[k] for k in SIM_OPTIONS)
    assert needsbot_main(["train", "quadruped", *short, "--primitives", "leg",
                          "--heading-bins", "3", "--out", str(out)]) == 0
    sensing, _, extra = read_task_ini(out / "policy.ini", load_robot())
    assert sensing.c.heading_bins == 3
    assert tq.sim_options_ini(extra["trainer"]) == {k: True for k in SIM_OPTIONS}
    settings = json.loads((out / "settings.json").read_text())
    assert settings["heading_bins"] == 3 and all(settings[k] for k in SIM_OPTIONS)
    assert settings["robots"] == "random"
    assert needsbot_main(["train", "quadruped", *short, "--out", str(gait)]) == 0
    sensing_gait, prims_gait, extra = read_task_ini(gait / "policy.ini", load_robot())
    assert prims_gait.name == "gait" and extra["trainer"]["robots"] == "random"
    assert sensing_gait.c.heading_bins == 5 and sensing_gait.c.heading_limit_rad == 0.3
    assert tq.sim_options_ini(extra["trainer"]) == {k: True for k in SIM_OPTIONS}
    old = ROOT / "docs" / "results" / "quadruped" / "runs" / "nl-seed1" / "policy.ini"
    assert "heading" not in old.read_text()
    sensing_old, _, extra = read_task_ini(old, load_robot())
    assert sensing_old.c.heading_bins == 1 and sensing_old.c.heading_limit_rad == 0.0
    assert tq.sim_options_ini(extra["trainer"]) == {k: False for k in SIM_OPTIONS}
    assert sensing.key_count == 3 * sensing_old.key_count
    assert sensing_plain.key_count == sensing_old.key_count
