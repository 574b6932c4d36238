/*
 * cac-design: adaptive Rosenbrock integration of delayed block systems.
 *
 * A system is a set of blocks (for teleoperation: the master side and the slave side) that couple
 * only through delayed channels: block b receives components of block a's state at t - T_c(t).
 * Each block's right-hand side and structured Jacobian are generated C (CasADi); this file is
 * the integration loop around them:
 *
 *   - a Rosenbrock method in the transformed form of Hairer & Wanner (Solving ODEs II, IV.7),
 *       (I/(gamma h) - J) k_i = f(x0 + sum_j A_ij k_j, u(t + c_i h)) + D_i h f_t + sum_j CC_ij k_j / h,
 *     x1 = x0 + sum_i M_i k_i, error sum_i E_i k_i, dense output x0(1-s) + s(x1 + (1-s)(c3 + s c4));
 *     the tableau, the step-size controller's constants and the tolerances come from Python;
 *   - the linear algebra of each block exploits its structure: the state is split into a core y
 *     (dense LU with partial pivoting) and a tail w whose Jacobian block dw/dw is
 *     diagonal (the data part P_d of eq. (update_P) and s = exp(-int mu)); the tail is forced by
 *     the packed Gram matrix G^T G of a generated matrix G(y) (G = Y_o), so that dw/dy is formed
 *     here from G and dG/dy instead of being generated entry by entry; the forgetting factor
 *     mu = mu0 (1 - kappa0 ||P^-1||) of eq. (update_lambda) is computed here (Householder +
 *     implicit QL for lambda_min, inverse iteration for its eigenvector) and its rank-one dependence on the tail enters by the Sherman-Morrison formula;
 *   - delayed inputs come from every accepted step's own dense output; a step whose delayed time
 *     falls inside itself is iterated on its own interpolant; breakpoints are stepped onto; sign
 *     changes of a block's event function (the wall gap) are located on the dense output and the
 *     step is retaken to end on them.
 *
 * The library is self-contained (it links nothing but libm): the few dense factorisations it needs are
 * small and written out here.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define CAC_ENGINE_ABI 4

typedef long long cint; /* casadi_int of the generated kernels (code generation option) */
typedef int (*kfun_t)(const double **arg, double **res, cint *iw, double *w, int mem);
typedef int (*kwork_t)(cint *sz_arg, cint *sz_res, cint *sz_iw, cint *sz_w);

/* ---------------------------------------------------------------------------------------------- */
/* descriptors filled by Python (ctypes mirrors these layouts)                                     */

typedef struct {
    int npieces, use_ref;       /* use_ref: the piece is chosen by the step's midpoint (forces)  */
    const double *breaks;       /* npieces + 1, breaks[0] = -inf, breaks[npieces] = +inf          */
    const double *tref;         /* npieces: local time tau = t - tref[k]                           */
    const double *poly;         /* 4 * npieces: c0 + c1 tau + c2 tau^2 + c3 tau^3                  */
    const int *soff;            /* npieces + 1 offsets into the sinusoids                         */
    const double *sa, *sw, *sp; /* a sin(w tau + p)                                                */
} sigdesc;

typedef struct {
    int src_block, ncomp, delay_signal;
    const int *comps;
} chandesc;

enum { SLOT_DELAYED = 0, SLOT_DELAY_RATE = 1, SLOT_SIGNAL = 2, SLOT_MODE = 3 };
enum { AUX_NONE = 0, AUX_SPECTRAL = 1, AUX_FROBENIUS = 2 };

typedef struct {
    int nx, ny, nu, npar, aux_kind;
    kfun_t rhs, jac, event;
    kwork_t rhs_work, jac_work, event_work;
    const double *par, *x0;
    const cint *jyy_col, *jyy_row; /* CCS of dF_y/dy (ny x ny)                */
    const cint *jyw_col, *jyw_row; /* CCS of dF_y/dw (ny x nw)                */
    int ng, pg;                    /* G is ng x pg                            */
    const cint *dg_col, *dg_row;   /* CCS of d vec(G)/dy ((ng pg) x ny)        */
    const int *gram_a, *gram_b;    /* per tail state: Gram entry (a, b) or -1 */
    int aux_p, pd_off, s_idx, par_mu0, par_kappa0, par_P0;
    int nslots;
    const int *slot_kind, *slot_arg, *slot_off;
    int events;
} blockdesc;

typedef struct {
    int stages, nodes;
    const double *A, *CC;  /* stages x stages, row-major, strictly lower */
    const double *D;       /* stages: coefficient of h f_t              */
    const int *node;       /* stages: index into the time nodes         */
    const double *c;       /* nodes: stage time fractions               */
    const double *M, *E;   /* stages: solution and error weights        */
    const double *d3, *d4; /* stages: dense-output coefficients         */
    double gamma;
    int err_order;         /* the error estimate is O(h^(err_order+1))  */
} tableau;

typedef struct {
    double rtol, atol, h0, hmax, t_end;
    int max_steps, fixed_step;
    double safety, fac_min, fac_max, err_floor, errold_floor, delay_iter_tol, nonfinite_shrink,
        delay_fail_shrink, hmin_rel, blowup, bp_tol, event_xtol;
    int max_delay_iters;
} options;

/* ---------------------------------------------------------------------------------------------- */
/* internal state                                                                                  */

typedef struct {
    kfun_t f;
    cint n_arg, n_res, n_iw, n_w;
    const double **arg;
    double **res;
    cint *iw;
    double *w;
} kernel;

typedef struct {
    blockdesc d;
    int nw, naux, off; /* tail size, aux rank (0/1), offset in the global state */
    kernel krhs, kjac, kev;
    double *par, *x0;
    cint *jyy_col, *jyy_row, *jyw_col, *jyw_row, *dg_col, *dg_row;
    int *gram_a, *gram_b, *slot_kind, *slot_arg, *slot_off;
    /* Jacobian pieces */
    double *f0, *ft, *jyy, *jyw, *dw, *ja, *G, *dG, *jwy, *sig, *S, *Z, *ga, *H, *tw, *by;
    int *ipiv;
    double cm; /* 1 - Ga Z (Sherman-Morrison) */
    /* inputs at the stage nodes: U[node][nu], and du/dt at t */
    double *U, *udot;
    /* aux workspace */
    double *P, *Pw, *evec, *eval, *Pinv, *P2;
    int *iwork;
    /* history */
    double *ht, *hh, *hc; /* t, h and 4 nx coefficients per accepted step */
    int hn, hcap;
    int mode;
    double gap_prev;
} block;

typedef struct {
    int nb, nc, ns, nbp;
    block *b;
    chandesc *ch;
    int **chcomps;
    sigdesc *sg;
    double **sgmem;
    int **sgint;
    double *bps;
    tableau tb;
    double *tbmem;
    int *tbint;
    options o;
    int nx;
    /* state */
    double t, h, errold, hold;
    int first, reject, ib, started, status, fail_index, fail_block;
    double fail_t, fail_h;
    double *x, *xprev, *x1, *c3, *c4, *k, *y, *fy, *rhs, *yerr, *x1n, *tmp;
    /* provisional step (t0, h) uses x, x1, c3, c4 */
    int prov;
    double prov_t0, prov_h;
    long steps, rejected, step_calls, delay_iterations, nonfinite_rejections, aux_failures;
    /* events: time, block, new mode */
    double *ev_t;
    int *ev_b, *ev_mode, nev, evcap;
} engine;

enum {
    ST_RUNNING = 0, ST_DONE = 1, ST_MAX_STEPS = 2, ST_DELAY_ITER = 3, ST_NONFINITE = 4, ST_UNDERFLOW = 5,
    ST_BLOWUP = 6, ST_KERNEL = 7, ST_ALLOC = 8
};

