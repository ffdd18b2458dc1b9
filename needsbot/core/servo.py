"""The servo calibration and the PCA9685's pulse grid (shared/nl_servo.h).

servo_calibration.ini is read with ``configparser`` and every key is handed
to the C key table ``nl_servo_cal_set``, the one the firmware's inih
handler calls, so Python and the firmware accept exactly the same files:
every key required, numbers as strtod reads them, errors naming the file,
the section, the key and the fix.  :func:`calibration_text` writes what
the table reads back to the same values (``needsbot servo-cal`` writes
with it), and :meth:`ServoCalibration.from_joints` runs that text through
the table, so nothing is written that the firmware would refuse.  A joint
with ``calibrated = 0`` holds nominal values nobody measured
(:meth:`ServoJoint.nominal`): it loads, :attr:`ServoCalibration.uncalibrated`
names it, and the firmware refuses it on a real bus.

:class:`PwmGrid` is the chip's frame (prescale, microseconds <-> counts);
the counts of joint targets and the angles counts stand for are the C's
too (nl_servo_counts, nl_servo_angles): the controller writes them, the
simulated servos and the SITL bridge read them back.
"""
from __future__ import annotations

import os
from dataclasses import astuple, dataclass, fields
from pathlib import Path
from typing import List, Optional, Sequence

from needsbot import data_file
from needsbot.core._nl import ffi, lib
from needsbot.core.ini import IniError, parse_ini
from needsbot.core.robot import JOINT_NAMES

#: the project's example calibration (nominal servos), shipped with the package
DEFAULT_CALIBRATION = data_file("servo_calibration.ini")
#: the PCA9685's internal oscillator, nominal (datasheet 7.3.5), and the
#: range a measured one may have
OSC_HZ = float(lib.NL_SERVO_OSC_HZ)
OSC_MIN_HZ = float(lib.NL_SERVO_OSC_MIN_HZ)
OSC_MAX_HZ = float(lib.NL_SERVO_OSC_MAX_HZ)
#: counts per frame
STEPS = int(lib.NL_SERVO_STEPS)
#: the count of a channel without pulse (its full-off bit)
OFF = int(lib.NL_SERVO_OFF)
CHANNELS = int(lib.NL_SERVO_CHANNELS)
#: PRE_SCALE's smallest value (the chip reads values below it as it)
PRESCALE_MIN = int(lib.NL_SERVO_PRESCALE_MIN)
#: the pulses a calibration may name (center_us, min_us, max_us), us
PULSE_MIN_US = float(lib.NL_SERVO_PULSE_MIN_US)
PULSE_MAX_US = float(lib.NL_SERVO_PULSE_MAX_US)
#: the centre of a joint nobody calibrated (ServoJoint.nominal)
NOMINAL_CENTER_US = float(lib.NL_SERVO_NOMINAL_CENTER_US)


class ServoConfigError(ValueError):
    """servo_calibration.ini has an unknown section or key, a bad value, a
    missing key or inconsistent limits."""


def _cstr(p) -> str:
    return ffi.string(p).decode() if p != ffi.NULL else ""


def strerror(code: int) -> str:
    return _cstr(lib.nl_servo_strerror(code))


def _ini_number(v) -> str:
    """A value as strtod reads it back to the same double: whole numbers
    without a fraction, others as Python's repr (the shortest round trip)."""
    v = float(v)
    return str(int(v)) if v.is_integer() and abs(v) < 2 ** 53 else repr(v)


