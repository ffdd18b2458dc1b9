"""Robots, not a robot (sim/quadruped/robots.py, robots.ini): the randomised
env is still a Gymnasium env, `none` is robot.ini's robot exactly, each
perturbation changes the physics the way it says, draws are reproducible
per seed, a bad robots file is one clear line; the robustness evaluation
prints its table."""
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from needsbot.sim.quadruped.env import OBS_PITCH, OBS_RATE, OBS_ROLL, QuadrupedEnv
from needsbot.sim.quadruped.robots import (DEFAULT_ROBOTS_INI, KEYS, RobotSpec,
                                           RobotsConfigError, read_robots, resolve,
                                           resolve_one)

ROOT = Path(__file__).resolve().parents[2]
POLICY = ROOT / "docs" / "results" / "quadruped" / "runs" / "nl-seed1" / "policy.nlp"


def spec(**values) -> RobotSpec:
    """A robot with fixed values (a number) or ranges (a pair)."""
    return RobotSpec("test", {k: (v if isinstance(v, tuple) else (v, v))
                              for k, v in values.items()})


def run(robots, actions, seed=0, **kw):
    """Observations, infos and joint angles along ``actions`` (targets)."""
    e = QuadrupedEnv(robots=robots, **kw)
    try:
        obs, info = e.reset(seed=seed)
        out = [(obs, info, joints(e))]
        for a in actions:
            obs, _, _, _, info = e.step(a)
            out.append((obs, info, joints(e)))
        return out, e.body.draw
    finally:
        e.close()


def joints(e):
    p = e.body.bullet
    return np.array([p.getJointState(e.body.body_id, j)[0] for j in range(12)])


@pytest.fixture(scope="module")
def rest():
    e = QuadrupedEnv()
    r = np.array(e.robot.rest)
    e.close()
    return r


def test_project_file_parses_and_every_key_has_its_basis():
    rf = read_robots()
    assert "random" in rf.robots and "robustness" in rf.sets
    assert "nominal" in rf.sets["robustness"] and "combined" in rf.sets["robustness"]
    text = DEFAULT_ROBOTS_INI.read_text()
    for key in KEYS:    # every key is documented in the file's header
        assert re.search(rf"^; (\w+, )*{key}\b", text, re.M), key
    assert resolve("none") == [None] and resolve_one(None) is None
    assert [r.name for r in resolve("robustness")] == rf.sets["robustness"]


def test_randomised_env_passes_check_env():
    e = QuadrupedEnv(robots="random")
    try:
        check_env(e, skip_render_check=True)
    finally:
        e.close()


def test_none_equals_nominal_exactly(rest):
    acts = [rest + 0.1 * np.sin(0.7 * k + np.arange(12)) for k in range(12)]
    a, _ = run(None, acts)
    # a robot whose every key is robot.ini's value: no difference at all
    b, _ = run(spec(mass_scale=1.0, com_x_m=0.0, friction_scale=1.0, torque_scale=1.0,
                    speed_scale=1.0, zero_offset_deg=0.0, latency_ms=0.0, imu_tilt_deg=0.0,
                    floor_bump_m=0.0), acts)
    for (oa, ia, ja), (ob, ib, jb) in zip(a, b):
        assert np.array_equal(oa, ob) and ia == ib and np.array_equal(ja, jb)


def _knee_travel(robots, rest, ticks=3):
    """How far the loaded knees get in ``ticks`` 20 ms ticks toward a
    0.4 rad straighter knee, lifting the torso against gravity (rad, mean
    of the four)."""
    tgt = rest.copy()
    tgt[2::3] += 0.4
    out, _ = run(robots, [tgt] * ticks, action_ticks=1)
    return float(np.mean(out[-1][2][2::3] - out[0][2][2::3]))


def test_weaker_and_slower_servos_move_less(rest):
    nominal = _knee_travel(None, rest)
    assert nominal > 0.2
    assert _knee_travel(spec(torque_scale=0.3), rest) < 0.8 * nominal
    assert _knee_travel(spec(speed_scale=0.5), rest) < 0.7 * nominal
    # latency: a whole 20 ms tick later, the first tick moves nothing
    assert _knee_travel(spec(latency_ms=20), rest, ticks=1) < 0.1 * _knee_travel(None, rest, 1)


def test_zero_offset_shifts_the_joints(rest):
    a, _ = run(None, [rest] * 5)
    b, d = run(spec(zero_offset_deg=3.0), [rest] * 5)
    assert d.zero_offset_rad == (math.radians(3.0),) * 12
    shift = np.degrees(b[-1][2] - a[-1][2])
    # the servos hold their pose 3 deg off: the feet on the ground (a
    # closed chain) share it out unevenly, 1.9 .. 4.5 deg measured
    assert abs(np.mean(shift) - 3.0) < 0.3 and np.all(shift > 1.0), shift
    # the controller is told nothing: same commanded targets
    assert np.array_equal(a[-1][0][9:21], b[-1][0][9:21])


def test_dead_band_swallows_small_changes(rest):
    small = rest.copy()
    small[1] += 0.015       # ~10 us of pulse: above robot.ini's 5 us dead band
    a, _ = run(None, [small] * 2, action_ticks=1)
    b, _ = run(spec(deadband_us=20.0), [small] * 2, action_ticks=1)
    assert a[-1][2][1] - a[0][2][1] > 0.005
    assert abs(b[-1][2][1] - b[0][2][1]) < 0.002