static void *xcalloc(size_t n, size_t sz) { return calloc(n ? n : 1, sz ? sz : 1); }

static double *dup_d(const double *src, size_t n) {
    double *p = (double *)xcalloc(n, sizeof(double));
    if (p && src && n) memcpy(p, src, n * sizeof(double));
    return p;
}
static int *dup_i(const int *src, size_t n) {
    int *p = (int *)xcalloc(n, sizeof(int));
    if (p && src && n) memcpy(p, src, n * sizeof(int));
    return p;
}
static cint *dup_c(const cint *src, size_t n) {
    cint *p = (cint *)xcalloc(n, sizeof(cint));
    if (p && src && n) memcpy(p, src, n * sizeof(cint));
    return p;
}

static int kernel_init(kernel *k, kfun_t f, kwork_t wk) {
    memset(k, 0, sizeof(*k));
    k->f = f;
    if (!f) return 0;
    if (wk && wk(&k->n_arg, &k->n_res, &k->n_iw, &k->n_w)) return -1;
    k->arg = (const double **)xcalloc((size_t)k->n_arg + 8, sizeof(double *));
    k->res = (double **)xcalloc((size_t)k->n_res + 8, sizeof(double *));
    k->iw = (cint *)xcalloc((size_t)k->n_iw + 1, sizeof(cint));
    k->w = (double *)xcalloc((size_t)k->n_w + 1, sizeof(double));
    return (k->arg && k->res && k->iw && k->w) ? 0 : -1;
}

static void kernel_free(kernel *k) {
    free((void *)k->arg);
    free(k->res);
    free(k->iw);
    free(k->w);
}

static int kcall(kernel *k) { return k->f(k->arg, k->res, k->iw, k->w, 0); }

/* ---------------------------------------------------------------------------------------------- */
/* signals                                                                                         */

static int sig_piece(const sigdesc *s, double r) {
    int lo = 0, hi = s->npieces - 1;
    while (lo < hi) { /* largest k with breaks[k] <= r */
        int mid = (lo + hi + 1) / 2;
        if (s->breaks[mid] <= r) lo = mid; else hi = mid - 1;
    }
    return lo;
}

static void sig_eval(const sigdesc *s, double t, double ref, int have_ref, double *v, double *d1, double *d2) {
    int k = sig_piece(s, (s->use_ref && have_ref) ? ref : t);
    double tau = t - s->tref[k];
    const double *c = s->poly + 4 * k;
    double val = c[0] + tau * (c[1] + tau * (c[2] + tau * c[3]));
    double r1 = c[1] + tau * (2.0 * c[2] + 3.0 * c[3] * tau);
    double r2 = 2.0 * c[2] + 6.0 * c[3] * tau;
    for (int j = s->soff[k]; j < s->soff[k + 1]; ++j) {
        double arg = s->sw[j] * tau + s->sp[j], sn = sin(arg), cs = cos(arg);
        val += s->sa[j] * sn;
        r1 += s->sa[j] * s->sw[j] * cs;
        r2 -= s->sa[j] * s->sw[j] * s->sw[j] * sn;
    }
    if (v) *v = val;
    if (d1) *d1 = r1;
    if (d2) *d2 = r2;
}

/* ---------------------------------------------------------------------------------------------- */
/* history                                                                                         */

static int hist_append(block *b, double t0, double h, const double *x0, const double *x1, const double *c3,
                       const double *c4) {
    int nx = b->d.nx;
    if (b->hn == b->hcap) {
        int cap = b->hcap ? 2 * b->hcap : 1024;
        double *nt = (double *)realloc(b->ht, (size_t)cap * sizeof(double));
        if (!nt) return -1;
        b->ht = nt;
        double *nh = (double *)realloc(b->hh, (size_t)cap * sizeof(double));
        if (!nh) return -1;
        b->hh = nh;
        double *nc = (double *)realloc(b->hc, (size_t)cap * 4 * (size_t)nx * sizeof(double));
        if (!nc) return -1;
        b->hc = nc;
        b->hcap = cap;
    }
    double *c = b->hc + (size_t)b->hn * 4 * (size_t)nx;
    memcpy(c, x0, (size_t)nx * sizeof(double));
    memcpy(c + nx, x1, (size_t)nx * sizeof(double));
    memcpy(c + 2 * nx, c3, (size_t)nx * sizeof(double));
    memcpy(c + 3 * nx, c4, (size_t)nx * sizeof(double));
    b->ht[b->hn] = t0;
    b->hh[b->hn] = h;
    b->hn++;
    return 0;
}

static inline double dense_v(double a0, double a1, double a3, double a4, double s) {
    double s1 = 1.0 - s;
    return a0 * s1 + s * (a1 + s1 * (a3 + s * a4));
}
static inline double dense_d(double a0, double a1, double a3, double a4, double s, double h) {
    return (-a0 + a1 + (1.0 - 2.0 * s) * a3 + (2.0 * s - 3.0 * s * s) * a4) / h;
}

/* components comps of block bi at time tau (value, and d/dt if der) */
static void hist_query(engine *e, int bi, int ncomp, const int *comps, double tau, double *val, double *der) {
    block *b = &e->b[bi];
    int nx = b->d.nx;
    if (tau <= 0.0 || (b->hn == 0 && !e->prov)) {
        for (int i = 0; i < ncomp; ++i) {
            val[i] = b->x0[comps[i]];
            if (der) der[i] = 0.0;
        }
        return;
    }
    double tend = b->hn ? b->ht[b->hn - 1] + b->hh[b->hn - 1] : 0.0;
    const double *a0, *a1, *a3, *a4;
    double s, h;
    if (e->prov && tau > tend) {
        h = e->prov_h;
        s = (tau - e->prov_t0) / h;
        a0 = e->x + b->off;
        a1 = e->x1 + b->off;
        a3 = e->c3 + b->off;
        a4 = e->c4 + b->off;
    } else {
        int lo = 0, hi = b->hn - 1; /* last step with t_k <= tau (clipped) */
        while (lo < hi) {
            int mid = (lo + hi + 1) / 2;
            if (b->ht[mid] <= tau) lo = mid; else hi = mid - 1;
        }
        h = b->hh[lo];
        s = (tau - b->ht[lo]) / h;
        const double *c = b->hc + (size_t)lo * 4 * (size_t)nx;
        a0 = c;
        a1 = c + nx;
        a3 = c + 2 * nx;
        a4 = c + 3 * nx;
    }
    for (int i = 0; i < ncomp; ++i) {
        int j = comps[i];
        val[i] = dense_v(a0[j], a1[j], a3[j], a4[j], s);
        if (der) der[i] = dense_d(a0[j], a1[j], a3[j], a4[j], s, h);
    }
}

/* ---------------------------------------------------------------------------------------------- */
/* the forgetting factor mu = mu0 (1 - kappa0 ||P^-1||), P = unpack(P_d) + s diag(P0)              */

static void aux_assemble_P(block *b, const double *x) {
    int p = b->d.aux_p, k = 0;
    const double *pd = x + b->d.pd_off, *P0 = b->par + b->d.par_P0;
    double s = x[b->d.s_idx];
    for (int i = 0; i < p; ++i)
        for (int j = i; j < p; ++j, ++k) {
            double v = pd[k] + (i == j ? s * P0[i] : 0.0);
            b->P[i + p * j] = v;
            b->P[j + p * i] = v;
        }
}

/* smallest eigenvalue of the symmetric p x p matrix A (column-major, destroyed): Householder reduction to
   tridiagonal form (Golub & Van Loan, Alg. 8.3.1), then the implicit QL iteration with Wilkinson shifts on
   the tridiagonal matrix (Golub & Van Loan sec. 8.3; EISPACK tql1); d and e are p-vectors of workspace */
