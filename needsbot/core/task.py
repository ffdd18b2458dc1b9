"""The learners' view of the quadruped: sensing and primitive sets.

Thin wrappers over shared/nl_quad.c (through cffi), the same code the
firmware runs: :class:`Sensing` turns an observation (sensors + commanded
targets only) into the satisfaction variables x = (basic, growth) and the
state key; :class:`PrimitiveSet` turns a primitive id and the current
targets into new targets.  :func:`write_task_ini` / :func:`read_task_ini`
save and load both settings as ``policy.ini`` beside a policy file, in the
INI sections the firmware's inih handler passes to ``nl_quad_task_set``.
"""
from __future__ import annotations

import os
from typing import Dict, Optional, Sequence, Tuple

import numpy as np

from needsbot.core.robot import Robot, quad_strerror
from needsbot.core._nl import ffi, lib

SETS = {"paper": 0, "leg": 1, "gait": 2}
SET_NAMES = {v: k for k, v in SETS.items()}

SENSE_FIELDS = ("goal_m", "tilt_limit_rad", "fall_ratio", "roll_bins", "roll_max_rad",
                "pitch_bins", "pitch_max_rad", "rate_bins", "rate_max_rad_s", "height_bins",
                "foot_x_bins", "foot_x_max_m", "foot_lift", "lift_threshold_m", "progress_bins",
                "heading_bins", "heading_max_rad", "heading_limit_rad")
PRIM_FIELDS = ("set", "ticks", "step_rad", "stride_m", "lift_m", "push_m")
LEG_PRIMITIVE_NAMES = ("hold", "stand", "step_fl", "step_fr", "step_rl", "step_rr",
                       "step_fl_rr", "step_fr_rl")
#: nl_quad_gait_prim: phase-locked trot half-cycles (the pair swings by itself)
GAIT_PRIMITIVE_NAMES = ("trot", "left", "right")

#: doubles of nl_quad_obs: roll, pitch, rates, accelerations, progress, targets,
#: heading
N_SENSE = ffi.sizeof("nl_quad_obs") // 8


class TaskConfigError(ValueError):
    """A bad sensing / primitive-set setting (names the key)."""


def set_id(name: str) -> int:
    if name not in SETS:
        raise TaskConfigError(f"unknown primitive set {name!r}: use one of {', '.join(SETS)}")
    return SETS[name]


def _apply_overrides(c_sense, c_prim, section: str, values: Dict[str, object], where: str):
    for key, value in values.items():
        text = str(int(value)) if isinstance(value, bool) else str(value)
        st = lib.nl_quad_task_set(c_sense, c_prim, section.encode(), key.encode(), text.encode())
        if st == lib.NL_QUAD_EKEY:
            fields = SENSE_FIELDS if section == "sense" else PRIM_FIELDS
            raise TaskConfigError(f"{where}: unknown key {key!r} in [{section}]; known keys: "
                                  f"{', '.join(fields)}")
        if st != lib.NL_QUAD_OK:
            raise TaskConfigError(f"{where}: [{section}] {key} = {value!r}: {quad_strerror(st)}")


class Sensing:
    """x and state key from an observation (see nl_quad_sense)."""

    def __init__(self, robot: Robot, primitive_set: str = "leg",
                 overrides: Optional[Dict[str, object]] = None):
        self.robot = robot
        self.c = ffi.new("nl_quad_sense_cfg *")
        lib.nl_quad_sense_default(self.c, set_id(primitive_set))
        if overrides:
            _apply_overrides(self.c, ffi.NULL, "sense", overrides, "sensing settings")
        if lib.nl_quad_key_count(self.c) == 0:
            for key, value in (overrides or {}).items():
                one = ffi.new("nl_quad_sense_cfg *")
                lib.nl_quad_sense_default(one, set_id(primitive_set))
                _apply_overrides(one, ffi.NULL, "sense", {key: value}, "sensing settings")
                if lib.nl_quad_key_count(one) == 0:
                    raise TaskConfigError(f"sensing settings: {key} = {value!r} is out of range "
                                          f"(bins >= 1, foot_lift 0 or 1, ranges and limits > 0, "
                                          f"0 <= fall_ratio < 1)")
            raise TaskConfigError("sensing settings: the state key would need more than 64 bits: "
                                  "use fewer bins")
        self._obs = ffi.new("nl_quad_obs *")
        self._obs_buf = ffi.buffer(self._obs)
        self._x = ffi.new("double[2]")
        self._key = ffi.new("uint64_t *")
        self._sense = lib.nl_quad_sense
        self._r = robot.c

    @property
    def key_count(self) -> int:
        return int(lib.nl_quad_key_count(self.c))

    def settings(self) -> Dict[str, float]:
        return {f: getattr(self.c, f) for f in SENSE_FIELDS}

    def sense(self, obs: np.ndarray) -> Tuple[Tuple[float, float], int]:
        """(x_basic, x_growth), key for an env observation (float64; its
        first N_SENSE (22) values are the nl_quad_obs struct)."""
        self._obs_buf[:] = memoryview(obs[:N_SENSE]).cast("B")
        st = self._sense(self._r, self.c, self._obs, self._x, self._key)
        if st != 0:
            raise ValueError(quad_strerror(st))
        return (self._x[0], self._x[1]), self._key[0]


