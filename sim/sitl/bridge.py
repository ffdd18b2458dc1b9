"""SITL bridge: the needsbot firmware binary against a simulated body.

The firmware runs unchanged with ``--bus stdio`` (or ``unix:PATH``): every
I2C transaction it makes goes to this bridge, which answers from the
register-level models of the robot's chips (needsbot.chips, on the
bridge's clock), filled from a simulated body:

* PCA9685 (0x40): the channels' pulse counts the firmware wrote go to the
  body's servos, which read them through the servo calibration as the
  trainer's body does (shared/nl_servo.c);
* MPU-6050 (0x68): the body's specific force and angular rates, sampled
  at the chip's sample rate and encoded for the ranges the firmware
  configured (shared/nl_imu.c's encoding, as the body encodes them for the
  trainer's controller);
* VL53L0X (0x29, optional): the forward range in millimetres.

Time is the bridge's: on each ``TICK`` the body advances exactly one
control period (lockstep; no wall clock), so SITL runs faster than real
time and gives the same result every run.

Protocol ``needsbot-sitl 1`` (documented with the firmware side in
firmware/i2c_pipe.c): ASCII lines, one request, one reply::

    HELLO needsbot-sitl 1   -> OK needsbot-sitl 1
    XFER n W40:00a1 R68:14  -> OK <hex of each read> | ERR <errno>
    TICK 20000000           -> OK <sim time ns>
    BYE reason              -> OK

Bodies: :class:`EnvBody` (the PyBullet robot, needsbot.sim.quadruped.body,
the one the trainer's episodes run, one control tick per TICK) and
:class:`StandInBody` (a few lines of kinematics, for protocol tests
without physics).

    needsbot sitl --firmware build/firmware/host/needsbotd \\
        --config firmware/config/sitl.ini --body env --trace trace.csv
"""
from __future__ import annotations

import argparse
import csv
import errno
import math
import os
import random
import subprocess
import sys
from pathlib import Path
from typing import Dict, List, Optional, Sequence

from needsbot.chips import MPU, PCA9685, VL53L0X, Bus, NoAcknowledge
from needsbot.core.ini import IniError, read_ini
from needsbot.core.mpu import GRAVITY as G
from needsbot.core.servo import OFF, PwmGrid, ServoCalibration
from needsbot.sim.quadruped.body import CHIP_ACCEL_NOISE_MPS2, CHIP_GYRO_NOISE_RADPS, vl53l0x_mm

PROTOCOL = "needsbot-sitl 1"


# ---- the PCA9685's channels to the body -----------------------------------------

def channel_counts(pca: PCA9685) -> List[int]:
    """The 16 channels' pulse counts, OFF for a channel without pulse."""
    out = []
    for ch in range(16):
        n = pca.high_steps(ch)
        out.append(OFF if n == 0 else n)
    return out


# ---- bodies ----------------------------------------------------------------------

class StandInBody:
    """No physics: the body follows the joint targets its counts stand for
    (through the calibration) with a first-order lag; the pitch is
    proportional to the front-minus-rear hip difference, the roll to the
    left-minus-right abduction; the body moves forward at a speed
    proportional to how much the hips move.  Enough to test the protocol,
    lockstep, decoding and the safety stops.  Its IMU has a live chip's
    noise (seeded: runs repeat): the firmware stops on samples that do not
    change (firmware/fw_safety.h)."""

    # the chip noise of the PyBullet body's IMU (sim/quadruped/body.py)
    ACCEL_NOISE_MPS2 = CHIP_ACCEL_NOISE_MPS2
    GYRO_NOISE_RADPS = CHIP_GYRO_NOISE_RADPS

    def __init__(self, rest: Sequence[float], calibration: ServoCalibration,
                 wall_m: float = 2.0, osc_hz: float = 25e6, control_hz: float = 50.0,
                 seed: int = 0):
        self.calibration = calibration
        self.grid = PwmGrid(osc_hz, frame_hz=control_hz)
        self.q = list(rest)
        self.x = 0.0
        self.t = 0.0
        self.roll = self.pitch = 0.0
        self.rate = [0.0, 0.0, 0.0]
        self.wall_m = wall_m
        self.fell = False
        self.tilt_override: Optional[float] = None   # tests: force a roll
        self._noise = random.Random(seed)

    def reset(self):
        pass

    def step(self, counts: Sequence[int], dt: float):
        targets = self.calibration.angles(self.grid, counts)
        if not any(math.isnan(q) for q in targets):
            moved = 0.0
            for j in range(12):
                d = 0.5 * (targets[j] - self.q[j])
                self.q[j] += d
                if j % 3 == 1:
                    moved += abs(d)
            self.x += 0.2 * moved
        pitch = 0.3 * ((self.q[1] + self.q[4]) - (self.q[7] + self.q[10])) / 2
        roll = 0.3 * ((self.q[0] + self.q[6]) - (self.q[3] + self.q[9])) / 2
        if self.tilt_override is not None:
            roll = self.tilt_override
        self.rate = [(roll - self.roll) / dt, (pitch - self.pitch) / dt, 0.0]
        self.roll, self.pitch = roll, pitch
        self.t += dt

    def imu(self):
        r, p, n = self.roll, self.pitch, self._noise
        acc = (-G * math.sin(p), G * math.cos(p) * math.sin(r), G * math.cos(p) * math.cos(r))
        return (tuple(a + n.gauss(0.0, self.ACCEL_NOISE_MPS2) for a in acc),
                tuple(w + n.gauss(0.0, self.GYRO_NOISE_RADPS) for w in self.rate))

    def range_m(self) -> float:
        return self.wall_m - self.x

    def truth(self) -> Dict[str, float]:
        return {"x": self.x, "y": 0.0, "z": 0.1, "roll": self.roll, "pitch": self.pitch,
                "fell": self.fell}


