#ifndef RUN_H
#define RUN_H
#include "sim.h"

typedef struct Run {
    Sim S;
    char ckpt_path[4200];
    char git[128];
    char stop_reason[512];
    int complete;
    int64_t k_series, k_sample, k_ckpt;   /* next global events */
    int64_t n_series;
    int64_t ts_rows, df_frames;           /* rows already in the file */
    int64_t ts_n, ts_cap, df_n, df_cap;   /* buffered rows */
    double *ts_d;                         /* t, ke, T */
    int64_t *ts_i;                        /* collisions, tc_elastic */
    double *df_t, *df_y;
    int nb_done;
    double wall_used;                     /* wall seconds of earlier segments + this one */
    /* averaging-window speed figures */
    int64_t win_events, win_coll;
    double win_wall;
} Run;

int h5_create(Run *R, char *err, size_t errlen);
int h5_flush(Run *R, char *err, size_t errlen);
int h5_truncate(Run *R, char *err, size_t errlen);
int h5_is_complete(const char *path);
int ckpt_write(Run *R, char *err, size_t errlen);
int ckpt_read(Run *R, Params *P, int full, char *err, size_t errlen);
#endif
