"""``needsbot/Quadruped-v0``: the Pi quadruped of shared/robot.ini in PyBullet.

The environment is the robot as its firmware runs it, at the firmware's
50 Hz control rate: the PyBullet body (:mod:`needsbot.sim.quadruped.body`:
physics, servos, the chips' encoding) driven tick by tick by the
firmware's own controller (shared/nl_ctl.h through
:mod:`needsbot.core.ctl`).  Every tick the body's MPU-6050 counts and
VL53L0X millimetres go into the controller, which filters the attitude and
senses as the robot does, and the controller's PCA9685 pulse counts go to
the body's servos.

=================  ============================================================
action             ``Box(12)`` float32: the joint targets (rad, project joint
                   order), what the firmware commands; clamped to robot.ini's
                   limits, then sent on the PCA9685's 4096-step grid through
                   the servo calibration (0.0077 rad steps).  One ``step``
                   holds them for ``action_ticks`` control ticks of 20 ms.
observation        ``Box(23)`` float64, :data:`OBS_FIELDS`: what the
                   controller senses after the step's last tick: roll,
                   pitch (Mahony filter on MPU counts, start-up gyro bias
                   removed), body rates and accelerations (specific force,
                   as the accelerometer measures it), progress along the
                   start heading (from the range and the heading), the 12
                   commanded targets, the heading error (the filter's yaw
                   since the episode start, rad, + = turned left) and the
                   range reading (m, whole mm).  The first 22 values are
                   the C struct ``nl_quad_obs`` (shared/nl_quad.h).
reward             the paper's Q-learning reward: -0.1 per action, +100 per m
                   of progress, -200 for a fall (nl_quad_ql_reward); needs
                   learning ignores it.
episode end        terminated: a fall (the torso's centre below
                   ``fall_ratio`` 0.5 times its standing height) or success
                   (``goal_m`` 1.0 m forward, ground truth); truncated after
                   ``max_actions`` steps.
reset              restores the settled start state (no reloading), then runs
                   the firmware's start-up at the rest pose (``rest_hold_s``
                   settling, ``bias_s`` measuring the gyro bias, one tick that
                   starts the filter): the first observation is the one the
                   firmware's first decision sees; x, y count from there.
=================  ============================================================

Options: IMU noise and bias, range noise, the servo calibration, the
PCA9685's oscillator, the IMU's ranges, the filter's gain and the start-up
lengths (see :class:`QuadrupedEnv`).  DIRECT (no window) by default;
``render_mode="human"`` opens the GUI, ``"rgb_array"`` renders offscreen
with the tiny software renderer.
"""
from __future__ import annotations

import math
from typing import Optional

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from needsbot.core._nl import lib
from needsbot.core.ctl import HOLD, LIMIT, READY, STARTUP, Controller
from needsbot.core.robot import Robot, load_robot
from needsbot.core.servo import DEFAULT_CALIBRATION, OSC_HZ, ServoCalibration
from needsbot.core.task import N_SENSE, PrimitiveSet, Sensing
from needsbot.sim.quadruped.body import QuadrupedBody
from needsbot.sim.quadruped.robots import resolve_one

OBS_FIELDS = ("roll", "pitch", "rate_x", "rate_y", "rate_z", "acc_x", "acc_y", "acc_z",
              "progress") + tuple(f"target_{j}" for j in range(12)) + ("heading", "range")
OBS_ROLL, OBS_PITCH = 0, 1
OBS_RATE = slice(2, 5)
OBS_ACC = slice(5, 8)
OBS_PROGRESS = 8
OBS_TARGETS = slice(9, 21)
OBS_HEADING = 21
OBS_RANGE = 22
assert N_SENSE == OBS_RANGE, "nl_quad_obs no longer matches OBS_FIELDS"


