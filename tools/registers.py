"""Register maps and physical constants of the chips the tools drive
(PCA9685: NXP datasheet rev. 4, section 7.3; MPU-6050 register map rev.
4.2; MPU-6500/9250 register maps).  The drivers and the emulated chip
models both use these names, like the firmware's PCA9685_REG_* / MPU_REG_*.
"""

GRAVITY = 9.80665  # m/s^2, standard gravity (the contract's g)

# ---- PCA9685 ----
PCA9685_REG_MODE1 = 0x00
PCA9685_REG_MODE2 = 0x01
PCA9685_REG_LED0_ON_L = 0x06
PCA9685_REG_ALL_LED_ON_L = 0xFA
PCA9685_REG_PRE_SCALE = 0xFE
PCA9685_MODE1_BIT_RESTART = 0x80
PCA9685_MODE1_BIT_AI = 0x20
PCA9685_MODE1_BIT_SLEEP = 0x10
PCA9685_MODE1_BIT_ALLCALL = 0x01
PCA9685_LED_BIT_FULL = 0x10  # bit 4 of LEDn_ON_H / LEDn_OFF_H


# ---- MPU-6050 family ----
MPU_REG_SMPLRT_DIV = 0x19
MPU_REG_CONFIG = 0x1A
MPU_REG_GYRO_CONFIG = 0x1B
MPU_REG_ACCEL_CONFIG = 0x1C
MPU_REG_ACCEL_CONFIG2 = 0x1D  # MPU-6500/9250 only
MPU_REG_ACCEL_XOUT_H = 0x3B
MPU_REG_PWR_MGMT_1 = 0x6B
MPU_REG_WHO_AM_I = 0x75
MPU_PWR1_BIT_RESET = 0x80
MPU_PWR1_BIT_SLEEP = 0x40

# WHO_AM_I values (register 0x75) of the family.
MPU_WHO_AM_I = {"mpu6050": 0x68, "mpu6500": 0x70, "mpu9250": 0x71}

