#define _POSIX_C_SOURCE 200809L
/* C unit tests of edchute's core (run by `make test`; `--quick` for the sanitizer build; `--long`, run by
   `make test-long`, gives the chute overlap check its full length). */
#include "sim.h"
#include "geom.h"
#include "roots.h"
#include "meas.h"
#include "cells.h"
#include "collide.h"
#include "calendar.h"
#include "overlap.h"
#include "box_start.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <float.h>
#include <time.h>
#ifndef IMG
#define IMG 1
#endif

static int quick = 0, long_run = 0, failures = 0;
#define CHECK(cond, ...) do { if (!(cond)) { failures++; printf("  FAIL %s:%d: ", __FILE__, __LINE__); printf(__VA_ARGS__); printf("\n"); } } while (0)

static double now_s(void) { struct timespec ts; clock_gettime(CLOCK_MONOTONIC, &ts); return ts.tv_sec + 1e-9 * ts.tv_nsec; }

/* ======================= 1. quartic root finder vs long-double reference ======================= */
typedef long double LD;
typedef struct { LD r[3], v[3], g[3]; } LTraj;
static LD lf(const LTraj *q, LD t)
{
    LD s = 0;
    for (int a = 0; a < 3; a++) { LD p = q->r[a] + (q->v[a] + 0.5L * q->g[a] * t) * t; s += p * p; }
    return s - 1.0L;
}
static LD lh(const LTraj *q, LD t)     /* f'/2 */
{
    LD s = 0;
    for (int a = 0; a < 3; a++) { LD p = q->r[a] + (q->v[a] + 0.5L * q->g[a] * t) * t, c = q->v[a] + q->g[a] * t; s += p * c; }
    return s;
}
static LD lhp(const LTraj *q, LD t)
{
    LD s = 0;
    for (int a = 0; a < 3; a++) { LD p = q->r[a] + (q->v[a] + 0.5L * q->g[a] * t) * t, c = q->v[a] + q->g[a] * t; s += c * c + p * q->g[a]; }
    return s;
}
/* real roots of the cubic h by the closed form (trigonometric / Cardano), Newton-polished */
static int lcubic(const LTraj *q, LD out[3])
{
    LD gg = 0, vg = 0, vv = 0, rg = 0, rv = 0;
    for (int a = 0; a < 3; a++) { gg += q->g[a]*q->g[a]; vg += q->v[a]*q->g[a]; vv += q->v[a]*q->v[a]; rg += q->r[a]*q->g[a]; rv += q->r[a]*q->v[a]; }
    LD A = 0.5L * gg, B = 1.5L * vg, C = vv + rg, D = rv;
    LD b = B / A, c = C / A, d = D / A;
    LD p = c - b * b / 3.0L, qq = 2.0L * b * b * b / 27.0L - b * c / 3.0L + d;
    LD disc = qq * qq / 4.0L + p * p * p / 27.0L;
    int n = 0;
    if (disc > 0) {
        LD s = sqrtl(disc);
        LD u = cbrtl(-qq / 2.0L + s), w = cbrtl(-qq / 2.0L - s);
        out[n++] = u + w - b / 3.0L;
    } else {
        LD m = 2.0L * sqrtl(-p / 3.0L);
        LD arg = (p == 0) ? 0 : 3.0L * qq / (p * m);
        if (arg > 1) arg = 1;
        if (arg < -1) arg = -1;
        LD th = acosl(arg) / 3.0L;
        for (int k = 0; k < 3; k++) out[n++] = m * cosl(th - 2.0L * 3.14159265358979323846264338327950288L * k / 3.0L) - b / 3.0L;
    }
    for (int k = 0; k < n; k++)
        for (int it = 0; it < 6; it++) { LD d1 = lhp(q, out[k]); if (d1 != 0) out[k] -= lh(q, out[k]) / d1; }
    for (int i = 0; i < n; i++) for (int j = i + 1; j < n; j++) if (out[j] < out[i]) { LD t = out[i]; out[i] = out[j]; out[j] = t; }
    return n;
}
/* reference: first t in [0,T] entering contact; and minimum of f over [0, X] */
static LD lref_first(const LTraj *q, LD T)
{
    LD f0 = lf(q, 0), h0 = lh(q, 0);
    if (f0 <= 0 && h0 < 0) return 0;
    LD st[3];
    int ns = lcubic(q, st);
    LD pts[5];
    int np = 0;
    pts[np++] = 0;
    for (int k = 0; k < ns; k++) if (st[k] > 0 && st[k] < T) pts[np++] = st[k];
    pts[np++] = T;
    for (int k = 0; k + 1 < np; k++) {
        LD a = pts[k], b = pts[k + 1], fa = lf(q, a), fb = lf(q, b);
        if (fa > 0 && fb <= 0) {
            for (int it = 0; it < 200; it++) {
                LD m = 0.5L * (a + b);
                if (m == a || m == b) break;
                if (lf(q, m) > 0) a = m; else b = m;
            }
            return b;
        }
    }
    return -1;   /* none */
}
static LD lmin_f(const LTraj *q, LD X)
{
    LD st[3], m = lf(q, 0);
    int ns = lcubic(q, st);
    for (int k = 0; k < ns; k++) if (st[k] > 0 && st[k] < X) { LD v = lf(q, st[k]); if (v < m) m = v; }
    LD v = lf(q, X);
    return v < m ? v : m;
}
static LD gap_of(LD f) { return sqrtl(f + 1.0L) - 1.0L; }

static double urand(void) { return rand() / (RAND_MAX + 1.0); }
static void unitv(double u[3]) { double s; do { s = 0; for (int a = 0; a < 3; a++) { u[a] = 2 * urand() - 1; s += u[a]*u[a]; } } while (s > 1 || s < 1e-4); s = sqrt(s); for (int a = 0; a < 3; a++) u[a] /= s; }

