/*
 * third_party_pd: a plain PD walking controller for the biped plant, written as somebody outside
 * the project would: in C, with its own FMI 2.0 Co-Simulation implementation and its own
 * modelDescription.xml (beside this file), using nothing of the project but the plant's
 * documented variable names.
 *
 * The law is eq 15 of docs/model.md with the reference gait's gains (scripts/simulate_plant.py,
 * pd_torques), without gravity compensation:
 *
 *   theta3 = q1 + q2 + q3                       (absolute torso angle)
 *   theta6 = q1 + q2 + q4 + q5 + q6             (absolute swing-foot angle)
 *   tau3   = kp_torso (theta_torso - theta3) - kd_torso d(theta3)/dt
 *   tau6   = kp_foot  (theta_foot  - theta6) - kd_foot  d(theta6)/dt
 *   tau1 = tau2 = tau4 = tau5 = 0
 *
 * A static law with direct feedthrough: the outputs are computed from the inputs when they are
 * read. fmi2DoStep only advances the time.
 *
 * Value references: q[i] = i - 1, qd[i] = 5 + i, tau[i] = 11 + i, then the parameters 18..23.
 * Build: gcc -std=c11 -shared -fPIC -DPD_GUID='"{...}"' third_party_pd.c -o third_party_pd.so
 * (PD_GUID: the guid of modelDescription.xml.)
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef PD_GUID
#error "define PD_GUID as the guid of modelDescription.xml"
#endif

/* ---- the FMI 2.0 types (fmi2TypesPlatform.h, fmi2FunctionTypes.h), as the standard gives them */
typedef void* fmi2Component;
typedef void* fmi2ComponentEnvironment;
typedef void* fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char* fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef void* (*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void*);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);
typedef struct {
    const fmi2CallbackLogger logger;
    const fmi2CallbackAllocateMemory allocateMemory;
    const fmi2CallbackFreeMemory freeMemory;
    const fmi2StepFinished stepFinished;
    const fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;
#define fmi2True 1
#define fmi2False 0
#define EXPORT __attribute__((visibility("default")))

/* ---- the model ------------------------------------------------------------ */

enum { N_Q = 6, VR_Q = 0, VR_QD = 6, VR_TAU = 12, VR_KP_TORSO = 18, VR_KD_TORSO, VR_KP_FOOT, VR_KD_FOOT, VR_THETA_TORSO, VR_THETA_FOOT, N_VR };
static const double DEFAULTS[6] = {150.0, 100.0, 80.0, 10.0, 1.75, 0.0}; /* kp_torso kd_torso kp_foot kd_foot theta_torso theta_foot */

typedef enum { INSTANTIATED, INITIALISATION, STEP, TERMINATED } State;

typedef struct {
    char* name;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    int logging;
    State state;
    double time;
    double q[N_Q], qd[N_Q];
    double p[6];
} Pd;

static void log_error(Pd* c, const char* fmt, ...) {
    char buf[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    if (c->logger) c->logger(c->env, c->name, fmi2Error, "logStatusError", "%s", buf);
}

static void torques(const Pd* c, double tau[N_Q]) {
    const double* q = c->q;
    const double* qd = c->qd;
    double th3 = q[0] + q[1] + q[2], th3d = qd[0] + qd[1] + qd[2];
    double th6 = q[0] + q[1] + q[3] + q[4] + q[5];
    double th6d = qd[0] + qd[1] + qd[3] + qd[4] + qd[5];
    for (int i = 0; i < N_Q; i++) tau[i] = 0.0;
    tau[2] = c->p[0] * (c->p[4] - th3) - c->p[1] * th3d;
    tau[5] = c->p[2] * (c->p[5] - th6) - c->p[3] * th6d;
}

static void defaults(Pd* c) {
    for (int i = 0; i < N_Q; i++) c->q[i] = c->qd[i] = 0.0;
    memcpy(c->p, DEFAULTS, sizeof c->p);
    c->time = 0.0;
    c->state = INSTANTIATED;
}

/* ---- the FMI 2.0 Co-Simulation functions ---------------------------------- */

EXPORT const char* fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char* fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                     const fmi2CallbackFunctions* functions, fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions || !functions->logger) return NULL;
    Pd tmp = {0};
    tmp.logger = functions->logger;
    tmp.env = functions->componentEnvironment;
    tmp.name = (char*)(instanceName ? instanceName : "third_party_pd");
    if (fmuType != fmi2CoSimulation) { log_error(&tmp, "fmi2Instantiate: only co-simulation"); return NULL; }
    if (!fmuGUID || strcmp(fmuGUID, PD_GUID) != 0) { log_error(&tmp, "fmi2Instantiate: wrong GUID %s", fmuGUID ? fmuGUID : "(null)"); return NULL; }
    Pd* c = calloc(1, sizeof *c);
    if (!c) return NULL;
    c->logger = functions->logger;
    c->env = functions->componentEnvironment;
    c->logging = loggingOn;
    c->name = malloc(strlen(tmp.name) + 1);
    if (!c->name) { free(c); return NULL; }
    strcpy(c->name, tmp.name);
    defaults(c);
    return c;
}

