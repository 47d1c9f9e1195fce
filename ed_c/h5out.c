#define _POSIX_C_SOURCE 200809L
/* HDF5 output (docs/data-format.md section 3) and binary checkpoints. */
#include "run.h"
#include <hdf5.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <errno.h>
#include <unistd.h>
#include <fcntl.h>

/* ---------------- attributes ---------------- */
static void attr_del(hid_t loc, const char *name) { if (H5Aexists(loc, name) > 0) H5Adelete(loc, name); }
/* one scalar attribute (replacing any old one) of file type ft from *v in memory type mt */
static int attr_scalar(hid_t loc, const char *name, hid_t ft, hid_t mt, const void *v)
{
    attr_del(loc, name);
    hid_t sp = H5Screate(H5S_SCALAR), a = H5Acreate2(loc, name, ft, sp, H5P_DEFAULT, H5P_DEFAULT);
    herr_t r = a < 0 ? -1 : H5Awrite(a, mt, v);
    if (a >= 0) H5Aclose(a);
    H5Sclose(sp);
    return r < 0 ? -1 : 0;
}
static int attr_d(hid_t loc, const char *name, double v) { return attr_scalar(loc, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &v); }
static int attr_i(hid_t loc, const char *name, int64_t v) { return attr_scalar(loc, name, H5T_STD_I64LE, H5T_NATIVE_INT64, &v); }
static int attr_b(hid_t loc, const char *name, int v)
{
    int8_t b = (int8_t)(v != 0);
    return attr_scalar(loc, name, H5T_STD_I8LE, H5T_NATIVE_INT8, &b);
}
static int attr_s(hid_t loc, const char *name, const char *s)
{
    attr_del(loc, name);
    hid_t ty = H5Tcopy(H5T_C_S1);
    H5Tset_size(ty, H5T_VARIABLE);
    H5Tset_cset(ty, H5T_CSET_UTF8);
    hid_t sp = H5Screate(H5S_SCALAR), a = H5Acreate2(loc, name, ty, sp, H5P_DEFAULT, H5P_DEFAULT);
    herr_t r = a < 0 ? -1 : H5Awrite(a, ty, &s);
    if (a >= 0) H5Aclose(a);
    H5Sclose(sp); H5Tclose(ty);
    return r < 0 ? -1 : 0;
}

