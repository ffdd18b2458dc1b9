"""Every tool runs as `python -m tools.X`, has --help, and works --emulate."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "MPLBACKEND": "Agg"}


def run(args, cwd, stdin=""):
    return subprocess.run([sys.executable, "-m", *args], cwd=cwd, input=stdin, text=True,
                          capture_output=True, env=ENV, timeout=120)


@pytest.mark.parametrize("tool", ["imu", "servo_cal", "i2cscan", "policy", "plot", "gen_vectors"])
def test_help(tool, tmp_path):
    r = run([f"tools.{tool}", "--help"], ROOT)
    assert r.returncode == 0, r.stderr
    assert "usage: python -m tools." in r.stdout or "usage:" in r.stdout


def test_imu_emulated_end_to_end(tmp_path):
    r = run(["tools.imu", "--emulate", "--count", "3", "--rate", "50"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("roll") == 3 and (tmp_path / "imu.ini").exists()
    r = run(["tools.imu", "--emulate", "--calibrate", "--seconds", "0.3"], tmp_path, stdin="\n\n")
    assert r.returncode == 0, r.stderr + r.stdout
    assert "calibrated = 1" in (tmp_path / "imu.ini").read_text()


def test_servo_cal_emulated_from_a_pipe(tmp_path):
    r = run(["tools.servo_cal", "--emulate", "--slew", "50"], tmp_path, stdin="+ + c s q\n")
    assert r.returncode == 0, r.stderr
    text = (tmp_path / "servo_calibration.ini").read_text()
    assert "[servo.fl_abd]\nchannel = 0\ncenter_us = 1520\n" in text


def test_scan_without_hardware_explains(tmp_path):
    r = run(["tools.i2cscan", "--bus", "239"], tmp_path)
    assert r.returncode == 1 and "/dev/i2c-239 does not exist" in r.stderr and "Traceback" not in r.stderr
