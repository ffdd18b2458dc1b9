"""``needsbot mag-cal``: the hard-iron calibration of the MPU-9250's
magnetometer (the AK8963 behind the MPU's I2C bypass), written into
imu.ini's [calibration] mag_offset_x, _y, _z (uT, body frame).

    needsbot mag-cal --settings imu.ini --seconds 30

Turn the robot slowly through as many orientations as you can while it
runs: round on the floor, then on its sides and nose (away from steel and
magnets, with the servos powered as when walking: their magnets and
currents are part of the robot's own field).  The robot's own field adds
the same vector to every reading (hard iron), so the readings lie on a
sphere about it; its centre (the least-squares sphere through them) is
the offset the firmware subtracts before it turns the field into a
heading (shared/nl_imu.h nl_imu_mag_from_counts, nl_imu_mag_heading).  An
axis that did not swing through at least MIN_SPAN_UT (the field's
horizontal part is 20..40 uT, so a half turn covers twice that) is
refused: turn the robot more.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from typing import Any, Callable, List, Optional, Sequence, Tuple

import numpy as np

from needsbot.chips.registers import (AK8963_ADDR, AK8963_MODE_CONT_100HZ_16BIT,
                                      AK8963_MODE_FUSE_ROM, AK8963_MODE_POWER_DOWN,
                                      AK8963_REG_ASAX, AK8963_REG_CNTL1, AK8963_REG_ST1,
                                      AK8963_REG_WIA, AK8963_ST1_DRDY, AK8963_ST2_HOFL,
                                      AK8963_WIA, MPU_ADDR_LOW, MPU_INT_PIN_CFG_BYPASS_EN,
                                      MPU_REG_INT_PIN_CFG, MPU_REG_USER_CTRL,
                                      MPU_USER_CTRL_I2C_MST_EN)
from needsbot.core._nl import ffi, lib
from needsbot.tools.bus import I2CError, add_bus_arguments, open_bus
from needsbot.tools.imu import MPU, load_or_create, save_settings

#: the least swing (uT) of every axis a calibration accepts: the earth's
#: horizontal field is 20..40 uT, so half a turn about an axis swings the
#: other two by 40..80 uT; less means the robot was hardly turned
MIN_SPAN_UT = 30.0
#: readings per second taken (the chip samples at 100 Hz)
RATE_HZ = 50.0


class MagCalError(RuntimeError):
    """The magnetometer is missing, or the turns did not cover the sphere."""


class AK8963:
    """The AK8963 on ``bus`` behind the MPU at ``mpu_address`` (the same
    steps as firmware/ak8963.c)."""

    def __init__(self, bus: Any, mpu_address: int = MPU_ADDR_LOW,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        self.bus, self.sleep = bus, sleep
        try:
            user = bus.read_byte_data(mpu_address, MPU_REG_USER_CTRL)
            bus.write_byte_data(mpu_address, MPU_REG_USER_CTRL, user & ~MPU_USER_CTRL_I2C_MST_EN)
            bus.write_byte_data(mpu_address, MPU_REG_INT_PIN_CFG, MPU_INT_PIN_CFG_BYPASS_EN)
            wia = bus.read_byte_data(AK8963_ADDR, AK8963_REG_WIA)
        except OSError as e:
            raise MagCalError(f"no AK8963 magnetometer at 0x{AK8963_ADDR:02x} behind the "
                              f"MPU's bypass ({e}): this IMU has none (an MPU-6050/6500, or "
                              f"an MPU-6500 sold as a 9250); the firmware's heading is then "
                              f"the gyro's alone") from None
        if wia != AK8963_WIA:
            raise MagCalError(f"the chip at 0x{AK8963_ADDR:02x} reads WIA 0x{wia:02x}, not "
                              f"0x{AK8963_WIA:02x}: not an AK8963")
        self._mode(AK8963_MODE_POWER_DOWN)
        self._mode(AK8963_MODE_FUSE_ROM)
        asa = bus.read_i2c_block_data(AK8963_ADDR, AK8963_REG_ASAX, 3)
        self._mode(AK8963_MODE_POWER_DOWN)
        self._mode(AK8963_MODE_CONT_100HZ_16BIT)
        self.asa = list(asa)
        a = ffi.new("uint8_t[3]", self.asa)
        self._scale = ffi.new("double[3]")
        lib.nl_imu_mag_scale(a, self._scale)
        self._zero = ffi.new("double[3]")
        self._counts = ffi.new("int16_t[3]")
        self._out = ffi.new("double[3]")

    def _mode(self, mode: int) -> None:
        self.bus.write_byte_data(AK8963_ADDR, AK8963_REG_CNTL1, mode)
        self.sleep(100e-6)   # datasheet 8.3.6: 100 us between modes

    def read(self) -> Optional[Tuple[float, float, float]]:
        """The body-frame field (uT, no offsets), or None: no new sample,
        or an overflow (a magnet at the sensor)."""
        raw = self.bus.read_i2c_block_data(AK8963_ADDR, AK8963_REG_ST1, 8)
        if not raw[0] & AK8963_ST1_DRDY or raw[7] & AK8963_ST2_HOFL:
            return None
        for i in range(3):
            v = raw[1 + 2 * i] | raw[2 + 2 * i] << 8
            self._counts[i] = v - 65536 if v & 0x8000 else v
        lib.nl_imu_mag_from_counts(self._counts, self._scale, self._zero, self._out)
        return (self._out[0], self._out[1], self._out[2])


def hard_iron(samples: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """(offset, span) of body-frame readings (n x 3, uT): the centre c of
    the sphere through them (least squares of |b - c|^2 = r^2, linear in c
    and r^2 - |c|^2: 2 b.c + k = |b|^2; it needs no full turn of every axis,
    as the midpoint of the extremes would), and each axis's swing.
    MagCalError if an axis swung less than MIN_SPAN_UT, or there are fewer
    than 10 readings."""
    if len(samples) < 10:
        raise MagCalError(f"{len(samples)} magnetometer readings: too few (is it sampling?)")
    lo, hi = samples.min(axis=0), samples.max(axis=0)
    span = hi - lo
    short = [a for a, s in zip("xyz", span) if s < MIN_SPAN_UT]
    if short:
        raise MagCalError(f"the {', '.join(short)} axis swung only "
                          f"{', '.join(f'{s:.0f}' for s in span)} uT (x, y, z; at least "
                          f"{MIN_SPAN_UT:.0f} each): turn the robot round on the floor and "
                          f"over onto its sides and nose while it records, then run again")
    a = np.hstack([2.0 * samples, np.ones((len(samples), 1))])
    sol, *_ = np.linalg.lstsq(a, (samples ** 2).sum(axis=1), rcond=None)
    return sol[:3], span


def record(mag: AK8963, seconds: float, sleep: Callable[[float], None],
           out=sys.stdout) -> np.ndarray:
    """Readings for ``seconds`` at RATE_HZ (a dot per second)."""
    got: List[Tuple[float, float, float]] = []
    n = max(1, int(seconds * RATE_HZ))
    for k in range(n):
        v = mag.read()
        if v is not None:
            got.append(v)
        if k % int(RATE_HZ) == 0:
            print(".", end="", file=out, flush=True)
        sleep(1.0 / RATE_HZ)
    print("", file=out)
    return np.array(got)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="needsbot mag-cal",
        description="Hard-iron calibration of the MPU-9250's magnetometer: turn the robot "
                    "through every orientation; writes imu.ini [calibration] mag_offset_*.")
    add_bus_arguments(p)
    p.add_argument("--settings", default="imu.ini",
                   help="IMU settings/calibration INI to update (created on first run; "
                        "default ./imu.ini)")
    p.add_argument("--seconds", type=float, default=30.0,
                   help="how long to record while the robot is turned (default 30)")
    return p


def tumbling_field(offset: Sequence[float], earth: Sequence[float] = (20.0, 0.0, -45.0),
                   period_s: float = 12.0):
    """For --emulate: the body-frame field of a robot turned about z, then
    about x and y (one turn each per period), plus a hard-iron offset."""
    def at(t: float):
        a = 2 * math.pi * t / period_s
        yaw, roll, pitch = a, 1.3 * math.sin(a / 3), 1.3 * math.cos(a / 2)
        cy, sy, cr, sr, cp, sp = (math.cos(yaw), math.sin(yaw), math.cos(roll),
                                  math.sin(roll), math.cos(pitch), math.sin(pitch))
        # b = (Rz Ry Rx)^T w
        u = (cy * earth[0] + sy * earth[1], -sy * earth[0] + cy * earth[1], earth[2])
        v = (cp * u[0] - sp * u[2], u[1], sp * u[0] + cp * u[2])
        b = (v[0], cr * v[1] + sr * v[2], -sr * v[1] + cr * v[2])
        return [b[i] + offset[i] for i in range(3)]
    return at


#: the emulated robot's own field (uT), what --emulate should find
EMULATED_OFFSET = (12.0, -7.5, 30.0)


def main(argv=None, ask: Callable[[str], str] = input, out=sys.stdout, bus: Any = None,
         sleep: Callable[[float], None] = time.sleep) -> int:
    """CLI entry; ``ask``, ``out``, ``bus`` and ``sleep`` are test seams."""
    args = build_parser().parse_args(argv)
    if args.seconds <= 0:
        build_parser().error("--seconds must be > 0")
    if bus is None and args.emulate:
        from needsbot.chips.ak8963 import AK8963 as AKModel
        from needsbot.tools.emulated import EmulatedSMBus, imu_model
        bus = EmulatedSMBus(bus=args.bus)
        sleep = bus.sleep
        mpu = bus.add(MPU_ADDR_LOW, imu_model("mpu9250"))
        bus.add(AK8963_ADDR, AKModel(mpu, field=tumbling_field(EMULATED_OFFSET)))
    try:
        bus = open_bus(args.bus, bus)
        settings, _ = load_or_create(args.settings, bus, args.bus, out)
        imu = MPU(bus, settings, sleep=sleep)
        imu.init()
        mag = AK8963(bus, imu.address, sleep=sleep)
        print(f"AK8963 magnetometer (ASA {mag.asa}) behind the MPU at 0x{imu.address:02x}",
              file=out)
        prompt = (f"Turn the robot slowly round on the floor, then onto each side and its "
                  f"nose, for {args.seconds:.0f} s, away from steel and magnets.")
        if args.emulate:
            print(prompt + " (emulated: the robot turns itself)", file=out)
        else:
            ask(prompt + " Press Enter to start: ")
        samples = record(mag, args.seconds, sleep, out)
        offset, span = hard_iron(samples)
        radius = np.linalg.norm(samples - offset, axis=1)
        print(f"{len(samples)} readings; offsets (uT) {offset.round(2).tolist()}, swing "
              f"{span.round(1).tolist()}; field {radius.mean():.1f} uT +- {radius.std():.1f} "
              f"(the earth's is 25..65)", file=out)
        settings.mag_offset = [float(v) for v in offset]
        save_settings(args.settings, settings)
        print(f"saved and verified {args.settings}", file=out)
        return 0
    except (I2CError, ValueError, MagCalError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