@dataclass(frozen=True)
class ServoJoint:
    """One [servo.<joint>] section: the fields of ``nl_servo_joint``, one
    per key, in the file's order."""
    channel: int
    center_us: float
    direction: int
    us_per_rad: float
    min_us: float
    max_us: float
    calibrated: int

    @classmethod
    def nominal(cls, channel: int, lower_rad: float, upper_rad: float) -> "ServoJoint":
        """A joint nobody calibrated yet (nl_servo_joint_nominal):
        calibrated = 0, nominal centre and scale, the joint's range as
        pulse limits."""
        c = ffi.new("nl_servo_joint *")
        if lib.nl_servo_joint_nominal(c, channel, lower_rad, upper_rad) != lib.NL_SERVO_OK:
            raise ValueError(f"nominal servo: channel {channel} (0..15), range "
                             f"{lower_rad}..{upper_rad} rad (lower <= upper)")
        return cls.from_c(c[0])

    @classmethod
    def from_c(cls, c) -> "ServoJoint":
        return cls(*(getattr(c, f.name) for f in fields(cls)))

    def _c(self):
        c = ffi.new("nl_servo_joint *")
        for f in fields(self):
            setattr(c, f.name, getattr(self, f.name))
        return c

    def us(self, angle_rad: float) -> float:
        """The pulse (us) for a joint angle, within min_us..max_us
        (nl_servo_joint_us)."""
        return float(lib.nl_servo_joint_us(self._c(), angle_rad, ffi.NULL))

    def angle(self, us: float) -> float:
        """The joint angle (rad) a pulse stands for (nl_servo_joint_angle)."""
        return float(lib.nl_servo_joint_angle(self._c(), us))


CALIBRATION_HEADER = """\
; needsbot servo calibration: written by `needsbot servo-cal`, read by the
; firmware (shared/nl_servo.h's key table).  pulse_us = clamp(center_us +
; direction * us_per_rad * angle_rad, min_us, max_us); angle 0 = the
; joint's zero.  calibrated = 0: nobody calibrated the joint yet; the tool
; gave it nominal values (centre {center:g} us, {scale:g} us/rad, direction 1,
; the joint's robot.ini range as limits), and the firmware refuses to drive
; it on a real I2C bus until `needsbot servo-cal` has set its centre
; (calibrated = 1).
""".format(center=NOMINAL_CENTER_US, scale=float(lib.NL_SERVO_NOMINAL_US_PER_RAD))


def calibration_text(joints: Sequence[ServoJoint]) -> str:
    """The file for the twelve joints (JOINT_NAMES order): what the C key
    table reads back to exactly these values."""
    if len(joints) != len(JOINT_NAMES):
        raise ValueError(f"a servo calibration has {len(JOINT_NAMES)} joints, got {len(joints)}")
    lines = [CALIBRATION_HEADER.rstrip("\n")]
    todo = [n for n, s in zip(JOINT_NAMES, joints) if not s.calibrated]
    if todo:
        lines.append(f"; not calibrated yet: {' '.join(todo)}")
    for name, s in zip(JOINT_NAMES, joints):
        lines += ["", f"[servo.{name}]"]
        lines += [f"{f.name} = {_ini_number(v)}" for f, v in zip(fields(s), astuple(s))]
    return "\n".join(lines) + "\n"


def prescale_for(osc_hz: float, frame_hz: float) -> int:
    """PRE_SCALE for a frame rate (nl_servo_prescale): 25 MHz, 50 Hz -> 121."""
    return int(lib.nl_servo_prescale(osc_hz, frame_hz))


class PwmGrid:
    """The PCA9685's frame at one PRE_SCALE value (nl_servo_grid)."""

    def __init__(self, osc_hz: float = OSC_HZ, prescale: Optional[int] = None,
                 frame_hz: Optional[float] = None):
        """Give the prescale (as the chip holds it), or the frame rate it is
        computed for (prescale_for)."""
        if prescale is None:
            if frame_hz is None:
                raise ValueError("PwmGrid: give prescale or frame_hz")
            prescale = prescale_for(osc_hz, frame_hz)
        self.c = ffi.new("nl_servo_grid *")
        if lib.nl_servo_grid_init(self.c, float(osc_hz), int(prescale)) != lib.NL_SERVO_OK:
            raise ValueError(f"PCA9685 grid: oscillator {osc_hz!r} Hz, prescale {prescale!r}: "
                             f"the oscillator must be > 0 Hz and the prescale 3..255")

    @property
    def prescale(self) -> int:
        return int(self.c.prescale)

    @property
    def frame_hz(self) -> float:
        """The frame rate the chip runs (Hz)."""
        return float(self.c.frame_hz)

    @property
    def frame_us(self) -> float:
        return float(self.c.frame_us)

    def count(self, us: float) -> int:
        """The count nearest a pulse (us), 0..4095."""
        return int(lib.nl_servo_grid_count(self.c, us))

    def us(self, count: int) -> float:
        """The pulse (us) of a count; 0 for OFF."""
        return float(lib.nl_servo_grid_us(self.c, count))


