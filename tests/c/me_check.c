/*
 * Model Exchange check of an FMU shared library exported with
 * fmi::export_fmu!(Type, model_exchange) (the plant).
 *
 * At compile time: the ME prototypes of include/fmi2_biped.h are
 * type-compatible with the standard's (fmi2_standard_types.h) and
 * fmi2EventInfo has the standard's layout.
 *
 * At run time: the whole ME call sequence with a master written here
 * (instantiate as fmi2ModelExchange, initialise, the initial event
 * iteration, continuous-time integration by classical Runge-Kutta at a fixed
 * step with fmi2SetTime / fmi2SetContinuousStates / fmi2GetDerivatives, the
 * event indicators watched for sign changes, each zero located by bisection
 * on the step and handled in Event Mode by fmi2NewDiscreteStates, until the
 * FMU asks to terminate), compared with the same FMU run as co-simulation;
 * then the misuse cases: every ME function in a state the standard does not
 * allow, on a co-simulation instance, with a wrong length, a NULL array or
 * non-finite values, co-simulation functions on an ME instance, FMU states
 * across the two types: each gives fmi2Error with a logged message and
 * leaves the instance usable (a valid call afterwards works). Last, the ME
 * matrix: every ME function in every state of the ME state machine, each on
 * a fresh instance, against the standard's table (section 3.2.3).
 *
 * Usage: me_check LIB.so guid=GUID nx=N nz=N input=VR fixed=VR [stop=T] [...]
 * (the other arguments of `cargo xtask c-args` are ignored). Ends with
 * "me_check: N passed, M failed".
 */
#define _POSIX_C_SOURCE 200809L

#include "fmi2_biped.h"
#include "fmi2_standard_types.h"

#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SAME_TYPE(a, b) _Static_assert(__builtin_types_compatible_p(a, b), #a " is not compatible with " #b)

#define ME_FUNCTIONS(X)                                                                                              \
    X(EnterEventMode) X(EnterContinuousTimeMode) X(CompletedIntegratorStep) X(SetTime) X(SetContinuousStates) \
    X(GetDerivatives) X(GetEventIndicators) X(GetContinuousStates) X(GetNominalsOfContinuousStates)
