"""needsbot/Quadruped-v0: Gymnasium checker, reset by restoreState, servo
model, sensors, task ends."""
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import sim.quadruped  # noqa: F401  (registers the env)
from sim.quadruped.env import OBS_FIELDS, OBS_PROGRESS, OBS_RANGE, OBS_TARGETS, QuadrupedEnv
from sim.quadruped.task import PrimitiveSet, Sensing, read_task_ini, write_task_ini


@pytest.fixture(scope="module")
def env():
    e = QuadrupedEnv()
    yield e
    e.close()


def test_env_checker():
    e = gym.make("needsbot/Quadruped-v0")
    try:
        # render modes are checked separately (GUI needs a display)
        check_env(e.unwrapped, skip_render_check=True)
    finally:
        e.close()


def test_reset_restores_state(env):
    o1, i1 = env.reset(seed=3)
    for _ in range(20):
        env.step(np.array(env.robot.rest) + 0.2)
    o2, i2 = env.reset(seed=3)
    assert np.array_equal(o1, o2)
    assert i1 == i2
    a = [env.step(env.robot.rest)[0] for _ in range(5)]
    env.reset(seed=3)
    b = [env.step(env.robot.rest)[0] for _ in range(5)]
    assert all(np.array_equal(x, y) for x, y in zip(a, b))


def test_stands_still(env):
    obs, info = env.reset(seed=0)
    assert info["z"] == pytest.approx(env.stand_height, abs=0.01)
    for _ in range(100):
        obs, r, term, trunc, info = env.step(env.robot.rest)
    assert not term
    assert abs(info["x"]) < 0.005 and abs(obs[0]) < 0.02 and abs(obs[1]) < 0.02
    # an accelerometer at rest reads +g on its z axis
    assert obs[7] == pytest.approx(9.81, abs=0.05)
    assert obs[OBS_RANGE] > 1.0 and abs(obs[OBS_PROGRESS]) < 0.005


def test_servo_speed_limit(env):
    env.reset(seed=0)
    p, b = env.bullet, env.body_id
    hip = 1
    start = p.getJointState(b, hip)[0]
    t = np.array(env.robot.rest)
    t[hip] = env.robot.upper[hip]
    env.step(t)  # one 20 ms tick
    moved = abs(p.getJointState(b, hip)[0] - start)
    limit = env.robot.c.speed_rad_s[hip] * env.control_dt
    assert 0.2 * limit < moved <= limit * 1.05


def test_deadband(env):
    env.reset(seed=0)
    t = np.array(env.robot.rest)
    t[1] += 0.5 * env.robot.deadband_rad
    env.step(t)
    assert env._servo_cmd[1] == env.robot.rest[1]  # below the dead band: ignored
    t[1] += env.robot.deadband_rad
    env.step(t)
    assert env._servo_cmd[1] == t[1]


def test_targets_clamped_and_observed(env):
    env.reset(seed=0)
    obs, *_ = env.step(np.full(12, 10.0))
    assert np.allclose(obs[OBS_TARGETS], env.robot.upper)


def test_fall_terminates():
    """A torso below fall_ratio * standing height ends the episode as a fall
    (the robot is put on its back, as after a roll-over)."""
    e = QuadrupedEnv(max_actions=400)
    try:
        e.reset(seed=0)
        p = e.bullet
        p.resetBasePositionAndOrientation(e.body_id, [0.0, 0.0, 0.6 * e.fall_height],
                                          p.getQuaternionFromEuler([math.pi, 0, 0]))
        obs, r, term, trunc, info = e.step(e.robot.rest)
        assert term and info["fell"] and not info["success"]
        assert r < -150  # the -200 fall reward
        assert e.fall_height == pytest.approx(0.5 * e.stand_height)
    finally:
        e.close()


def test_truncation():
    e = QuadrupedEnv(max_actions=3)
    try:
        e.reset(seed=0)
        out = [e.step(e.robot.rest) for _ in range(3)]
        assert [o[3] for o in out] == [False, False, True]
    finally:
        e.close()


def test_rgb_render():
    e = QuadrupedEnv(render_mode="rgb_array", render_size=(64, 48))
    try:
        e.reset(seed=0)
        img = e.render()
        assert img.shape == (48, 64, 3) and img.dtype == np.uint8 and img.std() > 5
    finally:
        e.close()


def test_imu_noise_seeded():
    e = QuadrupedEnv(imu_noise=0.01)
    try:
        a, _ = e.reset(seed=5)
        b, _ = e.reset(seed=5)
        c, _ = e.reset(seed=6)
        assert np.array_equal(a, b) and not np.array_equal(a, c)
    finally:
        e.close()


def test_sensing_from_obs(env):
    s = Sensing(env.robot, "leg")
    obs, _ = env.reset(seed=0)
    x, key = s.sense(obs)
    assert x[0] > 0.9 and x[1] == 0.0
    tilted = obs.copy()
    tilted[0] = 0.25
    x2, key2 = s.sense(tilted)
    assert x2[0] < x[0] and key2 != key
    moved = obs.copy()
    moved[OBS_PROGRESS] = 0.5
    assert s.sense(moved)[0][1] == pytest.approx(0.75)


def test_leg_primitives_walk(env):
    """An open-loop crawl made of the leg set's steps walks forward."""
    ps = PrimitiveSet(env.robot, "leg")
    e = QuadrupedEnv(action_ticks=ps.ticks, progress_source="truth")
    try:
        e.reset(seed=0)
        t = np.array(e.robot.rest)
        for i in range(40):
            t = ps.apply((2, 5, 3, 4)[i % 4], t)
            obs, r, term, trunc, info = e.step(t)
        assert not info["fell"] and info["x"] > 0.2
    finally:
        e.close()


def test_task_ini_round_trip(env, tmp_path):
    s = Sensing(env.robot, "paper", {"roll_bins": 5})
    p = PrimitiveSet(env.robot, "paper", {"step_rad": 0.05})
    write_task_ini(tmp_path / "policy.ini", s, p, {"trainer": {"algo": "nl"}})
    s2, p2, extra = read_task_ini(tmp_path / "policy.ini", env.robot)
    assert s2.settings() == s.settings() and p2.settings() == p.settings()
    assert p2.name == "paper" and p2.count == 3 ** 12 and extra["trainer"]["algo"] == "nl"
    (tmp_path / "bad.ini").write_text("[primitives]\nset = 1\nstrid_m = 0.1\n")
    with pytest.raises(ValueError, match="unknown key 'strid_m' in \\[primitives\\]"):
        read_task_ini(tmp_path / "bad.ini", env.robot)


def test_open_loop_trot_walks():
    """The hand-made reference trot walks: the model can walk at all."""
    from sim.quadruped.gaits import Trot
    e = QuadrupedEnv(progress_source="truth")
    try:
        trot = Trot(e.robot, freq_hz=3.0, stride_m=0.06, lift_m=0.025)
        e.reset(seed=0)
        for n in range(100):  # 2 s
            obs, r, term, trunc, info = e.step(trot.targets(n * e.control_dt))
        assert not info["fell"] and info["x"] > 0.2 and abs(info["y"]) < 0.1 * info["x"] + 0.02
        assert obs[OBS_PROGRESS] == pytest.approx(info["x"], abs=0.03)  # range sensor agrees
    finally:
        e.close()