static double tridiag_min(double *A, int p, double *d, double *e, double *v, double *q) {
    for (int k = 0; k < p - 2; ++k) {
        int m = p - k - 1; /* length of the column below the diagonal */
        double *x = A + (k + 1) + (size_t)p * k, nrm = 0.0;
        for (int i = 0; i < m; ++i) nrm += x[i] * x[i];
        nrm = sqrt(nrm);
        d[k] = A[k + (size_t)p * k];
        if (nrm == 0.0) {
            e[k] = 0.0;
            continue;
        }
        double alpha = x[0] > 0 ? -nrm : nrm, vn = 0.0;
        for (int i = 0; i < m; ++i) v[i] = x[i];
        v[0] -= alpha;
        for (int i = 0; i < m; ++i) vn += v[i] * v[i];
        vn = sqrt(vn);
        e[k] = alpha;
        if (vn == 0.0) continue;
        for (int i = 0; i < m; ++i) v[i] /= vn;
        /* A22 <- H A22 H with H = I - 2 v v^T: A22 -= 2 (v q^T + q v^T), q = w - (v^T w) v, w = A22 v */
        double *A22 = A + (k + 1) + (size_t)p * (k + 1), K = 0.0;
        for (int i = 0; i < m; ++i) {
            double w = 0.0;
            for (int j = 0; j < m; ++j) w += A22[i + (size_t)p * j] * v[j];
            q[i] = w;
            K += v[i] * w;
        }
        for (int i = 0; i < m; ++i) q[i] -= K * v[i];
        for (int j = 0; j < m; ++j)
            for (int i = 0; i < m; ++i) A22[i + (size_t)p * j] -= 2.0 * (v[i] * q[j] + q[i] * v[j]);
    }
    if (p >= 2) {
        d[p - 2] = A[(p - 2) + (size_t)p * (p - 2)];
        e[p - 2] = A[(p - 1) + (size_t)p * (p - 2)];
    }
    d[p - 1] = A[(p - 1) + (size_t)p * (p - 1)];
    e[p - 1] = 0.0;
    /* implicit QL: e[i] couples d[i] and d[i+1] */
    for (int l = 0; l < p; ++l) {
        for (int iter = 0;; ++iter) {
            int m = l;
            for (; m < p - 1; ++m) {
                double dd = fabs(d[m]) + fabs(d[m + 1]);
                if (fabs(e[m]) <= 2.220446049250313e-16 * dd) break;
            }
            if (m == l) break;
            if (iter == 60) return NAN;
            double g = (d[l + 1] - d[l]) / (2.0 * e[l]), r = sqrt(g * g + 1.0);
            g = d[m] - d[l] + e[l] / (g + (g >= 0 ? r : -r));
            double sn = 1.0, cs = 1.0, shift = 0.0;
            int i = m - 1, deflated = 0;
            for (; i >= l; --i) {
                double f = sn * e[i], b = cs * e[i];
                r = sqrt(f * f + g * g); /* entries of P are far from overflow; no scaled hypot needed */
                e[i + 1] = r;
                if (r == 0.0) { /* underflow: split the matrix here and restart */
                    d[i + 1] -= shift;
                    e[m] = 0.0;
                    deflated = 1;
                    break;
                }
                sn = f / r;
                cs = g / r;
                g = d[i + 1] - shift;
                r = (d[i] - g) * sn + 2.0 * cs * b;
                shift = sn * r;
                d[i + 1] = g + shift;
                g = cs * r - b;
            }
            if (deflated) continue;
            d[l] -= shift;
            e[l] = g;
            e[m] = 0.0;
        }
    }
    double mn = d[0];
    for (int i = 1; i < p; ++i) mn = fmin(mn, d[i]);
    return mn;
}

static int lu_factor(double *S, int n, int *ipiv);
static void lu_solve(const double *S, int n, const int *ipiv, double *b);

/* mu at x; with grad != NULL also d mu / d x (nonzero on P_d and s only). Returns 0 or -1. */
static int aux_eval(block *b, const double *x, double *mu, double *grad) {
    if (b->d.aux_kind == AUX_NONE) return 0;
    int p = b->d.aux_p;
    double mu0 = b->par[b->d.par_mu0], kap = b->par[b->d.par_kappa0];
    const double *P0 = b->par + b->d.par_P0;
    aux_assemble_P(b, x);
    if (b->d.aux_kind == AUX_SPECTRAL) {
        memcpy(b->Pw, b->P, (size_t)p * p * sizeof(double));
        double lam = tridiag_min(b->Pw, p, b->eval, b->Pinv, b->P2, b->P2 + p);
        if (!isfinite(lam) || !(lam > 0.0)) return -1;
        *mu = mu0 * (1.0 - kap / lam);
        if (grad) {
            /* the unit eigenvector of lambda_min by inverse iteration with the shift lambda_min (two passes
               from a fixed start; an eigenvalue this accurate makes P - lambda I nearly singular, which is
               what makes inverse iteration converge at once) */
            double *v = b->evec, nrm = 0.0;
            for (int i = 0; i < p; ++i) v[i] = 1.0 / sqrt((double)p) + 1e-3 * (double)i;
            for (int pass = 0; pass < 2; ++pass) {
                memcpy(b->Pw, b->P, (size_t)p * p * sizeof(double));
                for (int i = 0; i < p; ++i) b->Pw[i + p * i] -= lam;
                if (lu_factor(b->Pw, p, b->iwork)) { /* exactly singular: lam is exact; take the null vector */
                    for (int i = 0; i < p; ++i) b->Pw[i + p * i] += 1e-14 * (fabs(lam) + 1.0);
                    if (lu_factor(b->Pw, p, b->iwork)) return -1;
                }
                lu_solve(b->Pw, p, b->iwork, v);
                nrm = 0.0;
                for (int i = 0; i < p; ++i) nrm += v[i] * v[i];
                nrm = sqrt(nrm);
                if (!(nrm > 0.0) || !isfinite(nrm)) return -1;
                for (int i = 0; i < p; ++i) v[i] /= nrm;
            }
            double g = mu0 * kap / (lam * lam), gs = 0.0;
            int k = 0;
            for (int i = 0; i < p; ++i)
                for (int j = i; j < p; ++j, ++k) grad[b->d.pd_off + k] = g * (i == j ? 1.0 : 2.0) * v[i] * v[j];
            for (int i = 0; i < p; ++i) gs += P0[i] * v[i] * v[i];
            grad[b->d.s_idx] = g * gs;
        }
        return 0;
    }
    /* Frobenius: N = ||P^-1||_F, dN/dP = -P^-3 / N */
    memcpy(b->Pw, b->P, (size_t)p * p * sizeof(double));
    if (lu_factor(b->Pw, p, b->iwork)) return -1;
    for (int j = 0; j < p; ++j) {
        double *col = b->Pinv + (size_t)p * j;
        memset(col, 0, (size_t)p * sizeof(double));
        col[j] = 1.0;
        lu_solve(b->Pw, p, b->iwork, col);
    }
    double N2 = 0.0;
    for (int i = 0; i < p * p; ++i) N2 += b->Pinv[i] * b->Pinv[i];
    double N = sqrt(N2);
    if (!isfinite(N)) return -1;
    *mu = mu0 * (1.0 - kap * N);
    if (grad) {
        for (int i = 0; i < p; ++i) /* P2 = Pinv^2, then Pw = Pinv^3 */
            for (int j = 0; j < p; ++j) {
                double s = 0.0;
                for (int l = 0; l < p; ++l) s += b->Pinv[i + p * l] * b->Pinv[l + p * j];
                b->P2[i + p * j] = s;
            }
        for (int i = 0; i < p; ++i)
            for (int j = 0; j < p; ++j) {
                double s = 0.0;
                for (int l = 0; l < p; ++l) s += b->P2[i + p * l] * b->Pinv[l + p * j];
                b->Pw[i + p * j] = s;
            }
        double g = mu0 * kap / N, gs = 0.0;
        int k = 0;
        for (int i = 0; i < p; ++i)
            for (int j = i; j < p; ++j, ++k) grad[b->d.pd_off + k] = g * (i == j ? 1.0 : 2.0) * b->Pw[i + p * j];
        for (int i = 0; i < p; ++i) gs += P0[i] * b->Pw[i + p * i];
        grad[b->d.s_idx] = g * gs;
    }
    return 0;
}

