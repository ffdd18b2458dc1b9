"""needsbot bring-up tools (smbus2): IMU, servo calibration, I2C scan,
policy inspection, plots."""
