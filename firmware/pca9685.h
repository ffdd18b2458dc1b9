/*
 * pca9685.h - NXP PCA9685 16-channel 12-bit PWM driver (servo use, 50 Hz).
 * Register numbers and bits from the PCA9685 datasheet (rev. 4), section 7.
 */
#ifndef FW_PCA9685_H
#define FW_PCA9685_H

#include "i2c.h"

#define PCA9685_ADDR_DEFAULT 0x40   /* A5..A0 = 0 */
#define PCA9685_CHANNELS 16

#define PCA9685_REG_MODE1 0x00
#define PCA9685_REG_MODE2 0x01
#define PCA9685_REG_LED0_ON_L 0x06  /* LEDn_ON_L = 0x06 + 4n, then ON_H, OFF_L, OFF_H */
#define PCA9685_REG_ALL_LED_ON_L 0xFA
#define PCA9685_REG_ALL_LED_ON_H 0xFB
#define PCA9685_REG_ALL_LED_OFF_L 0xFC
#define PCA9685_REG_ALL_LED_OFF_H 0xFD
#define PCA9685_REG_PRE_SCALE 0xFE

#define PCA9685_MODE1_BIT_RESTART 0x80
#define PCA9685_MODE1_BIT_EXTCLK 0x40
#define PCA9685_MODE1_BIT_AI 0x20      /* register auto-increment */
#define PCA9685_MODE1_BIT_SLEEP 0x10   /* oscillator off; PRE_SCALE writable */
#define PCA9685_MODE1_BIT_ALLCALL 0x01
#define PCA9685_MODE2_BIT_OUTDRV 0x04  /* totem-pole outputs (servo signal) */
#define PCA9685_LED_BIT_FULL 0x10      /* in LEDn_ON_H / LEDn_OFF_H: full on/off */

/* Internal oscillator, nominal (datasheet 7.3.5); real chips run 23-27 MHz,
 * so the runtime config lets it be measured and set. */
#ifndef PCA9685_OSC_HZ_DEFAULT
#define PCA9685_OSC_HZ_DEFAULT 25000000.0
#endif

/* Counts per PWM period (12-bit counter). */
#define PCA9685_STEPS 4096

typedef struct pca9685 {
    i2c_bus *bus;          /* not owned */
    uint16_t addr;
    double osc_hz;         /* oscillator frequency used for the prescale */
    double pwm_hz;         /* requested PWM frequency */
    uint8_t prescale;      /* PRE_SCALE value written */
    double actual_hz;      /* osc_hz / (4096 (prescale + 1)) */
    uint16_t off[PCA9685_CHANNELS]; /* OFF counts last written (4096 = off) */
} pca9685;

/* PRE_SCALE for a PWM frequency (datasheet eq. 1):
 *   prescale = round(osc_hz / (4096 * pwm_hz)) - 1
 * 25 MHz, 50 Hz: 25e6 / 204800 = 122.07 -> 122 - 1 = 121 (actual 50.08 Hz).
 * Clamped to the chip's 3..255 (1526 Hz .. 24 Hz at 25 MHz). */
uint8_t pca9685_prescale_for(double osc_hz, double pwm_hz);

/* OFF count for a pulse of pulse_us at pwm frequency actual_hz (ON = 0):
 * round(pulse_us * actual_hz * 4096 / 1e6), clamped to 0..4095. */
uint16_t pca9685_count_for_us(double pulse_us, double actual_hz);

/* Bring the chip up: all channels full off, sleep, write PRE_SCALE, totem
 * pole outputs, wake with auto-increment, wait 500 us for the oscillator,
 * restart.  0 or negative errno (-ENXIO: no PCA9685 at addr). */
int pca9685_init(pca9685 *p, i2c_bus *bus, uint16_t addr, double osc_hz,
                 double pwm_hz);

/* Pulse width of one channel in microseconds (ON = 0, OFF from
 * pca9685_count_for_us); <= 0 us sets the channel's full-off bit.  0 or
 * negative errno. */
int pca9685_set_pulse_us(pca9685 *p, unsigned channel, double pulse_us);

/* Several channels in one auto-increment write spanning the lowest to the
 * highest channel set in mask (bit n = channel n); pulse_us[n] for each set
 * bit; channels inside the span but not in mask are rewritten with their
 * last value.  0 or negative errno. */
int pca9685_set_pulses_us(pca9685 *p, uint16_t mask,
                          const double pulse_us[PCA9685_CHANNELS]);

/* Every channel full off at once (ALL_LED_OFF_H.FULL): servos go limp.
 * 0 or negative errno. */
int pca9685_all_off(pca9685 *p);

#endif /* FW_PCA9685_H */
