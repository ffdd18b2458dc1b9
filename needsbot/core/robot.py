"""The robot description (shared/robot.ini) in Python.

robot.ini is read by the firmware's rules (needsbot.core.ini: no section or
key twice) and every key is handed to the C key table ``nl_quad_robot_set``
(shared/nl_quad.c), the same one the firmware's inih handler calls, so
Python and C accept exactly the same files.  Errors name the file, the
line, the section, the key and the fix, in one line.  The simulator builds
its URDF from it (needsbot.sim.quadruped.urdf); the bring-up tools read
joint limits and channels from it.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import List, Optional, Sequence, Tuple

from needsbot import data_file
from needsbot.core._nl import ffi, lib
from needsbot.core.ini import IniError, read_ini, with_fix

#: the project's robot description, shipped with the package
DEFAULT_ROBOT_INI = data_file("robot.ini")

LEGS = ("fl", "fr", "rl", "rr")
JOINT_KINDS = ("abd", "hip", "knee")
JOINT_NAMES = tuple(f"{leg}_{kind}" for leg in LEGS for kind in JOINT_KINDS)

assert lib.NL_QUAD_JOINTS == 12 and lib.NL_QUAD_LEGS == 4, \
    "the project's joint order assumes 12 joints and 4 legs"
assert tuple(ffi.string(lib.nl_quad_joint_name(j)).decode() for j in range(12)) == JOINT_NAMES


class RobotConfigError(ValueError):
    """robot.ini is missing a key, has an unknown one or a bad value."""


def _cstr(p) -> str:
    return ffi.string(p).decode() if p != ffi.NULL else ""


def quad_strerror(code: int) -> str:
    """Message of an nl_quad status code."""
    return _cstr(lib.nl_quad_strerror(code))


@dataclass(frozen=True)
class Robot:
    """A checked robot description.

    ``c`` is the C struct (``nl_quad_robot *``) that sensing and primitive
    sets take; the Python attributes are copies for convenience."""

    path: str
    c: object
    name: str
    lower: Tuple[float, ...]
    upper: Tuple[float, ...]
    rest: Tuple[float, ...]
    channels: Tuple[int, ...]

    def __getattr__(self, item):
        # Scalar fields of the C struct: robot.upper_m, robot.body_mass_kg ...
        if item == "c" or item.startswith("__"):
            raise AttributeError(item)
        return getattr(self.c, item)

    @property
    def stand_height(self) -> float:
        """Body-centre height of the rest pose on flat ground (m)."""
        return lib.nl_quad_stand_height(self.c)

    @property
    def total_mass(self) -> float:
        return self.body_mass_kg + 4 * (self.abd_mass_kg + self.upper_mass_kg + self.lower_mass_kg)

    def foot_position(self, leg: int, q: Sequence[float]) -> Tuple[float, float, float]:
        """Foot centre of ``leg`` in the body frame for its (abd, hip, knee)."""
        qq = ffi.new("double[3]", list(q))
        p = ffi.new("double[3]")
        st = lib.nl_quad_foot_position(self.c, leg, qq, p)
        if st != 0:
            raise ValueError(quad_strerror(st))
        return (p[0], p[1], p[2])


def load_robot(path: Optional[os.PathLike] = None) -> Robot:
    """Read and check robot.ini (default shared/robot.ini).

    Raises :class:`RobotConfigError` naming the file, section and key for a
    missing file, an unknown section or key, a bad value, a missing key,
    reversed limits, a rest pose outside its limits or a doubled channel.
    """
    path = Path(path) if path is not None else DEFAULT_ROBOT_INI
    if not path.is_file():
        raise RobotConfigError(f"{path}: robot description not found; fix: pass the path "
                               f"of a robot.ini (the project's is {DEFAULT_ROBOT_INI})")
    try:
        _, items = read_ini(path, "robot description",
                            f"pass the path of a robot.ini (the project's is {DEFAULT_ROBOT_INI})")
    except IniError as e:
        raise RobotConfigError(str(e)) from None
    c = ffi.new("nl_quad_robot *")
    lib.nl_quad_robot_init(c)
    sections = {it.section for it in items}
    for section, key, value, line in items:
        st = lib.nl_quad_robot_set(c, section.encode(), key.encode(), value.encode())
        at = f"{path}:{line}"
        if st == lib.NL_QUAD_ESECTION:
            raise RobotConfigError(
                f"{at}: unknown section [{section}]; fix: check its spelling (sections: robot, "
                f"body, leg, servo, sensors, joint.<name> with name one of "
                f"{', '.join(JOINT_NAMES)})")
        if st == lib.NL_QUAD_EKEY:
            raise RobotConfigError(
                f"{at}: unknown key {key!r} in [{section}]; fix: check its spelling against "
                f"{DEFAULT_ROBOT_INI.name} or remove it")
        if st != lib.NL_QUAD_OK:
            raise RobotConfigError(f"{at}: [{section}] {key} = {value!r}: "
                                   f"{with_fix(quad_strerror(st))}")
    sec = ffi.new("const char **")
    key = ffi.new("const char **")
    st = lib.nl_quad_robot_check(c, sec, key)
    if st != lib.NL_QUAD_OK:
        where = f"[{_cstr(sec[0])}] {_cstr(key[0])}"
        if st == lib.NL_QUAD_EMISSING and _cstr(sec[0]).startswith("joint."):
            missing = _cstr(sec[0])
            if missing not in sections:
                raise RobotConfigError(f"{path}: missing joint section [{missing}]; fix: add "
                                       f"it: every joint ({', '.join(JOINT_NAMES)}) needs "
                                       f"channel, lower_rad, upper_rad, rest_rad")
        raise RobotConfigError(f"{path}: {where}: {with_fix(quad_strerror(st))}")
    return Robot(path=str(path), c=c, name=ffi.string(c.name).decode(),
                 lower=tuple(c.lower_rad), upper=tuple(c.upper_rad), rest=tuple(c.rest_rad),
                 channels=tuple(c.channel))
