"""Python face of the needs-learning C core (shared/nl.h) through cffi.

A thin layer: every number is computed by the C core in ``needsbot.core._nl``.
Python owns the memory blocks (one ``char[]`` per agent, sized by
``nl_agent_size`` / ``nl_ql_size``) and turns status codes into exceptions:

* :class:`PolicyError` for a policy file that cannot be saved or loaded
  (carries the core's ``nl_strerror`` message, the status code and the path);
* :class:`ValueError` for parameters the core rejects (naming the field);
* :class:`NLError` for any other failing core call (e.g. ``act`` before
  ``begin_episode``).

Per-step calls (``act``) are kept lean: the C functions are looked up once,
the ``x`` buffer is a preallocated ``double[K]``.

Example::

    from needsbot.core.nl import NeedsAgent, NeedsParams
    agent = NeedsAgent(NeedsParams(n_primitives=2, episodes=100), seed=1)
    agent.begin_episode()
    a = agent.act(key, (x_basic, x_growth))
    ...
    agent.end_episode(key, (x_basic, x_growth), failed=True)
    agent.save("runs/policy.nlp")
"""
from __future__ import annotations

import operator
import os
from dataclasses import dataclass
from typing import Iterator, NamedTuple, Optional, Sequence, Tuple

from needsbot.core._nl import ffi, lib

__all__ = [
    "MAX_LEVELS", "LEN_MAX_CAP", "KIND_NEEDS", "KIND_QL", "BEHAVIOUR_NONE",
    "NLError", "PolicyError", "wave", "needs", "state_key", "status_name",
    "NeedsParams", "QLParams", "Needs", "Decision", "Stats",
    "NeedsAgent", "QAgent", "load_policy", "policy_info", "default_limits",
]

MAX_LEVELS: int = lib.NL_MAX_LEVELS
LEN_MAX_CAP: int = lib.NL_LEN_MAX_CAP
KIND_NEEDS: int = lib.NL_KIND_NEEDS
KIND_QL: int = lib.NL_KIND_QL
# Decision.behaviour of a composed behaviour executed but not stored
# (library full): its outcome goes into no M table.
BEHAVIOUR_NONE: int = lib.NL_BEHAVIOUR_NONE

_STATUS_NAMES = {
    lib.NL_OK: "NL_OK", lib.NL_EINVAL: "NL_EINVAL", lib.NL_ESPACE: "NL_ESPACE",
    lib.NL_EIO: "NL_EIO", lib.NL_ETRUNC: "NL_ETRUNC", lib.NL_ECRC: "NL_ECRC",
    lib.NL_EVERSION: "NL_EVERSION", lib.NL_EMAGIC: "NL_EMAGIC",
    lib.NL_ECAPACITY: "NL_ECAPACITY", lib.NL_EKIND: "NL_EKIND",
    lib.NL_ESTATE: "NL_ESTATE",
}


def status_name(code: int) -> str:
    """Symbolic name of a core status code (``-5`` -> ``"NL_ECRC"``)."""
    return _STATUS_NAMES.get(code, f"status {code}")


def _strerror(code: int) -> str:
    return ffi.string(lib.nl_strerror(code)).decode("utf-8", "replace")


class NLError(RuntimeError):
    """A core call failed; ``code`` is the NL_E* status, ``args[0]`` the
    core's message prefixed by what was being done."""

    def __init__(self, message: str, code: int):
        super().__init__(message)
        self.code = code
        self.code_name = status_name(code)


class PolicyError(Exception):
    """A policy file could not be saved or loaded.

    ``message`` is the core's ``nl_strerror`` text, ``code`` the NL_E*
    status, ``path`` the file; ``str(err)`` combines the three."""

    def __init__(self, message: str, code: int, path: Optional[str] = None):
        self.message = message
        self.code = code
        self.code_name = status_name(code)
        self.path = path
        where = f"policy file {path!r}: " if path is not None else "policy: "
        super().__init__(f"{where}{message} [{self.code_name}]")


