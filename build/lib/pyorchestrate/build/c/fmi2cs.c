/* Generic FMI 2.0 Co-Simulation (+ Model Exchange) wrapper around CasADi-generated ODE functions.
 * Knows nothing about any model: everything model-specific comes from model_config.h (generated).
 *   xdot = F_ODE(t, x, u, p),  y = F_OUT(t, x, u, p),  x0 = F_X0(p)
 * Integration inside fmi2DoStep: substeps of internalStepSize (when the communication step is not a
 * multiple of it, the last substep is shorter) with the method chosen by the tunable parameter
 * `integrator`: 0 classical RK4 (default), 1 ROS2, 2 ROS3, 3 RODAS3: linearly implicit Rosenbrock
 * methods (L-stable, for stiff damped modes) with the Jacobian J = df/dx and the time derivative
 * ft = df/dt + df/du du from F_JAC and a dense LU with partial pivoting of 1/(gamma h) I - J per substep.
 * Value references: [0,NX) states, [NX,NX+NU) inputs, then NY outputs, NP parameters,
 * internalStepSize, integrator, then NX state derivatives der(x) (read-only).
 * A non-finite state or output makes fmi2DoStep return fmi2Error with a log message naming the
 * variable and the time; a non-finite value passed to fmi2SetReal is refused the same way.
 * The same binary also implements the FMI 2.0 Model Exchange interface (no event indicators).
 *
 * Call order (FMI 2.0 CS): Instantiate -> [SetReal parameters/start values] -> SetupExperiment ->
 * EnterInitializationMode -> [SetReal] -> ExitInitializationMode -> (SetReal inputs, DoStep, GetReal)* ->
 * Terminate -> FreeInstance; Reset returns to the state right after Instantiate.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model_config.h"

#define DIM(n) ((n) > 0 ? (n) : 1)
#define VR_X 0
#define VR_U (VR_X + NX)
#define VR_Y (VR_U + NU)
#define VR_P (VR_Y + NY)
#define VR_H (VR_P + NP)
#define VR_INTEG (VR_H + 1)
#define VR_DX (VR_INTEG + 1)
#define NVR (VR_DX + NX)


typedef enum { S_INSTANTIATED, S_INIT, S_STEP, S_TERMINATED, S_ERROR } ModelState;

/* the part of the instance that makes up an FMU state (memcpy-able) */
typedef struct {
    double t;
    double x[DIM(NX)], u[DIM(NU)], p[DIM(NP)], h;
    double integ;       /* integrator: 0 RK4, 1 ROS2, 2 ROS3, 3 RODAS3 (a Real parameter; set only to these) */
    double du[DIM(NU)]; /* first input derivatives (fmi2SetRealInputDerivatives), zero unless set */
    double tdu;         /* time the input derivatives refer to */
    int hasDu;          /* any du != 0: inputs are interpolated inside the step */
    int xSet[DIM(NX)];
    ModelState state;
} Data;

typedef struct {
    Data d;
    double y[DIM(NY)];
    int yValid;
    fmi2CallbackFunctions cb;
    char *name;
    int logging;
    const casadi_real *arg[SZ_ARG];
    casadi_real *res[SZ_RES];
    casadi_int iw[SZ_IW];
    casadi_real w[SZ_W];
    double k1[DIM(NX)], k2[DIM(NX)], k3[DIM(NX)], k4[DIM(NX)], xt[DIM(NX)];
    double ut[DIM(NU)]; /* inputs at the time of an evaluation (interpolated) */
    double dy[DIM(NY)], xd[DIM(NX)];
    /* Rosenbrock work arrays: stage values, Jacobian (column-major), LU of the iteration matrix, ft */
    double rk[4][DIM(NX)], fcn[DIM(NX)], jac[DIM(NX) * DIM(NX)], lu[DIM(NX) * DIM(NX)], ft[DIM(NX)];
    int piv[DIM(NX)];
} Instance;

