"""Atomic file replacement: a calibration file is either the old one or the
complete new one, never half written, even if the Pi loses power."""
from __future__ import annotations

import os


def atomic_write_text(path: str, text: str) -> None:
    """Write text to path.tmp, fsync it, rename it over path, fsync the
    directory (so the rename itself survives a power cut)."""
    path = os.fspath(path)
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