def _raise_status(code: int, what: str):
    raise NLError(f"{what}: {_strerror(code)} [{status_name(code)}]", code)


# ---- spec 1: wave model and needs -------------------------------------------

_nl_wave = lib.nl_wave


def wave(x: float, L: float, k: float = 10.0) -> float:
    """Raw wave w(x; L) with steepness k (spec 1): 1 at x <= 0, 0.5 at L/2,
    0 at x >= L.  L > 0 and k > 0, else ValueError."""
    if not L > 0:
        raise ValueError(f"wave: L must be > 0 (got {L!r})")
    if not k > 0:
        raise ValueError(f"wave: k must be > 0 (got {k!r})")
    return _nl_wave(x, L, k)


def default_limits(levels: int) -> Tuple[float, ...]:
    """Spec wave limits L_n = 1 + 0.5 n for 0-based levels n."""
    return tuple(1.0 + 0.5 * n for n in range(levels))


class Needs(NamedTuple):
    """Need values at one state: ``values[n]`` = N_n (0-based levels),
    ``c`` the self-realization factor, ``dominant`` the 0-based dominant."""
    values: list
    c: float
    dominant: int


def _needs_from_c(cn) -> Needs:
    n = cn.levels
    return Needs(list(cn.value[0:n]), cn.c, cn.dominant)


def needs(xs: Sequence[float], alpha: float = 0.8, k: float = 10.0,
          L: Optional[Sequence[float]] = None) -> Needs:
    """Need values for satisfaction variables ``xs`` (one per level, basic
    first): ``(values, c, dominant)``, see :class:`Needs`.  ``L`` defaults to
    the spec limits 1 + 0.5 n."""
    levels = len(xs)
    if not 1 <= levels <= MAX_LEVELS:
        raise ValueError(f"needs: xs must hold 1..{MAX_LEVELS} values, one per level "
                         f"(got {levels})")
    if L is None:
        L = default_limits(levels)
    elif len(L) != levels:
        raise ValueError(f"needs: L has {len(L)} values but xs has {levels}; give one "
                         "limit per level or leave L=None for the spec's 1 + 0.5 n")
    cx = ffi.new("double[]", list(xs))
    cl = ffi.new("double[]", list(L))
    out = ffi.new("nl_needs *")
    st = lib.nl_needs_eval(cx, levels, cl, alpha, k, out)
    if st != lib.NL_OK:
        raise ValueError(f"needs(xs={list(xs)}, alpha={alpha}, k={k}, L={list(L)}): "
                         f"{_strerror(st)} (every L must be > 0 and k > 0)")
    return _needs_from_c(out)


def state_key(bins: Sequence[int]) -> int:
    """The core's portable 64-bit state key of discretised bin indices
    (``nl_state_key``); each bin must fit an int32."""
    n = len(bins)
    arr = ffi.new("int32_t[]", list(bins)) if n else ffi.NULL
    return lib.nl_state_key(arr, n)


# ---- parameters ----------------------------------------------------------------

# Allowed ranges as documented in shared/nl.h, only to tell the user how to
# fix a rejected value; the core's nl_*_check decides what is valid.
_NL_HINTS = {
    "levels": f"1..{MAX_LEVELS}",
    "n_primitives": ">= 1",
    "episodes": ">= 1",
    "k": "> 0 and finite",
    "alpha": ">= 0 and finite",
    "L": "every limit > 0 and finite",
    "r_max": "in [0, 1]",
    "lambda_": "in [0, 1]",
    "phi": ">= 0 and finite",
    "beta": "in (0, 1]",
    "len_max": f"1..{LEN_MAX_CAP}",
    "library_capacity": "0..2^24",
    "table_capacity": "1..2^30",
    "options": "0 (NL_OPT_NONE, the spec) or a combination of NL_OPT_* flags",
}
_QL_HINTS = {
    "n_actions": ">= 1",
    "episodes": ">= 1",
    "eta": "in (0, 1]",
    "gamma": "in [0, 1]",
    "epsilon": "in [0, 1]",
    "table_capacity": "1..2^30",
}