/* Format the message here and pass it as the logger's format string with '%' doubled, so that
 * loggers that do not expand varargs (e.g. a plain ctypes callback) still get the whole text. */
static void logmsg(Instance *m, fmi2Status st, const char *fmt, ...) {
    char buf[512], esc[1024];
    size_t i, j = 0;
    va_list ap;
    if (!m || !m->cb.logger) return;
    if (st == fmi2OK && !m->logging) return;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof(buf), fmt, ap);
    va_end(ap);
    for (i = 0; buf[i] && j < sizeof(esc) - 2; i++) {
        if (buf[i] == '%') esc[j++] = '%';
        esc[j++] = buf[i];
    }
    esc[j] = 0;
    m->cb.logger(m->cb.componentEnvironment, m->name, st, st == fmi2OK ? "logAll" : "logStatusError", esc);
}

/* inputs at time t: u + du (t - tdu) when the master gave input derivatives, else u */
static const double *inputs_at(Instance *m, double t) {
    int i;
    if (!m->d.hasDu) return m->d.u;
    for (i = 0; i < NU; i++) m->ut[i] = m->d.u[i] + m->d.du[i] * (t - m->d.tdu);
    return m->ut;
}

static int eval_ode(Instance *m, double t, const double *x, double *xdot) {
    m->arg[0] = &t; m->arg[1] = x; m->arg[2] = inputs_at(m, t); m->arg[3] = m->d.p;
    m->res[0] = xdot;
    return F_ODE(m->arg, m->res, m->iw, m->w, 0);
}

static int eval_out(Instance *m) {
    if (m->yValid || NY == 0) return 0;
    m->arg[0] = &m->d.t; m->arg[1] = m->d.x; m->arg[2] = inputs_at(m, m->d.t); m->arg[3] = m->d.p;
    m->res[0] = m->y;
    if (F_OUT(m->arg, m->res, m->iw, m->w, 0)) return 1;
    m->yValid = 1;
    return 0;
}

/* one RK4 step; returns 0, 1 (evaluation failed) or 2 + index of the first non-finite state */
static int rk4(Instance *m, double t, double h) {
    int i;
    double *x = m->d.x;
    if (eval_ode(m, t, x, m->k1)) return 1;
    for (i = 0; i < NX; i++) m->xt[i] = x[i] + 0.5 * h * m->k1[i];
    if (eval_ode(m, t + 0.5 * h, m->xt, m->k2)) return 1;
    for (i = 0; i < NX; i++) m->xt[i] = x[i] + 0.5 * h * m->k2[i];
    if (eval_ode(m, t + 0.5 * h, m->xt, m->k3)) return 1;
    for (i = 0; i < NX; i++) m->xt[i] = x[i] + h * m->k3[i];
    if (eval_ode(m, t + h, m->xt, m->k4)) return 1;
    for (i = 0; i < NX; i++) {
        x[i] += h / 6.0 * (m->k1[i] + 2.0 * m->k2[i] + 2.0 * m->k3[i] + m->k4[i]);
    }
    for (i = 0; i < NX; i++)
        if (!isfinite(x[i])) return 2 + i;
    return 0;
}

/* Rosenbrock tableaux in the transformed form of Hairer & Wanner (IV.7) as used by KPP (Sandu et al.
 * 1997): (1/(gamma h) I - J) K_i = f(t + alpha_i h, x + sum_j a_ij K_j) + sum_j c_ij/h K_j + gamma_i h ft,
 * x_new = x + sum_i m_i K_i; a and c are stored row-wise below the diagonal (a21, a31, a32, a41, ...). */
typedef struct {
    int s;          /* stages */
    double gamma;   /* diagonal of Gamma */
    double a[6], c[6], m[4], alpha[4], gam[4];
    int newf[4];    /* stage needs a new f evaluation (else it reuses the previous stage's) */
} Tableau;

