/*
 * fw_log.c - stderr logging, journald-aware.
 */
#include "fw_log.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

int fw_log_max_level = FW_LOG_INFO;

void fw_log(int level, const char *fmt, ...)
{
    static const char *names[8] = {"emerg", "alert", "crit", "error",
                                   "warning", "note", "info", "debug"};
    char line[768];
    va_list ap;
    if (level > fw_log_max_level)
        return;
    va_start(ap, fmt);
    vsnprintf(line, sizeof line, fmt, ap);
    va_end(ap);
    /* One fputs per line: lines from a crash or a signal stay whole. */
    if (getenv("JOURNAL_STREAM"))
        fprintf(stderr, "<%d>%s\n", level & 7, line);
    else
        fprintf(stderr, "needsbotd: %s: %s\n", names[level & 7], line);
}