class PrimitiveSet:
    """Primitive id + current targets -> new targets (nl_quad_primset_apply)."""

    def __init__(self, robot: Robot, name: str = "leg",
                 overrides: Optional[Dict[str, object]] = None):
        self.robot = robot
        self.name = name
        self.c = ffi.new("nl_quad_primset *")
        lib.nl_quad_primset_default(self.c, set_id(name))
        if overrides:
            _apply_overrides(ffi.NULL, self.c, "primitives", overrides, "primitive-set settings")
        if self.c.set != SETS[name]:
            raise TaskConfigError(f"primitive-set settings: 'set' is {self.c.set}, but the set is "
                                  f"{name!r} ({SETS[name]})")
        self.count = int(lib.nl_quad_primset_count(self.c))
        if self.count == 0:
            raise TaskConfigError("primitive-set settings: ticks >= 1, step_rad, stride_m > 0, "
                                  "lift_m, push_m >= 0")
        self._cur = ffi.new("double[12]")
        self._out = ffi.new("double[12]")
        self._out_buf = ffi.buffer(self._out)
        self._cur_buf = ffi.buffer(self._cur)
        self._apply = lib.nl_quad_primset_apply
        self._r = robot.c

    @property
    def ticks(self) -> int:
        return int(self.c.ticks)

    def settings(self) -> Dict[str, float]:
        return {f: getattr(self.c, f) for f in PRIM_FIELDS}

    def primitive_name(self, prim: int) -> str:
        if self.name == "leg":
            return LEG_PRIMITIVE_NAMES[prim]
        if self.name == "gait":
            return GAIT_PRIMITIVE_NAMES[prim]
        digits = []
        v = prim
        for _ in range(12):
            digits.append("-0+"[v % 3])
            v //= 3
        return "".join(digits)

    def apply(self, prim: int, targets: np.ndarray) -> np.ndarray:
        """New targets (float64 array of 12) for primitive ``prim``."""
        self._cur_buf[:] = memoryview(np.ascontiguousarray(targets, dtype=np.float64)).cast("B")
        st = self._apply(self._r, self.c, prim, self._cur, self._out)
        if st != 0:
            raise ValueError(f"primitive {prim}: {quad_strerror(st)}")
        return np.frombuffer(self._out_buf, dtype=np.float64).copy()


def write_task_ini(path: os.PathLike, sensing: Sensing, prims: PrimitiveSet,
                   extra: Optional[Dict[str, Dict[str, object]]] = None) -> None:
    """Write policy.ini: [primitives] and [sense] (firmware-readable), plus
    optional extra sections (ignored by the firmware: [trainer])."""
    lines = ["; needsbot policy settings: the sensing and primitive set a policy was",
             "; trained with (shared/nl_quad.h nl_quad_task_set keys).  Written by the",
             "; trainer beside policy.nlp; read by trainer evaluate and the firmware.", ""]
    lines.append("[primitives]")
    lines.append(f"; set {prims.c.set} = {prims.name}")
    for k, v in prims.settings().items():
        lines.append(f"{k} = {_fmt(v)}")
    lines.append("")
    lines.append("[sense]")
    for k, v in sensing.settings().items():
        lines.append(f"{k} = {_fmt(v)}")
    for sec, values in (extra or {}).items():
        lines.append("")
        lines.append(f"[{sec}]")
        for k, v in values.items():
            lines.append(f"{k} = {v}")
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


