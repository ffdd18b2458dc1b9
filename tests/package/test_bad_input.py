"""Bad input, every file kind, every command: one table.

Each row breaks one file (robot.ini, servo_calibration.ini, imu.ini,
policy.nlp, policy.ini, a TOML config or sweep spec, needsbot.ini) and runs
one command on it in a subprocess; the command must exit with the row's
status and say, in one line (argparse's usage lines aside), which file
(and line) and which key, and how to fix it, with no traceback, leaving
nothing behind (no output folder, the input files unchanged).  The
firmware binary's rows run when NEEDSBOT_FW names it (make test-bad-input
builds it)."""
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SHARED = ROOT / "shared"
FW = os.environ.get("NEEDSBOT_FW")
# What a fix sounds like: "fix: ...", an instruction after the reason
# ("...: the data was damaged; use the .bak file"), or the valid choices.
FIX = re.compile(r"\bfix\b|[:;] (use|check|give|add|remove|put|pass|run|write|train)\b|"
                 r"did you mean|valid keys|keep one|must be|choose|use one of")


def _edit(src: Path, dst: Path, fn) -> Path:
    dst.write_text(fn(src.read_text()))
    return dst


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A tiny trained quadruped run (leg, nl), a paper-set one and cart-pole
    policies of both learners."""
    d = tmp_path_factory.mktemp("runs")
    quad = ["train", "quadruped", "--episodes", "1", "--max-actions", "5", "--no-progress",
            "--no-plot"]
    for args in (quad + ["--primitives", "leg", "--out", str(d / "leg")],
                 quad + ["--primitives", "paper", "--out", str(d / "paper")],
                 ["train", "cartpole", "--episodes", "20", "--no-progress", "--out",
                  str(d / "cp")],
                 ["train", "cartpole", "--algo", "ql", "--episodes", "20", "--no-progress",
                  "--out", str(d / "cpq")]):
        p = subprocess.run([sys.executable, "-m", "needsbot", *args], capture_output=True,
                           text=True)
        assert p.returncode == 0, p.stderr
    return d


def _policy_beside(tmp: Path, runs: Path, policy_from: str, ini_fn=None) -> Path:
    """tmp/p/policy.nlp (from run policy_from) beside the leg run's policy.ini
    (edited by ini_fn)."""
    d = tmp / "p"
    d.mkdir()
    shutil.copy(runs / policy_from / "policy.nlp", d / "policy.nlp")
    text = (runs / "leg" / "policy.ini").read_text()
    (d / "policy.ini").write_text(ini_fn(text) if ini_fn else text)
    return d / "policy.nlp"


def _corrupt(p: Path) -> None:
    data = bytearray(p.read_bytes())
    data[-5] ^= 0xFF
    p.write_bytes(bytes(data))


def _truncate(p: Path) -> None:
    p.write_bytes(p.read_bytes()[:100])


# ---- the rows -------------------------------------------------------------------
# (id, setup(tmp, runs) -> (argv, the file the message must name), exit status,
#  regexes the message must match)

def _evaluate(policy_from, ini_fn=None, damage=None):
    def setup(tmp, runs):
        pol = _policy_beside(tmp, runs, policy_from, ini_fn)
        if damage:
            damage(pol)
        return (["evaluate", str(pol), "--episodes", "1", "--no-progress", "--no-gif",
                 "--out", str(tmp / "eval")], pol if ini_fn is None else pol.with_name(
                     "policy.ini"))
    return setup


def _quad_with(file_kind, fn, option):
    """train quadruped with one of its input files broken."""
    def setup(tmp, runs):
        src = {"servo_calibration": SHARED / "servo_calibration.ini"}[file_kind]
        bad = _edit(src, tmp / f"{file_kind}.ini", fn)
        return (["train", "quadruped", "--episodes", "1", "--no-progress", option, str(bad),
                 "--out", str(tmp / "out")], bad)
    return setup


def _config(cmd, text):
    def setup(tmp, runs):
        cfg = tmp / "c.toml"
        cfg.write_text(text)
        flag = "--spec" if cmd[0] == "sweep" else "--config"
        return cmd + [flag, str(cfg), "--no-progress", "--out", str(tmp / "out")], cfg
    return setup


def _robot_for_trainer(fn):
    """train quadruped on a broken robot.ini (the package's, replaced in the
    subprocess)."""
    def setup(tmp, runs):
        bad = _edit(SHARED / "robot.ini", tmp / "robot.ini", fn)
        return (["-c", "import sys, pathlib, needsbot.core.robot as r; "
                 f"r.DEFAULT_ROBOT_INI = pathlib.Path({str(bad)!r}); "
                 "from needsbot.cli import main; sys.exit(main(sys.argv[1:]))",
                 "train", "quadruped", "--episodes", "1", "--no-progress",
                 "--out", str(tmp / "out")], bad)
    return setup


def _robot_for_servo_cal(fn):
    def setup(tmp, runs):
        bad = _edit(SHARED / "robot.ini", tmp / "robot.ini", fn)
        return (["servo-cal", "--emulate", "--robot", str(bad), "--file",
                 str(tmp / "out" / "c.ini")], bad)
    return setup


def _imu(fn):
    def setup(tmp, runs):
        bad = _edit(SHARED / "imu.ini", tmp / "imu.ini", fn)
        return ["imu", "--emulate", "--settings", str(bad), "--count", "1"], bad
    return setup


def _dup_section(name, key="x_m"):
    """[name] again at the end, with a key (a header without keys merges
    nothing: the firmware takes it, so Python does too)."""
    def fn(text):
        return text + f"\n[{name}]\n{key} = 1\n"
    return fn


def _dup_key(section, key):
    def fn(text):
        head = f"[{section}]\n"
        i = text.index(head) + len(head)
        line = next(l for l in text[i:].splitlines() if l.startswith(key))
        return text[:i] + line + "\n" + text[i:]
    return fn


QUAD_CMD = ["train", "quadruped", "--episodes", "1"]
ROWS = [
    # policy.nlp: corrupt, truncated, missing, of another task or set
    ("evaluate/policy.nlp corrupt", _evaluate("leg", damage=_corrupt), 1, [r"CRC", r"\.bak"]),
    ("evaluate/policy.nlp truncated", _evaluate("leg", damage=_truncate), 1, [r"truncated"]),
    ("evaluate/policy.nlp missing", _evaluate("leg", damage=lambda p: p.unlink()), 1,
     [r"no such file"]),
    ("evaluate/cart-pole nl policy", _evaluate("cp"), 1, [r"has 2 primitives", r"\(leg\) has 8"]),
    ("evaluate/cart-pole ql policy", _evaluate("cpq"), 1, [r"Q-learning", r"algo = nl"]),
    ("evaluate/paper policy, leg ini", _evaluate("paper"), 1, [r"has 531441 primitives"]),
    # policy.ini
    ("evaluate/policy.ini section twice", _evaluate("leg", _dup_section("sense", "goal_m")), 1,
     [r"policy.ini:\d+: \[sense\] given twice"]),
    ("evaluate/policy.ini key twice", _evaluate("leg", _dup_key("sense", "roll_bins")), 1,
     [r"policy.ini:\d+: \[sense\] roll_bins given twice"]),
    ("evaluate/policy.ini unknown key",
     _evaluate("leg", lambda t: t.replace("[sense]\n", "[sense]\nroll_binz = 3\n")), 1,
     [r"policy.ini:\d+: .*roll_binz"]),
    ("evaluate/policy.ini bad value",
     _evaluate("leg", lambda t: re.sub(r"roll_bins = \d+", "roll_bins = 0", t)), 1,
     [r"policy.ini:\d+: .*roll_bins"]),
    ("evaluate/policy.ini bad set",
     _evaluate("leg", lambda t: t.replace("set = 1", "set = 7")), 1,
     [r"policy.ini:\d+: \[primitives\] set = 7"]),
    # servo_calibration.ini
    ("train quadruped/servo_calibration key twice",
     _quad_with("servo_calibration", _dup_key("servo.fl_hip", "min_us"), "--servo-calibration"),
     2, [r"servo_calibration.ini:\d+: \[servo.fl_hip\] min_us given twice"]),
    ("train quadruped/servo_calibration bad value",
     _quad_with("servo_calibration", lambda t: t.replace("direction = 1", "direction = 2", 1),
                "--servo-calibration"), 2, [r"servo_calibration.ini:\d+: .*direction = 2"]),
    # robot.ini: the trainer's and the bring-up tool's
    ("train quadruped/robot.ini section twice",
     _robot_for_trainer(_dup_section("body", "mass_kg")), 2,
     [r"robot.ini:\d+: \[body\] given twice \(first at line \d+\)"]),
    ("train quadruped/robot.ini key twice", _robot_for_trainer(_dup_key("body", "mass_kg")), 2,
     [r"robot.ini:\d+: \[body\] mass_kg given twice"]),
    ("train quadruped/robot.ini bad value",
     _robot_for_trainer(lambda t: re.sub(r"\nmass_kg = [\d.]+", "\nmass_kg = heavy", t, 1)), 2,
     [r"robot.ini:\d+: \[body\] mass_kg = 'heavy'"]),
    ("servo-cal/robot.ini key twice", _robot_for_servo_cal(_dup_key("body", "mass_kg")), 1,
     [r"robot.ini:\d+: \[body\] mass_kg given twice"]),
    # imu.ini
    ("imu/imu.ini key twice", _imu(_dup_key("imu", "address")), 1,
     [r"imu.ini:\d+: \[imu\] address given twice"]),
    ("imu/imu.ini bad value", _imu(lambda t: re.sub(r"\naddress = \S+", "\naddress = 0x50", t)),
     1, [r"imu.ini:\d+: \[imu\] address = 0x50"]),
    # needsbot.ini, as the SITL bridge reads it (the firmware's rows are below)
    ("sitl/needsbot.ini key twice", lambda tmp, runs: (
        ["sitl", "--config", str(_edit(ROOT / "firmware" / "config" / "sitl.ini",
                                       tmp / "sitl.ini", _dup_key("paths", "calibration")))],
        tmp / "sitl.ini"), 2, [r"sitl.ini:\d+: \[paths\] calibration given twice"]),
    # TOML configs and sweep specs
    ("train quadruped/config unknown key", _config(QUAD_CMD, "roll_binz = 3\n"), 2,
     [r"c.toml", r"roll_binz", r"did you mean 'roll_bins'"]),
    ("train cartpole/config wrong type", _config(["train", "cartpole"], "r_max = 'high'\n"), 2,
     [r"c.toml", r"r_max"]),
    ("train cartpole/config key twice",
     _config(["train", "cartpole"], "[nl]\nr_max = 0.5\n[task]\nr_max = 0.4\n"), 2,
     [r"c.toml", r"r_max", r"given twice"]),
    ("compare cartpole/config bad value", _config(["compare", "cartpole"], "episodes = 0\n"), 2,
     [r"episodes"]),
    ("sweep cartpole/spec unknown key",
     _config(["sweep", "cartpole"], "[[stage]]\nname = 's'\nconfigs = [{ lambdda = 0.5 }]\n"), 2,
     [r"c.toml", r"lambdda"]),
]


def _said(stderr: str):
    """The message lines: stderr without argparse's usage block."""
    lines = [l for l in stderr.splitlines() if l.strip()]
    if lines and lines[0].startswith("usage:"):
        lines = [l for l in lines if ": error: " in l]
    return lines