#define G2 1.70710678118654752440084436210485 /* ROS2: 1 + 1/sqrt(2) */
#define G3 0.43586652150845899941601945119356 /* ROS3 */
static const Tableau TABLEAUX[3] = {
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
static int lu_factor(double *a, int *piv, int n) {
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
static void lu_solve(const double *a, const int *piv, int n, double *b) {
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

/* one Rosenbrock step with tableau tb; returns 0, 1 (evaluation failed or singular matrix) or 2 + index
 * of the first non-finite state */
static int rosenbrock(Instance *m, const Tableau *tb, double t, double h) {
    int i, j, st;
    double *x = m->d.x, tt = t;
    m->arg[0] = &tt; m->arg[1] = x; m->arg[2] = inputs_at(m, t); m->arg[3] = m->d.p; m->arg[4] = m->d.du;
    m->res[0] = m->jac; m->res[1] = m->ft;
    if (F_JAC(m->arg, m->res, m->iw, m->w, 0)) return 1;
    /* a non-finite derivative (a 0*inf the converter could not avoid) counts as 0: J only steers stability */
    for (i = 0; i < NX * NX; i++) m->lu[i] = isfinite(m->jac[i]) ? -m->jac[i] : 0.0;
    for (i = 0; i < NX; i++) m->lu[i + NX * i] += 1.0 / (tb->gamma * h);
    if (lu_factor(m->lu, m->piv, NX)) return 1;
    for (st = 0; st < tb->s; st++) {
        const int off = st * (st - 1) / 2;
        if (st == 0) {
            if (eval_ode(m, t, x, m->fcn)) return 1;
        } else if (tb->newf[st]) {
            for (i = 0; i < NX; i++) {
                double v = x[i];
                for (j = 0; j < st; j++) v += tb->a[off + j] * m->rk[j][i];
                m->xt[i] = v;
            }
            if (eval_ode(m, t + tb->alpha[st] * h, m->xt, m->fcn)) return 1;
        }
        for (i = 0; i < NX; i++) {
            double v = m->fcn[i] + tb->gam[st] * h * m->ft[i];
            for (j = 0; j < st; j++) v += tb->c[off + j] / h * m->rk[j][i];
            m->rk[st][i] = v;
        }
        lu_solve(m->lu, m->piv, NX, m->rk[st]);
    }
    for (i = 0; i < NX; i++)
        for (j = 0; j < tb->s; j++) x[i] += tb->m[j] * m->rk[j][i];
    for (i = 0; i < NX; i++)
        if (!isfinite(x[i])) return 2 + i;
    return 0;
}

static void set_start_states(Instance *m) {
    double x0[DIM(NX)];
    int i;
    m->arg[0] = m->d.p;
    m->res[0] = x0;
    F_X0(m->arg, m->res, m->iw, m->w, 0);
    for (i = 0; i < NX; i++)
        if (!m->d.xSet[i]) m->d.x[i] = x0[i];
}

static void reset(Instance *m) {
    memset(&m->d, 0, sizeof(Data));
    memcpy(m->d.p, P_DEFAULT, sizeof(double) * NP);
    memcpy(m->d.u, U_DEFAULT, sizeof(double) * NU);
    m->d.h = H_DEFAULT;
    set_start_states(m);
    m->d.state = S_INSTANTIATED;
    m->yValid = 0;
}

/* ---------------------------------------------------------------- common */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)n; (void)cat;
    if (!c) return fmi2Error;
    ((Instance *)c)->logging = on;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *m;
    (void)location; (void)visible;
    if (!guid || strcmp(guid, MODEL_GUID) != 0) {
        if (cb && cb->logger) cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                                         "GUID mismatch: got %s, expected %s", guid ? guid : "(null)", MODEL_GUID);
        return NULL;
    }
    m = (Instance *)calloc(1, sizeof(Instance));
    if (!m) return NULL;
    if (cb) m->cb = *cb;
    {
        const char *nm = name ? name : "instance";
        size_t len = strlen(nm) + 1;
        m->name = (char *)malloc(len);
        if (!m->name) { free(m); return NULL; }
        memcpy(m->name, nm, len);
    }
    m->logging = loggingOn;
    reset(m);
    return m;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *m = (Instance *)c;
    if (!m) return;
    free(m->name);
    free(m);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol, fmi2Real tStart,
                               fmi2Boolean stopDef, fmi2Real tStop) {
    Instance *m = (Instance *)c;
    (void)tolDef; (void)tol; (void)stopDef; (void)tStop;
    if (!m) return fmi2Error;
    m->d.t = tStart;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *m = (Instance *)c;
    if (!m) return fmi2Error;
    m->d.state = S_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *m = (Instance *)c;
    if (!m) return fmi2Error;
    set_start_states(m); /* states not set by the user: start value (may depend on parameters) */
    m->yValid = 0;
    m->d.state = S_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    if (!c) return fmi2Error;
    ((Instance *)c)->d.state = S_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    if (!c) return fmi2Error;
    reset((Instance *)c);
    return fmi2OK;
}

