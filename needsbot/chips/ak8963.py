"""The AK8963 magnetometer of the MPU-9250, as a register model (AKM
datasheet MS1356-E-02, section 8.3), the twin of firmware/i2c_emu.c's.

It answers at 0x0C only while its MPU's INT_PIN_CFG BYPASS_EN is set; WIA
reads 0x48; the fuse ROM's ASA (0x10..0x12, 128: no adjustment) reads only
in fuse-ROM mode (CNTL1 0x0F); in a continuous mode (CNTL1 mode 2: 8 Hz,
6: 100 Hz) the first read of each period takes a sample of the field
(ST1 DRDY, HX..HZ little-endian, ST2 HOFL when it saturates); reading ST2
clears DRDY.  The field is set in the body frame (uT) and encoded with the
shared C (nl_imu_mag_to_counts: the chip's axes and 0.15 uT counts).
"""
from __future__ import annotations

from typing import Callable, Optional, Sequence

from needsbot.chips.bus import Device
from needsbot.chips.registers import (AK8963_MODE_FUSE_ROM, AK8963_REG_ASAX, AK8963_REG_CNTL1,
                                      AK8963_REG_HXL, AK8963_REG_ST1, AK8963_REG_ST2,
                                      AK8963_REG_WIA, AK8963_ST1_DRDY, AK8963_ST2_HOFL,
                                      AK8963_WIA, MPU_INT_PIN_CFG_BYPASS_EN,
                                      MPU_REG_INT_PIN_CFG)
from needsbot.core._nl import ffi, lib

#: the sample period (ns) of each continuous mode (CNTL1 bits 3:0)
PERIOD_NS = {0x02: 125_000_000, 0x06: 10_000_000}
#: the 16-bit output's limit (datasheet 8.3.5): a count there is an overflow
SATURATED = 32760


class AK8963(Device):
    """The magnetometer behind ``mpu`` (a needsbot.chips.mpu.MPU model).
    ``field``: a function of the time (s) giving the body-frame field (uT),
    or None for :meth:`set_field`'s."""

    def __init__(self, mpu: Device, field: Optional[Callable[[float], Sequence[float]]] = None,
                 asa: Sequence[int] = (128, 128, 128)) -> None:
        super().__init__()
        self.mpu = mpu
        self.field = field
        self.asa = [int(v) for v in asa]
        self.regs[AK8963_REG_WIA] = AK8963_WIA
        self._counts = [0, 0, 0]
        self._next_ns = 0
        self._c = ffi.new("double[3]")
        self._k = ffi.new("int16_t[3]")

    def answers(self, address: int) -> bool:
        return (super().answers(address) and
                bool(self.mpu.regs[MPU_REG_INT_PIN_CFG] & MPU_INT_PIN_CFG_BYPASS_EN))

    def set_field(self, field_ut: Sequence[float]) -> None:
        """The field it measures from now on (body frame, uT)."""
        self._c[0:3] = [float(v) for v in field_ut]
        lib.nl_imu_mag_to_counts(self._c, self._k)
        self._counts = list(self._k)

    def read_register(self, reg: int) -> int:
        if AK8963_REG_ASAX <= reg < AK8963_REG_ASAX + 3:
            fuse = (self.regs[AK8963_REG_CNTL1] & 0x0F) == AK8963_MODE_FUSE_ROM
            return self.asa[reg - AK8963_REG_ASAX] if fuse else 0
        value = self.regs[reg]
        if reg == AK8963_REG_ST2:
            self.regs[AK8963_REG_ST1] &= ~AK8963_ST1_DRDY & 0xFF
        return value

    def write_register(self, reg: int, value: int) -> None:
        if reg == AK8963_REG_CNTL1:
            self.regs[reg] = value
            self._next_ns = self.bus.now_ns if self.bus else 0

    def begin_read(self, now_ns: int) -> None:
        period = PERIOD_NS.get(self.regs[AK8963_REG_CNTL1] & 0x0F)
        if not period or now_ns < self._next_ns:
            return
        if self.field is not None:
            self.set_field(self.field(now_ns / 1e9))
        for i, c in enumerate(self._counts):
            self.regs[AK8963_REG_HXL + 2 * i:AK8963_REG_HXL + 2 * i + 2] = \
                (c & 0xFFFF).to_bytes(2, "little")
        self.regs[AK8963_REG_ST1] |= AK8963_ST1_DRDY
        over = any(abs(c) >= SATURATED for c in self._counts)
        self.regs[AK8963_REG_ST2] = 0x10 | (AK8963_ST2_HOFL if over else 0)
        self._next_ns = now_ns // period * period + period
