"""The robot description (shared/robot.ini) in Python, and its URDF.

robot.ini is read with ``configparser`` and every key is handed to the C key
table ``nl_quad_robot_set`` (shared/nl_quad.c), the same one the firmware's
inih handler calls, so Python and C accept exactly the same files.  Errors
name the file, the section, the key and the fix.

The URDF is generated from the description (:func:`urdf_text`), never kept
by hand; tests/sim/test_quad_robot.py checks that PyBullet's view of it
agrees with robot.ini and with the C kinematics.
"""
from __future__ import annotations

import configparser
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import List, Optional, Sequence, Tuple

from trainer._nl import ffi, lib

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_ROBOT_INI = ROOT / "shared" / "robot.ini"

LEGS = ("fl", "fr", "rl", "rr")
JOINT_KINDS = ("abd", "hip", "knee")
JOINT_NAMES = tuple(f"{leg}_{kind}" for leg in LEGS for kind in JOINT_KINDS)

assert lib.NL_QUAD_JOINTS == 12 and lib.NL_QUAD_LEGS == 4, \
    "trainer/cdef/20_quad.h assumes 12 joints and 4 legs"
assert lib.NL_QUAD_NAME_LEN == 32, "trainer/cdef/20_quad.h assumes NL_QUAD_NAME_LEN == 32"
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
        raise RobotConfigError(f"{path}: robot description not found; pass the path "
                               f"of a robot.ini (the project's is {DEFAULT_ROBOT_INI})")
    cp = configparser.ConfigParser(interpolation=None, inline_comment_prefixes=None,
                                   comment_prefixes=(";", "#"), strict=True)
    try:
        cp.read(path)
    except configparser.Error as e:
        raise RobotConfigError(f"{path}: not a valid INI file: {e}") from None
    c = ffi.new("nl_quad_robot *")
    lib.nl_quad_robot_init(c)
    for section in cp.sections():
        for key, value in cp[section].items():
            st = lib.nl_quad_robot_set(c, section.encode(), key.encode(), value.encode())
            if st == lib.NL_QUAD_ESECTION:
                raise RobotConfigError(
                    f"{path}: unknown section [{section}]: check its spelling (sections: robot, "
                    f"body, leg, servo, sensors, joint.<name> with name one of "
                    f"{', '.join(JOINT_NAMES)})")
            if st == lib.NL_QUAD_EKEY:
                raise RobotConfigError(
                    f"{path}: unknown key {key!r} in [{section}]: check its spelling against "
                    f"{DEFAULT_ROBOT_INI.name} or remove it")
            if st != lib.NL_QUAD_OK:
                raise RobotConfigError(f"{path}: [{section}] {key} = {value!r}: {quad_strerror(st)}")
    sec = ffi.new("const char **")
    key = ffi.new("const char **")
    st = lib.nl_quad_robot_check(c, sec, key)
    if st != lib.NL_QUAD_OK:
        where = f"[{_cstr(sec[0])}] {_cstr(key[0])}"
        if st == lib.NL_QUAD_EMISSING and _cstr(sec[0]).startswith("joint."):
            missing = _cstr(sec[0])
            if not cp.has_section(missing):
                raise RobotConfigError(f"{path}: missing joint section [{missing}]: every joint "
                                       f"({', '.join(JOINT_NAMES)}) needs channel, lower_rad, "
                                       f"upper_rad, rest_rad")
        raise RobotConfigError(f"{path}: {where}: {quad_strerror(st)}")
    return Robot(path=str(path), c=c, name=ffi.string(c.name).decode(),
                 lower=tuple(c.lower_rad), upper=tuple(c.upper_rad), rest=tuple(c.rest_rad),
                 channels=tuple(c.channel))


# ---- URDF -------------------------------------------------------------------

def _box_inertia(m, x, y, z):
    return (m * (y * y + z * z) / 12.0, m * (x * x + z * z) / 12.0, m * (x * x + y * y) / 12.0)


def _cyl_inertia(m, r, length):
    """Cylinder along z."""
    ixx = m * (3 * r * r + length * length) / 12.0
    return (ixx, ixx, m * r * r / 2.0)


def _inertial(m, xyz, inertia):
    ixx, iyy, izz = inertia
    return (f'    <inertial><origin xyz="{xyz[0]:.6g} {xyz[1]:.6g} {xyz[2]:.6g}"/>'
            f'<mass value="{m:.6g}"/>'
            f'<inertia ixx="{ixx:.6g}" ixy="0" ixz="0" iyy="{iyy:.6g}" iyz="0" izz="{izz:.6g}"/>'
            f'</inertial>\n')


def _geom_pair(geom: str, xyz, rpy=(0.0, 0.0, 0.0), material: str = "") -> str:
    o = (f'<origin xyz="{xyz[0]:.6g} {xyz[1]:.6g} {xyz[2]:.6g}" '
         f'rpy="{rpy[0]:.6g} {rpy[1]:.6g} {rpy[2]:.6g}"/>')
    mat = f'<material name="{material}"/>' if material else ""
    return (f"    <visual>{o}<geometry>{geom}</geometry>{mat}</visual>\n"
            f"    <collision>{o}<geometry>{geom}</geometry></collision>\n")


