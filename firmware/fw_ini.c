/*
 * fw_ini.c - inih with configparser's strict rule: no section or key
 * given twice (fw_ini.h).
 */
#include "fw_ini.h"

#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

typedef struct ini_run {
    const char *path;
    FILE *f;
    ini_handler handler;
    void *user;
    fw_ini_names *seen;
    int line;                 /* lines read so far (inih's count) */
    int indented;             /* this line starts with a space or a tab */
    int header_line;          /* line of the last [section] header read */
    char section[FW_INI_NAME_MAX]; /* section of the last key */
    int started;              /* a key was seen (section[] is set) */
    int failed;               /* 0, or the negative status of the first
                                 key refused (by the rule or the handler) */
    int failed_line;
    char *err;
    size_t errlen;
} ini_run;

static int refuse(ini_run *r, int status, const char *fmt, ...);

/* inih's reader: one whole line of the stream per call (its '\n' kept),
 * counting lines as inih does and noting what the duplicate rule needs to
 * know of each.  inih hands it a buffer of num = INI_MAX_LINE bytes; a
 * longer line would come back in pieces, the rest of it read as lines of
 * their own (a comment's tail taken for a key), and a NUL byte would cut
 * a line short unseen: both are refused, and nothing after them is read
 * (NULL: end of input for inih).  Also NULL at the end of the stream, on
 * a read error (fw_ini_parse_file reports it) and after a refused key. */
static char *read_line(char *str, int num, void *stream)
{
    ini_run *r = stream;
    const char *p = str;
    int ch = EOF, n = 0;
    if (r->failed || num < 2)
        return NULL;
    while (n < num - 1 && (ch = getc_unlocked(r->f)) != EOF) {
        if (ch == '\0') {
            r->line++;
            refuse(r, -EINVAL, "%s:%d: a NUL byte; fix: this is no text "
                   "file (write it with a text editor, or as the tool that "
                   "makes it writes it)", r->path, r->line);
            return NULL;
        }
        str[n++] = (char)ch;
        if (ch == '\n')
            break;
    }
    if (n == 0)
        return NULL;
    str[n] = 0;
    r->line++;
    if (n == num - 1 && str[n - 1] != '\n' &&
        (ch = getc_unlocked(r->f)) != EOF &&
        ch != '\n') {
        refuse(r, -EINVAL, "%s:%d: a line longer than %d characters; fix: "
               "shorten it (the firmware's INI reader, inih, reads lines of "
               "at most %d characters)", r->path, r->line, num - 1, num - 1);
        return NULL;
    }
    r->indented = str[0] == ' ' || str[0] == '\t';
    /* inih skips a UTF-8 byte order mark at the start of the file. */
    if (r->line == 1 && !strncmp(p, "\xEF\xBB\xBF", 3))
        p += 3;
    while (*p == ' ' || *p == '\t')
        p++;
    if (*p == '[')
        r->header_line = r->line;
    return str;
}

/* A name in list[0..n), or NULL. */
static const fw_ini_name *find(const fw_ini_name *list, size_t n,
                               const char *name)
{
    size_t i;
    for (i = 0; i < n; i++)
        if (!strcmp(list[i].name, name))
            return &list[i];
    return NULL;
}

/* Append name (seen at line) to list[*n], capacity cap.  0 or -E2BIG. */
static int add(fw_ini_name *list, size_t *n, size_t cap, const char *name,
               int line)
{
    if (*n >= cap || strlen(name) >= FW_INI_NAME_MAX)
        return -E2BIG;
    snprintf(list[*n].name, FW_INI_NAME_MAX, "%s", name);
    list[*n].line = line;
    (*n)++;
    return 0;
}

/* Refuse the key of this line with status; fmt (printf) says why into
 * err, unless it is NULL (the handler's refusal: the handler says why). */
static int refuse(ini_run *r, int status, const char *fmt, ...)
{
    va_list ap;
    r->failed = status;
    r->failed_line = r->line;
    if (fmt && r->err && r->errlen) {
        va_start(ap, fmt);
        vsnprintf(r->err, r->errlen, fmt, ap);
        va_end(ap);
    }
    return 0;
}

/* A key of a section inih hands over: new section?  seen before?  Then
 * the loader's handler. */