static void test_quartic(void)
{
    int ncase = quick ? 20000 : 100000;
    printf("quartic: %d random and adversarial cases against a long-double reference\n", ncase);
    srand(12345);
    int nfound = 0, nexact = 0, nbad = 0, nill = 0;
    double worst_gap = 0, worst_pen = 0;
    for (int k = 0; k < ncase; k++) {
        double r[3], v[3], g[3], th = urand() * 40.0 * M_PI / 180.0, T = 4.0;
        g[0] = sin(th); g[1] = -cos(th); g[2] = 0;
        int kind = k % 8;
        double u[3];
        unitv(u);
        if (u[1] < 0 && kind != 0) u[1] = -u[1];           /* contacts on the upper half mostly */
        if (kind == 0 || kind == 1) {                       /* random */
            double d = 1.0 + 2.0 * urand(), s = pow(10.0, -2.0 + 2.7 * urand());
            for (int a = 0; a < 3; a++) { r[a] = d * u[a]; v[a] = s * (2 * urand() - 1); }
        } else if (kind == 2 || kind == 3) {                /* grazing: tangent at t*, gap delta */
            static const double dl[] = {0, 1e-15, -1e-15, 1e-12, -1e-12, 1e-9, -1e-9, 1e-6, -1e-6, 1e-3};
            double delta = dl[(k / 8) % 10], ts = 2.0 * urand(), c[3], w[3];
            unitv(w);
            double wu = w[0]*u[0] + w[1]*u[1] + w[2]*u[2];
            double s = pow(10.0, -1.0 + 1.5 * urand());
            for (int a = 0; a < 3; a++) c[a] = s * (w[a] - wu * u[a]);
            for (int a = 0; a < 3; a++) {
                v[a] = c[a] - g[a] * ts;
                r[a] = u[a] * (1.0 + delta) - v[a] * ts - 0.5 * g[a] * ts * ts;
            }
        } else if (kind == 4) {                             /* starting in contact, approaching or not */
            double s = pow(10.0, -3.0 + 3.0 * urand());
            for (int a = 0; a < 3; a++) { r[a] = u[a]; v[a] = s * (2 * urand() - 1); }
        } else if (kind == 5) {                             /* just bounced: separating, gravity brings it back */
            double s = pow(10.0, -3.0 + 2.5 * urand()), w[3];
            unitv(w);
            double wu = w[0]*u[0] + w[1]*u[1] + w[2]*u[2];
            if (wu < 0) { for (int a = 0; a < 3; a++) w[a] = -w[a]; }
            for (int a = 0; a < 3; a++) { r[a] = u[a] * (1.0 - 1e-13 * urand()); v[a] = s * w[a]; }
        } else if (kind == 6) {                             /* near-double roots: two close contacts */
            double ts = 0.5 + urand(), d = pow(10.0, -14.0 + 12.0 * urand()), c[3], w[3];
            unitv(w);
            double wu = w[0]*u[0] + w[1]*u[1] + w[2]*u[2];
            for (int a = 0; a < 3; a++) c[a] = 0.3 * (w[a] - wu * u[a]) + 1e-7 * urand() * u[a];
            for (int a = 0; a < 3; a++) {
                v[a] = c[a] - g[a] * ts;
                r[a] = u[a] * (1.0 - d) - v[a] * ts - 0.5 * g[a] * ts * ts;
            }
        } else {                                            /* slow, close, apex touching */
            double h = 1e-10 * pow(10.0, 9.0 * urand());
            for (int a = 0; a < 3; a++) { r[a] = u[a] * (1.0 + h); v[a] = 1e-4 * (2 * urand() - 1); }
            v[1] += sqrt(2.0 * h) * 0.5;
        }
        LTraj q;
        for (int a = 0; a < 3; a++) { q.r[a] = r[a]; q.v[a] = v[a]; q.g[a] = g[a]; }
        if (gap_of(lf(&q, 0)) < -1e-9L) { k--; continue; }   /* a sphere never starts inside the base */
        double t = base_tau(r, v, g, T);
        LD tr = lref_first(&q, T);
        int ok = 1;
        LD X = (t == ED_INF) ? (LD)T : (LD)t;
        LD f0 = lf(&q, 0);
        LD pen = gap_of(lmin_f(&q, X));                    /* deepest gap before our answer */
        LD allow = (f0 < 0 ? gap_of(f0) : 0) - 1e-9L;
        if (pen < allow) { ok = 0; if (-(double)pen > worst_pen) worst_pen = -(double)pen; }
        if (t != ED_INF) {
            nfound++;
            LD gt = gap_of(lf(&q, t));
            if (fabsl(gt) > 1e-9L && t > 0) ok = 0;
            if (fabs((double)gt) > worst_gap) worst_gap = fabs((double)gt);
            if (t > 0 && lh(&q, t) > 1e-9L) ok = 0;         /* must be approaching */
            if (tr >= 0 && fabsl((LD)t - tr) <= 1e-9L * (1 + tr)) nexact++;
            else nill++;
        } else if (tr >= 0) nill++;
        if (!ok) {
            nbad++;
            if (nbad <= 5) printf("  case %d kind %d: ours %.17g ref %.17Lg pen %.3Lg\n", k, kind, t, tr, pen);
        }
    }
    printf("  found %d roots, %d agree with the reference to 1e-9; %d differ only in ill-conditioned grazing\n"
           "  (both answers leave less than 1e-9 overlap); worst |gap| at our root %.2g, failures %d\n",
           nfound, nexact, nill, worst_gap, nbad);
    CHECK(nbad == 0, "%d quartic cases miss a contact or report a false one (worst penetration %.3g)", nbad, worst_pen);
}