#define CHECK_PROTOTYPE(f) SAME_TYPE(__typeof__(fmi2##f), std_fmi2##f##TYPE);
ME_FUNCTIONS(CHECK_PROTOTYPE)
/* fmi2NewDiscreteStates takes a pointer to the (separately checked) struct. */
typedef std_fmi2Status std_fmi2NewDiscreteStatesTYPE_with_header_struct(std_fmi2Component, fmi2EventInfo*);
SAME_TYPE(__typeof__(fmi2NewDiscreteStates), std_fmi2NewDiscreteStatesTYPE_with_header_struct);
#define SAME_MEMBER(m)                                                                                  \
    _Static_assert(offsetof(fmi2EventInfo, m) == offsetof(std_fmi2EventInfo, m), "offset of " #m); \
    SAME_TYPE(__typeof__(((fmi2EventInfo*)0)->m), __typeof__(((std_fmi2EventInfo*)0)->m));
SAME_MEMBER(newDiscreteStatesNeeded)
SAME_MEMBER(terminateSimulation)
SAME_MEMBER(nominalsOfContinuousStatesChanged)
SAME_MEMBER(valuesOfContinuousStatesChanged)
SAME_MEMBER(nextEventTimeDefined)
SAME_MEMBER(nextEventTime)
_Static_assert(sizeof(fmi2EventInfo) == sizeof(std_fmi2EventInfo), "fmi2EventInfo size");

#define COMMON(X)                                                                                                     \
    X(Instantiate) X(FreeInstance) X(SetupExperiment) X(EnterInitializationMode) X(ExitInitializationMode)          \
    X(Terminate) X(Reset) X(GetReal) X(SetReal) X(GetBoolean) X(DoStep) X(GetFMUstate) X(SetFMUstate) X(FreeFMUstate) \
    X(GetBooleanStatus) X(GetRealStatus)

typedef struct {
#define FIELD(f) std_fmi2##f##TYPE* f;
    COMMON(FIELD)
    ME_FUNCTIONS(FIELD)
    std_fmi2NewDiscreteStatesTYPE* NewDiscreteStates;
} Fmi2;

static int passed = 0, failed = 0, error_messages = 0, messages = 0;
static char last_message[4096];
static int quiet = 1;

static void check(int ok, const char* what) {
    printf("%s %s\n", ok ? "ok  " : "FAIL", what);
    if (ok) passed++; else failed++;
}

static void logger(std_fmi2ComponentEnvironment env, std_fmi2String instance, std_fmi2Status status, std_fmi2String category,
                   std_fmi2String format, ...) {
    va_list ap;
    va_start(ap, format);
    vsnprintf(last_message, sizeof last_message, format, ap);
    va_end(ap);
    (void)env;
    messages++;
    if (status == std_fmi2Error) error_messages++;
    if (!quiet) printf("     [%s] %s (status %d): %s\n", instance ? instance : "?", category ? category : "?", (int)status, last_message);
}

#define MAXN 64
static Fmi2 f;
static size_t nx, nz;

/* An error of `call` with a message logged (error_messages grows), and the instance still answers
   fmi2GetContinuousStates (allowed in every state these checks use). */
#define REFUSED(c, call, what)                                                                                      \
    do {                                                                                                            \
        int before_ = error_messages;                                                                               \
        std_fmi2Status s_ = (call);                                                                                 \
        int logged_ = error_messages > before_;                                                                     \
        char msg_[4200];                                                                                            \
        snprintf(msg_, sizeof msg_, "%s: fmi2Error, logged, instance usable (got %d: %s)", (what), (int)s_, last_message); \
        check(s_ == std_fmi2Error && logged_ && usable(c), msg_);                                                  \
    } while (0)

/* The instance still answers a call its state allows: fmi2GetReal (every state after the
   instantiation) or fmi2GetNominalsOfContinuousStates (an ME instance, also right after it). */
static int usable(std_fmi2Component c) {
    const std_fmi2ValueReference vr = 0;
    double v, n[MAXN];
    return f.GetReal(c, &vr, 1, &v) == std_fmi2OK || f.GetNominalsOfContinuousStates(c, n, nx) == std_fmi2OK;
}

static std_fmi2CallbackFunctions cb = {logger, NULL, NULL, NULL, NULL};

static std_fmi2Component initialised(const char* guid, std_fmi2Type type) {
    std_fmi2Component c = f.Instantiate(type == std_fmi2ModelExchange ? "me" : "cs", type, guid, NULL, &cb, 0, 0);
    if (!c) return NULL;
    if (f.SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) != std_fmi2OK || f.EnterInitializationMode(c) != std_fmi2OK ||
        f.ExitInitializationMode(c) != std_fmi2OK) {
        f.FreeInstance(c);
        return NULL;
    }
    return c;
}

/* The event iteration; returns terminateSimulation (or -1 on an error), *changed the OR of the jumps. */
static int event_iteration(std_fmi2Component c, int* changed) {
    std_fmi2EventInfo ei;
    for (int k = 0; k < 100; k++) {
        memset(&ei, 0xAB, sizeof ei);
        if (f.NewDiscreteStates(c, &ei) != std_fmi2OK) return -1;
        if (changed) *changed |= ei.valuesOfContinuousStatesChanged == fmi2True;
        if (ei.terminateSimulation) return 1;
        if (!ei.newDiscreteStatesNeeded) return 0;
    }
    return -1;
}

static int rhs(std_fmi2Component c, double t, const double* x, double* dx) {
    return f.SetTime(c, t) == std_fmi2OK && f.SetContinuousStates(c, x, nx) == std_fmi2OK && f.GetDerivatives(c, dx, nx) == std_fmi2OK;
}

/* One classical Runge-Kutta step from (t, x) to x1. */
static int rk4(std_fmi2Component c, double t, const double* x, double h, double* x1) {
    double k[4][MAXN], y[MAXN];
    if (!rhs(c, t, x, k[0])) return 0;
    for (size_t i = 0; i < nx; i++) y[i] = x[i] + 0.5 * h * k[0][i];
    if (!rhs(c, t + 0.5 * h, y, k[1])) return 0;
    for (size_t i = 0; i < nx; i++) y[i] = x[i] + 0.5 * h * k[1][i];
    if (!rhs(c, t + 0.5 * h, y, k[2])) return 0;
    for (size_t i = 0; i < nx; i++) y[i] = x[i] + h * k[2][i];
    if (!rhs(c, t + h, y, k[3])) return 0;
    for (size_t i = 0; i < nx; i++) x1[i] = x[i] + h / 6.0 * (k[0][i] + 2 * k[1][i] + 2 * k[2][i] + k[3][i]);
    return 1;
}