/* ---------------- datasets ---------------- */
static hid_t ext_create(hid_t loc, const char *name, hid_t ftype, int rank, hsize_t cols, hsize_t chunk_rows, int gz)
{
    hsize_t dims[2] = {0, cols}, maxd[2] = {H5S_UNLIMITED, cols}, ch[2] = {chunk_rows, cols};
    hid_t sp = H5Screate_simple(rank, dims, maxd), pl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_chunk(pl, rank, ch);
    if (gz) { H5Pset_shuffle(pl); H5Pset_deflate(pl, 4); }
    hid_t d = H5Dcreate2(loc, name, ftype, sp, H5P_DEFAULT, pl, H5P_DEFAULT);
    H5Pclose(pl); H5Sclose(sp);
    return d;
}
static int ext_append(hid_t loc, const char *name, hid_t mtype, int rank, hsize_t cols, hsize_t rows, const void *buf)
{
    if (rows == 0) return 0;
    hid_t d = H5Dopen2(loc, name, H5P_DEFAULT);
    if (d < 0) return -1;
    hid_t sp = H5Dget_space(d);
    hsize_t cur[2] = {0, 0};
    H5Sget_simple_extent_dims(sp, cur, NULL);
    H5Sclose(sp);
    hsize_t nd[2] = {cur[0] + rows, cols};
    int r = H5Dset_extent(d, nd) < 0 ? -1 : 0;
    hid_t fs = H5Dget_space(d);
    hsize_t st[2] = {cur[0], 0}, cnt[2] = {rows, cols};
    H5Sselect_hyperslab(fs, H5S_SELECT_SET, st, NULL, cnt, NULL);
    hid_t ms = H5Screate_simple(rank, cnt, NULL);
    if (!r && H5Dwrite(d, mtype, ms, fs, H5P_DEFAULT, buf) < 0) r = -1;
    H5Sclose(ms); H5Sclose(fs); H5Dclose(d);
    return r;
}
static int ext_truncate(hid_t loc, const char *name, hsize_t rows, hsize_t cols, int rank)
{
    hid_t d = H5Dopen2(loc, name, H5P_DEFAULT);
    if (d < 0) return -1;
    hsize_t nd[2] = {rows, cols};
    (void)rank;
    int r = H5Dset_extent(d, nd) < 0 ? -1 : 0;
    H5Dclose(d);
    return r;
}
/* fixed-shape float64 dataset, created or overwritten */
static int put(hid_t loc, const char *name, int rank, const hsize_t *dims, const double *buf)
{
    hid_t d;
    if (H5Lexists(loc, name, H5P_DEFAULT) > 0) d = H5Dopen2(loc, name, H5P_DEFAULT);
    else {
        hid_t sp = H5Screate_simple(rank, dims, NULL);
        d = H5Dcreate2(loc, name, H5T_IEEE_F64LE, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
        H5Sclose(sp);
    }
    if (d < 0) return -1;
    int r = H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf) < 0 ? -1 : 0;
    H5Dclose(d);
    return r;
}
static hid_t group(hid_t loc, const char *name)
{
    if (H5Lexists(loc, name, H5P_DEFAULT) > 0) return H5Gopen2(loc, name, H5P_DEFAULT);
    return H5Gcreate2(loc, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
}

/* one quantity: mean over finished blocks, standard error, per-block values */
static int put_q(hid_t g, hid_t gb, const char *name, const double *blk, int nb, int ny, int comp, int rank_extra)
{
    size_t m = (size_t)ny * comp;
    double *mean = malloc(m * sizeof(double)), *err = malloc(m * sizeof(double));
    if (!mean || !err) { free(mean); free(err); return -1; }
    for (size_t k = 0; k < m; k++) {
        double s = 0, s2 = 0;
        int c = 0;
        for (int b = 0; b < nb; b++) { double x = blk[(size_t)b * m + k]; if (isfinite(x)) { s += x; c++; } }
        double mu = c ? s / c : NAN;
        for (int b = 0; b < nb; b++) { double x = blk[(size_t)b * m + k]; if (isfinite(x)) s2 += (x - mu) * (x - mu); }
        mean[k] = mu;
        err[k] = c >= 2 ? sqrt(s2 / (c - 1)) / sqrt((double)c) : NAN;
    }
    hsize_t dims[4] = {(hsize_t)ny, 3, 3, 0}, bd[4] = {(hsize_t)nb, (hsize_t)ny, 3, 3};
    int rank = 1 + rank_extra;
    char en[96];
    snprintf(en, sizeof en, "%s_err", name);
    int r = put(g, name, rank, dims, mean) | put(g, en, rank, dims, err) | put(gb, name, rank + 1, bd, blk);
    free(mean); free(err);
    return r;
}

static int write_profiles(hid_t f, Run *R)
{
    Sim *S = &R->S;
    hid_t gp = group(f, "profiles");
    int rc = 0;
    for (int res = 0; res < 2; res++) {
        Prof P;
        if (prof_compute(S, res == 0 ? 1 : 10, R->nb_done, &P)) { rc = -1; break; }
        hid_t g = group(gp, res == 0 ? "fine" : "coarse"), gb = group(g, "blocks");
        rc |= attr_d(g, "dy", P.dy) | attr_i(g, "n_blocks", P.nb) | attr_s(g, "kind", "strip")
            | attr_d(g, "y_top", S->M.y_top) | attr_i(g, "n_blocks_done", R->nb_done);
        hsize_t dy[1] = {(hsize_t)P.ny};
        rc |= put(g, "y", 1, dy, P.y);
        int nb = P.nb, ny = P.ny;
        size_t n1 = (size_t)nb * ny;
        double *vx = malloc(n1 * sizeof(double));
        if (!vx) { rc = -1; H5Gclose(gb); H5Gclose(g); prof_free(&P); break; }
        for (size_t k = 0; k < n1; k++) vx[k] = P.v[3 * k];
        rc |= put_q(g, gb, "n", P.n, nb, ny, 1, 0);
        rc |= put_q(g, gb, "nu", P.nu, nb, ny, 1, 0);
        rc |= put_q(g, gb, "vx", vx, nb, ny, 1, 0);
        rc |= put_q(g, gb, "v", P.v, nb, ny, 3, 1);
        rc |= put_q(g, gb, "T", P.T, nb, ny, 1, 0);
        rc |= put_q(g, gb, "sigma_s", P.ss, nb, ny, 9, 2);
        rc |= put_q(g, gb, "sigma_c", P.sc, nb, ny, 9, 2);
        rc |= put_q(g, gb, "sigma", P.sg, nb, ny, 9, 2);
        rc |= put_q(g, gb, "P", P.P, nb, ny, 1, 0);
        rc |= put_q(g, gb, "tau_xy", P.txy, nb, ny, 1, 0);
        rc |= put_q(g, gb, "q_s", P.qs, nb, ny, 3, 1);
        rc |= put_q(g, gb, "q_c", P.qc, nb, ny, 3, 1);
        rc |= put_q(g, gb, "q", P.q, nb, ny, 3, 1);
        rc |= put_q(g, gb, "q_y", P.qy, nb, ny, 1, 0);
        rc |= put_q(g, gb, "Gamma", P.gam, nb, ny, 1, 0);
        free(vx);
        H5Gclose(gb); H5Gclose(g);
        prof_free(&P);
    }
    H5Gclose(gp);
    return rc;
}

static int write_attrs(hid_t f, Run *R)
{
    Sim *S = &R->S;
    const Params *P = &S->P;
    int rc = 0;
    rc |= attr_i(f, "schema_version", 1) | attr_s(f, "model", "hard") | attr_s(f, "created_by", ED_VERSION);
    rc |= attr_s(f, "git_commit", R->git) | attr_s(f, "geometry", P->geometry == GEO_BOX ? "box" : "chute");
    rc |= attr_d(f, "theta_deg", P->theta) | attr_d(f, "theta_start_deg", P->theta_start)
        | attr_d(f, "t_start", P->t_start) | attr_d(f, "e", P->e);
    rc |= attr_i(f, "lx", P->lx) | attr_i(f, "lz", P->lz) | attr_i(f, "layers", P->layers)
        | attr_i(f, "n_flow", S->N) | attr_i(f, "n_base", S->nbase) | attr_i(f, "seed", (int64_t)P->seed);
    rc |= attr_d(f, "holdup", S->N / S->M.area);
    rc |= attr_d(f, "t_avg_start", P->t_avg_start) | attr_d(f, "t_end", P->t_end)
        | attr_d(f, "dt_series", P->dt_series) | attr_d(f, "dt_sample", P->dt_sample)
        | attr_i(f, "n_blocks", P->n_blocks) | attr_d(f, "y_top", S->M.y_top)
        | attr_d(f, "tc", P->tc) | attr_s(f, "tc_mode", P->tc_mode == TC_PAIR ? "pair" : "particle")
        | attr_d(f, "checkpoint_every", P->checkpoint_every) | attr_d(f, "collapse_rate", P->collapse_rate) | attr_d(f, "max_tc_fraction", P->max_tc_fraction);
    rc |= attr_i(f, "n_collisions", (int64_t)S->n_coll) | attr_i(f, "n_tc_elastic", (int64_t)S->n_tc)
        | attr_i(f, "n_pair_collisions", (int64_t)S->n_pair) | attr_i(f, "n_base_collisions", (int64_t)S->n_base)
        | attr_i(f, "n_events", (int64_t)S->n_events) | attr_i(f, "n_cell_crossings", (int64_t)S->n_cross)
        | attr_i(f, "n_stale_events", (int64_t)S->n_invalid) | attr_i(f, "n_stale_rescans", (int64_t)S->n_rescan) | attr_i(f, "n_grazing", (int64_t)S->n_grazing)
        | attr_i(f, "n_tc_ring_overflow", (int64_t)S->n_ring_overflow)
        | attr_d(f, "max_overlap", S->max_overlap) | attr_d(f, "max_contact_gap", S->max_gap) | attr_d(f, "t_reached", S->t)
        | attr_d(f, "wall_seconds", R->wall_used);
    if (S->M.n_seen > 0) rc |= attr_d(f, "fraction_above_y_top", (double)S->M.n_above / S->M.n_seen);
    if (P->geometry == GEO_BOX) {
        rc |= attr_i(f, "n", S->N) | attr_d(f, "nu", P->nu) | attr_d(f, "box_side", S->L[0]);
        const Meas *M = &S->M;
        double V = S->L[0] * S->L[1] * S->L[2], win = S->t - P->t_avg_start;
        if (M->box_ns > 0 && win > 0) {
            double pk = M->box_kin / M->box_ns / (3.0 * V), pc = M->box_vir / (3.0 * V * win);
            rc |= attr_d(f, "pressure", pk + pc) | attr_d(f, "temperature", M->box_T / M->box_ns)
                | attr_d(f, "collisions_per_particle_per_time", 2.0 * M->box_ncoll / (S->N * win));
        }
    }
    rc |= attr_s(f, "stop_reason", R->stop_reason);        /* "" unless stopped (docs §3) */
    rc |= attr_b(f, "complete", R->complete);
    return rc;
}

static void h5_quiet(void) { H5Eset_auto2(H5E_DEFAULT, NULL, NULL); }

int h5_create(Run *R, char *err, size_t errlen)
{
    h5_quiet();
    hid_t f = H5Fcreate(R->S.P.out, R->S.P.overwrite ? H5F_ACC_TRUNC : H5F_ACC_EXCL, H5P_DEFAULT, H5P_DEFAULT);
    if (f < 0) {
        snprintf(err, errlen, "cannot create --out %s: %s", R->S.P.out, errno ? strerror(errno) : "HDF5 error");
        return -1;
    }
    int rc = write_attrs(f, R);
    hid_t gt = group(f, "timeseries"), gd = group(f, "diffusion");
    hid_t ds[7];
    ds[0] = ext_create(gt, "t", H5T_IEEE_F64LE, 1, 1, 1024, 1);
    ds[1] = ext_create(gt, "ke_per_particle", H5T_IEEE_F64LE, 1, 1, 1024, 1);
    ds[2] = ext_create(gt, "T", H5T_IEEE_F64LE, 1, 1, 1024, 1);
    ds[3] = ext_create(gt, "collisions", H5T_STD_I64LE, 1, 1, 1024, 1);
    ds[4] = ext_create(gt, "tc_elastic", H5T_STD_I64LE, 1, 1, 1024, 1);
    ds[5] = ext_create(gd, "t", H5T_IEEE_F64LE, 1, 1, 1024, 1);
    hsize_t ch = (hsize_t)(65536 / R->S.N) + 1;
    ds[6] = ext_create(gd, "y", H5T_IEEE_F64LE, 2, (hsize_t)R->S.N, ch, 1);
    for (int k = 0; k < 7; k++) { if (ds[k] < 0) rc = -1; else H5Dclose(ds[k]); }
    H5Gclose(gt); H5Gclose(gd);
    if (H5Fclose(f) < 0) rc = -1;
    if (rc) { snprintf(err, errlen, "cannot write --out %s", R->S.P.out); unlink(R->S.P.out); return -1; }
    return 0;
}

int h5_flush(Run *R, char *err, size_t errlen)
{
    h5_quiet();
    hid_t f = H5Fopen(R->S.P.out, H5F_ACC_RDWR, H5P_DEFAULT);
    if (f < 0) { snprintf(err, errlen, "cannot open %s for writing", R->S.P.out); return -1; }
    int rc = 0;
    hid_t gt = H5Gopen2(f, "timeseries", H5P_DEFAULT), gd = H5Gopen2(f, "diffusion", H5P_DEFAULT);
    hsize_t n = (hsize_t)R->ts_n;
    double *col = malloc((n ? n : 1) * sizeof(double));
    int64_t *icol = malloc((n ? n : 1) * sizeof(int64_t));
    if (!col || !icol) {
        free(col); free(icol); H5Gclose(gt); H5Gclose(gd); H5Fclose(f);
        snprintf(err, errlen, "out of memory writing %s", R->S.P.out);
        return -1;
    }
    const char *dn[3] = {"t", "ke_per_particle", "T"};
    for (int c = 0; c < 3; c++) {
        for (hsize_t k = 0; k < n; k++) col[k] = R->ts_d[3 * k + c];
        rc |= ext_append(gt, dn[c], H5T_NATIVE_DOUBLE, 1, 1, n, col);
    }
    const char *in[2] = {"collisions", "tc_elastic"};
    for (int c = 0; c < 2; c++) {
        for (hsize_t k = 0; k < n; k++) icol[k] = R->ts_i[2 * k + c];
        rc |= ext_append(gt, in[c], H5T_NATIVE_INT64, 1, 1, n, icol);
    }
    free(col); free(icol);
    rc |= ext_append(gd, "t", H5T_NATIVE_DOUBLE, 1, 1, (hsize_t)R->df_n, R->df_t);
    rc |= ext_append(gd, "y", H5T_NATIVE_DOUBLE, 2, (hsize_t)R->S.N, (hsize_t)R->df_n, R->df_y);
    H5Gclose(gt); H5Gclose(gd);
    if (R->nb_done > 0) rc |= write_profiles(f, R);
    rc |= write_attrs(f, R);
    if (H5Fclose(f) < 0) rc = -1;
    if (rc) { snprintf(err, errlen, "writing %s failed", R->S.P.out); return -1; }
    R->ts_rows += R->ts_n; R->ts_n = 0;
    R->df_frames += R->df_n; R->df_n = 0;
    return 0;
}

/* resume: drop rows written after the checkpoint */
int h5_truncate(Run *R, char *err, size_t errlen)
{
    h5_quiet();
    hid_t f = H5Fopen(R->S.P.out, H5F_ACC_RDWR, H5P_DEFAULT);
    if (f < 0) { snprintf(err, errlen, "cannot open %s to resume (missing or unreadable)", R->S.P.out); return -1; }
    int rc = 0;
    hid_t gt = H5Gopen2(f, "timeseries", H5P_DEFAULT), gd = H5Gopen2(f, "diffusion", H5P_DEFAULT);
    if (gt < 0 || gd < 0) rc = -1;
    const char *nm[5] = {"t", "ke_per_particle", "T", "collisions", "tc_elastic"};
    for (int c = 0; c < 5 && !rc; c++) rc |= ext_truncate(gt, nm[c], (hsize_t)R->ts_rows, 1, 1);
    if (!rc) rc |= ext_truncate(gd, "t", (hsize_t)R->df_frames, 1, 1);
    if (!rc) rc |= ext_truncate(gd, "y", (hsize_t)R->df_frames, (hsize_t)R->S.N, 2);
    if (gt >= 0) H5Gclose(gt);
    if (gd >= 0) H5Gclose(gd);
    if (H5Fclose(f) < 0) rc = -1;
    if (rc) snprintf(err, errlen, "%s does not match its checkpoint", R->S.P.out);
    return rc;
}

/* 1 if path is an HDF5 file whose root attribute complete is true, 0 otherwise */
int h5_is_complete(const char *path)
{
    h5_quiet();
    hid_t f = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0) return 0;
    int8_t c = 0;
    if (H5Aexists(f, "complete") > 0) {
        hid_t a = H5Aopen(f, "complete", H5P_DEFAULT);
        if (a >= 0) { if (H5Aread(a, H5T_NATIVE_INT8, &c) < 0) c = 0; H5Aclose(a); }
    }
    H5Fclose(f);
    return c != 0;
}