def _as_int(v) -> Optional[int]:
    """v as an int if it is integral (int, numpy integer), else None."""
    try:
        return operator.index(v)
    except TypeError:
        return None


def _bad_field(cls_name, field, value, hints, why):
    hint = hints.get(field)
    fix = f"; expected {hint} (see shared/nl.h)" if hint else ""
    return ValueError(f"{cls_name}.{field} = {value!r} is invalid: {why}{fix}")


@dataclass
class NeedsParams:
    """Parameters of a needs-learning agent (``nl_params``), spec 2.

    The defaults are the spec's (the same as ``nl_params_default``);
    ``L=None`` means the spec limits 1 + 0.5 n.  ``lambda_`` is the
    complexity decay (``lambda`` in C)."""
    n_primitives: int
    episodes: int
    levels: int = 2
    k: float = 10.0
    alpha: float = 0.8
    L: Optional[Tuple[float, ...]] = None
    r_max: float = 0.9
    lambda_: float = 0.2
    phi: float = 1.0
    beta: float = 1.0
    len_max: int = 32
    library_capacity: int = 4096
    table_capacity: int = 1 << 16
    options: int = 0

    _C_FIELDS = ("levels", "n_primitives", "episodes", "k", "alpha", "r_max",
                 "lambda_", "phi", "beta", "len_max", "library_capacity",
                 "table_capacity", "options")

    def __post_init__(self):
        if self.L is None:
            levels = _as_int(self.levels)
            if levels is not None and 1 <= levels <= MAX_LEVELS:
                self.L = default_limits(levels)
        else:
            self.L = tuple(float(v) for v in self.L)

    @classmethod
    def default(cls, n_primitives: int, episodes: int) -> "NeedsParams":
        """The core's own defaults (``nl_params_default``)."""
        p = ffi.new("nl_params *")
        lib.nl_params_default(p, n_primitives, episodes)
        return cls._from_c(p)

    @classmethod
    def _from_c(cls, p) -> "NeedsParams":
        return cls(n_primitives=p.n_primitives, episodes=p.episodes,
                   levels=p.levels, k=p.k, alpha=p.alpha,
                   L=tuple(p.L[0:p.levels]), r_max=p.r_max,
                   lambda_=getattr(p, "lambda"), phi=p.phi, beta=p.beta,
                   len_max=p.len_max, library_capacity=p.library_capacity,
                   table_capacity=p.table_capacity, options=p.options)

    def _fill(self, p, field, value):
        cname = "lambda" if field == "lambda_" else field
        try:
            setattr(p, cname, value)
        except (OverflowError, TypeError) as e:
            raise _bad_field("NeedsParams", field, value, _NL_HINTS, str(e)) from None

    def _fill_L(self, p, levels, L):
        for n in range(MAX_LEVELS):
            p.L[n] = 1.0 + 0.5 * n
        try:
            for n, v in enumerate(L):
                p.L[n] = v
        except TypeError as e:
            raise _bad_field("NeedsParams", "L", L, _NL_HINTS, str(e)) from None

    def to_c(self):
        """A checked ``nl_params *`` (ValueError naming the bad field)."""
        levels = _as_int(self.levels)
        if levels is None or not 1 <= levels <= MAX_LEVELS:
            raise _bad_field("NeedsParams", "levels", self.levels, _NL_HINTS,
                             "not an integer" if levels is None else "out of range")
        if self.L is None or len(self.L) != self.levels:
            raise _bad_field("NeedsParams", "L", self.L, _NL_HINTS,
                             f"needs exactly levels = {self.levels} limits "
                             "(or None for the spec's 1 + 0.5 n)")
        p = ffi.new("nl_params *")
        for f in self._C_FIELDS:
            self._fill(p, f, getattr(self, f))
        self._fill_L(p, self.levels, self.L)
        if lib.nl_params_check(p) != lib.NL_OK:
            raise self._locate_error()
        return p

    def _locate_error(self) -> ValueError:
        # The core only says "invalid"; find which field by putting each of
        # ours, alone, into the core's defaults.
        for f in ("levels", "n_primitives", "episodes") + self._C_FIELDS[3:] + ("L",):
            p = ffi.new("nl_params *")
            lib.nl_params_default(p, 1, 1)
            if f == "L":
                self._fill(p, "levels", self.levels)
                self._fill_L(p, self.levels, self.L)
            else:
                self._fill(p, f, getattr(self, f))
            if lib.nl_params_check(p) != lib.NL_OK:
                return _bad_field("NeedsParams", f, getattr(self, f), _NL_HINTS,
                                  "rejected by nl_params_check")
        return ValueError(f"NeedsParams rejected by nl_params_check as a whole "
                          f"(each field alone is in range): {self}")


