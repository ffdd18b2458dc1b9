"""The robot's body in PyBullet: physics, servos and the chips' encoding.

:class:`QuadrupedBody` is everything of the robot that is not its
controller (shared/nl_ctl.h, the firmware's, run by the trainer, the
Gymnasium env and the firmware itself in SITL).  One :meth:`tick` is one
20 ms control tick:

* **servos** in: the PCA9685's pulse counts by channel, as the controller
  (or, in SITL, the firmware) wrote them.  Each servo goes to the angle its
  count stands for through the servo calibration (shared/nl_servo.h, the
  firmware's file and arithmetic), unless that differs from its current
  command by less than the dead band; it moves toward its command no faster
  than ``speed_rad_s`` and with no more than ``stall_torque_nm`` (PyBullet
  position control with a velocity and force limit); a channel without
  pulse keeps its command (sim/native/sim_servo.c).
* **physics**: ``substeps`` PyBullet steps.
* **chips** out (:attr:`raw`, an ``nl_ctl_raw``): the IMU's specific force
  and body rate as MPU-6050 counts at the configured ranges
  (sim/native/sim_imu.c; optional Gaussian noise and a per-episode bias),
  and the forward range to a wall ``goal_m + 0.5`` m ahead in whole
  millimetres as the VL53L0X reports it (optional noise).

**Robots** (``robots``, a :class:`~needsbot.sim.quadruped.robots.RobotSpec`
of sim/quadruped/robots.ini; None: robot.ini's robot exactly): every
:meth:`reset` draws a robot from a seed derived from the episode's and
builds it: the torso's mass and centre of mass, the feet's friction and
an uneven floor (a PyBullet heightfield, new per episode) rebuild the
world; per servo stall torque, speed, dead band and zero offset (the joint
sits ``offset`` off every commanded angle), the actuation latency (a new
command reaches the servos whole physics steps later), the IMU's noise,
bias and mounting tilt (the sample is taken in the tilted chip frame)
change the tick.  What the controller is told (the calibration, the
chips' encoding) stays as it is.

It also judges the task by ground truth, which the robot cannot know:
:meth:`truth` gives the distance from the origin (:meth:`set_origin`), a
**fall** (the torso's centre below ``fall_ratio`` times its standing
height, 0.5 * 0.119 m = 0.059 m: sagging onto folded legs or lying on its
side, half its width is 0.05 m) and **success** (``goal_m`` forward
without a fall).

:meth:`reset` restores a saved PyBullet state (no reloading): the robot
standing settled at its rest pose at the origin.
"""
from __future__ import annotations

import functools
import math
import tempfile
from typing import Optional, Tuple

import numpy as np

from needsbot.core.imu import sensitivities
from needsbot.core.mpu import GRAVITY as STANDARD_G   # 1 g (the chips' unit): NL_IMU_G
from needsbot.core.robot import Robot
from needsbot.core.servo import OSC_HZ, PwmGrid, ServoCalibration
from needsbot.sim._native import ffi, lib
from needsbot.sim.quadruped import SIM_OPTIONS  # noqa: F401 (QuadrupedBody's options)
from needsbot.sim.quadruped.bullet import bullet_client, pybullet, quiet_c_output
from needsbot.sim.quadruped.robots import RobotDraw, RobotSpec, draw_rng
from needsbot.sim.quadruped.urdf import write_urdf

#: the simulated world's gravity (m/s^2)
GRAVITY = 9.81

#: rms noise of a MEMS IMU behind its 44 Hz DLPF, on every sample: 300
#: ug/sqrt(Hz) and 0.005 deg/s/sqrt(Hz) (MPU-6500, MPU-6050 product
#: specifications).  Added with ``imu_noise_floor`` (QuadrupedBody): a live
#: chip's samples never repeat for long, and the firmware stops on ones that
#: do (firmware/fw_safety.h); the standing robot, its feet anchored
#: (``stand_anchors``), is otherwise perfectly still.
CHIP_ACCEL_NOISE_MPS2 = 300e-6 * STANDARD_G * math.sqrt(44.0)
CHIP_GYRO_NOISE_RADPS = math.radians(0.005) * math.sqrt(44.0)



def vl53l0x_mm(range_m: float) -> int:
    """The VL53L0X's reading of a range: whole millimetres, rounded."""
    return int(math.floor(1000.0 * range_m + 0.5))