/* ---------------- checkpoint ---------------- */
#define CK_MAGIC "EDCKPT03"
typedef struct { FILE *f; uint64_t h; int rd, bad; } Ck;
static void ck_io(Ck *c, void *p, size_t n)
{
    if (c->bad) return;
    if (c->rd) { if (fread(p, 1, n, c->f) != n) { c->bad = 1; return; } }
    else if (fwrite(p, 1, n, c->f) != n) { c->bad = 1; return; }
    const unsigned char *b = p;
    for (size_t k = 0; k < n; k++) { c->h ^= b[k]; c->h *= 1099511628211ULL; }
}
#define CKV(c, x) ck_io(c, &(x), sizeof(x))
#define CKA(c, p, n) ck_io(c, (p), sizeof(*(p)) * (size_t)(n))

static void ck_body(Ck *c, Run *R, Params *P)
{
    Sim *S = &R->S;
    int N = S->N;
    uint32_t sz[3] = { (uint32_t)sizeof(Params), (uint32_t)sizeof(Meas), (uint32_t)ED_RING };
    CKA(c, sz, 3);
    if (c->rd && (sz[0] != sizeof(Params) || sz[1] != sizeof(Meas) || sz[2] != ED_RING)) { c->bad = 1; return; }
    CKV(c, *P);
    CKV(c, S->N); CKV(c, S->ncell);
    CKV(c, S->t); CKA(c, S->g, 3); CKV(c, S->gravity); CKV(c, S->switched); CKV(c, S->measure);
    CKV(c, S->n_events); CKV(c, S->n_coll); CKV(c, S->n_pair); CKV(c, S->n_base); CKV(c, S->n_cross);
    CKV(c, S->n_tc); CKV(c, S->n_invalid); CKV(c, S->n_rescan); CKV(c, S->n_ring_overflow); CKV(c, S->n_grazing);
    CKV(c, S->n_coll_interval); CKV(c, S->n_tc_interval); CKV(c, S->max_overlap); CKV(c, S->max_gap);
    CKA(c, S->x, 3 * N); CKA(c, S->v, 3 * N); CKA(c, S->t0, N); CKA(c, S->U, 3 * N); CKA(c, S->yoff, N);
    CKA(c, S->cnt, N); CKA(c, S->tlast, N);
    CKA(c, S->ring_p, (size_t)ED_RING * N); CKA(c, S->ring_t, (size_t)ED_RING * N); CKA(c, S->ring_h, N);
    Meas *M = &S->M;
    CKA(c, M->acc, (size_t)M->nb * M->nf * A_K); CKA(c, M->nsamp, M->nb);
    CKV(c, M->box_kin); CKV(c, M->box_vir); CKV(c, M->box_T); CKV(c, M->box_ns); CKV(c, M->box_ncoll); CKV(c, M->n_seen); CKV(c, M->n_above);
    CKV(c, R->k_series); CKV(c, R->k_sample); CKV(c, R->k_ckpt); CKV(c, R->ts_rows); CKV(c, R->df_frames);
    CKV(c, R->nb_done); CKV(c, R->wall_used); CKV(c, R->win_events); CKV(c, R->win_coll); CKV(c, R->win_wall);
}