/* ======================= helpers ======================= */
static void chute_params(Params *P, int layers, int lx, double theta)
{
    params_default(P);
    P->layers = layers; P->lx = lx; P->lz = lx; P->theta_start = theta; P->theta = theta;
    P->t_start = 0; P->t_avg_start = 0; P->t_end = 1e9; P->dt_sample = 1e6; P->n_blocks = 2;
    snprintf(P->out, sizeof P->out, "unused");
}
static int min_pair_check(Sim *S, int i, double *worst)
{
    double pi[3], pk[3];
    sim_pos(S, i, S->t, pi);
    int bad = 0;
    for (int k = 0; k < S->N; k++) {
        if (k == i) continue;
        sim_pos(S, k, S->t, pk);
        double d2 = 0;
        for (int a = 0; a < 3; a++) {
            double d = pi[a] - pk[a];
            if (S->per[a]) d -= shift_of(d, S->L[a]);
            d2 += d * d;
        }
        if (d2 < 1.0) { double ov = 1.0 - sqrt(d2); if (ov > *worst) *worst = ov; if (ov > 1e-9) bad = 1; }
    }
    if (S->geo == GEO_CHUTE && pi[1] < 2.0) {
        for (int b = 0; b < S->nbase; b++) {
            double c[3];
            base_centre(b / S->P.lz, b % S->P.lz, c);
            double d2 = 0;
            for (int a = 0; a < 3; a++) { double d = pi[a] - c[a]; if (S->per[a]) d -= shift_of(d, S->L[a]); d2 += d * d; }
            if (d2 < 1.0) { double ov = 1.0 - sqrt(d2); if (ov > *worst) *worst = ov; if (ov > 1e-9) bad = 1; }
        }
        if (pi[1] < 1.0) bad = 1;
    }
    return bad;
}

/* ======================= 2. elastic box conservation ======================= */
static void test_box_conservation(void)
{
    Params P;
    params_default(&P);
    P.geometry = GEO_BOX; P.n = 1372; P.nu = 0.5; P.e = 1.0; P.t_avg_start = 0; P.t_end = 1e9;
    P.dt_sample = 1e6; P.n_blocks = 2;
    Sim S;
    char err[256];
    if (sim_init(&S, &P, err, sizeof err)) { CHECK(0, "sim_init: %s", err); return; }
    double mom0[3], T0, e0 = kinetic_energy(&S, 0, &T0, mom0);
    double pscale = 0;
    for (int i = 0; i < S.N; i++) pscale += sqrt(S.v[3*i]*S.v[3*i] + S.v[3*i+1]*S.v[3*i+1] + S.v[3*i+2]*S.v[3*i+2]);
    uint64_t target = quick ? 100000 : 1000000;
    double w0 = now_s();
    while (S.n_coll < target) sim_step(&S, ED_INF);
    double w1 = now_s();
    double mom1[3], T1, e1 = kinetic_energy(&S, S.t, &T1, mom1);
    double dp = sqrt((mom1[0]-mom0[0])*(mom1[0]-mom0[0]) + (mom1[1]-mom0[1])*(mom1[1]-mom0[1]) + (mom1[2]-mom0[2])*(mom1[2]-mom0[2]));
    printf("elastic box N=1372 nu=0.5: %llu collisions in %.2f s (%.3g /s), t=%.3g; |dE|/E = %.2g, |dP|/sum|p| = %.2g, max overlap %.2g\n",
           (unsigned long long)S.n_coll, w1 - w0, S.n_coll / (w1 - w0), S.t, fabs(e1 - e0) / e0, dp / pscale, S.max_overlap);
    CHECK(fabs(e1 - e0) / e0 < 1e-10, "energy drift %.3g", fabs(e1 - e0) / e0);
    CHECK(dp / pscale < 1e-10, "momentum drift %.3g", dp / pscale);
    CHECK(S.max_overlap < 1e-9, "overlap %.3g at a collision", S.max_overlap);
    double worst = 0;
    int bad = 0;
    for (int i = 0; i < S.N; i++) bad |= min_pair_check(&S, i, &worst);
    CHECK(!bad, "overlap %.3g in the final box", worst);
    sim_free(&S);
}

/* elastic box equation of state vs Carnahan-Starling (verification against known results) */
static void test_box_eos(void)
{
    if (quick) return;
    Params P;
    params_default(&P);
    P.geometry = GEO_BOX; P.n = 500; P.nu = 0.3; P.e = 1.0; P.t_avg_start = 5; P.t_end = 80;
    P.dt_sample = 0.05; P.n_blocks = 5;
    Sim S;
    char err[256];
    if (sim_init(&S, &P, err, sizeof err)) { CHECK(0, "sim_init: %s", err); return; }
    int64_t k = 0;
    double t_next = P.t_avg_start;
    while (S.t < P.t_end) {
        double lim = t_next < P.t_end ? t_next : P.t_end;
        while (sim_step(&S, lim)) {}
        if (S.t == t_next) { S.measure = 1; meas_sample(&S, k); k++; t_next = P.t_avg_start + k * P.dt_sample; }
    }
    double V = S.L[0] * S.L[1] * S.L[2], win = P.t_end - P.t_avg_start;
    double Pk = S.M->box_kin / S.M->box_ns / (3 * V), Pc = S.M->box_vir / (3 * V * win), T = S.M->box_T / S.M->box_ns;
    double n = S.N / V, Z = (Pk + Pc) / (n * T), nu = P.nu;
    double Zcs = (1 + nu + nu*nu - nu*nu*nu) / pow(1 - nu, 3);
    double Zk = (1 + nu + nu*nu - 2.0 / 3.0 * (nu*nu*nu + nu*nu*nu*nu)) / pow(1 - nu, 3);   /* Kolafa */
    printf("elastic box N=500 nu=0.3: Z = P/(nT) = %.4f; Kolafa %.4f (%+.2f%%), Carnahan-Starling %.4f (%+.2f%%)\n",
           Z, Zk, 100 * (Z / Zk - 1), Zcs, 100 * (Z / Zcs - 1));
    CHECK(fabs(Z / Zk - 1) < 0.015, "compressibility %.4f vs %.4f", Z, Zk);
    sim_free(&S);
}

