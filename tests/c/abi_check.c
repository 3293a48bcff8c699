/*
 * ABI check of an FMU shared library built with fmi::export_fmu!.
 *
 * At compile time: every prototype of the cbindgen header
 * include/fmi2_biped.h is type-compatible with the standard's function
 * type written independently in fmi2_standard_types.h, and the callbacks
 * struct has the standard's layout.
 *
 * At run time: dlopen the library given on the command line, resolve every
 * fmi2 symbol into a pointer of the standard's type, then instantiate with a
 * C variadic logger, set parameters, step, read outputs, exercise a wrong
 * call order and an unknown value reference (expecting fmi2Error), save,
 * serialise and restore the FMU state, terminate and free. Then stopTime
 * (steps up to it, to it up to rounding, past it), and the call-sequence
 * matrix: every fmi2 function called in every state of the co-simulation
 * state machine (FMI 2.0, 4.2.4), each on a fresh instance, against the
 * standard's table written down here: allowed calls give their status and
 * lead to the right state, the others give fmi2Error with a logged message
 * naming the function and leave the state as it was; the instance is freed
 * after every cell.
 *
 * Usage: abi_check LIB.so guid=GUID [h=STEP] [steps=N] [set=VR:VALUE]...
 *                  [out=NAME:VR]... [bad=VR] [fixed=VR] [cycles=N]
 *                  [input=VR:VALUE] [discard=VR:VALUE] [discard_time=T]
 *                  [error=VR:VALUE] [fatal=VR]
 * input: a Real input the matrix sets; discard (a Real parameter set in
 * initialisation mode) and discard_time (one step of that length returns
 * fmi2Discard) reach stepFailed; error (default: fixed set to -1) makes
 * fmi2ExitInitializationMode fail; fatal (a Boolean parameter) makes the
 * next step panic. States without a way there are reported as skipped.
 * (`cargo xtask c-args ID` prints these arguments for an FMU of the project.)
 * Prints one line per check and ends with "abi_check: N passed, M failed".
 */
#define _POSIX_C_SOURCE 200809L

#include "fmi2_biped.h"
#include "fmi2_standard_types.h"

#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- compile-time checks ------------------------------------------------ */

#define SAME_TYPE(a, b) _Static_assert(__builtin_types_compatible_p(a, b), #a " is not compatible with " #b)

SAME_TYPE(fmi2Component, std_fmi2Component);
SAME_TYPE(fmi2ComponentEnvironment, std_fmi2ComponentEnvironment);
SAME_TYPE(fmi2FMUstate, std_fmi2FMUstate);
SAME_TYPE(fmi2ValueReference, std_fmi2ValueReference);
SAME_TYPE(fmi2Real, std_fmi2Real);
SAME_TYPE(fmi2Integer, std_fmi2Integer);
SAME_TYPE(fmi2Boolean, std_fmi2Boolean);
SAME_TYPE(fmi2Char, std_fmi2Char);
SAME_TYPE(fmi2String, std_fmi2String);
SAME_TYPE(fmi2Byte, std_fmi2Byte);
SAME_TYPE(fmi2Status, std_fmi2Status);
SAME_TYPE(fmi2Type, std_fmi2Type);
SAME_TYPE(fmi2StatusKind, std_fmi2StatusKind);
SAME_TYPE(fmi2CallbackLogger, std_fmi2CallbackLogger);
SAME_TYPE(fmi2CallbackAllocateMemory, std_fmi2CallbackAllocateMemory);
SAME_TYPE(fmi2CallbackFreeMemory, std_fmi2CallbackFreeMemory);
SAME_TYPE(fmi2StepFinished, std_fmi2StepFinished);

_Static_assert(fmi2OK == std_fmi2OK && fmi2Warning == std_fmi2Warning && fmi2Discard == std_fmi2Discard &&
               fmi2Error == std_fmi2Error && fmi2Fatal == std_fmi2Fatal && fmi2Pending == std_fmi2Pending, "fmi2Status values");
_Static_assert(fmi2ModelExchange == std_fmi2ModelExchange && fmi2CoSimulation == std_fmi2CoSimulation, "fmi2Type values");
_Static_assert(fmi2DoStepStatus == std_fmi2DoStepStatus && fmi2PendingStatus == std_fmi2PendingStatus &&
               fmi2LastSuccessfulTime == std_fmi2LastSuccessfulTime && fmi2Terminated == std_fmi2Terminated, "fmi2StatusKind values");
_Static_assert(fmi2True == 1 && fmi2False == 0, "fmi2Boolean values");