static int crossed(const double* z0, const double* z1) {
    for (size_t i = 0; i < nz; i++)
        if (z0[i] > 0.0 && z1[i] <= 0.0) return 1;
    return 0;
}

/* The ME run: returns the termination time (or -1), the number of events handled in *events. */
static double me_run(const char* guid, double stop, double h, int* events, int* jumps) {
    std_fmi2Component c = f.Instantiate("me_run", std_fmi2ModelExchange, guid, NULL, &cb, 0, 0);
    check(c != NULL, "fmi2Instantiate(fmi2ModelExchange)");
    if (!c) return -1;
    double x[MAXN] = {0}, x1[MAXN] = {0}, xm[MAXN] = {0}, z0[MAXN] = {0}, z1[MAXN] = {0}, nominal[MAXN] = {0};
    check(f.GetNominalsOfContinuousStates(c, nominal, nx) == std_fmi2OK && nominal[0] == 1.0, "fmi2GetNominalsOfContinuousStates after instantiation");
    check(f.SetupExperiment(c, 1, 1e-9, 0.0, 0, 0.0) == std_fmi2OK && f.EnterInitializationMode(c) == std_fmi2OK, "set-up, initialisation mode");
    check(f.GetContinuousStates(c, x, nx) == std_fmi2OK && f.GetEventIndicators(c, z0, nz) == std_fmi2OK,
          "fmi2GetContinuousStates, fmi2GetEventIndicators in initialisation mode");
    check(f.ExitInitializationMode(c) == std_fmi2OK, "fmi2ExitInitializationMode: Event Mode");
    int changed = 0;
    int term = event_iteration(c, &changed);
    check(term == 0, "initial event iteration converges");
    check(f.EnterContinuousTimeMode(c) == std_fmi2OK, "fmi2EnterContinuousTimeMode");
    double t = 0.0, t_end = -1.0;
    *events = 0;
    *jumps = 0;
    int ok = f.GetContinuousStates(c, x, nx) == std_fmi2OK && f.GetEventIndicators(c, z0, nz) == std_fmi2OK;
    while (ok && t < stop) {
        ok = rk4(c, t, x, h, x1) && f.SetTime(c, t + h) == std_fmi2OK && f.SetContinuousStates(c, x1, nx) == std_fmi2OK &&
             f.GetEventIndicators(c, z1, nz) == std_fmi2OK;
        if (!ok) break;
        if (crossed(z0, z1)) {
            /* bisection on the step (the RK4 step of the shorter length from t) to 1e-12 s */
            double lo = 0.0, hi = h;
            while (hi - lo > 1e-12) {
                double m = 0.5 * (lo + hi);
                ok = rk4(c, t, x, m, xm) && f.SetTime(c, t + m) == std_fmi2OK && f.SetContinuousStates(c, xm, nx) == std_fmi2OK &&
                     f.GetEventIndicators(c, z1, nz) == std_fmi2OK;
                if (!ok) break;
                if (crossed(z0, z1)) hi = m; else lo = m;
            }
            ok = ok && rk4(c, t, x, hi, x1) && f.SetTime(c, t + hi) == std_fmi2OK && f.SetContinuousStates(c, x1, nx) == std_fmi2OK;
            t += hi;
            std_fmi2Boolean enter = 9, terminate = 9;
            ok = ok && f.CompletedIntegratorStep(c, fmi2True, &enter, &terminate) == std_fmi2OK && enter != 9 && terminate == fmi2False;
            ok = ok && f.EnterEventMode(c) == std_fmi2OK;
            int jumped = 0;
            term = ok ? event_iteration(c, &jumped) : -1;
            (*events)++;
            *jumps += jumped;
            if (term != 0) { t_end = term == 1 ? t : -1.0; break; }
            ok = f.EnterContinuousTimeMode(c) == std_fmi2OK && f.GetContinuousStates(c, x, nx) == std_fmi2OK &&
                 f.GetEventIndicators(c, z0, nz) == std_fmi2OK;
        } else {
            t += h;
            memcpy(x, x1, nx * sizeof x[0]);
            memcpy(z0, z1, nz * sizeof z0[0]);
            std_fmi2Boolean enter = 9, terminate = 9;
            ok = f.CompletedIntegratorStep(c, fmi2True, &enter, &terminate) == std_fmi2OK && terminate == fmi2False;
            ok = ok && f.GetEventIndicators(c, z0, nz) == std_fmi2OK;
        }
    }
    check(ok, "the ME run: every call fmi2OK");
    if (term == 1) {
        check(strstr(last_message, "terminates") != NULL, "terminateSimulation with a logged reason");
        double xt[MAXN];
        check(f.GetContinuousStates(c, xt, nx) == std_fmi2OK && f.SetTime(c, t) == std_fmi2OK, "after terminateSimulation: still in Event Mode, usable");
    }
    check(f.Terminate(c) == std_fmi2OK, "fmi2Terminate (from Event or Continuous-Time Mode)");
    f.FreeInstance(c);
    return t_end;
}

