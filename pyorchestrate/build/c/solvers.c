/* Fixed-step ODE integrators for the generic FMU wrapper (fmi2cs.c): classical RK4 and linearly implicit
 * Rosenbrock methods (ROS2, ROS3, RODAS3), a dense LU with partial pivoting and a Cholesky factorisation. They
 * know nothing of FMI or of any model: the right-hand side and the linear algebra of a step come as callbacks,
 * the work arrays from the caller. */
#include <math.h>

#include "solvers.h"

/* one RK4 step; returns 0, 1 (evaluation failed) or 2 + index of the first non-finite state */
int rk4_step(OdeFn f, void *ctx, int n, double t, double h, double *x, SolverWork *w) {
    int i;
    if (f(ctx, t, x, w->k1)) return 1;
    for (i = 0; i < n; i++) w->xt[i] = x[i] + 0.5 * h * w->k1[i];
    if (f(ctx, t + 0.5 * h, w->xt, w->k2)) return 1;
    for (i = 0; i < n; i++) w->xt[i] = x[i] + 0.5 * h * w->k2[i];
    if (f(ctx, t + 0.5 * h, w->xt, w->k3)) return 1;
    for (i = 0; i < n; i++) w->xt[i] = x[i] + h * w->k3[i];
    if (f(ctx, t + h, w->xt, w->k4)) return 1;
    for (i = 0; i < n; i++) {
        x[i] += h / 6.0 * (w->k1[i] + 2.0 * w->k2[i] + 2.0 * w->k3[i] + w->k4[i]);
    }
    for (i = 0; i < n; i++)
        if (!isfinite(x[i])) return 2 + i;
    return 0;
}

#define G2 1.70710678118654752440084436210485 /* ROS2: 1 + 1/sqrt(2) */
#define G3 0.43586652150845899941601945119356 /* ROS3 */
const Tableau ROSENBROCK_TABLEAUX[3] = {
    /* ROS2: order 2, L-stable, 2 stages, 2 f evaluations (Verwer et al. 1999) */
    {2, G2, {1.0 / G2}, {-2.0 / G2}, {1.5 / G2, 0.5 / G2}, {0.0, 1.0}, {G2, -G2}, {1, 1}},
    /* ROS3: order 3, L-stable, 3 stages, 2 f evaluations (Sandu et al. 1997) */
    {3, G3, {1.0, 1.0, 0.0},
     {-1.0156171083877702091975600115545, 4.0759956452537699824805835358067, 9.2076794298330791242156818474003},
     {1.0, 6.1697947043828245592553615689730, -0.42772256543218573326238373806514},
     {0.0, G3, G3}, {G3, 0.24291996454816804366592249683314, 2.1851380027664058511513169485832}, {1, 1, 0}},
    /* RODAS3: order 3, L-stable and stiffly accurate, 4 stages, 3 f evaluations (Sandu et al. 1997) */
    {4, 0.5, {0.0, 2.0, 0.0, 2.0, 0.0, 1.0}, {4.0, 1.0, -1.0, 1.0, -1.0, -8.0 / 3.0}, {2.0, 0.0, 1.0, 1.0},
     {0.0, 0.0, 1.0, 1.0}, {0.5, 1.5, 0.0, 0.0}, {1, 0, 1, 1}},
};

/* LU factorisation with partial pivoting of the column-major n x n matrix a (in place); 0 or 1: singular */
int lu_factor(double *a, int *piv, int n) {
    int i, j, k, p;
    for (k = 0; k < n; k++) {
        double big = 0.0, v;
        p = k;
        for (i = k; i < n; i++)
            if (fabs(a[i + n * k]) > big) { big = fabs(a[i + n * k]); p = i; }
        if (!(big > 0.0) || !isfinite(big)) return 1;
        piv[k] = p;
        if (p != k)
            for (j = 0; j < n; j++) { v = a[k + n * j]; a[k + n * j] = a[p + n * j]; a[p + n * j] = v; }
        for (i = k + 1; i < n; i++) a[i + n * k] /= a[k + n * k];
        for (j = k + 1; j < n; j++) {
            v = a[k + n * j];
            if (v != 0.0)
                for (i = k + 1; i < n; i++) a[i + n * j] -= a[i + n * k] * v;
        }
    }
    return 0;
}

/* solve (LU) y = b in place (b becomes y) with the factors and pivots of lu_factor */
void lu_solve(const double *a, const int *piv, int n, double *b) {
    int i, k;
    double v;
    for (k = 0; k < n; k++) /* the row swaps (applied to whole rows of the factors) first ... */
        if (piv[k] != k) { v = b[k]; b[k] = b[piv[k]]; b[piv[k]] = v; }
    for (k = 0; k < n; k++) /* ... then L y = P b and U x = y */
        for (i = k + 1; i < n; i++) b[i] -= a[i + n * k] * b[k];
    for (k = n - 1; k >= 0; k--) {
        b[k] /= a[k + n * k];
        for (i = 0; i < k; i++) b[i] -= a[i + n * k] * b[k];
    }
}

/* Cholesky: a = L L', L in the lower triangle of a (the upper one is not read) */
int chol_factor(double *a, int n) {
    int i, j, k;
    for (j = 0; j < n; j++) {
        double d = a[j + n * j];
        for (k = 0; k < j; k++) d -= a[j + n * k] * a[j + n * k];
        if (!(d > 0.0) || !isfinite(d)) return 1;
        d = sqrt(d);
        a[j + n * j] = d;
        for (i = j + 1; i < n; i++) {
            double v = a[i + n * j];
            for (k = 0; k < j; k++) v -= a[i + n * k] * a[j + n * k];
            a[i + n * j] = v / d;
        }
    }
    return 0;
}

void chol_solve(const double *a, int n, double *b) {
    int i, k;
    for (i = 0; i < n; i++) { /* L y = b */
        for (k = 0; k < i; k++) b[i] -= a[i + n * k] * b[k];
        b[i] /= a[i + n * i];
    }
    for (i = n - 1; i >= 0; i--) { /* L' x = y */
        for (k = i + 1; k < n; k++) b[i] -= a[k + n * i] * b[k];
        b[i] /= a[i + n * i];
    }
}

/* one Rosenbrock step with tableau tb; returns 0, 1 (evaluation failed or singular matrix) or 2 + index
 * of the first non-finite state */
int rosenbrock_step(OdeFn f, PrepareFn prepare, SolveFn solve, void *ctx, int n, const Tableau *tb, double t,
                    double h, double *x, SolverWork *w) {
    int i, j, st;
    if (prepare(ctx, t, x, 1.0 / (tb->gamma * h), w->fcn, w->ft)) return 1;
    for (st = 0; st < tb->s; st++) {
        const int off = st * (st - 1) / 2;
        if (st > 0 && tb->newf[st]) {
            for (i = 0; i < n; i++) {
                double v = x[i];
                for (j = 0; j < st; j++) v += tb->a[off + j] * w->rk[j][i];
                w->xt[i] = v;
            }
            if (f(ctx, t + tb->alpha[st] * h, w->xt, w->fcn)) return 1;
        }
        for (i = 0; i < n; i++) {
            double v = w->fcn[i] + tb->gam[st] * h * w->ft[i];
            for (j = 0; j < st; j++) v += tb->c[off + j] / h * w->rk[j][i];
            w->rk[st][i] = v;
        }
        solve(ctx, w->rk[st]);
    }
    for (i = 0; i < n; i++)
        for (j = 0; j < tb->s; j++) x[i] += tb->m[j] * w->rk[j][i];
    for (i = 0; i < n; i++)
        if (!isfinite(x[i])) return 2 + i;
    return 0;
}
