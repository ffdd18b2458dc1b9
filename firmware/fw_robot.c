/*
 * fw_robot.c - robot.ini and policy task settings through nl_quad's key
 * tables.
 */
#include "fw_robot.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "fw_ini.h"

typedef struct robot_ctx {
    nl_quad_robot *r;
    nl_quad_sense_cfg *sense;
    nl_quad_primset *prims;
    int pass;                 /* task: 0 finds the set, 1 sets the keys */
    int status;               /* first nl_quad status != OK */
    char what[300];
} robot_ctx;

static int robot_handler(void *user, const char *s, const char *n,
                         const char *v)
{
    robot_ctx *c = user;
    int rc;
    if (c->status)
        return 0;
    rc = nl_quad_robot_set(c->r, s, n, v);
    if (rc != NL_QUAD_OK) {
        c->status = rc;
        snprintf(c->what, sizeof c->what, "[%s] %s = %s: %s", s, n, v,
                 nl_quad_strerror(rc));
        return 0;
    }
    return 1;
}

/* Parse stream f (named name) with the firmware's INI rule (fw_ini.h)
 * and handler h.  0, or -EINVAL with err naming the file, line, [section]
 * key and the fix (-EIO, -ENOMEM: fw_ini_parse_file). */
static int parse(FILE *f, const char *name, ini_handler h, robot_ctx *c,
                 char *err, size_t errlen)
{
    fw_ini_names seen;
    int line, rc = fw_ini_parse_file(f, name, h, c, &seen, &line, err,
                                     errlen);
    if (rc == -ECANCELED) {
        snprintf(err, errlen, "%s:%d: %s", name, line, c->what);
        rc = -EINVAL;
    }
    return rc;
}

int fw_robot_read(nl_quad_robot *r, FILE *f, const char *name, char *err,
                  size_t errlen)
{
    robot_ctx c;
    const char *sec = NULL, *key = NULL;
    int rc;
    memset(&c, 0, sizeof c);
    c.r = r;
    nl_quad_robot_init(r);
    if ((rc = parse(f, name, robot_handler, &c, err, errlen)) < 0)
        return rc;
    rc = nl_quad_robot_check(r, &sec, &key);
    if (rc != NL_QUAD_OK) {
        snprintf(err, errlen, "%s: [%s] %s: %s", name, sec ? sec : "?",
                 key ? key : "?", nl_quad_strerror(rc));
        return -EINVAL;
    }
    return 0;
}

int fw_robot_load(nl_quad_robot *r, const char *path, char *err,
                  size_t errlen)
{
    int rc;
    FILE *f = fw_ini_open(path, &rc, NULL, 0);
    if (!f) {
        snprintf(err, errlen, "%s: cannot open the robot description: %s; "
                 "fix: set [paths] robot to shared/robot.ini's installed copy",
                 path, strerror(-rc));
        return rc;
    }
    rc = fw_robot_read(r, f, path, err, errlen);
    fclose(f);
    return rc;
}

static int task_handler(void *user, const char *s, const char *n,
                        const char *v)
{
    robot_ctx *c = user;
    int rc;
    if (c->status)
        return 0;
    if (strcmp(s, "sense") && strcmp(s, "primitives"))
        return 1;                    /* the trainer's other sections */
    if (c->pass == 0) {
        if (strcmp(s, "primitives") || strcmp(n, "set"))
            return 1;
        rc = nl_quad_task_set(NULL, c->prims, s, n, v);
        /* The set picks the defaults of pass 1: refused here, at its line,
         * when there is no such set. */
        if (rc == NL_QUAD_OK &&
            nl_quad_primset_default(c->prims, c->prims->set) != NL_QUAD_OK) {
            c->status = NL_QUAD_EVALUE;
            snprintf(c->what, sizeof c->what, "[%s] %s = %s: no such "
                     "primitive set; fix: 0 (paper) or 1 (leg), as the "
                     "trainer wrote it", s, n, v);
            return 0;
        }
    } else {
        rc = nl_quad_task_set(c->sense, c->prims, s, n, v);
    }
    if (rc != NL_QUAD_OK) {
        c->status = rc;
        snprintf(c->what, sizeof c->what, "[%s] %s = %s: %s", s, n, v,
                 nl_quad_strerror(rc));
        return 0;
    }
    return 1;
}

int fw_task_read(nl_quad_sense_cfg *sense, nl_quad_primset *prims, FILE *f,
                 const char *name, char *err, size_t errlen)
{
    robot_ctx c;
    const char *sec, *key, *rule;
    int rc;
    uint32_t set;
    memset(&c, 0, sizeof c);
    c.sense = sense;
    c.prims = prims;
    /* Pass 0: which primitive set, so its defaults go in first. */
    nl_quad_primset_default(prims, NL_QUAD_SET_LEG);
    if ((rc = parse(f, name, task_handler, &c, err, errlen)) < 0)
        return rc;
    set = prims->set;
    nl_quad_primset_default(prims, set);
    nl_quad_sense_default(sense, set);
    c.pass = 1;
    if (fseek(f, 0L, SEEK_SET) != 0) {
        snprintf(err, errlen, "%s: cannot read it twice (%s); fix: give a "
                 "file, not a pipe", name, strerror(errno));
        return -EIO;
    }
    if ((rc = parse(f, name, task_handler, &c, err, errlen)) < 0)
        return rc;
    /* Each value parsed; now every one in its range, and the state key
     * within 64 bits: the sensing and the primitive set refuse anything
     * else later, with no line to name. */
    if (nl_quad_task_check(sense, prims, &sec, &key, &rule) != NL_QUAD_OK) {
        snprintf(err, errlen, "%s: [%s]%s%s: out of range; fix: %s", name,
                 sec, key ? " " : "", key ? key : "", rule);
        return -EINVAL;
    }
    return 0;
}

int fw_task_load(nl_quad_sense_cfg *sense, nl_quad_primset *prims,
                 const char *path, char *err, size_t errlen)
{
    int rc;
    FILE *f = fw_ini_open(path, &rc, NULL, 0);
    if (!f) {
        snprintf(err, errlen, "%s: cannot open the policy's task settings: "
                 "%s; fix: copy the .ini the trainer wrote beside the policy, "
                 "or set [paths] task", path, strerror(-rc));
        return rc;
    }
    rc = fw_task_read(sense, prims, f, path, err, errlen);
    fclose(f);
    return rc;
}