/* ======================= 3. against a brute-force O(N^2) event search ======================= */
typedef struct { int type, i, j; double t; } Rec;
typedef struct { Rec *r; int n, cap; } RecLog;
static void rec_hook(Sim *S, int type, int i, int j, void *ctx)
{
    RecLog *L = ctx;
    if (type == 0 || L->n >= L->cap) return;
    L->r[L->n].type = type; L->r[L->n].i = i; L->r[L->n].j = j; L->r[L->n].t = S->t; L->n++;
}
static void test_bruteforce(void)
{
    int ncoll = quick ? 2000 : 10000;
    Params P;
    chute_params(&P, 4, 5, 14.5);
    Sim A, B;
    char err[256];
    if (sim_init(&A, &P, err, sizeof err) || sim_init(&B, &P, err, sizeof err)) { CHECK(0, "%s", err); return; }
    A.N = 50; B.N = 50;           /* 64 lattice sites, keep the first 50 */
    sim_rebuild(&A);
    RecLog LA = { calloc(ncoll, sizeof(Rec)), 0, ncoll };
    Rec *RB = calloc(ncoll, sizeof(Rec));
    if (!LA.r || !RB) { CHECK(0, "out of memory"); free(LA.r); free(RB); sim_free(&A); sim_free(&B); return; }
    A.after_event = rec_hook; A.after_event_ctx = &LA;
    while (LA.n < ncoll) sim_step(&A, ED_INF);
    /* brute force: every pair and every (particle, base sphere) from the current states */
    for (int n = 0; n < ncoll; n++) {
        double best = ED_INF, pi[3], pk[3];
        int bi = -1, bj = -1, btype = 0;
        for (int i = 0; i < B.N; i++) {
            sim_pos(&B, i, B.t, pi);
            for (int k = i + 1; k < B.N; k++) {
                sim_pos(&B, k, B.t, pk);
                double sx = round((pi[0] - pk[0]) / B.L[0]), sz = round((pi[2] - pk[2]) / B.L[2]);
                for (int ix = -IMG; ix <= IMG; ix++)          /* every nearby image, not just the nearest */
                    for (int iz = -IMG; iz <= IMG; iz++) {
                        double sh[3] = { (sx + ix) * B.L[0], 0.0, (sz + iz) * B.L[2] };
                        double t = pair_event_time(&B, i, k, sh);
                        if (t < best) { best = t; bi = i; bj = k; btype = 1; }
                    }
            }
        }
        for (int i = 0; i < B.N; i++) {
            sim_pos(&B, i, B.t, pi);
            for (int b = 0; b < B.nbase; b++) {
                double c[3];
                base_centre(b / B.P.lz, b % B.P.lz, c);
                double sx = round((pi[0] - c[0]) / B.L[0]), sz = round((pi[2] - c[2]) / B.L[2]);
                for (int ix = -1; ix <= 1; ix++)
                    for (int iz = -1; iz <= 1; iz++) {
                        double bx = c[0] + (sx + ix) * B.L[0], bz = c[2] + (sz + iz) * B.L[2];
                        double t = base_event_time(&B, i, bx, bz, best);
                        if (t < best) { best = t; bi = i; bj = b; btype = 2; }
                    }
            }
        }
        if (bi < 0) { CHECK(0, "brute force found no event"); break; }
        double t = best > B.t ? best : B.t;
        B.t = t;
        if (btype == 1) collide_pair(&B, bi, bj, t); else collide_base(&B, bi, bj, t);
        RB[n].type = btype; RB[n].i = bi; RB[n].j = bj; RB[n].t = t;
    }
    int first_bad = -1;
    double maxdt = 0;
    for (int n = 0; n < ncoll; n++) {
        double dt = fabs(LA.r[n].t - RB[n].t);
        if (dt > maxdt) maxdt = dt;
        if (LA.r[n].type != RB[n].type || LA.r[n].i != RB[n].i || LA.r[n].j != RB[n].j || dt > 1e-9) { first_bad = n; break; }
    }
    int nbase = 0;
    for (int n = 0; n < ncoll; n++) nbase += RB[n].type == 2;
    printf("brute force N=50 with gravity and base: first %d collisions (%d with the base, t up to %.3g) %s; max |dt| %.2g\n",
           ncoll, nbase, RB[ncoll - 1].t, first_bad < 0 ? "identical" : "DIFFER", maxdt);
    if (first_bad >= 0)
        printf("  collision %d: cells/heap (%d,%d,%d,%.17g) vs brute (%d,%d,%d,%.17g)\n", first_bad,
               LA.r[first_bad].type, LA.r[first_bad].i, LA.r[first_bad].j, LA.r[first_bad].t,
               RB[first_bad].type, RB[first_bad].i, RB[first_bad].j, RB[first_bad].t);
    CHECK(first_bad < 0, "event sequences differ at collision %d", first_bad);
    free(LA.r); free(RB);
    sim_free(&A); sim_free(&B);
}

/* ======================= 4. no overlap in a chute run ======================= */
typedef struct { double worst; int64_t bad, checked; } OvCtx;
static void ov_hook(Sim *S, int type, int i, int j, void *ctx)
{
    OvCtx *o = ctx;
    if (type == 0) return;           /* a crossing moves nothing */
    o->checked++;
    if (min_pair_check(S, i, &o->worst)) o->bad++;
    if (type == 1 && min_pair_check(S, j, &o->worst)) o->bad++;
}
static void test_chute_overlap(void)
{
    /* the gravity switch at 30 % of the run, full sweeps every 10 % */
    uint64_t nev = quick ? 30000 : long_run ? 1000000 : 300000, every = nev / 10;
    Params P;
    chute_params(&P, 12, 10, 30.0);
    Sim S;
    char err[256];
    if (sim_init(&S, &P, err, sizeof err)) { CHECK(0, "%s", err); return; }
    OvCtx o = {0, 0, 0};
    S.after_event = ov_hook; S.after_event_ctx = &o;
    double w0 = now_s();
    int64_t full = 0;
    double worst_full = 0;
    while (S.n_events < nev) {
        sim_step(&S, ED_INF);
        if (S.n_events % every == 0) {
            for (int i = 0; i < S.N; i++) if (min_pair_check(&S, i, &worst_full)) full++;
            if (S.n_events == 3 * every) sim_switch_gravity(&S, 14.5);
        }
    }
    double w1 = now_s();
    printf("chute 972 spheres, %llu events (%llu collisions, %llu base, %llu tc-elastic, t=%.3g, %.1f s with checks):\n"
           "  worst overlap after an event %.2g, in full sweeps %.2g\n",
           (unsigned long long)S.n_events, (unsigned long long)S.n_coll, (unsigned long long)S.n_base,
           (unsigned long long)S.n_tc, S.t, w1 - w0, o.worst, worst_full);
    CHECK(o.bad == 0 && full == 0, "%lld events left an overlap above 1e-9 (worst %.3g)", (long long)(o.bad + full), fmax(o.worst, worst_full));
    sim_free(&S);
}

