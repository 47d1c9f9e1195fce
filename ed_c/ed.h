/* edchute: event-driven hard-sphere chute / box (see docs/data-format.md and --help).
 * Units m = d = g = 1; x flow, y normal to the base, z neutral. */
#ifndef ED_H
#define ED_H
#include <stdint.h>
#include <stddef.h>
#include <math.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif
#define ED_VERSION "edchute 1.0"
#define ED_INF ((double)INFINITY)
#define ED_KEV 4           /* collisions remembered per particle */
#define ED_RING 8          /* recent partners remembered per particle (tc-mode pair) */
#ifndef ED_NL_SHELL
#define ED_NL_SHELL 0.35   /* box: neighbour-list shell delta (lists hold pairs within 1 + delta) */
#endif
#ifndef ED_NL_MIN_NU
#define ED_NL_MIN_NU 0.35  /* box: neighbour lists from this packing fraction up, cell exits below */
#endif
#ifndef ED_NLMAX
#define ED_NLMAX 96        /* list capacity: listed k are within 1 + 2 delta (+1e-9) now, so their
                              disjoint radius-1/2 balls fit in radius 2.2: at most 84 for delta 0.35 */
#endif

enum { GEO_CHUTE = 0, GEO_BOX = 1 };
enum { TC_PARTICLE = 0, TC_PAIR = 1 };
enum { EXIT_OK = 0, EXIT_BADINPUT = 2, EXIT_COLLAPSE = 3, EXIT_FAILURE_RUN = 4, EXIT_SIGNAL = 5 };

typedef struct Params {
    char out[4096];
    int overwrite, resume, quiet;
    double theta, theta_start, t_start, e;
    int layers, lx, lz;
    uint64_t seed;
    double t_avg_start, t_end, dt_series, dt_sample;
    int n_blocks;
    double y_top;              /* <= 0: default ceil(2.5*layers) */
    double tc;
    int tc_mode;
    int geometry;
    int n;
    double nu;
    double checkpoint_every;
    double collapse_rate;      /* events per particle per unit time that count as collapse */
    double max_tc_fraction;    /* forced-elastic share of collisions that counts as collapse */
} Params;

void params_default(Params *P);

/* ---- pure event-time kernels (roots.c) ---- */
/* time until |r + v t| = 1 for an approaching pair, 0 if overlapped and approaching, INF if none.
 * |r + v t|^2 = 1:  a t^2 + 2 b t + c = 0, a = v.v, b = r.v, c = r.r - 1; approaching only
 * (b < 0); smaller root in the cancellation-free form c / (-b + sqrt(b^2 - ac)). */
static inline double pair_tau(const double r[3], const double v[3])
{
    double b = r[0] * v[0] + r[1] * v[1] + r[2] * v[2];
    if (b >= 0.0) return ED_INF;
    double c = r[0] * r[0] + r[1] * r[1] + r[2] * r[2] - 1.0;
    if (c <= 0.0) return 0.0;                 /* overlapped (or touching) and approaching */
    double a = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    double disc = b * b - a * c;
    if (disc <= 0.0) return ED_INF;           /* misses (grazing within round-off) */
    return c / (-b + sqrt(disc));
}
/* earliest t in [0, T] with |r + v t + g t^2/2| <= 1 entered from outside (or 0 if overlapped and
 * approaching); INF if none in [0, T].  The returned value does not depend on T. */
double base_tau(const double r[3], const double v[3], const double g[3], double T);
/* first time > tnow at which p + v t + a t^2/2 leaves [lo, hi] (lo may be -INF, hi +INF) */
double exit_tau(double p, double v, double a, double lo, double hi, double tnow, int *dir);

/* ---- measurement accumulators ---- */
enum { A_CNT, A_VOL, A_C, A_CC = A_C + 3, A_C2C = A_CC + 6, A_SIG = A_C2C + 3, A_Q = A_SIG + 6,
       A_GAM = A_Q + 3, A_K = A_GAM + 1 };

typedef struct Meas {
    int nf;                    /* fine strips (dy = 0.1) */
    double dy, y_top, area;    /* area = lx*lz (box: L*L) */
    int nb;
    double block_len;
    int64_t K;                 /* number of samples in the averaging window */
    double *acc;               /* [nb][nf][A_K] */
    int64_t *nsamp;            /* [nb] */
    /* box-mode scalars over the window */
    double box_kin, box_vir, box_T;
    int64_t box_ns, box_ncoll;
    int64_t n_seen, n_above;   /* sphere samples, and those with centre at or above y_top */
} Meas;