class EnvBody:
    """The PyBullet robot (needsbot.sim.quadruped.body.QuadrupedBody, the
    trainer's), one control tick per TICK: the channels' counts go to its
    servos (calibration, dead band, speed, torque; a channel without pulse
    keeps its command: the body has no limp servo), its IMU sample and range
    go to the chips' register models, which encode them for the firmware.

    robots: a robot of sim/quadruped/robots.ini (a ``--robots`` spec that
    names one, e.g. "slow"; a RobotSpec; None or "none": robot.ini's own),
    drawn from ``seed`` at every reset: its physics and chips' data differ,
    what the firmware is told (robot.ini, the calibration) does not."""

    def __init__(self, seed: int = 0, calibration: Optional[os.PathLike] = None,
                 robots=None, **body_kwargs):
        from needsbot.core.robot import load_robot
        from needsbot.sim.quadruped.body import QuadrupedBody
        from needsbot.sim.quadruped.robots import resolve_one
        from needsbot.sim._native import ffi
        if robots is None or isinstance(robots, str):
            robots = resolve_one(robots)
        self.body = QuadrupedBody(load_robot(), ServoCalibration(calibration), robots=robots,
                                  **body_kwargs)
        self.seed = seed
        self._counts = ffi.new("uint16_t[16]")
        self.reset()

    def reset(self, seed: Optional[int] = None):
        """The body at its start state; with ``seed`` it becomes the body's
        seed: a new robot drawn and new chip noise, as a fresh episode."""
        if seed is not None:
            self.seed = seed
        self.body.reset(self.seed)
        self.fell = False

    def step(self, counts: Sequence[int], dt: float):
        self._counts[0:16] = counts
        self.body.tick(self._counts)
        self.fell = self.fell or self.body.truth()[3]

    def imu(self):
        return self.body.imu_si

    def range_m(self) -> float:
        return self.body.range_true_m

    def truth(self) -> Dict[str, float]:
        x, y, z, _, _ = self.body.truth()
        roll, pitch = self.body.attitude()
        return {"x": x, "y": y, "z": z, "roll": roll, "pitch": pitch, "fell": self.fell}

    def close(self):
        self.body.close()


# ---- the bridge -----------------------------------------------------------------------