def urdf_text(robot: Robot) -> str:
    """URDF of the robot: a box body and per leg abduction link, thigh and
    shank (with a sphere foot), revolute joints in the project's order with
    robot.ini's limits, stall torque and speed."""
    r = robot
    bl, bw, bh = r.body_length_m, r.body_width_m, r.body_height_m
    rad = r.link_radius_m
    out = ['<?xml version="1.0"?>\n',
           f'<!-- generated from {Path(r.path).name} by sim/quadruped/robot.py; do not edit -->\n',
           f'<robot name="{r.name}">\n',
           '  <material name="body"><color rgba="0.2 0.4 0.8 1"/></material>\n',
           '  <material name="leg"><color rgba="0.15 0.15 0.15 1"/></material>\n',
           '  <material name="foot"><color rgba="0.9 0.4 0.1 1"/></material>\n',
           '  <link name="base">\n',
           _inertial(r.body_mass_kg, (0, 0, 0), _box_inertia(r.body_mass_kg, bl, bw, bh)),
           _geom_pair(f'<box size="{bl:.6g} {bw:.6g} {bh:.6g}"/>', (0, 0, 0), material="body"),
           '  </link>\n']
    for li, leg in enumerate(LEGS):
        sx = 1.0 if li < 2 else -1.0
        sy = 1.0 if li % 2 == 0 else -1.0
        names = [f"{leg}_{k}" for k in JOINT_KINDS]
        j0 = 3 * li
        off = r.abd_offset_m
        u, lo = r.upper_m, r.lower_m
        # Abduction link: a short bar from the abduction axis out to the hip
        # pitch axis (carries the hip servo).
        out += [f'  <link name="{leg}_abd_link">\n',
                _inertial(r.abd_mass_kg, (0, sy * off / 2, 0),
                          _box_inertia(r.abd_mass_kg, 2 * rad, max(off, 2 * rad), 2 * rad)),
                _geom_pair(f'<box size="{2 * rad:.6g} {max(off, 2 * rad):.6g} {2 * rad:.6g}"/>',
                           (0, sy * off / 2, 0), material="leg"),
                '  </link>\n',
                f'  <link name="{leg}_upper_link">\n',
                # The knee servo sits near the hip (it drives the knee
                # through a pull rod): the thigh's centre of mass is u/4
                # below the hip axis.
                _inertial(r.upper_mass_kg, (0, 0, -u / 4), _cyl_inertia(r.upper_mass_kg, rad, u)),
                _geom_pair(f'<cylinder radius="{rad:.6g}" length="{u:.6g}"/>', (0, 0, -u / 2),
                           material="leg"),
                '  </link>\n',
                f'  <link name="{leg}_lower_link">\n',
                '    <contact><lateral_friction value="%.6g"/></contact>\n' % r.foot_friction,
                _inertial(r.lower_mass_kg, (0, 0, -lo / 2), _cyl_inertia(r.lower_mass_kg, rad, lo)),
                _geom_pair(f'<cylinder radius="{0.75 * rad:.6g}" length="{lo:.6g}"/>',
                           (0, 0, -lo / 2), material="leg"),
                _geom_pair(f'<sphere radius="{r.foot_radius_m:.6g}"/>', (0, 0, -lo), material="foot"),
                '  </link>\n']
        joints = [
            (names[0], "base", f"{leg}_abd_link", (sx * r.hip_x_m, sy * r.hip_y_m, r.hip_z_m), "1 0 0"),
            (names[1], f"{leg}_abd_link", f"{leg}_upper_link", (0, sy * off, 0), "0 1 0"),
            (names[2], f"{leg}_upper_link", f"{leg}_lower_link", (0, 0, -u), "0 1 0"),
        ]
        for k, (jn, parent, child, xyz, axis) in enumerate(joints):
            out.append(
                f'  <joint name="{jn}" type="revolute">'
                f'<parent link="{parent}"/><child link="{child}"/>'
                f'<origin xyz="{xyz[0]:.6g} {xyz[1]:.6g} {xyz[2]:.6g}"/><axis xyz="{axis}"/>'
                f'<limit lower="{r.lower[j0 + k]:.6g}" upper="{r.upper[j0 + k]:.6g}" '
                f'effort="{r.c.stall_torque_nm[j0 + k]:.6g}" '
                f'velocity="{r.c.speed_rad_s[j0 + k]:.6g}"/>'
                f'<dynamics damping="0.0" friction="0.0"/></joint>\n')
    out.append("</robot>\n")
    return "".join(out)


def write_urdf(robot: Robot, directory: Optional[os.PathLike] = None) -> str:
    """Write the URDF to a file in ``directory`` and return its path
    (default: a new temporary directory, which the caller removes)."""
    directory = Path(directory) if directory else Path(tempfile.mkdtemp(prefix="needsbot-urdf-"))
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{robot.name}.urdf"
    path.write_text(urdf_text(robot))
    return str(path)