@pytest.mark.parametrize("name,setup,status,needles", ROWS, ids=[r[0] for r in ROWS])
def test_bad_input(tmp_path, runs, name, setup, status, needles):
    argv, named = setup(tmp_path, runs)
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    cmd = [sys.executable, *argv] if argv[0] == "-c" else [sys.executable, "-m", "needsbot",
                                                          *argv]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300, stdin=subprocess.DEVNULL)
    assert p.returncode == status, (p.returncode, p.stdout, p.stderr)
    assert "Traceback" not in p.stderr + p.stdout, p.stderr
    said = _said(p.stderr)
    assert len(said) == 1, said
    line = said[0]
    assert named.name in line, (named.name, line)
    for n in needles:
        assert re.search(n, line), (n, line)
    assert FIX.search(line), ("no fix", line)
    # nothing left behind: no output folder, every input file as it was
    for out in ("out", "eval"):
        assert not (tmp_path / out).exists(), f"{out} left behind"
    after = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    assert after == before


# ---- the firmware binary ---------------------------------------------------------

def _fw_config(tmp: Path, **paths) -> Path:
    text = (ROOT / "firmware" / "config" / "needsbot.ini").read_text()
    paths = dict({"robot": SHARED / "robot.ini", "calibration": SHARED / "servo_calibration.ini",
                  "imu": SHARED / "imu.ini"}, **paths)
    for key, value in paths.items():
        text = re.sub(rf"(?m)^{key} = .*$", f"{key} = {value}", text)
    cfg = tmp / "needsbot.ini"
    cfg.write_text(text)
    return cfg


