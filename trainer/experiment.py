"""Shared experiment helpers for every task (cart-pole, quadruped).

* command lines whose every option can also come from a TOML config, with
  validation that names the bad key and says how to fix it
  (:func:`parse_args_with_config`, :func:`load_toml_config`);
* deterministic per-episode CSV files (:func:`write_csv`) and JSON
  summaries (:func:`write_json`);
* statistics across seeds: Student-t 95% confidence intervals
  (:func:`mean_ci`), success rate per window of episodes
  (:func:`window_rates`), first success, ...;
* tqdm progress bars (:func:`progress`) and Markdown report pieces
  (:func:`md_table`, :func:`write_text`);
* Ctrl-C as a request to stop at the next safe point (:class:`StopRequest`)
  and files replaced atomically (:func:`write_atomic`).

Nothing here knows a task; everything takes plain arrays and dicts.
"""
from __future__ import annotations

import argparse
import difflib
import json
import math
import os
import re
import sys
from pathlib import Path
from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple

import numpy as np

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - 3.9 / 3.10
    import tomli as tomllib  # type: ignore[no-redef]

__all__ = [
    "ConfigError", "load_toml_config", "parse_args_with_config", "csv_list",
    "csv_text", "write_csv", "write_json", "read_json", "write_text", "to_jsonable", "toml_value",
    "t_quantile", "mean_ci", "window_rates", "first_success", "mean_or_none",
    "progress", "md_table", "fmt_ci", "StopRequest", "write_atomic",
]


# ---- configuration ------------------------------------------------------------

class ConfigError(ValueError):
    """A config file or option value is unusable; the message names the key
    and the fix."""


def _type_name(t) -> str:
    return {int: "an integer", float: "a number", str: "a string",
            bool: "true or false"}.get(t, getattr(t, "__name__", str(t)))


def _coerce(key: str, value: Any, typ, where: str):
    """Check a TOML value against the option's type (int, float, str, bool,
    or a callable converter such as :func:`csv_list`)."""
    if typ is bool:
        if isinstance(value, bool):
            return value
    elif typ is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
    elif typ is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
    elif typ is str:
        if isinstance(value, str):
            return value
    else:  # a converter taking the command-line string form
        try:
            return typ(value if isinstance(value, str) else str(value))
        except (TypeError, ValueError, argparse.ArgumentTypeError) as e:
            raise ConfigError(f"{where}: key {key!r}: {e}") from None
    raise ConfigError(f"{where}: key {key!r} must be {_type_name(typ)} "
                      f"(got {value!r}, a TOML {type(value).__name__})")