typedef struct Sim {
    Params P;
    int N, nbase;
    int geo;
    double L[3];
    int per[3];
    int nc[3];
    double w[3];
    int ncell;
    double g[3];
    int gravity;               /* any g != 0 */
    int switched;              /* gravity switched to theta */
    double t;                  /* current time */
    /* particles */
    double *x, *v, *t0;        /* state at t0 (x unwrapped within epoch) */
    double *pk;                /* copy of (x, v, t0) packed 8 doubles per particle, read by the pair
                                  scans (one cache line each); kept in step by advance, the
                                  collision rules and sim_rebuild */
    int32_t *U;                /* unwrapped cell coordinates [3N] */
    int32_t *cell, *head, *next, *prev;
    int32_t *nbr;              /* 27 neighbour cells per cell (-1 padded) */
    int8_t *nbw;               /* their periodic wraps (-1, 0, 1) per axis */
    int32_t *img;              /* periodic image of each sphere's cell: floor(U / nc) [3N] */
    double *yoff;              /* box: accumulated y image offset (unwrapped y = x[1] + yoff) */
    /* box: per-sphere neighbour lists.  Sphere i is listed with every k whose list-build
     * positions xb are within 1 + delta (nearest image, integer offsets stored); the cells hold
     * the build positions (width >= 1 + delta) and are used only to build lists.  A sphere's
     * "cell exit" (tcross) is then the time it leaves the ball of radius delta/2 around xb,
     * where its list is rebuilt: two spheres not listed cannot touch before one of them leaves. */
    int nl_on;
    double nl_r2, nl_h2;       /* (1 + delta)^2 (with a margin), (delta/2)^2 */
    double *xb;                /* [3N] */
    double *xc;                /* [4N]: xb - img * L (into the primary box), for the list scans */
    int32_t *nl;               /* [N][ED_NLMAX][4]: partner, image offsets (shift = n * L) */
    int32_t *nl_n;             /* [N] */
    uint32_t *nl_mark, nl_stamp;   /* marks i's old neighbours while its list is rebuilt */
    /* events */
    /* per particle: its ED_KEV earliest known collisions, sorted (partner >= 0 flowing, < 0 base
     * -1-b), with the partner's collision counter at prediction; events at or after hor[i] are
     * not known; tcoll[i] = earliest known (INF if none) */
    double *tcoll, *tcross, *ev_t, *hor;
    int32_t *ev_p;
    uint32_t *ev_c, *cnt;
    uint8_t *ev_n;
    int8_t *caxis, *cdir;
    /* heap */
    int32_t *heap, *hpos;
    double *key, *hkey;
    int hn, heap_live;
    /* TC */
    double *tlast;
    int32_t *ring_p;
    double *ring_t;
    uint8_t *ring_h;
    /* stats */
    uint64_t n_events, n_coll, n_pair, n_base, n_cross, n_tc, n_invalid, n_rescan, n_ring_overflow, n_grazing;
    uint64_t n_coll_interval, n_tc_interval;
    double max_overlap;        /* largest 1 - distance seen at a collision */
    double max_gap;            /* largest distance - 1 seen at a collision */
    Meas M;
    int measure;               /* accumulate contact quantities (inside window) */
    /* testing hook, called after every event: type 0 cell crossing (j = -1), 1 pair (i < j),
     * 2 base (j = base index) */
    void (*after_event)(struct Sim *, int type, int i, int j, void *);
    void *after_event_ctx;
} Sim;

/* sim.c */
int  sim_init(Sim *S, const Params *P, char *err, size_t errlen);
void sim_free(Sim *S);
void sim_pos(const Sim *S, int i, double t, double out[3]);
void sim_vel(const Sim *S, int i, double t, double out[3]);
void sim_rebuild(Sim *S);            /* sync all to S->t, normalise images, rebuild cells+events */
void sim_set_gravity(Sim *S, double theta_deg);     /* initial gravity only */
void sim_switch_gravity(Sim *S, double theta_deg);  /* mid-run: sync, set, rebuild */
/* advance to the next particle event if it is before tlimit; returns 1 if an event was done,
 * 0 if the next event is at/after tlimit (S->t is then set to tlimit) */
int  sim_step(Sim *S, double tlimit);
double sim_next_time(const Sim *S);
double pair_event_time(const Sim *S, int i, int k, const double shift[3]);
double base_event_time(const Sim *S, int i, double bx, double bz, double T);
void collide_pair(Sim *S, int i, int j, double t);
void collide_base(Sim *S, int i, int b, double t);
double shift_of(double dx, double L);
void base_centre(const Sim *S, int b, double c[3]);
double kinetic_energy(const Sim *S, double t, double *Tgran, double mom[3]);
void meas_init(Meas *M, const Sim *S);
void meas_free(Meas *M);
void meas_sample(Sim *S, int64_t k);
void meas_contact(Sim *S, double ya, double yb, const double sig[6], const double Q[3],
                  double yc, double gam);
/* profile arrays for one resolution (coarse = group of `group` fine strips) */
typedef struct Prof {
    int ny, nb;
    double dy;
    double *y;
    /* block values [nb][ny][comp] */
    double *n, *nu, *v, *T, *ss, *sc, *sg, *P, *txy, *qs, *qc, *q, *qy, *gam;
} Prof;
void prof_compute(const Sim *S, int group, int nb_done, Prof *R);
void prof_free(Prof *R);

/* rng */
typedef struct { uint64_t s[4]; } Rng;
void rng_seed(Rng *r, uint64_t seed);
double rng_uniform(Rng *r);
double rng_normal(Rng *r);

#endif