class QuadrupedBody:
    """The PyBullet robot of robot.ini; see the module docstring."""

    def __init__(self, robot: Robot, calibration: ServoCalibration, *,
                 render_mode: Optional[str] = None, substeps: int = 5, goal_m: float = 1.0,
                 fall_ratio: float = 0.5, imu_noise: float = 0.0, imu_bias: float = 0.0,
                 range_noise_m: float = 0.0, position_gain: float = 0.2,
                 accel_range_g: int = 4, gyro_range_dps: int = 500, osc_hz: float = OSC_HZ,
                 robots: Optional[RobotSpec] = None, stand_anchors: bool = False,
                 gyro_mean_rate: bool = False, imu_noise_floor: bool = False):
        """
        robot, calibration: the robot description and the servo calibration
            the counts are read through.
        render_mode: None (DIRECT), "human" (GUI) or "rgb_array".
        substeps: physics steps per control tick (5 at 50 Hz: dt = 4 ms).
        goal_m: forward distance of success (m); the wall stands 0.5 m past it.
        fall_ratio: a fall below this fraction of the standing torso height.
        imu_noise: std of the Gaussian noise on every sample's rates (rad/s)
            and accelerations (10x, m/s^2).
        imu_bias: std of a constant bias of the same, drawn per episode.
        range_noise_m: std of the range sensor's noise (m).
        position_gain: PyBullet position-control gain of the servos.
        accel_range_g, gyro_range_dps: the IMU's configured ranges, which
            the counts are encoded for.
        osc_hz: the PCA9685's oscillator (its frame: robot.ini control_hz).
        robots: the robots to draw one of per episode (None: robot.ini's).

        Three options of the heading's work (README.md, "Heading"), each off
        by default: every committed result (the 20-seed comparison, the
        robustness evaluation, the SITL fixtures nl-seed1..3, tests/vectors)
        was made without them, and each changes every episode.
        stand_anchors: the feet grip where they touch down (Bullet friction
            anchors, urdf.py), and each reset drops the feet's contacts so
            an episode does not inherit the anchors of the one before
            (contact pairs in a fixed order).  Without it the standing robot
            creeps round its vertical axis at 0.016 rad/s, which the
            start-up gyro bias takes for the sensor's bias.
        gyro_mean_rate: the simulated gyro reports the tick's mean rate,
            not the instantaneous one at its end (sim_imu.h).
        imu_noise_floor: a live chip's noise (CHIP_ACCEL_NOISE_MPS2,
            CHIP_GYRO_NOISE_RADPS) on every sample, drawn from the
            episode's RNG; with stand_anchors the firmware's frozen-data
            check needs it (SITL).
        """
        if substeps < 1:
            raise ValueError("substeps must be >= 1")
        lsb_g, lsb_dps = sensitivities(accel_range_g, gyro_range_dps)
        self.robot = robot
        self.calibration = calibration
        self.substeps = int(substeps)
        self.goal_m = float(goal_m)
        self.fall_ratio = float(fall_ratio)
        self.imu_noise = float(imu_noise)
        self.imu_bias = float(imu_bias)
        self.range_noise_m = float(range_noise_m)
        self.position_gain = float(position_gain)
        self.stand_anchors = bool(stand_anchors)
        self.gyro_mean_rate = bool(gyro_mean_rate)
        self.imu_noise_floor = bool(imu_noise_floor)
        r = robot
        self.control_dt = 1.0 / r.control_hz
        self.dt = self.control_dt / self.substeps
        self.stand_height = r.stand_height
        self.fall_height = self.fall_ratio * self.stand_height
        self._rest = np.array(r.rest)
        self._torque0 = [float(v) for v in r.c.stall_torque_nm]
        self._speed0 = [float(v) for v in r.c.speed_rad_s]
        self._torque = list(self._torque0)
        self._speed = list(self._speed0)
        self._deadband = ffi.new("double[12]", [float(r.deadband_rad)] * 12)
        self._offset = [0.0] * 12
        self.robots = robots
        self._imu_noise0, self._imu_bias0 = self.imu_noise, self.imu_bias
        #: the robot of the current episode (robot.ini's: RobotDraw())
        self.draw = RobotDraw()
        self._world = RobotDraw()       # the robot the PyBullet world was built for
        self._latency = 0               # actuation latency in physics steps
        self._pending: list = []        # (due step, mask, targets) not yet at the servos
        self._substep = 0
        self._tilt = None               # body-from-IMU rotation (row-major) or None
        self._com = (0.0, 0.0)
        self.grid = PwmGrid(osc_hz, frame_hz=r.control_hz)
        self._cmd = ffi.new("double[12]")
        self._simu = ffi.new("sim_imu *")
        self._simu.gravity = GRAVITY
        self._simu.dt = self.control_dt
        self._simu.accel_lsb_per_g = lsb_g
        self._simu.gyro_lsb_per_dps = lsb_dps
        self._simu.mean_rate = 1 if self.gyro_mean_rate else 0
        self._noise6 = ffi.new("double[6]")
        self._zero8 = np.zeros(8)
        #: the chips' data of the last tick (nl_ctl_raw): MPU counts, range mm
        self.raw = ffi.new("nl_ctl_raw *")
        self.raw.range = lib.NL_CTL_RANGE_NEW
        self._rng = np.random.default_rng()
        self._bias = np.zeros(8)
        with quiet_c_output():
            self._p = bullet_client.BulletClient(
                connection_mode=pybullet.GUI if render_mode == "human" else pybullet.DIRECT)
        self._build_world()
        self._bind_fast_calls()
        self.range_true_m = self._range_max

    # ---- world -----------------------------------------------------------
    def _build_world(self, draw: Optional[RobotDraw] = None):
        """The world of robot.ini's robot, or of ``draw``'s (torso mass and
        centre of mass, foot friction, floor), settled at the rest pose."""
        p = self._p
        r = self.robot
        p.resetSimulation()
        p.setGravity(0, 0, -GRAVITY)
        if self.stand_anchors:
            # deterministicOverlappingPairs: the contact pairs in a fixed
            # order, whatever order _drop_contacts re-adds them in.
            p.setPhysicsEngineParameter(fixedTimeStep=self.dt, numSubSteps=0,
                                        deterministicOverlappingPairs=1)
        else:
            p.setPhysicsEngineParameter(fixedTimeStep=self.dt, numSubSteps=0)
        lift = 0.0
        if draw is not None and draw.floor_bump_m > 0:
            self._plane = self._heightfield(draw)
            lift = draw.floor_bump_m
        else:
            plane = p.createCollisionShape(p.GEOM_PLANE)
            self._plane = p.createMultiBody(0, plane)
        p.changeDynamics(self._plane, -1, lateralFriction=1.0)
        urdf_kw = {"friction_anchor": self.stand_anchors}
        if draw is not None:
            urdf_kw.update(body_mass_kg=r.body_mass_kg * draw.mass_scale,
                           body_com=(draw.com_x_m, draw.com_y_m, 0.0),
                           foot_friction=r.foot_friction * draw.friction_scale)
        with tempfile.TemporaryDirectory(prefix="needsbot-urdf-") as d:
            self._body = p.loadURDF(write_urdf(r, d, **urdf_kw),
                                    [0, 0, self.stand_height + 0.003 + lift],
                                    flags=p.URDF_USE_INERTIA_FROM_FILE)
        for j in range(12):
            p.resetJointState(self._body, j, self._rest[j] + self._offset[j])
        # The wall the range sensor sees: goal + 0.5 m ahead of the start.
        self._wall_x = self.goal_m + 0.5 + r.body_length_m / 2
        wall = p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.01, 1.5, 0.5])
        wall_vis = p.createVisualShape(p.GEOM_BOX, halfExtents=[0.01, 1.5, 0.5],
                                       rgbaColor=[0.8, 0.8, 0.7, 1])
        self._wall = p.createMultiBody(0, wall, wall_vis, [self._wall_x, 0, 0.5])
        for j in range(12):
            p.setJointMotorControl2(self._body, j, p.POSITION_CONTROL,
                                    targetPosition=self._rest[j] + self._offset[j],
                                    force=self._torque[j],
                                    maxVelocity=self._speed[j], positionGain=self.position_gain)
        # Settle 0.5 s on the ground, then keep that as the start state.
        for _ in range(int(0.5 / self.dt)):
            p.stepSimulation()
        self._start_pos, _ = p.getBasePositionAndOrientation(self._body)
        self._state = p.saveState()

    def _heightfield(self, draw: RobotDraw) -> int:
        """An uneven floor: a heightfield over the whole task area (1 m
        behind the start to the wall, 1.5 m either side) whose vertices
        lie uniformly in +-floor_bump_m, drawn from the draw's floor seed;
        returns its body id."""
        p = self._p
        cell = draw.floor_cell_m
        x0, x1 = -1.0, self.goal_m + 0.5 + self.robot.body_length_m / 2 + 0.5
        y_half = 1.5
        rows = int(math.ceil((x1 - x0) / cell)) + 1      # along x
        cols = int(math.ceil(2 * y_half / cell)) + 1     # along y
        rng = np.random.default_rng(draw.floor_seed)
        h = rng.uniform(-draw.floor_bump_m, draw.floor_bump_m, (cols, rows))
        # PyBullet's heightfield: data[i + j * rows] is the vertex at
        # column i (x) of row j (y), the field centred on its body's origin
        # in x and y and on the middle of its height range in z.
        shape = p.createCollisionShape(
            p.GEOM_HEIGHTFIELD, meshScale=[cell, cell, 1.0],
            heightfieldData=h.ravel().tolist(), numHeightfieldRows=rows,
            numHeightfieldColumns=cols)
        centre_z = 0.5 * (float(h.max()) + float(h.min()))
        body = p.createMultiBody(0, shape, -1, [x0 + (rows - 1) * cell / 2, 0.0, centre_z])
        p.changeVisualShape(body, -1, rgbaColor=[0.55, 0.55, 0.5, 1])
        return body

    def _bind_fast_calls(self):
        """Per-tick PyBullet and C calls bound once (BulletClient builds a
        new partial on every attribute access)."""
        cid = self._p._client
        b = self._body
        self._c_step = functools.partial(pybullet.stepSimulation, physicsClientId=cid)
        self._c_base = functools.partial(pybullet.getBasePositionAndOrientation, b,
                                         physicsClientId=cid)
        self._c_vel = functools.partial(pybullet.getBaseVelocity, b, physicsClientId=cid)
        self._c_ray = functools.partial(pybullet.rayTest, physicsClientId=cid)
        self._c_motor = functools.partial(pybullet.setJointMotorControl2, b,
                                          controlMode=pybullet.POSITION_CONTROL,
                                          positionGain=self.position_gain, physicsClientId=cid)
        self._c_matrix = pybullet.getMatrixFromQuaternion
        self._c_servos = functools.partial(lib.sim_servo_command, self.calibration.c,
                                           self.grid.c)
        self._c_sample = functools.partial(lib.sim_imu_sample, self._simu)
        self._raw_imu = self.raw.imu
        r = self.robot
        el = r.range_elevation_rad
        self._ray_dir = (math.cos(el), 0.0, math.sin(el))
        self._ray_start = (r.range_x_m + 0.005, 0.0, r.range_z_m)
        self._ray_len = r.range_max_m
        self._range_max = r.range_max_m

    def _command_servos(self, mask: int, cmd=None):
        """The servos of ``mask`` to ``cmd`` (default the current commands)
        plus their zero offsets."""
        motor, off = self._c_motor, self._offset
        cmd = self._cmd if cmd is None else cmd
        for j in range(12):
            if mask >> j & 1:
                motor(j, targetPosition=cmd[j] + off[j], force=self._torque[j],
                      maxVelocity=self._speed[j])

    def _apply_draw(self, draw: RobotDraw) -> None:
        """Make ``draw`` this episode's robot: per-servo values, latency,
        IMU, and the world if its physics differs from the one built."""
        r = self.robot
        self.draw = draw
        self._torque = [t * k for t, k in zip(self._torque0, draw.torque_scale)]
        self._speed = [v * k for v, k in zip(self._speed0, draw.speed_scale)]
        self._offset = list(draw.zero_offset_rad)
        for j in range(12):
            self._deadband[j] = (float(r.deadband_rad) if draw.deadband_us is None else
                                 draw.deadband_us[j] / self.calibration.joint(j).us_per_rad)
        self._latency = int(round(draw.latency_s / self.dt))
        self.imu_noise = self._imu_noise0 if draw.imu_noise is None else draw.imu_noise
        self.imu_bias = self._imu_bias0 if draw.imu_bias is None else draw.imu_bias
        rx, ry = draw.imu_tilt_rad
        if rx or ry:
            cx, sx, cy, sy = math.cos(rx), math.sin(rx), math.cos(ry), math.sin(ry)
            # body-from-IMU = Rx(rx) Ry(ry), row-major
            self._tilt = (cy, 0.0, sy,
                          sx * sy, cx, -sx * cy,
                          -cx * sy, sx, cx * cy)
        else:
            self._tilt = None
        self._com = (draw.com_x_m, draw.com_y_m)
        if draw.world_changes or self._world.world_changes or draw.zero_offset_rad != \
                self._world.zero_offset_rad:
            self._build_world(draw if draw.world_changes else None)
            self._bind_fast_calls()
            self._world = draw

    # ---- the tick ---------------------------------------------------------
    def reset(self, seed: Optional[int] = None) -> None:
        """The settled start state, the servos commanded to the rest pose,
        the origin at the start; ``seed`` reseeds the noise."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        if self.robots is not None:
            self._apply_draw(self.robots.draw(draw_rng(seed) if seed is not None
                                              else self._rng))
        self._pending = []
        self._substep = 0
        self._p.restoreState(self._state)
        if self.stand_anchors:
            self._drop_contacts()
        for j in range(12):
            self._cmd[j] = self._rest[j]
        self._command_servos((1 << 12) - 1)
        self._bias = (self._rng.normal(0, self.imu_bias, 8) if self.imu_bias > 0
                      else np.zeros(8))
        pos, orn = self._c_base()
        lin, _ = self._c_vel()
        lib.sim_imu_reset(self._simu, lin)
        self._pos, self._m = pos, self._c_matrix(orn)
        self._origin = self._start_pos
        if self._com != (0.0, 0.0):
            self._pos = self._box_centre(pos, self._m)
            self._origin = (self._pos[0], self._pos[1], self._start_pos[2])

    def _drop_contacts(self) -> None:
        """Forget the feet's contacts with the floor (re-found at the next
        step): restoreState keeps Bullet's contact points, whose friction
        anchors (urdf.py) would make an episode depend on the one before
        it; the toggle of the collision filter removes them."""
        p, b, plane = self._p, self._body, self._plane
        for j in range(-1, 12):
            p.setCollisionFilterPair(b, plane, j, -1, 0)
            p.setCollisionFilterPair(b, plane, j, -1, 1)

    def tick(self, counts) -> None:
        """One control tick with the PCA9685's channel counts (a cffi
        ``uint16_t[16]``, e.g. Controller.counts): servos, physics, then
        the chips' data of the tick in :attr:`raw`."""
        moved = self._c_servos(counts, self._deadband, self._cmd)
        step = self._c_step
        if not self._latency:
            if moved:
                self._command_servos(moved)
            for _ in range(self.substeps):
                step()
        else:
            pending = self._pending
            if moved:
                pending.append((self._substep + self._latency, moved, tuple(self._cmd)))
            for _ in range(self.substeps):
                while pending and pending[0][0] <= self._substep:
                    _, mask, cmd = pending.pop(0)
                    self._command_servos(mask, cmd)
                step()
                self._substep += 1
        pos, orn = self._c_base()
        lin, ang = self._c_vel()
        m = self._c_matrix(orn)
        if self._com != (0.0, 0.0):
            pos = self._box_centre(pos, m)
        mi = m
        if self._tilt is not None:
            t = self._tilt
            # world-from-IMU = world-from-body body-from-IMU
            mi = tuple(m[3 * i] * t[k] + m[3 * i + 1] * t[3 + k] + m[3 * i + 2] * t[6 + k]
                       for i in range(3) for k in range(3))
        self._c_sample(mi, lin, ang, self._imu_noise(), self._raw_imu)
        self._pos, self._m = pos, m
        self.raw.range_mm = vl53l0x_mm(self._range_reading(pos, m))

    def _box_centre(self, pos, m):
        """The torso box's centre from PyBullet's base position, which is
        its centre of mass: R (-com) from it."""
        cx, cy = self._com
        return (pos[0] - m[0] * cx - m[1] * cy, pos[1] - m[3] * cx - m[4] * cy,
                pos[2] - m[6] * cx - m[7] * cy)

    def _imu_noise(self):
        """This tick's IMU noise and bias as sim_imu_sample takes them
        (accel m/s^2, gyro rad/s): imu_noise and the episode's bias when
        set, plus the chip's own noise with imu_noise_floor; NULL for none
        (then no draw from the RNG: the episodes of the committed results)."""
        n = self._noise6
        if self.imu_noise > 0 or self.imu_bias > 0:
            noise = (self._rng.normal(0, self.imu_noise, 8) if self.imu_noise > 0
                     else np.zeros(8)) + self._bias
        elif self.imu_noise_floor:
            noise = self._zero8
        else:
            return ffi.NULL
        for i in range(3):
            n[i] = 10.0 * noise[5 + i]
            n[3 + i] = noise[2 + i]
        if self.imu_noise_floor:
            chip = self._rng.standard_normal(6)
            for i in range(3):
                n[i] += CHIP_ACCEL_NOISE_MPS2 * chip[i]
                n[3 + i] += CHIP_GYRO_NOISE_RADPS * chip[3 + i]
        return n

    def _range(self, pos, m) -> float:
        """Forward range sensor reading along its beam (m), range_max if
        nothing is hit."""
        (d0, _, d2), (s0, _, s2), n = self._ray_dir, self._ray_start, self._ray_len
        # start_i = pos_i + R_i0 s0 + R_i2 s2; end_i = start_i + n (R_i0 d0 + R_i2 d2)
        x = pos[0] + m[0] * s0 + m[2] * s2
        y = pos[1] + m[3] * s0 + m[5] * s2
        z = pos[2] + m[6] * s0 + m[8] * s2
        hit = self._c_ray((x, y, z), (x + n * (m[0] * d0 + m[2] * d2),
                                      y + n * (m[3] * d0 + m[5] * d2),
                                      z + n * (m[6] * d0 + m[8] * d2)))[0]
        if hit[0] == self._wall:
            return hit[2] * n
        return self._range_max

    def _range_reading(self, pos, m) -> float:
        """The range sensor's reading (m), noise included; keeps the true
        range in range_true_m."""
        true_m = self._range(pos, m)
        rng_m = true_m
        if self.range_noise_m > 0:
            rng_m = min(max(rng_m + self._rng.normal(0, self.range_noise_m), 0.0),
                        self._range_max)
        self.range_true_m = true_m
        return rng_m

    @property
    def imu_si(self) -> Tuple[Tuple[float, ...], Tuple[float, ...]]:
        """The last IMU sample before encoding, body frame: ((specific force
        m/s^2), (rates rad/s)), noise included: what the SITL bridge's chip
        model encodes for the ranges the firmware configured."""
        s = self._simu
        return tuple(s.accel), tuple(s.gyro)

    # ---- ground truth ---------------------------------------------------------
    def set_origin(self) -> None:
        """Distances count from where the torso is now (x, y; z stays
        absolute)."""
        self._origin = (self._pos[0], self._pos[1], self._start_pos[2])

    def truth(self) -> Tuple[float, float, float, bool, bool]:
        """(x, y, z, fell, success): the torso's position from the origin
        (m; z above the ground), a fall, success."""
        pos, o = self._pos, self._origin
        x = pos[0] - o[0]
        fell = pos[2] < self.fall_height
        return x, pos[1] - o[1], pos[2], fell, (not fell) and x >= self.goal_m

    def attitude(self) -> Tuple[float, float]:
        """(roll, pitch) of the torso from the simulator (rad)."""
        _, orn = self._c_base()
        m = self._c_matrix(orn)
        return math.atan2(m[7], m[8]), -math.asin(max(-1.0, min(1.0, m[6])))

    @property
    def servo_commands(self) -> Tuple[float, ...]:
        """The servos' current commands (rad): the grid angles they took."""
        return tuple(self._cmd)

    # ---- rendering, access for tests ----------------------------------------
    def render_frame(self, width: int = 480, height: int = 360) -> np.ndarray:
        """An RGB frame (H, W, 3 uint8) from a camera ahead of the robot
        and to its right (40 deg off its nose, 25 deg above), following its
        position and heading, so a turn does not turn the view (tiny
        software renderer: no GPU needed)."""
        p = self._p
        pos, orn = p.getBasePositionAndOrientation(self._body)
        m = self._c_matrix(orn)
        yaw = math.degrees(math.atan2(m[3], m[0]))
        view = p.computeViewMatrixFromYawPitchRoll(
            cameraTargetPosition=[pos[0], pos[1], 0.08], distance=0.55, yaw=50 + yaw,
            pitch=-25, roll=0, upAxisIndex=2)
        proj = p.computeProjectionMatrixFOV(fov=50, aspect=width / height, nearVal=0.02,
                                            farVal=5)
        img = p.getCameraImage(width, height, view, proj, renderer=pybullet.ER_TINY_RENDERER)
        rgba = np.reshape(np.asarray(img[2], dtype=np.uint8), (height, width, 4))
        return rgba[:, :, :3].copy()

    @property
    def bullet(self):
        """The PyBullet client (tests and benches)."""
        return self._p

    @property
    def body_id(self) -> int:
        return self._body

    def close(self) -> None:
        if getattr(self, "_p", None) is not None:
            try:
                self._p.disconnect()
            except pybullet.error:
                pass
            self._p = None
