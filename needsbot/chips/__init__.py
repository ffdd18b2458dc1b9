"""needsbot.chips: the robot's chips as register models, once, for Python.

* :class:`PCA9685` (needsbot.chips.pca9685): the servo PWM board;
* :class:`MPU` (needsbot.chips.mpu): the MPU-6050 / 6500 / 9250 IMU, the
  9250's AK8963 magnetometer behind it (needsbot.chips.ak8963);
* :class:`VL53L0X` (needsbot.chips.vl53l0x): the range sensor;
* :class:`Bus` (needsbot.chips.bus): devices by address, I2C transactions,
  the models' clock.

Each model's docstring names the datasheet sections it follows and what it
leaves out.  The bring-up tools' emulated SMBus (needsbot.tools.emulated)
and the SITL bridge (needsbot.sim.sitl.bridge) are built on these; the
firmware's C tests use their twin, firmware/i2c_emu.c, and both replay the
transaction scripts of tests/vectors/ (``*_transactions.txt``), so the two
cannot drift apart.  The numbers of the MPU family (ranges, sensitivities,
encoding) are shared/nl_imu.c's, through needsbot.core, and the PCA9685's
frame arithmetic shared/nl_servo.c's.  The register addresses and bits are
needsbot.chips.registers', which the bring-up drivers (needsbot.tools) use
too: the hand-written transaction scripts pin them to the datasheets (see
that module).
"""
from needsbot.chips.bus import Bus, Device, NoAcknowledge
from needsbot.chips.mpu import MPU
from needsbot.chips.pca9685 import PCA9685
from needsbot.chips.vl53l0x import VL53L0X

__all__ = ["Bus", "Device", "NoAcknowledge", "MPU", "PCA9685", "VL53L0X"]