@dataclass
class QLParams:
    """Parameters of the Q-learning baseline (``nl_ql_params``), spec 3.
    The defaults are the spec's (the same as ``nl_ql_params_default``)."""
    n_actions: int
    episodes: int
    eta: float = 0.8
    gamma: float = 0.8
    epsilon: float = 0.9
    table_capacity: int = 1 << 16

    _C_FIELDS = ("n_actions", "episodes", "eta", "gamma", "epsilon", "table_capacity")

    @classmethod
    def default(cls, n_actions: int, episodes: int) -> "QLParams":
        """The core's own defaults (``nl_ql_params_default``)."""
        p = ffi.new("nl_ql_params *")
        lib.nl_ql_params_default(p, n_actions, episodes)
        return cls._from_c(p)

    @classmethod
    def _from_c(cls, p) -> "QLParams":
        return cls(**{f: getattr(p, f) for f in cls._C_FIELDS})

    def _fill(self, p, field, value):
        try:
            setattr(p, field, value)
        except (OverflowError, TypeError) as e:
            raise _bad_field("QLParams", field, value, _QL_HINTS, str(e)) from None

    def to_c(self):
        """A checked ``nl_ql_params *`` (ValueError naming the bad field)."""
        p = ffi.new("nl_ql_params *")
        for f in self._C_FIELDS:
            self._fill(p, f, getattr(self, f))
        if lib.nl_ql_params_check(p) == lib.NL_OK:
            return p
        for f in self._C_FIELDS:
            q = ffi.new("nl_ql_params *")
            lib.nl_ql_params_default(q, 1, 1)
            self._fill(q, f, getattr(self, f))
            if lib.nl_ql_params_check(q) != lib.NL_OK:
                raise _bad_field("QLParams", f, getattr(self, f), _QL_HINTS,
                                 "rejected by nl_ql_params_check")
        raise ValueError(f"QLParams rejected by nl_ql_params_check as a whole: {self}")


# ---- inspection records --------------------------------------------------------

class Decision(NamedTuple):
    """What the last ``act`` did (``nl_decision``)."""
    decided: bool      # that call started a new behaviour
    composed: bool     # the behaviour came from composition (step 5)
    greedy: bool       # it was the argmax of M_D (step 6)
    behaviour: int     # behaviour id being executed
    length: int        # its number of primitives
    position: int      # primitives of it already returned
    r: float           # exploration probability this episode
    needs: Needs       # needs at the decision


class Stats(NamedTuple):
    """Counters of a needs agent (``nl_stats``); per-level lists 0-based."""
    episode: int
    decisions: int
    decisions_by_need: list
    composed: int
    library_full: int
    table_full: list


# ---- policy files --------------------------------------------------------------

def _fspath(path) -> bytes:
    return os.fsencode(os.fspath(path))


def _io_detail(path, saving: bool) -> str:
    """What the OS says about path, to make an NL_EIO actionable."""
    path = os.fspath(path)
    if saving:
        parent = os.path.dirname(os.path.abspath(path))
        if not os.path.isdir(parent):
            return f" (directory {parent!r} does not exist)"
        if not os.access(parent, os.W_OK):
            return f" (directory {parent!r} is not writable)"
        return ""
    if os.path.isdir(path):
        return " (it is a directory, not a policy file)"
    if not os.path.exists(path):
        return " (no such file)"
    if not os.access(path, os.R_OK):
        return " (not readable: permission denied)"
    return ""