/* ------------------------------------------------------------ get / set */
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *m = (Instance *)c;
    size_t i;
    if (!m) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        fmi2ValueReference r = vr[i];
        if (r < VR_U) value[i] = m->d.x[r - VR_X];
        else if (r < VR_Y) value[i] = m->d.u[r - VR_U];
        else if (r < VR_P) {
            if (eval_out(m)) { logmsg(m, fmi2Error, "output evaluation failed"); return fmi2Error; }
            value[i] = m->y[r - VR_Y];
        } else if (r < VR_H) value[i] = m->d.p[r - VR_P];
        else if (r == VR_H) value[i] = m->d.h;
        else if (r == VR_INTEG) value[i] = m->d.integ;
        else if (r < NVR) {
            double dx[DIM(NX)];
            if (eval_ode(m, m->d.t, m->d.x, dx)) { logmsg(m, fmi2Error, "ODE evaluation failed"); return fmi2Error; }
            value[i] = dx[r - VR_DX];
        } else { logmsg(m, fmi2Error, "unknown value reference %u", r); return fmi2Error; }
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Instance *m = (Instance *)c;
    size_t i;
    if (!m) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        fmi2ValueReference r = vr[i];
        if (!isfinite(value[i]) && r < NVR) {
            logmsg(m, fmi2Error, "fmi2SetReal: non-finite value for %s", VAR_NAMES[r]);
            return fmi2Error;
        }
        if (r < VR_U) { m->d.x[r - VR_X] = value[i]; m->d.xSet[r - VR_X] = 1; }
        else if (r < VR_Y) { m->d.u[r - VR_U] = value[i]; m->d.du[r - VR_U] = 0.0; }
        else if (r < VR_P) { logmsg(m, fmi2Error, "cannot set output (vr %u)", r); return fmi2Error; }
        else if (r < VR_H) m->d.p[r - VR_P] = value[i];
        else if (r == VR_H) {
            if (!(value[i] > 0)) { logmsg(m, fmi2Error, "internalStepSize must be > 0, got %g", value[i]); return fmi2Error; }
            m->d.h = value[i];
        } else if (r == VR_INTEG) {
            if (!(value[i] == 0.0 || value[i] == 1.0 || value[i] == 2.0 || value[i] == 3.0)) {
                logmsg(m, fmi2Error, "integrator must be 0 (RK4), 1 (ROS2), 2 (ROS3) or 3 (RODAS3), got %g", value[i]);
                return fmi2Error;
            }
            m->d.integ = value[i];
        } else { logmsg(m, fmi2Error, "unknown value reference %u", r); return fmi2Error; }
    }
    m->yValid = 0;
    return fmi2OK;
}

#define NO_VARS(T, kind)                                                                         \
    fmi2Status fmi2Get##T(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, kind v[]) { \
        (void)c; (void)vr; (void)v; return nvr == 0 ? fmi2OK : fmi2Error;                         \
    }                                                                                            \
    fmi2Status fmi2Set##T(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const kind v[]) { \
        (void)c; (void)vr; (void)v; return nvr == 0 ? fmi2OK : fmi2Error;                         \
    }
