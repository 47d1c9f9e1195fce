/* The record of one edchute run (Run): its simulation, the protocol's state (docs/data-format.md
 * section 4), the rows buffered for the file, the checkpoint's bookkeeping. */
#ifndef RUN_H
#define RUN_H
#include "sim.h"
#include "steady.h"

typedef struct Run {
    Sim S;
    char ckpt_path[4200];
    char git[128];
    char stop_reason[512];
    int complete;
    int64_t k_series, k_sample, k_ckpt;   /* next global events */
    int64_t k_ovl, n_ovl;                 /* --check-overlaps-every: next sweep, sweeps done */
    double ovl_max;                       /* largest overlap any sweep found */
    double ke0;                           /* KE/N at t = 0 (the box's energy drift) */
    int64_t n_series;
    int64_t ts_rows, df_frames;           /* rows already in the file */
    int64_t ts_n, ts_cap, df_n, df_cap;   /* buffered rows */
    double *ts_d;                         /* t, ke, T */
    int64_t *ts_i;                        /* collisions, tc_elastic */
    double *df_t, *df_y;
    int nb_done;
    double wall_used;                     /* wall seconds of earlier segments + this one */
    double progress_every;                /* wall seconds between progress lines (the command line's) */
    double kill_at;                       /* --kill-at (INFINITY: never) */
    /* averaging-window speed figures */
    int64_t win_events, win_coll;
    double win_wall;
    uint64_t coll_proc0;                  /* collisions at the start of this process's run loop */
    /* protocol (docs/data-format.md section 4) */
    double t_stop;                        /* end of the run: t_end, or t_max until the window opens */
    double t_switch, ke_at_switch;        /* end of the spin-up (NaN before) */
    int window_open;                      /* until-steady: the averaging window has opened */
    int final_verdict;                    /* -1: the last check's; else set by a stop */
    SteadyTrack st;
    char init_model[32], protocol_src[2048];
    double init_t, init_max_shift;
    /* until-steady: averaging windows that failed their final check and were dropped */
    int n_discarded, df_reset;            /* df_reset: /diffusion and /profiles to be emptied */
    double t_discarded;                   /* start of the last dropped window (NaN if none) */
    /* the hold (docs section 4.4): once the averaging window has ended (win_done, its final check
     * win_check), a steady state is followed for P.hold more; a collapse, a frozen flow or a
     * runaway in that time ends the run as metastable */
    int win_done, holding;                /* holding: in the hold, no failure yet */
    int held;                             /* 1: the window was steady and the hold ended without failure */
    double lifetime;                      /* time of the failure - t_end (NaN unless it failed) */
    SteadyCheck win_check;
    char hold_reason[512];                /* why the hold failed ("" if it did not) */
} Run;

#endif
