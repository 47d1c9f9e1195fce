#define _POSIX_C_SOURCE 200809L
/* The command line of edchute (options.h). */
#include "options.h"
#include "fatal.h"
#include "sim.h"
#include "cells.h"
#include "steady.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <errno.h>
#include <getopt.h>

static const char HELP[] =
"usage: edchute --out FILE [options]\n"
"Event-driven simulation of smooth inelastic hard spheres (m = d = g = 1) flowing down a bumpy\n"
"periodic chute (Tripathi & Khakhar, PRE 81, 041307), or an elastic/inelastic periodic box.\n"
"Times in sqrt(d/g), lengths in d, angles in degrees. Writes one HDF5 profile file\n"
"(docs/data-format.md section 3), incrementally; a checkpoint FILE.ckpt allows --resume.\n"
"\n"
"  --out FILE              output HDF5 file (required)\n"
"  --overwrite             replace an existing --out\n"
"  --resume                continue a killed run from FILE.ckpt (other options may be omitted;\n"
"                          given ones must match the checkpoint); if a kill during a write left\n"
"                          rows unreadable, the run starts again with the checkpoint's options\n"
"  --geometry chute|box    chute (default): base of lx*lz fixed spheres, gravity; box: cubic\n"
"                          periodic box, no gravity, no base (for verification)\n"
"  --theta DEG             inclination after --t-start [14.5], 0 <= theta < 90\n"
"  --theta-start DEG       inclination during the spin-up [30]\n"
"  --spin-up-ke KE         end the spin-up at the first /timeseries row with KE per sphere >= KE\n"
"                          (m g d) [50]; 0: on the clock --t-start only.  The default energetic\n"
"                          start approaches the steady state from above; the dense start of the\n"
"                          other basin is --spin-up-ke 0 --t-start 10 (docs/data-format.md 4.1)\n"
"  --t-start T             end the spin-up at T at the latest [100]\n"
"  --init FILE             start from FILE's /final_state (hard or soft run, soft profile file;\n"
"                          same lx, lz, spheres) at t = 0 and --theta, no spin-up; overlapping\n"
"                          spheres are pushed apart first (docs 4.2)\n"
"  --e E                   normal restitution coefficient, pairs and base, 0 < e <= 1 [0.9]\n"
"  --layers N              layers of the initial cubic lattice (side 1.1) [12]\n"
"  --lx N, --lz N          periodic cell in x and z, integers >= 4 [10, 10]\n"
"  --seed N                seed of the initial Gaussian velocities (xoshiro256**) [1]\n"
"  --t-avg-start T         start of the averaging window [100]\n"
"  --t-end T               end of the run and of the averaging window [600]\n"
"  --dt-series T           interval of /timeseries rows [0.5]\n"
"  --dt-sample T           interval of streaming samples and /diffusion frames [0.1]\n"
"  --n-blocks N            time blocks of the averaging window for error bars, >= 2 [5]\n"
"  --until-steady          open the averaging window when the steady criterion (docs 4.3) first\n"
"                          holds, average --n-blocks blocks of --block-length, then stop;\n"
"                          excludes --t-avg-start and --t-end\n"
"  --t-max T               until-steady: end of the run if the criterion never holds [3000]\n"
"  --block-length T        until-steady: length of a time block [100] (the paper: 5 x 100)\n"
"  --steady-window W       the criterion's window (two halves of five sub-blocks) [200]\n"
"  --steady-tol R          largest relative drift across half a window still steady [0.05]\n"
"  --steady-z Z            largest drift in block errors still steady [3]\n"
"  --hold T                after a steady averaging window, run on for T and record whether the\n"
"                          state held: a collapse, a frozen flow or a runaway (accelerating above\n"
"                          twice the window's KE) in that time makes it metastable, with its\n"
"                          lifetime from the window's end (docs 4.4); the profiles stay the\n"
"                          window's; 0: no hold [2000 with --until-steady, else 0]\n"
"  --y-top Y               top of the profile strips, integer (d) [ceil(2.5*layers)]\n"
"  --tc T                  TC model duration t_c [1e-5]; 0 disables it\n"
"  --tc-mode particle|pair particle (Luding-McNamara, default): a collision is elastic if either\n"
"                          partner collided less than t_c ago; pair: if the same pair did\n"
"  --n N                   box: number of spheres [1372]\n"
"  --nu NU                 box: solids fraction, 0 < nu < 0.7 [0.3]; random insertion for\n"
"                          nu <= 0.25, above as --box-start; Maxwellian velocities at T = 1\n"
"  --box-start fluid|fcc   box above nu = 0.25: fluid (default: random centres pushed apart, a\n"
"                          fluid also above freezing, nu 0.494) or fcc (a lattice, which melts\n"
"                          below nu ~ 0.49 and stays a crystal at 0.5)\n"
"  --checkpoint-every T    checkpoint and file flush interval in simulated time [10]\n"
"  --check-overlaps-every T  a full sweep of all pairs (and the base) for overlaps every T;\n"
"                          the largest is recorded (max_overlap_sweep) [0: none]\n"
"  --collapse-rate R       stop as inelastic collapse when events per particle per unit time\n"
"                          exceed R over a window of 2^20 events [1e5], or after 10^5\n"
"                          consecutive events less than 1e-14 apart\n"
"  --max-tc-fraction F     also stop as collapse when more than F of the collisions in such a\n"
"                          window are forced elastic by the TC model [0.5]\n"
"  --quiet                 no progress lines on stderr\n"
"  --progress-every S      wall seconds between progress lines [1]; 0: one every 65536 events\n"
"  --kill-at T             for testing --resume: the program kills itself (SIGKILL, as a crash or a\n"
"                          batch system would) at the first /timeseries row at or after time T,\n"
"                          before that row is written (docs/data-format.md section 2); not kept in\n"
"                          the checkpoint, so the resumed run goes on\n"
"  --pair-kernel K         the pair-time kernel: scalar, avx2 (builds with AVX2) or vec8 (8 lanes);\n"
"                          all give bit-identical results [the one the build chose, --build-info]\n"
"  --build-info            the compiler, its flags, the vector path and the pair-time kernel of\n"
"                          this binary, one line\n"
"  --help                  this text\n"
"Every run evaluates the steady criterion after the spin-up and records its verdict (steady,\n"
"stopping, accelerating, collapsed, not_steady) in the file, and the held verdict (the same, or\n"
"metastable for a steady window whose state failed in the hold).\n"
"Exit status: 0 done (a metastable state too: file complete), 2 bad input, 3 inelastic\n"
"collapse, a frozen flow (until-steady) or a runaway (accelerating above twice the KE at the\n"
"switch; fixed window too) before the window ended (file valid, complete = 0, no checkpoint\n"
"left), 4 run failure (a failed health check: file valid, one line on stderr), 5 stopped by a\n"
"signal (file valid up to the last checkpoint; --resume continues).\n";