def check_policy(info: Dict[str, object], prims: PrimitiveSet, policy: os.PathLike,
                 settings: os.PathLike, trainer: Optional[Dict[str, str]] = None) -> None:
    """TaskConfigError, naming both files and the fix, unless the policy
    (``info``: :func:`needsbot.core.nl.policy_info`) fits the task of
    policy.ini ``settings``: a needs-learning or Q-learning agent with one
    primitive (action) per primitive of the set, needs learning with the
    quadruped's 2 need levels (x = basic, growth: nl_quad_sense), and the
    learner the [trainer] section names, if it names one.  (The firmware's
    own check of the policies it runs is firmware/fw_agent.c.)"""
    kind, params = info["kind"], info["params"]
    fix = (f"fix: pass the policy.ini written beside this policy (--settings), or the "
           f"policy trained with {settings}")
    learner = {"needs": "nl", "ql": "ql"}[kind]
    named = (trainer or {}).get("algo")
    if named is not None and named != learner:
        raise TaskConfigError(f"{policy}: holds a {'needs-learning' if learner == 'nl' else 'Q-learning'} "
                              f"agent but {settings} [trainer] algo = {named}; {fix}")
    count = params.n_primitives if kind == "needs" else params.n_actions
    if count != prims.count:
        raise TaskConfigError(f"{policy}: has {count} primitives but {settings} [primitives] "
                              f"set = {prims.c.set} ({prims.name}) has {prims.count}"
                              f"{' (a cart-pole policy?)' if count == 2 else ''}; {fix}")
    if kind == "needs" and params.levels != 2:
        raise TaskConfigError(f"{policy}: has {params.levels} need levels but the quadruped's "
                              f"state has 2 (basic, growth); {fix}")


def _fmt(v) -> str:
    return repr(float(v)) if isinstance(v, float) else str(v)


def read_task_ini(path: os.PathLike, robot: Robot):
    """(Sensing, PrimitiveSet, extra sections dict) from a policy.ini, read
    by the firmware's rules (needsbot.core.ini); TaskConfigError naming the
    file, the line, the key and the fix."""
    from needsbot.core.ini import IniError, read_ini
    try:
        _, items = read_ini(path, "policy settings file",
                            "pass the policy.ini written beside policy.nlp by needsbot "
                            "train quadruped")
    except IniError as e:
        raise TaskConfigError(str(e)) from None
    secs: Dict[str, Dict[str, str]] = {}
    lines: Dict[Tuple[str, str], int] = {}
    for it in items:
        secs.setdefault(it.section, {})[it.key] = it.value
        lines[it.section, it.key] = it.line
    if "set" not in secs.get("primitives", {}):
        raise TaskConfigError(f"{path}: [primitives] set is missing; fix: add set = 1 (leg) "
                              f"or set = 0 (paper) under [primitives]")
    text = secs["primitives"]["set"]
    sid = int(text) if text.strip().lstrip("-").isdigit() else None
    if sid not in SET_NAMES:
        raise TaskConfigError(f"{path}:{lines['primitives', 'set']}: [primitives] set = "
                              f"{text}: fix: use 0 (paper) or 1 (leg)")
    name = SET_NAMES[sid]
    for section in ("primitives", "sense"):
        for key, value in secs.get(section, {}).items():
            try:
                if section == "primitives":
                    PrimitiveSet(robot, name, {key: value})
                else:
                    Sensing(robot, name, {key: value})
            except TaskConfigError as e:
                why = str(e).split(": ", 1)[-1]
                raise TaskConfigError(f"{path}:{lines[section, key]}: {why}; fix: use the "
                                      f"policy.ini written with the policy, or a value the "
                                      f"firmware takes (shared/nl_quad.h)") from None
    try:
        prims = PrimitiveSet(robot, name, secs["primitives"])
        sensing = Sensing(robot, name, secs.get("sense"))
    except TaskConfigError as e:
        raise TaskConfigError(f"{path}: {e}; fix: use the policy.ini written with the "
                              f"policy") from None
    extra = {s: v for s, v in secs.items() if s not in ("primitives", "sense")}
    return sensing, prims, extra
