/*
 * fw_replay.h - `needsbot --replay FILE`: the observations a trainer's run
 * saw, one line per decision, instead of the IMU (golden traces: the
 * firmware must make the trainer's decisions from the trainer's
 * observations).
 *
 * File: CSV lines "roll,pitch,rate_x,rate_y,rate_z,progress_m[,heading]"
 * (rad, rad/s, m, rad; a line without the heading error has 0); lines starting with '#' or a lower-case letter (a header) are
 * skipped.  The loop takes the next line when a primitive is due and holds
 * it while the primitive runs (the trainer's env step).
 */
#ifndef FW_REPLAY_H
#define FW_REPLAY_H

#include <stdio.h>

typedef struct fw_replay {
    FILE *f;                  /* NULL: no replay (the IMU is read) */
    double obs[7];            /* the line held: roll, pitch, rate_x,
                                 rate_y, rate_z, progress_m, heading */
} fw_replay;

/* Open path for reading.  0 or the negative errno of fopen. */
int fw_replay_open(fw_replay *r, const char *path);

/* The next observation line into r->obs.  0, or -1 at the end of the file
 * or at a line that is not six or seven numbers (the replay ends there). */
int fw_replay_next(fw_replay *r);

/* Close the file (safe on a zeroed or closed fw_replay). */
void fw_replay_close(fw_replay *r);

#endif /* FW_REPLAY_H */