def _policy_error(code: int, path, saving: bool = False) -> PolicyError:
    message = _strerror(code)
    if code == lib.NL_EIO:
        message += _io_detail(path, saving)
    return PolicyError(message, code, os.fspath(path))


def policy_info(path):
    """Header of a policy file: a dict with version, kind ("needs"/"ql"),
    params (NeedsParams or QLParams), agent_size, payload_bytes.  Raises
    PolicyError."""
    info = ffi.new("nl_policy_info *")
    st = lib.nl_policy_file_info(_fspath(path), info)
    if st != lib.NL_OK:
        raise _policy_error(st, path)
    return _info_dict(info, path)


def _info_dict(info, path):
    if info.kind == KIND_NEEDS:
        kind, params = "needs", NeedsParams._from_c(info.nl)
    elif info.kind == KIND_QL:
        kind, params = "ql", QLParams._from_c(info.ql)
    else:
        raise PolicyError(f"unknown agent kind {info.kind} in the header", lib.NL_EKIND,
                          os.fspath(path))
    return {"version": info.version, "kind": kind, "params": params,
            "agent_size": info.agent_size, "payload_bytes": info.payload_bytes}


def _load_block(path, kind: int):
    """Load a policy of `kind` into a fresh block: (mem, agent void*)."""
    bpath = _fspath(path)
    info = ffi.new("nl_policy_info *")
    st = lib.nl_policy_file_info(bpath, info)
    if st != lib.NL_OK:
        raise _policy_error(st, path)
    if info.kind != kind:
        want = "needs-learning" if kind == KIND_NEEDS else "Q-learning"
        have = {KIND_NEEDS: "needs-learning", KIND_QL: "Q-learning"}.get(info.kind, "unknown")
        raise PolicyError(f"{_strerror(lib.NL_EKIND)} (file holds a {have} agent, "
                          f"a {want} agent was asked for; needsbot.core.nl.load_policy "
                          "loads either)", lib.NL_EKIND, os.fspath(path))
    size = info.agent_size
    mem = ffi.new("char[]", max(size, 1))
    out = ffi.new("void **")
    st = lib.nl_policy_load(bpath, kind, mem, size, info, out)
    if st != lib.NL_OK:
        raise _policy_error(st, path)
    return mem, out[0]


def load_policy(path):
    """Load any policy file: a :class:`NeedsAgent` or a :class:`QAgent`."""
    info = ffi.new("nl_policy_info *")
    st = lib.nl_policy_file_info(_fspath(path), info)
    if st != lib.NL_OK:
        raise _policy_error(st, path)
    if info.kind == KIND_QL:
        return QAgent.load(path)
    return NeedsAgent.load(path)


def _encode(kind: int, agent) -> bytes:
    """The policy data of an agent, in memory (nl_policy_encode)."""
    chunks = []

    @ffi.callback("int(void *, const void *, size_t)")
    def write(ctx, data, n):
        chunks.append(bytes(ffi.buffer(data, n)))
        return 0

    st = lib.nl_policy_encode(kind, agent, write, ffi.NULL)
    if st != lib.NL_OK:
        raise PolicyError(_strerror(st), st)
    return b"".join(chunks)


def _decode(data, kind: int):
    """Decode policy bytes of `kind` into a fresh block: (mem, agent void*)."""
    view = memoryview(bytes(data))
    pos = [0]

    @ffi.callback("long(void *, void *, size_t)")
    def read(ctx, buf, n):
        chunk = view[pos[0]:pos[0] + n]
        ffi.memmove(buf, chunk, len(chunk))
        pos[0] += len(chunk)
        return len(chunk)

    info = ffi.new("nl_policy_info *")
    st = lib.nl_policy_probe(read, ffi.NULL, info)
    if st != lib.NL_OK:
        raise PolicyError(_strerror(st), st)
    size = info.agent_size
    mem = ffi.new("char[]", max(size, 1))
    out = ffi.new("void **")
    pos[0] = 0
    st = lib.nl_policy_decode(read, ffi.NULL, kind, mem, size, info, out)
    if st != lib.NL_OK:
        raise PolicyError(_strerror(st), st)
    return mem, out[0]


