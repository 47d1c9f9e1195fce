/* The command line of edchute: the options (--help), their parsing into Params, their checks, and
 * the check of given options against a checkpoint being resumed. */
#ifndef OPTIONS_H
#define OPTIONS_H
#include "ed.h"

/* option ids; an Options' given[id] says whether the option was on the command line */
enum { O_OUT = 1, O_OVERWRITE, O_THETA, O_THETA_START, O_T_START, O_E, O_LAYERS, O_LX, O_LZ, O_SEED,
       O_T_AVG, O_T_END, O_DT_SERIES, O_DT_SAMPLE, O_NBLOCKS, O_YTOP, O_TC, O_TC_MODE, O_GEOM, O_N,
       O_NU, O_CKPT, O_COLLAPSE, O_MAXTC, O_RESUME, O_QUIET, O_HELP,
       O_SPINKE, O_INIT, O_UNTIL, O_TMAX, O_BLOCK, O_SWIN, O_STOL, O_SZ, O_BOXSTART, O_OVL,
       O_BUILD_INFO, O_PKERN, O_HOLD, O_PROGRESS, O_KILL_AT, O_COUNT };

/* what the command line asks for */
enum { OPTIONS_RUN = 0, OPTIONS_HELP, OPTIONS_BUILD_INFO };

typedef struct {
    Params P;
    int given[O_COUNT];
    int pair_kernel;           /* --pair-kernel (cells.h PK_*), 0: the build's; not in Params (nor the
                                  checkpoint): every kernel gives the same results */
    double progress_every;     /* --progress-every: wall seconds between progress lines; not in Params
                                  (nor the checkpoint): it changes no result */
    double kill_at;            /* --kill-at: SIGKILL itself at the first /timeseries row at or after
                                  this simulated time (INFINITY: never); not in Params (nor the
                                  checkpoint), so the resumed run goes on */
} Options;

/* parse argv into O (defaults first); bad or inconsistent options exit with EXIT_BADINPUT.
 * Returns OPTIONS_HELP or OPTIONS_BUILD_INFO as soon as --help or --build-info is met. */
int options_parse(int argc, char **argv, Options *O);
void options_help(void);                    /* the --help text on stdout */
/* the ranges and the order of times; exits with EXIT_BADINPUT */
void options_validate(const Params *P);
/* --resume: every option given on the command line must equal the checkpoint's (Pc) */
void options_check_resume(const Options *O, const Params *Pc);

#endif