class ServoCalibration:
    """A checked servo calibration (``c``: the C struct ``nl_servo_cal *``
    the controller and the simulated servos take)."""

    def __init__(self, path: Optional[os.PathLike] = None):
        """Read and check ``path`` (default: the package's example).
        FileNotFoundError for a missing file; ServoConfigError naming the
        file, section and key otherwise."""
        path = Path(path) if path is not None else DEFAULT_CALIBRATION
        if not path.is_file():
            raise FileNotFoundError(f"{path}: servo calibration not found; fix: give the file "
                                    f"`needsbot servo-cal` wrote, or {DEFAULT_CALIBRATION}")
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as e:
            raise ServoConfigError(f"{path}: cannot read the servo calibration: {e}") from None
        self._parse(text, str(path))

    @classmethod
    def from_joints(cls, joints: Sequence[ServoJoint], where: str) -> "ServoCalibration":
        """The calibration :func:`calibration_text` writes for ``joints``,
        read back through the key table and checked (ServoConfigError
        naming ``where``, the section and key: what the firmware would
        refuse)."""
        self = cls.__new__(cls)
        self._parse(calibration_text(joints), where)
        return self

    def _parse(self, text: str, where: str) -> None:
        # As the firmware reads it (needsbot.core.ini: no section or key twice).
        try:
            items = parse_ini(text, where)
        except IniError as e:
            raise ServoConfigError(str(e)) from None
        self.path = where
        self.c = ffi.new("nl_servo_cal *")
        lib.nl_servo_cal_init(self.c)
        for section, key, value, line in items:
            st = lib.nl_servo_cal_set(self.c, section.encode(), key.encode(), value.encode())
            if st != lib.NL_SERVO_OK:
                raise ServoConfigError(f"{where}:{line}: [{section}] {key} = {value}: "
                                       f"{strerror(st)}")
        sec = ffi.new("const char **")
        key = ffi.new("const char **")
        st = lib.nl_servo_cal_check(self.c, sec, key)
        if st != lib.NL_SERVO_OK:
            at = f"[{_cstr(sec[0])}]" + (f" {_cstr(key[0])}" if key[0] != ffi.NULL else "")
            raise ServoConfigError(f"{where}: {at}: {strerror(st)}")

    @property
    def channels(self) -> List[int]:
        return [int(self.c.joint[j].channel) for j in range(12)]

    def joint(self, j: int):
        """Joint j's servo (``nl_servo_joint``: channel, center_us,
        direction, us_per_rad, min_us, max_us, calibrated)."""
        return self.c.joint[j]

    @property
    def joints(self) -> List[ServoJoint]:
        """The twelve sections' values, in JOINT_NAMES order."""
        return [ServoJoint.from_c(self.c.joint[j]) for j in range(len(JOINT_NAMES))]

    def to_ini(self) -> str:
        """The file's text (calibration_text: what reads back to equal joints)."""
        return calibration_text(self.joints)

    @property
    def uncalibrated(self) -> List[str]:
        """The joints that say calibrated = 0 (nl_servo_cal_uncalibrated)."""
        bits = lib.nl_servo_cal_uncalibrated(self.c)
        return [n for j, n in enumerate(JOINT_NAMES) if bits >> j & 1]

    def angles(self, grid: PwmGrid, counts: Sequence[int]) -> List[float]:
        """The joint angles (rad) channel counts stand for; NaN for a
        channel at OFF (nl_servo_angles)."""
        buf = ffi.new("uint16_t[16]", list(counts))
        out = ffi.new("double[12]")
        lib.nl_servo_angles(self.c, grid.c, buf, out)
        return list(out)

    def counts(self, grid: PwmGrid, robot, targets: Sequence[float]) -> List[int]:
        """The channel counts (OFF on unused channels) for joint targets of
        ``robot`` (needsbot.core.robot.Robot): within the joint limits and the
        pulse limits on the grid (nl_servo_counts)."""
        buf = ffi.new("uint16_t[16]", [OFF] * CHANNELS)
        st = lib.nl_servo_counts(self.c, grid.c, robot.c, [float(t) for t in targets], buf)
        if st < 0:
            raise ServoConfigError(f"{self.path}: {strerror(st)}")
        return list(buf)