int ckpt_write(Run *R, char *err, size_t errlen)
{
    char tmp[4300];
    snprintf(tmp, sizeof tmp, "%s.tmp", R->ckpt_path);
    Ck c = { fopen(tmp, "wb"), 1469598103934665603ULL, 0, 0 };
    if (!c.f) { snprintf(err, errlen, "cannot write checkpoint %s: %s", tmp, strerror(errno)); return -1; }
    char magic[8];
    memcpy(magic, CK_MAGIC, 8);
    CKA(&c, magic, 8);
    Params P = R->S.P;
    ck_body(&c, R, &P);
    uint64_t h = c.h;
    if (fwrite(&h, sizeof h, 1, c.f) != 1) c.bad = 1;
    if (fflush(c.f) != 0 || fsync(fileno(c.f)) != 0) c.bad = 1;
    if (fclose(c.f) != 0) c.bad = 1;
    if (c.bad || rename(tmp, R->ckpt_path) != 0) {
        snprintf(err, errlen, "cannot write checkpoint %s", R->ckpt_path);
        unlink(tmp);
        return -1;
    }
    return 0;
}

/* reads the parameters only (to validate a resume request) or everything (into an initialised Run) */
int ckpt_read(Run *R, Params *P, int full, char *err, size_t errlen)
{
    Ck c = { fopen(R->ckpt_path, "rb"), 1469598103934665603ULL, 1, 0 };
    if (!c.f) { snprintf(err, errlen, "no checkpoint %s to resume from", R->ckpt_path); return -1; }
    char magic[8];
    CKA(&c, magic, 8);
    if (c.bad || memcmp(magic, CK_MAGIC, 8) != 0) { fclose(c.f); snprintf(err, errlen, "%s is not an edchute checkpoint", R->ckpt_path); return -1; }
    if (!full) {
        uint32_t sz[3];
        CKA(&c, sz, 3);
        if (!c.bad && (sz[0] != sizeof(Params) || sz[1] != sizeof(Meas) || sz[2] != ED_RING)) c.bad = 1;
        CKV(&c, *P);
        fclose(c.f);
        if (c.bad) { snprintf(err, errlen, "checkpoint %s is truncated or from another edchute version", R->ckpt_path); return -1; }
        return 0;
    }
    Params Pc;
    int N0 = R->S.N, nc0 = R->S.ncell;
    ck_body(&c, R, &Pc);
    uint64_t h = c.h, hf = 0;
    if (fread(&hf, sizeof hf, 1, c.f) != 1) c.bad = 1;
    fclose(c.f);
    if (c.bad || h != hf || R->S.N != N0 || R->S.ncell != nc0) {
        snprintf(err, errlen, "checkpoint %s is corrupt or does not match", R->ckpt_path);
        return -1;
    }
    return 0;
}