FW_ROWS = [
    ("needsbot.ini key twice", lambda tmp: _edit(_fw_config(tmp), tmp / "needsbot.ini",
                                                 _dup_key("loop", "rate_hz")),
     "needsbot.ini", [r"\[loop\] rate_hz given twice"]),
    ("needsbot.ini bad value", lambda tmp: _edit(_fw_config(tmp), tmp / "needsbot.ini",
                                                 lambda t: t.replace("rate_hz = 50",
                                                                     "rate_hz = fast")),
     "needsbot.ini", [r"rate_hz = fast"]),
    ("needsbot.ini bad episode limit", lambda tmp: _edit(
        _fw_config(tmp), tmp / "needsbot.ini",
        lambda t: t.replace("max_episodes = 0", "max_episodes = -1")),
     "needsbot.ini", [r"\[loop\] max_episodes = -1", r"between 0 and 1000000"]),
    ("robot.ini section twice", lambda tmp: _fw_config(
        tmp, robot=_edit(SHARED / "robot.ini", tmp / "robot.ini",
                         _dup_section("body", "mass_kg"))),
     "robot.ini", [r"\[body\] given twice"]),
    ("servo_calibration.ini key twice", lambda tmp: _fw_config(
        tmp, calibration=_edit(SHARED / "servo_calibration.ini", tmp / "servo_calibration.ini",
                          _dup_key("servo.fl_hip", "min_us"))),
     "servo_calibration.ini", [r"\[servo.fl_hip\] min_us given twice"]),
]


@pytest.mark.skipif(not FW, reason="NEEDSBOT_FW (the firmware binary) not set")
@pytest.mark.parametrize("name,make,named,needles", FW_ROWS, ids=[r[0] for r in FW_ROWS])
def test_firmware_bad_input(tmp_path, name, make, named, needles):
    cfg = make(tmp_path)
    p = subprocess.run([FW, "--config", str(cfg), "--bus", "emu", "--check-config"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 78, (p.returncode, p.stderr)
    said = [l for l in p.stderr.splitlines() if l.strip() and ": warning: " not in l]
    assert len(said) == 1, said
    assert named in said[0] and FIX.search(said[0]), said[0]
    for n in needles:
        assert re.search(n, said[0]), (n, said[0])
