#define _POSIX_C_SOURCE 200809L
/* edchute: the program.  Its options (options.c), a fresh start or a resume from the checkpoint,
 * the signal handler, then the main loop (loop.c) and the finish of the run (protocol.c). */
#include "options.h"
#include "protocol.h"
#include "h5out.h"
#include "loop.h"
#include "buildinfo.h"
#include "fatal.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <signal.h>
#include <unistd.h>
#include <sys/stat.h>

/* the one global of the program: the signal that asked it to stop (0: none) */
static volatile sig_atomic_t g_signal = 0;
static void on_signal(int s) { g_signal = s; }

int main(int argc, char **argv)
{
    Options O;
    switch (options_parse(argc, argv, &O)) {
    case OPTIONS_HELP: options_help(); return 0;
    case OPTIONS_BUILD_INFO: build_info_print(); return 0;
    default: break;
    }
    Params P = O.P;

    static Run R;
    memset(&R, 0, sizeof R);
    snprintf(R.ckpt_path, sizeof R.ckpt_path, "%s.ckpt", P.out);
    char err[4400];

    if (P.resume) {
        Params Pc;
        if (access(R.ckpt_path, F_OK) != 0 && h5_is_complete(P.out)) {
            if (!P.quiet) fprintf(stderr, "edchute: %s is already complete; nothing to resume\n", P.out);
            return 0;
        }
        char why[600];
        if (access(R.ckpt_path, F_OK) != 0 && h5_stopped_early(P.out, why, sizeof why)) {
            if (!P.quiet) fprintf(stderr, "edchute: %s ended early (%s); nothing to resume\n", P.out, why);
            return 0;
        }
        if (ckpt_read(&R, &Pc, 0, err, sizeof err)) die(EXIT_BADINPUT, "%s", err);
        options_check_resume(&O, &Pc);
        memcpy(Pc.out, P.out, sizeof P.out);
        Pc.quiet = P.quiet; Pc.resume = 1; Pc.overwrite = 0;
        P = Pc;
        /* a SIGKILL during a flush can damage rows the checkpoint counts on (the cut write reused
         * a chunk's place); the run is deterministic, so it starts again from its beginning with
         * the checkpoint's options and ends with the file an uninterrupted run writes.  A file
         * that is not a run file at all (missing datasets, unreadable) is refused below, as before */
        if (access(P.out, F_OK) == 0 && h5_readable(P.out, err, sizeof err) == 0) {
            fprintf(stderr, "edchute: %s; the run starts again from its beginning with the checkpoint's "
                    "options (deterministic: the same file results)\n", err);
            P.resume = 0; P.overwrite = 1;
            if (P.until_steady) { P.t_avg_start = 0.0; P.t_end = P.n_blocks * P.block_length; }
        }
    }
    options_validate(&P);
    if (!P.resume) {
        struct stat st;
        if (stat(P.out, &st) == 0 && !P.overwrite) die(EXIT_BADINPUT, "--out %s exists (use --overwrite)", P.out);
        if (stat(P.out, &st) == 0 && S_ISDIR(st.st_mode)) die(EXIT_BADINPUT, "--out %s is a directory", P.out);
    }
    Sim *S = &R.S;
    if (sim_init(S, &P, err, sizeof err)) die(EXIT_BADINPUT, "%s", err);
    if (S->fail[0]) die(EXIT_BADINPUT, "%s", S->fail);
    if (O.pair_kernel) S->pkern = O.pair_kernel;
    R.progress_every = O.progress_every;
    R.kill_at = O.kill_at;
    git_commit(R.git, sizeof R.git);
    R.t_stop = P.until_steady ? P.t_max : P.t_end;
    R.n_series = (int64_t)floor(R.t_stop / P.dt_series + 1e-9) + 1;
    R.t_switch = R.ke_at_switch = R.init_t = NAN;
    R.init_max_shift = 0.0;
    R.t_discarded = NAN;
    R.final_verdict = -1;
    R.lifetime = NAN;
    steady_nan(&R.win_check, NAN);
    steady_track_init(&R.st, NAN, P.dt_series, P.steady_window, P.steady_tol, P.steady_z);
    R.ts_cap = 4096;
    R.df_cap = (int64_t)(4000000 / S->N) + 1;
    R.ts_d = malloc(4 * R.ts_cap * sizeof(double));
    R.ts_i = malloc(2 * R.ts_cap * sizeof(int64_t));
    R.df_t = malloc(R.df_cap * sizeof(double));
    R.df_y = malloc((size_t)R.df_cap * S->N * sizeof(double));
    if (!R.ts_d || !R.ts_i || !R.df_t || !R.df_y) die(EXIT_FAILURE_RUN, "out of memory");

    if (P.resume) {
        if (ckpt_read(&R, &P, 1, err, sizeof err)) die(EXIT_BADINPUT, "%s", err);
        sim_rebuild(S);
        if (S->fail[0]) die(EXIT_FAILURE_RUN, "%s", S->fail);
        if (h5_truncate(&R, err, sizeof err)) die(EXIT_BADINPUT, "%s", err);
        if (!P.quiet) fprintf(stderr, "edchute: resuming %s at t=%.6g\n", P.out, S->t);
    } else {
        protocol_start(&R);
        unlink(R.ckpt_path);
        R.k_ckpt = 1;
        R.k_ovl = 1;
        R.ke0 = kinetic_energy(S, S->t, NULL, NULL);
        if (h5_create(&R, err, sizeof err)) die(EXIT_BADINPUT, "%s", err);
    }

    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sa.sa_flags = SA_RESTART;      /* a signal during a flush must not fail its writes (EINTR) */
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);

    run_loop(&R, &g_signal);
    run_finish(&R);
    return 0;
}