/* ======================= 5. accumulators: hand-computed two-particle and base cases ======================= */
static void test_accumulators(void)
{
    Params P;
    chute_params(&P, 1, 4, 14.5);
    P.t_avg_start = 0; P.t_end = 10; P.n_blocks = 2; P.y_top = 5; P.dt_sample = 0.5;
    Sim S;
    char err[256];
    if (sim_init(&S, &P, err, sizeof err)) { CHECK(0, "%s", err); return; }
    /* park everyone far up, then two particles in contact: x_i - x_j = (0.6, 0.8, 0) */
    for (int i = 0; i < S.N; i++) { S.x[3*i+1] = 50.0 + 2 * i; S.t0[i] = 0; }
    double xj[3] = {2.0, 2.25, 2.0}, xi[3] = {2.6, 3.05, 2.0}, vi[3] = {-1, -1, 0};
    for (int a = 0; a < 3; a++) { S.x[a] = xi[a]; S.v[a] = vi[a]; S.x[3+a] = xj[a]; S.v[3+a] = 0; }
    S.t = 1.0; S.t0[0] = S.t0[1] = 1.0;
    S.measure = 1;
    double K0 = 0.5 * 2.0;
    collide_pair(&S, 0, 1, 1.0);
    double dpm = 0.5 * 1.9 * 1.4, dp[3] = {0.6 * dpm, 0.8 * dpm, 0};
    double K1 = 0.5 * ((S.v[0]*S.v[0] + S.v[1]*S.v[1] + S.v[2]*S.v[2]) + (S.v[3]*S.v[3] + S.v[4]*S.v[4] + S.v[5]*S.v[5]));
    double loss = 0.25 * (1 - 0.81) * 1.96;
    CHECK(fabs((K0 - K1) - loss) < 1e-14, "pair energy loss %.17g vs %.17g", K0 - K1, loss);
    double *acc = S.M->acc;
    int nf = S.M->nf;
    double sxx = 0, syy = 0, sxy = 0, qy = 0, gam = 0;
    for (int j = 0; j < nf; j++) {
        double *s = acc + (size_t)j * A_K;
        sxx += s[A_SIG]; syy += s[A_SIG + 1]; sxy += s[A_SIG + 3]; qy += s[A_Q + 1]; gam += s[A_GAM];
    }
    double dKi = (vi[0]*dp[0] + vi[1]*dp[1]) + 0.5 * dpm * dpm, dKj = 0.5 * dpm * dpm;
    CHECK(fabs(sxx - dp[0] * 0.6) < 1e-13 && fabs(syy - dp[1] * 0.8) < 1e-13 && fabs(sxy - dp[0] * 0.8) < 1e-13,
          "pair sigma sums %.15g %.15g %.15g", sxx, syy, sxy);
    CHECK(fabs(qy - 0.5 * (dKi - dKj) * 0.8) < 1e-13, "pair Q_y %.15g vs %.15g", qy, 0.5 * (dKi - dKj) * 0.8);
    CHECK(fabs(gam - loss) < 1e-14 && fabs(acc[(size_t)26 * A_K + A_GAM] - loss) < 1e-14, "Gamma not at the contact point strip 26");
    /* branch y from 2.25 to 3.05: strips 22 and 30 get 1/16, strips 23..29 get 1/8 */
    double f22 = acc[(size_t)22 * A_K + A_SIG + 1] / syy, f25 = acc[(size_t)25 * A_K + A_SIG + 1] / syy, f30 = acc[(size_t)30 * A_K + A_SIG + 1] / syy;
    CHECK(fabs(f22 - 0.0625) < 1e-9 && fabs(f25 - 0.125) < 1e-9 && fabs(f30 - 0.0625) < 1e-9, "pair split %.12g %.12g %.12g", f22, f25, f30);
    /* base contact: base sphere 0 at (0.5, 0.5, 0.5), particle 2 at +(0.6, 0.8, 0), v = (0,-1,0) */
    memset(S.M->acc, 0, (size_t)S.M->nb * nf * A_K * sizeof(double));
    double xb[3] = {1.1, 1.3, 0.5};
    for (int a = 0; a < 3; a++) { S.x[6+a] = xb[a]; S.v[6+a] = a == 1 ? -1.0 : 0.0; }
    S.t0[2] = 1.0;
    collide_base(&S, 2, 0, 1.0);
    double bdp = 1.9 * 0.8, bd[3] = {0.6 * bdp, 0.8 * bdp, 0};
    double bsyy = 0, bqy = 0, bg = 0;
    for (int j = 0; j < nf; j++) { double *s = acc + (size_t)j * A_K; bsyy += s[A_SIG + 1]; bqy += s[A_Q + 1]; bg += s[A_GAM]; }
    double bloss = 0.5 * 0.19 * 0.64;
    CHECK(fabs(S.v[7] - (-1.0 + bd[1])) < 1e-14 && fabs(S.v[6] - bd[0]) < 1e-14, "base rule Eq. 1 velocity");
    CHECK(fabs(bsyy - bd[1] * 0.4) < 1e-13, "base sigma_yy %.15g vs %.15g", bsyy, bd[1] * 0.4);
    CHECK(fabs(bqy - (-bloss) * 0.4) < 1e-13, "base Q_y %.15g vs %.15g", bqy, -bloss * 0.4);
    CHECK(fabs(bg - bloss) < 1e-14 && fabs(acc[(size_t)9 * A_K + A_GAM] - bloss) < 1e-14, "base Gamma not at contact point strip 9");
    for (int j = 9; j <= 12; j++) {
        double f = acc[(size_t)j * A_K + A_SIG + 1] / bsyy;
        CHECK(fabs(f - 0.25) < 1e-9, "base split strip %d: %.12g", j, f);
    }
    /* profiles: contact stress per strip volume and block duration; coarse = union of fine */
    Prof F, C;
    S.M->nsamp[0] = S.M->nsamp[1] = 1;
    CHECK(prof_compute(&S, 1, 2, &F) == 0 && prof_compute(&S, 10, 2, &C) == 0, "profiles: out of memory");
    double Vf = 16 * 0.1, Vc = 16 * 1.0, tb = 5.0;
    CHECK(fabs(F.sc[9 * 10 + 4] - 0.25 * bd[1] * 0.4 / (Vf * tb)) < 1e-13, "fine sigma_c_yy strip 10");
    CHECK(fabs(C.sc[9 * 0 + 4] - 0.25 * bd[1] * 0.4 / (Vc * tb)) < 1e-13 && fabs(C.sc[9 * 1 + 4] - 0.75 * bd[1] * 0.4 / (Vc * tb)) < 1e-13,
          "coarse sigma_c_yy strips 0,1: %.15g %.15g", C.sc[4], C.sc[13]);
    CHECK(fabs(C.gam[0] - bloss / (Vc * tb)) < 1e-13, "coarse Gamma strip 0");
    printf("accumulators: pair and base hand cases %s\n", failures ? "checked (see failures)" : "match");
    prof_free(&F); prof_free(&C);
    sim_free(&S);
}

