/*
 * fw_timing.h - control-loop timing statistics without allocation: tick
 * period, jitter (|period - nominal|) as a histogram for the p99, deadline
 * overruns, and the CPU time each tick used.
 */
#ifndef FW_TIMING_H
#define FW_TIMING_H

#include <stdint.h>

/* Jitter histogram: 10 us bins up to 50 ms; the last bin holds the rest. */
#define FW_TIMING_BIN_NS 10000
#define FW_TIMING_BINS 5000

typedef struct fw_timing {
    uint64_t nominal_ns;       /* the configured period */
    uint64_t ticks;            /* periods measured */
    uint64_t overruns;         /* ticks whose work ended past the deadline */
    uint64_t period_sum_ns, period_min_ns, period_max_ns;
    uint64_t cpu_sum_ns, cpu_max_ns;
    uint32_t jitter_hist[FW_TIMING_BINS];
} fw_timing;

void fw_timing_reset(fw_timing *t, uint64_t nominal_ns);
/* One measured period (start of this tick minus start of the last). */
void fw_timing_period(fw_timing *t, uint64_t period_ns);
/* CPU time a tick's work took. */
void fw_timing_cpu(fw_timing *t, uint64_t cpu_ns);
/* Jitter percentile q (0..1) in ns, upper edge of its bin; 0 if empty. */
uint64_t fw_timing_jitter_pct(const fw_timing *t, double q);
/* Log one summary line (fw_log, level info) headed by `what`. */
void fw_timing_log(const fw_timing *t, const char *what);

#endif /* FW_TIMING_H */
