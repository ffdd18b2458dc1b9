/*
 * fuzz_imu.c - libFuzzer target for the IMU settings loader (imu.ini:
 * firmware/fw_config.c fw_imu_read, through shared/nl_imu.c's key table,
 * which the bring-up tools' loader calls too).
 *
 * Any text must give 0 or a documented status naming the file.  Settings
 * it accepts must pass nl_imu_cfg_check, and what the firmware derives
 * from them must be defined: the chip's register values (DLPF_CFG 0..6,
 * SMPLRT_DIV 0..255 giving at least the asked rate when the divider
 * reaches it), the sensitivities > 0, and the frozen-data limit
 * (fw_imu_stale_limit, 1..10^6 ticks) at the loop rates the runtime
 * config allows (1..500 Hz).
 */
#define _POSIX_C_SOURCE 200809L
#define FUZZ_NAME "fuzz_imu"
#include "fuzz.h"

#include "fw_config.h"
#include "fw_safety.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static const double rates[] = {1.0, 50.0, 500.0};
    nl_imu_cfg m;
    const char *sec, *key;
    char err[FW_ERR_MAX];
    FILE *f = fuzz_stream(data, size);
    double alsb, glsb;
    uint32_t div, out_hz;
    int rc, dlpf, i;
    memset(err, 0, sizeof err);
    rc = fw_imu_read(&m, f, FUZZ_FILE, err, sizeof err);
    fclose(f);
    fuzz_check_status(rc, err, sizeof err);
    if (rc != 0)
        return 0;
    CHECK(nl_imu_cfg_check(&m, &sec, &key) == NL_IMU_OK,
          "accepted settings its check refuses: [%s] %s", sec, key);
    CHECK(nl_imu_type_name(m.type) != NULL, "type %d", m.type);
    dlpf = nl_imu_dlpf_cfg_for_hz(m.dlpf_hz);
    CHECK(dlpf >= 0 && dlpf < NL_IMU_DLPF_CFGS, "dlpf %u Hz", m.dlpf_hz);
    CHECK(nl_imu_dlpf_hz((uint32_t)dlpf) == m.dlpf_hz, "dlpf round trip");
    div = nl_imu_smplrt_div(m.sample_rate_hz, (uint32_t)dlpf);
    out_hz = dlpf == 0 ? 8000u : 1000u;
    CHECK(div <= 255, "SMPLRT_DIV %u", div);
    CHECK(div == 255 || out_hz / (1u + div) >= m.sample_rate_hz ||
          out_hz < m.sample_rate_hz, "rate %u Hz below the %u asked",
          out_hz / (1u + div), m.sample_rate_hz);
    alsb = nl_imu_accel_lsb_per_g(m.accel_range_g);
    glsb = nl_imu_gyro_lsb_per_dps(m.gyro_range_dps);
    CHECK(alsb > 0.0 && glsb > 0.0, "sensitivities %g %g", alsb, glsb);
    for (i = 0; i < 3; i++) {
        unsigned k = fw_imu_stale_limit(alsb, m.dlpf_hz, m.sample_rate_hz,
                                        rates[i]);
        CHECK(k >= 1 && k <= 1000000u, "stale limit %u at %g Hz", k, rates[i]);
        CHECK(isfinite(m.gyro_bias[i]) && isfinite(m.accel_offset[i]) &&
              m.accel_scale[i] >= 0.5 && m.accel_scale[i] <= 1.5 &&
              m.mag_offset[i] >= -1000.0 && m.mag_offset[i] <= 1000.0,
              "calibration axis %d", i);
    }
    CHECK(m.mag_gain >= 0.0 && m.mag_gain <= 10.0, "mag_gain %g", m.mag_gain);
    return 0;
}