/* The co-simulation run of the same FMU: the time of its fmi2Discard (termination), or -1. */
static double cs_run(const char* guid, double stop, double h) {
    std_fmi2Component c = initialised(guid, std_fmi2CoSimulation);
    if (!c) return -1;
    double t = 0.0, t_end = -1.0;
    for (int k = 0; t < stop; k++) {
        std_fmi2Status s = f.DoStep(c, t, h, fmi2True);
        if (s == std_fmi2Discard) {
            f.GetRealStatus(c, std_fmi2LastSuccessfulTime, &t_end);
            break;
        }
        if (s != std_fmi2OK) break;
        t = (k + 1) * h;
    }
    f.FreeInstance(c);
    return t_end;
}

static void misuse(const char* guid, unsigned input_vr, unsigned fixed_vr) {
    double x[MAXN] = {0}, dx[MAXN] = {0}, z[MAXN] = {0}, x0[MAXN] = {0};
    std_fmi2EventInfo ei;
    std_fmi2Boolean b1, b2;
    /* the wrong states, one call at a time on an ME instance */
    std_fmi2Component c = f.Instantiate("misuse", std_fmi2ModelExchange, guid, NULL, &cb, 0, 0);
    REFUSED(c, f.SetTime(c, 0.0), "fmi2SetTime in Instantiated");
    REFUSED(c, f.EnterContinuousTimeMode(c), "fmi2EnterContinuousTimeMode in Instantiated");
    REFUSED(c, f.NewDiscreteStates(c, &ei), "fmi2NewDiscreteStates in Instantiated");
    REFUSED(c, f.GetDerivatives(c, dx, nx), "fmi2GetDerivatives in Instantiated");
    f.SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0);
    f.EnterInitializationMode(c);
    REFUSED(c, f.GetDerivatives(c, dx, nx), "fmi2GetDerivatives in Initialization Mode");
    REFUSED(c, f.SetContinuousStates(c, x, nx), "fmi2SetContinuousStates in Initialization Mode");
    REFUSED(c, f.EnterEventMode(c), "fmi2EnterEventMode in Initialization Mode");
    check(f.ExitInitializationMode(c) == std_fmi2OK, "then fmi2ExitInitializationMode works");
    /* Event Mode */
    f.GetContinuousStates(c, x0, nx);
    REFUSED(c, f.SetContinuousStates(c, x0, nx), "fmi2SetContinuousStates in Event Mode");
    REFUSED(c, f.CompletedIntegratorStep(c, fmi2True, &b1, &b2), "fmi2CompletedIntegratorStep in Event Mode");
    REFUSED(c, f.DoStep(c, 0.0, 1e-3, fmi2True), "fmi2DoStep on a Model Exchange instance");
    {
        std_fmi2Boolean term = 0;
        REFUSED(c, f.GetBooleanStatus(c, std_fmi2Terminated, &term), "fmi2GetBooleanStatus on a Model Exchange instance");
    }
    REFUSED(c, f.NewDiscreteStates(c, NULL), "fmi2NewDiscreteStates with a NULL fmi2EventInfo");
    REFUSED(c, f.SetReal(c, &fixed_vr, 1, &x0[0]), "fmi2SetReal of a fixed parameter in Event Mode");
    check(event_iteration(c, NULL) == 0, "then the event iteration works");
    check(f.EnterContinuousTimeMode(c) == std_fmi2OK, "fmi2EnterContinuousTimeMode");
    /* Continuous-Time Mode */
    REFUSED(c, f.NewDiscreteStates(c, &ei), "fmi2NewDiscreteStates in Continuous-Time Mode");
    REFUSED(c, f.EnterContinuousTimeMode(c), "fmi2EnterContinuousTimeMode in Continuous-Time Mode");
    REFUSED(c, f.GetDerivatives(c, dx, nx - 1), "fmi2GetDerivatives with nx - 1");
    REFUSED(c, f.GetEventIndicators(c, z, nz + 1), "fmi2GetEventIndicators with nz + 1");
    REFUSED(c, f.GetContinuousStates(c, NULL, nx), "fmi2GetContinuousStates into NULL");
    REFUSED(c, f.SetContinuousStates(c, NULL, nx), "fmi2SetContinuousStates from NULL");
    REFUSED(c, f.CompletedIntegratorStep(c, fmi2True, NULL, &b2), "fmi2CompletedIntegratorStep with a NULL flag");
    memcpy(x, x0, sizeof x);
    x[3] = NAN;
    REFUSED(c, f.SetContinuousStates(c, x, nx), "fmi2SetContinuousStates with a NaN");
    x[3] = INFINITY;
    REFUSED(c, f.SetContinuousStates(c, x, nx), "fmi2SetContinuousStates with an infinity");
    REFUSED(c, f.SetTime(c, NAN), "fmi2SetTime(NaN)");
    double xr[MAXN] = {0};
    f.GetContinuousStates(c, xr, nx);
    check(memcmp(xr, x0, nx * sizeof x0[0]) == 0, "the refused sets left the states as they were");
    REFUSED(c, f.SetReal(c, &fixed_vr, 1, &x0[0]), "fmi2SetReal of a fixed parameter in Continuous-Time Mode");
    double u = 0.25;
    check(f.SetReal(c, &input_vr, 1, &u) == std_fmi2OK, "fmi2SetReal of a continuous input in Continuous-Time Mode");
    check(f.GetDerivatives(c, dx, 0) == std_fmi2Error && f.GetDerivatives(c, dx, nx) == std_fmi2OK, "nx = 0 refused, nx accepted");
    check(f.SetContinuousStates(c, x0, nx) == std_fmi2OK && f.GetDerivatives(c, dx, nx) == std_fmi2OK, "fmi2SetContinuousStates, fmi2GetDerivatives");
    int finite = 1;
    for (size_t i = 0; i < nx; i++) finite &= isfinite(dx[i]);
    check(finite, "the derivatives are finite");
    /* FMU states: saved in Continuous-Time Mode, restored; a co-simulation state is refused */
    std_fmi2FMUstate s = NULL;
    check(f.GetFMUstate(c, &s) == std_fmi2OK, "fmi2GetFMUstate in Continuous-Time Mode");
    x[3] = x0[3] + 0.1;
    x[0] = x0[0];
    for (size_t i = 0; i < nx; i++) if (!isfinite(x[i])) x[i] = x0[i];
    f.SetContinuousStates(c, x, nx);
    check(f.SetFMUstate(c, s) == std_fmi2OK && f.GetContinuousStates(c, xr, nx) == std_fmi2OK && memcmp(xr, x0, nx * sizeof x0[0]) == 0,
          "fmi2SetFMUstate restores the continuous states");
    std_fmi2Component cs = initialised(guid, std_fmi2CoSimulation);
    std_fmi2FMUstate s_cs = NULL;
    f.GetFMUstate(cs, &s_cs);
    REFUSED(cs, f.SetTime(cs, 0.0), "fmi2SetTime on a co-simulation instance");
    REFUSED(cs, f.NewDiscreteStates(cs, &ei), "fmi2NewDiscreteStates on a co-simulation instance");
    REFUSED(cs, f.EnterContinuousTimeMode(cs), "fmi2EnterContinuousTimeMode on a co-simulation instance");
    {
        int before = error_messages;
        check(f.SetFMUstate(cs, s_cs) == std_fmi2OK && f.DoStep(cs, 0.0, 1e-3, fmi2True) == std_fmi2OK && error_messages == before,
              "the co-simulation instance still steps");
    }
    f.FreeFMUstate(cs, &s_cs);
    f.FreeInstance(cs);
    check(f.SetTime(NULL, 0.0) == std_fmi2Error && f.NewDiscreteStates(NULL, &ei) == std_fmi2Error &&
              f.GetDerivatives(NULL, dx, nx) == std_fmi2Error && f.GetDerivatives((std_fmi2Component)&ei, dx, nx) == std_fmi2Error,
          "a NULL or foreign component: fmi2Error (nothing to log to)");
    check(f.FreeFMUstate(c, &s) == std_fmi2OK, "fmi2FreeFMUstate");
    check(f.EnterEventMode(c) == std_fmi2OK && f.EnterEventMode(c) == std_fmi2OK, "fmi2EnterEventMode from Continuous-Time and Event Mode");
    check(f.Terminate(c) == std_fmi2OK, "fmi2Terminate");
    REFUSED(c, f.SetTime(c, 0.0), "fmi2SetTime after fmi2Terminate");
    check(f.Reset(c) == std_fmi2OK && f.SetupExperiment(c, 0, 0, 0, 0, 0) == std_fmi2OK && f.EnterInitializationMode(c) == std_fmi2OK &&
              f.ExitInitializationMode(c) == std_fmi2OK && event_iteration(c, NULL) == 0,
          "fmi2Reset, and the instance initialises again as Model Exchange");
    f.FreeInstance(c);
}