/* The callbacks struct: same size, same member offsets and types. */
#define SAME_MEMBER(m)                                                                                      \
    _Static_assert(offsetof(fmi2CallbackFunctions, m) == offsetof(std_fmi2CallbackFunctions, m), #m " offset"); \
    SAME_TYPE(__typeof__(((fmi2CallbackFunctions*)0)->m), __typeof__(((std_fmi2CallbackFunctions*)0)->m))
_Static_assert(sizeof(fmi2CallbackFunctions) == sizeof(std_fmi2CallbackFunctions), "fmi2CallbackFunctions size");
SAME_MEMBER(logger);
SAME_MEMBER(allocateMemory);
SAME_MEMBER(freeMemory);
SAME_MEMBER(stepFinished);
SAME_MEMBER(componentEnvironment);

/* fmi2Instantiate takes a pointer to the (separately checked) struct. */
typedef std_fmi2Component std_fmi2InstantiateTYPE_with_header_struct(std_fmi2String, std_fmi2Type, std_fmi2String, std_fmi2String,
                                                                      const fmi2CallbackFunctions*, std_fmi2Boolean, std_fmi2Boolean);
SAME_TYPE(__typeof__(fmi2Instantiate), std_fmi2InstantiateTYPE_with_header_struct);

/* Every other function: X(name) */
#define FMI2_FUNCTIONS(X)                                                                                                        \
    X(GetTypesPlatform) X(GetVersion) X(SetDebugLogging) X(FreeInstance) X(SetupExperiment) X(EnterInitializationMode)           \
    X(ExitInitializationMode) X(Terminate) X(Reset) X(GetReal) X(GetInteger) X(GetBoolean) X(GetString) X(SetReal) X(SetInteger) \
    X(SetBoolean) X(SetString) X(GetFMUstate) X(SetFMUstate) X(FreeFMUstate) X(SerializedFMUstateSize) X(SerializeFMUstate)    \
    X(DeSerializeFMUstate) X(GetDirectionalDerivative) X(SetRealInputDerivatives) X(GetRealOutputDerivatives) X(DoStep)         \
    X(CancelStep) X(GetStatus) X(GetRealStatus) X(GetIntegerStatus) X(GetBooleanStatus) X(GetStringStatus)

#define CHECK_PROTOTYPE(f) SAME_TYPE(__typeof__(fmi2##f), std_fmi2##f##TYPE);
FMI2_FUNCTIONS(CHECK_PROTOTYPE)

/* ---- run-time checks ---------------------------------------------------- */

typedef struct {
#define FIELD(f) std_fmi2##f##TYPE* f;
    FMI2_FUNCTIONS(FIELD)
    std_fmi2InstantiateTYPE* Instantiate;
} Fmi2;

static int passed = 0, failed = 0;
static int messages = 0, error_messages = 0;
static int quiet = 0;             /* while set, the logger only counts and keeps the last message */
static char last_message[2048];   /* the last message logged */

static void check(int ok, const char* what) {
    printf("%s %s\n", ok ? "ok  " : "FAIL", what);
    if (ok) passed++; else failed++;
}

static void logger(std_fmi2ComponentEnvironment env, std_fmi2String instance, std_fmi2Status status, std_fmi2String category,
                   std_fmi2String format, ...) {
    char buf[2048];
    va_list ap;
    va_start(ap, format);
    vsnprintf(buf, sizeof buf, format, ap);
    va_end(ap);
    (void)env;
    messages++;
    if (status == std_fmi2Error) error_messages++;
    memcpy(last_message, buf, sizeof last_message);
    if (!quiet) printf("     [%s] %s (status %d): %s\n", instance ? instance : "?", category ? category : "?", (int)status, buf);
}

static void* sym(void* lib, const char* name) {
    void* p = dlsym(lib, name);
    if (!p) {
        printf("FAIL missing symbol %s\n", name);
        failed++;
    }
    return p;
}

/* ---- the call-sequence matrix: every function in every state ------------ */

/* The states of the co-simulation state machine (FMI 2.0, section 4.2.4), without the
   asynchronous stepInProgress / stepCanceled (these FMUs step synchronously). */
enum { S_INSTANTIATED, S_INIT_MODE, S_STEP_COMPLETE, S_STEP_FAILED, S_TERMINATED, S_ERROR, S_FATAL, N_STATES };
static const char* const state_name[N_STATES] = {"instantiated", "initializationMode", "stepComplete", "stepFailed",
                                                 "terminated", "error", "fatal"};
#define IN(s) (1u << (s))
#define ALL_STATES (IN(S_INSTANTIATED) | IN(S_INIT_MODE) | IN(S_STEP_COMPLETE) | IN(S_STEP_FAILED) | IN(S_TERMINATED) | IN(S_ERROR) | IN(S_FATAL))
/* The standard's table, written down independently of fmi/src/instance/states.rs. Each mask is the set of
   states in which the standard allows the function (column "x" of the table; footnotes that only
   restrict which variables may be read or written are not about the state). */
#define T_ANY (IN(S_INSTANTIATED) | IN(S_INIT_MODE) | IN(S_STEP_COMPLETE) | IN(S_STEP_FAILED) | IN(S_TERMINATED) | IN(S_ERROR))
#define T_GET (IN(S_INIT_MODE) | IN(S_STEP_COMPLETE) | IN(S_STEP_FAILED) | IN(S_TERMINATED) | IN(S_ERROR))
#define T_SET (IN(S_INSTANTIATED) | IN(S_INIT_MODE) | IN(S_STEP_COMPLETE))
#define T_STATUS (IN(S_STEP_COMPLETE) | IN(S_STEP_FAILED) | IN(S_TERMINATED))

/* What reaches the states beyond stepComplete (arguments of abi_check, per library). */
typedef struct {
    int have_discard_param; unsigned discard_vr; double discard_value; /* set in initialisation mode */
    double discard_time;     /* one fmi2DoStep of this length returns fmi2Discard (0: stepFailed not reachable) */
    int have_error; unsigned error_vr; double error_value;       /* makes fmi2ExitInitializationMode fail */
    int have_fatal; unsigned fatal_vr;                           /* Boolean: the next fmi2DoStep panics */
    int have_input; unsigned input_vr; double input_value;       /* a Real input (settable in every set state) */
    unsigned out_vr;                                             /* a Real output */
} Triggers;

typedef struct {
    Fmi2* f;
    const char* guid;
    std_fmi2CallbackFunctions* cb;
    const Triggers* tr;
    double h;
    std_fmi2Component c;
    std_fmi2FMUstate s0;  /* saved in instantiated */
    std_fmi2Byte* bytes;  /* s0 serialised */
    size_t size;
    double t;             /* the instance's time */
} Ctx;

/* Creates an instance and drives it into state s; 1 if it got there. */
static int reach(Ctx* x, int s) {
    Fmi2* f = x->f;
    const Triggers* tr = x->tr;
    x->c = f->Instantiate("matrix", std_fmi2CoSimulation, x->guid, NULL, x->cb, 0, 0);
    x->s0 = NULL;
    x->bytes = NULL;
    x->size = 0;
    x->t = 0.0;
    if (!x->c) return 0;
    if (f->GetFMUstate(x->c, &x->s0) != std_fmi2OK || f->SerializedFMUstateSize(x->c, x->s0, &x->size) != std_fmi2OK) return 0;
    x->bytes = malloc(x->size ? x->size : 1);
    if (!x->bytes || f->SerializeFMUstate(x->c, x->s0, x->bytes, x->size) != std_fmi2OK) return 0;
    if (s == S_INSTANTIATED) return 1;
    if (f->SetupExperiment(x->c, 0, 0.0, 0.0, 0, 0.0) != std_fmi2OK || f->EnterInitializationMode(x->c) != std_fmi2OK) return 0;
    if (s == S_INIT_MODE) return 1;
    if (s == S_STEP_FAILED && tr->have_discard_param && f->SetReal(x->c, &tr->discard_vr, 1, &tr->discard_value) != std_fmi2OK) return 0;
    if (s == S_ERROR) return f->SetReal(x->c, &tr->error_vr, 1, &tr->error_value) == std_fmi2OK && f->ExitInitializationMode(x->c) == std_fmi2Error;
    std_fmi2Boolean yes = 1; /* fmi2True */
    if (s == S_FATAL && f->SetBoolean(x->c, &tr->fatal_vr, 1, &yes) != std_fmi2OK) return 0;
    if (f->ExitInitializationMode(x->c) != std_fmi2OK) return 0;
    switch (s) {
    case S_STEP_COMPLETE: return 1;
    case S_TERMINATED: return f->Terminate(x->c) == std_fmi2OK;
    case S_STEP_FAILED: return f->DoStep(x->c, 0.0, tr->discard_time, 1) == std_fmi2Discard;
    case S_FATAL: return f->DoStep(x->c, 0.0, x->h, 1) == std_fmi2Fatal;
    default: return 0;
    }
}

static int reachable(const Triggers* tr, int s) {
    switch (s) {
    case S_STEP_FAILED: return tr->discard_time > 0.0;
    case S_ERROR: return tr->have_error;
    case S_FATAL: return tr->have_fatal;
    default: return 1;
    }
}

/* Which state is the instance in? Asked from outside with calls that change nothing (nvr = 0),
   distinguished by the table itself; stepFailed and terminated differ only in fmi2Terminate, so
   that one goes last (it may change the state: call this only at the end of a cell). -1 if the
   answers fit no state. */
static int probe(Ctx* x) {
    Fmi2* f = x->f;
    std_fmi2Real r = 0.0;
    int get = f->GetReal(x->c, NULL, 0, NULL) == std_fmi2OK;
    int set = f->SetReal(x->c, NULL, 0, NULL) == std_fmi2OK;
    int status = f->GetRealStatus(x->c, std_fmi2LastSuccessfulTime, &r) == std_fmi2OK;
    int out_der = f->GetRealOutputDerivatives(x->c, NULL, 0, NULL, NULL) == std_fmi2OK;
    if (!get && set && !status && !out_der) return S_INSTANTIATED;
    if (get && set && !status && !out_der) return S_INIT_MODE;
    if (get && set && status && out_der) return S_STEP_COMPLETE;
    if (get && !set && !status && out_der) return S_ERROR;
    if (!get && !set && !status && !out_der) return S_FATAL;
    if (get && !set && status && out_der) return f->Terminate(x->c) == std_fmi2OK ? S_STEP_FAILED : S_TERMINATED;
    return -1;
}

#define SAME (-1)  /* an allowed call leaves the state as it is */
#define FREED (-2) /* fmi2FreeInstance */

typedef struct {
    const char* name;
    unsigned allowed;          /* the standard's table */
    std_fmi2Status expect;     /* status of the call where allowed */
    int next;                  /* state after the call where allowed (or SAME / FREED) */
    std_fmi2Status (*call)(Ctx*);
} Row;

#define CALL(name) static std_fmi2Status call_##name(Ctx* x)
CALL(GetTypesPlatform) { return strcmp(x->f->GetTypesPlatform(), "default") == 0 ? std_fmi2OK : std_fmi2Fatal; }
CALL(GetVersion) { return strcmp(x->f->GetVersion(), "2.0") == 0 ? std_fmi2OK : std_fmi2Fatal; }
CALL(SetDebugLogging) { const char* cat[] = {"logStatusError"}; return x->f->SetDebugLogging(x->c, 1, 1, cat); }
CALL(FreeInstance) {
    std_fmi2Component old = x->c;
    x->f->FreeInstance(old);
    x->c = NULL;
    /* The freed pointer is refused, not dereferenced. */
    return x->f->Reset(old) == std_fmi2Error ? std_fmi2OK : std_fmi2Fatal;
}
CALL(SetupExperiment) { return x->f->SetupExperiment(x->c, 0, 0.0, 0.0, 0, 0.0); }
CALL(EnterInitializationMode) { return x->f->EnterInitializationMode(x->c); }
CALL(ExitInitializationMode) { return x->f->ExitInitializationMode(x->c); }
CALL(Terminate) { return x->f->Terminate(x->c); }
CALL(Reset) { return x->f->Reset(x->c); }
CALL(GetReal) {
    std_fmi2Real v = NAN;
    std_fmi2Status s = x->f->GetReal(x->c, &x->tr->out_vr, 1, &v);
    return s == std_fmi2OK && !isfinite(v) ? std_fmi2Fatal : s;
}
CALL(GetInteger) { return x->f->GetInteger(x->c, NULL, 0, NULL); }
CALL(GetBoolean) { return x->f->GetBoolean(x->c, NULL, 0, NULL); }
CALL(GetString) { return x->f->GetString(x->c, NULL, 0, NULL); }
CALL(SetReal) { return x->tr->have_input ? x->f->SetReal(x->c, &x->tr->input_vr, 1, &x->tr->input_value) : x->f->SetReal(x->c, NULL, 0, NULL); }
CALL(SetInteger) { return x->f->SetInteger(x->c, NULL, 0, NULL); }
CALL(SetBoolean) { return x->f->SetBoolean(x->c, NULL, 0, NULL); }
CALL(SetString) { return x->f->SetString(x->c, NULL, 0, NULL); }
CALL(GetFMUstate) { std_fmi2FMUstate s = NULL; std_fmi2Status st = x->f->GetFMUstate(x->c, &s); return st == std_fmi2OK && !s ? std_fmi2Fatal : st; }
CALL(SetFMUstate) { return x->f->SetFMUstate(x->c, x->s0); } /* s0 was saved in instantiated */
CALL(FreeFMUstate) { std_fmi2Status st = x->f->FreeFMUstate(x->c, &x->s0); return st == std_fmi2OK && x->s0 ? std_fmi2Fatal : st; }
CALL(SerializedFMUstateSize) { size_t n = 0; std_fmi2Status st = x->f->SerializedFMUstateSize(x->c, x->s0, &n); return st == std_fmi2OK && n != x->size ? std_fmi2Fatal : st; }
CALL(SerializeFMUstate) {
    std_fmi2Byte* b = malloc(x->size);
    std_fmi2Status st = b ? x->f->SerializeFMUstate(x->c, x->s0, b, x->size) : std_fmi2Fatal;
    if (st == std_fmi2OK && memcmp(b, x->bytes, x->size) != 0) st = std_fmi2Fatal;
    free(b);
    return st;
}
CALL(DeSerializeFMUstate) { std_fmi2FMUstate s = NULL; std_fmi2Status st = x->f->DeSerializeFMUstate(x->c, x->bytes, x->size, &s); return st == std_fmi2OK && !s ? std_fmi2Fatal : st; }
CALL(GetDirectionalDerivative) { return x->f->GetDirectionalDerivative(x->c, NULL, 0, NULL, 0, NULL, NULL); }
CALL(SetRealInputDerivatives) { return x->f->SetRealInputDerivatives(x->c, NULL, 0, NULL, NULL); }
CALL(GetRealOutputDerivatives) { return x->f->GetRealOutputDerivatives(x->c, NULL, 0, NULL, NULL); }
CALL(DoStep) { return x->f->DoStep(x->c, x->t, x->h, 1); }
CALL(CancelStep) { return x->f->CancelStep(x->c); }
CALL(GetStatus) { std_fmi2Status v = std_fmi2OK; return x->f->GetStatus(x->c, std_fmi2DoStepStatus, &v); }
CALL(GetRealStatus) {
    std_fmi2Real v = -1.0;
    std_fmi2Status st = x->f->GetRealStatus(x->c, std_fmi2LastSuccessfulTime, &v);
    /* 0 after initialisation; in stepFailed the time the model stopped at */
    return st == std_fmi2OK && !(v >= 0.0 && v <= x->tr->discard_time) ? std_fmi2Fatal : st;
}
CALL(GetIntegerStatus) { std_fmi2Integer v = 0; return x->f->GetIntegerStatus(x->c, std_fmi2LastSuccessfulTime, &v); }
CALL(GetBooleanStatus) { std_fmi2Boolean v = 7; std_fmi2Status st = x->f->GetBooleanStatus(x->c, std_fmi2Terminated, &v); return st == std_fmi2OK && v != 0 && v != 1 ? std_fmi2Fatal : st; }
CALL(GetStringStatus) { std_fmi2String v = NULL; return x->f->GetStringStatus(x->c, std_fmi2PendingStatus, &v); }

static const Row rows[] = {
    {"fmi2GetTypesPlatform", ALL_STATES, std_fmi2OK, SAME, call_GetTypesPlatform},
    {"fmi2GetVersion", ALL_STATES, std_fmi2OK, SAME, call_GetVersion},
    {"fmi2SetDebugLogging", T_ANY, std_fmi2OK, SAME, call_SetDebugLogging},
    /* Not in the table's fatal column; freeing is the one way out of fatal here. */
    {"fmi2FreeInstance", ALL_STATES, std_fmi2OK, FREED, call_FreeInstance},
    {"fmi2SetupExperiment", IN(S_INSTANTIATED), std_fmi2OK, SAME, call_SetupExperiment},
    {"fmi2EnterInitializationMode", IN(S_INSTANTIATED), std_fmi2OK, S_INIT_MODE, call_EnterInitializationMode},
    {"fmi2ExitInitializationMode", IN(S_INIT_MODE), std_fmi2OK, S_STEP_COMPLETE, call_ExitInitializationMode},
    {"fmi2Terminate", IN(S_STEP_COMPLETE) | IN(S_STEP_FAILED), std_fmi2OK, S_TERMINATED, call_Terminate},
    {"fmi2Reset", T_ANY, std_fmi2OK, S_INSTANTIATED, call_Reset},
    {"fmi2GetReal", T_GET, std_fmi2OK, SAME, call_GetReal},
    {"fmi2GetInteger", T_GET, std_fmi2OK, SAME, call_GetInteger},
    {"fmi2GetBoolean", T_GET, std_fmi2OK, SAME, call_GetBoolean},
    {"fmi2GetString", T_GET, std_fmi2OK, SAME, call_GetString},
    {"fmi2SetReal", T_SET, std_fmi2OK, SAME, call_SetReal},
    {"fmi2SetInteger", T_SET, std_fmi2OK, SAME, call_SetInteger},
    {"fmi2SetBoolean", T_SET, std_fmi2OK, SAME, call_SetBoolean},
    {"fmi2SetString", T_SET, std_fmi2OK, SAME, call_SetString},
    {"fmi2GetFMUstate", T_ANY, std_fmi2OK, SAME, call_GetFMUstate},
    {"fmi2SetFMUstate", T_ANY, std_fmi2OK, S_INSTANTIATED, call_SetFMUstate},
    {"fmi2FreeFMUstate", T_ANY, std_fmi2OK, SAME, call_FreeFMUstate},
    {"fmi2SerializedFMUstateSize", T_ANY, std_fmi2OK, SAME, call_SerializedFMUstateSize},
    {"fmi2SerializeFMUstate", T_ANY, std_fmi2OK, SAME, call_SerializeFMUstate},
    {"fmi2DeSerializeFMUstate", T_ANY, std_fmi2OK, SAME, call_DeSerializeFMUstate},
    {"fmi2GetDirectionalDerivative", T_GET, std_fmi2OK, SAME, call_GetDirectionalDerivative},
    {"fmi2SetRealInputDerivatives", T_SET, std_fmi2OK, SAME, call_SetRealInputDerivatives},
    {"fmi2GetRealOutputDerivatives", IN(S_STEP_COMPLETE) | IN(S_STEP_FAILED) | IN(S_TERMINATED) | IN(S_ERROR), std_fmi2OK, SAME, call_GetRealOutputDerivatives},
    {"fmi2DoStep", IN(S_STEP_COMPLETE), std_fmi2OK, S_STEP_COMPLETE, call_DoStep},
    /* Only in stepInProgress, which never exists: refused everywhere. */
    {"fmi2CancelStep", 0, std_fmi2OK, SAME, call_CancelStep},
    /* No asynchronous step, so no fmi2DoStepStatus / fmi2PendingStatus and no Integer status:
       fmi2Discard ("the slave is not able to return the required status information"). */
    {"fmi2GetStatus", T_STATUS, std_fmi2Discard, SAME, call_GetStatus},
    {"fmi2GetRealStatus", T_STATUS, std_fmi2OK, SAME, call_GetRealStatus},
    {"fmi2GetIntegerStatus", T_STATUS, std_fmi2Discard, SAME, call_GetIntegerStatus},
    {"fmi2GetBooleanStatus", T_STATUS, std_fmi2OK, SAME, call_GetBooleanStatus},
    {"fmi2GetStringStatus", T_STATUS, std_fmi2Discard, SAME, call_GetStringStatus},
};
#define N_ROWS (sizeof rows / sizeof rows[0])

/* Runs every row in every reachable state, each cell on a fresh instance. */
static void run_matrix(Fmi2* f, const char* guid, std_fmi2CallbackFunctions* cb, const Triggers* tr, double h) {
    /* Every function of the API is a row (fmi2Instantiate is the transition out of start/end). */
#define NAME(fn) "fmi2" #fn,
    static const char* const names[] = {FMI2_FUNCTIONS(NAME)};
    int missing = 0;
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        int found = 0;
        for (size_t r = 0; r < N_ROWS; r++) found |= strcmp(names[i], rows[r].name) == 0;
        if (!found) { printf("FAIL %s has no row in the matrix\n", names[i]); missing++; }
    }
    check(!missing && N_ROWS == sizeof names / sizeof names[0], "matrix: every fmi2 function except fmi2Instantiate has a row");
    int cells = 0, allowed = 0, refused = 0, unreachable = 0, bad = 0, states_ok = 0;
    for (int s = 0; s < N_STATES; s++) {
        if (!reachable(tr, s)) {
            printf("     matrix: state %s is not reachable from outside in this FMU (%d cells skipped)\n", state_name[s], (int)N_ROWS);
            unreachable += (int)N_ROWS;
            continue;
        }
        int reached = 1;
        for (size_t r = 0; r < N_ROWS && reached; r++) {
            const Row* row = &rows[r];
            Ctx x = {f, guid, cb, tr, h, NULL, NULL, NULL, 0, 0.0};
            quiet = 1;
            reached = reach(&x, s);
            if (!reached) {
                quiet = 0;
                printf("FAIL matrix: could not bring an instance into state %s (last message: %s)\n", state_name[s], last_message);
                bad++;
                if (x.c) f->FreeInstance(x.c);
                free(x.bytes);
                break;
            }
            int is_allowed = (row->allowed & IN(s)) != 0;
            int errors_before = error_messages;
            last_message[0] = '\0';
            std_fmi2Status st = row->call(&x);
            int logged = error_messages > errors_before && strstr(last_message, row->name) != NULL;
            char message[sizeof last_message];
            memcpy(message, last_message, sizeof message);
            int after = x.c ? probe(&x) : FREED;
            int want_after = is_allowed ? (row->next == SAME ? s : row->next) : s;
            int ok;
            if (is_allowed) {
                ok = st == row->expect && after == want_after;
                allowed++;
            } else {
                ok = st == std_fmi2Error && logged && after == want_after;
                refused++;
            }
            /* The instance stays freeable whatever happened (valgrind checks the memory). */
            if (x.c) f->FreeInstance(x.c);
            free(x.bytes);
            quiet = 0;
            cells++;
            if (!ok) {
                bad++;
                printf("FAIL matrix: %s in %s: %s expected %s -> %s, got status %d -> %s (message: %s)\n", row->name, state_name[s],
                       is_allowed ? "allowed," : "not allowed,", is_allowed ? (row->expect == std_fmi2OK ? "fmi2OK" : "fmi2Discard") : "fmi2Error, logged",
                       want_after == FREED ? "freed" : state_name[want_after], (int)st,
                       after == FREED ? "freed" : after < 0 ? "no known state" : state_name[after], message[0] ? message : "none");
            }
        }
        if (reached) states_ok++;
    }
    char what[256];
    snprintf(what, sizeof what, "matrix: %d functions x %d states: %d cells run (%d allowed: right status and next state; %d refused: fmi2Error, "
             "logged, state kept), %d in states not reachable here, %d failed",
             (int)N_ROWS, N_STATES, cells, allowed, refused, unreachable, bad);
    check(bad == 0, what);
    printf("     matrix-count %d %d %d %d %d\n", cells, allowed, refused, unreachable, bad);
}

