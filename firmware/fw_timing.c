/*
 * fw_timing.c - loop timing statistics.
 */
#include "fw_timing.h"

#include <string.h>

#include "fw_log.h"

void fw_timing_reset(fw_timing *t, uint64_t nominal_ns)
{
    memset(t, 0, sizeof *t);
    t->nominal_ns = nominal_ns;
    t->period_min_ns = UINT64_MAX;
}

void fw_timing_period(fw_timing *t, uint64_t period_ns)
{
    uint64_t j = period_ns > t->nominal_ns ? period_ns - t->nominal_ns
                                           : t->nominal_ns - period_ns;
    uint64_t bin = j / FW_TIMING_BIN_NS;
    t->ticks++;
    t->period_sum_ns += period_ns;
    if (period_ns < t->period_min_ns) t->period_min_ns = period_ns;
    if (period_ns > t->period_max_ns) t->period_max_ns = period_ns;
    t->jitter_hist[bin < FW_TIMING_BINS ? bin : FW_TIMING_BINS - 1]++;
}

void fw_timing_cpu(fw_timing *t, uint64_t cpu_ns)
{
    t->cpu_sum_ns += cpu_ns;
    if (cpu_ns > t->cpu_max_ns)
        t->cpu_max_ns = cpu_ns;
}

uint64_t fw_timing_jitter_pct(const fw_timing *t, double q)
{
    uint64_t need, seen = 0;
    unsigned i;
    if (t->ticks == 0)
        return 0;
    need = (uint64_t)(q * (double)t->ticks + 0.999999);
    if (need == 0)
        need = 1;
    for (i = 0; i < FW_TIMING_BINS; i++) {
        seen += t->jitter_hist[i];
        if (seen >= need)
            return (uint64_t)(i + 1) * FW_TIMING_BIN_NS;
    }
    return (uint64_t)FW_TIMING_BINS * FW_TIMING_BIN_NS;
}

void fw_timing_log(const fw_timing *t, const char *what)
{
    double n = t->ticks ? (double)t->ticks : 1.0;
    double cpu_mean_us = t->cpu_sum_ns / 1e3 / n;
    fw_log(FW_LOG_INFO,
           "%s: ticks=%llu period mean=%.3f ms min=%.3f max=%.3f "
           "jitter p99=%.3f ms overruns=%llu cpu mean=%.1f us max=%.1f us "
           "(%.2f%% of the period)",
           what, (unsigned long long)t->ticks, t->period_sum_ns / 1e6 / n,
           t->ticks ? t->period_min_ns / 1e6 : 0.0, t->period_max_ns / 1e6,
           fw_timing_jitter_pct(t, 0.99) / 1e6,
           (unsigned long long)t->overruns, cpu_mean_us,
           t->cpu_max_ns / 1e3,
           t->nominal_ns ? 100.0 * cpu_mean_us * 1e3 / t->nominal_ns : 0.0);
}
