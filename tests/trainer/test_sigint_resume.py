"""Ctrl-C anywhere, then resume: the same bytes as a run never stopped.

Each case starts a command in a subprocess (tests/trainer/sigint_driver.py,
which pauses it at one landing point), sends SIGINT to its pid, checks that
it stops with status 130, one line and no traceback, continues it
(``--resume`` for the trainers, the same command for compare and sweep)
and compares the files with those of an uninterrupted run."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

DRIVER = Path(__file__).with_name("sigint_driver.py")

QUAD = ["train", "quadruped", "--episodes", "6", "--max-actions", "30", "--seed", "3",
        "--checkpoint-every", "2", "--no-progress", "--no-plot"]
QUAD_FILES = ("policy.nlp", "episodes.csv", "policy.ini", "settings.json", "checkpoint.json")
CART = ["train", "cartpole", "--episodes", "400", "--seed", "2", "--no-progress"]
CART_FILES = ("policy.nlp", "episodes.csv", "summary.json", "config.toml")


def _needsbot(args, timeout=300):
    return subprocess.run([sys.executable, "-m", "needsbot", *args], capture_output=True,
                          text=True, timeout=timeout)


def _interrupted(tmp: Path, hook: str, n: int, args) -> subprocess.CompletedProcess:
    """Run args under the driver, SIGINT at the hook's nth time; the
    finished process."""
    ctl = tmp / "ctl"
    ctl.mkdir()
    proc = subprocess.Popen([sys.executable, str(DRIVER), str(ctl),
                             hook, str(n), "--", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not (ctl / "paused").exists():
        assert proc.poll() is None, f"finished before the hook: {proc.communicate()}"
        assert time.monotonic() < deadline, "the hook was never reached"
        time.sleep(0.01)
    assert int((ctl / "paused").read_text()) == proc.pid
    os.kill(proc.pid, signal.SIGINT)
    (ctl / "sent").touch()
    out, err = proc.communicate(timeout=300)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def _stopped_cleanly(p: subprocess.CompletedProcess):
    assert p.returncode == 130, (p.returncode, p.stdout, p.stderr)
    assert "Traceback" not in p.stderr, p.stderr
    said = [line for line in (p.stdout + p.stderr).splitlines() if line.strip()]
    assert len(said) == 1, said


@pytest.fixture(scope="module")
def quad_reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("quad") / "ref"
    p = _needsbot(QUAD + ["--out", str(out)])
    assert p.returncode == 0, p.stderr
    return out


# Landing points: while the command is imported, while the robot is built,
# in the controller's start-up of episode 0, inside episodes 1 and 4, inside
# the checkpoint after episode 2 (between episodes.csv and policy.nlp).
@pytest.mark.parametrize("hook,n", [("import", 1), ("task", 1), ("tick", 3),
                                    ("tick", 300), ("tick", 900), ("save", 3)])
def test_quadruped_sigint_resumes_to_the_same_bytes(tmp_path, quad_reference, hook, n):
    out = tmp_path / "run"
    p = _interrupted(tmp_path, hook, n, QUAD + ["--out", str(out)])
    _stopped_cleanly(p)
    if (out / "settings.json").exists():
        rows = (out / "episodes.csv").read_text().splitlines()[1:]
        assert all(r.split(",")[3] == "0" for r in rows), "a cut episode was written"
        r = _needsbot(["train", "quadruped", "--resume", str(out), "--no-progress",
                       "--no-plot"])
    else:   # stopped before the run folder existed: the same command again
        assert not out.exists() or not any(out.iterdir()), list(out.iterdir())
        r = _needsbot(QUAD + ["--out", str(out)])
    assert r.returncode == 0, r.stderr
    for f in QUAD_FILES:
        assert (out / f).read_bytes() == (quad_reference / f).read_bytes(), f
    assert not (out / "policy.nlp.bak").exists()


def test_quadruped_sigint_in_the_last_save_changes_nothing(tmp_path, quad_reference):
    """Inside the final save (every episode done): the run is complete."""
    out = tmp_path / "run"
    p = _interrupted(tmp_path, "save", 5, QUAD + ["--out", str(out)])
    assert p.returncode == 0 and "[complete]" in p.stdout, (p.stdout, p.stderr)
    for f in QUAD_FILES:
        assert (out / f).read_bytes() == (quad_reference / f).read_bytes(), f


@pytest.fixture(scope="module")
def cart_reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("cart") / "ref"
    p = _needsbot(CART + ["--out", str(out)])
    assert p.returncode == 0, p.stderr
    return out


# While the command is imported; 400 episodes run in 100 chunks of 4: before
# the first, in the middle, before the one before the last.
@pytest.mark.parametrize("hook,n", [("import", 1), ("chunk", 1), ("chunk", 37),
                                    ("chunk", 99)])
def test_cartpole_sigint_resumes_to_the_same_bytes(tmp_path, cart_reference, hook, n):
    out = tmp_path / "run"
    p = _interrupted(tmp_path, hook, n, CART + ["--out", str(out)])
    _stopped_cleanly(p)
    if (out / "config.toml").exists():
        assert not (out / "episodes.csv").exists()
        r = _needsbot(["train", "cartpole", "--resume", str(out), "--no-progress"])
    else:
        r = _needsbot(CART + ["--out", str(out)])
    assert r.returncode == 0, r.stderr
    for f in CART_FILES:
        assert (out / f).read_bytes() == (cart_reference / f).read_bytes(), f
    assert sorted(p.name for p in out.iterdir()) == sorted(CART_FILES)


_TIMING = ("cpu", "wall", "seconds", "host", "pid", "attempts")


def _untimed(obj):
    """A JSON value without the keys that hold timings or the host."""
    if isinstance(obj, dict):
        return {k: _untimed(v) for k, v in obj.items() if not any(t in k for t in _TIMING)}
    if isinstance(obj, list):
        return [_untimed(v) for v in obj]
    return obj


def _tree(root: Path):
    """Every data file's bytes under root (JSON without timings)."""
    import json
    files = {}
    for p in sorted(root.rglob("*")):
        if p.is_file() and p.suffix in (".json", ".csv", ".toml", ".nlp", ".ini"):
            data = p.read_bytes()
            if p.suffix == ".json":
                data = json.dumps(_untimed(json.loads(data))).encode()
            files[str(p.relative_to(root))] = data
    return files