/* ---- the Model Exchange matrix: every ME function in every state ----------- */

enum { M_INSTANTIATED, M_INIT, M_EVENT, M_CONTINUOUS, M_TERMINATED, M_ERROR, M_STATES };
static const char* const m_state_name[M_STATES] = {"instantiated", "initializationMode", "eventMode",
                                                   "continuousTimeMode", "terminated", "error"};
#define M_IN(s) (1u << (s))

/* A fresh ME instance in state s (NULL if it could not be brought there). The error state: the
   fixed parameter set to -1 makes fmi2ExitInitializationMode fail. */
static std_fmi2Component m_reach(const char* guid, int s, unsigned fixed_vr) {
    std_fmi2Component c = f.Instantiate("matrix", std_fmi2ModelExchange, guid, NULL, &cb, 0, 0);
    if (!c || s == M_INSTANTIATED) return c;
    int ok = f.SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == std_fmi2OK && f.EnterInitializationMode(c) == std_fmi2OK;
    if (ok && s == M_ERROR) {
        double bad = -1.0;
        ok = f.SetReal(c, &fixed_vr, 1, &bad) == std_fmi2OK && f.ExitInitializationMode(c) == std_fmi2Error;
        return ok ? c : (f.FreeInstance(c), NULL);
    }
    if (ok && s != M_INIT) ok = f.ExitInitializationMode(c) == std_fmi2OK && event_iteration(c, NULL) == 0;
    if (ok && (s == M_CONTINUOUS || s == M_TERMINATED)) ok = f.EnterContinuousTimeMode(c) == std_fmi2OK;
    if (ok && s == M_TERMINATED) ok = f.Terminate(c) == std_fmi2OK;
    if (!ok) { f.FreeInstance(c); return NULL; }
    return c;
}