/* ======================= 6. cell-exit kernel at the apex ======================= */
static void test_exit(void)
{
    int bad = 0;
    srand(7);
    for (int k = 0; k < 200000; k++) {
        double lo = 3.0, hi = 4.0, a = -0.97, p = lo + urand(), v = (2 * urand() - 1) * 2.0;
        int d = 0;
        double t = exit_tau(p, v, a, lo, hi, 0.0, &d);
        double y = p + (v + 0.5 * a * t) * t;
        if (!(t >= 0 && t < ED_INF) || (d == 1 && fabs(y - hi) > 1e-12) || (d == -1 && fabs(y - lo) > 1e-12)) bad++;
        /* re-entry at the apex: exactly at the boundary with tiny upward speed */
        double t2 = exit_tau(hi, 1e-17 * urand(), a, hi, hi + 1, 0.0, &d);
        if (!(d == -1 && t2 >= 0 && t2 < 1e-15)) bad++;
    }
    CHECK(bad == 0, "%d cell exits lost or misplaced", bad);
    printf("cell exits: 400000 parabola cases, %d bad\n", bad);
}

/* ======================= 7. event calendar against brute force ======================= */
/* The tournament tree's root is the particle with the smallest key after any sequence of key
 * increases and decreases (both through heap_update and through a direct replay); a
 * particle's known-collision line holds the ED_KEV earliest offered times and its horizon the
 * earliest one dropped, whatever the insertion order. */
static void test_calendar(void)
{
    const int sizes[] = { 1, 2, 3, 7, 64, 972, 1373 };
    int bad_root = 0, bad_list = 0, checks = 0;
    srand(11);
    for (size_t z = 0; z < sizeof sizes / sizeof *sizes; z++) {
        int n = sizes[z];
        Sim S;
        memset(&S, 0, sizeof S);
        S.N = n;
        S.key = calloc((size_t)n, sizeof *S.key); S.tcoll = calloc((size_t)n, sizeof *S.tcoll);
        S.tcross = calloc((size_t)n, sizeof *S.tcross);
        S.heap = calloc((size_t)2 * n, sizeof *S.heap); S.hkey = calloc((size_t)2 * n, sizeof *S.hkey);
        if (!S.key || !S.tcoll || !S.tcross || !S.heap || !S.hkey) { CHECK(0, "out of memory"); return; }
        for (int i = 0; i < n; i++) {
            S.tcoll[i] = urand() < 0.1 ? ED_INF : urand(); S.tcross[i] = urand();
            S.key[i] = S.tcoll[i] < S.tcross[i] ? S.tcoll[i] : S.tcross[i];
        }
        heap_build(&S);
        S.heap_live = 1;
        int steps = quick ? 20000 : 200000;
        for (int it = 0; it < steps; it++) {
            int i = (int)(urand() * n);
            if (i >= n) i = n - 1;
            double u = urand();
            if (u < 0.45) S.tcoll[i] = u < 0.05 ? ED_INF : S.key[i] + urand();    /* mostly later */
            else if (u < 0.9) S.tcross[i] = urand() * 2.0;
            else S.tcoll[i] = urand() * 0.5;
            if (u < 0.95) heap_update(&S, i);
            else if (S.tcoll[i] < S.key[i]) { S.key[i] = S.tcoll[i]; tree_replay(&S, i, S.key[i]); }   /* a direct replay */
            else heap_update(&S, i);
            double m = ED_INF;
            for (int k = 0; k < n; k++) if (S.key[k] < m) m = S.key[k];
            int r = S.heap[0];
            checks++;
            if (!(r >= 0 && r < n && S.key[r] == m && S.hkey[0] == m)) bad_root++;
        }
        free(S.key); free(S.tcoll); free(S.tcross); free(S.heap); free(S.hkey);
    }
    /* known-collision line: offers in random order against the sorted reference */
    Sim S;
    memset(&S, 0, sizeof S);
    S.N = 1;
    EvList line;
    uint8_t nev = 0;
    double hor = ED_INF, tcoll = ED_INF;
    uint32_t cnt = 0;
    S.ev = &line; S.ev_n = &nev; S.hor = &hor; S.tcoll = &tcoll; S.cnt = &cnt;
    for (int it = 0; it < (quick ? 2000 : 20000); it++) {
        ev_clear(&S, 0);
        int m = 1 + (int)(urand() * 12);
        double t[16];
        for (int q = 0; q < m; q++) {
            t[q] = urand();
            ev_insert(&S, 0, t[q], q, (uint32_t)q);
            if (urand() < 0.2) ev_insert(&S, 0, t[q], q, (uint32_t)q);      /* duplicates are ignored */
        }
        for (int a = 1; a < m; a++) for (int b = a; b > 0 && t[b - 1] > t[b]; b--) { double x = t[b]; t[b] = t[b - 1]; t[b - 1] = x; }
        int keep = m < ED_KEV ? m : ED_KEV, ok = nev == keep;
        for (int q = 0; ok && q < keep; q++) ok = line.t[q] == t[q] && line.c[q] == (uint32_t)line.p[q];
        ok = ok && hor == (m > ED_KEV ? t[ED_KEV] : ED_INF) && tcoll == t[0];
        if (!ok) bad_list++;
    }
    CHECK(bad_root == 0, "%d of %d tournament-tree roots are not the smallest key", bad_root, checks);
    CHECK(bad_list == 0, "%d known-collision lines differ from the sorted reference", bad_list);
    printf("calendar: %d random re-keyings over N = 1 ... 1373, root = argmin every time: %s; "
           "known-collision lines: %d bad\n", checks, bad_root ? "NO" : "yes", bad_list);
}

