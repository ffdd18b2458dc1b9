"""The robot's chips on the bus, once for Python: addresses, register
addresses, bits and identification values of the PCA9685 (NXP product data
sheet rev. 4, section 7.3), the MPU-6050 family (MPU-6000/6050 register map
rev. 4.2, the MPU-6500 and MPU-9250 register maps) and the VL53L0X (ST's
API registers), named like the firmware's (firmware/pca9685.h, mpu.h,
vl53l0x.h: PCA9685_REG_*, *_BIT_*).

The chip models (needsbot.chips) and the bring-up drivers (needsbot.tools)
both use these.  A wrong value here cannot hide behind the sharing: the
transaction scripts of tests/vectors/ (``*_transactions.txt``) are written
by hand from the datasheets, with every register and byte as a literal,
and replayed on the models (tests/chips), the drivers run against the
models (tests/tools), and the firmware's C, with its own copies, replays
the same scripts.  The MPU family's ranges and sensitivities are
shared/nl_imu.c's (needsbot.core.mpu); the PCA9685's frame arithmetic is
shared/nl_servo.c's (needsbot.core.servo).
"""

# ---- PCA9685 ----------------------------------------------------------------
#: the board's address with A0..A5 open
PCA9685_ADDR_DEFAULT = 0x40
PCA9685_REG_MODE1 = 0x00
PCA9685_REG_MODE2 = 0x01
PCA9685_REG_SUBADR1 = 0x02          # SUBADR1..3 at 0x02..0x04
PCA9685_REG_ALLCALLADR = 0x05
PCA9685_REG_LED0_ON_L = 0x06        # LEDn_ON_L, ON_H, OFF_L, OFF_H at 0x06 + 4 n
PCA9685_REG_LED_END = 0x46          # one past LED15_OFF_H
PCA9685_REG_ALL_LED_ON_L = 0xFA     # ALL_LED_ON_L .. ALL_LED_OFF_H at 0xFA..0xFD
PCA9685_REG_ALL_LED_OFF_H = 0xFD
PCA9685_REG_PRE_SCALE = 0xFE
PCA9685_MODE1_BIT_RESTART = 0x80
PCA9685_MODE1_BIT_AI = 0x20         # register auto-increment
PCA9685_MODE1_BIT_SLEEP = 0x10
PCA9685_MODE1_BIT_SUB1 = 0x08       # SUB2 0x04, SUB3 0x02
PCA9685_MODE1_BIT_ALLCALL = 0x01
PCA9685_MODE2_BIT_OUTDRV = 0x04     # totem-pole outputs, what servo boards use
PCA9685_LED_BIT_FULL = 0x10         # bit 4 of LEDn_ON_H (full on) and LEDn_OFF_H (full off)
#: ALLCALLADR after reset (bits 7:1 are the address): the LED all-call
#: address every PCA9685 answers while MODE1.ALLCALL is set
PCA9685_ALLCALLADR_RESET = 0xE0
PCA9685_ALLCALL_ADDRESS = PCA9685_ALLCALLADR_RESET >> 1

# ---- MPU-6050 family --------------------------------------------------------
MPU_ADDR_LOW = 0x68                 # AD0 low
MPU_ADDR_HIGH = 0x69                # AD0 high
MPU_REG_SMPLRT_DIV = 0x19
MPU_REG_CONFIG = 0x1A               # DLPF_CFG in bits 2:0
MPU_REG_GYRO_CONFIG = 0x1B          # FS_SEL in bits 4:3
MPU_REG_ACCEL_CONFIG = 0x1C         # AFS_SEL in bits 4:3
MPU_REG_ACCEL_CONFIG2 = 0x1D        # MPU-6500/9250 only
MPU_REG_ACCEL_XOUT_H = 0x3B         # the 14 sample bytes: accel, temperature, gyro
MPU_REG_PWR_MGMT_1 = 0x6B
MPU_REG_WHO_AM_I = 0x75
#: FS_SEL / AFS_SEL: the range index shifted into bits 4:3
MPU_FS_SHIFT = 3
MPU_PWR1_BIT_DEVICE_RESET = 0x80
MPU_PWR1_BIT_SLEEP = 0x40
MPU_PWR1_CLKSEL_PLL_XGYRO = 0x01    # PLL on the X gyro (6050) / auto (6500): steadier than the 8 MHz RC

# ---- VL53L0X ----------------------------------------------------------------
VL53L0X_ADDR_DEFAULT = 0x29
VL53L0X_REG_SYSRANGE_START = 0x00
VL53L0X_REG_SYSTEM_INTERRUPT_CLEAR = 0x0B
VL53L0X_REG_RESULT_INTERRUPT_STATUS = 0x13
VL53L0X_REG_RESULT_RANGE_STATUS = 0x14
VL53L0X_RANGE_OFFSET = 10           # the range: RESULT_RANGE_STATUS + 10, big-endian mm
VL53L0X_REG_IDENTIFICATION_MODEL_ID = 0xC0
VL53L0X_REG_IDENTIFICATION_REVISION_ID = 0xC2
VL53L0X_MODEL_ID = 0xEE             # reg 0xC0; 0xC1 reads 0xAA
VL53L0X_REVISION_ID = 0x10
VL53L0X_SYSRANGE_BIT_START = 0x01
VL53L0X_INT_STATUS_MASK = 0x07      # RESULT_INTERRUPT_STATUS bits 2:0: new sample ready = 4
VL53L0X_OUT_OF_RANGE_MM = 8190      # nothing in range

# ---- AK8963 (the MPU-9250's magnetometer, AKM datasheet MS1356-E-02) --------
#: MPU-9250 register map 4.15 / 4.29: the bypass that puts the AK8963 on the
#: host's bus, and the MPU's own I2C master that must be off for it
MPU_REG_INT_PIN_CFG = 0x37
MPU_INT_PIN_CFG_BYPASS_EN = 0x02
MPU_REG_USER_CTRL = 0x6A
MPU_USER_CTRL_I2C_MST_EN = 0x20
AK8963_ADDR = 0x0C
AK8963_REG_WIA = 0x00               # reads AK8963_WIA
AK8963_WIA = 0x48
AK8963_REG_ST1 = 0x02               # bit 0 DRDY
AK8963_REG_HXL = 0x03               # HX HY HZ little-endian, 0x03..0x08
AK8963_REG_ST2 = 0x09               # bit 3 HOFL; reading it ends a sample
AK8963_REG_CNTL1 = 0x0A             # bits 3:0 mode, bit 4 BIT (16-bit output)
AK8963_REG_ASAX = 0x10              # fuse ROM ASAX ASAY ASAZ
AK8963_ST1_DRDY = 0x01
AK8963_ST2_HOFL = 0x08
AK8963_MODE_POWER_DOWN = 0x00
AK8963_MODE_FUSE_ROM = 0x0F
AK8963_MODE_CONT_100HZ_16BIT = 0x16