typedef struct {
    const char* name;
    unsigned allowed; /* states in which the standard allows the call (FMI 2.0, section 3.2.3) */
    int next;         /* the state after an allowed call (-1: the same) */
    std_fmi2Status (*call)(std_fmi2Component);
} MeRow;

static double m_buf[MAXN];
static std_fmi2Status m_set_time(std_fmi2Component c) { return f.SetTime(c, 0.0); }
static std_fmi2Status m_set_x(std_fmi2Component c) {
    double x[MAXN] = {0};
    if (f.GetContinuousStates(c, x, nx) != std_fmi2OK) { /* not readable here: any values will do */ }
    return f.SetContinuousStates(c, x, nx);
}
static std_fmi2Status m_get_x(std_fmi2Component c) { return f.GetContinuousStates(c, m_buf, nx); }
static std_fmi2Status m_get_dx(std_fmi2Component c) { return f.GetDerivatives(c, m_buf, nx); }
static std_fmi2Status m_get_z(std_fmi2Component c) { return f.GetEventIndicators(c, m_buf, nz); }
static std_fmi2Status m_get_nominal(std_fmi2Component c) { return f.GetNominalsOfContinuousStates(c, m_buf, nx); }
static std_fmi2Status m_enter_event(std_fmi2Component c) { return f.EnterEventMode(c); }
static std_fmi2Status m_new_discrete(std_fmi2Component c) {
    std_fmi2EventInfo ei;
    return f.NewDiscreteStates(c, &ei);
}
static std_fmi2Status m_enter_ct(std_fmi2Component c) { return f.EnterContinuousTimeMode(c); }
static std_fmi2Status m_completed(std_fmi2Component c) {
    std_fmi2Boolean a, b;
    return f.CompletedIntegratorStep(c, fmi2True, &a, &b);
}