/* largest overlap by brute force over all pairs (nearest image) and, chute, all base spheres */
static double overlap_brute(const Sim *S)
{
    double worst = 0.0, pi[3], pk[3];
    for (int i = 0; i < S->N; i++) {
        sim_pos(S, i, S->t, pi);
        for (int k = i + 1; k < S->N; k++) {
            sim_pos(S, k, S->t, pk);
            double r2 = 0.0;
            for (int a = 0; a < 3; a++) {
                double d = pi[a] - pk[a];
                if (S->per[a]) d -= S->L[a] * round(d / S->L[a]);
                r2 += d * d;
            }
            if (r2 < 1.0 && 1.0 - sqrt(r2) > worst) worst = 1.0 - sqrt(r2);
        }
        if (S->geo == GEO_CHUTE)
            for (int b = 0; b < S->nbase; b++) {
                double c[3], r2 = 0.0;
                base_centre(b / S->P.lz, b % S->P.lz, c);
                for (int a = 0; a < 3; a++) {
                    double d = pi[a] - c[a];
                    if (S->per[a]) d -= S->L[a] * round(d / S->L[a]);
                    r2 += d * d;
                }
                if (r2 < 1.0 && 1.0 - sqrt(r2) > worst) worst = 1.0 - sqrt(r2);
            }
    }
    return worst;
}

/* the overlap sweep finds overlaps it is shown (box pairs across the periodic boundary, a
 * sphere on a base sphere), and the fluid start leaves none */
static void test_overlap_sweep(void)
{
    Params P;
    params_default(&P);
    P.geometry = GEO_BOX; P.n = 500; P.nu = 0.5; P.e = 1.0; P.t_avg_start = 1; P.t_end = 2;
    Sim S;
    char err[256];
    if (sim_init(&S, &P, err, sizeof err)) { CHECK(0, "sim_init: %s", err); return; }
    double o0 = overlap_sweep(&S);
    CHECK(o0 >= 0.0 && o0 < 1e-9, "fluid start: overlap %.3g", o0);
    /* sphere 1 at 0.97 from sphere 0 through the periodic face in x */
    S.x[0] = 0.2; S.x[1] = S.x[2] = 2.0; S.x[3] = S.L[0] - 0.77; S.x[4] = S.x[5] = 2.0;
    S.t0[0] = S.t0[1] = S.t;
    double o1 = overlap_sweep(&S), op = o1;
    CHECK(o1 >= 0.03 - 1e-9 && o1 == overlap_brute(&S), "periodic pair 0.97 apart: sweep says %.6g, brute force %.6g", o1, overlap_brute(&S));
    sim_free(&S);
    params_default(&P);
    P.layers = 2; P.lx = 4; P.lz = 4;
    if (sim_init(&S, &P, err, sizeof err)) { CHECK(0, "sim_init: %s", err); return; }
    o0 = overlap_sweep(&S);
    CHECK(o0 >= 0.0 && o0 < 1e-9, "chute lattice: overlap %.3g", o0);
    S.x[0] = 3.5; S.x[1] = 1.4; S.x[2] = 3.5; S.t0[0] = S.t;       /* 0.9 above base sphere (3, 3) */
    o1 = overlap_sweep(&S);
    CHECK(fabs(o1 - 0.1) < 1e-12 && o1 == overlap_brute(&S), "sphere 0.9 above a base sphere: sweep says %.6g, brute force %.6g", o1, overlap_brute(&S));
    printf("overlap sweep: starts %.2g, periodic pair %.4g (>= 0.03), sphere on the base %.4g (0.1)\n", o0, op, o1);
    sim_free(&S);
}


/* ======================= 8. the pair-time kernels agree bit for bit ======================= */
/* each kernel of this build against the scalar pair_event_time on random candidate sets (any
 * count, so every tail length), with and without gravity; then whole runs with each kernel: the
 * same events, states and counters (box with lists, box with cell exits, chute) */