void options_help(void) { fputs(HELP, stdout); }

static double parse_d(const char *opt, const char *s)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s || *end || errno || !isfinite(v)) die(EXIT_BADINPUT, "--%s expects a number, got '%s'", opt, s);
    return v;
}
static long long parse_i(const char *opt, const char *s, long long lo, long long hi)
{
    char *end;
    errno = 0;
    long long v = strtoll(s, &end, 10);
    if (end == s || *end || errno) die(EXIT_BADINPUT, "--%s expects an integer, got '%s'", opt, s);
    if (v < lo || v > hi) die(EXIT_BADINPUT, "--%s must be in [%lld, %lld], got %lld", opt, lo, hi, v);
    return v;
}

/* Every option once: its name, id, how its value is stored and where, whether --resume checks it
 * against the checkpoint, and the range of its value (int: at parsing; double: options_validate,
 * which also sees a checkpoint's values).  getopt's table, the parsing, the ranges and the resume
 * check all read this table, so an option added here is parsed, checked and resumed alike. */
enum { V_ACTION,   /* no value, options_parse returns (--help, --build-info) */
       V_FLAG,     /* no value, the int field becomes 1 */
       V_DOUBLE, V_INT, V_U64,
       V_CHOICE,   /* the int field becomes 0 or 1: choice[0] or choice[1] */
       V_OWN };    /* a value options_parse stores itself (strings, Options fields) */
