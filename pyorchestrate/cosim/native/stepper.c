/* Compiled execution loop for co-simulation: repeats a small "program" of FMI 2.0 calls for n macro steps
 * without returning to Python. The program is built by the Python master (pyorchestrate/cosim/native/__init__.py)
 * from its algorithm (Gauss-Seidel order or Jacobi), so the algorithm stays in Python and only the hot loop
 * is here. Works with any FMI 2.0 CS FMU: it calls the FMU's own exported functions through pointers.
 *
 * All exchanged values live in one double buffer `buf`; derivative values in `dbuf` (same indexing).
 * Time of macro step k is t0 + (k0 + k) * h (integer master time, never accumulated).
 */
#include <math.h>
#include <stddef.h>
#include <string.h>

typedef int (*do_step_t)(void *, double, double, int);
typedef int (*get_real_t)(void *, const unsigned int *, size_t, double *);
typedef int (*set_real_t)(void *, const unsigned int *, size_t, const double *);
typedef int (*get_der_t)(void *, const unsigned int *, size_t, const int *, double *);
typedef int (*set_der_t)(void *, const unsigned int *, size_t, const int *, const double *);

enum { OP_GET = 0, OP_SET = 1, OP_STEP = 2, OP_GETDER = 3, OP_SETDER = 4, OP_REC = 5, OP_EXTRAP = 6 };

typedef struct {
    int kind;                 /* OP_* */
    int unit;                 /* index into the unit tables */
    int n;                    /* number of values */
    const unsigned int *vr;   /* value references */
    const int *idx;           /* buffer slots (source for SET*, destination for GET*; OP_EXTRAP: n value
                                 slots, then the n slots of their previous values) */
} Op;

typedef struct {
    void *comp;
    do_step_t do_step;
    get_real_t get_real;
    set_real_t set_real;
    get_der_t get_der;
    set_der_t set_der;
} Unit;

#define MAXV 4096

/* Run n macro steps of the program. OP_REC (placed where all values refer to time t, i.e. after the
 * propagation and before the doSteps): every rec_every steps (counted in master time) copy buf[rec_idx[i]]
 * into the next row of rec (rows of n_rec + 1 doubles, time first), at most rec_cap rows; *rec_rows counts
 * the rows written. Returns 0, or 1 + the index of the failing op (the step in *fail_step, status in
 * *fail_status). */
int run_program(const Unit *units, const Op *ops, int n_ops, double *buf, double *dbuf, double t0, long k0, long n, double h,
                long rec_every, const int *rec_idx, int n_rec, double *rec, long rec_cap, long *rec_rows,
                long *fail_step, int *fail_status) {
    int ord[MAXV];
    double tmp[MAXV];
    long k;
    int o, i, st = 0;
    for (i = 0; i < MAXV; i++) ord[i] = 1; /* first derivatives */
    for (k = 0; k < n; k++) {
        long kk = k0 + k;
        double t = t0 + (double)kk * h;
        for (o = 0; o < n_ops; o++) {
            const Op *op = &ops[o];
            const Unit *u = &units[op->unit < 0 ? 0 : op->unit];
            switch (op->kind) {
            case OP_GET:
                st = u->get_real(u->comp, op->vr, (size_t)op->n, tmp);
                for (i = 0; i < op->n; i++) buf[op->idx[i]] = tmp[i];
                break;
            case OP_SET:
                for (i = 0; i < op->n; i++) tmp[i] = buf[op->idx[i]];
                st = u->set_real(u->comp, op->vr, (size_t)op->n, tmp);
                break;
            case OP_GETDER:
                st = u->get_der(u->comp, op->vr, (size_t)op->n, ord, tmp);
                for (i = 0; i < op->n; i++) dbuf[op->idx[i]] = tmp[i];
                break;
            case OP_SETDER:
                for (i = 0; i < op->n; i++) tmp[i] = dbuf[op->idx[i]];
                st = u->set_der(u->comp, op->vr, (size_t)op->n, ord, tmp);
                break;
            case OP_EXTRAP: /* first-order estimate d = (y_n - y_{n-1}) / h; 0 while y_{n-1} is NaN */
                st = 0;
                for (i = 0; i < op->n; i++) {
                    double y = buf[op->idx[i]], prev = buf[op->idx[op->n + i]];
                    dbuf[op->idx[i]] = isnan(prev) ? 0.0 : (y - prev) / h;
                    buf[op->idx[op->n + i]] = y;
                }
                break;
            case OP_REC:
                st = 0;
                if (rec_every > 0 && kk % rec_every == 0 && *rec_rows < rec_cap) {
                    double *row = rec + (*rec_rows) * (n_rec + 1);
                    row[0] = t;
                    for (i = 0; i < n_rec; i++) row[i + 1] = buf[rec_idx[i]];
                    (*rec_rows)++;
                }
                break;
            default: /* OP_STEP */
                st = u->do_step(u->comp, t, h, 1);
                break;
            }
            if (st > 1) { /* worse than fmi2Warning */
                *fail_step = kk;
                *fail_status = st;
                return 1 + o;
            }
        }
    }
    return 0;
}