class Bridge:
    """Answers the firmware's protocol lines from the register models."""

    def __init__(self, body, calibration: ServoCalibration, osc_hz: float = 25e6,
                 pca_addr: int = 0x40, imu_addr: int = 0x68, imu_variant: str = "mpu6050",
                 range_addr: Optional[int] = None, trace: Optional[list] = None):
        """calibration: the servo calibration the trace decodes the joints'
        counts with (the firmware's file)."""
        self.body = body
        self.calibration = calibration
        # The chips sample on the bridge's time (the firmware's lockstep).
        self.bus = Bus(clock_ns=lambda: self.time_ns)
        self.pca = self.bus.add(pca_addr, PCA9685(osc_hz))
        self.imu = self.bus.add(imu_addr, MPU(imu_variant))
        if range_addr is not None:
            self.bus.add(range_addr, VL53L0X(lambda: vl53l0x_mm(self.body.range_m())))
        self.time_ns = 0
        self.ticks = 0
        self.trace = trace
        self.bye: Optional[str] = None
        self.pwm_off_ticks = 0
        self._load_imu()

    def _load_imu(self):
        acc, gyro = self.body.imu()
        self.imu.set_sample_si(acc, gyro)

    def transfer(self, msgs):
        """One XFER's messages on the chips; NoAcknowledge if an address
        is silent."""
        return self.bus.transfer(msgs)

    def joint_targets(self) -> Optional[List[float]]:
        """The joint angles the PCA9685's counts stand for; None when any
        joint's channel is off."""
        q = self.calibration.angles(PwmGrid(self.pca.osc_hz, self.pca.prescale),
                                    channel_counts(self.pca))
        return None if any(math.isnan(v) for v in q) else q

    def tick(self, dt_ns: int) -> int:
        targets = self.joint_targets()
        if targets is None:
            self.pwm_off_ticks += 1
        self.body.step(channel_counts(self.pca), dt_ns / 1e9)
        self.time_ns += dt_ns
        self.ticks += 1
        self._load_imu()
        if self.trace is not None:
            row = {"tick": self.ticks, "t_s": self.time_ns / 1e9, "pwm_on": targets is not None}
            row.update(self.body.truth())
            row.update({f"q{j}": (targets[j] if targets else None) for j in range(12)})
            self.trace.append(row)
        return self.time_ns

    def handle(self, line: str) -> str:
        parts = line.split()
        if not parts:
            return f"ERR {errno.EINVAL}"
        cmd = parts[0]
        try:
            if cmd == "HELLO":
                return "OK " + PROTOCOL if " ".join(parts[1:]) == PROTOCOL else \
                    f"ERR {errno.EPROTO}"
            if cmd == "XFER":
                n = int(parts[1])
                msgs = []
                for m in parts[2:2 + n]:
                    kind, rest = m[0], m[1:]
                    addr_hex, _, data = rest.partition(":")
                    addr = int(addr_hex, 16)
                    if kind == "W":
                        msgs.append(("W", addr, bytes.fromhex(data)))
                    elif kind == "R":
                        msgs.append(("R", addr, int(data)))
                    else:
                        return f"ERR {errno.EINVAL}"
                reads = self.transfer(msgs)
                return " ".join(["OK"] + [r.hex() for r in reads])
            if cmd == "TICK":
                return f"OK {self.tick(int(parts[1]))}"
            if cmd == "BYE":
                self.bye = " ".join(parts[1:])
                return "OK"
        except NoAcknowledge:
            return f"ERR {errno.ENXIO}"
        except (ValueError, IndexError):
            return f"ERR {errno.EINVAL}"
        return f"ERR {errno.EINVAL}"

    def serve(self, rfile, wfile, max_ticks: Optional[int] = None):
        """Answer lines until BYE or end of file."""
        for raw in rfile:
            reply = self.handle(raw.decode("ascii", "replace").strip())
            wfile.write(reply.encode("ascii") + b"\n")
            wfile.flush()
            if self.bye is not None:
                break


def run_firmware(firmware: os.PathLike, config: os.PathLike, body,
                 calibration: ServoCalibration,
                 extra_args: Sequence[str] = (), range_addr: Optional[int] = None,
                 trace: Optional[list] = None, log_path: Optional[os.PathLike] = None,
                 timeout_s: float = 600.0, runner: Sequence[str] = ()) -> Dict[str, object]:
    """Start the firmware on the stdio bus, serve it until it ends; returns
    its exit code, the bridge's tick count and BYE reason.  runner: a
    command prefix, e.g. ("qemu-aarch64", "-L", "/usr/aarch64-linux-gnu")
    for a Pi binary on this machine."""
    cmd = [*runner, str(firmware), "--config", str(config), "--bus", "stdio", *extra_args]
    log = open(log_path, "wb") if log_path else subprocess.DEVNULL
    try:
        proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=log)
        bridge = Bridge(body, calibration, range_addr=range_addr, trace=trace)
        try:
            bridge.serve(proc.stdout, proc.stdin)
        except BrokenPipeError:
            pass
        try:
            proc.stdin.close()
        except BrokenPipeError:
            pass
        code = proc.wait(timeout=timeout_s)
    finally:
        if log_path:
            log.close()
    return {"exit_code": code, "ticks": bridge.ticks, "bye": bridge.bye,
            "time_s": bridge.time_ns / 1e9, "pwm_off_ticks": bridge.pwm_off_ticks,
            "pwm_off_at_end": bridge.joint_targets() is None}