# ---- needs-learning agent ------------------------------------------------------

def _make_needs_act(agent, xb, levels, keep):
    c_act = lib.nl_act

    if levels == 2:                     # the paper's K = 2: no loop per step
        def act(key, x, _keep=keep):
            xb[0] = x[0]
            xb[1] = x[1]
            r = c_act(agent, key, xb)
            if r < 0:
                _raise_status(r, f"act(key={key}, x={list(x)})")
            return r
    else:
        rng = range(levels)

        def act(key, x, _keep=keep):
            for i in rng:
                xb[i] = x[i]
            r = c_act(agent, key, xb)
            if r < 0:
                _raise_status(r, f"act(key={key}, x={list(x)})")
            return r
    act.__doc__ = NeedsAgent.act.__doc__
    return act


class NeedsAgent:
    """A needs-learning agent (spec 2) in a memory block owned by this object.

    Per episode: ``begin_episode()``, then per environment step
    ``prim = act(key, x)`` (x: one satisfaction value per level, basic
    first), then ``end_episode(key, x, failed)``."""

    kind = "needs"

    def __init__(self, params: NeedsParams, seed: int = 0):
        cp = params.to_c()
        size = lib.nl_agent_size(cp)
        mem = ffi.new("char[]", size)
        out = ffi.new("nl_agent **")
        st = lib.nl_agent_init(mem, size, cp, seed, out)
        if st != lib.NL_OK:
            _raise_status(st, "nl_agent_init")
        self._bind(mem, out[0])

    def _bind(self, mem, agent):
        self._mem = mem                 # keeps the block alive with the object
        self._a = ffi.cast("nl_agent *", agent)
        self._levels = lib.nl_agent_params(self._a).levels
        self._x = ffi.new("double[]", self._levels)
        # Per-step fast path: a closure over the C function, the agent and
        # the x buffer (no attribute lookups per call); it also holds the
        # block, so a kept `agent.act` never outlives the memory.
        self.act = _make_needs_act(self._a, self._x, self._levels, mem)

    @classmethod
    def load(cls, path) -> "NeedsAgent":
        """Load a needs-learning policy file (raises PolicyError)."""
        mem, agent = _load_block(path, KIND_NEEDS)
        self = cls.__new__(cls)
        self._bind(mem, agent)
        return self

    def save(self, path) -> None:
        """Save the whole agent atomically (previous file kept as .bak)."""
        st = lib.nl_policy_save(_fspath(path), KIND_NEEDS, self._a)
        if st != lib.NL_OK:
            raise _policy_error(st, path, saving=True)

    def to_bytes(self) -> bytes:
        """The whole agent as policy data (the policy file's bytes)."""
        return _encode(KIND_NEEDS, self._a)

    @classmethod
    def from_bytes(cls, data) -> "NeedsAgent":
        """An agent from policy data (raises PolicyError)."""
        mem, agent = _decode(data, KIND_NEEDS)
        self = cls.__new__(cls)
        self._bind(mem, agent)
        return self

    def copy(self) -> "NeedsAgent":
        """An independent agent in the same state (continues identically)."""
        return self.from_bytes(self.to_bytes())

    def __reduce__(self):
        return (self.from_bytes, (self.to_bytes(),))

    # -- episode / step --
    def begin_episode(self) -> None:
        st = lib.nl_begin_episode(self._a)
        if st != lib.NL_OK:
            _raise_status(st, "begin_episode")

    def act(self, key: int, x: Sequence[float]) -> int:
        """Next primitive id in state ``key`` with satisfaction values ``x``
        (one per level).  (Replaced per instance by a faster closure with
        the same behaviour, see _make_needs_act.)"""
        return self.act(key, x)

    def end_episode(self, key: int, x: Sequence[float], failed: bool) -> None:
        xb = self._x
        for i in range(self._levels):
            xb[i] = x[i]
        st = lib.nl_end_episode(self._a, key, xb, 1 if failed else 0)
        if st != lib.NL_OK:
            _raise_status(st, f"end_episode(key={key}, x={list(x)})")

    def set_exploration_cap(self, cap: Optional[float]) -> None:
        """Cap r at ``cap`` from the next episode on; None removes the cap."""
        lib.nl_set_exploration_cap(self._a, -1.0 if cap is None else cap)

    def set_exploration_floor(self, lowest: float) -> None:
        """Keep r at least ``lowest`` (then the cap) from the next episode
        on, also past the schedule's end; 0 = the schedule alone.  Not
        saved with the agent."""
        lib.nl_set_exploration_floor(self._a, lowest)

    # -- inspection --
    @property
    def params(self) -> NeedsParams:
        return NeedsParams._from_c(lib.nl_agent_params(self._a))

    @property
    def levels(self) -> int:
        return self._levels

    @property
    def episode(self) -> int:
        """Episodes finished."""
        return lib.nl_agent_stats(self._a).episode

    @property
    def last_decision(self) -> Decision:
        d = lib.nl_last_decision(self._a)
        return Decision(bool(d.decided), bool(d.composed), bool(d.greedy),
                        d.behaviour, d.length, d.position, d.r,
                        _needs_from_c(d.needs))

    @property
    def stats(self) -> Stats:
        s = lib.nl_agent_stats(self._a)
        n = self._levels
        return Stats(s.episode, s.decisions, list(s.decisions_by_need[0:n]),
                     s.composed, s.library_full, list(s.table_full[0:n]))

    @property
    def library_count(self) -> int:
        """Composed behaviours stored (ids P .. P + count - 1)."""
        return lib.nl_library_count(self._a)

    def behaviour_length(self, b: int) -> int:
        """Length of behaviour b (1 for a primitive), 0 if it does not exist."""
        return lib.nl_behaviour_length(self._a, b)

    def behaviour_primitives(self, b: int) -> list:
        """Primitive ids of behaviour b, in order ([] if it does not exist)."""
        n = lib.nl_behaviour_length(self._a, b)
        if n == 0:
            return []
        out = ffi.new("uint32_t[]", n)
        got = lib.nl_behaviour_primitives(self._a, b, out, n)
        return list(out[0:got])

    def _check_level(self, level):
        if not 0 <= level < self._levels:
            raise ValueError(f"level {level} out of range 0..{self._levels - 1}")

    def table_count(self, level: int) -> int:
        self._check_level(level)
        return lib.nl_table_count(self._a, level)

    def table_states(self, level: int) -> int:
        self._check_level(level)
        return lib.nl_table_states(self._a, level)

    def table_entries(self, level: int) -> Iterator[Tuple[int, int, float]]:
        """(state_key, behaviour, value) of M_level in storage order.
        Inspection only: each entry costs the core a search of the state
        slots (nl_table_entry), O(count * table_capacity) in all."""
        self._check_level(level)
        key = ffi.new("uint64_t *")
        beh = ffi.new("uint32_t *")
        val = ffi.new("double *")
        for i in range(lib.nl_table_count(self._a, level)):
            st = lib.nl_table_entry(self._a, level, i, key, beh, val)
            if st != lib.NL_OK:
                _raise_status(st, f"table_entry({level}, {i})")
            yield key[0], beh[0], val[0]

    def lookup(self, level: int, key: int, behaviour: int) -> Optional[float]:
        """M_level(key, behaviour), or None if not stored."""
        self._check_level(level)
        val = ffi.new("double *")
        if lib.nl_table_lookup(self._a, level, key, behaviour, val) != lib.NL_OK:
            return None
        return val[0]

    def best(self, level: int, key: int) -> Optional[Tuple[int, float]]:
        """(behaviour, value) of the argmax of M_level(key, .), or None."""
        self._check_level(level)
        beh = ffi.new("uint32_t *")
        val = ffi.new("double *")
        if lib.nl_table_best(self._a, level, key, beh, val) != lib.NL_OK:
            return None
        return beh[0], val[0]