enum { R_LO_OPEN = 1, R_HI_OPEN = 2 };   /* a double's range: which ends are excluded */
typedef struct {
    const char *name;
    int id, kind;
    size_t off, size;      /* the Params field (size 0: none) */
    int resumed;           /* --resume: given, it must equal the checkpoint's */
    double lo, hi;         /* the range (int: inclusive; double: with open) */
    int open;
    const char *choice[2];
} OptSpec;
#define FIELD(f) offsetof(Params, f), sizeof ((Params *)0)->f
#define NOFIELD 0, 0
#define ANY -INFINITY, INFINITY, 0
static const OptSpec OPTS[] = {
    {"out", O_OUT, V_OWN, NOFIELD, 0, ANY, {0}},
    {"overwrite", O_OVERWRITE, V_FLAG, FIELD(overwrite), 0, ANY, {0}},
    {"theta", O_THETA, V_DOUBLE, FIELD(theta), 1, 0.0, 90.0, R_HI_OPEN, {0}},
    {"theta-start", O_THETA_START, V_DOUBLE, FIELD(theta_start), 1, 0.0, 90.0, R_HI_OPEN, {0}},
    {"t-start", O_T_START, V_DOUBLE, FIELD(t_start), 1, 0.0, INFINITY, 0, {0}},
    {"e", O_E, V_DOUBLE, FIELD(e), 1, 0.0, 1.0, R_LO_OPEN, {0}},
    {"layers", O_LAYERS, V_INT, FIELD(layers), 1, 1, 1000, 0, {0}},
    {"lx", O_LX, V_INT, FIELD(lx), 1, 4, 1000, 0, {0}},
    {"lz", O_LZ, V_INT, FIELD(lz), 1, 4, 1000, 0, {0}},
    {"seed", O_SEED, V_U64, FIELD(seed), 1, ANY, {0}},
    {"t-avg-start", O_T_AVG, V_DOUBLE, FIELD(t_avg_start), 1, ANY, {0}},
    {"t-end", O_T_END, V_DOUBLE, FIELD(t_end), 1, ANY, {0}},
    {"dt-series", O_DT_SERIES, V_DOUBLE, FIELD(dt_series), 1, 0.0, INFINITY, R_LO_OPEN, {0}},
    {"dt-sample", O_DT_SAMPLE, V_DOUBLE, FIELD(dt_sample), 1, 0.0, INFINITY, R_LO_OPEN, {0}},
    {"n-blocks", O_NBLOCKS, V_INT, FIELD(n_blocks), 1, 2, 10000, 0, {0}},
    {"y-top", O_YTOP, V_DOUBLE, FIELD(y_top), 1, ANY, {0}},
    {"tc", O_TC, V_DOUBLE, FIELD(tc), 1, 0.0, INFINITY, 0, {0}},
    {"tc-mode", O_TC_MODE, V_CHOICE, FIELD(tc_mode), 1, ANY, {"particle", "pair"}},       /* TC_* */
    {"geometry", O_GEOM, V_CHOICE, FIELD(geometry), 1, ANY, {"chute", "box"}},           /* GEO_* */
    {"n", O_N, V_INT, FIELD(n), 1, 2, 10000000, 0, {0}},
    {"nu", O_NU, V_DOUBLE, FIELD(nu), 1, ANY, {0}},            /* box only: options_validate */
    {"checkpoint-every", O_CKPT, V_DOUBLE, FIELD(checkpoint_every), 1, 0.0, INFINITY, R_LO_OPEN, {0}},
    {"collapse-rate", O_COLLAPSE, V_DOUBLE, FIELD(collapse_rate), 1, 0.0, INFINITY, R_LO_OPEN, {0}},
    {"max-tc-fraction", O_MAXTC, V_DOUBLE, FIELD(max_tc_fraction), 1, 0.0, 1.0, R_LO_OPEN, {0}},
    {"resume", O_RESUME, V_FLAG, FIELD(resume), 0, ANY, {0}},
    {"quiet", O_QUIET, V_FLAG, FIELD(quiet), 0, ANY, {0}},
    {"help", O_HELP, V_ACTION, NOFIELD, 0, ANY, {0}},
    {"spin-up-ke", O_SPINKE, V_DOUBLE, FIELD(spin_up_ke), 1, 0.0, INFINITY, 0, {0}},
    {"init", O_INIT, V_OWN, NOFIELD, 0, ANY, {0}},            /* resume: options_check_resume */
    {"until-steady", O_UNTIL, V_FLAG, FIELD(until_steady), 1, ANY, {0}},
    {"t-max", O_TMAX, V_DOUBLE, FIELD(t_max), 1, ANY, {0}},
    {"block-length", O_BLOCK, V_DOUBLE, FIELD(block_length), 1, 0.0, INFINITY, R_LO_OPEN, {0}},
    {"steady-window", O_SWIN, V_DOUBLE, FIELD(steady_window), 1, 0.0, INFINITY, R_LO_OPEN, {0}},
    {"steady-tol", O_STOL, V_DOUBLE, FIELD(steady_tol), 1, 0.0, INFINITY, R_LO_OPEN, {0}},
    {"steady-z", O_SZ, V_DOUBLE, FIELD(steady_z), 1, 0.0, INFINITY, R_LO_OPEN, {0}},
    {"box-start", O_BOXSTART, V_CHOICE, FIELD(box_start), 1, ANY, {"fluid", "fcc"}},     /* BOX_* */
    {"check-overlaps-every", O_OVL, V_DOUBLE, FIELD(check_overlaps_every), 1, 0.0, INFINITY, 0, {0}},
    {"build-info", O_BUILD_INFO, V_ACTION, NOFIELD, 0, ANY, {0}},
    {"pair-kernel", O_PKERN, V_OWN, NOFIELD, 0, ANY, {0}},
    {"hold", O_HOLD, V_DOUBLE, FIELD(hold), 1, 0.0, INFINITY, 0, {0}},
    {"progress-every", O_PROGRESS, V_OWN, NOFIELD, 0, ANY, {0}},
    {"kill-at", O_KILL_AT, V_OWN, NOFIELD, 0, ANY, {0}},
};
#undef ANY
#undef NOFIELD
#undef FIELD
enum { N_OPTS = sizeof OPTS / sizeof OPTS[0] };