def write_trace(rows: List[dict], path: os.PathLike) -> None:
    if not rows:
        return
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="needsbot sitl",
        description="Run the needsbot firmware binary against a simulated body in lockstep "
                    "(SITL): the bridge emulates the PCA9685, MPU-6050 and VL53L0X registers.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--firmware", default="build/firmware/host/needsbotd",
                   help="the firmware binary (make firmware)")
    p.add_argument("--config", required=True, help="the firmware's runtime config INI")
    p.add_argument("--calibration", default=None,
                   help="servo calibration INI (default: the config's [paths] calibration)")
    p.add_argument("--body", choices=("env", "standin"), default="env",
                   help="env: the PyBullet robot; standin: kinematics only")
    p.add_argument("--seed", type=int, default=0,
                   help="env seed (the chips' noise and, with --robots, the drawn robot)")
    p.add_argument("--robots", default=None,
                   help="env body: a robot of sim/quadruped/robots.ini (e.g. slow, weak, "
                        "combined; FILE:NAME for another file), drawn from --seed; default "
                        "robot.ini's own")
    from needsbot.sim.quadruped import SIM_OPTIONS
    for opt in SIM_OPTIONS:   # off by default, as in the trainer
        p.add_argument("--" + opt.replace("_", "-"), dest=opt, action="store_true",
                       help=f"env body: QuadrupedBody's {opt} (the trainer's option of the "
                            f"name: give the policy's policy.ini [trainer] value)")
    p.add_argument("--range", dest="range_sensor", action="store_true",
                   help="emulate the VL53L0X even if the config's [bus] range_sensor is none")
    p.add_argument("--trace", default=None, help="CSV of the body's ground truth per tick")
    p.add_argument("--log", default=None, help="file for the firmware's log (stderr)")
    p.add_argument("--runner", default="",
                   help="command prefix for the binary, e.g. 'qemu-aarch64 -L "
                        "/usr/aarch64-linux-gnu' to run the Pi build here")
    p.add_argument("firmware_args", nargs="*", help="extra firmware arguments (after --)")
    a = p.parse_args(argv)
    try:    # the firmware's rules (needsbot.core.ini); the firmware checks the rest
        _, items = read_ini(a.config, "firmware settings (needsbot.ini)",
                            "give --config the path of a needsbot.ini")
    except IniError as e:
        print(f"bridge: {e}", file=sys.stderr)
        return 2
    ini = {(it.section, it.key): it.value for it in items}
    cal = a.calibration or ini.get(("paths", "calibration"))
    if not cal:
        print("bridge: no servo calibration: give --calibration or [paths] calibration",
              file=sys.stderr)
        return 2
    cal = Path(cal) if Path(cal).is_absolute() else Path(a.config).parent / cal
    try:
        calibration = ServoCalibration(cal)
    except (FileNotFoundError, ValueError) as e:
        print(f"bridge: {e}", file=sys.stderr)
        return 2
    if a.body == "env":
        from needsbot.sim.quadruped.robots import RobotsConfigError
        try:
            body = EnvBody(seed=a.seed, calibration=cal, robots=a.robots,
                           **{opt: getattr(a, opt) for opt in SIM_OPTIONS})
        except RobotsConfigError as e:
            print(f"bridge: {e}", file=sys.stderr)
            return 2
    else:
        from needsbot.core.robot import load_robot
        body = StandInBody(load_robot().rest, calibration)
    rows: list = []
    want_range = a.range_sensor or ini.get(("bus", "range_sensor"), "none") == "vl53l0x"
    range_addr = int(ini.get(("bus", "range_address"), "0x29"), 0)
    res = run_firmware(a.firmware, a.config, body, calibration, a.firmware_args,
                       range_addr=range_addr if want_range else None,
                       trace=rows if a.trace else None, log_path=a.log,
                       runner=a.runner.split())
    if a.trace:
        write_trace(rows, a.trace)
    t = body.truth()
    print(f"bridge: firmware exit {res['exit_code']} ({res['bye']}), {res['ticks']} ticks = "
          f"{res['time_s']:.2f} s simulated; body x {t['x']:.3f} m, y {t['y']:.3f} m, "
          f"fell {t['fell']}")
    return 0 if res["exit_code"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