/* ---- stopTime (FMI 2.0, fmi2SetupExperiment: "if the environment tries to compute past stopTime
   the FMU has to return fmi2Status = fmi2Error") ----------------------------------------------- */
static void stop_time_checks(Fmi2* f, const char* guid, std_fmi2CallbackFunctions* cb, double h, const unsigned* out_vr) {
    const double stop = 5 * h;
    std_fmi2Component c = f->Instantiate("stop", std_fmi2CoSimulation, guid, NULL, cb, 0, 0);
    check(c && f->SetupExperiment(c, 0, 0.0, 0.0, 1, stop) == std_fmi2OK && f->EnterInitializationMode(c) == std_fmi2OK &&
              f->ExitInitializationMode(c) == std_fmi2OK,
          "stopTime: fmi2SetupExperiment(stopTimeDefined = fmi2True, stopTime = 5 h)");
    if (!c) return;
    double t = 0.0;
    int ok = 1;
    for (int k = 0; k < 5; k++, t += h) ok &= f->DoStep(c, t, h, 1) == std_fmi2OK;
    check(ok, "stopTime: five steps of h reach stopTime (the accumulated rounding is accepted)");
    int before = error_messages;
    check(f->DoStep(c, t, h, 1) == std_fmi2Error && error_messages > before && strstr(last_message, "stopTime") != NULL,
          "stopTime: fmi2DoStep from stopTime on: fmi2Error, logged");
    check(f->DoStep(c, t, 1e-3 * h, 1) == std_fmi2Error, "stopTime: a step ending 1e-3 h past stopTime: fmi2Error");
    std_fmi2Real v = 0.0;
    std_fmi2Real last = -1.0;
    check(f->GetReal(c, out_vr, 1, &v) == std_fmi2OK && f->GetRealStatus(c, std_fmi2LastSuccessfulTime, &last) == std_fmi2OK &&
              fabs(last - stop) <= 1e-12 && f->Terminate(c) == std_fmi2OK,
          "stopTime: after the refused steps the instance is still at stopTime and usable");
    f->FreeInstance(c);

    c = f->Instantiate("stop", std_fmi2CoSimulation, guid, NULL, cb, 0, 0);
    ok = c && f->SetupExperiment(c, 0, 0.0, 0.0, 1, stop) == std_fmi2OK && f->EnterInitializationMode(c) == std_fmi2OK &&
         f->ExitInitializationMode(c) == std_fmi2OK;
    const double end = stop * (1.0 + 1e-12);
    check(ok && f->DoStep(c, 0.0, end, 1) == std_fmi2OK, "stopTime: one step to stopTime (1 + 1e-12), rounding: fmi2OK");
    check(ok && f->DoStep(c, end, h, 1) == std_fmi2Error, "stopTime: and no further: fmi2Error");
    if (c) f->FreeInstance(c);

    c = f->Instantiate("stop", std_fmi2CoSimulation, guid, NULL, cb, 0, 0);
    ok = c && f->SetupExperiment(c, 0, 0.0, 0.0, 0, h) == std_fmi2OK && f->EnterInitializationMode(c) == std_fmi2OK &&
         f->ExitInitializationMode(c) == std_fmi2OK;
    t = 0.0;
    for (int k = 0; k < 10 && ok; k++, t += h) ok &= f->DoStep(c, t, h, 1) == std_fmi2OK;
    check(ok, "stopTime: with stopTimeDefined = fmi2False the stopTime argument (h) is no limit: 10 steps");
    if (c) f->FreeInstance(c);

    c = f->Instantiate("stop", std_fmi2CoSimulation, guid, NULL, cb, 0, 0);
    before = error_messages;
    check(c && f->SetupExperiment(c, 0, 0.0, 1.0, 1, 0.5) == std_fmi2Error && error_messages > before &&
              f->SetupExperiment(c, 0, 0.0, 1.0, 1, 1.0) == std_fmi2OK,
          "stopTime < startTime: fmi2Error, logged; stopTime = startTime: fmi2OK");
    if (c) f->FreeInstance(c);
}

