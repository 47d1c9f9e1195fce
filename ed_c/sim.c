/* Event-driven dynamics: lazy particle states, cell lists with exit events, one heap entry per
 * particle (its next cell exit or earliest known collision), a short sorted list of known
 * collisions per particle with a horizon (stale entries detected by per-particle collision
 * counters; a new pair time is offered to both partners), the TC model, and the per-collision
 * accumulators. */
#include "ed.h"
#include <stdlib.h>
#include <string.h>
#include <stdio.h>

#define NONE INT32_MIN

static inline int imod(int a, int n) { int r = a % n; return r < 0 ? r + n : r; }
static inline int fdiv(int a, int n) { int q = a / n; return (a % n != 0 && ((a < 0) != (n < 0))) ? q - 1 : q; }
static inline double dot3(const double a[3], const double b[3]) { return a[0]*b[0] + a[1]*b[1] + a[2]*b[2]; }

void params_default(Params *P)
{
    memset(P, 0, sizeof *P);
    P->theta = 14.5; P->theta_start = 30.0; P->t_start = 10.0; P->e = 0.9;
    P->layers = 12; P->lx = 10; P->lz = 10; P->seed = 1;
    P->t_avg_start = 100.0; P->t_end = 600.0; P->dt_series = 0.5; P->dt_sample = 0.1;
    P->n_blocks = 5; P->y_top = 0.0; P->tc = 1e-5; P->tc_mode = TC_PARTICLE;
    P->geometry = GEO_CHUTE; P->n = 1372; P->nu = 0.3; P->checkpoint_every = 10.0;
    P->collapse_rate = 1e5; P->max_tc_fraction = 0.5;
}