/* ---------------------------------------------------------------------------------------------- */
/* kernels                                                                                         */

static int call_rhs(block *b, const double *x, const double *u, double *out) {
    double mu = 0.0;
    if (aux_eval(b, x, &mu, NULL)) return -2;
    kernel *k = &b->krhs;
    k->arg[0] = x;
    k->arg[1] = u;
    k->arg[2] = b->par;
    k->arg[3] = &mu;
    k->res[0] = out;
    return kcall(k) ? -1 : 0;
}

static int call_event(block *b, const double *x, double *g) {
    kernel *k = &b->kev;
    k->arg[0] = x;
    k->arg[1] = b->par;
    k->res[0] = g;
    return kcall(k);
}

/* ---------------------------------------------------------------------------------------------- */
/* inputs at the stage nodes                                                                       */

/* fills every block's U (nodes x nu) and udot; returns 1 if a delayed time lies after t0 */
static int stage_inputs(engine *e, double t0, double h, double ref) {
    int inside = 0;
    const tableau *tb = &e->tb;
    for (int bi = 0; bi < e->nb; ++bi) {
        block *b = &e->b[bi];
        int nu = b->d.nu;
        for (int sl = 0; sl < b->d.nslots; ++sl) {
            int kind = b->slot_kind[sl], arg = b->slot_arg[sl], off = b->slot_off[sl];
            for (int nd = 0; nd < tb->nodes; ++nd) {
                double ts = t0 + tb->c[nd] * h;
                double *u = b->U + (size_t)nd * nu;
                if (kind == SLOT_DELAYED) {
                    chandesc *c = &e->ch[arg];
                    double T, Td;
                    sig_eval(&e->sg[c->delay_signal], ts, 0, 0, &T, &Td, NULL);
                    double tau = ts - T;
                    if (tau > t0) inside = 1;
                    if (nd == 0) {
                        hist_query(e, c->src_block, c->ncomp, e->chcomps[arg], tau, u + off, b->udot + off);
                        for (int i = 0; i < c->ncomp; ++i) b->udot[off + i] *= (1.0 - Td);
                    } else {
                        hist_query(e, c->src_block, c->ncomp, e->chcomps[arg], tau, u + off, NULL);
                    }
                } else if (kind == SLOT_DELAY_RATE) {
                    double Td, Tdd;
                    sig_eval(&e->sg[e->ch[arg].delay_signal], ts, 0, 0, NULL, &Td, &Tdd);
                    u[off] = Td;
                    if (nd == 0) b->udot[off] = Tdd;
                } else if (kind == SLOT_SIGNAL) {
                    if (arg < 0) {
                        u[off] = 0.0;
                        if (nd == 0) b->udot[off] = 0.0;
                    } else {
                        double v, d;
                        sig_eval(&e->sg[arg], ts, ref, 1, &v, &d, NULL);
                        u[off] = v;
                        if (nd == 0) b->udot[off] = d;
                    }
                } else { /* SLOT_MODE */
                    u[off] = (double)b->mode;
                    if (nd == 0) b->udot[off] = 0.0;
                }
            }
        }
    }
    return inside;
}

/* ---------------------------------------------------------------------------------------------- */
/* dense LU with partial pivoting (column-major, LAPACK's ipiv convention) */

static int lu_factor(double *S, int n, int *ipiv) {
    for (int k = 0; k < n; ++k) {
        int piv = k;
        double big = fabs(S[k + n * k]);
        for (int i = k + 1; i < n; ++i)
            if (fabs(S[i + n * k]) > big) { big = fabs(S[i + n * k]); piv = i; }
        ipiv[k] = piv + 1;
        if (big == 0.0) return k + 1;
        if (piv != k)
            for (int j = 0; j < n; ++j) {
                double t = S[k + n * j];
                S[k + n * j] = S[piv + n * j];
                S[piv + n * j] = t;
            }
        double inv = 1.0 / S[k + n * k];
        for (int i = k + 1; i < n; ++i) S[i + n * k] *= inv;
        const double *ck = S + (size_t)n * k;
        for (int j = k + 1; j < n; ++j) {
            double skj = S[k + n * j];
            if (skj == 0.0) continue;
            double *cj = S + (size_t)n * j;
            for (int i = k + 1; i < n; ++i) cj[i] -= ck[i] * skj;
        }
    }
    return 0;
}

static void lu_solve(const double *S, int n, const int *ipiv, double *b) {
    for (int k = 0; k < n; ++k) {
        int pk = ipiv[k] - 1;
        if (pk != k) {
            double t = b[k];
            b[k] = b[pk];
            b[pk] = t;
        }
    }
    for (int j = 0; j < n; ++j) { /* L y = b (unit lower), column-oriented */
        double bj = b[j];
        if (bj == 0.0) continue;
        const double *cj = S + (size_t)n * j;
        for (int i = j + 1; i < n; ++i) b[i] -= cj[i] * bj;
    }
    for (int j = n - 1; j >= 0; --j) { /* U x = y */
        const double *cj = S + (size_t)n * j;
        b[j] /= cj[j];
        double bj = b[j];
        for (int i = 0; i < j; ++i) b[i] -= cj[i] * bj;
    }
}

/* ---------------------------------------------------------------------------------------------- */
/* structured linear algebra of one block                                                          */

/* A0 = I/(gamma h) - J_frozen; S = Schur complement onto the core; Sherman-Morrison for mu. */
static int block_factor(block *b, double gh) {
    int ny = b->d.ny, nw = b->nw, nx = b->d.nx, info = 0;
    double *S = b->S;
    memset(S, 0, (size_t)ny * ny * sizeof(double));
    for (int i = 0; i < ny; ++i) S[i + ny * i] = 1.0 / gh;
    for (int c = 0; c < ny; ++c)
        for (cint nz = b->jyy_col[c]; nz < b->jyy_col[c + 1]; ++nz) S[b->jyy_row[nz] + ny * c] -= b->jyy[nz];
    if (nw) {
        for (int j = 0; j < nw; ++j) b->sig[j] = 1.0 / (1.0 / gh - b->dw[j]);
        int ng = b->d.ng, pg = b->d.pg;
        double *jw = b->tw; /* column c of dw/dy; stored row-major in jwy (rows contiguous for the solves) */
        for (int c = 0; c < ny; ++c) {
            memset(jw, 0, (size_t)nw * sizeof(double));
            if (pg > 0 && b->dg_col[c + 1] > b->dg_col[c]) {
                memset(b->H, 0, (size_t)pg * pg * sizeof(double));
                for (cint nz = b->dg_col[c]; nz < b->dg_col[c + 1]; ++nz) {
                    cint l = b->dg_row[nz];
                    int r = (int)(l % ng), jc = (int)(l / ng);
                    double v = b->dG[nz];
                    for (int i = 0; i < pg; ++i) b->H[i + pg * jc] += b->G[r + ng * i] * v;
                }
                for (int j = 0; j < nw; ++j) {
                    int a = b->gram_a[j], bb = b->gram_b[j];
                    if (a >= 0) jw[j] = b->H[a + pg * bb] + b->H[bb + pg * a];
                }
            }
            for (int j = 0; j < nw; ++j) {
                b->jwy[(size_t)ny * j + c] = jw[j];
                double tj = b->sig[j] * jw[j];
                if (tj == 0.0) continue;
                for (cint nz = b->jyw_col[j]; nz < b->jyw_col[j + 1]; ++nz) S[b->jyw_row[nz] + ny * c] -= b->jyw[nz] * tj;
            }
        }
    }
    for (int i = 0; i < ny * ny; ++i)
        if (!isfinite(S[i])) return -1;
    info = lu_factor(S, ny, b->ipiv);
    if (info != 0) return -1;
    (void)nx;
    return 0;
}