#define M_AFTER_INIT (M_IN(M_EVENT) | M_IN(M_CONTINUOUS) | M_IN(M_TERMINATED) | M_IN(M_ERROR))
static const MeRow me_rows[] = {
    {"fmi2SetTime", M_IN(M_EVENT) | M_IN(M_CONTINUOUS), -1, m_set_time},
    {"fmi2SetContinuousStates", M_IN(M_CONTINUOUS), -1, m_set_x},
    {"fmi2GetContinuousStates", M_IN(M_INIT) | M_AFTER_INIT, -1, m_get_x},
    {"fmi2GetDerivatives", M_AFTER_INIT, -1, m_get_dx},
    {"fmi2GetEventIndicators", M_IN(M_INIT) | M_AFTER_INIT, -1, m_get_z},
    {"fmi2GetNominalsOfContinuousStates", M_IN(M_INSTANTIATED) | M_AFTER_INIT, -1, m_get_nominal},
    {"fmi2EnterEventMode", M_IN(M_EVENT) | M_IN(M_CONTINUOUS), M_EVENT, m_enter_event},
    {"fmi2NewDiscreteStates", M_IN(M_EVENT), -1, m_new_discrete},
    {"fmi2EnterContinuousTimeMode", M_IN(M_EVENT), M_CONTINUOUS, m_enter_ct},
    {"fmi2CompletedIntegratorStep", M_IN(M_CONTINUOUS), -1, m_completed},
};
#define N_ME_ROWS (sizeof me_rows / sizeof me_rows[0])

/* Which state an instance is in, from the calls each state allows (no side effects but a
   fmi2SetTime in Event or Continuous-Time Mode, to the time it has). */
static int m_probe(std_fmi2Component c) {
    double x[MAXN];
    std_fmi2Boolean a, b;
    quiet++;
    int s = -1;
    if (f.CompletedIntegratorStep(c, fmi2True, &a, &b) == std_fmi2OK) s = M_CONTINUOUS;
    else if (f.SetTime(c, 0.0) == std_fmi2OK) s = M_EVENT;
    else if (f.GetDerivatives(c, x, nx) == std_fmi2OK) {
        /* terminated or error: fmi2Reset is allowed in both; fmi2Terminate only from neither */
        s = f.GetNominalsOfContinuousStates(c, x, nx) == std_fmi2OK && f.Terminate(c) == std_fmi2Error ? -2 : -1;
    } else if (f.GetContinuousStates(c, x, nx) == std_fmi2OK) s = M_INIT;
    else if (f.GetNominalsOfContinuousStates(c, x, nx) == std_fmi2OK) s = M_INSTANTIATED;
    quiet--;
    return s;
}

