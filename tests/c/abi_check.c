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
 * serialise and restore the FMU state, terminate and free.
 *
 * Usage: abi_check LIB.so guid=GUID [h=STEP] [steps=N] [set=VR:VALUE]...
 *                  [out=NAME:VR]... [bad=VR]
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
    printf("     [%s] %s (status %d): %s\n", instance ? instance : "?", category ? category : "?", (int)status, buf);
}

static void* sym(void* lib, const char* name) {
    void* p = dlsym(lib, name);
    if (!p) {
        printf("FAIL missing symbol %s\n", name);
        failed++;
    }
    return p;
}

#define MAX_ARGS 256

int main(int argc, char** argv) {
    if (argc < 3) {
        fprintf(stderr, "usage: %s LIB.so guid=GUID [h=STEP] [steps=N] [set=VR:VALUE]... [out=NAME:VR]... [bad=VR] [fixed=VR] [cycles=N]\n", argv[0]);
        return 2;
    }
    const char* guid = NULL;
    double h = 1e-3;
    int steps = 10;
    int cycles = 0; /* extra instantiate/initialise/step/serialise/free cycles (for valgrind) */
    unsigned set_vr[MAX_ARGS], out_vr[MAX_ARGS], bad_vr = 0xFFFFFFu, fixed_vr = 0xFFFFFFu;
    double set_val[MAX_ARGS];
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
