/*
 * fw_replay.c - observations from a CSV file instead of the IMU.
 */
#include "fw_replay.h"

#include <errno.h>

int fw_replay_open(fw_replay *r, const char *path)
{
    r->f = fopen(path, "r");
    return r->f ? 0 : -errno;
}

int fw_replay_next(fw_replay *r)
{
    char line[512];
    double *v = r->obs;
    int n;
    do {                             /* skip a header and comments */
        if (!fgets(line, sizeof line, r->f))
            return -1;
    } while (line[0] == '#' || (line[0] >= 'a' && line[0] <= 'z'));
    n = sscanf(line, "%lf,%lf,%lf,%lf,%lf,%lf,%lf", &v[0], &v[1], &v[2],
               &v[3], &v[4], &v[5], &v[6]);
    if (n == 6)
        v[6] = 0.0;                  /* a file from before the heading */
    else if (n != 7)
        return -1;
    return 0;
}

void fw_replay_close(fw_replay *r)
{
    if (r->f)
        fclose(r->f);
    r->f = NULL;
}
