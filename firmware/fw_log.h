/*
 * fw_log.h - log lines on stderr.  Under systemd (JOURNAL_STREAM set) each
 * line starts with the syslog priority "<N>", which journald turns into
 * the entry's priority; on a terminal it starts with "needsbot: LEVEL: ".
 */
#ifndef FW_LOG_H
#define FW_LOG_H

enum fw_log_level { FW_LOG_ERR = 3, FW_LOG_WARN = 4, FW_LOG_NOTE = 5,
                    FW_LOG_INFO = 6, FW_LOG_DEBUG = 7 };

/* Lines above this level are dropped (default FW_LOG_INFO; --verbose
 * sets FW_LOG_DEBUG, --quiet FW_LOG_WARN). */
extern int fw_log_max_level;

#if defined(__GNUC__)
__attribute__((format(printf, 2, 3)))
#endif
void fw_log(int level, const char *fmt, ...);

#endif /* FW_LOG_H */
