/*
 * vl53l0x.h - ST VL53L0X time-of-flight range sensor: presence check and a
 * single-shot range read, enough for the growth need's forward distance.
 *
 * Left out on purpose (documented in the README): ST's API "DataInit /
 * StaticInit" tuning sequence, SPAD calibration and reference calibration.
 * The chip measures without them after power-on with its default settings,
 * with less range accuracy (a few percent, and about 1.2 m maximum instead
 * of 2 m); the firmware only uses range changes over an episode, where a
 * constant offset cancels.  Long-range and high-accuracy modes are not
 * supported.
 */
#ifndef FW_VL53L0X_H
#define FW_VL53L0X_H

#include "i2c.h"

#define VL53L0X_ADDR_DEFAULT 0x29

#define VL53L0X_REG_SYSRANGE_START 0x00
#define VL53L0X_REG_SYSTEM_INTERRUPT_CLEAR 0x0B
#define VL53L0X_REG_RESULT_INTERRUPT_STATUS 0x13
#define VL53L0X_REG_RESULT_RANGE_STATUS 0x14
#define VL53L0X_REG_IDENTIFICATION_MODEL_ID 0xC0
#define VL53L0X_MODEL_ID 0xEE
#define VL53L0X_SYSRANGE_BIT_START 0x01
#define VL53L0X_INT_STATUS_MASK 0x07   /* bits 2:0: new-sample-ready = 4 */
/* The range in mm is the big-endian word at RESULT_RANGE_STATUS + 10. */
#define VL53L0X_RANGE_OFFSET 10
/* Readings this large mean "nothing in range" (8190 / 8191 mm). */
#define VL53L0X_OUT_OF_RANGE_MM 8190

typedef struct vl53l0x {
    i2c_bus *bus;      /* not owned */
    uint16_t addr;
    int pending;       /* a measurement was started */
} vl53l0x;

/* Check the model id at addr.  0, -ENXIO (nothing answers) or -ENODEV
 * (something else answers). */
int vl53l0x_probe(vl53l0x *v, i2c_bus *bus, uint16_t addr);
/* Start a single-shot measurement (non-blocking).  0 or negative errno. */
int vl53l0x_start(vl53l0x *v);
/* If the measurement started earlier is ready: *mm = range (millimetres,
 * >= VL53L0X_OUT_OF_RANGE_MM when nothing is in range), clear it, return 0;
 * -EAGAIN if not ready yet; other negative errno on a bus error.  The
 * control loop calls start once and poll once per tick (a measurement
 * takes about 30 ms, so a new range every second tick). */
int vl53l0x_poll(vl53l0x *v, unsigned *mm);

#endif /* FW_VL53L0X_H */
