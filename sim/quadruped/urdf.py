"""The URDF of the robot, generated from its description (robot.ini via
needsbot.core.robot), never kept by hand; tests/sim/test_quad_robot.py
checks that PyBullet's view of it agrees with robot.ini and with the C
kinematics.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Optional

from needsbot.core.robot import JOINT_KINDS, LEGS, Robot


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


def urdf_text(robot: Robot, body_mass_kg: Optional[float] = None,
              body_com=(0.0, 0.0, 0.0), foot_friction: Optional[float] = None,
              friction_anchor: bool = False) -> str:
    """URDF of the robot: a box body and per leg abduction link, thigh and
    shank (with a sphere foot), revolute joints in the project's order with
    robot.ini's limits, stall torque and speed.  A randomised robot
    (sim/quadruped/robots.py) passes its torso mass (kg), the torso's
    centre of mass in the body frame (m) and its foot friction; the
    defaults are robot.ini's.  friction_anchor: the feet grip where they
    touched down (QuadrupedBody's stand_anchors, off by default)."""
    r = robot
    mass = r.body_mass_kg if body_mass_kg is None else float(body_mass_kg)
    friction = r.foot_friction if foot_friction is None else float(foot_friction)
    bl, bw, bh = r.body_length_m, r.body_width_m, r.body_height_m
    rad = r.link_radius_m
    out = ['<?xml version="1.0"?>\n',
           f'<!-- generated from {Path(r.path).name} by needsbot.sim.quadruped.urdf; do not edit -->\n',
           f'<robot name="{r.name}">\n',
           '  <material name="body"><color rgba="0.2 0.4 0.8 1"/></material>\n',
           '  <material name="leg"><color rgba="0.15 0.15 0.15 1"/></material>\n',
           '  <material name="foot"><color rgba="0.9 0.4 0.1 1"/></material>\n',
           '  <link name="base">\n',
           _inertial(mass, tuple(body_com), _box_inertia(mass, bl, bw, bh)),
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
                # friction_anchor: the rubber pad grips where it touched
                # down.  Without it Bullet's point contacts let the standing
                # robot creep round its vertical axis at 0.016 rad/s
                # (measured over the start-up), which the start-up gyro
                # bias then took for the sensor's bias and the heading
                # drifted by (0.0005 rad/s with it).
                '    <contact><lateral_friction value="%.6g"/>%s</contact>\n'
                % (friction, "<friction_anchor/>" if friction_anchor else ""),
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


def write_urdf(robot: Robot, directory: Optional[os.PathLike] = None, **kw) -> str:
    """Write the URDF (``kw``: :func:`urdf_text`'s) to a file in
    ``directory`` and return its path (default: a new temporary directory,
    which the caller removes)."""
    directory = Path(directory) if directory else Path(tempfile.mkdtemp(prefix="needsbot-urdf-"))
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{robot.name}.urdf"
    path.write_text(urdf_text(robot, **kw))
    return str(path)
