/*
 * fw_robot.h - the robot description and the policy's task settings read
 * with nl_quad's key tables (the same ones the simulator's Python loader
 * uses), through fw_ini.h (no section or key given twice).
 */
#ifndef FW_ROBOT_H
#define FW_ROBOT_H

#include <stddef.h>
#include <stdio.h>

#include "fw_config.h"
#include "nl_quad.h"

/* Read and check a robot description (shared/robot.ini's keys) from
 * stream f (the caller's: a file or fmemopen'ed memory), named name in
 * messages.  0, or -EINVAL with err naming the file, line, [section] key
 * and the fix (-EIO, -ENOMEM: fw_ini_parse_file). */
int fw_robot_read(nl_quad_robot *r, FILE *f, const char *name, char *err,
                  size_t errlen);
/* fw_robot_read of the file at path; -errno (-ENOENT, -EACCES) when it
 * cannot be opened, err saying which setting names it. */
int fw_robot_load(nl_quad_robot *r, const char *path, char *err,
                  size_t errlen);

/* Read the task settings written beside a policy ([sense], [primitives])
 * from stream f (named name; read twice: f must be seekable, a file or
 * fmemopen'ed memory): primitive-set defaults first (set from
 * [primitives] set, 0 or 1), then the file, then every value checked
 * against its key's range (nl_quad_task_check).  Other sections are not
 * used (but a section or key given twice is refused there too).  0, or
 * -EINVAL + err naming the file, [section] key and the fix (-EIO,
 * -ENOMEM: fw_ini_parse_file).  *sense and *prims are set on success. */
int fw_task_read(nl_quad_sense_cfg *sense, nl_quad_primset *prims, FILE *f,
                 const char *name, char *err, size_t errlen);
/* fw_task_read of the file at path; -errno when it cannot be opened. */
int fw_task_load(nl_quad_sense_cfg *sense, nl_quad_primset *prims,
                 const char *path, char *err, size_t errlen);

#endif /* FW_ROBOT_H */
