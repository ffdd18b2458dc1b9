"""Robots, not a robot: per-episode randomisation of the simulated robot.

A *robot* here is a named distribution of differences from shared/robot.ini
(sim/quadruped/robots.ini: the keys, their ranges and what each range is
based on).  :func:`resolve` turns a ``--robots`` spec into robots; every
episode :meth:`RobotSpec.draw` draws one :class:`RobotDraw` from a seed
derived from the episode's (:func:`draw_rng`), and
:class:`needsbot.sim.quadruped.body.QuadrupedBody` builds that robot's
physics and chips.  ``none`` is robot.ini itself: no draw, today's body
bit for bit.

Spec grammar: ``none``; ``NAME`` (a [robot.NAME] or [set.NAME] of the
project's robots.ini); ``NAME,NAME,...``; ``FILE:NAME...`` for another
robots file.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

#: the project's robots file, shipped with the package
DEFAULT_ROBOTS_INI = Path(str(resources.files("needsbot.sim.quadruped").joinpath("robots.ini")))

#: keys of one [robot.NAME] section: (per servo?, lowest allowed, highest allowed)
KEYS: Dict[str, Tuple[bool, float, float]] = {
    "mass_scale": (False, 0.2, 5.0),
    "com_x_m": (False, -0.05, 0.05),
    "com_y_m": (False, -0.03, 0.03),
    "friction_scale": (False, 0.05, 3.0),
    "torque_scale": (True, 0.05, 3.0),
    "speed_scale": (True, 0.05, 3.0),
    "deadband_us": (True, 0.0, 50.0),
    "zero_offset_deg": (True, -20.0, 20.0),
    "latency_ms": (False, 0.0, 200.0),
    "imu_noise": (False, 0.0, 1.0),
    "imu_bias": (False, 0.0, 1.0),
    "imu_tilt_deg": (False, -20.0, 20.0),
    "floor_bump_m": (False, 0.0, 0.05),
    "floor_cell_m": (False, 0.01, 0.5),
}

#: the seed stream a robot draw takes (any fixed word; "robo" in ASCII), so
#: that it is independent of the episode's sensor noise stream
ROBOT_STREAM = 0x726F626F


class RobotsConfigError(ValueError):
    """A bad robots file or --robots spec (the message names file, line,
    key and the fix)."""


@dataclass(frozen=True)
class RobotDraw:
    """One drawn robot: concrete values of every key (the nominal ones for
    keys its section does not set)."""

    name: str = "none"
    mass_scale: float = 1.0
    com_x_m: float = 0.0
    com_y_m: float = 0.0
    friction_scale: float = 1.0
    torque_scale: Tuple[float, ...] = (1.0,) * 12
    speed_scale: Tuple[float, ...] = (1.0,) * 12
    deadband_us: Optional[Tuple[float, ...]] = None   # None: robot.ini's deadband_rad
    zero_offset_rad: Tuple[float, ...] = (0.0,) * 12
    latency_s: float = 0.0
    imu_noise: Optional[float] = None                 # None: the body's own setting
    imu_bias: Optional[float] = None
    imu_tilt_rad: Tuple[float, float] = (0.0, 0.0)
    floor_bump_m: float = 0.0
    floor_cell_m: float = 0.05
    floor_seed: int = 0

    @property
    def world_changes(self) -> bool:
        """Whether the PyBullet world differs from robot.ini's (mass,
        centre of mass, friction, floor): the body rebuilds it."""
        return (self.mass_scale != 1.0 or self.com_x_m != 0.0 or self.com_y_m != 0.0
                or self.friction_scale != 1.0 or self.floor_bump_m > 0.0)


@dataclass(frozen=True)
class RobotSpec:
    """One [robot.NAME]: per key a value or a (lo, hi) range."""

    name: str
    values: Dict[str, Tuple[float, float]] = field(default_factory=dict)
    where: str = ""

    def draw(self, rng: np.random.Generator) -> RobotDraw:
        """A robot of this distribution (uniform within every range; the
        per-servo keys one draw per servo)."""
        v = self.values

        def one(key, default):
            if key not in v:
                return default
            lo, hi = v[key]
            return float(lo) if lo == hi else float(rng.uniform(lo, hi))

        def twelve(key, default):
            if key not in v:
                return None if default is None else (default,) * 12
            lo, hi = v[key]
            if lo == hi:
                return (float(lo),) * 12
            return tuple(float(x) for x in rng.uniform(lo, hi, 12))

        offsets = twelve("zero_offset_deg", 0.0)
        tilt = (one("imu_tilt_deg", 0.0), one("imu_tilt_deg", 0.0))
        return RobotDraw(
            name=self.name,
            mass_scale=one("mass_scale", 1.0),
            com_x_m=one("com_x_m", 0.0),
            com_y_m=one("com_y_m", 0.0),
            friction_scale=one("friction_scale", 1.0),
            torque_scale=twelve("torque_scale", 1.0),
            speed_scale=twelve("speed_scale", 1.0),
            deadband_us=twelve("deadband_us", None),
            zero_offset_rad=tuple(math.radians(o) for o in offsets),
            latency_s=one("latency_ms", 0.0) / 1000.0,
            imu_noise=one("imu_noise", None),
            imu_bias=one("imu_bias", None),
            imu_tilt_rad=(math.radians(tilt[0]), math.radians(tilt[1])),
            floor_bump_m=one("floor_bump_m", 0.0),
            floor_cell_m=one("floor_cell_m", 0.05),
            floor_seed=int(rng.integers(0, 2 ** 31)),
        )

    def describe(self) -> str:
        """The section's keys as ``key=value`` / ``key=lo..hi``."""
        parts = []
        for k, (lo, hi) in self.values.items():
            parts.append(f"{k}={lo:g}" if lo == hi else f"{k}={lo:g}..{hi:g}")
        return " ".join(parts) if parts else "robot.ini"


