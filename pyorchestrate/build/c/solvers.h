/* Fixed-step ODE integrators (solvers.c), independent of FMI and of any model. */
#ifndef PYORCH_SOLVERS_H
#define PYORCH_SOLVERS_H

/* xdot = f(t, x); returns non-zero when the evaluation failed */
typedef int (*OdeFn)(void *ctx, double t, const double *x, double *xdot);
/* the linear algebra of a Rosenbrock step, the caller's (a dense LU, or one that uses the model's structure):
 * prepare evaluates f0 = f(t, x) and ft = the time derivative of f along the inputs, and factors g I - J
 * with J = df/dx and g = 1 / (gamma h); solve overwrites b with (g I - J)^-1 b. Non-zero: failed. */
typedef int (*PrepareFn)(void *ctx, double t, const double *x, double g, double *f0, double *ft);
typedef void (*SolveFn)(void *ctx, double *b);

/* caller-owned work arrays, each of n values (rk: 4 stages) */
typedef struct {
    double *k1, *k2, *k3, *k4, *xt;
    double *rk[4], *fcn, *ft;
} SolverWork;

/* Rosenbrock tableaux in the transformed form of Hairer & Wanner (IV.7) as used by KPP (Sandu et al.
 * 1997): (1/(gamma h) I - J) K_i = f(t + alpha_i h, x + sum_j a_ij K_j) + sum_j c_ij/h K_j + gamma_i h ft,
 * x_new = x + sum_i m_i K_i; a and c are stored row-wise below the diagonal (a21, a31, a32, a41, ...). */
typedef struct {
    int s;          /* stages */
    double gamma;   /* diagonal of Gamma */
    double a[6], c[6], m[4], alpha[4], gam[4];
    int newf[4];    /* stage needs a new f evaluation (else it reuses the previous stage's) */
} Tableau;


extern const Tableau ROSENBROCK_TABLEAUX[3]; /* ROS2, ROS3, RODAS3 */

/* one step from (t, x) of size h, x updated in place; 0, 1 (evaluation failed or singular matrix) or
 * 2 + index of the first non-finite state */
int rk4_step(OdeFn f, void *ctx, int n, double t, double h, double *x, SolverWork *w);
int rosenbrock_step(OdeFn f, PrepareFn prepare, SolveFn solve, void *ctx, int n, const Tableau *tb, double t,
                    double h, double *x, SolverWork *w);
/* dense LU with partial pivoting of a column-major n x n matrix (in place; 1: singular) and its solve */
int lu_factor(double *a, int *piv, int n);
void lu_solve(const double *a, const int *piv, int n, double *b);
/* Cholesky factor L (lower triangle, in place) of a symmetric positive definite column-major matrix
 * (1: not positive definite) and the solve L L' y = b in place */
int chol_factor(double *a, int n);
void chol_solve(const double *a, int n, double *b);

#endif
