/* Fixed-step ODE integrators (solvers.c), independent of FMI and of any model. */
#ifndef PYORCH_SOLVERS_H
#define PYORCH_SOLVERS_H

/* xdot = f(t, x); returns non-zero when the evaluation failed */
typedef int (*OdeFn)(void *ctx, double t, const double *x, double *xdot);
/* jac = df/dx (column-major n x n) and ft = the time derivative of f along the inputs; non-zero: failed */
typedef int (*JacFn)(void *ctx, double t, const double *x, double *jac, double *ft);

/* caller-owned work arrays, each of n values (jac and lu: n * n; rk: 4 stages) */
typedef struct {
    double *k1, *k2, *k3, *k4, *xt;
    double *rk[4], *fcn, *jac, *lu, *ft;
    int *piv;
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
int rosenbrock_step(OdeFn f, JacFn jac, void *ctx, int n, const Tableau *tb, double t, double h, double *x,
                    SolverWork *w);
int lu_factor(double *a, int *piv, int n);
void lu_solve(const double *a, const int *piv, int n, double *b);

#endif
