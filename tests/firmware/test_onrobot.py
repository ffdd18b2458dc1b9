"""On-robot learning in SITL (needsbot onrobot, trainer/onrobot.py): the
firmware binary, one run per episode ([loop] max_episodes = 1), learning
carried across its restarts by the checkpoint, on a named robot of
robots.ini; the results CSV, resuming, the roll-back of an unrecorded run.
A few very short episodes (--max-actions 30: 2.4 s of walking each)."""
from __future__ import annotations

import csv
from pathlib import Path

import pytest

from needsbot.core.nl import NeedsAgent
from needsbot.trainer import onrobot

ROOT = Path(__file__).resolve().parents[2]
FIRMWARE = ROOT / "build" / "firmware" / "host" / "needsbotd"
POLICY = ROOT / "tests" / "firmware" / "fixtures" / "nl-seed1" / "policy.nlp"


def experiment(tmp_path: Path, *extra: str) -> int:
    assert FIRMWARE.exists(), "build the firmware first: make firmware"
    return onrobot.main(["--policies", str(POLICY), "--robots", "slow", "--max-actions", "30",
                         "--firmware", str(FIRMWARE), "--out", str(tmp_path / "out"),
                         "--work", str(tmp_path / "work"), "--no-progress", *extra])


def rows(tmp_path: Path):
    with open(tmp_path / "out" / "episodes.csv") as f:
        return list(csv.DictReader(f))


def tables(agent: NeedsAgent):
    return [sorted(agent.table_entries(level)) for level in range(agent.levels)]


def test_learning_carries_across_firmware_restarts(tmp_path):
    """Each episode is one firmware run that ends at its episode's end; the
    learning runs resume from the checkpoint the run before saved, and
    the agent's episodes and tables grow from the policy's."""
    assert experiment(tmp_path, "--before", "1", "--episodes", "3", "--after", "1") == 0
    got = rows(tmp_path)
    assert [(r["phase"], r["episode"]) for r in got] == [
        ("before", "0"), ("learn", "0"), ("learn", "1"), ("learn", "2"), ("after", "0")]
    for r in got:
        # the episode limit ended every run (exit 0), after the episode's
        # 30 primitives: the firmware's own bound, not the tick limit
        assert r["fw_exit"] == "0" and r["fw_end"] == "ok", r
        assert r["actions"] == "30" and r["robot"] == "slow" and r["policy"] == "nl-seed1"
        assert abs(float(r["time_s"]) - 30 * 4 / 50) < 1e-9
    learn = [r for r in got if r["phase"] == "learn"]
    assert [r["loaded_from"] for r in learn] == ["policy", "checkpoint", "checkpoint"]
    assert [r["restart_ok"] for r in learn] == ["1", "1", "1"]
    start = NeedsAgent.load(POLICY).episode
    assert [int(r["agent_episode"]) for r in learn] == [start + 1, start + 2, start + 3]
    assert got[0]["loaded_from"] == "policy" and got[-1]["loaded_from"] == "policy"
    # every episode a body of its own seed
    assert len({r["env_seed"] for r in got}) == len(got)
    # what the robot learnt differs from the policy trained in simulation
    ck = tmp_path / "work" / "slow-nl-seed1" / "checkpoint.nlp"
    assert tables(NeedsAgent.load(ck)) != tables(NeedsAgent.load(POLICY))
    # the after phase ran the last checkpoint
    after = tmp_path / "work" / "slow-nl-seed1" / "after.nlp"
    assert after.read_bytes() == ck.read_bytes()
    for name in ("onrobot.png", "report.md", "summary.json"):
        assert (tmp_path / "out" / name).stat().st_size > 0
    assert "| slow | nl-seed1 |" in (tmp_path / "out" / "report.md").read_text()


def test_resume_skips_recorded_episodes_and_rolls_back_an_unrecorded_one(tmp_path):
    """The same command again runs nothing; a learning run whose row was
    lost (killed between the firmware's save and the row) is rolled back
    to the checkpoint the CSV describes and run again, to the same row."""
    assert experiment(tmp_path, "--before", "0", "--episodes", "2", "--after", "0") == 0
    first = rows(tmp_path)
    assert experiment(tmp_path, "--before", "0", "--episodes", "2", "--after", "0") == 0
    assert rows(tmp_path) == first
    # lose the last row: the checkpoint is one episode ahead of the CSV
    path = tmp_path / "out" / "episodes.csv"
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:-1]) + lines[-1][:10])      # and a torn line
    assert experiment(tmp_path, "--before", "0", "--episodes", "2", "--after", "0") == 0
    again = rows(tmp_path)
    assert len(again) == 2
    keep = [c for c in onrobot.COLUMNS if c != "wall_s"]
    assert [[r[c] for c in keep] for r in again] == [[r[c] for c in keep] for r in first]


def test_bad_arguments_refused_in_one_line(tmp_path, capsys):
    assert experiment(tmp_path, "--robots", "nosuch") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nosuch" in err and "fix" in err
    assert experiment(tmp_path, "--exploration-cap", "0.1", "--exploration-floor", "0.3") == 2
    err = capsys.readouterr().err
    assert "--exploration-floor" in err and "fix" in err
    assert not (tmp_path / "out").exists()


def test_env_body_is_the_named_robot():
    """The bridge's body for a robots.ini robot: its servos' physics, drawn
    per seed; robot.ini's own without one."""
    from needsbot.sim.sitl.bridge import EnvBody
    body = EnvBody(robots="combined")
    try:
        assert body.body.draw.torque_scale == (0.85,) * 12
        body.reset(5)
        offsets5 = body.body.draw.zero_offset_rad
        body.reset(6)
        assert body.seed == 6 and body.body.draw.zero_offset_rad != offsets5
        body.reset(5)
        assert body.body.draw.zero_offset_rad == offsets5
    finally:
        body.close()
    plain = EnvBody()
    try:
        assert plain.body.robots is None and plain.body.draw.name == "none"
    finally:
        plain.close()
    with pytest.raises(ValueError, match="nosuch"):
        EnvBody(robots="nosuch")
