"""needsbot.core.imu_settings (imu.ini through shared/nl_imu.c's key
table, the firmware's) and needsbot.core.mpu (the family's numbers, from
the C)."""
import math

import pytest

from needsbot import data_file
from needsbot.core import mpu
from needsbot.core.imu_settings import ImuSettings, ImuSettingsError, parse_imu_settings


def test_tables_come_from_the_c():
    assert mpu.ACCEL_LSB_PER_G == {2: 16384.0, 4: 8192.0, 8: 4096.0, 16: 2048.0}
    assert mpu.GYRO_LSB_PER_DPS == {250: 131.0, 500: 65.5, 1000: 32.8, 2000: 16.4}
    assert mpu.DLPF_HZ == (260, 184, 94, 44, 21, 10, 5)
    assert mpu.WHO_AM_I == {"mpu6050": 0x68, "mpu6500": 0x70, "mpu9250": 0x71}
    assert mpu.type_for_who(0x73) == "mpu9250" and mpu.type_for_who(0x12) is None
    assert mpu.smplrt_div(100, 3) == 9 and mpu.smplrt_div(1000, 0) == 7
    accel, gyro = mpu.si_from_counts((8192, 0, 0, 131, 0, 0), 8192.0, 131.0)
    assert accel[0] == mpu.GRAVITY and gyro[0] == math.radians(1.0)
    assert mpu.counts_from_si(accel, gyro, 8192.0, 131.0) == (8192, 0, 0, 131, 0, 0)
    assert mpu.temp_c(-3400, "mpu6050") == pytest.approx(26.53)
    with pytest.raises(ValueError, match="auto, mpu6050"):
        mpu.type_code("bmi160")


def test_defaults_are_the_firmwares():
    # an empty file reads as the C's defaults, and so does the dataclass
    assert parse_imu_settings("", "empty.ini") == ImuSettings()
    s = ImuSettings()
    assert (s.type, s.address, s.sample_rate_hz, s.gyro_range_dps, s.accel_range_g,
            s.dlpf_hz, s.accel_scale, s.calibrated) == ("auto", 0, 100, 500, 4, 44, [1.0] * 3, 0)
    assert "address" not in s.to_ini()             # not set: the firmware probes
    shipped = ImuSettings.load(data_file("imu.ini"))
    assert shipped.address == 0x68 and shipped.type == "auto"


def test_writer_writes_what_the_table_reads_back():
    s = ImuSettings(type="mpu9250", bus=3, address=0x69, sample_rate_hz=250, gyro_range_dps=2000,
                    accel_range_g=16, dlpf_hz=5, gyro_bias=[0.1, -1.0, 1e-7],
                    accel_offset=[4.999999999999999, -0.0, 1 / 3], accel_scale=[0.5, 1.5, 1.1],
                    calibrated=1)
    back = parse_imu_settings(s.to_ini(), "x.ini")
    assert back == s and [repr(v) for v in back.accel_offset] == [repr(v) for v in s.accel_offset]
    s.check()


@pytest.mark.parametrize("text,needle", [
    ("[imu]\ngyro_range_dps = 300\n", r"x.ini:2: \[imu\] gyro_range_dps = 300: bad value; fix: 250, 500, 1000 or 2000"),
    ("[imu]\ntype = MPU6050\n", r"\[imu\] type = MPU6050: bad value; fix: auto, mpu6050, mpu6500 or mpu9250"),
    ("[imu]\nType = auto\n", r"\[imu\] Type = auto: unknown key; fix: the keys of \[imu\] are type"),
    ("[imu]\nsample_rate_hz = 010\n", None),    # base 0, as the firmware's strtoul: 8 Hz
    ("[calibration]\ngyro_bias_x = 2\n", r"gyro_bias_x = 2: bad value; fix: a number of rad/s, -1..1"),
    ("[calibration]\ncalibrated = maybe\n", r"calibrated = maybe: bad value; fix: 0 or 1"),
    ("[servo.fl_hip]\nchannel = 1\n", r"\[servo.fl_hip\] channel = 1: unknown section; fix: the sections"),
    ("[imu]\naddress\n", r"x.ini:2: 'address' is no key = value line; fix"),
    ("[imu]\naddress = 0x68\naddress = 0x69\n", r"x.ini:3: \[imu\] address given twice "
                                                 r"\(first at line 2\).*; fix: remove"),
])
def test_bad_files_name_the_key_and_the_fix(text, needle):
    if needle is None:
        assert parse_imu_settings(text, "x.ini").sample_rate_hz == 8
        return
    with pytest.raises(ImuSettingsError, match=needle):
        parse_imu_settings(text, "x.ini")


def test_inline_comments_as_inih_reads_them():
    s = parse_imu_settings("[imu]\ndlpf_hz = 94 ; the 94 Hz band\n; a comment\n# another\n", "c.ini")
    assert s.dlpf_hz == 94


def test_check_refuses_what_the_firmware_refuses(tmp_path):
    for bad in (ImuSettings(address=0x50), ImuSettings(accel_scale=[1.0, 2.0, 1.0]),
                ImuSettings(gyro_bias=[math.nan, 0.0, 0.0]), ImuSettings(type="bmi160")):
        with pytest.raises(ImuSettingsError, match=r"settings.ini:\d+: "):
            bad.check("settings.ini")
    with pytest.raises(ImuSettingsError, match="nope.ini: cannot read the IMU settings"):
        ImuSettings.load(tmp_path / "nope.ini")
