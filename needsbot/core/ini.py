"""INI files read the way the firmware reads them, for every Python loader
(robot.ini, servo_calibration.ini, imu.ini, policy.ini).

The firmware reads its INI files with inih through one reader
(firmware/fw_ini.c) that refuses a section or a key given twice and a
continuation line; this module reads the lines by the same rules and
hands back (section, key, value, line), so the loaders give each key to
the C key table of shared/ (the one rule set for the values) and every
error names the file, the line, the [section] key and the fix, in one
line.  Syntax (inih's defaults): ``[section]``; ``key = value`` or
``key : value``; ``;`` or ``#`` starts a comment line, `` ;`` an inline
comment; names keep their case; surrounding whitespace is stripped.
"""
from __future__ import annotations

import os
from typing import Dict, List, NamedTuple, Optional, Tuple


class IniError(ValueError):
    """The file is no INI file the firmware would read (one line: file,
    line, section or key, fix)."""


class Item(NamedTuple):
    section: str
    key: str
    value: str
    line: int


def with_fix(reason: str) -> str:
    """A C key table's reason ("what: how to fix it") as "what; fix: how"
    (unchanged when it already says "fix")."""
    if "fix" in reason:
        return reason
    what, sep, how = reason.partition(": ")
    return f"{what}; fix: {how}" if sep else reason


def _strip_inline(value: str) -> str:
    for i, ch in enumerate(value):
        if ch == ";" and i > 0 and value[i - 1] in " \t":
            return value[:i]
    return value


def parse_ini(text: str, where: str) -> List[Item]:
    """Every key of ``text`` (the file ``where``) in file order; IniError
    for a line that is no section, key or comment, a key before any
    section, a section or key given twice, a continuation line."""
    items: List[Item] = []
    sections: Dict[str, int] = {}
    keys: Dict[str, int] = {}
    section: Optional[str] = None
    header = 0
    for n, raw in enumerate(text.splitlines(), 1):
        if n == 1 and raw.startswith("\ufeff"):
            raw = raw[1:]
        line = raw.strip()
        if not line or line[0] in ";#":
            continue
        if raw[0] in " \t" and keys:    # inih: the next line of the last key's value
            last = items[-1]
            raise IniError(f"{where}:{n}: [{section}] {last.key}: a continuation line (it "
                           f"starts with a space or a tab, so it would be a second line of the "
                           f"value of line {last.line}); fix: remove the leading whitespace, or "
                           f"join the line to {last.key}'s value")
        if line[0] == "[":
            end = line.find("]")
            if end < 0:
                raise IniError(f"{where}:{n}: {line!r}: a section header without ']'; fix: "
                               f"write it as [name]")
            section, header, keys = line[1:end].strip(), n, {}
            continue
        cut = [i for i in (line.find("="), line.find(":")) if i >= 0]
        if not cut:
            raise IniError(f"{where}:{n}: {line!r} is no key = value line; fix: write "
                           f"key = value, or start the line with ; to make it a comment")
        key = line[:min(cut)].strip()
        value = _strip_inline(line[min(cut) + 1:]).strip()
        if section is None:
            raise IniError(f"{where}:{n}: {key} comes before any [section]; fix: put it "
                           f"under the [section] it belongs to")
        if not keys:    # the section's first key: as fw_ini, a header without keys is none
            if section in sections:
                raise IniError(f"{where}:{header}: [{section}] given twice (first at line "
                               f"{sections[section]}): its keys would merge, the last value "
                               f"winning; fix: remove one of them (keep every key once, in "
                               f"one [{section}])")
            sections[section] = header
        if key in keys:
            raise IniError(f"{where}:{n}: [{section}] {key} given twice (first at line "
                           f"{keys[key]}): the last value would win; fix: remove one of them")
        keys[key] = n
        items.append(Item(section, key, value, n))
    return items


def read_ini(path: os.PathLike, what: str, fix: str) -> Tuple[str, List[Item]]:
    """(text, items) of the INI file ``path``; IniError if it cannot be
    read (``what`` names the file's role, ``fix`` how to get one)."""
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except FileNotFoundError:
        raise IniError(f"{os.fspath(path)}: {what} not found; fix: {fix}") from None
    except (OSError, UnicodeDecodeError) as e:
        why = e.strerror if isinstance(e, OSError) and e.strerror else str(e)
        raise IniError(f"{os.fspath(path)}: cannot read the {what} ({why}); fix: {fix}") from None
    return text, parse_ini(text, os.fspath(path))