/* x := A0^-1 x (in place, x of length nx) */
static void block_solve0(block *b, double *x) {
    int ny = b->d.ny, nw = b->nw;
    double *xy = x, *xw = x + ny;
    memcpy(b->by, xy, (size_t)ny * sizeof(double));
    for (int j = 0; j < nw; ++j) {
        double tj = b->sig[j] * xw[j];
        b->tw[j] = tj;
        if (tj == 0.0) continue;
        for (cint nz = b->jyw_col[j]; nz < b->jyw_col[j + 1]; ++nz) b->by[b->jyw_row[nz]] += b->jyw[nz] * tj;
    }
    lu_solve(b->S, ny, b->ipiv, b->by);
    memcpy(xy, b->by, (size_t)ny * sizeof(double));
    for (int j = 0; j < nw; ++j) {
        double s = xw[j];
        const double *row = b->jwy + (size_t)ny * j;
        for (int c = 0; c < ny; ++c) s += row[c] * xy[c];
        xw[j] = b->sig[j] * s;
    }
}

/* x := A^-1 x with A = A0 - Ja Ga */
static void block_solve(block *b, double *x) {
    block_solve0(b, x);
    if (b->naux) {
        int nx = b->d.nx;
        double gx = 0.0;
        for (int i = 0; i < nx; ++i) gx += b->ga[i] * x[i];
        double w = gx / b->cm;
        for (int i = 0; i < nx; ++i) x[i] += b->Z[i] * w;
    }
}

/* ---------------------------------------------------------------------------------------------- */
/* one Rosenbrock step of every block; returns 0, or -1 on a kernel/factorisation failure          */

static int do_step(engine *e, double h, double *errsq) {
    const tableau *tb = &e->tb;
    int s = tb->stages;
    double gh = tb->gamma * h;
    *errsq = 0.0;
    for (int bi = 0; bi < e->nb; ++bi) {
        block *b = &e->b[bi];
        int nx = b->d.nx, nu = b->d.nu;
        double *x0 = e->x + b->off, *k = e->k; /* k: stages x nx for this block */
        double mu = 0.0;
        if (b->naux) {
            memset(b->ga, 0, (size_t)nx * sizeof(double));
            if (aux_eval(b, x0, &mu, b->ga)) return -2;
        }
        kernel *kj = &b->kjac;
        kj->arg[0] = x0;
        kj->arg[1] = b->U; /* node 0 */
        kj->arg[2] = b->par;
        kj->arg[3] = &mu;
        kj->arg[4] = b->udot;
        kj->res[0] = b->f0;
        kj->res[1] = b->ft;
        kj->res[2] = b->jyy;
        kj->res[3] = b->jyw;
        kj->res[4] = b->dw;
        kj->res[5] = b->ja;
        kj->res[6] = b->G;
        kj->res[7] = b->dG;
        if (kcall(kj)) return -1;
        if (block_factor(b, gh)) return -1;
        if (b->naux) {
            memcpy(b->Z, b->ja, (size_t)nx * sizeof(double));
            block_solve0(b, b->Z);
            double gz = 0.0;
            for (int i = 0; i < nx; ++i) gz += b->ga[i] * b->Z[i];
            b->cm = 1.0 - gz;
            if (!(fabs(b->cm) > 0.0) || !isfinite(b->cm)) return -1;
        }
        for (int i = 0; i < s; ++i) {
            double *ki = k + (size_t)i * nx, *rhs = e->rhs;
            if (i == 0) {
                memcpy(rhs, b->f0, (size_t)nx * sizeof(double));
            } else {
                for (int m = 0; m < nx; ++m) {
                    double v = x0[m];
                    for (int j = 0; j < i; ++j) v += tb->A[i * s + j] * k[(size_t)j * nx + m];
                    e->y[m] = v;
                }
                int rc = call_rhs(b, e->y, b->U + (size_t)tb->node[i] * nu, rhs);
                if (rc) return rc;
            }
            double dh = tb->D[i] * h, ih = 1.0 / h;
            for (int m = 0; m < nx; ++m) {
                double v = 0.0;
                for (int j = 0; j < i; ++j) v += tb->CC[i * s + j] * k[(size_t)j * nx + m];
                ki[m] = rhs[m] + dh * b->ft[m] + v * ih;
            }
            block_solve(b, ki);
        }
        double *x1 = e->x1 + b->off, *c3 = e->c3 + b->off, *c4 = e->c4 + b->off;
        double atol = e->o.atol, rtol = e->o.rtol, es = 0.0;
        for (int m = 0; m < nx; ++m) {
            double v = x0[m], er = 0.0, a3 = 0.0, a4 = 0.0;
            for (int j = 0; j < s; ++j) {
                double kj_ = k[(size_t)j * nx + m];
                v += tb->M[j] * kj_;
                er += tb->E[j] * kj_;
                a3 += tb->d3[j] * kj_;
                a4 += tb->d4[j] * kj_;
            }
            x1[m] = v;
            c3[m] = a3;
            c4[m] = a4;
            double sc = atol + rtol * fmax(fabs(x0[m]), fabs(v));
            es += (er / sc) * (er / sc);
        }
        *errsq += es;
    }
    return 0;
}

/* ---------------------------------------------------------------------------------------------- */
/* event location on the dense output (Brent's method)                                             */

static double gap_at(engine *e, block *b, double s) {
    int nx = b->d.nx;
    double *y = e->y, g = 0.0;
    const double *x0 = e->x + b->off, *x1 = e->x1 + b->off, *c3 = e->c3 + b->off, *c4 = e->c4 + b->off;
    for (int m = 0; m < nx; ++m) y[m] = dense_v(x0[m], x1[m], c3[m], c4[m], s);
    call_event(b, y, &g);
    return g;
}