/* the option's field in P */
static void *field(Params *P, const OptSpec *o) { return (char *)P + o->off; }
static const void *cfield(const Params *P, const OptSpec *o) { return (const char *)P + o->off; }

/* a double outside its range: "--e must be in (0, 1], got 2" or "--hold must be >= 0, got -1" */
static void check_range(const OptSpec *o, double v)
{
    int lo_open = o->open & R_LO_OPEN, hi_open = o->open & R_HI_OPEN;
    if ((lo_open ? v > o->lo : v >= o->lo) && (hi_open ? v < o->hi : v <= o->hi)) return;
    if (isinf(o->hi))
        die(EXIT_BADINPUT, "--%s must be %s %g, got %g", o->name, lo_open ? ">" : ">=", o->lo, v);
    die(EXIT_BADINPUT, "--%s must be in %c%g, %g%c, got %g", o->name, lo_open ? '(' : '[', o->lo, o->hi,
        hi_open ? ')' : ']', v);
}

/* the value of a V_FLAG ... V_CHOICE option into its field */
static void store(const OptSpec *o, const char *arg, Params *P)
{
    void *f = field(P, o);
    switch (o->kind) {
    case V_FLAG: *(int *)f = 1; break;
    case V_DOUBLE: *(double *)f = parse_d(o->name, arg); break;
    case V_INT: *(int *)f = (int)parse_i(o->name, arg, (long long)o->lo, (long long)o->hi); break;
    case V_U64: *(uint64_t *)f = (uint64_t)parse_i(o->name, arg, 0, INT64_MAX); break;
    case V_CHOICE:
        if (!strcmp(arg, o->choice[0])) *(int *)f = 0;
        else if (!strcmp(arg, o->choice[1])) *(int *)f = 1;
        else die(EXIT_BADINPUT, "--%s must be %s or %s, got '%s'", o->name, o->choice[0], o->choice[1], arg);
        break;
    default: break;
    }
}

