/*
 * fw_ini.h - the one INI reader of the firmware, used by every loader
 * (needsbot.ini, robot.ini, servo_calibration.ini, imu.ini, the policy's
 * task .ini): inih underneath, with the rule Python's configparser
 * (strict, the trainer's and the tools' reader) applies to the same
 * files: a section or a key given twice is refused.  inih alone merges
 * them, the last value winning, so a second "[loop] rate_hz = 5" at the
 * end of needsbot.ini would silently run the loop at 5 Hz.
 *
 * The rule, as inih hands the keys over (each with its section, in file
 * order):
 *   - a duplicated section is a section name seen again after another
 *     section; it is named at the line of its second [header];
 *   - a duplicated key is a key seen twice in its section; since a section
 *     cannot come back, only the keys of the current section are kept;
 *   - a continuation line (one starting with a space or a tab, which inih
 *     hands over as the previous key once more and configparser joins to
 *     its value) is refused too: one line per value.
 * Not seen: a duplicated section with no key in either place (inih calls
 * nobody for it; it merges no value either).
 *
 *   - a line longer than INI_MAX_LINE - 1 (199) characters is refused
 *     (inih would read its tail as a line of its own: the end of a long
 *     comment taken for a key), and so is a NUL byte (it would cut the
 *     line short, unseen).
 * Line numbers are the file's lines (the reader hands inih one whole line
 * per read).
 */
#ifndef FW_INI_H
#define FW_INI_H

#include <stddef.h>
#include <stdio.h>

#include <ini.h>

/* Capacity of the names one file may hold: longest section or key name
 * (the shipped files' longest is 22 characters), sections in one file
 * (robot.ini has 17) and keys in one section (robot.ini's [leg] has 12,
 * a policy's [sense] 15). */
#define FW_INI_NAME_MAX 64
#define FW_INI_SECTIONS_MAX 64
#define FW_INI_KEYS_MAX 64

typedef struct fw_ini_name {
    char name[FW_INI_NAME_MAX];
    int line;                 /* where it was first seen */
} fw_ini_name;

/* What one parse has seen: caller-owned storage (about 8.5 KiB; on the
 * stack is fine), filled by fw_ini_parse. */
typedef struct fw_ini_names {
    fw_ini_name section[FW_INI_SECTIONS_MAX];
    size_t sections;
    fw_ini_name key[FW_INI_KEYS_MAX];   /* of the current section */
    size_t keys;
} fw_ini_names;

/* Parse the INI text of stream f (read from where it stands to its end;
 * the caller opens and closes it: a file, or fmemopen'ed memory), named
 * name in messages, with inih, calling handler(user, section, key,
 * value) for every key in file order (inih's handler: nonzero to go on,
 * 0 to refuse the key, the handler keeping why in its own context).
 * Nothing is called after the first problem.  Returns
 *   0          every line parsed and every key taken;
 *   -EINVAL    the text breaks the rule or is not INI, err naming the file,
 *              the line and the fix: "NAME:LINE: [SECTION] KEY given twice
 *              (first at line N): ...; fix: remove one of them" (a section
 *              given twice, a continuation line, a line too long, a NUL
 *              byte, more names than the capacity, a line inih cannot
 *              parse alike);
 *   -ECANCELED the handler refused a key (err untouched: the handler's
 *              context says why; *line is that key's);
 *   -EIO       reading f failed (err: "NAME:LINE: read error; fix: ...");
 *   -ENOMEM    inih could not allocate its line buffer.
 * *line (may be NULL): the line of the first problem, 0 when none.
 * err may be NULL (errlen 0). */
int fw_ini_parse_file(FILE *f, const char *name, ini_handler handler,
                      void *user, fw_ini_names *seen, int *line, char *err,
                      size_t errlen);

/* Open path for reading: the stream (the caller fcloses it), or NULL with
 * *rc = -errno (-ENOENT, -EACCES, ...) and err "PATH: cannot open:
 * REASON" (err may be NULL, errlen 0); *rc = 0 on success. */
FILE *fw_ini_open(const char *path, int *rc, char *err, size_t errlen);

/* fw_ini_parse_file of the file at path: its returns, and -errno when it
 * cannot be opened (as fw_ini_open). */
int fw_ini_parse(const char *path, ini_handler handler, void *user,
                 fw_ini_names *seen, int *line, char *err, size_t errlen);

#endif /* FW_INI_H */