def test_mass_centre_and_friction_reach_the_world(rest):
    e = QuadrupedEnv(robots=spec(mass_scale=2.0, com_x_m=0.02, friction_scale=0.5))
    try:
        e.reset(seed=0)
        p, b = e.body.bullet, e.body.body_id
        info = p.getDynamicsInfo(b, -1)
        assert info[0] == pytest.approx(2.0 * e.robot.body_mass_kg)
        assert info[3][0] == pytest.approx(0.02)
        assert p.getDynamicsInfo(b, 2)[1] == pytest.approx(0.5 * e.robot.foot_friction)
        heavy = e.body.truth()[2]
    finally:
        e.close()
    a, _ = run(None, [])
    assert heavy < a[0][1]["z"]     # a heavier torso sags on its servos (0.2 mm)


def test_imu_tilt_noise_and_bias_reach_the_chip(rest):
    a, _ = run(None, [rest] * 3)
    b, _ = run(spec(imu_tilt_deg=3.0), [rest] * 3)
    for i in (OBS_ROLL, OBS_PITCH):
        assert abs(b[-1][0][i] - a[-1][0][i]) == pytest.approx(math.radians(3.0), abs=0.01)
    c, _ = run(spec(imu_noise=0.05), [rest] * 10)
    spread = lambda o: np.std([x[0][OBS_RATE] for x in o[1:]])  # noqa: E731
    assert spread(c) > 5 * spread(a)


def test_bumpy_floor_is_new_per_episode_and_within_its_bounds():
    e = QuadrupedEnv(robots=spec(floor_bump_m=0.01))
    try:
        heights = []
        for seed in (1, 2, 1):
            e.reset(seed=seed)
            p = e.body.bullet
            hs = [p.rayTest([x, y, 1.0], [x, y, -1.0])[0][3][2]
                  for x in np.linspace(0.2, 1.0, 7) for y in (-0.3, 0.0, 0.3)]
            heights.append(np.array(hs))
        assert np.all(np.abs(heights[0]) <= 0.0101) and np.ptp(heights[0]) > 0.005
        assert not np.array_equal(heights[0], heights[1])
        assert np.array_equal(heights[0], heights[2])
    finally:
        e.close()


def test_draws_are_reproducible_per_seed(rest):
    acts = [rest + 0.1] * 5
    a, da = run("random", acts, seed=5)
    b, db = run("random", acts, seed=5)
    c, dc = run("random", acts, seed=6)
    assert da == db and da != dc
    assert all(np.array_equal(x[0], y[0]) for x, y in zip(a, b))
    # per servo keys draw each servo on its own, inside the file's ranges
    assert len(set(da.torque_scale)) == 12
    assert all(0.7 <= k <= 1.05 for k in da.torque_scale)


BAD = [
    ("[robot.a]\nmass = 1\n", "unknown key"),
    ("[robot.a]\nmass_scale = heavy\n", "not a number"),
    ("[robot.a]\nmass_scale = 1.2 1.1\n", "lo > hi"),
    ("[robot.a]\nlike = b\n", "no [robot.b]"),
    ("[robot.a]\nmass_scale = 1\nmass_scale = 2\n", "given twice"),
    ("[robot a]\n", "use [robot.NAME]"),
    ("[robot.a]\nlatency_ms = 500\n", "outside"),
    ("[set.s]\nrobots = a\n", "no [robot.a]"),
]


@pytest.mark.parametrize("text,what", BAD)
def test_bad_robots_file_is_one_clear_line(tmp_path, text, what):
    f = tmp_path / "robots.ini"
    f.write_text("; comment\n" + text)
    with pytest.raises(RobotsConfigError) as e:
        resolve(f"{f}:a")
    msg = str(e.value)
    assert "\n" not in msg and what in msg and "fix" in msg and str(f) in msg
    assert f"{f}:" in msg    # file:line


def test_bad_spec_on_the_command_lines(tmp_path):
    r = subprocess.run([sys.executable, "-m", "needsbot", "train", "quadruped", "--robots",
                        "nosuch", "--out", str(tmp_path / "x")], capture_output=True,
                       text=True)
    assert r.returncode == 2 and "no robot or set 'nosuch'" in r.stderr
    f = tmp_path / "bad.ini"
    f.write_text("[robot.a]\nmass_scale = 9\n")
    r = subprocess.run([sys.executable, "-m", "needsbot", "evaluate", str(POLICY), "--robots",
                        f"{f}:a", "--out", str(tmp_path / "e")], capture_output=True, text=True)
    assert r.returncode == 1
    assert r.stderr.strip().count("\n") == 0 and f"{f}:2" in r.stderr and "fix" in r.stderr


def test_robustness_table(tmp_path):
    from needsbot.trainer.evaluate import format_robustness, robustness
    t = robustness(POLICY, "weak,offsets", episodes=2, out=tmp_path, max_actions=15,
                   progress=False)
    assert [r["robot"] for r in t["rows"]] == ["weak", "offsets"]
    for r in t["rows"]:
        assert r["policy"]["episodes"] == 2 and r["trot"]["episodes"] == 2
    # a seed per episode: a new draw of the offsets each, so episodes differ
    for who in ("policy_episodes", "trot_episodes"):
        d = [p["distance_m"] for p in t["rows"][1][who]]
        assert d[0] != d[1]
    md = (tmp_path / "robustness.md").read_text()
    assert md.strip() == format_robustness(t) and "| weak (" in md
    assert json.loads((tmp_path / "robustness.json").read_text())["rows"][0]["robot"] == "weak"