NO_VARS(Integer, fmi2Integer)
NO_VARS(Boolean, fmi2Boolean)
NO_VARS(String, fmi2String)

/* ------------------------------------------------------------ FMU state */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    Instance *m = (Instance *)c;
    if (!m || !s) return fmi2Error;
    if (!*s) *s = malloc(sizeof(Data));
    if (!*s) return fmi2Error;
    memcpy(*s, &m->d, sizeof(Data));
    return fmi2OK;
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    Instance *m = (Instance *)c;
    if (!m || !s) return fmi2Error;
    memcpy(&m->d, s, sizeof(Data));
    m->yValid = 0;
    return fmi2OK;
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)c;
    if (s && *s) { free(*s); *s = NULL; }
    return fmi2OK;
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    (void)c; (void)s; *size = sizeof(Data); return fmi2OK;
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size) {
    (void)c;
    if (size < sizeof(Data)) return fmi2Error;
    memcpy(b, s, sizeof(Data));
    return fmi2OK;
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t size, fmi2FMUstate *s) {
    (void)c;
    if (size != sizeof(Data)) return fmi2Error;
    if (!*s) *s = malloc(sizeof(Data));
    if (!*s) return fmi2Error;
    memcpy(*s, b, sizeof(Data));
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    logmsg((Instance *)c, fmi2Error, "fmi2GetDirectionalDerivative is not supported");
    return fmi2Error;
}

/* ------------------------------------------------------ co-simulation */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    Instance *m = (Instance *)c;
    size_t i;
    int k;
    if (!m) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        if (vr[i] < VR_U || vr[i] >= VR_Y) { logmsg(m, fmi2Error, "input derivative: vr %u is not an input", vr[i]); return fmi2Error; }
        if (order[i] != 1) { logmsg(m, fmi2Error, "input derivative of order %d for %s: only order 1 is supported", (int)order[i], VAR_NAMES[vr[i]]); return fmi2Error; }
        if (!isfinite(value[i])) { logmsg(m, fmi2Error, "non-finite input derivative for %s", VAR_NAMES[vr[i]]); return fmi2Error; }
        m->d.du[vr[i] - VR_U] = value[i];
    }
    m->d.tdu = m->d.t;
    m->d.hasDu = 0;
    for (k = 0; k < NU; k++)
        if (m->d.du[k] != 0.0) m->d.hasDu = 1;
    m->yValid = 0;
    return fmi2OK;
}