static double brent_root(engine *e, block *b, double a, double bb, double fa, double fb, double xtol) {
    double c = a, fc = fa, d = bb - a, ee = d;
    for (int it = 0; it < 200; ++it) {
        if ((fb > 0 && fc > 0) || (fb < 0 && fc < 0)) {
            c = a;
            fc = fa;
            d = ee = bb - a;
        }
        if (fabs(fc) < fabs(fb)) {
            a = bb; bb = c; c = a;
            fa = fb; fb = fc; fc = fa;
        }
        double tol = 2.0 * 2.220446049250313e-16 * fabs(bb) + 0.5 * xtol, m = 0.5 * (c - bb);
        if (fabs(m) <= tol || fb == 0.0) return bb;
        if (fabs(ee) >= tol && fabs(fa) > fabs(fb)) {
            double p, q, r, s = fb / fa;
            if (a == c) {
                p = 2.0 * m * s;
                q = 1.0 - s;
            } else {
                q = fa / fc;
                r = fb / fc;
                p = s * (2.0 * m * q * (q - r) - (bb - a) * (r - 1.0));
                q = (q - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if (p > 0) q = -q; else p = -p;
            if (2.0 * p < fmin(3.0 * m * q - fabs(tol * q), fabs(ee * q))) {
                ee = d;
                d = p / q;
            } else {
                d = m;
                ee = m;
            }
        } else {
            d = m;
            ee = m;
        }
        a = bb;
        fa = fb;
        bb += (fabs(d) > tol) ? d : (m > 0 ? tol : -tol);
        fb = gap_at(e, b, bb);
    }
    return bb;
}

/* ---------------------------------------------------------------------------------------------- */
/* public API                                                                                      */

int cac_engine_abi(void) { return CAC_ENGINE_ABI; }

void cac_engine_free(engine *e);

engine *cac_engine_new(int nb, const blockdesc *bd, int nc, const chandesc *cd, int ns, const sigdesc *sd, int nbp,
                       const double *bps, const tableau *tb, const options *o) {
    engine *e = (engine *)xcalloc(1, sizeof(engine));
    if (!e) return NULL;
    e->nb = nb;
    e->nc = nc;
    e->ns = ns;
    e->o = *o;
    /* tableau */
    int s = tb->stages, nn = tb->nodes;
    e->tb = *tb;
    e->tbmem = dup_d(NULL, (size_t)(2 * s * s + 5 * s + nn));
    e->tbint = dup_i(tb->node, (size_t)s);
    if (!e->tbmem || !e->tbint) goto fail;
    {
        double *m = e->tbmem;
        memcpy(m, tb->A, (size_t)s * s * sizeof(double)); e->tb.A = m; m += s * s;
        memcpy(m, tb->CC, (size_t)s * s * sizeof(double)); e->tb.CC = m; m += s * s;
        memcpy(m, tb->D, (size_t)s * sizeof(double)); e->tb.D = m; m += s;
        memcpy(m, tb->M, (size_t)s * sizeof(double)); e->tb.M = m; m += s;
        memcpy(m, tb->E, (size_t)s * sizeof(double)); e->tb.E = m; m += s;
        memcpy(m, tb->d3, (size_t)s * sizeof(double)); e->tb.d3 = m; m += s;
        memcpy(m, tb->d4, (size_t)s * sizeof(double)); e->tb.d4 = m; m += s;
        memcpy(m, tb->c, (size_t)nn * sizeof(double)); e->tb.c = m;
        e->tb.node = e->tbint;
    }
    /* signals */
    e->sg = (sigdesc *)xcalloc((size_t)ns, sizeof(sigdesc));
    e->sgmem = (double **)xcalloc((size_t)ns, sizeof(double *));
    e->sgint = (int **)xcalloc((size_t)ns, sizeof(int *));
    if (!e->sg || !e->sgmem || !e->sgint) goto fail;
    for (int i = 0; i < ns; ++i) {
        const sigdesc *q = &sd[i];
        int np = q->npieces, nsn = q->soff[np];
        double *m = dup_d(NULL, (size_t)(np + 1 + np + 4 * np + 3 * nsn));
        int *mi = dup_i(q->soff, (size_t)np + 1);
        if (!m || !mi) goto fail;
        e->sgmem[i] = m;
        e->sgint[i] = mi;
        sigdesc *g = &e->sg[i];
        *g = *q;
        memcpy(m, q->breaks, (size_t)(np + 1) * sizeof(double)); g->breaks = m; m += np + 1;
        memcpy(m, q->tref, (size_t)np * sizeof(double)); g->tref = m; m += np;
        memcpy(m, q->poly, (size_t)4 * np * sizeof(double)); g->poly = m; m += 4 * np;
        if (nsn) {
            memcpy(m, q->sa, (size_t)nsn * sizeof(double));
            memcpy(m + nsn, q->sw, (size_t)nsn * sizeof(double));
            memcpy(m + 2 * nsn, q->sp, (size_t)nsn * sizeof(double));
        }
        g->sa = m; g->sw = m + nsn; g->sp = m + 2 * nsn;
        g->soff = mi;
    }
    /* channels */
    e->ch = (chandesc *)xcalloc((size_t)nc, sizeof(chandesc));
    e->chcomps = (int **)xcalloc((size_t)nc, sizeof(int *));
    if (!e->ch || !e->chcomps) goto fail;
    for (int i = 0; i < nc; ++i) {
        e->ch[i] = cd[i];
        e->chcomps[i] = dup_i(cd[i].comps, (size_t)cd[i].ncomp);
        if (!e->chcomps[i]) goto fail;
        e->ch[i].comps = e->chcomps[i];
    }
    /* breakpoints (the last one is t_end) */
    e->nbp = nbp;
    e->bps = dup_d(bps, (size_t)nbp);
    if (!e->bps) goto fail;
    /* blocks */
    e->b = (block *)xcalloc((size_t)nb, sizeof(block));
    if (!e->b) goto fail;
    int off = 0, nxmax = 0;
    for (int bi = 0; bi < nb; ++bi) {
        block *b = &e->b[bi];
        const blockdesc *d = &bd[bi];
        b->d = *d;
        int nx = d->nx, ny = d->ny, nw = nx - ny, nu = d->nu;
        b->nw = nw;
        b->naux = d->aux_kind != AUX_NONE;
        b->off = off;
        off += nx;
        if (nx > nxmax) nxmax = nx;
        if (kernel_init(&b->krhs, d->rhs, d->rhs_work) || kernel_init(&b->kjac, d->jac, d->jac_work) ||
            kernel_init(&b->kev, d->events ? d->event : NULL, d->events ? d->event_work : NULL))
            goto fail;
        b->par = dup_d(d->par, (size_t)d->npar);
        b->x0 = dup_d(d->x0, (size_t)nx);
        b->jyy_col = dup_c(d->jyy_col, (size_t)ny + 1);
        b->jyy_row = dup_c(d->jyy_row, (size_t)d->jyy_col[ny]);
        b->jyw_col = dup_c(d->jyw_col, (size_t)nw + 1);
        b->jyw_row = dup_c(d->jyw_row, (size_t)d->jyw_col[nw]);
        b->dg_col = dup_c(d->dg_col, (size_t)ny + 1);
        b->dg_row = dup_c(d->dg_row, (size_t)d->dg_col[ny]);
        b->gram_a = dup_i(d->gram_a, (size_t)nw);
        b->gram_b = dup_i(d->gram_b, (size_t)nw);
        b->slot_kind = dup_i(d->slot_kind, (size_t)d->nslots);
        b->slot_arg = dup_i(d->slot_arg, (size_t)d->nslots);
        b->slot_off = dup_i(d->slot_off, (size_t)d->nslots);
        int ng = d->ng, pg = d->pg, p = d->aux_p;
        b->f0 = dup_d(NULL, (size_t)nx);
        b->ft = dup_d(NULL, (size_t)nx);
        b->jyy = dup_d(NULL, (size_t)d->jyy_col[ny]);
        b->jyw = dup_d(NULL, (size_t)d->jyw_col[nw]);
        b->dw = dup_d(NULL, (size_t)nw);
        b->ja = dup_d(NULL, (size_t)nx);
        b->G = dup_d(NULL, (size_t)ng * pg);
        b->dG = dup_d(NULL, (size_t)d->dg_col[ny]);
        b->jwy = dup_d(NULL, (size_t)nw * ny);
        b->sig = dup_d(NULL, (size_t)nw);
        b->S = dup_d(NULL, (size_t)ny * ny);
        b->ipiv = dup_i(NULL, (size_t)ny);
        b->Z = dup_d(NULL, (size_t)nx);
        b->ga = dup_d(NULL, (size_t)nx);
        b->H = dup_d(NULL, (size_t)pg * pg);
        b->tw = dup_d(NULL, (size_t)nw);
        b->by = dup_d(NULL, (size_t)ny);
        b->U = dup_d(NULL, (size_t)tb->nodes * nu);
        b->udot = dup_d(NULL, (size_t)nu);
        b->P = dup_d(NULL, (size_t)p * p);
        b->Pw = dup_d(NULL, (size_t)p * p);
        b->Pinv = dup_d(NULL, (size_t)p * p);
        b->P2 = dup_d(NULL, (size_t)p * p + 2 * (size_t)p);
        b->evec = dup_d(NULL, (size_t)p);
        b->eval = dup_d(NULL, (size_t)p);
        b->iwork = dup_i(NULL, (size_t)(p > 1 ? p : 1));
        if (!b->par || !b->x0 || !b->f0 || !b->S || !b->U || !b->iwork) goto fail;
        b->mode = 0;
        b->gap_prev = -1.0;
    }
    e->nx = off;
    e->x = dup_d(NULL, (size_t)off);
    e->xprev = dup_d(NULL, (size_t)off);
    e->x1 = dup_d(NULL, (size_t)off);
    e->x1n = dup_d(NULL, (size_t)off);
    e->c3 = dup_d(NULL, (size_t)off);
    e->c4 = dup_d(NULL, (size_t)off);
    e->tmp = dup_d(NULL, (size_t)off);
    e->k = dup_d(NULL, (size_t)tb->stages * nxmax);
    e->y = dup_d(NULL, (size_t)nxmax);
    e->fy = dup_d(NULL, (size_t)nxmax);
    e->rhs = dup_d(NULL, (size_t)nxmax);
    e->yerr = dup_d(NULL, (size_t)nxmax);
    if (!e->x || !e->k || !e->y || !e->rhs) goto fail;
    for (int bi = 0; bi < nb; ++bi) memcpy(e->x + e->b[bi].off, e->b[bi].x0, (size_t)e->b[bi].d.nx * sizeof(double));
    memcpy(e->xprev, e->x, (size_t)off * sizeof(double));
    e->t = 0.0;
    e->h = fmin(o->h0, o->hmax);
    e->errold = 1.0;
    e->hold = e->h;
    e->first = 1;
    e->reject = 0;
    e->ib = 0;
    e->status = ST_RUNNING;
    e->fail_index = -1;
    e->fail_block = -1;
    for (int bi = 0; bi < nb; ++bi) {
        block *b = &e->b[bi];
        if (b->d.events) {
            double g = 0.0;
            if (call_event(b, e->x + b->off, &g)) goto fail;
            b->gap_prev = g;
        }
    }
    return e;
fail:
    cac_engine_free(e);
    return NULL;
}

void cac_engine_free(engine *e) {
    if (!e) return;
    if (e->b) {
        for (int bi = 0; bi < e->nb; ++bi) {
            block *b = &e->b[bi];
            kernel_free(&b->krhs);
            kernel_free(&b->kjac);
            kernel_free(&b->kev);
            void *ptrs[] = {b->par, b->x0, b->jyy_col, b->jyy_row, b->jyw_col, b->jyw_row, b->dg_col, b->dg_row,
                            b->gram_a, b->gram_b, b->slot_kind, b->slot_arg, b->slot_off, b->f0, b->ft, b->jyy,
                            b->jyw, b->dw, b->ja, b->G, b->dG, b->jwy, b->sig, b->S, b->ipiv, b->Z, b->ga, b->H,
                            b->tw, b->by, b->U, b->udot, b->P, b->Pw, b->Pinv, b->P2, b->evec, b->eval, b->iwork,
                            b->ht, b->hh, b->hc};
            for (size_t i = 0; i < sizeof(ptrs) / sizeof(ptrs[0]); ++i) free(ptrs[i]);
        }
        free(e->b);
    }
    if (e->sg) free(e->sg);
    if (e->sgmem) { for (int i = 0; i < e->ns; ++i) free(e->sgmem[i]); free(e->sgmem); }
    if (e->sgint) { for (int i = 0; i < e->ns; ++i) free(e->sgint[i]); free(e->sgint); }
    if (e->chcomps) { for (int i = 0; i < e->nc; ++i) free(e->chcomps[i]); free(e->chcomps); }
    free(e->ch);
    free(e->bps);
    free(e->tbmem);
    free(e->tbint);
    void *ptrs[] = {e->x, e->xprev, e->x1, e->x1n, e->c3, e->c4, e->tmp, e->k, e->y, e->fy, e->rhs, e->yerr,
                    e->ev_t, e->ev_b, e->ev_mode};
    for (size_t i = 0; i < sizeof(ptrs) / sizeof(ptrs[0]); ++i) free(ptrs[i]);
    free(e);
}

static int record_event(engine *e, double t, int bi, int mode) {
    if (e->nev == e->evcap) {
        int cap = e->evcap ? 2 * e->evcap : 16;
        double *nt = (double *)realloc(e->ev_t, (size_t)cap * sizeof(double));
        if (!nt) return -1;
        e->ev_t = nt;
        int *nb = (int *)realloc(e->ev_b, (size_t)cap * sizeof(int));
        if (!nb) return -1;
        e->ev_b = nb;
        int *nm = (int *)realloc(e->ev_mode, (size_t)cap * sizeof(int));
        if (!nm) return -1;
        e->ev_mode = nm;
        e->evcap = cap;
    }
    e->ev_t[e->nev] = t;
    e->ev_b[e->nev] = bi;
    e->ev_mode[e->nev] = mode;
    e->nev++;
    return 0;
}

static int fail(engine *e, int status, int index) {
    e->status = status;
    e->fail_t = e->t;
    e->fail_h = e->h;
    e->fail_index = index;
    return status;
}

static int argmax_rel(engine *e, const double *x, const double *xref, int use_diff) {
    int best = 0;
    double bv = -1.0;
    for (int i = 0; i < e->nx; ++i) {
        double v = use_diff ? fabs(x[i] - xref[i]) / (e->o.atol + e->o.rtol * fabs(x[i]))
                            : fabs(x[i]) / (fabs(x[i]) + 1.0);
        if (!(v <= bv)) { bv = v; best = i; }
        if (isnan(v)) return i;
    }
    return best;
}

/* integrate until t >= t_stop (after an accepted step), the end, or a failure */
int cac_engine_run(engine *e, double t_stop) {
    const options *o = &e->o;
    const tableau *tb = &e->tb;
    int nx = e->nx;
    double t_end = o->t_end, hmin_abs = o->hmin_rel;
    double expo = 1.0 / (double)(tb->err_order + 1);
    if (e->status != ST_RUNNING) return e->status;
    while (e->t < t_end) {
        double t = e->t, h = e->h;
        if (e->steps >= o->max_steps) return fail(e, ST_MAX_STEPS, argmax_rel(e, e->x, e->xprev, 1));
        while (e->ib < e->nbp && e->bps[e->ib] <= t + o->bp_tol) e->ib++;
        double tbp = e->ib < e->nbp ? e->bps[e->ib] : t_end;
        h = fmin(h, o->hmax);
        int land = t + h >= tbp - 1e-12;
        if (land) h = tbp - t;
        e->h = h;
        double ref = t + 0.5 * h, errsq = 0.0, err;
        e->prov = 0;
        int inside = stage_inputs(e, t, h, ref);
        int rc = do_step(e, h, &errsq);
        e->step_calls++;
        err = rc ? NAN : sqrt(errsq / nx);
        if (rc == -2) e->aux_failures++;
        if (inside && isfinite(err)) {
            int ok = 0;
            for (int it = 0; it < o->max_delay_iters; ++it) {
                memcpy(e->x1n, e->x1, (size_t)nx * sizeof(double));
                e->prov = 1;
                e->prov_t0 = t;
                e->prov_h = h;
                stage_inputs(e, t, h, ref);
                /* the inputs were taken from the previous iterate's polynomial; the step may now overwrite it */
                rc = do_step(e, h, &errsq);
                e->step_calls++;
                e->delay_iterations++;
                err = rc ? NAN : sqrt(errsq / nx);
                if (!isfinite(err)) break;
                double chg = 0.0;
                for (int m = 0; m < nx; ++m) {
                    double v = fabs(e->x1[m] - e->x1n[m]) / (o->atol + o->rtol * fabs(e->x1[m]));
                    if (!(v <= chg)) chg = v;
                }
                if (chg < o->delay_iter_tol) { ok = 1; break; }
            }
            e->prov = 0;
            if (!ok && isfinite(err)) {
                e->rejected++;
                e->h = h * o->delay_fail_shrink;
                e->reject = 1;
                if (e->h < hmin_abs * fmax(1.0, t)) return fail(e, ST_DELAY_ITER, -1);
                continue;
            }
        }
        int finite = isfinite(err);
        if (finite)
            for (int m = 0; m < nx; ++m)
                if (!isfinite(e->x1[m])) { finite = 0; break; }
        if (!finite) {
            int bad = -1;
            for (int m = 0; m < nx; ++m)
                if (!isfinite(e->x1[m])) { bad = m; break; }
            e->nonfinite_rejections++;
            e->rejected++;
            e->h = h * o->nonfinite_shrink;
            e->reject = 1;
            if (o->fixed_step) return fail(e, ST_NONFINITE, bad);
            if (e->h < hmin_abs * fmax(1.0, t)) return fail(e, ST_NONFINITE, bad);
            continue;
        }
        if (!o->fixed_step && err > 1.0) {
            e->rejected++;
            double fac = fmax(o->fac_min, fmin(o->fac_max, pow(err, expo) / o->safety));
            e->h = h / fac;
            e->reject = 1;
            if (e->h < hmin_abs * fmax(1.0, t)) return fail(e, ST_UNDERFLOW, argmax_rel(e, e->x1, NULL, 0));
            continue;
        }
        /* events: retake the step so that it ends on the earliest sign change */
        double g1[64];
        int retake = 0;
        double smin = 2.0;
        for (int bi = 0; bi < e->nb && bi < 64; ++bi) {
            block *b = &e->b[bi];
            if (!b->d.events) continue;
            call_event(b, e->x1 + b->off, &g1[bi]);
            int crossing = (b->mode == 0 && g1[bi] > 0.0) || (b->mode == 1 && g1[bi] < 0.0);
            if (crossing && h > 1e-12) {
                double g0 = gap_at(e, b, 0.0);
                if (g0 * g1[bi] < 0.0) {
                    double ss = brent_root(e, b, 0.0, 1.0, g0, g1[bi], o->event_xtol);
                    if (ss * h > 1e-11 && ss < 1.0 - 1e-9 && ss < smin) { smin = ss; retake = 1; }
                }
            }
        }
        if (retake) {
            e->h = smin * h;
            continue;
        }
        /* accept */
        for (int bi = 0; bi < e->nb; ++bi) {
            block *b = &e->b[bi];
            if (hist_append(b, t, h, e->x + b->off, e->x1 + b->off, e->c3 + b->off, e->c4 + b->off))
                return fail(e, ST_ALLOC, -1);
        }
        double t_new = land ? tbp : t + h;
        e->steps++;
        for (int m = 0; m < nx; ++m)
            if (fabs(e->x1[m]) > o->blowup) {
                memcpy(e->xprev, e->x, (size_t)nx * sizeof(double));
                memcpy(e->x, e->x1, (size_t)nx * sizeof(double));
                e->t = t_new;
                return fail(e, ST_BLOWUP, argmax_rel(e, e->x1, NULL, 0));
            }
        for (int bi = 0; bi < e->nb && bi < 64; ++bi) {
            block *b = &e->b[bi];
            if (!b->d.events) continue;
            double g = g1[bi];
            if ((b->mode == 0 && g > -1e-9 && b->gap_prev <= 0.0 && g >= b->gap_prev) ||
                (b->mode == 1 && g < 1e-9 && b->gap_prev >= 0.0 && g <= b->gap_prev)) {
                b->mode = 1 - b->mode;
                if (record_event(e, t_new, bi, b->mode)) return fail(e, ST_ALLOC, -1);
            }
            b->gap_prev = g;
        }
        /* step size proposal: Gustafsson's predictive controller */
        double hnew = h;
        if (!o->fixed_step) {
            double ef = fmax(err, o->err_floor);
            double fac = fmax(o->fac_min, fmin(o->fac_max, pow(ef, expo) / o->safety));
            hnew = h / fac;
            if (!e->first) {
                double facp = (e->hold / h) * pow(ef * ef / e->errold, expo) / o->safety;
                facp = fmax(o->fac_min, fmin(o->fac_max, facp));
                hnew = h / fmax(fac, facp);
            }
            e->first = 0;
            e->hold = h;
            e->errold = fmax(o->errold_floor, err);
            if (e->reject) hnew = fmin(hnew, h);
        }
        e->reject = 0;
        memcpy(e->xprev, e->x, (size_t)nx * sizeof(double));
        memcpy(e->x, e->x1, (size_t)nx * sizeof(double));
        e->t = t_new;
        if (land && e->ib < e->nbp - 1) e->ib++;
        e->h = o->fixed_step ? o->h0 : hnew;
        if (e->t >= t_stop) return ST_RUNNING;
    }
    e->status = ST_DONE;
    return ST_DONE;
}

/* ---------------------------------------------------------------------------------------------- */
/* read-out                                                                                        */

typedef struct {
    double t, h, fail_t, fail_h;
    long steps, rejected, step_calls, delay_iterations, nonfinite_rejections, aux_failures;
    int status, fail_index, nev;
} report;

void cac_engine_report(engine *e, report *r) {
    r->t = e->t;
    r->h = e->h;
    r->fail_t = e->fail_t;
    r->fail_h = e->fail_h;
    r->steps = e->steps;
    r->rejected = e->rejected;
    r->step_calls = e->step_calls;
    r->delay_iterations = e->delay_iterations;
    r->nonfinite_rejections = e->nonfinite_rejections;
    r->aux_failures = e->aux_failures;
    r->status = e->status;
    r->fail_index = e->fail_index;
    r->nev = e->nev;
}

int cac_engine_history(engine *e, int bi, const double **t, const double **h, const double **coef) {
    block *b = &e->b[bi];
    *t = b->ht;
    *h = b->hh;
    *coef = b->hc;
    return b->hn;
}

void cac_engine_events(engine *e, double *t, int *blk, int *mode) {
    for (int i = 0; i < e->nev; ++i) {
        t[i] = e->ev_t[i];
        blk[i] = e->ev_b[i];
        mode[i] = e->ev_mode[i];
    }
}

void cac_engine_state(engine *e, double *x) { memcpy(x, e->x, (size_t)e->nx * sizeof(double)); }

/* evaluate mu (and its gradient over the block state) at x: a test hook for the LAPACK path */
int cac_engine_aux(engine *e, int bi, const double *x, double *mu, double *grad) {
    block *b = &e->b[bi];
    if (grad) memset(grad, 0, (size_t)b->d.nx * sizeof(double));
    return aux_eval(b, x, mu, grad);
}