#define MAX_ARGS 256

int main(int argc, char** argv) {
    if (argc < 3) {
        fprintf(stderr, "usage: %s LIB.so guid=GUID [h=STEP] [steps=N] [set=VR:VALUE]... [out=NAME:VR]... [bad=VR] [fixed=VR] [cycles=N]\n"
                        "       [input=VR:VALUE] [discard=VR:VALUE] [discard_time=T] [error=VR:VALUE] [fatal=VR]\n", argv[0]);
        return 2;
    }
    const char* guid = NULL;
    double h = 1e-3;
    int steps = 10;
    int cycles = 0; /* extra instantiate/initialise/step/serialise/free cycles (for valgrind) */
    unsigned set_vr[MAX_ARGS], out_vr[MAX_ARGS], bad_vr = 0xFFFFFFu, fixed_vr = 0xFFFFFFu;
    double set_val[MAX_ARGS];
    /* How the matrix reaches stepFailed, error and fatal, and a Real input to set (see run.sh). */
    Triggers tr = {0, 0, 0.0, 0.0, 0, 0, 0.0, 0, 0, 0, 0, 0.0, 0};
    int have_error_arg = 0;
    const char* out_name[MAX_ARGS];
    int nset = 0, nout = 0;
    for (int i = 2; i < argc; i++) {
        char* a = argv[i];
        if (strncmp(a, "guid=", 5) == 0) guid = a + 5;
        else if (strncmp(a, "h=", 2) == 0) h = strtod(a + 2, NULL);
        else if (strncmp(a, "steps=", 6) == 0) steps = atoi(a + 6);
        else if (strncmp(a, "cycles=", 7) == 0) cycles = atoi(a + 7);
        else if (strncmp(a, "bad=", 4) == 0) bad_vr = (unsigned)strtoul(a + 4, NULL, 10);
        else if (strncmp(a, "fixed=", 6) == 0) fixed_vr = (unsigned)strtoul(a + 6, NULL, 10);
        else if (strncmp(a, "discard_time=", 13) == 0) tr.discard_time = strtod(a + 13, NULL);
        else if (strncmp(a, "fatal=", 6) == 0) { tr.have_fatal = 1; tr.fatal_vr = (unsigned)strtoul(a + 6, NULL, 10); }
        else if (strncmp(a, "input=", 6) == 0 || strncmp(a, "discard=", 8) == 0 || strncmp(a, "error=", 6) == 0) {
            char* eq = strchr(a, '=');
            char* colon = strchr(eq, ':');
            if (!colon) { fprintf(stderr, "bad argument %s\n", a); return 2; }
            unsigned vr = (unsigned)strtoul(eq + 1, NULL, 10);
            double value = strtod(colon + 1, NULL);
            if (a[0] == 'i') { tr.have_input = 1; tr.input_vr = vr; tr.input_value = value; }
            else if (a[0] == 'd') { tr.have_discard_param = 1; tr.discard_vr = vr; tr.discard_value = value; }
            else { have_error_arg = 1; tr.have_error = 1; tr.error_vr = vr; tr.error_value = value; }
        }
        else if (strncmp(a, "set=", 4) == 0 && nset < MAX_ARGS) {
            char* colon = strchr(a + 4, ':');
            if (!colon) { fprintf(stderr, "bad argument %s\n", a); return 2; }
            set_vr[nset] = (unsigned)strtoul(a + 4, NULL, 10);
            set_val[nset++] = strtod(colon + 1, NULL);
        } else if (strncmp(a, "out=", 4) == 0 && nout < MAX_ARGS) {
            char* colon = strrchr(a + 4, ':');
            if (!colon) { fprintf(stderr, "bad argument %s\n", a); return 2; }
            *colon = '\0';
            out_name[nout] = a + 4;
            out_vr[nout++] = (unsigned)strtoul(colon + 1, NULL, 10);
        } else { fprintf(stderr, "unknown argument %s\n", a); return 2; }
    }
    if (!guid) { fprintf(stderr, "guid= is required\n"); return 2; }
    /* By default the fixed parameter set to -1 makes the initialisation fail (a mass, a gain, a stiffness). */
    if (!have_error_arg && fixed_vr != 0xFFFFFFu) { tr.have_error = 1; tr.error_vr = fixed_vr; tr.error_value = -1.0; }
    if (nout > 0) tr.out_vr = out_vr[0];

    void* lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { printf("FAIL dlopen %s: %s\nabi_check: 0 passed, 1 failed\n", argv[1], dlerror()); return 1; }
    Fmi2 f;
    /* POSIX guarantees that dlsym results convert to function pointers; memcpy keeps ISO C quiet. */
    void* p;
    _Static_assert(sizeof p == sizeof f.DoStep, "function pointers are pointer-sized");
#define RESOLVE(name) p = sym(lib, "fmi2" #name); memcpy(&f.name, &p, sizeof p);
    FMI2_FUNCTIONS(RESOLVE)
    RESOLVE(Instantiate)
    if (failed) { printf("abi_check: %d passed, %d failed\n", passed, failed); return 1; }
    check(1, "every fmi2 symbol resolves");

    check(strcmp(f.GetVersion(), "2.0") == 0, "fmi2GetVersion is 2.0");
    check(strcmp(f.GetTypesPlatform(), "default") == 0, "fmi2GetTypesPlatform is default");

    std_fmi2CallbackFunctions cb = {logger, NULL, NULL, NULL, NULL};
    int before = messages;
    std_fmi2Component bad = f.Instantiate("c", std_fmi2CoSimulation, "{not-the-guid}", NULL, &cb, 0, 0);
    check(bad == NULL && messages > before, "wrong GUID: NULL with a logged message");
    char near_guid[256];
    snprintf(near_guid, sizeof near_guid, "%s", guid);
    if (strlen(near_guid) >= 2) near_guid[strlen(near_guid) - 2] ^= 1; /* one hex digit off */
    const char* wrong_guids[] = {near_guid, "", "{00000000-0000-0000-0000-000000000000}"};
    int guid_ok = 1;
    for (int i = 0; i < 3; i++) {
        before = error_messages;
        guid_ok &= f.Instantiate("c", std_fmi2CoSimulation, wrong_guids[i], NULL, &cb, 0, 0) == NULL && error_messages > before &&
                   strstr(last_message, "GUID") != NULL;
    }
    check(guid_ok, "a GUID one digit off, an empty and a null GUID: NULL, logged, the message names the GUID");
    check(f.Instantiate("c", std_fmi2CoSimulation, guid, NULL, NULL, 0, 0) == NULL, "NULL callbacks: NULL");

    std_fmi2Component c = f.Instantiate("abi_check", std_fmi2CoSimulation, guid, NULL, &cb, 0, 1);
    check(c != NULL, "fmi2Instantiate");
    if (!c) { printf("abi_check: %d passed, %d failed\n", passed, failed); return 1; }

    before = error_messages;
    check(f.DoStep(c, 0.0, h, 1) == std_fmi2Error && error_messages > before, "fmi2DoStep before initialisation: fmi2Error, logged");
    check(f.ExitInitializationMode(c) == std_fmi2Error, "fmi2ExitInitializationMode in Instantiated: fmi2Error");
    const char* cats[] = {"logStatusError", "no-such-category"};
    check(f.SetDebugLogging(c, 1, 2, cats) == std_fmi2Error, "fmi2SetDebugLogging with an unknown category: fmi2Error");
    check(f.SetDebugLogging(c, 1, 1, cats) == std_fmi2OK, "fmi2SetDebugLogging(logStatusError)");

    check(f.SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == std_fmi2OK, "fmi2SetupExperiment");
    check(f.EnterInitializationMode(c) == std_fmi2OK, "fmi2EnterInitializationMode");
    int set_ok = 1;
    for (int i = 0; i < nset; i++) set_ok &= f.SetReal(c, &set_vr[i], 1, &set_val[i]) == std_fmi2OK;
    char what[256];
    snprintf(what, sizeof what, "fmi2SetReal of %d parameters", nset);
    check(set_ok, what);
    std_fmi2Real nan_value = NAN;
    if (nset > 0) check(f.SetReal(c, &set_vr[0], 1, &nan_value) == std_fmi2Error, "fmi2SetReal(NaN): fmi2Error");
    std_fmi2Real v = 0.0;
    before = error_messages;
    check(f.GetReal(c, &bad_vr, 1, &v) == std_fmi2Error && error_messages > before, "fmi2GetReal of an unknown VR: fmi2Error, logged");
    check(f.SetReal(c, &bad_vr, 1, &v) == std_fmi2Error, "fmi2SetReal of an unknown VR: fmi2Error");
    check(f.GetReal(c, NULL, 0, NULL) == std_fmi2OK, "fmi2GetReal with nvr = 0 and NULL arrays");
    if (nout > 0) check(f.SetReal(c, &out_vr[0], 1, &v) == std_fmi2Error, "fmi2SetReal of an output: fmi2Error");
    check(f.ExitInitializationMode(c) == std_fmi2OK, "fmi2ExitInitializationMode");
    if (fixed_vr != 0xFFFFFFu) {
        std_fmi2Real was = 0.0, now = 0.0, other = 12345.0;
        before = error_messages;
        check(f.GetReal(c, &fixed_vr, 1, &was) == std_fmi2OK && f.SetReal(c, &fixed_vr, 1, &other) == std_fmi2Error &&
                  error_messages > before && f.GetReal(c, &fixed_vr, 1, &now) == std_fmi2OK && now == was,
              "fmi2SetReal of a fixed parameter after initialisation: fmi2Error, logged, value kept");
    }
    if (nout > 0) check(f.SetReal(c, &out_vr[0], 1, &v) == std_fmi2Error, "fmi2SetReal of an output in step mode: fmi2Error");

    std_fmi2FMUstate s0 = NULL;
    check(f.GetFMUstate(c, &s0) == std_fmi2OK && s0 != NULL, "fmi2GetFMUstate");
    double t = 0.0;
    int step_ok = 1;
    for (int k = 0; k < steps; k++) {
        std_fmi2Status st = f.DoStep(c, t, h, 1);
        if (st != std_fmi2OK) { step_ok = 0; printf("     step %d returned %d\n", k, (int)st); break; }
        t += h;
    }
    snprintf(what, sizeof what, "%d steps of fmi2DoStep(h = %g)", steps, h);
    check(step_ok, what);
    before = error_messages;
    check(f.DoStep(c, t, 0.0, 1) == std_fmi2Error && error_messages > before, "fmi2DoStep(h = 0): fmi2Error, logged");
    check(f.DoStep(c, t, -h, 1) == std_fmi2Error, "fmi2DoStep(h < 0): fmi2Error");
    check(f.DoStep(c, t, NAN, 1) == std_fmi2Error, "fmi2DoStep(h = NaN): fmi2Error");
    check(f.DoStep(c, t + 0.5, h, 1) == std_fmi2Error, "fmi2DoStep at a wrong currentCommunicationPoint: fmi2Error");
    check(f.DoStep(c, t, h, 1) == std_fmi2OK, "fmi2DoStep after the refused ones: the instance is still usable");
    t += h;
    std_fmi2Real last = -1.0;
    check(f.GetRealStatus(c, std_fmi2LastSuccessfulTime, &last) == std_fmi2OK && fabs(last - t) < 1e-12, "fmi2LastSuccessfulTime");
    std_fmi2Boolean term = 1;
    check(f.GetBooleanStatus(c, std_fmi2Terminated, &term) == std_fmi2OK && term == 0, "fmi2Terminated is false");

    std_fmi2Real out[MAX_ARGS];
    int finite = 1;
    check(f.GetReal(c, out_vr, (size_t)nout, out) == std_fmi2OK, "fmi2GetReal of the outputs");
    for (int i = 0; i < nout; i++) {
        printf("     %s = %.15g\n", out_name[i], out[i]);
        finite &= isfinite(out[i]);
    }
    check(finite, "outputs are finite");

    size_t size = 0;
    check(f.SerializedFMUstateSize(c, s0, &size) == std_fmi2OK && size > 0, "fmi2SerializedFMUstateSize");
    std_fmi2Byte* bytes = malloc(size ? size : 1);
    check(bytes && f.SerializeFMUstate(c, s0, bytes, size) == std_fmi2OK, "fmi2SerializeFMUstate");
    std_fmi2FMUstate s1 = NULL;
    check(f.DeSerializeFMUstate(c, bytes, size, &s1) == std_fmi2OK && s1 != NULL, "fmi2DeSerializeFMUstate");
    check(f.DeSerializeFMUstate(c, bytes, size / 2, &s1) == std_fmi2Error, "fmi2DeSerializeFMUstate of truncated bytes: fmi2Error");
    if (size > 20) bytes[size - 1] ^= 0x40;
    std_fmi2FMUstate s2 = NULL;
    check(f.DeSerializeFMUstate(c, bytes, size, &s2) == std_fmi2Error && s2 == NULL, "fmi2DeSerializeFMUstate of corrupted bytes: fmi2Error");
    free(bytes);
    check(f.SetFMUstate(c, s1) == std_fmi2OK, "fmi2SetFMUstate");
    std_fmi2Real again[MAX_ARGS];
    check(f.DoStep(c, 0.0, h, 0) == std_fmi2OK, "fmi2DoStep from the restored time 0");
    check(f.GetReal(c, out_vr, (size_t)nout, again) == std_fmi2OK, "fmi2GetReal after restoring");
    check(f.FreeFMUstate(c, &s0) == std_fmi2OK && s0 == NULL, "fmi2FreeFMUstate");
    check(f.FreeFMUstate(c, &s1) == std_fmi2OK && s1 == NULL, "fmi2FreeFMUstate (deserialised)");

    check(f.CancelStep(c) == std_fmi2Error, "fmi2CancelStep: fmi2Error (no asynchronous step)");
    check(f.Terminate(c) == std_fmi2OK, "fmi2Terminate");
    check(f.DoStep(c, h, h, 1) == std_fmi2Error, "fmi2DoStep after fmi2Terminate: fmi2Error");
    f.FreeInstance(c);
    check(1, "fmi2FreeInstance");

    stop_time_checks(&f, guid, &cb, h, out_vr);
    run_matrix(&f, guid, &cb, &tr, h);

    /* The full life cycle again and again, with misuse mixed in: under valgrind this shows leaks
       and invalid accesses (run.sh runs a short series, docs/robustness.md the long one). */
    int cycles_ok = 1;
    for (int n = 0; n < cycles && cycles_ok; n++) {
        std_fmi2Component ci = f.Instantiate("cycle", std_fmi2CoSimulation, guid, NULL, &cb, 0, n % 2);
        if (!ci) { cycles_ok = 0; break; }
        cycles_ok &= f.DoStep(ci, 0.0, h, 1) == std_fmi2Error; /* before initialisation */
        cycles_ok &= f.SetupExperiment(ci, 0, 0.0, 0.0, 0, 0.0) == std_fmi2OK;
        cycles_ok &= f.EnterInitializationMode(ci) == std_fmi2OK;
        for (int i = 0; i < nset; i++) cycles_ok &= f.SetReal(ci, &set_vr[i], 1, &set_val[i]) == std_fmi2OK;
        cycles_ok &= f.ExitInitializationMode(ci) == std_fmi2OK;
        cycles_ok &= f.GetReal(ci, &bad_vr, 1, &v) == std_fmi2Error;
        std_fmi2FMUstate sc = NULL;
        cycles_ok &= f.GetFMUstate(ci, &sc) == std_fmi2OK;
        double tc = 0.0;
        for (int k = 0; k < 5; k++, tc += h) cycles_ok &= f.DoStep(ci, tc, h, 1) == std_fmi2OK;
        cycles_ok &= f.GetReal(ci, out_vr, (size_t)nout, out) == std_fmi2OK;
        size_t sz = 0;
        cycles_ok &= f.SerializedFMUstateSize(ci, sc, &sz) == std_fmi2OK;
        std_fmi2Byte* b = malloc(sz ? sz : 1);
        cycles_ok &= b && f.SerializeFMUstate(ci, sc, b, sz) == std_fmi2OK;
        std_fmi2FMUstate sd = NULL;
        cycles_ok &= f.DeSerializeFMUstate(ci, b, sz, &sd) == std_fmi2OK;
        cycles_ok &= f.DeSerializeFMUstate(ci, b, sz / 3, &sd) == std_fmi2Error;
        free(b);
        cycles_ok &= f.SetFMUstate(ci, sd) == std_fmi2OK;
        cycles_ok &= f.FreeFMUstate(ci, &sd) == std_fmi2OK;
        if (n % 3 == 0) cycles_ok &= f.FreeFMUstate(ci, &sc) == std_fmi2OK; /* else freed with the instance */
        if (n % 2 == 0) cycles_ok &= f.Reset(ci) == std_fmi2OK;
        else cycles_ok &= f.Terminate(ci) == std_fmi2OK;
        f.FreeInstance(ci);
    }
    if (cycles > 0) {
        snprintf(what, sizeof what, "%d instantiate/initialise/step/serialise/free cycles", cycles);
        check(cycles_ok, what);
    }
    /* Under valgrind keep the library mapped: after dlclose its static tables (allocated once per
       process) would be reported as lost. */
    if (!getenv("ABI_CHECK_KEEP_LIBRARY")) dlclose(lib);
    printf("abi_check: %d passed, %d failed\n", passed, failed);
    return failed ? 1 : 0;
}