/* ---------------- rng: xoshiro256** seeded by splitmix64 ---------------- */
static uint64_t splitmix(uint64_t *s)
{
    uint64_t z = (*s += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}
void rng_seed(Rng *r, uint64_t seed) { for (int k = 0; k < 4; k++) r->s[k] = splitmix(&seed); }
static inline uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
static uint64_t rng_next(Rng *r)
{
    uint64_t *s = r->s, res = rotl(s[1] * 5, 7) * 9, t = s[1] << 17;
    s[2] ^= s[0]; s[3] ^= s[1]; s[1] ^= s[2]; s[0] ^= s[3]; s[2] ^= t; s[3] = rotl(s[3], 45);
    return res;
}
double rng_uniform(Rng *r) { return (double)(rng_next(r) >> 11) * 0x1.0p-53; }
double rng_normal(Rng *r)      /* Box-Muller, one value per call */
{
    double u1 = rng_uniform(r), u2 = rng_uniform(r);
    if (u1 <= 0.0) u1 = 0x1.0p-53;
    return sqrt(-2.0 * log(u1)) * cos(2.0 * M_PI * u2);
}

/* ---------------- lazy states ---------------- */
void sim_pos(const Sim *S, int i, double t, double out[3])
{
    double dt = t - S->t0[i];
    for (int a = 0; a < 3; a++) out[a] = S->x[3*i+a] + (S->v[3*i+a] + 0.5 * S->g[a] * dt) * dt;
}
void sim_vel(const Sim *S, int i, double t, double out[3])
{
    double dt = t - S->t0[i];
    for (int a = 0; a < 3; a++) out[a] = S->v[3*i+a] + S->g[a] * dt;
}
static inline void pk_sync(Sim *S, int i)
{
    double *q = S->pk + 8 * (size_t)i;
    for (int a = 0; a < 3; a++) { q[a] = S->x[3*i+a]; q[3+a] = S->v[3*i+a]; }
    q[6] = S->t0[i];
}
static void advance(Sim *S, int i, double t)
{
    double dt = t - S->t0[i];
    for (int a = 0; a < 3; a++) {
        S->x[3*i+a] += (S->v[3*i+a] + 0.5 * S->g[a] * dt) * dt;
        S->v[3*i+a] += S->g[a] * dt;
    }
    S->t0[i] = t;
    pk_sync(S, i);
}

double shift_of(double dx, double L) { return round(dx / L) * L; }

void base_centre(const Sim *S, int b, double c[3])
{
    int ix = b / S->P.lz, iz = b % S->P.lz;
    c[0] = ix + 0.5; c[1] = 0.5; c[2] = iz + 0.5;
}

/* pair (i,k): both evaluated at the later of their reference times; pure in the two states */
static inline __attribute__((always_inline)) double pair_time_inl(const Sim *S, int i, int k, const double shift[3])
{
    double ti = S->t0[i], tk = S->t0[k];
    double tr = ti > tk ? ti : tk, di = tr - ti, dk = tr - tk;
    const double *xi = S->x + 3*i, *xk = S->x + 3*k, *vi = S->v + 3*i, *vk = S->v + 3*k;
    double r[3], c[3];
    if (S->gravity) {
        for (int a = 0; a < 3; a++) {
            r[a] = (xi[a] + (vi[a] + 0.5 * S->g[a] * di) * di) - (xk[a] + (vk[a] + 0.5 * S->g[a] * dk) * dk) - shift[a];
            c[a] = (vi[a] + S->g[a] * di) - (vk[a] + S->g[a] * dk);
        }
    } else {
        for (int a = 0; a < 3; a++) {
            r[a] = (xi[a] + vi[a] * di) - (xk[a] + vk[a] * dk) - shift[a];
            c[a] = vi[a] - vk[a];
        }
    }
    double tau = pair_tau(r, c);
    return tau == ED_INF ? ED_INF : tr + tau;
}
double pair_event_time(const Sim *S, int i, int k, const double shift[3]) { return pair_time_inl(S, i, k, shift); }

/* particle i against the base sphere centred at (bx, 0.5, bz) (unwrapped), from i's own state;
 * T is the look-ahead window (absolute time), the result does not depend on it */
double base_event_time(const Sim *S, int i, double bx, double bz, double Tabs)
{
    const double *xi = S->x + 3*i, *vi = S->v + 3*i;
    double r[3] = { xi[0] - bx, xi[1] - 0.5, xi[2] - bz };
    double T = Tabs - S->t0[i];
    if (T < 0.0) T = 0.0;
    if (T != ED_INF) {
        double vmag = sqrt(dot3(vi, vi)), rmag = sqrt(dot3(r, r));
        if (rmag - 1.0 > (vmag + 0.5 * T) * T) return ED_INF;   /* |g| = 1 */
    }
    double tau = base_tau(r, vi, S->g, T);
    return tau == ED_INF ? ED_INF : S->t0[i] + tau;
}

/* ---------------- heap ---------------- */
/* binary min-heap of particles; hkey[pos] mirrors key[heap[pos]] so sifting reads one array */
static void heap_up(Sim *S, int pos)
{
    int32_t it = S->heap[pos];
    double k = S->key[it];
    while (pos > 0) {
        int par = (pos - 1) >> 1;
        if (S->hkey[par] <= k) break;
        S->heap[pos] = S->heap[par]; S->hkey[pos] = S->hkey[par]; S->hpos[S->heap[pos]] = pos;
        pos = par;
    }
    S->heap[pos] = it; S->hkey[pos] = k; S->hpos[it] = pos;
}
static void heap_down(Sim *S, int pos)
{
    int32_t it = S->heap[pos];
    double k = S->key[it];
    int n = S->hn;
    for (;;) {
        int l = 2 * pos + 1;
        if (l >= n) break;
        int m = (l + 1 < n && S->hkey[l + 1] < S->hkey[l]) ? l + 1 : l;
        if (!(S->hkey[m] < k)) break;
        S->heap[pos] = S->heap[m]; S->hkey[pos] = S->hkey[m]; S->hpos[S->heap[pos]] = pos;
        pos = m;
    }
    S->heap[pos] = it; S->hkey[pos] = k; S->hpos[it] = pos;
}
static inline void heap_update(Sim *S, int i)
{
    double k = S->tcoll[i] < S->tcross[i] ? S->tcoll[i] : S->tcross[i];
    double old = S->key[i];
    S->key[i] = k;
    if (!S->heap_live) return;
    if (k < old) heap_up(S, S->hpos[i]); else if (k > old) heap_down(S, S->hpos[i]);
}
static void heap_build(Sim *S)
{
    S->hn = S->N;
    for (int i = 0; i < S->N; i++) { S->heap[i] = i; S->hpos[i] = i; S->hkey[i] = S->key[i]; }
    for (int p = S->hn / 2 - 1; p >= 0; p--) heap_down(S, p);
}

/* ---------------- cells ---------------- */
static inline int cell_of(const Sim *S, const int32_t *U)
{
    int cx = imod(U[0], S->nc[0]);
    int cy = S->per[1] ? imod(U[1], S->nc[1]) : U[1];
    int cz = imod(U[2], S->nc[2]);
    return (cx * S->nc[1] + cy) * S->nc[2] + cz;
}
static void cell_insert(Sim *S, int i)
{
    int c = cell_of(S, S->U + 3*i);
    S->cell[i] = c; S->prev[i] = -1; S->next[i] = S->head[c];
    if (S->head[c] >= 0) S->prev[S->head[c]] = i;
    S->head[c] = i;
}
static void cell_remove(Sim *S, int i)
{
    int c = S->cell[i];
    if (S->prev[i] >= 0) S->next[S->prev[i]] = S->next[i]; else S->head[c] = S->next[i];
    if (S->next[i] >= 0) S->prev[S->next[i]] = S->prev[i];
}
static void cell_coord_init(Sim *S, int i)
{
    double p[3];
    sim_pos(S, i, S->t, p);
    for (int a = 0; a < 3; a++) {
        int u = (int)floor(p[a] / S->w[a]);
        if (!S->per[a]) { if (u < 0) u = 0; if (u > S->nc[a] - 1) u = S->nc[a] - 1; }
        S->U[3*i+a] = u;
        S->img[3*i+a] = S->per[a] ? fdiv(u, S->nc[a]) : 0;
    }
}

static void nl_leave(Sim *S, int i);
static void compute_cross(Sim *S, int i)
{
    if (S->nl_on) { nl_leave(S, i); return; }
    double tnow = S->t - S->t0[i];
    double best = ED_INF;
    int ba = 0, bd = 0;
    for (int a = 0; a < 3; a++) {
        int u = S->U[3*i+a];
        double lo = u * S->w[a], hi = (u + 1) * S->w[a];
        if (!S->per[a]) { if (u == 0) lo = -ED_INF; if (u == S->nc[a] - 1) hi = ED_INF; }
        int d = 0;
        double tau = exit_tau(S->x[3*i+a], S->v[3*i+a], S->g[a], lo, hi, tnow, &d);
        if (tau < best) { best = tau; ba = a; bd = d; }
    }
    S->tcross[i] = best == ED_INF ? ED_INF : S->t0[i] + best;
    S->caxis[i] = (int8_t)ba; S->cdir[i] = (int8_t)bd;
}

/* insert (t, p, c) into i's sorted list; returns 1 if it became the head */
static inline int ev_insert(Sim *S, int i, double t, int32_t p, uint32_t c)
{
    if (!(t < S->hor[i])) return 0;
    size_t o = (size_t)ED_KEV * i;
    double *et = S->ev_t + o;
    int n = S->ev_n[i];
    if (n == ED_KEV && !(t < et[n - 1])) { S->hor[i] = t; return 0; }   /* not kept: bounds what is known */
    int32_t *ep = S->ev_p + o;
    uint32_t *ec = S->ev_c + o;
    for (int m = 0; m < n; m++) if (et[m] == t && ep[m] == p) return 0;   /* already known */
    if (n == ED_KEV) {
        if (et[n - 1] < S->hor[i]) S->hor[i] = et[n - 1];                 /* the dropped entry */
        n--;
    }
    int q = n;
    while (q > 0 && et[q - 1] > t) { et[q] = et[q - 1]; ep[q] = ep[q - 1]; ec[q] = ec[q - 1]; q--; }
    et[q] = t; ep[q] = p; ec[q] = c;
    S->ev_n[i] = (uint8_t)(n + 1);
    if (q == 0) { S->tcoll[i] = t; return 1; }
    return 0;
}
static inline void ev_clear(Sim *S, int i)
{
    S->ev_n[i] = 0; S->hor[i] = ED_INF; S->tcoll[i] = ED_INF;
}
/* drop stale head entries; returns 1 if a usable head remains */
static inline int ev_pop_stale(Sim *S, int i)
{
    size_t o = (size_t)ED_KEV * i;
    double *et = S->ev_t + o;
    int32_t *ep = S->ev_p + o;
    uint32_t *ec = S->ev_c + o;
    int n = S->ev_n[i], h = 0;
    while (h < n && ep[h] >= 0 && S->cnt[ep[h]] != ec[h]) h++;
    if (h) {
        for (int m = 0; m + h < n; m++) { et[m] = et[m + h]; ep[m] = ep[m + h]; ec[m] = ec[m + h]; }
        n -= h;
        S->ev_n[i] = (uint8_t)n;
    }
    if (n > 0 && et[0] <= S->hor[i]) { S->tcoll[i] = et[0]; return 1; }
    return 0;
}

/* drop stale head entries only if a usable entry remains (else leave them: the sphere rescans
 * when its stale head reaches the top of the heap); returns 1 if the head changed */
static inline int ev_fix_head(Sim *S, int i)
{
    size_t o = (size_t)ED_KEV * i;
    const int32_t *ep = S->ev_p + o;
    const uint32_t *ec = S->ev_c + o;
    int n = S->ev_n[i], h = 0;
    while (h < n && ep[h] >= 0 && S->cnt[ep[h]] != ec[h]) h++;
    if (h == 0 || h == n || !(S->ev_t[o + h] <= S->hor[i])) return 0;
    return ev_pop_stale(S, i);
}

static inline void steal(Sim *S, int i, int k, double t)
{
    ev_insert(S, i, t, k, S->cnt[k]);
    if (ev_insert(S, k, t, i, S->cnt[i]) && t < S->key[k]) {
        S->key[k] = t;
        if (S->heap_live) heap_up(S, S->hpos[k]);
    }
}

/* Pair times of i with the candidates k (gathered from the cells first), then the few that
 * collide are offered to both partners. */
#define CAND_MAX 256
/* pair_tau(r, c) as a select instead of branches (same operations, same result, bit for bit):
 * INF if not approaching or missing, tr if overlapped and approaching, else tr + tau */
static inline double pair_sel(double tr, const double r[3], const double c[3])
{
    double b = r[0] * c[0] + r[1] * c[1] + r[2] * c[2];
    double cc = r[0] * r[0] + r[1] * r[1] + r[2] * r[2] - 1.0;
    double a = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
    double disc = b * b - a * cc;
    double sq = sqrt(disc > 0.0 ? disc : 0.0);
    double hit = tr + cc / (-b + sq);
    double res = disc > 0.0 ? hit : ED_INF;
    res = cc <= 0.0 ? tr : res;
    return b < 0.0 ? res : ED_INF;
}
/* offer the pair times tt of i with cand to both partners */
static inline void offer(Sim *S, int i, const int32_t *cand, const double *tt, int n)
{
    const uint32_t ci = S->cnt[i];
    for (int m = 0; m < n; m++) {
        int k = cand[m];
        if (tt[m] != ED_INF) steal(S, i, k, tt[m]);
        /* k's earliest collision was with i before i's velocity changed: drop it now rather than
         * when it reaches the top of the heap */
        size_t o = (size_t)ED_KEV * k;
        if (S->ev_p[o] == i && S->ev_n[k] && S->ev_c[o] != ci && ev_fix_head(S, k)) heap_update(S, k);
    }
}
static void scan_cands(Sim *S, int i, const int32_t *cand, const int8_t *cw, int n)
{
    double tt[CAND_MAX];
    const int32_t *mi = S->img + 3*i, *IMG = S->img;
    const double L0 = S->L[0], L1 = S->L[1], L2 = S->L[2];
    const double *PK = S->pk;
    const double *xi = PK + 8*(size_t)i, *vi = xi + 3, ti = xi[6];
    if (S->gravity) {
        const double g[3] = { S->g[0], S->g[1], S->g[2] };
        for (int m = 0; m < n; m++) {
            int k = cand[m];
            const int32_t *mk = IMG + 3*k;
            const double *xk = PK + 8*(size_t)k, *vk = xk + 3;
            double sh[3] = { (mi[0] - mk[0] + cw[3*m]) * L0, (mi[1] - mk[1] + cw[3*m+1]) * L1,
                             (mi[2] - mk[2] + cw[3*m+2]) * L2 };
            /* pair_time_inl with the zero lag dropped (x + (v + g 0/2) 0 == x exactly) */
            double tk = xk[6], tr, r[3], c[3];
            if (ti >= tk) {
                double dk = ti - tk;
                tr = ti;
                for (int a = 0; a < 3; a++) {
                    r[a] = xi[a] - (xk[a] + (vk[a] + 0.5 * g[a] * dk) * dk) - sh[a];
                    c[a] = vi[a] - (vk[a] + g[a] * dk);
                }
            } else {
                double di = tk - ti;
                tr = tk;
                for (int a = 0; a < 3; a++) {
                    r[a] = (xi[a] + (vi[a] + 0.5 * g[a] * di) * di) - xk[a] - sh[a];
                    c[a] = (vi[a] + g[a] * di) - vk[a];
                }
            }
            tt[m] = pair_sel(tr, r, c);
        }
    } else {
        for (int m = 0; m < n; m++) {
            int k = cand[m];
            const int32_t *mk = IMG + 3*k;
            const double *xk = PK + 8*(size_t)k, *vk = xk + 3;
            double sh[3] = { (mi[0] - mk[0] + cw[3*m]) * L0, (mi[1] - mk[1] + cw[3*m+1]) * L1,
                             (mi[2] - mk[2] + cw[3*m+2]) * L2 };
            double tk = xk[6], tr, r[3], c[3];
            if (ti >= tk) {
                double dk = ti - tk;
                tr = ti;
                for (int a = 0; a < 3; a++) { r[a] = xi[a] - (xk[a] + vk[a] * dk) - sh[a]; c[a] = vi[a] - vk[a]; }
            } else {
                double di = tk - ti;
                tr = tk;
                for (int a = 0; a < 3; a++) { r[a] = (xi[a] + vi[a] * di) - xk[a] - sh[a]; c[a] = vi[a] - vk[a]; }
            }
            tt[m] = pair_sel(tr, r, c);
        }
    }
    offer(S, i, cand, tt, n);
}

/* scan the particles of the given cells (with their periodic wraps relative to i's cell) */
static void scan_cells(Sim *S, int i, const int32_t *cells, const int8_t *wraps, int ncell)
{
    int32_t cand[CAND_MAX];
    int8_t cw[3 * CAND_MAX];
    int n = 0;
    for (int q = 0; q < ncell; q++) {
        if (cells[q] < 0) break;
        for (int k = S->head[cells[q]]; k >= 0; k = S->next[k]) {
            if (k == i) continue;
            cand[n] = k;
            cw[3*n] = wraps[3*q]; cw[3*n+1] = wraps[3*q+1]; cw[3*n+2] = wraps[3*q+2];
            if (++n == CAND_MAX) { scan_cands(S, i, cand, cw, n); n = 0; }
        }
    }
    if (n) scan_cands(S, i, cand, cw, n);
}

static void base_scan(Sim *S, int i)
{
    /* window: nothing later than the crossing (base candidates are redone there), the horizon,
     * or the second-earliest known collision is needed; what the window leaves out becomes the
     * horizon (a stale head then falls back on the second entry, or a rescan) */
    double W = S->tcross[i] < S->hor[i] ? S->tcross[i] : S->hor[i];
    int ne = S->ev_n[i];
    if (ne > 0) { double e2 = S->ev_t[(size_t)ED_KEV * i + (ne >= 2 ? 1 : 0)]; if (e2 < W) W = e2; }
    int ux = S->U[3*i], uz = S->U[3*i+2], lx = S->P.lx, lz = S->P.lz;
    for (int dx = -1; dx <= 1; dx++)
        for (int dz = -1; dz <= 1; dz++) {
            int gx = ux + dx, gz = uz + dz;
            double t = base_event_time(S, i, gx + 0.5, gz + 0.5, W);
            if (t < W) ev_insert(S, i, t, -1 - (imod(gx, lx) * lz + imod(gz, lz)), 0);
        }
    if (W < S->tcross[i] && W < S->hor[i]) {
        S->hor[i] = W;
        const double *et = S->ev_t + (size_t)ED_KEV * i;   /* keep only entries inside the horizon */
        int n = S->ev_n[i];
        while (n > 0 && et[n - 1] > W) n--;
        S->ev_n[i] = (uint8_t)n;
    }
}

/* ---------------- neighbour lists (box) ---------------- */
static inline int32_t *nl_at(const Sim *S, int i) { return S->nl + (size_t)4 * ED_NLMAX * i; }
static void nl_add(Sim *S, int i, int k, int n0, int n1, int n2)
{
    int m = S->nl_n[i];
    if (m == ED_NLMAX) {     /* impossible without overlaps (see ED_NLMAX) */
        fprintf(stderr, "edchute: error: neighbour list of particle %d overflows\n", i);
        exit(EXIT_FAILURE_RUN);
    }
    int32_t *e = nl_at(S, i) + 4 * m;
    e[0] = k; e[1] = n0; e[2] = n1; e[3] = n2;
    S->nl_n[i] = m + 1;
}
static inline void nl_del(Sim *S, int k, int i)      /* remove i from k's list */
{
    int32_t *e = nl_at(S, k);
    int m = S->nl_n[k];
    for (int q = 0; q < m; q++)
        if (e[4 * q] == i) {
            m--;
            for (int c = 0; c < 4; c++) e[4 * q + c] = e[4 * m + c];
            S->nl_n[k] = m;
            return;
        }
}
/* list i against the build positions in the 27 cells around i's cell (box: all 27 present, in
 * build_nbr's order), skipping cells entirely beyond the list range; also list i with them
 * (both), or, at a full rebuild (!both), only pairs k > i, into both lists */
static void nl_scan(Sim *S, int i, int both)
{
    const double R2 = S->nl_r2, L0 = S->L[0], L1 = S->L[1], L2 = S->L[2];
    const int c = S->cell[i];
    const int32_t *cells = S->nbr + (size_t)27 * c, *mi = S->img + 3*i, *IMG = S->img;
    const int8_t *wr = S->nbw + (size_t)81 * c;
    const double *pi = S->xb + 3*i, *XC = S->xc, *ci = S->xc + 4*(size_t)i;
    double dd[3][3];            /* squared distance from xb_i to the neighbour slab, per axis */
    for (int a = 0; a < 3; a++) {
        double f = pi[a] - S->U[3*i+a] * S->w[a], lo = f, hi = S->w[a] - f;
        lo = lo > 0.0 ? lo : 0.0; hi = hi > 0.0 ? hi : 0.0;
        dd[a][0] = lo * lo; dd[a][1] = 0.0; dd[a][2] = hi * hi;
    }
    for (int q = 0; q < 27; q++) {
        if (cells[q] < 0) break;
        if (dd[0][q / 9] + dd[1][(q / 3) % 3] + dd[2][q % 3] >= R2) continue;
        /* d = xb_i - xb_k - n L with n = img_i - img_k + wrap, from the primary-box copies */
        const int w0 = wr[3*q], w1 = wr[3*q+1], w2 = wr[3*q+2];
        const double e0 = ci[0] - w0 * L0, e1 = ci[1] - w1 * L1, e2 = ci[2] - w2 * L2;
        for (int k = S->head[cells[q]]; k >= 0; k = S->next[k]) {
            if (k == i || (!both && k < i)) continue;
            const double *ck = XC + 4*(size_t)k;
            double d0 = e0 - ck[0], d1 = e1 - ck[1], d2 = e2 - ck[2];
            if (d0 * d0 + d1 * d1 + d2 * d2 < R2) {
                int n0 = mi[0] - IMG[3*k] + w0, n1 = mi[1] - IMG[3*k+1] + w1, n2 = mi[2] - IMG[3*k+2] + w2;
                nl_add(S, i, k, n0, n1, n2);
                nl_add(S, k, i, -n0, -n1, -n2);
            }
        }
    }
}
static inline void nl_setc(Sim *S, int i)
{
    for (int a = 0; a < 3; a++) S->xc[4*(size_t)i+a] = S->xb[3*i+a] - S->img[3*i+a] * S->L[a];
}
/* i leaves its shell: new build position (its position now), cell, and list */
static void nl_move(Sim *S, int i)
{
    const int32_t *e = nl_at(S, i);
    if (++S->nl_stamp == 0) { memset(S->nl_mark, 0, sizeof *S->nl_mark * (size_t)S->N); S->nl_stamp = 1; }
    for (int q = 0; q < S->nl_n[i]; q++) { S->nl_mark[e[4 * q]] = S->nl_stamp; nl_del(S, e[4 * q], i); }
    S->nl_n[i] = 0;
    double p[3];
    sim_pos(S, i, S->t, p);
    for (int a = 0; a < 3; a++) {
        int u = (int)floor(p[a] / S->w[a]);
        S->xb[3*i+a] = p[a];
        S->U[3*i+a] = u;
        S->img[3*i+a] = fdiv(u, S->nc[a]);
    }
    nl_setc(S, i);
    cell_remove(S, i);
    cell_insert(S, i);
    nl_scan(S, i, 1);
}
/* time i leaves the ball of radius delta/2 around xb (no gravity in the box) */
static void nl_leave(Sim *S, int i)
{
    const double *x = S->x + 3*i, *v = S->v + 3*i, *b = S->xb + 3*i;
    double d[3] = { x[0] - b[0], x[1] - b[1], x[2] - b[2] };
    double A = dot3(v, v), B = dot3(d, v), C = dot3(d, d) - S->nl_h2, tau = ED_INF;
    if (A > 0.0) {
        double D = B * B - A * C;
        double s = sqrt(D > 0.0 ? D : 0.0);
        tau = B <= 0.0 ? (s - B) / A : -C / (B + s);
    }
    double t = S->t0[i] + tau;
    S->tcross[i] = t < S->t ? S->t : t;
    S->caxis[i] = 0; S->cdir[i] = 0;
}
/* pair times of i with its listed neighbours (only those not marked with the current stamp if
 * fresh_only: after a list rebuild, the old neighbours' events are still known) */
static void scan_nl(Sim *S, int i, int fresh_only)
{
    int32_t cand[ED_NLMAX];
    double tt[ED_NLMAX];
    const int n = S->nl_n[i];
    const int32_t *e = nl_at(S, i);
    const double L0 = S->L[0], L1 = S->L[1], L2 = S->L[2];
    const double *PK = S->pk;
    const double *xi = PK + 8*(size_t)i, *vi = xi + 3, ti = xi[6];
    int nn = 0;
    for (int m = 0; m < n; m++) {
        int k = e[4*m];
        if (fresh_only && S->nl_mark[k] == S->nl_stamp) continue;
        const double *xk = PK + 8*(size_t)k, *vk = xk + 3;
        double sh[3] = { e[4*m+1] * L0, e[4*m+2] * L1, e[4*m+3] * L2 };
        double tk = xk[6], tr, r[3], c[3];
        if (ti >= tk) {
            double dk = ti - tk;
            tr = ti;
            for (int a = 0; a < 3; a++) { r[a] = xi[a] - (xk[a] + vk[a] * dk) - sh[a]; c[a] = vi[a] - vk[a]; }
        } else {
            double di = tk - ti;
            tr = tk;
            for (int a = 0; a < 3; a++) { r[a] = (xi[a] + vi[a] * di) - xk[a] - sh[a]; c[a] = vi[a] - vk[a]; }
        }
        cand[nn] = k;
        tt[nn++] = pair_sel(tr, r, c);
    }
    offer(S, i, cand, tt, nn);
}

static void scan_full(Sim *S, int i)
{
    ev_clear(S, i);
    if (S->nl_on) { scan_nl(S, i, 0); return; }
    scan_cells(S, i, S->nbr + (size_t)27 * S->cell[i], S->nbw + (size_t)81 * S->cell[i], 27);
    if (S->geo == GEO_CHUTE && S->U[3*i+1] <= 1) base_scan(S, i);
}

static void build_nbr(Sim *S)
{
    for (int cx = 0; cx < S->nc[0]; cx++)
        for (int cy = 0; cy < S->nc[1]; cy++)
            for (int cz = 0; cz < S->nc[2]; cz++) {
                int c = (cx * S->nc[1] + cy) * S->nc[2] + cz, q = 0;
                int32_t *nb = S->nbr + (size_t)27 * c;
                int8_t *nw = S->nbw + (size_t)81 * c;
                for (int dx = -1; dx <= 1; dx++)
                    for (int dy = -1; dy <= 1; dy++) {
                        int y = cy + dy, wy = 0;
                        if (S->per[1]) { wy = fdiv(y, S->nc[1]); y = imod(y, S->nc[1]); }
                        else if (y < 0 || y >= S->nc[1]) continue;
                        for (int dz = -1; dz <= 1; dz++) {
                            nb[q] = (imod(cx + dx, S->nc[0]) * S->nc[1] + y) * S->nc[2] + imod(cz + dz, S->nc[2]);
                            nw[3*q] = (int8_t)fdiv(cx + dx, S->nc[0]); nw[3*q+1] = (int8_t)wy;
                            nw[3*q+2] = (int8_t)fdiv(cz + dz, S->nc[2]);
                            q++;
                        }
                    }
                for (; q < 27; q++) nb[q] = -1;
            }
}

/* after i moved by one cell along axis a in direction d: scan the newly adjacent layer */
static void scan_layer(Sim *S, int i, int a, int d)
{
    int c[3], o[3];
    const int32_t *U = S->U + 3*i;
    c[0] = imod(U[0], S->nc[0]); c[2] = imod(U[2], S->nc[2]);
    c[1] = S->per[1] ? imod(U[1], S->nc[1]) : U[1];
    int b1 = (a + 1) % 3, b2 = (a + 2) % 3, cl[9], nq = 0;
    int8_t wr[27];
    for (int p = -1; p <= 1; p++)
        for (int q = -1; q <= 1; q++) {
            o[a] = c[a] + d; o[b1] = c[b1] + p; o[b2] = c[b2] + q;
            int ok = 1, w[3] = {0, 0, 0};
            for (int m = 0; m < 3; m++) {
                if (S->per[m]) { w[m] = fdiv(o[m], S->nc[m]); o[m] = imod(o[m], S->nc[m]); }
                else if (o[m] < 0 || o[m] >= S->nc[m]) ok = 0;
            }
            if (ok) {
                for (int m = 0; m < 3; m++) wr[3*nq+m] = (int8_t)w[m];
                cl[nq++] = (o[0] * S->nc[1] + o[1]) * S->nc[2] + o[2];
            }
        }
    scan_cells(S, i, cl, wr, nq);
}

/* ---------------- TC model ---------------- */
static int tc_recent(const Sim *S, int i, int32_t id, double t)
{
    const int32_t *rp = S->ring_p + (size_t)ED_RING * i;
    const double *rt = S->ring_t + (size_t)ED_RING * i;
    for (int k = 0; k < ED_RING; k++) if (rp[k] == id && t - rt[k] < S->P.tc) return 1;
    return 0;
}
static void ring_push(Sim *S, int i, int32_t id, double t)
{
    int h = S->ring_h[i];
    size_t o = (size_t)ED_RING * i + h;
    if (S->ring_p[o] != NONE && t - S->ring_t[o] < S->P.tc) S->n_ring_overflow++;
    S->ring_p[o] = id; S->ring_t[o] = t;
    S->ring_h[i] = (uint8_t)((h + 1) % ED_RING);
}

/* ---------------- measurement hooks ---------------- */
static inline void sym6(const double a[3], const double b[3], double s[6])
{
    s[0] = a[0]*b[0]; s[1] = a[1]*b[1]; s[2] = a[2]*b[2]; s[3] = a[0]*b[1]; s[4] = a[0]*b[2]; s[5] = a[1]*b[2];
}
static void fail_nonfinite(const Sim *S, int i, double t)
{
    (void)S;
    fprintf(stderr, "edchute: error: non-finite velocity of particle %d at t=%.9g\n", i, t);
    exit(EXIT_FAILURE_RUN);
}

void collide_pair(Sim *S, int i, int j, double t)
{
    advance(S, i, t); advance(S, j, t);
    double *xi = S->x + 3*i, *xj = S->x + 3*j, *vi = S->v + 3*i, *vj = S->v + 3*j;
    double r[3], n[3], dv[3];
    for (int a = 0; a < 3; a++) {
        r[a] = xi[a] - xj[a];
        if (S->per[a]) r[a] -= shift_of(r[a], S->L[a]);
        dv[a] = vi[a] - vj[a];
    }
    double dist = sqrt(dot3(r, r));
    if (1.0 - dist > S->max_overlap) S->max_overlap = 1.0 - dist;
    if (dist - 1.0 > S->max_gap) S->max_gap = dist - 1.0;
    for (int a = 0; a < 3; a++) n[a] = r[a] / dist;
    double vn = dot3(dv, n);
    if (!(vn < 0.0)) { S->n_grazing++; return; }     /* not approaching: velocities unchanged */
    S->cnt[i]++; S->cnt[j]++;
    int elastic = S->P.tc_mode == TC_PARTICLE
        ? (t - S->tlast[i] < S->P.tc || t - S->tlast[j] < S->P.tc)
        : tc_recent(S, i, j, t);
    double ee = elastic ? 1.0 : S->P.e;
    double dpm = -0.5 * (1.0 + ee) * vn, dp[3];
    for (int a = 0; a < 3; a++) dp[a] = dpm * n[a];
    double dp2 = dot3(dp, dp);
    double dKi = dot3(vi, dp) + 0.5 * dp2, dKj = -dot3(vj, dp) + 0.5 * dp2;
    for (int a = 0; a < 3; a++) { vi[a] += dp[a]; vj[a] -= dp[a]; }
    pk_sync(S, i); pk_sync(S, j);
    if (!isfinite(vi[0] + vi[1] + vi[2])) fail_nonfinite(S, i, t);
    if (!isfinite(vj[0] + vj[1] + vj[2])) fail_nonfinite(S, j, t);
    S->n_coll++; S->n_pair++; S->n_coll_interval++;
    if (elastic) { S->n_tc++; S->n_tc_interval++; }
    S->tlast[i] = t; S->tlast[j] = t;
    if (S->P.tc_mode == TC_PAIR) { ring_push(S, i, j, t); ring_push(S, j, i, t); }
    if (S->measure) {
        double sig[6], Q[3], h = 0.5 * (dKi - dKj);
        sym6(dp, r, sig);
        for (int a = 0; a < 3; a++) Q[a] = h * r[a];
        double yi = xi[1] + (S->geo == GEO_BOX ? S->yoff[i] : 0.0);
        double loss = 0.25 * (1.0 - ee * ee) * vn * vn;
        meas_contact(S, yi - r[1], yi, sig, Q, yi - 0.5 * r[1], loss);
        if (S->geo == GEO_BOX) { S->M.box_vir += dot3(dp, r); S->M.box_ncoll++; }
    }
}

void collide_base(Sim *S, int i, int b, double t)
{
    advance(S, i, t);
    double *xi = S->x + 3*i, *vi = S->v + 3*i, c[3], r[3], n[3];
    base_centre(S, b, c);
    c[0] += shift_of(xi[0] - c[0], S->L[0]);
    c[2] += shift_of(xi[2] - c[2], S->L[2]);
    for (int a = 0; a < 3; a++) r[a] = xi[a] - c[a];
    double dist = sqrt(dot3(r, r));
    if (1.0 - dist > S->max_overlap) S->max_overlap = 1.0 - dist;
    if (dist - 1.0 > S->max_gap) S->max_gap = dist - 1.0;
    for (int a = 0; a < 3; a++) n[a] = r[a] / dist;
    double vn = dot3(vi, n);
    if (!(vn < 0.0)) { S->n_grazing++; return; }     /* not approaching: velocity unchanged */
    S->cnt[i]++;
    int32_t id = S->N + b;
    int elastic = S->P.tc_mode == TC_PARTICLE ? (t - S->tlast[i] < S->P.tc) : tc_recent(S, i, id, t);
    double ee = elastic ? 1.0 : S->P.e;
    double dpm = -(1.0 + ee) * vn, dp[3];                      /* Eq. 1 */
    for (int a = 0; a < 3; a++) dp[a] = dpm * n[a];
    double dKi = dot3(vi, dp) + 0.5 * dot3(dp, dp);
    for (int a = 0; a < 3; a++) vi[a] += dp[a];
    pk_sync(S, i);
    if (!isfinite(vi[0] + vi[1] + vi[2])) fail_nonfinite(S, i, t);
    S->n_coll++; S->n_base++; S->n_coll_interval++;
    if (elastic) { S->n_tc++; S->n_tc_interval++; }
    S->tlast[i] = t;
    if (S->P.tc_mode == TC_PAIR) ring_push(S, i, id, t);
    if (S->measure) {
        double half[3], sig[6], Q[3];
        for (int a = 0; a < 3; a++) { half[a] = 0.5 * r[a]; Q[a] = dKi * half[a]; }
        sym6(dp, half, sig);
        double loss = 0.5 * (1.0 - ee * ee) * vn * vn;
        meas_contact(S, xi[1] - half[1], xi[1], sig, Q, xi[1] - half[1], loss);
    }
}

/* ---------------- stepping ---------------- */
double sim_next_time(const Sim *S) { return S->hn > 0 ? S->hkey[0] : ED_INF; }

static void after_collision(Sim *S, int i, int j)
{
    compute_cross(S, i);
    if (j >= 0) compute_cross(S, j);
    scan_full(S, i);
    heap_update(S, i);
    if (j >= 0) { scan_full(S, j); heap_update(S, j); }
}

int sim_step(Sim *S, double tlimit)
{
    if (S->hn == 0) { S->t = tlimit; return 0; }
    int i = S->heap[0];
    double tk = S->key[i];
    if (!(tk < tlimit)) { S->t = tlimit; return 0; }
    double t = tk > S->t ? tk : S->t;
    S->t = t;
    S->n_events++;
    if (S->tcross[i] <= S->tcoll[i] && S->nl_on) {    /* leaves its shell */
        nl_move(S, i);
        S->n_cross++;
        nl_leave(S, i);
        scan_nl(S, i, 1);       /* i's known events stand: only its new neighbours are predicted */
        heap_update(S, i);
        if (S->after_event) S->after_event(S, 0, i, -1, S->after_event_ctx);
        return 1;
    }
    if (S->tcross[i] <= S->tcoll[i]) {
        int a = S->caxis[i], d = S->cdir[i];
        cell_remove(S, i);
        S->U[3*i+a] += d;
        if (S->per[a]) S->img[3*i+a] = fdiv(S->U[3*i+a], S->nc[a]);
        cell_insert(S, i);
        S->n_cross++;
        compute_cross(S, i);
        scan_layer(S, i, a, d);
        if (S->geo == GEO_CHUTE && S->U[3*i+1] <= 1) base_scan(S, i);
        heap_update(S, i);
        if (S->after_event) S->after_event(S, 0, i, -1, S->after_event_ctx);
        return 1;
    }
    int p = S->ev_p[(size_t)ED_KEV * i];
    if (p >= 0) {
        if (S->cnt[p] != S->ev_c[(size_t)ED_KEV * i]) {   /* partner changed since prediction */
            S->n_invalid++;
            if (!ev_pop_stale(S, i)) { S->n_rescan++; scan_full(S, i); }
            heap_update(S, i);
            return 1;
        }
        int a = i < p ? i : p, b = i < p ? p : i;
        collide_pair(S, a, b, t);
        after_collision(S, a, b);
        if (S->after_event) S->after_event(S, 1, a, b, S->after_event_ctx);
    } else {
        collide_base(S, i, -1 - p, t);
        after_collision(S, i, -1);
        if (S->after_event) S->after_event(S, 2, i, -1 - p, S->after_event_ctx);
    }
    return 1;
}

void sim_rebuild(Sim *S)
{
    for (int i = 0; i < S->N; i++) {
        advance(S, i, S->t);
        for (int a = 0; a < 3; a++) {
            if (!S->per[a] || S->nl_on) continue;     /* lists: images from the positions below */
            int m = fdiv(S->U[3*i+a], S->nc[a]);
            if (m != 0) {
                S->x[3*i+a] -= m * S->L[a];
                S->U[3*i+a] -= m * S->nc[a];
                if (a == 1) S->yoff[i] += m * S->L[a];
            }
            S->img[3*i+a] = 0;
        }
    }
    if (S->nl_on) {
        /* images into [0, L) from the positions (idempotent, so a resumed run rebuilds exactly
         * as the uninterrupted one did), cells and lists from the synchronised positions */
        for (int i = 0; i < S->N; i++)
            for (int a = 0; a < 3; a++) {
                double *xa = S->x + 3*i + a;
                for (int it = 0; it < 4 && !(*xa >= 0.0 && *xa < S->L[a]); it++) {
                    double m = floor(*xa / S->L[a]);
                    if (m == 0.0) m = *xa < 0.0 ? -1.0 : 1.0;
                    *xa -= m * S->L[a];
                    if (a == 1) S->yoff[i] += m * S->L[a];
                }
                int u = (int)floor(*xa / S->w[a]);
                if (u < 0) u = 0;
                if (u > S->nc[a] - 1) u = S->nc[a] - 1;
                S->U[3*i+a] = u;
                S->img[3*i+a] = 0;
                S->xb[3*i+a] = *xa;
            }
    }
    for (int i = 0; i < S->N; i++) pk_sync(S, i);
    for (int c = 0; c < S->ncell; c++) S->head[c] = -1;
    for (int i = S->N - 1; i >= 0; i--) cell_insert(S, i);
    if (S->nl_on) {
        for (int i = 0; i < S->N; i++) { S->nl_n[i] = 0; nl_setc(S, i); }
        for (int i = 0; i < S->N; i++) nl_scan(S, i, 0);
    }
    S->heap_live = 0;
    for (int i = 0; i < S->N; i++) {
        ev_clear(S, i);
        compute_cross(S, i);
        S->key[i] = S->tcross[i];
    }
    for (int i = 0; i < S->N; i++) { scan_full(S, i); heap_update(S, i); }
    heap_build(S);
    S->heap_live = 1;
}

/* change the inclination at the current time: sync under the old gravity, then rebuild */
void sim_switch_gravity(Sim *S, double theta_deg)
{
    sim_rebuild(S);
    sim_set_gravity(S, theta_deg);
    sim_rebuild(S);
}

void sim_set_gravity(Sim *S, double theta_deg)
{
    double th = theta_deg * M_PI / 180.0;
    S->g[0] = sin(th); S->g[1] = -cos(th); S->g[2] = 0.0;
    S->gravity = 1;
}

double kinetic_energy(const Sim *S, double t, double *Tgran, double mom[3])
{
    double c[3], s[3] = {0, 0, 0}, s2 = 0.0;
    for (int i = 0; i < S->N; i++) {
        sim_vel(S, i, t, c);
        for (int a = 0; a < 3; a++) { s[a] += c[a]; s2 += c[a] * c[a]; }
    }
    double N = S->N;
    if (mom) for (int a = 0; a < 3; a++) mom[a] = s[a];
    if (Tgran) *Tgran = (s2 - dot3(s, s) / N) / (3.0 * N);
    return 0.5 * s2 / N;
}

/* ---------------- initialisation ---------------- */
#define ALLOC(p, n) do { (p) = calloc((size_t)(n) > 0 ? (size_t)(n) : 1, sizeof *(p)); if (!(p)) goto oom; } while (0)

int sim_init(Sim *S, const Params *P, char *err, size_t errlen)
{
    memset(S, 0, sizeof *S);
    S->P = *P;
    S->geo = P->geometry;
    Rng rng;
    rng_seed(&rng, P->seed);
    if (S->geo == GEO_CHUTE) {
        int nx = (int)floor(P->lx / 1.1 + 1e-12), nz = (int)floor(P->lz / 1.1 + 1e-12);
        S->N = nx * nz * P->layers;
        S->nbase = P->lx * P->lz;
        S->per[0] = 1; S->per[1] = 0; S->per[2] = 1;
        S->nc[0] = P->lx; S->nc[2] = P->lz;
        double ytop = P->y_top > 0 ? P->y_top : ceil(2.5 * P->layers);
        int rows = (int)ceil(fmax(ytop, 2.5 * P->layers)) + 2;
        S->nc[1] = rows;
        S->w[0] = S->w[1] = S->w[2] = 1.0;
        S->L[0] = P->lx; S->L[1] = 0.0; S->L[2] = P->lz;
        sim_set_gravity(S, P->theta_start);
    } else {
        S->N = P->n;
        double Lb = cbrt(P->n * M_PI / (6.0 * P->nu));
        int nc = (int)floor(Lb);
        if (nc < 4) { snprintf(err, errlen, "--n %d at --nu %g gives a box of side %.3f < 4", P->n, P->nu, Lb); return -1; }
        for (int a = 0; a < 3; a++) { S->per[a] = 1; S->nc[a] = nc; S->w[a] = Lb / nc; S->L[a] = S->w[a] * nc; }
        S->g[0] = S->g[1] = S->g[2] = 0.0; S->gravity = 0;
        /* neighbour lists: cells of width >= 1 + delta (with a margin), at least 3 per axis;
         * below nu = 0.35 the shell is left so often that cell exits are cheaper */
        double rl = 1.0 + ED_NL_SHELL + 1e-9;
        int ncl = (int)floor(Lb / (rl + 1e-6));
        if (ncl >= 3 && P->nu >= ED_NL_MIN_NU) {
            S->nl_on = 1;
            S->nl_r2 = rl * rl;
            S->nl_h2 = 0.25 * ED_NL_SHELL * ED_NL_SHELL;
            for (int a = 0; a < 3; a++) { S->nc[a] = ncl; S->w[a] = S->L[a] / ncl; }   /* L as without lists */
        }
    }
    S->ncell = S->nc[0] * S->nc[1] * S->nc[2];
    int N = S->N;
    ALLOC(S->x, 3*N); ALLOC(S->v, 3*N); ALLOC(S->t0, N); ALLOC(S->U, 3*N);
    ALLOC(S->cell, N); ALLOC(S->head, S->ncell); ALLOC(S->nbr, (size_t)27 * S->ncell); ALLOC(S->nbw, (size_t)81 * S->ncell); ALLOC(S->img, 3*N); ALLOC(S->next, N); ALLOC(S->prev, N); ALLOC(S->yoff, N);
    ALLOC(S->tcoll, N); ALLOC(S->tcross, N); ALLOC(S->hor, N); ALLOC(S->ev_t, (size_t)ED_KEV * N);
    ALLOC(S->ev_p, (size_t)ED_KEV * N); ALLOC(S->ev_c, (size_t)ED_KEV * N); ALLOC(S->ev_n, N); ALLOC(S->cnt, N);
    ALLOC(S->caxis, N); ALLOC(S->cdir, N); ALLOC(S->heap, N); ALLOC(S->hpos, N); ALLOC(S->key, N); ALLOC(S->hkey, N);
    ALLOC(S->tlast, N); ALLOC(S->ring_p, (size_t)ED_RING * N); ALLOC(S->ring_t, (size_t)ED_RING * N);
    ALLOC(S->ring_h, N);
    S->pk = aligned_alloc(64, (size_t)64 * (N > 0 ? N : 1));
    if (!S->pk) goto oom;
    memset(S->pk, 0, (size_t)64 * (N > 0 ? N : 1));
    if (S->nl_on) { ALLOC(S->xb, 3*N); ALLOC(S->nl, (size_t)4 * ED_NLMAX * N); ALLOC(S->nl_n, N); ALLOC(S->nl_mark, N); ALLOC(S->xc, 4*N); }
    for (int i = 0; i < N; i++) S->tlast[i] = -ED_INF;
    for (size_t k = 0; k < (size_t)ED_RING * N; k++) { S->ring_p[k] = NONE; S->ring_t[k] = -ED_INF; }
    if (S->geo == GEO_CHUTE) {
        int nx = (int)floor(P->lx / 1.1 + 1e-12), nz = (int)floor(P->lz / 1.1 + 1e-12);
        for (int j = 0; j < P->layers; j++)
            for (int ii = 0; ii < nx; ii++)
                for (int l = 0; l < nz; l++) {
                    int i = (j * nx + ii) * nz + l;
                    S->x[3*i] = 0.55 + 1.1 * ii; S->x[3*i+1] = 1.6 + 1.1 * j; S->x[3*i+2] = 0.55 + 1.1 * l;
                }
        for (int i = 0; i < N; i++) for (int a = 0; a < 3; a++) S->v[3*i+a] = rng_normal(&rng);
    } else {
        double Lb = S->L[0];
        if (P->nu <= 0.25) {                 /* random sequential insertion */
            for (int i = 0; i < N; i++) {
                for (int att = 0;; att++) {
                    if (att > 100000) { snprintf(err, errlen, "could not place particle %d at --nu %g", i, P->nu); return -1; }
                    double p[3] = { rng_uniform(&rng) * Lb, rng_uniform(&rng) * Lb, rng_uniform(&rng) * Lb };
                    int ok = 1;
                    for (int k = 0; k < i && ok; k++) {
                        double d2 = 0;
                        for (int a = 0; a < 3; a++) { double d = p[a] - S->x[3*k+a]; d -= shift_of(d, Lb); d2 += d * d; }
                        if (d2 < 1.0 + 1e-9) ok = 0;
                    }
                    if (ok) { for (int a = 0; a < 3; a++) S->x[3*i+a] = p[a]; break; }
                }
            }
        } else {                             /* fcc lattice, left to melt */
            int k = (int)ceil(cbrt(N / 4.0) - 1e-9);
            while (4 * k * k * k < N) k++;
            double a0 = Lb / k;
            if (a0 / sqrt(2.0) < 1.0 + 1e-9) { snprintf(err, errlen, "--nu %g too dense for an fcc start with --n %d", P->nu, N); return -1; }
            static const double bas[4][3] = { {0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5} };
            int i = 0;
            for (int cx = 0; cx < k && i < N; cx++)
                for (int cy = 0; cy < k && i < N; cy++)
                    for (int cz = 0; cz < k && i < N; cz++)
                        for (int b = 0; b < 4 && i < N; b++, i++) {
                            S->x[3*i] = (cx + bas[b][0] + 0.25) * a0;
                            S->x[3*i+1] = (cy + bas[b][1] + 0.25) * a0;
                            S->x[3*i+2] = (cz + bas[b][2] + 0.25) * a0;
                        }
        }
        double m[3] = {0, 0, 0}, s2 = 0;
        for (int i = 0; i < N; i++) for (int a = 0; a < 3; a++) { S->v[3*i+a] = rng_normal(&rng); m[a] += S->v[3*i+a]; }
        for (int i = 0; i < N; i++) for (int a = 0; a < 3; a++) { S->v[3*i+a] -= m[a] / N; s2 += S->v[3*i+a] * S->v[3*i+a]; }
        double sc = sqrt(3.0 * N / s2);
        for (int i = 0; i < N; i++) for (int a = 0; a < 3; a++) S->v[3*i+a] *= sc;
    }
    S->t = 0.0;
    build_nbr(S);
    for (int i = 0; i < N; i++) { S->t0[i] = 0.0; cell_coord_init(S, i); }
    meas_init(&S->M, S);
    if (!S->M.acc) goto oom;
    sim_rebuild(S);
    return 0;
oom:
    snprintf(err, errlen, "out of memory");
    return -1;
}

void sim_free(Sim *S)
{
    free(S->x); free(S->v); free(S->t0); free(S->U); free(S->cell); free(S->head); free(S->nbr); free(S->nbw); free(S->img); free(S->next);
    free(S->prev); free(S->yoff); free(S->tcoll); free(S->tcross); free(S->hor); free(S->ev_t); free(S->ev_p); free(S->ev_c); free(S->ev_n);
    free(S->cnt); free(S->caxis); free(S->cdir); free(S->heap); free(S->hpos); free(S->key); free(S->hkey);
    free(S->tlast); free(S->ring_p); free(S->ring_t); free(S->ring_h); free(S->xb); free(S->nl); free(S->nl_n); free(S->nl_mark); free(S->xc); free(S->pk);
    meas_free(&S->M);
    memset(S, 0, sizeof *S);
}