def draw_rng(seed: Optional[int]) -> np.random.Generator:
    """The generator of an episode's robot draw: from the episode seed on a
    stream of its own (None: fresh entropy)."""
    if seed is None:
        return np.random.default_rng()
    return np.random.default_rng([ROBOT_STREAM, int(seed)])


@dataclass
class RobotsFile:
    """A parsed robots file: robots and sets by name."""

    path: Path
    robots: Dict[str, RobotSpec]
    sets: Dict[str, List[str]]


_SECTION = re.compile(r"^\[(robot|set)\.([A-Za-z0-9_-]+)\]$")


def read_robots(path: Optional[Path] = None) -> RobotsFile:
    """Parse a robots file (default the project's).  RobotsConfigError
    naming file, line and key, and the fix, for anything wrong."""
    path = Path(path) if path is not None else DEFAULT_ROBOTS_INI
    try:
        lines = path.read_text().splitlines()
    except OSError as e:
        raise RobotsConfigError(f"{path}: cannot read the robots file ({e.strerror}); fix: "
                                f"pass an existing file as FILE:NAME (the project's is "
                                f"{DEFAULT_ROBOTS_INI})") from None
    raw: Dict[str, Dict[str, Tuple[str, int]]] = {}
    kinds: Dict[str, str] = {}
    lines_of: Dict[str, int] = {}
    cur: Optional[str] = None
    for n, line in enumerate(lines, 1):
        s = line.strip()
        at = f"{path}:{n}"
        if not s or s[0] in ";#":
            continue
        if s.startswith("["):
            m = _SECTION.match(s)
            if not m:
                raise RobotsConfigError(f"{at}: section {s}: fix: use [robot.NAME] or "
                                        f"[set.NAME] (NAME of letters, digits, _ and -)")
            cur = f"{m.group(1)}.{m.group(2)}"
            if m.group(2) == "none":
                raise RobotsConfigError(f"{at}: [{cur}]: 'none' is robot.ini itself; "
                                        f"fix: choose another name")
            if m.group(2) in kinds:
                raise RobotsConfigError(f"{at}: [{cur}] given twice (first at line "
                                        f"{lines_of[m.group(2)]}); fix: merge or rename one")
            kinds[m.group(2)] = m.group(1)
            lines_of[m.group(2)] = n
            raw[m.group(2)] = {}
            continue
        if "=" not in s:
            raise RobotsConfigError(f"{at}: {s!r} is not 'key = value'; fix: write key = "
                                    f"value, or start the line with ; for a comment")
        if cur is None:
            raise RobotsConfigError(f"{at}: key before any section; fix: put it under "
                                    f"[robot.NAME]")
        key, value = (t.strip() for t in s.split("=", 1))
        name = cur.split(".", 1)[1]
        if key in raw[name]:
            raise RobotsConfigError(f"{at}: [{cur}] {key} given twice (first at line "
                                    f"{raw[name][key][1]}); fix: keep one")
        raw[name][key] = (value, n)
    robots: Dict[str, RobotSpec] = {}
    sets: Dict[str, List[str]] = {}
    for name, kind in kinds.items():
        if kind == "set":
            keys = raw[name]
            if set(keys) != {"robots"}:
                bad = sorted(set(keys) - {"robots"})
                ln = keys[bad[0]][1] if bad else lines_of[name]
                raise RobotsConfigError(f"{path}:{ln}: [set.{name}] takes one key, robots = "
                                        f"NAME NAME ...; fix: remove "
                                        f"{bad[0] if bad else 'nothing, add robots ='}")
            sets[name] = keys["robots"][0].split()
            continue
        robots[name] = _robot(path, name, raw, kinds, lines_of, [])
    for name, members in sets.items():
        for m in members:
            if m not in robots:
                raise RobotsConfigError(
                    f"{path}:{raw[name]['robots'][1]}: [set.{name}] robots: no [robot.{m}]; "
                    f"fix: one of {', '.join(sorted(robots))}")
        if not members:
            raise RobotsConfigError(f"{path}:{raw[name]['robots'][1]}: [set.{name}] robots is "
                                    f"empty; fix: name at least one robot")
    return RobotsFile(path, robots, sets)