COMPARE = ["compare", "cartpole", "--seeds", "3", "--episodes", "60", "--jobs", "1",
           "--no-progress"]


@pytest.mark.parametrize("n", [1, 3])
def test_compare_sigint_then_the_same_command(tmp_path, n):
    ref = tmp_path / "ref"
    assert _needsbot(COMPARE + ["--out", str(ref)]).returncode == 0
    out = tmp_path / "cmp"
    p = _interrupted(tmp_path, "commit", n, COMPARE + ["--out", str(out)])
    assert p.returncode == 130, (p.stdout, p.stderr)
    assert "Traceback" not in p.stderr, p.stderr
    runs = list((out / "runs").iterdir()) if (out / "runs").exists() else []
    assert len(runs) == n and not any(x.name.startswith(".") for x in runs), runs
    r = _needsbot(COMPARE + ["--out", str(out)])
    assert r.returncode == 0, r.stderr
    got, want = _tree(out), _tree(ref)
    assert got.keys() == want.keys()
    for k, v in want.items():
        assert got[k] == v, k


SWEEP_SPEC = """
[[stage]]
name = "list"
seeds = 2
configs = [ { label = "paper defaults" }, { lambda = 0.5 } ]

[[stage]]
name = "around"
kind = "one-at-a-time"
seeds = 2
base = "best"
vary = { beta = [0.5] }
"""


def test_sweep_sigint_then_the_same_command(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text(SWEEP_SPEC)
    args = ["sweep", "cartpole", "--spec", str(spec), "--episodes", "60", "--no-progress"]
    ref = tmp_path / "ref"
    assert _needsbot(args + ["--out", str(ref)]).returncode == 0
    out = tmp_path / "sw"
    p = _interrupted(tmp_path, "commit", 3, args + ["--out", str(out)])
    assert p.returncode == 130, (p.stdout, p.stderr)
    assert "Traceback" not in p.stderr, p.stderr
    r = _needsbot(args + ["--out", str(out)])
    assert r.returncode == 0, r.stderr
    got, want = _tree(out), _tree(ref)
    assert got.keys() == want.keys()
    for k, v in want.items():
        assert got[k] == v, k