EXPORT void fmi2FreeInstance(fmi2Component c) {
    Pd* p = c;
    if (!p) return;
    free(p->name);
    free(p);
}

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)n;
    (void)cats;
    ((Pd*)c)->logging = on;
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start, fmi2Boolean stopDefined, fmi2Real stop) {
    Pd* p = c;
    (void)tolDefined;
    (void)tol;
    (void)stopDefined;
    (void)stop;
    if (p->state != INSTANTIATED) { log_error(p, "fmi2SetupExperiment: only after fmi2Instantiate"); return fmi2Error; }
    p->time = start;
    return fmi2OK;
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Pd* p = c;
    if (p->state != INSTANTIATED) { log_error(p, "fmi2EnterInitializationMode: wrong state"); return fmi2Error; }
    p->state = INITIALISATION;
    return fmi2OK;
}

EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Pd* p = c;
    if (p->state != INITIALISATION) { log_error(p, "fmi2ExitInitializationMode: wrong state"); return fmi2Error; }
    p->state = STEP;
    return fmi2OK;
}

EXPORT fmi2Status fmi2Terminate(fmi2Component c) {
    ((Pd*)c)->state = TERMINATED;
    return fmi2OK;
}

EXPORT fmi2Status fmi2Reset(fmi2Component c) {
    defaults(c);
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Pd* p = c;
    double tau[N_Q];
    torques(p, tau);
    for (size_t i = 0; i < n; i++) {
        unsigned r = vr[i];
        if (r < VR_QD) value[i] = p->q[r - VR_Q];
        else if (r < VR_TAU) value[i] = p->qd[r - VR_QD];
        else if (r < VR_KP_TORSO) value[i] = tau[r - VR_TAU];
        else if (r < N_VR) value[i] = p->p[r - VR_KP_TORSO];
        else { log_error(p, "fmi2GetReal: no variable with value reference %u", r); return fmi2Error; }
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    Pd* p = c;
    for (size_t i = 0; i < n; i++) {
        unsigned r = vr[i];
        if (r >= N_VR || (r >= VR_TAU && r < VR_KP_TORSO)) { log_error(p, "fmi2SetReal: value reference %u is not an input or parameter", r); return fmi2Error; }
        if (r >= VR_KP_TORSO && p->state != INSTANTIATED && p->state != INITIALISATION) {
            log_error(p, "fmi2SetReal: parameter %u is fixed after initialisation", r);
            return fmi2Error;
        }
        if (!isfinite(value[i])) { log_error(p, "fmi2SetReal: value reference %u: not a finite number", r); return fmi2Error; }
    }
    for (size_t i = 0; i < n; i++) {
        unsigned r = vr[i];
        if (r < VR_QD) p->q[r - VR_Q] = value[i];
        else if (r < VR_TAU) p->qd[r - VR_QD] = value[i];
        else p->p[r - VR_KP_TORSO] = value[i];
    }
    return fmi2OK;
}

/* No Integer, Boolean or String variables. */
#define NO_VARIABLES(fn, T)                                                                              \
    EXPORT fmi2Status fn(fmi2Component c, const fmi2ValueReference vr[], size_t n, T value[]) {         \
        (void)value;                                                                                     \
        if (n == 0) return fmi2OK;                                                                       \
        log_error(c, #fn ": no variable with value reference %u", vr[0]);                                \
        return fmi2Error;                                                                                \
    }
NO_VARIABLES(fmi2GetInteger, fmi2Integer)
NO_VARIABLES(fmi2GetBoolean, fmi2Boolean)
NO_VARIABLES(fmi2GetString, fmi2String)
NO_VARIABLES(fmi2SetInteger, const fmi2Integer)
NO_VARIABLES(fmi2SetBoolean, const fmi2Boolean)
NO_VARIABLES(fmi2SetString, const fmi2String)

/* Not supported (canGetAndSetFMUstate, canSerializeFMUstate, providesDirectionalDerivative and
 * canInterpolateInputs are false; maxOutputDerivativeOrder is 0): fmi2Error, logged. Their
 * parameters are unused. */
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-parameter"
#define UNSUPPORTED(fn, ...)                                          \
    EXPORT fmi2Status fn(fmi2Component c, __VA_ARGS__) {              \
        log_error(c, #fn " is not supported by third_party_pd");      \
        return fmi2Error;                                             \
    }
UNSUPPORTED(fmi2GetFMUstate, fmi2FMUstate* s)
UNSUPPORTED(fmi2SetFMUstate, fmi2FMUstate s)
UNSUPPORTED(fmi2FreeFMUstate, fmi2FMUstate* s)
UNSUPPORTED(fmi2SerializedFMUstateSize, fmi2FMUstate s, size_t* n)
UNSUPPORTED(fmi2SerializeFMUstate, fmi2FMUstate s, fmi2Byte b[], size_t n)
UNSUPPORTED(fmi2DeSerializeFMUstate, const fmi2Byte b[], size_t n, fmi2FMUstate* s)
UNSUPPORTED(fmi2GetDirectionalDerivative, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[], size_t nz,
            const fmi2Real dv[], fmi2Real dz[])
UNSUPPORTED(fmi2SetRealInputDerivatives, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[], const fmi2Real v[])
UNSUPPORTED(fmi2GetRealOutputDerivatives, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[], fmi2Real v[])
UNSUPPORTED(fmi2GetStatus, const fmi2StatusKind k, fmi2Status* v)
UNSUPPORTED(fmi2GetIntegerStatus, const fmi2StatusKind k, fmi2Integer* v)
UNSUPPORTED(fmi2GetStringStatus, const fmi2StatusKind k, fmi2String* v)
#pragma GCC diagnostic pop

EXPORT fmi2Status fmi2CancelStep(fmi2Component c) {
    log_error(c, "fmi2CancelStep: there is never a step in progress");
    return fmi2Error;
}

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Pd* p = c;
    (void)noSetPrior;
    if (p->state != STEP) { log_error(p, "fmi2DoStep: not in step mode"); return fmi2Error; }
    if (!(h > 0.0) || !isfinite(t) || fabs(t - p->time) > 1e-9 * fmax(1.0, fabs(t))) {
        log_error(p, "fmi2DoStep(%g, %g): the FMU is at t = %g", t, h, p->time);
        return fmi2Error;
    }
    p->time = t + h;
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real* v) {
    if (k != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = ((Pd*)c)->time;
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean* v) {
    (void)c;
    if (k != fmi2Terminated) return fmi2Discard;
    *v = fmi2False;
    return fmi2OK;
}