def _robot(path, name, raw, kinds, lines_of, chain) -> RobotSpec:
    """One [robot.NAME] with its ``like`` chain resolved."""
    if name in chain:
        raise RobotsConfigError(f"{path}:{lines_of[name]}: [robot.{name}] like: a cycle "
                                f"({' -> '.join(chain + [name])}); fix: break it")
    values: Dict[str, Tuple[float, float]] = {}
    keys = raw[name]
    if "like" in keys:
        base, ln = keys["like"]
        if kinds.get(base) != "robot":
            raise RobotsConfigError(f"{path}:{ln}: [robot.{name}] like = {base}: no "
                                    f"[robot.{base}]; fix: name a robot of this file")
        values.update(_robot(path, base, raw, kinds, lines_of, chain + [name]).values)
    for key, (value, ln) in keys.items():
        if key == "like":
            continue
        at = f"{path}:{ln}: [robot.{name}] {key}"
        if key not in KEYS:
            raise RobotsConfigError(f"{at}: unknown key; fix: one of like, "
                                    f"{', '.join(KEYS)}")
        parts = value.split()
        try:
            nums = [float(p) for p in parts]
        except ValueError:
            nums = []
        if len(nums) not in (1, 2) or not all(math.isfinite(x) for x in nums):
            raise RobotsConfigError(f"{at} = {value!r}: not a number or a range; fix: one "
                                    f"number, or two (lo hi)")
        lo, hi = nums[0], nums[-1]
        _, vmin, vmax = KEYS[key]
        if lo > hi:
            raise RobotsConfigError(f"{at} = {value}: lo > hi; fix: write {hi:g} {lo:g}")
        if lo < vmin or hi > vmax:
            raise RobotsConfigError(f"{at} = {value}: outside {vmin:g} .. {vmax:g}; fix: a "
                                    f"value in that range")
        values[key] = (lo, hi)
    return RobotSpec(name, values, f"{path}:{lines_of[name]}")


def resolve(spec: Optional[str]) -> List[Optional[RobotSpec]]:
    """The robots a ``--robots`` spec names, in order (a set expands to its
    robots); ``none`` (or None, or "") is ``[None]``: robot.ini itself."""
    if spec is None or spec.strip() in ("", "none"):
        return [None]
    spec = spec.strip()
    path: Optional[Path] = None
    names = spec
    if ":" in spec:
        f, names = spec.rsplit(":", 1)
        path = Path(f)
    rf = read_robots(path)
    out: List[Optional[RobotSpec]] = []
    for n in (x.strip() for x in names.split(",")):
        if n == "none":
            out.append(None)
        elif n in rf.robots:
            out.append(rf.robots[n])
        elif n in rf.sets:
            out.extend(rf.robots[m] for m in rf.sets[n])
        else:
            raise RobotsConfigError(
                f"--robots {spec}: no robot or set {n!r} in {rf.path}; fix: none, or one of "
                f"{', '.join(sorted(rf.robots))} (robots), {', '.join(sorted(rf.sets))} (sets)")
    return out


def resolve_one(spec: Optional[str]) -> Optional[RobotSpec]:
    """The single robot of a spec (training draws from one distribution)."""
    robots = resolve(spec)
    if len(robots) != 1:
        raise RobotsConfigError(f"--robots {spec}: names {len(robots)} robots; fix: name one "
                                f"robot (a set is for needsbot evaluate)")
    return robots[0]


def spec_name(robot: Optional[RobotSpec]) -> str:
    """The name a table row shows."""
    return "none" if robot is None else robot.name


def names(robots: Sequence[Optional[RobotSpec]]) -> List[str]:
    return [spec_name(r) for r in robots]