/* first time derivatives of outputs: states -> der(x); algebraic outputs -> dg/dt + dg/dx xdot + dg/du du */
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    Instance *m = (Instance *)c;
    size_t i;
    int have_x = 0, have_y = 0;
    if (!m) return fmi2Error;
    for (i = 0; i < nvr; i++) {
        fmi2ValueReference r = vr[i];
        if (order[i] != 1) { logmsg(m, fmi2Error, "output derivative of order %d: only order 1 is supported", (int)order[i]); return fmi2Error; }
        if (r < VR_U) {
            if (!have_x && eval_ode(m, m->d.t, m->d.x, m->xd)) return fmi2Error;
            have_x = 1;
            value[i] = m->xd[r - VR_X];
        } else if (r >= VR_Y && r < VR_P) {
            if (!have_y) {
                m->arg[0] = &m->d.t; m->arg[1] = m->d.x; m->arg[2] = inputs_at(m, m->d.t); m->arg[3] = m->d.p;
                m->arg[4] = m->d.du;
                m->res[0] = m->dy;
                if (F_OUTD(m->arg, m->res, m->iw, m->w, 0)) return fmi2Error;
                have_y = 1;
            }
            value[i] = m->dy[r - VR_Y];
        } else { logmsg(m, fmi2Error, "output derivative: vr %u is not an output", r); return fmi2Error; }
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real tc, fmi2Real h, fmi2Boolean noSetPrior) {
    Instance *m = (Instance *)c;
    int rc, i;
    double done = 0.0, hs, t;
    (void)noSetPrior;
    if (!m) return fmi2Error;
    if (m->d.state != S_STEP) { logmsg(m, fmi2Error, "fmi2DoStep called outside step mode"); return fmi2Error; }
    if (!(h >= 0)) { logmsg(m, fmi2Error, "fmi2DoStep: communication step %g < 0", h); return fmi2Error; }
    if (fabs(tc - m->d.t) > 1e-9 * (1.0 + fabs(tc)))
        logmsg(m, fmi2Warning, "currentCommunicationPoint %g != internal time %g", tc, m->d.t);
    while (NX > 0 && done < h) { /* a unit without states has nothing to integrate */
        hs = m->d.h;
        if (h - done < hs * (1.0 + 1e-9)) hs = h - done; /* last substep: what is left (may be shorter) */
        t = tc + done;
        rc = m->d.integ == 0.0 ? rk4(m, t, hs) : rosenbrock(m, &TABLEAUX[(int)m->d.integ - 1], t, hs);
        if (rc) {
            if (rc >= 2)
                logmsg(m, fmi2Error, "state %s became non-finite at t=%.9g (substep %.3g s)", STATE_NAMES[rc - 2],
                       t + hs, hs);
            else
                logmsg(m, fmi2Error, "ODE evaluation failed (or singular Rosenbrock matrix) at t=%.9g", t);
            m->d.state = S_ERROR;
            return fmi2Error;
        }
        done = (hs == h - done) ? h : done + hs;
    }
    m->d.t = tc + h;
    m->yValid = 0;
    if (NY > 0) {
        if (eval_out(m)) { logmsg(m, fmi2Error, "output evaluation failed at t=%.9g", m->d.t); return fmi2Error; }
        for (i = 0; i < NY; i++)
            if (!isfinite(m->y[i])) {
                logmsg(m, fmi2Error, "output %s is non-finite at t=%.9g", OUTPUT_NAMES[i], m->d.t);
                m->d.state = S_ERROR;
                return fmi2Error;
            }
    }
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) {
    (void)c; (void)s; (void)v; return fmi2Discard;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    Instance *m = (Instance *)c;
    if (!m || s != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = m->d.t;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    (void)c; (void)s; (void)v; return fmi2Discard;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    (void)c; (void)s; (void)v; return fmi2Discard;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    (void)c; (void)s; (void)v; return fmi2Discard;
}

/* ------------------------------------------------------ model exchange */
fmi2Status fmi2EnterEventMode(fmi2Component c) { return c ? fmi2OK : fmi2Error; }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *e) {
    if (!c || !e) return fmi2Error;
    e->newDiscreteStatesNeeded = fmi2False;
    e->terminateSimulation = fmi2False;
    e->nominalsOfContinuousStatesChanged = fmi2False;
    e->valuesOfContinuousStatesChanged = fmi2False;
    e->nextEventTimeDefined = fmi2False;
    e->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { return c ? fmi2OK : fmi2Error; }

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetPrior, fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation) {
    (void)noSetPrior;
    if (!c) return fmi2Error;
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) {
    Instance *m = (Instance *)c;
    if (!m) return fmi2Error;
    m->d.t = t;
    m->yValid = 0;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    Instance *m = (Instance *)c;
    if (!m || nx != NX) return fmi2Error;
    memcpy(m->d.x, x, sizeof(double) * NX);
    m->yValid = 0;
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    Instance *m = (Instance *)c;
    if (!m || nx != NX) return fmi2Error;
    if (eval_ode(m, m->d.t, m->d.x, dx)) { logmsg(m, fmi2Error, "ODE evaluation failed"); return fmi2Error; }
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) {
    (void)z;
    return (c && nz == 0) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    Instance *m = (Instance *)c;
    if (!m || nx != NX) return fmi2Error;
    memcpy(x, m->d.x, sizeof(double) * NX);
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real xn[], size_t nx) {
    size_t i;
    if (!c || nx != NX) return fmi2Error;
    for (i = 0; i < nx; i++) xn[i] = 1.0;
    return fmi2OK;
}
