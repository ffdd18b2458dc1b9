"""needsbot/Quadruped-v0: Gymnasium checker, reset by restoreState, servo
model on the PCA9685's grid, the controller's sensors, task ends."""
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import needsbot.sim.quadruped  # noqa: F401  (registers the env)
from needsbot.sim.quadruped.env import OBS_FIELDS, OBS_PROGRESS, OBS_RANGE, OBS_TARGETS, QuadrupedEnv
from needsbot.core.task import PrimitiveSet, Sensing, read_task_ini, write_task_ini
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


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
    # PyBullet's contacts let the standing robot creep about 0.05 mm per
    # 80 ms step (measured 3.4 mm in 100 steps from the settled state, 5.9
    # mm after the firmware start-up's 1.5 s): under 1 cm in 8 s
    assert abs(info["x"]) < 0.01 and abs(obs[0]) < 0.02 and abs(obs[1]) < 0.02
    # an accelerometer at rest reads +g on its z axis
    assert obs[7] == pytest.approx(9.81, abs=0.05)
    assert obs[OBS_RANGE] > 1.0 and abs(obs[OBS_PROGRESS]) < 0.005


def test_servo_speed_limit(env):
    env.reset(seed=0)
    p, b = env.body.bullet, env.body.body_id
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
    body = env.body
    t = np.array(env.robot.rest)
    t[1] += 0.5 * env.robot.deadband_rad
    env.step(t)
    assert body.servo_commands[1] == env.robot.rest[1]  # below the dead band: ignored
    t[1] += env.robot.deadband_rad
    env.step(t)
    # the servo is sent the PCA9685 step nearest the target
    sent = body.calibration.angles(body.grid, list(env.controller.counts))[1]
    assert body.servo_commands[1] == sent and abs(sent - t[1]) < 0.0039


def test_pwm_quantization_grid():
    """Targets reach the servos on the PCA9685's grid: 25 MHz / 50 Hz ->
    prescale 121, one step 1e6 * 122 / 25e6 = 4.88 us = 0.00767 rad at
    636.6 us/rad; the nearest step, and the same for every target within
    half a step; never beyond the limits."""
    from needsbot.core.robot import load_robot
    from needsbot.core.servo import PwmGrid, ServoCalibration
    robot = load_robot()
    cal = ServoCalibration(ROOT / "shared" / "servo_calibration.ini")
    grid = PwmGrid(frame_hz=robot.control_hz)
    assert grid.prescale == 121
    step = 1e6 * 122 / 25e6 / 636.6
    rest = list(robot.rest)

    def sent(j, q):
        t = list(rest)
        t[j] = q
        return cal.angles(grid, cal.counts(grid, robot, t))[j]
    qs = np.linspace(0.0, 0.5, 997)
    out = np.array([sent(1, q) for q in qs])
    assert np.max(np.abs(out - qs)) <= 0.5 * step + 1e-12
    levels = np.unique(np.round(out, 12))
    assert np.allclose(np.diff(levels), step, rtol=1e-9)
    # mirrored servos (direction -1) and the limits: never beyond them
    assert sent(3, 10.0) <= robot.upper[3] + 0.5 * step
    assert sent(3, float("nan")) == pytest.approx(robot.rest[3], abs=0.5 * step)


