"""A hand-made open-loop trot of the robot: the reference that shows the
model can walk at all (no learning, no sensing).

Diagonal pairs (fl + rr, fr + rl) move in antiphase.  Each foot follows,
in its leg's body-frame x/z around the rest foot position, a stance line
backward (first half of its cycle) and a raised swing forward (second
half): x = x0 + (stride / 2) cos(pi * 2 phase) during stance from front to
back, then back to the front along a half-sine arc of height ``lift``.
Joint targets come from the C inverse kinematics (nl_quad_leg_ik), clamped
to the joint limits, at the 50 Hz control rate.
"""
from __future__ import annotations

import math
from typing import List

import numpy as np

from needsbot.core.robot import Robot
from needsbot.core._nl import ffi, lib

#: phase offset of each leg (fl, fr, rl, rr): diagonal pairs together
TROT_PHASE = (0.0, 0.5, 0.5, 0.0)

#: the reference trot the learners are compared with (compare quadruped,
#: evaluate --robots): 3 Hz, 0.06 m stride, 0.025 m lift; 0.200 m/s on
#: robot.ini's robot
REFERENCE_TROT = {"freq_hz": 3.0, "stride_m": 0.06, "lift_m": 0.025}


class Trot:
    """Targets of an open-loop trot as a function of time."""

    def __init__(self, robot: Robot, freq_hz: float = 2.5, stride_m: float = 0.05,
                 lift_m: float = 0.025):
        self.robot = robot
        self.freq = freq_hz
        self.stride = stride_m
        self.lift = lift_m
        q = ffi.new("double[3]")
        p = ffi.new("double[3]")
        self._rest_feet: List[tuple] = []
        for leg in range(4):
            for k in range(3):
                q[k] = robot.rest[3 * leg + k]
            lib.nl_quad_foot_position(robot.c, leg, q, p)
            self._rest_feet.append((p[0], p[1], p[2]))
        self._p = p
        self._q = q
        self._t = ffi.new("double[12]")

    def foot(self, leg: int, t: float):
        x0, y0, z0 = self._rest_feet[leg]
        ph = (self.freq * t + TROT_PHASE[leg]) % 1.0
        if ph < 0.5:  # stance: front -> back on the ground
            s = ph / 0.5
            return x0 + self.stride * (0.5 - s), y0, z0
        s = (ph - 0.5) / 0.5  # swing: back -> front in the air
        return x0 + self.stride * (s - 0.5), y0, z0 + self.lift * math.sin(math.pi * s)

    def targets(self, t: float) -> np.ndarray:
        out = np.array(self.robot.rest, dtype=np.float64)
        for leg in range(4):
            self._p[0], self._p[1], self._p[2] = self.foot(leg, t)
            if lib.nl_quad_leg_ik(self.robot.c, leg, self._p, self._q) == 0:
                out[3 * leg:3 * leg + 3] = (self._q[0], self._q[1], self._q[2])
        for j in range(12):
            out[j] = min(max(out[j], self.robot.lower[j]), self.robot.upper[j])
        return out
