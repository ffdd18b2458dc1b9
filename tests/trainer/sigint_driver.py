"""A ``needsbot`` command with one hook where a test's Ctrl-C lands.

    python sigint_driver.py DIR HOOK N -- needsbot-arguments...

HOOK says where the command pauses, the Nth time it gets there:

* ``none``: nowhere (the uninterrupted run);
* ``import``: as the command's module is imported (numpy, PyBullet ...);
* ``task``: as the quadruped trainer builds the simulated robot;
* ``tick``: after the Nth control tick of the quadruped (the controller's
  start-up ticks included, so N picks a point inside some episode);
* ``save``: inside the Nth quadruped checkpoint, between episodes.csv and
  policy.nlp;
* ``chunk``: before the Nth chunk of cart-pole episodes;
* ``commit``: inside the Nth run folder the runner commits (compare, sweep),
  before its files are written.

There it creates ``DIR/paused`` holding its pid and waits until ``DIR/sent``
exists: the test sends SIGINT to that pid, then creates ``sent``, so the
signal is delivered while the command is at the hook.  The exit status is
the command's.  Test code only.
"""
import functools
import os
import sys
import time
from pathlib import Path


def _pause(where: Path) -> None:
    (where / "paused").write_text(str(os.getpid()))
    deadline = time.monotonic() + 60.0
    while not (where / "sent").exists():
        if time.monotonic() > deadline:
            sys.exit("sigint_driver: no signal came within 60 s")
        time.sleep(0.01)


def _hook(owner, name: str, n: int, where: Path, after: bool) -> None:
    """Wrap owner.name to pause on its nth call (after it ran, if after)."""
    real = getattr(owner, name)
    calls = [0]

    @functools.wraps(real)
    def wrapped(*args, **kwargs):
        calls[0] += 1
        if calls[0] == n and not after:
            _pause(where)
        result = real(*args, **kwargs)
        if calls[0] == n and after:
            _pause(where)
        return result

    setattr(owner, name, wrapped)


def main() -> int:
    where, hook, n = Path(sys.argv[1]), sys.argv[2], int(sys.argv[3])
    assert sys.argv[4] == "--"
    args = sys.argv[5:]
    if hook == "tick":
        from needsbot.sim.quadruped.body import QuadrupedBody
        _hook(QuadrupedBody, "tick", n, where, after=True)
    elif hook == "save":
        from needsbot.trainer import quadruped
        _hook(quadruped, "_write_rows", n, where, after=True)
    elif hook == "chunk":
        from needsbot.sim.cartpole import NativeEngine
        _hook(NativeEngine, "run", n, where, after=False)
    elif hook == "commit":
        from needsbot.trainer.runner import RunStore
        _hook(RunStore, "commit", n, where, after=False)
    elif hook == "task":
        from needsbot.trainer import quadruped
        _hook(quadruped.Task, "__init__", n, where, after=False)
    elif hook not in ("none", "import"):
        sys.exit(f"sigint_driver: unknown hook {hook!r}")
    import importlib
    import types
    from needsbot import cli
    if hook == "import":
        shim = types.SimpleNamespace(import_module=importlib.import_module)
        _hook(shim, "import_module", n, where, after=False)
        cli.importlib = shim
    return cli.main(args)


if __name__ == "__main__":
    sys.exit(main())