def test_firmware_sensors_track_the_true_attitude():
    """The firmware's filter (shared/nl_imu.c on simulated MPU counts)
    against the simulator's attitude while the robot rocks: close, not
    equal (the filter lags and takes accelerations for tilt a little)."""
    e = QuadrupedEnv(action_ticks=1)
    try:
        obs, _ = e.reset(seed=0)
        rest = np.array(e.robot.rest)
        err = []
        for k in range(300):
            t = rest.copy()
            t[[0, 6]] += 0.25 * math.sin(k * 0.08)      # left abductions
            t[[3, 9]] += 0.25 * math.sin(k * 0.08)      # right: the body rolls
            obs, *_ = e.step(t)
            roll, pitch = e.true_attitude()
            err.append((obs[0] - roll, obs[1] - pitch))
        err = np.array(err)
        rms = np.sqrt(np.mean(err ** 2, axis=0))
        assert np.all(rms < 0.03), rms
        assert np.any(np.abs(err) > 1e-5)           # it is the filter, not the truth
    finally:
        e.close()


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
        p = e.body.bullet
        p.resetBasePositionAndOrientation(e.body.body_id, [0.0, 0.0, 0.6 * e.fall_height],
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
    e = QuadrupedEnv(action_ticks=ps.ticks)
    try:
        e.reset(seed=0)
        t = np.array(e.robot.rest)
        for i in range(40):
            t = ps.apply((2, 5, 3, 4)[i % 4], t)
            obs, r, term, trunc, info = e.step(t)
        assert not info["fell"] and info["x"] > 0.2
    finally:
        e.close()


def test_gait_primitives_trot_and_steer():
    """The gait set through the controller (targets moved every tick): its
    trot walks forward, its turns turn the way they say (the heading the
    controller senses and the body's sideways path agree in sign)."""
    from needsbot.core.ctl import HOLD
    from needsbot.core.robot import load_robot
    gait = PrimitiveSet(load_robot(), "gait")
    assert gait.count == 3 and gait.ticks == 8
    assert [gait.primitive_name(i) for i in range(3)] == ["trot", "left", "right"]
    results = {}
    for prim in range(3):
        e = QuadrupedEnv(sensing=Sensing(load_robot(), "gait"), primitives=gait,
                         action_ticks=gait.ticks, stand_anchors=True, gyro_mean_rate=True)
        try:
            e.start(0)
            ctl = e.controller
            for _ in range(20):
                ctl.apply(prim)
                while e.tick() == HOLD:
                    pass
            x, y, _, fell, _ = e.body.truth()
            results[prim] = (x, ctl.c.heading, y, fell)
        finally:
            e.close()
    (x0, h0, _, f0), (_, hl, yl, fl), (_, hr, yr, fr) = (results[i] for i in range(3))
    assert not (f0 or fl or fr)
    assert x0 > 0.4, results            # 20 half-cycles of 0.06 m strides
    assert abs(h0) < 0.1, results
    assert hl > 0.2 and yl > 0.02, results    # + yaw: turned left, y > 0
    assert hr < -0.2 and yr < -0.02, results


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
    from needsbot.sim.quadruped.gaits import Trot
    e = QuadrupedEnv()
    try:
        trot = Trot(e.robot, freq_hz=3.0, stride_m=0.06, lift_m=0.025)
        e.reset(seed=0)
        for n in range(100):  # 2 s
            obs, r, term, trunc, info = e.step(trot.targets(n * e.control_dt))
        assert not info["fell"] and info["x"] > 0.2 and abs(info["y"]) < 0.1 * info["x"] + 0.02
        assert obs[OBS_PROGRESS] == pytest.approx(info["x"], abs=0.03)  # range sensor agrees
    finally:
        e.close()


def test_bad_sensor_options_refused():
    with pytest.raises(ValueError, match="bias_s -1.0"):
        QuadrupedEnv(bias_s=-1.0)
    with pytest.raises(ValueError, match="accel_range_g 3"):
        QuadrupedEnv(accel_range_g=3)
    with pytest.raises(ValueError, match="gyro_range_dps 400"):
        QuadrupedEnv(gyro_range_dps=400)
    with pytest.raises(ValueError, match="attitude_kp -1.0"):
        QuadrupedEnv(attitude_kp=-1.0)


def test_bad_servo_calibration_named(tmp_path):
    """The env reads its calibration with the firmware's rules (the key
    table's own errors: tests/core/test_servo.py)."""
    with pytest.raises(FileNotFoundError, match="servo calibration not found; fix"):
        QuadrupedEnv(servo_calibration=str(tmp_path / "missing.ini"))
    bad = tmp_path / "cal.ini"
    bad.write_text((ROOT / "shared" / "servo_calibration.ini").read_text()
                   .replace("min_us = 600\n", "", 1))
    with pytest.raises(ValueError, match=r"\[servo.fl_abd\] min_us: key missing"):
        QuadrupedEnv(servo_calibration=str(bad))


def test_heading_follows_the_true_yaw():
    """The controller's heading (the Mahony filter's yaw since the episode
    start, from the simulated MPU's counts) tracks the body's true yaw
    while a leg-primitive trot turns it, and the standing robot does not
    creep round (which the start-up gyro bias would take for the sensor's
    bias: before the feet's friction anchors and the tick-mean gyro the
    heading was 0.19 rad off after 7 s).  Both are opt-in simulator options
    (off by default: the committed results were made without them)."""
    from needsbot.sim.quadruped.env import OBS_HEADING
    env = QuadrupedEnv(action_ticks=4,   # the leg set's 80 ms primitives
                       stand_anchors=True, gyro_mean_rate=True)
    obs, info = env.reset(seed=0)
    c = env.controller.c
    assert max(abs(v) for v in c.startup_bias) < 1e-3
    p, b = env.body.bullet, env.body.body_id

    def yaw():
        return p.getEulerFromQuaternion(p.getBasePositionAndOrientation(b)[1])[2]

    yaw0 = yaw()
    turned = err = 0.0
    prims = env.primitives
    for k in range(60):
        for prim in (6, 7):   # the diagonal pairs in turn: a trot
            obs, _, term, trunc, info = env.step(prims.apply(prim, env.targets))
            true = yaw() - yaw0
            turned = max(turned, abs(true))
            err = max(err, abs(obs[OBS_HEADING] - true))
            if term or trunc:
                break
        if term or trunc:
            break
    env.close()
    assert turned > 0.05, "the trot did not turn: the test would show nothing"
    assert err < 0.02, f"heading off the true yaw by {err:.3f} rad"


def test_sim_options_off_by_default_as_before():
    """The heading's simulator options are off by default, and with them off
    an episode is the one the committed results were made on: the URDF has
    no friction anchors, the gyro is the instantaneous rate and no chip
    noise is drawn (the same counts as with imu_noise 0 before).  Each
    option on changes the episode's IMU samples."""
    from needsbot.sim.quadruped import SIM_OPTIONS
    from needsbot.sim.quadruped.urdf import urdf_text
    from needsbot.core.robot import load_robot
    assert "friction_anchor" not in urdf_text(load_robot())
    assert "friction_anchor" in urdf_text(load_robot(), friction_anchor=True)

    def samples(**opt):
        env = QuadrupedEnv(action_ticks=4, **opt)
        assert all(getattr(env.body, k) == bool(opt.get(k, False)) for k in SIM_OPTIONS)
        env.reset(seed=3)
        out = []
        for prim in (6, 7, 6, 7):
            env.step(env.primitives.apply(prim, env.targets))
            out.append(tuple(env.body.raw.imu))
        env.close()
        return out

    base = samples()
    assert samples(**{k: False for k in SIM_OPTIONS}) == base
    for k in SIM_OPTIONS:
        assert samples(**{k: True}) != base, k