void options_validate(const Params *P)
{
    if (!P->out[0]) die(EXIT_BADINPUT, "--out FILE is required");
    for (int k = 0; k < N_OPTS; k++)
        if (OPTS[k].kind == V_DOUBLE && (isfinite(OPTS[k].lo) || isfinite(OPTS[k].hi)))
            check_range(&OPTS[k], *(const double *)cfield(P, &OPTS[k]));
    if (P->geometry == GEO_CHUTE && steady_rows_per_sub(P->steady_window, P->dt_series) == 0)
        die(EXIT_BADINPUT, "--steady-window %g holds fewer than 20 rows of --dt-series %g", P->steady_window, P->dt_series);
    if (P->until_steady) {
        if (P->geometry != GEO_CHUTE) die(EXIT_BADINPUT, "--until-steady needs the chute geometry");
        if (!(P->t_max > (P->init[0] ? 0.0 : P->t_start))) die(EXIT_BADINPUT, "--t-max %g must be after the spin-up (--t-start %g)", P->t_max, P->t_start);
        if (P->t_max / P->dt_series > 5e7) die(EXIT_BADINPUT, "--dt-series %g gives too many rows", P->dt_series);
    }
    if (P->hold > 0.0 && P->geometry != GEO_CHUTE) die(EXIT_BADINPUT, "--hold needs the chute geometry");
    if ((P->until_steady ? P->t_max + P->n_blocks * P->block_length : P->t_end) + P->hold > 5e7 * P->dt_series) die(EXIT_BADINPUT, "--hold %g gives too many rows of --dt-series %g", P->hold, P->dt_series);
    if (!(P->t_avg_start >= (P->geometry == GEO_CHUTE && !P->until_steady && !P->init[0] ? P->t_start : 0.0))) die(EXIT_BADINPUT, "times out of order: need t_start <= t_avg_start < t_end (t_start=%g, t_avg_start=%g)", P->t_start, P->t_avg_start);
    if (!(P->t_end > P->t_avg_start)) die(EXIT_BADINPUT, "times out of order: need t_start <= t_avg_start < t_end (t_avg_start=%g, t_end=%g)", P->t_avg_start, P->t_end);
    if (P->n_blocks < 2) die(EXIT_BADINPUT, "--n-blocks must be >= 2, got %d", P->n_blocks);
    double K = floor((P->t_end - P->t_avg_start) / P->dt_sample + 1e-9);
    if (K < P->n_blocks) die(EXIT_BADINPUT, "the averaging window holds %g samples of --dt-sample %g, fewer than --n-blocks %d", K, P->dt_sample, P->n_blocks);
    if (K > 5e7) die(EXIT_BADINPUT, "--dt-sample %g gives %g samples, too many", P->dt_sample, K);
    if (P->t_end / P->dt_series > 5e7) die(EXIT_BADINPUT, "--dt-series %g gives too many rows", P->dt_series);
    if (P->check_overlaps_every > 0.0 && (P->until_steady ? P->t_max : P->t_end) / P->check_overlaps_every > 1e7) die(EXIT_BADINPUT, "--check-overlaps-every %g gives too many sweeps", P->check_overlaps_every);
    if (P->geometry == GEO_CHUTE) {
        if (P->y_top != 0.0 && !(P->y_top >= 1.0 && P->y_top == floor(P->y_top) && P->y_top <= 100000))
            die(EXIT_BADINPUT, "--y-top must be a positive integer, got %g", P->y_top);
    } else {
        if (!(P->nu > 0.0 && P->nu < 0.7)) die(EXIT_BADINPUT, "--nu must be in (0, 0.7), got %g", P->nu);
    }
}