def load_toml_config(path, schema: Mapping[str, Any],
                     choices: Optional[Mapping[str, Sequence]] = None) -> Dict[str, Any]:
    """Read a TOML config whose keys are option names of ``schema`` ({key:
    type}).  Tables (``[nl]``, ``[task]``) only group keys: their contents
    are merged flat.  Raises ConfigError naming the file, the bad key and
    the fix (unknown key with the closest valid name; wrong type; value not
    among ``choices[key]``; a key given twice)."""
    where = f"config file {os.fspath(path)!r}"
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except FileNotFoundError:
        raise ConfigError(f"{where} does not exist; give the path of a TOML file") from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{where} is not valid TOML: {e}") from None
    out: Dict[str, Any] = {}

    def walk(table: Mapping[str, Any], prefix: str):
        for key, value in table.items():
            shown = prefix + key
            if isinstance(value, dict):
                walk(value, shown + ".")
                continue
            name = key.replace("-", "_")
            if name not in schema:
                close = difflib.get_close_matches(name, list(schema), n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise ConfigError(f"{where}: unknown key {shown!r}{hint}; valid keys: "
                                  + ", ".join(sorted(schema)))
            if name in out:
                raise ConfigError(f"{where}: key {shown!r} is given twice; keep one")
            v = _coerce(shown, value, schema[name], where)
            if choices and name in choices and v not in choices[name]:
                raise ConfigError(f"{where}: key {shown!r} = {v!r} is not one of "
                                  f"{list(choices[name])}")
            out[name] = v

    walk(data, "")
    return out


def parse_args_with_config(parser: argparse.ArgumentParser, argv: Sequence[str],
                           config_dest: str = "config",
                           validate: Optional[Callable[[argparse.Namespace], None]] = None,
                           ) -> argparse.Namespace:
    """Parse ``argv``; when ``--config FILE`` is given, its keys (the
    options' dest names) replace the defaults and explicit command-line
    options win over both.  ``validate(ns)`` may raise ValueError: it is
    reported as a usage error (exit status 2) before anything runs, as are
    config errors."""
    argv = list(argv)
    ns = parser.parse_args(argv)
    path = getattr(ns, config_dest, None)
    if path:
        schema, choices = {}, {}
        for act in parser._actions:  # argparse keeps no public list
            if act.dest in ("help", config_dest) or act.dest is argparse.SUPPRESS:
                continue
            if isinstance(act, (argparse._StoreTrueAction, argparse._StoreFalseAction)):
                schema[act.dest] = bool
            else:
                schema[act.dest] = act.type or str
            if act.choices is not None:
                choices[act.dest] = list(act.choices)
        try:
            cfg = load_toml_config(path, schema, choices)
        except ConfigError as e:
            parser.error(str(e))
        # Which options were typed on the command line: parse again with
        # every default suppressed.
        probe = argparse.ArgumentParser(add_help=False)
        for act in parser._actions:
            if act.option_strings and act.dest != "help":
                kw = {"dest": act.dest, "default": argparse.SUPPRESS}
                if isinstance(act, argparse._StoreTrueAction):
                    probe.add_argument(*act.option_strings, action="store_true", **kw)
                elif isinstance(act, argparse._StoreFalseAction):
                    probe.add_argument(*act.option_strings, action="store_false", **kw)
                else:
                    probe.add_argument(*act.option_strings, type=str, nargs=act.nargs, **kw)
        given, _ = probe.parse_known_args(argv)
        for key, value in cfg.items():
            if key not in vars(given):
                setattr(ns, key, value)
    if validate is not None:
        try:
            validate(ns)
        except ValueError as e:
            msg = str(e)
            if path:    # a value from the file: name the file and its key
                flags = {a.dest: a.option_strings for a in parser._actions}
                for key in cfg:
                    if key not in vars(given) and any(
                            re.search(rf"{re.escape(f)}\b(?!-)", msg)
                            for f in flags.get(key, ())):
                        msg = f"config file {os.fspath(path)!r}: key {key!r}: {msg}"
                        break
            parser.error(msg)
    return ns


def csv_list(conv: Callable[[str], Any], n: Optional[int] = None, name: str = "values"):
    """argparse type: comma-separated values converted by ``conv`` (exactly
    ``n`` of them when given)."""

    def parse(text: str):
        try:
            items = [conv(v.strip()) for v in str(text).split(",") if v.strip()]
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{text!r} is not a comma-separated list of {name}") from None
        if n is not None and len(items) != n:
            raise argparse.ArgumentTypeError(f"{text!r}: expected {n} {name}, got {len(items)}")
        return items

    parse.__name__ = f"list of {name}"
    return parse


# ---- files --------------------------------------------------------------------

def _fmt(v) -> str:
    if isinstance(v, (float, np.floating)):
        f = float(v)
        return "" if math.isnan(f) else repr(f)
    if isinstance(v, (np.integer,)):
        return str(int(v))
    if v is None:
        return ""
    return str(v)


def csv_text(columns: Mapping[str, Sequence], what: str = "csv") -> str:
    """Equal-length columns as CSV text (header row first).  Floats are
    written with repr() (shortest exact form) and NaN/None as empty cells,
    so the same data always gives the same bytes."""
    names = list(columns)
    cols = [list(columns[n]) for n in names]
    lengths = {len(c) for c in cols}
    if len(lengths) > 1:
        raise ValueError(f"write_csv({what}): columns differ in length: "
                         + ", ".join(f"{n}={len(c)}" for n, c in zip(names, cols)))
    lines = [",".join(names)] + [",".join(_fmt(v) for v in row) for row in zip(*cols)]
    return "\n".join(lines) + "\n"


def write_csv(path, columns: Mapping[str, Sequence], atomic: bool = False) -> None:
    """Write equal-length columns as CSV (see :func:`csv_text`); ``atomic``
    replaces the file with :func:`write_atomic` (checkpoints)."""
    path = Path(path)
    text = csv_text(columns, str(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    if atomic:
        write_atomic(path, text.encode())
        return
    with open(path, "w", newline="") as f:
        f.write(text)


def to_jsonable(obj):
    """numpy scalars/arrays, tuples and NaN -> plain JSON values (NaN ->
    None, so the files stay strict JSON)."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [to_jsonable(v) for v in obj.tolist()]
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        return None if not math.isfinite(f) else f
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def write_json(path, obj) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as f:
        json.dump(to_jsonable(obj), f, indent=2, allow_nan=False)
        f.write("\n")


def read_json(path):
    with open(path) as f:
        return json.load(f)


def toml_value(v) -> str:
    """A TOML literal of a setting's value (bool, int, float, string)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, float):
        return repr(v)
    return '"' + str(v).replace("\\", "\\\\").replace('"', '\\"') + '"'


def write_text(path, text: str) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text if text.endswith("\n") else text + "\n")


def write_atomic(path, data: bytes) -> None:
    """Replace ``path`` by ``data`` atomically: written to ``path.tmp``,
    fsynced, renamed over ``path``, the directory fsynced; a kill at any
    point leaves the old file or the new one, never a torn one."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    fsync_dir(path.parent)


def fsync_dir(folder: Path) -> None:
    """Make a rename or a new entry in ``folder`` survive a power cut
    (POSIX: the rename is durable only once its directory is fsynced)."""
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class StopRequest:
    """Ctrl-C (SIGINT) as a request to stop, polled at safe points.

    Inside ``with StopRequest() as stop:`` a SIGINT only sets a flag, so
    it can never land inside a half-done step (an episode's learning, a
    checkpoint being written, a C call); the loop asks ``stop()`` where
    stopping is safe, saves the state of its last finished unit of work
    and exits.  Nothing is installed outside the main thread or where
    SIGINT is ignored (a pool worker, whose driver stops it), so there
    Ctrl-C keeps its usual meaning."""

    def __init__(self) -> None:
        self.signum: Optional[int] = None
        self._old = None

    def __call__(self) -> bool:
        """True once SIGINT arrived."""
        return self.signum is not None

    def _handler(self, signum, frame) -> None:
        self.signum = signum

    def __enter__(self) -> "StopRequest":
        import signal
        import threading
        if threading.current_thread() is threading.main_thread() and \
                signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:
            self._old = signal.signal(signal.SIGINT, self._handler)
        return self

    def __exit__(self, *exc) -> None:
        import signal
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)
            self._old = None


# ---- statistics ---------------------------------------------------------------

def _betacf(a: float, b: float, x: float) -> float:
    """Continued fraction of the regularized incomplete beta function
    (modified Lentz's method)."""
    tiny = 1e-300
    qab, qap, qam = a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 400):
        m2 = 2 * m
        aa = m * (b - m) * x / ((qam + m2) * (a + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c
        c = c if abs(c) > tiny else tiny
        h *= d * c
        aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c
        c = c if abs(c) > tiny else tiny
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < 1e-15:
            break
    return h


def _betainc(a: float, b: float, x: float) -> float:
    """Regularized incomplete beta I_x(a, b)."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    lbt = (math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b)
           + a * math.log(x) + b * math.log1p(-x))
    if x < (a + 1.0) / (a + b + 2.0):
        return math.exp(lbt) * _betacf(a, b, x) / a
    return 1.0 - math.exp(lbt) * _betacf(b, a, 1.0 - x) / b


def _t_cdf(t: float, df: float) -> float:
    x = df / (df + t * t)
    tail = 0.5 * _betainc(df / 2.0, 0.5, x)
    return 1.0 - tail if t > 0 else tail


def t_quantile(p: float, df: float) -> float:
    """Quantile of Student's t with ``df`` degrees of freedom (bisection on
    the CDF; |error| < 1e-12).  t_quantile(0.975, 19) = 2.0930..."""
    if not 0.0 < p < 1.0 or not df > 0:
        raise ValueError(f"t_quantile: need 0 < p < 1 and df > 0 (got p={p}, df={df})")
    if p == 0.5:
        return 0.0
    if p < 0.5:
        return -t_quantile(1.0 - p, df)
    lo, hi = 0.0, 1.0
    while _t_cdf(hi, df) < p:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if _t_cdf(mid, df) < p:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-13:
            break
    return 0.5 * (lo + hi)


def mean_ci(values: Iterable[float], level: float = 0.95,
            bounds: Optional[Tuple[float, float]] = None) -> Dict[str, Any]:
    """Mean of ``values`` with a two-sided Student-t confidence interval
    across them (the seeds): {"mean", "ci_low", "ci_high", "n", "sd"}.
    With fewer than 2 values the interval is None.  ``bounds`` (lo, hi)
    clips the interval to the quantity's range (e.g. (0, 1) for a rate)."""
    v = np.asarray([float(x) for x in values], dtype=np.float64)
    n = int(v.size)
    if n == 0:
        return {"mean": None, "ci_low": None, "ci_high": None, "n": 0, "sd": None}
    m = float(v.mean())
    if n < 2:
        return {"mean": m, "ci_low": None, "ci_high": None, "n": n, "sd": None}
    sd = float(v.std(ddof=1))
    half = t_quantile(0.5 + level / 2.0, n - 1) * sd / math.sqrt(n)
    lo, hi = m - half, m + half
    if bounds is not None:
        lo, hi = max(lo, bounds[0]), min(hi, bounds[1])
    return {"mean": m, "ci_low": lo, "ci_high": hi, "n": n, "sd": sd}


def window_rates(success: np.ndarray, window: int, level: float = 0.95) -> List[Dict[str, Any]]:
    """Success rate per window of ``window`` episodes: ``success`` is a
    (seeds, episodes) 0/1 array; each window gives the mean over seeds of
    the per-seed rate, with a t-interval across seeds clipped to [0, 1]
    (the last window may be shorter)."""
    success = np.atleast_2d(np.asarray(success, dtype=np.float64))
    episodes = success.shape[1]
    out = []
    for start in range(0, episodes, window):
        end = min(start + window, episodes)
        per_seed = success[:, start:end].mean(axis=1)
        st = mean_ci(per_seed, level, bounds=(0.0, 1.0))
        out.append({"start": start, "end": end, "rate": st["mean"],
                    "ci_low": st["ci_low"], "ci_high": st["ci_high"],
                    "min_seed": float(per_seed.min()), "max_seed": float(per_seed.max())})
    return out


def first_success(success: Sequence) -> Optional[int]:
    """0-based index of the first successful episode, or None."""
    idx = np.flatnonzero(np.asarray(success))
    return int(idx[0]) if idx.size else None


def mean_or_none(values) -> Optional[float]:
    v = np.asarray(values, dtype=np.float64)
    return float(v.mean()) if v.size else None


# ---- progress and reports -----------------------------------------------------

def progress(total: int, desc: str, enabled: bool = True, unit: str = "ep"):
    """A tqdm bar on stderr (hidden when ``enabled`` is False or stderr is
    not a terminal)."""
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr,
                disable=(not enabled) or None, dynamic_ncols=True, leave=False)


def md_table(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """A GitHub Markdown table."""
    lines = ["| " + " | ".join(str(h) for h in header) + " |",
             "|" + "|".join("---" for _ in header) + "|"]
    for r in rows:
        lines.append("| " + " | ".join(str(c) for c in r) + " |")
    return "\n".join(lines)


def fmt_ci(st: Mapping[str, Any], digits: int = 3, scale: float = 1.0) -> str:
    """'m [lo, hi]' for a mean_ci / window_rates record ('n/a' if empty)."""
    m = st.get("mean", st.get("rate"))
    if m is None:
        return "n/a"
    f = f"{{:.{digits}f}}"
    if st.get("ci_low") is None:
        return f.format(m * scale)
    return (f.format(m * scale) + " [" + f.format(st["ci_low"] * scale) + ", "
            + f.format(st["ci_high"] * scale) + "]")