static void run_me_matrix(const char* guid, unsigned fixed_vr) {
    int cells = 0, allowed = 0, refused = 0, bad = 0;
    for (int s = 0; s < M_STATES; s++) {
        for (size_t r = 0; r < N_ME_ROWS; r++) {
            const MeRow* row = &me_rows[r];
            std_fmi2Component c = m_reach(guid, s, fixed_vr);
            if (!c) { printf("FAIL me matrix: could not reach %s (%s)\n", m_state_name[s], last_message); bad++; continue; }
            cells++;
            int before = error_messages;
            std_fmi2Status st = row->call(c);
            int logged = error_messages > before;
            int is_allowed = (row->allowed & M_IN(s)) != 0;
            int expect = is_allowed ? (row->next >= 0 ? row->next : s) : s;
            int now = m_probe(c);
            /* terminated and error both probe as -2 (they allow the same ME calls) */
            int same = now == expect || (now == -2 && (expect == M_TERMINATED || expect == M_ERROR));
            int ok = is_allowed ? st == std_fmi2OK && same : st == std_fmi2Error && logged && same;
            if (is_allowed) allowed++; else refused++;
            if (!ok) {
                bad++;
                printf("FAIL me matrix: %s in %s: status %d, then in state %d (expected %s -> %d; %s)\n", row->name,
                       m_state_name[s], (int)st, now, is_allowed ? "fmi2OK" : "fmi2Error", expect, last_message);
            }
            f.FreeInstance(c);
        }
    }
    char what[256];
    snprintf(what, sizeof what,
             "me matrix: %d ME functions x %d states: %d cells (%d allowed: fmi2OK and the right next state; %d refused: "
             "fmi2Error, logged, state unchanged)",
             (int)N_ME_ROWS, M_STATES, cells, allowed, refused);
    check(bad == 0 && cells == (int)N_ME_ROWS * M_STATES, what);
}

int main(int argc, char** argv) {
    if (argc < 2) {
        fprintf(stderr, "usage: %s LIB.so guid=GUID nx=N nz=N input=VR fixed=VR [stop=T]\n", argv[0]);
        return 2;
    }
    const char* guid = NULL;
    unsigned input_vr = 0, fixed_vr = 0;
    double stop = 2.0;
    for (int i = 2; i < argc; i++) {
        const char* a = argv[i];
        if (strncmp(a, "guid=", 5) == 0) guid = a + 5;
        else if (strncmp(a, "nx=", 3) == 0) nx = (size_t)strtoul(a + 3, NULL, 10);
        else if (strncmp(a, "nz=", 3) == 0) nz = (size_t)strtoul(a + 3, NULL, 10);
        else if (strncmp(a, "input=", 6) == 0) input_vr = (unsigned)strtoul(a + 6, NULL, 10);
        else if (strncmp(a, "fixed=", 6) == 0) fixed_vr = (unsigned)strtoul(a + 6, NULL, 10);
        else if (strncmp(a, "stop=", 5) == 0) stop = strtod(a + 5, NULL);
        else if (getenv("ME_CHECK_VERBOSE")) quiet = 0;
    }
    if (!guid || nx == 0 || nx > MAXN || nz > MAXN) { fprintf(stderr, "guid=, nx= (1..%d) and nz= are required\n", MAXN); return 2; }
    void* lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { printf("FAIL dlopen %s: %s\nme_check: 0 passed, 1 failed\n", argv[1], dlerror()); return 1; }
    void* p;
    int missing = 0;
#define RESOLVE(name) p = dlsym(lib, "fmi2" #name); if (!p) { printf("FAIL missing symbol fmi2" #name "\n"); missing++; } memcpy(&f.name, &p, sizeof p);
    COMMON(RESOLVE)
    ME_FUNCTIONS(RESOLVE)
    RESOLVE(NewDiscreteStates)
    check(!missing, "every Model Exchange symbol resolves");
    if (missing) { printf("me_check: %d passed, %d failed\n", passed, failed); return 1; }

    int events = 0, jumps = 0;
    double h = 1e-4;
    double t_me = me_run(guid, stop, h, &events, &jumps);
    double t_cs = cs_run(guid, stop, 1e-3);
    char what[256];
    snprintf(what, sizeof what, "ME run (RK4 at %g s, zeros by bisection): %d events, %d state jumps, terminated at t = %.9f s", h, events, jumps, t_me);
    check(t_me > 0.0 && events >= 1, what);
    snprintf(what, sizeof what, "the same termination time as co-simulation (%.9f s) to 1e-6 s", t_cs);
    check(t_cs > 0.0 && fabs(t_me - t_cs) < 1e-6, what);
    misuse(guid, input_vr, fixed_vr);
    run_me_matrix(guid, fixed_vr);
    printf("me_check: %d passed, %d failed\n", passed, failed);
    return failed ? 1 : 0;
}