# ---- Q-learning baseline -------------------------------------------------------

def _make_ql_act(q, keep):
    c_act = lib.nl_ql_act

    def act(key, reward=0.0, _keep=keep):
        r = c_act(q, key, reward)
        if r < 0:
            _raise_status(r, f"act(key={key}, reward={reward})")
        return r
    act.__doc__ = QAgent.act.__doc__
    return act


class QAgent:
    """The tabular Q-learning baseline (spec 3) in a block owned by this
    object.  Per episode: ``begin_episode()``, per step
    ``a = act(key, reward_of_previous_action)``, then
    ``end_episode(key, reward, terminal)``."""

    kind = "ql"

    def __init__(self, params: QLParams, seed: int = 0):
        cp = params.to_c()
        size = lib.nl_ql_size(cp)
        mem = ffi.new("char[]", size)
        out = ffi.new("nl_ql **")
        st = lib.nl_ql_init(mem, size, cp, seed, out)
        if st != lib.NL_OK:
            _raise_status(st, "nl_ql_init")
        self._bind(mem, out[0])

    def _bind(self, mem, agent):
        self._mem = mem
        self._q = ffi.cast("nl_ql *", agent)
        self.act = _make_ql_act(self._q, mem)

    @classmethod
    def load(cls, path) -> "QAgent":
        """Load a Q-learning policy file (raises PolicyError)."""
        mem, agent = _load_block(path, KIND_QL)
        self = cls.__new__(cls)
        self._bind(mem, agent)
        return self

    def save(self, path) -> None:
        """Save the whole agent atomically (previous file kept as .bak)."""
        st = lib.nl_policy_save(_fspath(path), KIND_QL, self._q)
        if st != lib.NL_OK:
            raise _policy_error(st, path, saving=True)

    def to_bytes(self) -> bytes:
        """The whole agent as policy data (the policy file's bytes)."""
        return _encode(KIND_QL, self._q)

    @classmethod
    def from_bytes(cls, data) -> "QAgent":
        """An agent from policy data (raises PolicyError)."""
        mem, agent = _decode(data, KIND_QL)
        self = cls.__new__(cls)
        self._bind(mem, agent)
        return self

    def copy(self) -> "QAgent":
        """An independent agent in the same state (continues identically)."""
        return self.from_bytes(self.to_bytes())

    def __reduce__(self):
        return (self.from_bytes, (self.to_bytes(),))

    def begin_episode(self) -> None:
        st = lib.nl_ql_begin_episode(self._q)
        if st != lib.NL_OK:
            _raise_status(st, "begin_episode")

    def act(self, key: int, reward: float = 0.0) -> int:
        """Action in state ``key``; ``reward`` is that of the previous action
        (ignored on the first call of an episode).  (Replaced per instance by
        a closure with the same behaviour, see _make_ql_act.)"""
        return self.act(key, reward)

    def end_episode(self, key: int, reward: float, terminal: bool) -> None:
        st = lib.nl_ql_end_episode(self._q, key, reward, 1 if terminal else 0)
        if st != lib.NL_OK:
            _raise_status(st, "end_episode")

    @property
    def params(self) -> QLParams:
        return QLParams._from_c(lib.nl_ql_get_params(self._q))

    @property
    def episode(self) -> int:
        return lib.nl_ql_episode(self._q)

    def table_count(self) -> int:
        """Q entries stored."""
        return lib.nl_ql_table_count(self._q)

    def table_states(self) -> int:
        """Distinct states stored."""
        return lib.nl_ql_table_states(self._q)

    def table_full(self) -> int:
        """Q entries not stored because the table was full."""
        return lib.nl_ql_table_full(self._q)

    def lookup(self, key: int, action: int) -> Optional[float]:
        """Q(key, action), or None if not stored (its value is then 0)."""
        val = ffi.new("double *")
        if lib.nl_ql_lookup(self._q, key, action, val) != lib.NL_OK:
            return None
        return val[0]
