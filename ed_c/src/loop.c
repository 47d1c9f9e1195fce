/* The main loop of edchute (loop.h). */
#define _POSIX_C_SOURCE 200809L
#include "loop.h"
#include "protocol.h"
#include "h5out.h"
#include "meas.h"
#include "fatal.h"
#include "wallclock.h"
#include "overlap.h"
#include "progress.h"
#include <stdio.h>
#include <stdlib.h>

/* the global events: /timeseries rows, streaming samples, checkpoints */
static double series_time(const Run *R, int64_t k)
{
    double t = k * R->S.P.dt_series, te = R->t_stop;
    return fabs(t - te) <= 1e-9 * fmax(1.0, te) ? te : t;     /* the last row is at the end exactly */
}
static double sample_time(const Run *R, int64_t k) { return R->S.P.t_avg_start + k * R->S.P.dt_sample; }
static double ckpt_time(const Run *R, int64_t k) { return k * R->S.P.checkpoint_every; }

void run_loop(Run *R, volatile sig_atomic_t *signalled)
{
    Sim *S = &R->S;
    const Params *P = &S->P;
    char err[4400];
    double wall0 = wall_now(), last_print = wall0, print_t = S->t;
    uint64_t print_ev = S->n_events, win_ev0 = S->n_events, win_c0 = S->n_coll, win_tc0 = S->n_tc;
    double win_t0 = S->t;
    int64_t streak = 0;
    R->coll_proc0 = S->n_coll;
    const int64_t K = S->M->K;
    for (;;) {
        /* next global event */
        const int sampling = !P->until_steady || R->window_open;
        double tg = R->t_stop;
        if (S->geo == GEO_CHUTE && !S->switched && P->t_start < tg) tg = P->t_start;
        if (sampling && R->k_sample < K && sample_time(R, R->k_sample) < tg) tg = sample_time(R, R->k_sample);
        if (R->k_series < R->n_series && series_time(R, R->k_series) < tg) tg = series_time(R, R->k_series);
        if (ckpt_time(R, R->k_ckpt) < tg) tg = ckpt_time(R, R->k_ckpt);
        const double ovl_t = R->k_ovl * P->check_overlaps_every;
        if (P->check_overlaps_every > 0.0 && ovl_t < tg) tg = ovl_t;
        for (;;) {
            double tprev = S->t;
            if (!sim_step(S, tg)) break;
            if (S->fail[0]) check_health(R, wall0);
            if (S->t - tprev < 1e-14) {
                if (++streak > 100000 && (R->final_verdict = V_COLLAPSED))
                    stop_run(R, EXIT_COLLAPSE, wall0, "inelastic collapse at t=%.12g: %lld consecutive events less than 1e-14 apart", S->t, (long long)streak);
            } else streak = 0;
            if (((S->n_events - win_ev0) & ((1u << 20) - 1)) == 0) {
                double dt = S->t - win_t0;
                double rate = dt > 0 ? (double)(S->n_events - win_ev0) / (dt * S->N) : ED_INF;
                if (rate > P->collapse_rate && (R->final_verdict = V_COLLAPSED))
                    stop_run(R, EXIT_COLLAPSE, wall0, "inelastic collapse at t=%.12g: %.3g events per particle per unit time (limit %.3g)", S->t, rate, P->collapse_rate);
                uint64_t dc = S->n_coll - win_c0, dtc = S->n_tc - win_tc0;
                if (dc > 0 && (double)dtc > P->max_tc_fraction * dc && P->e < 1.0 && (R->final_verdict = V_COLLAPSED))
                    stop_run(R, EXIT_COLLAPSE, wall0, "inelastic collapse at t=%.12g: %.1f%% of the last %llu collisions forced elastic by the TC model (limit %.3g%%)", S->t, 100.0 * dtc / dc, (unsigned long long)dc, 100.0 * P->max_tc_fraction);
                win_ev0 = S->n_events; win_t0 = S->t; win_c0 = S->n_coll; win_tc0 = S->n_tc;
            }
            if ((S->n_events & 0xFFFF) == 0) {
                if (*signalled) {
                    fprintf(stderr, "edchute: stopped by signal %d at t=%.6g; resume with --resume (file valid up to the last checkpoint)\n", (int)*signalled, S->t);
                    exit(EXIT_SIGNAL);
                }
                double now = wall_now();
                if (!P->quiet && now - last_print >= R->progress_every) {
                    char line[2048];
                    progress_text(R, (S->t - print_t) / (now - last_print), (S->n_events - print_ev) / (now - last_print), line, sizeof line);
                    fprintf(stderr, "edchute: %s\n", line);
                    last_print = now; print_ev = S->n_events; print_t = S->t;
                }
            }
        }
        if (*signalled) {
            fprintf(stderr, "edchute: stopped by signal %d at t=%.6g; resume with --resume\n", (int)*signalled, S->t);
            exit(EXIT_SIGNAL);
        }
        /* S->t == tg: global events in a fixed order */
        if (S->geo == GEO_CHUTE && !S->switched && P->t_start == tg) end_spin_up(R, tg, kinetic_energy(S, tg, NULL, NULL));
        check_health(R, wall0);
        if (sampling && R->k_sample < K && sample_time(R, R->k_sample) == tg) {
            if (R->k_sample == 0) { R->win_wall = R->wall_used + (wall_now() - wall0); R->win_events = (int64_t)S->n_events; R->win_coll = (int64_t)S->n_coll; }
            S->measure = 1;
            meas_sample(S, R->k_sample);
            double p[3];
            R->df_t[R->df_n] = tg;
            for (int i = 0; i < S->N; i++) {
                sim_pos(S, i, tg, p);
                R->df_y[(size_t)R->df_n * S->N + i] = p[1] + (S->geo == GEO_BOX ? S->yoff[i] : 0.0);
            }
            R->df_n++;
            R->k_sample++;
        }
        if (R->k_series < R->n_series && series_time(R, R->k_series) == tg) {
            double Tg, mom[3], ke = kinetic_energy(S, tg, &Tg, mom), vx = mom[0] / S->N;
            R->ts_d[4 * R->ts_n] = tg; R->ts_d[4 * R->ts_n + 1] = ke; R->ts_d[4 * R->ts_n + 2] = Tg; R->ts_d[4 * R->ts_n + 3] = vx;
            R->ts_i[2 * R->ts_n] = (int64_t)S->n_coll_interval; R->ts_i[2 * R->ts_n + 1] = (int64_t)S->n_tc_interval;
            S->n_coll_interval = S->n_tc_interval = 0;
            R->ts_n++;
            R->k_series++;
            if (S->geo == GEO_CHUTE) {
                if (!S->switched && P->spin_up_ke > 0.0 && ke >= P->spin_up_ke) end_spin_up(R, tg, ke);
                if (S->switched) steady_step(R, wall0, tg, ke, vx);
            }
            /* --kill-at: a crash at a reproducible instant, rows since the last flush unwritten */
            if (tg >= R->kill_at) raise(SIGKILL);
        }
        if (P->check_overlaps_every > 0.0 && ovl_t == tg) {
            double o = overlap_sweep(S);
            if (o < 0.0) die(EXIT_FAILURE_RUN, "out of memory (overlap sweep)");
            if (o > R->ovl_max) R->ovl_max = o;
            R->n_ovl++;
            R->k_ovl++;
        }
        update_blocks_done(R);
        /* the averaging window's end (until the hold, t_stop is t_end): its own check decides
         * whether an until-steady window is dropped, and whether there is a hold */
        if (S->geo == GEO_CHUTE && !R->win_done && (!P->until_steady || R->window_open) && tg == R->t_stop) {
            SteadyCheck wc = steady_window_check(&R->st.s, S->P.t_avg_start, S->P.t_end, P->dt_series, P->steady_tol, P->steady_z);
            if (P->until_steady && wc.verdict != V_STEADY && tg < P->t_max) { drop_window(R, &wc); continue; }
            window_end(R, &wc);
        }
        if (tg == R->t_stop) break;
        if (ckpt_time(R, R->k_ckpt) == tg) {
            R->k_ckpt++;
            sim_rebuild(S);
            check_health(R, wall0);
            double now = wall_now();
            R->wall_used += now - wall0; wall0 = now;
            flush_or_die(R);
            if (ckpt_write(R, err, sizeof err)) die(EXIT_FAILURE_RUN, "%s", err);
        } else if (R->df_n == R->df_cap || R->ts_n == R->ts_cap) {
            flush_or_die(R);
        }
    }
    R->wall_used += wall_now() - wall0;
}
