"""The IMU settings file (imu.ini: [imu] and [calibration]) in Python.

Every key goes through the C key table of shared/nl_imu.c
(``nl_imu_cfg_set``), the one the firmware's inih handler calls
(firmware/fw_config.c ``fw_imu_load``), so the bring-up tools and the
robot accept exactly the same files; the defaults are the C's
(``nl_imu_cfg_default``).  :meth:`ImuSettings.to_ini` writes what the table
reads back (numbers as Python ``repr``, which ``strtod`` reads to the same
double), and :meth:`ImuSettings.check` runs that text through the table, so
nothing is written that the firmware would refuse.  Errors name the file,
the section, the key, the problem and the fix.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import List, Tuple

from needsbot.core._nl import ffi, lib
from needsbot.core.ini import IniError, parse_ini
from needsbot.core.mpu import TYPES


class ImuSettingsError(ValueError):
    """imu.ini has an unknown section or key, or a bad value."""


def _cstr(p) -> str:
    return ffi.string(p).decode() if p != ffi.NULL else ""


def _c_defaults():
    c = ffi.new("nl_imu_cfg *")
    lib.nl_imu_cfg_default(c)
    return c


_DEFAULT = _c_defaults()

HEADER = ("; needsbot IMU settings and calibration (written by needsbot imu,\n"
          "; read by the firmware). Units: rad/s, m/s^2, uT.\n")


@dataclass
class ImuSettings:
    """The keys of imu.ini (shared/nl_imu.h ``nl_imu_cfg`` says each one's
    form and range).  ``address`` 0: not set, the firmware probes 0x68 then
    0x69 (the file then has no address line)."""
    type: str = TYPES[_DEFAULT.type]
    bus: int = _DEFAULT.bus
    address: int = _DEFAULT.address
    sample_rate_hz: int = _DEFAULT.sample_rate_hz
    gyro_range_dps: int = _DEFAULT.gyro_range_dps
    accel_range_g: int = _DEFAULT.accel_range_g
    dlpf_hz: int = _DEFAULT.dlpf_hz
    gyro_bias: List[float] = field(default_factory=lambda: list(_DEFAULT.gyro_bias))
    accel_offset: List[float] = field(default_factory=lambda: list(_DEFAULT.accel_offset))
    accel_scale: List[float] = field(default_factory=lambda: list(_DEFAULT.accel_scale))
    calibrated: int = _DEFAULT.calibrated
    mag_gain: float = _DEFAULT.mag_gain
    mag_offset: List[float] = field(default_factory=lambda: list(_DEFAULT.mag_offset))

    def to_ini(self) -> str:
        """The file's text (what ``load`` reads back to equal settings)."""
        lines = [HEADER + "[imu]", f"type = {self.type}", f"bus = {self.bus}"]
        if self.address:
            lines.append(f"address = 0x{self.address:02x}")
        lines += [f"sample_rate_hz = {self.sample_rate_hz}",
                  f"gyro_range_dps = {self.gyro_range_dps}",
                  f"accel_range_g = {self.accel_range_g}",
                  f"dlpf_hz = {self.dlpf_hz}", f"mag_gain = {float(self.mag_gain)!r}",
                  "", "[calibration]"]
        for name, vec in (("gyro_bias", self.gyro_bias), ("accel_offset", self.accel_offset),
                          ("accel_scale", self.accel_scale)):
            for axis, v in zip("xyz", vec):
                lines.append(f"{name}_{axis} = {float(v)!r}")
        lines.append(f"calibrated = {self.calibrated}")
        for axis, v in zip("xyz", self.mag_offset):
            lines.append(f"mag_offset_{axis} = {float(v)!r}")
        return "\n".join(lines) + "\n"

    def check(self, where: str = "IMU settings") -> None:
        """Refuse what the firmware would refuse: the text of
        :meth:`to_ini` through the C key table (ImuSettingsError naming
        ``where``, the key and the fix)."""
        parse_imu_settings(self.to_ini(), where)

    @classmethod
    def load(cls, path: os.PathLike) -> "ImuSettings":
        """Read and check imu.ini (every key is optional)."""
        try:
            with open(path, encoding="utf-8") as f:
                text = f.read()
        except OSError as e:
            raise ImuSettingsError(f"{path}: cannot read the IMU settings: {e.strerror or e}; "
                                   "fix: give the path of an imu.ini, or run `needsbot imu` "
                                   "to create one") from None
        return parse_imu_settings(text, str(path))


def _items(text: str, where: str) -> List[Tuple[str, str, str, int]]:
    # As the firmware reads it (needsbot.core.ini: no section or key twice).
    try:
        return parse_ini(text, where)
    except IniError as e:
        raise ImuSettingsError(str(e)) from None


def parse_imu_settings(text: str, where: str) -> ImuSettings:
    """Settings from the text of an imu.ini (``where`` names it in errors)."""
    c = _c_defaults()
    for section, key, value, line in _items(text, where):
        st = lib.nl_imu_cfg_set(c, section.encode(), key.encode(), value.encode())
        if st != lib.NL_IMU_OK:
            raise ImuSettingsError(
                f"{where}:{line}: [{section}] {key} = {value}: {_cstr(lib.nl_imu_strerror(st))}; fix: "
                f"{_cstr(lib.nl_imu_cfg_rule(section.encode(), key.encode()))}")
    return ImuSettings(type=TYPES[c.type], bus=c.bus, address=c.address,
                       sample_rate_hz=c.sample_rate_hz, gyro_range_dps=c.gyro_range_dps,
                       accel_range_g=c.accel_range_g, dlpf_hz=c.dlpf_hz,
                       gyro_bias=list(c.gyro_bias), accel_offset=list(c.accel_offset),
                       accel_scale=list(c.accel_scale), calibrated=c.calibrated,
                       mag_gain=c.mag_gain, mag_offset=list(c.mag_offset))