static int take_key(void *user, const char *section, const char *key,
                    const char *value)
{
    ini_run *r = user;
    fw_ini_names *s = r->seen;
    const fw_ini_name *first;
    if (r->failed)
        return 0;
    if (!r->started || strcmp(section, r->section)) {
        first = find(s->section, s->sections, section);
        if (first)
            return refuse(r, -EINVAL, "%s:%d: [%s] given twice (first at "
                          "line %d): its keys would merge, the last value "
                          "winning; fix: remove one of them (keep every key "
                          "once, in one [%s])", r->path, r->header_line,
                          section, first->line, section);
        if (add(s->section, &s->sections, FW_INI_SECTIONS_MAX, section,
                r->header_line) < 0)
            return refuse(r, -EINVAL, "%s:%d: [%.100s]: more than %d "
                          "sections or a name of %d characters or more; fix: "
                          "this is no file the firmware reads", r->path,
                          r->line, section, FW_INI_SECTIONS_MAX,
                          FW_INI_NAME_MAX);
        snprintf(r->section, sizeof r->section, "%s", section);
        r->started = 1;
        s->keys = 0;
    }
    first = find(s->key, s->keys, key);
    if (first && r->indented)
        return refuse(r, -EINVAL, "%s:%d: [%s] %s: a continuation line (it "
                      "starts with a space or a tab, so it would be a second "
                      "line of the value of line %d); fix: remove the leading "
                      "whitespace, or join the line to %s's value", r->path,
                      r->line, section, key, first->line, key);
    if (first)
        return refuse(r, -EINVAL, "%s:%d: [%s] %s given twice (first at line "
                      "%d): the last value would win; fix: remove one of "
                      "them", r->path, r->line, section, key, first->line);
    if (add(s->key, &s->keys, FW_INI_KEYS_MAX, key, r->line) < 0)
        return refuse(r, -EINVAL, "%s:%d: [%s] %.100s: more than %d keys in "
                      "the section or a name of %d characters or more; fix: "
                      "this is no file the firmware reads", r->path, r->line,
                      section, key, FW_INI_KEYS_MAX, FW_INI_NAME_MAX);
    if (!r->handler(r->user, section, key, value))
        return refuse(r, -ECANCELED, NULL);
    return 1;
}

FILE *fw_ini_open(const char *path, int *rc, char *err, size_t errlen)
{
    FILE *f = fopen(path, "r");
    int e = errno;
    *rc = 0;
    if (!f) {
        *rc = -e;
        if (err && errlen)
            snprintf(err, errlen, "%s: cannot open: %s", path, strerror(e));
    }
    return f;
}

int fw_ini_parse_file(FILE *f, const char *name, ini_handler handler,
                      void *user, fw_ini_names *seen, int *line, char *err,
                      size_t errlen)
{
    ini_run r;
    int rc;
    if (line)
        *line = 0;
    memset(&r, 0, sizeof r);
    memset(seen, 0, sizeof *seen);
    r.path = name;
    r.f = f;
    r.handler = handler;
    r.user = user;
    r.seen = seen;
    r.err = err;
    r.errlen = errlen;
    /* inih: 0, the first line a handler refused or that did not parse,
     * or -2 when its line buffer could not be allocated. */
    /* One lock for the whole parse: the reader takes a byte at a time. */
    flockfile(f);
    rc = ini_parse_stream(read_line, &r, take_key, &r);
    funlockfile(f);
    if (rc == -2)
        return -ENOMEM;
    /* The first problem wins: a refused key or line, or a line before it
     * that did not parse (inih keeps parsing after one). */
    if (r.failed && (rc <= 0 || r.failed_line <= rc)) {
        if (line)
            *line = r.failed_line;
        return r.failed;
    }
    if (rc != 0) {
        if (line)
            *line = rc;
        if (err && errlen)
            snprintf(err, errlen, "%s:%d: not valid INI; fix: write [section] "
                     "lines and key = value lines only", name, rc);
        return -EINVAL;
    }
    /* A read error ends inih's input like the end of the file would: what
     * was read parsed, the rest was never seen. */
    if (ferror(f)) {
        if (line)
            *line = r.line + 1;
        if (err && errlen)
            snprintf(err, errlen, "%s:%d: read error; fix: check the medium "
                     "(SD card) and copy the file again", name, r.line + 1);
        return -EIO;
    }
    return 0;
}

int fw_ini_parse(const char *path, ini_handler handler, void *user,
                 fw_ini_names *seen, int *line, char *err, size_t errlen)
{
    int rc;
    FILE *f;
    if (line)
        *line = 0;
    memset(seen, 0, sizeof *seen);
    if (!(f = fw_ini_open(path, &rc, err, errlen)))
        return rc;
    rc = fw_ini_parse_file(f, path, handler, user, seen, line, err, errlen);
    fclose(f);
    return rc;
}