static const int kernels[3] = { PK_SCALAR, PK_AVX2, PK_VEC8 };
static void kernel_direct(Sim *S, const char *what, int *nk_bad, uint64_t *nlanes, uint64_t *nhit)
{
    int32_t cand[48];
    double s0[48], s1[48], s2[48], tt[48];
    uint64_t fin[1];
    uint64_t st = 12345;
    int ntrials = quick ? 200 : 2000;
    for (int trial = 0; trial < ntrials; trial++) {
        st = st * 6364136223846793005ULL + 1442695040888963407ULL;
        int i = (int)((st >> 33) % (uint64_t)S->N), n = 1 + (int)((st >> 20) % 41);
        double sh[48][3];
        for (int m = 0; m < n; m++) {
            st = st * 6364136223846793005ULL + 1442695040888963407ULL;
            cand[m] = m == 0 ? i : (int)((st >> 33) % (uint64_t)S->N);   /* i itself: INF */
            /* the nearest image of k seen from i (lists and cells give such shifts) */
            double pi[3], pk[3];
            sim_pos(S, i, S->t, pi); sim_pos(S, cand[m], S->t, pk);
            for (int a = 0; a < 3; a++) sh[m][a] = S->per[a] ? shift_of(pi[a] - pk[a], S->L[a]) : 0.0;
        }
        for (int q = 0; q < 3; q++) {
            int k = kernels[q];
            if (!pair_kernel_available(k)) continue;
            for (int m = 0; m < n; m++) { s0[m] = sh[m][0]; s1[m] = sh[m][1]; s2[m] = sh[m][2]; }
            pair_times_kernel(S, k, i, cand, s0, s1, s2, n, tt, fin);
            for (int m = 0; m < n; m++) {
                double ref = pair_event_time(S, i, cand[m], sh[m]);
                int bit = (int)((fin[0] >> m) & 1);
                if (memcmp(&ref, &tt[m], sizeof ref) || bit != (ref < ED_INF)) {
                    if (nk_bad[q]++ == 0)
                        printf("  %s kernel %s: i=%d k=%d: %.17g vs pair_event_time %.17g (fin %d)\n",
                               what, pair_kernel_name(k), i, cand[m], tt[m], ref, bit);
                }
                if (q == 0) { (*nlanes)++; *nhit += ref < ED_INF; }
            }
        }
    }
}
static void kernel_run(const Params *P, uint64_t nev, const char *what)
{
    Sim R;
    char err[256];
    int have_ref = 0;
    for (int q = 0; q < 3; q++) {
        int k = kernels[q];
        if (!pair_kernel_available(k)) continue;
        Sim S;
        if (sim_init(&S, P, err, sizeof err)) { CHECK(0, "sim_init: %s", err); return; }
        S.pkern = k;
        while (S.n_events < nev) sim_step(&S, ED_INF);
        if (!have_ref) { R = S; have_ref = 1; continue; }
        int same = S.n_coll == R.n_coll && S.n_ptime == R.n_ptime && S.t == R.t
            && !memcmp(S.x, R.x, sizeof *S.x * 3 * (size_t)S.N) && !memcmp(S.v, R.v, sizeof *S.v * 3 * (size_t)S.N)
            && !memcmp(S.t0, R.t0, sizeof *S.t0 * (size_t)S.N) && !memcmp(S.cnt, R.cnt, sizeof *S.cnt * (size_t)S.N);
        CHECK(same, "%s: kernel %s differs from %s after %llu events", what, pair_kernel_name(k),
              pair_kernel_name(R.pkern), (unsigned long long)nev);
        sim_free(&S);
    }
    if (have_ref) sim_free(&R);
}
static void test_pair_kernels(void)
{
    Params P;
    char err[256];
    int bad[3] = {0, 0, 0};
    uint64_t nl = 0, nh = 0;
    /* chute (gravity), after some flow so that reference times differ */
    chute_params(&P, 4, 6, 25.0);
    Sim S;
    if (sim_init(&S, &P, err, sizeof err)) { CHECK(0, "sim_init: %s", err); return; }
    while (sim_step(&S, 3.0)) {}
    kernel_direct(&S, "chute", bad, &nl, &nh);
    sim_free(&S);
    params_default(&P);
    P.geometry = GEO_BOX; P.n = 500; P.nu = 0.45; P.e = 0.9; P.t_avg_start = 0; P.t_end = 1e9; P.dt_sample = 1e6; P.n_blocks = 2;
    if (sim_init(&S, &P, err, sizeof err)) { CHECK(0, "sim_init: %s", err); return; }
    while (sim_step(&S, 0.5)) {}
    kernel_direct(&S, "box", bad, &nl, &nh);
    sim_free(&S);
    int nk = 0;
    for (int q = 0; q < 3; q++) {
        nk += pair_kernel_available(kernels[q]);
        CHECK(bad[q] == 0, "kernel %s: %d pair times differ from pair_event_time", pair_kernel_name(kernels[q]), bad[q]);
    }
    printf("pair-time kernels: %d in this build, each on %llu pairs (%llu with a time) equal to pair_event_time bit for bit: %s\n",
           nk, (unsigned long long)nl, (unsigned long long)nh, bad[0] + bad[1] + bad[2] ? "NO" : "yes");
    uint64_t nev = quick ? 20000 : 200000;
    P.nu = 0.5; P.e = 1.0; P.n = 1372;
    kernel_run(&P, nev, "box nu=0.5 (lists)");
    P.nu = 0.3;
    kernel_run(&P, nev, "box nu=0.3 (cell exits)");
    chute_params(&P, 6, 8, 25.0);
    kernel_run(&P, nev, "chute");
    printf("pair-time kernels: whole runs of %llu events (box with lists, box with cell exits, chute) identical with each\n",
           (unsigned long long)nev);
}

int main(int argc, char **argv)
{
    setvbuf(stdout, NULL, _IOLBF, 0);
    const char *only = NULL;
    for (int k = 1; k < argc; k++) {
        if (!strcmp(argv[k], "--quick")) quick = 1;
        else if (!strcmp(argv[k], "--long")) long_run = 1;
        else only = argv[k];
    }
    double w0 = now_s();
    printf("edchute C tests%s\n", quick ? " (quick, sanitizer build)" : long_run ? " (long)" : "");
#define RUN(name) if (!only || !strcmp(only, #name)) test_##name()
    RUN(exit);
    RUN(calendar);
    RUN(quartic);
    RUN(accumulators);
    RUN(bruteforce);
    RUN(box_conservation);
    RUN(box_eos);
    RUN(chute_overlap);
    RUN(overlap_sweep);
    RUN(pair_kernels);
    printf("%s: %d failure(s), %.1f s\n", failures ? "FAILED" : "OK", failures, now_s() - w0);
    return failures ? 1 : 0;
}