int options_parse(int argc, char **argv, Options *O)
{
    Params *P = &O->P;
    int *given = O->given;
    params_default(P);
    memset(O->given, 0, sizeof O->given);
    O->pair_kernel = 0;
    O->progress_every = 1.0;
    O->kill_at = INFINITY;
    struct option opts[N_OPTS + 1];
    for (int k = 0; k < N_OPTS; k++) {
        int no_value = OPTS[k].kind == V_ACTION || OPTS[k].kind == V_FLAG;
        opts[k] = (struct option){OPTS[k].name, no_value ? no_argument : required_argument, 0, OPTS[k].id};
    }
    opts[N_OPTS] = (struct option){0, 0, 0, 0};
    opterr = 0;
    int c, li;
    while ((c = getopt_long(argc, argv, "", opts, &li)) != -1) {
        if (c == '?' || c == ':') {
            const char *o = argv[optind - 1];
            if (optopt) die(EXIT_BADINPUT, "option %s needs a value or is unknown (see --help)", o);
            die(EXIT_BADINPUT, "unknown option %s (see --help)", o);
        }
        given[c] = 1;
        store(&OPTS[li], optarg, P);
        switch (c) {
        case O_OUT:
            if (strlen(optarg) >= sizeof P->out - 16) die(EXIT_BADINPUT, "--out path too long");
            snprintf(P->out, sizeof P->out, "%s", optarg); break;
        case O_YTOP: if (P->y_top <= 0) die(EXIT_BADINPUT, "--y-top must be a positive integer, got %s", optarg); break;
        case O_HELP: return OPTIONS_HELP;
        case O_BUILD_INFO: return OPTIONS_BUILD_INFO;
        case O_INIT:
            if (!optarg[0] || strlen(optarg) >= sizeof P->init) die(EXIT_BADINPUT, "--init needs a file name (shorter than %zu)", sizeof P->init);
            snprintf(P->init, sizeof P->init, "%s", optarg); break;
        case O_PROGRESS:
            O->progress_every = parse_d(OPTS[li].name, optarg);
            if (!(O->progress_every >= 0.0 && O->progress_every < 1e9)) die(EXIT_BADINPUT, "--progress-every must be in [0, 1e9) s, got %s", optarg);
            break;
        case O_KILL_AT:
            O->kill_at = parse_d(OPTS[li].name, optarg);
            if (!(isfinite(O->kill_at) && O->kill_at >= 0.0)) die(EXIT_BADINPUT, "--kill-at must be a finite time >= 0, got %s", optarg);
            break;
        case O_PKERN:
            O->pair_kernel = pair_kernel_parse(optarg);
            if (O->pair_kernel < 0) die(EXIT_BADINPUT, "--pair-kernel must be scalar, avx2 or vec8, got '%s'", optarg);
            if (!pair_kernel_available(O->pair_kernel)) die(EXIT_BADINPUT, "--pair-kernel %s is not in this build (built without AVX2)", optarg);
            break;
        default: break;
        }
    }
    if (optind < argc) die(EXIT_BADINPUT, "unexpected argument '%s' (see --help)", argv[optind]);
    if (!P->out[0]) die(EXIT_BADINPUT, "--out FILE is required");
    if (P->until_steady && (given[O_T_AVG] || given[O_T_END]))
        die(EXIT_BADINPUT, "--until-steady opens its own averaging window: drop --t-avg-start and --t-end (the cap is --t-max)");
    if (!P->until_steady && (given[O_TMAX] || given[O_BLOCK]))
        die(EXIT_BADINPUT, "--t-max and --block-length belong to --until-steady (a fixed window ends at --t-end)");
    if (P->init[0] && (given[O_SPINKE] || given[O_T_START] || given[O_THETA_START]))
        die(EXIT_BADINPUT, "--init starts at --theta with no spin-up: drop --spin-up-ke, --t-start and --theta-start");
    if (P->init[0] && P->geometry != GEO_CHUTE) die(EXIT_BADINPUT, "--init needs the chute geometry");
    if (given[O_BOXSTART] && P->geometry != GEO_BOX) die(EXIT_BADINPUT, "--box-start needs --geometry box");
    if (P->init[0] && !P->resume) { P->t_start = 0.0; P->theta_start = P->theta; P->spin_up_ke = 0.0; }   /* no spin-up (docs 4.2) */
    /* a fixed window is the user's own choice of times: no hold unless asked */
    if (!given[O_HOLD] && !P->resume) P->hold = P->until_steady ? STEADY_HOLD_DEFAULT : 0.0;
    if (P->until_steady && !P->resume) { P->t_avg_start = 0.0; P->t_end = P->n_blocks * P->block_length; }   /* placeholders until the window opens */
    return OPTIONS_RUN;
}

void options_check_resume(const Options *O, const Params *Pc)
{
    for (int k = 0; k < N_OPTS; k++) {
        const OptSpec *o = &OPTS[k];
        if (o->resumed && O->given[o->id] && memcmp(cfield(&O->P, o), cfield(Pc, o), o->size))
            die(EXIT_BADINPUT, "--%s differs from the checkpoint being resumed", o->name);
    }
    if (O->given[O_INIT] && strcmp(O->P.init, Pc->init)) die(EXIT_BADINPUT, "--init differs from the checkpoint being resumed");
}
