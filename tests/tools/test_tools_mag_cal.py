"""needsbot mag-cal: the AK8963 model behind the MPU-9250's bypass, the
hard-iron fit, the tool end to end on the emulated bus."""
import io
import math

import numpy as np
import pytest

from needsbot.chips.ak8963 import AK8963 as AKModel
from needsbot.chips.registers import AK8963_ADDR, AK8963_REG_WIA, MPU_ADDR_LOW
from needsbot.core.imu_settings import ImuSettings
from needsbot.tools import mag_cal
from needsbot.tools.emulated import EmulatedSMBus, imu_model


def bus_with(offset=mag_cal.EMULATED_OFFSET, ak=True):
    bus = EmulatedSMBus()
    mpu = bus.add(MPU_ADDR_LOW, imu_model("mpu9250"))
    if ak:
        bus.add(AK8963_ADDR, AKModel(mpu, field=mag_cal.tumbling_field(offset)))
    return bus


def test_model_answers_only_through_the_bypass():
    bus = bus_with()
    with pytest.raises(OSError):
        bus.read_byte_data(AK8963_ADDR, AK8963_REG_WIA)
    bus.write_byte_data(MPU_ADDR_LOW, 0x37, 0x02)
    assert bus.read_byte_data(AK8963_ADDR, AK8963_REG_WIA) == 0x48


def test_tool_finds_the_offsets(tmp_path):
    path = tmp_path / "imu.ini"
    bus = bus_with(offset=(-20.0, 5.0, 14.0))
    out = io.StringIO()
    rc = mag_cal.main(["--settings", str(path), "--seconds", "30"], ask=lambda q: "",
                      out=out, bus=bus, sleep=bus.sleep)
    assert rc == 0, out.getvalue()
    got = ImuSettings.load(path).mag_offset
    assert np.allclose(got, (-20.0, 5.0, 14.0), atol=0.2), got


def test_hard_iron_fit_from_part_of_the_sphere():
    # a quarter of the orientations only: the sphere's centre, not the
    # midpoint of the extremes, is the offset
    rng = np.random.default_rng(0)
    d = rng.normal(size=(400, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    d = d[(d[:, 0] > -0.2) & (d[:, 1] > -0.2)]
    c = np.array([10.0, -30.0, 4.0])
    off, span = mag_cal.hard_iron(c + 48.0 * d)
    assert np.allclose(off, c, atol=1e-9)
    mid = (np.min(c + 48 * d, axis=0) + np.max(c + 48 * d, axis=0)) / 2
    assert not np.allclose(mid, c, atol=5.0)   # so the fit is what finds it


def test_too_little_turning_is_refused(tmp_path, capsys):
    bus = bus_with()
    rc = mag_cal.main(["--settings", str(tmp_path / "imu.ini"), "--seconds", "2"],
                      ask=lambda q: "", out=io.StringIO(), bus=bus, sleep=bus.sleep)
    assert rc == 1
    assert "turn the robot" in capsys.readouterr().err


def test_no_magnetometer(tmp_path, capsys):
    bus = bus_with(ak=False)
    rc = mag_cal.main(["--settings", str(tmp_path / "imu.ini")], ask=lambda q: "",
                      out=io.StringIO(), bus=bus, sleep=bus.sleep)
    assert rc == 1
    assert "no AK8963" in capsys.readouterr().err