class QuadrupedEnv(gym.Env):
    """The needsbot quadruped; see the module docstring."""

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 25}

    def __init__(self, robot_ini: Optional[str] = None, render_mode: Optional[str] = None,
                 substeps: int = 5, action_ticks: int = 1, max_actions: int = 1000,
                 goal_m: float = 1.0, fall_ratio: float = 0.5,
                 imu_noise: float = 0.0, imu_bias: float = 0.0,
                 range_noise_m: float = 0.0, position_gain: float = 0.2,
                 accel_range_g: int = 4, gyro_range_dps: int = 500,
                 attitude_kp: Optional[float] = None,
                 rest_hold_s: Optional[float] = None, bias_s: Optional[float] = None,
                 servo_calibration: str = str(DEFAULT_CALIBRATION),
                 pca9685_osc_hz: float = OSC_HZ,
                 sensing: Optional[Sensing] = None,
                 primitives: Optional[PrimitiveSet] = None,
                 agent=None, render_size=(160, 120), robots=None,
                 stand_anchors: bool = False, gyro_mean_rate: bool = False,
                 imu_noise_floor: bool = False):
        """
        robot_ini: path of the robot description (default shared/robot.ini).
        render_mode: None (DIRECT), "human" (GUI) or "rgb_array".
        substeps: physics steps per control tick (5 at 50 Hz: dt = 4 ms).
        action_ticks: control ticks one step() holds its targets for.
        max_actions: steps after which an episode is truncated (paper: 1000).
        goal_m: forward distance of success (m).
        fall_ratio: fall below this fraction of the standing torso height.
        imu_noise: std of the Gaussian noise added to every tick's IMU
            sample: rates (rad/s) and accelerations (10x, m/s^2).
        imu_bias: constant bias of the same, drawn once per episode with
            this std.
        range_noise_m: std of the range sensor's noise (m).
        position_gain: PyBullet position-control gain of the servos.
        accel_range_g, gyro_range_dps: the IMU's configured full-scale
            ranges (shared/imu.ini: 4 g, 500 dps).
        attitude_kp: the filter's gain (default NL_ATTITUDE_KP, as the
            firmware's [loop] attitude_kp).
        rest_hold_s, bias_s: the firmware's start-up ([safety] rest_hold_s,
            [loop] bias_s; None: the firmware's defaults, 0.5 s and 1.0 s).
        servo_calibration: the servo calibration INI the counts go through.
        pca9685_osc_hz: the PCA9685 oscillator ([bus] pca9685_osc_hz).
        sensing, primitives: the controller's sensing and primitive set
            (needsbot.core.task; default: the leg set's); the trainer's
            episode loop runs a policy's own through :attr:`controller`.
        agent: a NeedsAgent the controller decides with (nl_ctl_decide);
            None: primitives and targets come from outside.
        render_size: (width, height) of rgb_array frames.
        robots: the robots drawn per episode (a --robots spec string of
            sim/quadruped/robots.ini or a RobotSpec; None / "none":
            robot.ini's robot, unchanged).
        stand_anchors, gyro_mean_rate, imu_noise_floor: the simulator
            options of the heading's work (QuadrupedBody; SIM_OPTIONS), off
            by default: the committed results were made without them.
        """
        super().__init__()
        if render_mode not in (None, "human", "rgb_array"):
            raise ValueError(f"render_mode {render_mode!r}: use None, 'human' or 'rgb_array'")
        if substeps < 1 or action_ticks < 1 or max_actions < 1:
            raise ValueError("substeps, action_ticks and max_actions must be >= 1")
        self.robot: Robot = load_robot(robot_ini)
        self.render_mode = render_mode
        self.action_ticks = int(action_ticks)
        self.max_actions = int(max_actions)
        self.render_size = tuple(render_size)
        self.servo_calibration = str(servo_calibration)
        r = self.robot
        cal = ServoCalibration(servo_calibration)
        self.sensing = sensing if sensing is not None else Sensing(r, "leg")
        self.primitives = primitives if primitives is not None else PrimitiveSet(r, "leg")
        self.controller = Controller(r, cal, self.sensing, self.primitives, agent,
                                     rest_hold_s=rest_hold_s, bias_s=bias_s,
                                     attitude_kp=attitude_kp, accel_range_g=accel_range_g,
                                     gyro_range_dps=gyro_range_dps, osc_hz=pca9685_osc_hz,
                                     episode_actions=self.max_actions)
        self.body = QuadrupedBody(r, cal, render_mode=render_mode, substeps=substeps,
                                  goal_m=goal_m, fall_ratio=fall_ratio, imu_noise=imu_noise,
                                  imu_bias=imu_bias, range_noise_m=range_noise_m,
                                  position_gain=position_gain, accel_range_g=accel_range_g,
                                  gyro_range_dps=gyro_range_dps, osc_hz=pca9685_osc_hz,
                                  robots=resolve_one(robots) if isinstance(robots, str)
                                  else robots, stand_anchors=stand_anchors,
                                  gyro_mean_rate=gyro_mean_rate,
                                  imu_noise_floor=imu_noise_floor)
        self.control_dt = self.body.control_dt
        self.stand_height = self.body.stand_height
        self.fall_height = self.body.fall_height
        body_tick, counts = self.body.tick, self.controller.counts
        sense = self.controller.sense_fn(self.body.raw)

        def tick() -> int:
            """One control tick of the robot: the body with the
            controller's counts, then the controller senses its chips'
            data; returns the controller's status (nl_ctl_sense)."""
            body_tick(counts)
            return sense()

        self.tick = tick
        self._lower = np.array(r.lower)
        self._upper = np.array(r.upper)

        self.action_space = spaces.Box(self._lower.astype(np.float32),
                                       self._upper.astype(np.float32), dtype=np.float32)
        big = np.full(len(OBS_FIELDS), np.inf)
        lo = -big
        hi = big.copy()
        lo[OBS_ROLL] = lo[OBS_PITCH] = -math.pi
        hi[OBS_ROLL] = hi[OBS_PITCH] = math.pi
        lo[OBS_TARGETS] = self._lower
        hi[OBS_TARGETS] = self._upper
        lo[OBS_HEADING], hi[OBS_HEADING] = -math.pi, math.pi
        lo[OBS_RANGE], hi[OBS_RANGE] = 0.0, r.range_max_m
        self.observation_space = spaces.Box(lo, hi, dtype=np.float64)
        self._obs = np.zeros(len(OBS_FIELDS))
        self._actions = 0
        self._time = 0.0
        self._progress = 0.0

    # ---- gym API --------------------------------------------------------
    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        """Restore the settled start state and run the firmware's start-up
        to the first decision's tick."""
        super().reset(seed=seed)
        self.start(seed)
        self._actions = 0
        self._time = 0.0
        self._progress = 0.0
        return self._observe(), self._info(False, False)

    def start(self, seed: Optional[int] = None) -> None:
        """The body at its start state and the controller through its
        start-up, up to the first tick a primitive is due at; distances
        count from there (reset, and the trainer's episode loop)."""
        self.body.reset(seed)
        self.controller.start()
        tick = self.tick
        while tick() in (STARTUP, READY):
            pass
        self.body.set_origin()

    def _observe(self) -> np.ndarray:
        obs = self._obs
        self.controller.observation(obs)
        obs[OBS_RANGE] = self.controller.c.range_mm / 1000.0
        return obs.copy()

    def _info(self, success, fell):
        x, y, z, _, _ = self.body.truth()
        return {"x": x, "y": y, "z": z, "success": success, "fell": fell,
                "progress": self.controller.progress_m, "time": self._time,
                "actions": self._actions}

    def step(self, action):
        ctl = self.controller
        ctl.set_targets(np.asarray(action, dtype=np.float64), self.action_ticks)
        tick = self.tick
        status = tick()
        while status == HOLD:
            status = tick()
        self._actions += 1
        self._time += self.action_ticks * self.control_dt
        x, y, z, fell, success = self.body.truth()
        progress = ctl.progress_m
        reward = lib.nl_quad_ql_reward(progress - self._progress, fell)
        self._progress = progress
        terminated = bool(fell or success)
        truncated = bool(not terminated and status == LIMIT)
        return self._observe(), float(reward), terminated, truncated, self._info(success, fell)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return self.render_frame()

    def render_frame(self, width: Optional[int] = None, height: Optional[int] = None):
        """An RGB frame (H, W, 3 uint8) following the robot."""
        return self.body.render_frame(width or self.render_size[0],
                                      height or self.render_size[1])

    def close(self):
        if getattr(self, "body", None) is not None:
            self.body.close()
            self.body = None

    # ---- helpers for tests / benches -------------------------------------
    def true_attitude(self):
        """(roll, pitch) of the torso from the simulator (rad)."""
        return self.body.attitude()

    @property
    def targets(self) -> np.ndarray:
        """The targets last commanded (rad), within the joint limits."""
        return self.controller.targets
