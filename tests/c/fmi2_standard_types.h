/*
 * The FMI 2.0 platform types and function types, written from the text of
 * the FMI 2.0 specification (section 2.1: fmi2TypesPlatform.h and
 * fmi2FunctionTypes.h), independently of cbindgen and of this project's
 * Rust sources. Every name carries the prefix std_ so that it can be
 * compared with the generated include/fmi2_biped.h in one translation unit.
 */
#ifndef FMI2_STANDARD_TYPES_H
#define FMI2_STANDARD_TYPES_H

#include <stddef.h>

/* fmi2TypesPlatform.h, platform "default" */
typedef void*           std_fmi2Component;
typedef void*           std_fmi2ComponentEnvironment;
typedef void*           std_fmi2FMUstate;
typedef unsigned int    std_fmi2ValueReference;
typedef double          std_fmi2Real;
typedef int             std_fmi2Integer;
typedef int             std_fmi2Boolean;
typedef char            std_fmi2Char;
typedef const std_fmi2Char* std_fmi2String;
typedef char            std_fmi2Byte;

/* fmi2FunctionTypes.h */
typedef enum {
    std_fmi2OK,
    std_fmi2Warning,
    std_fmi2Discard,
    std_fmi2Error,
    std_fmi2Fatal,
    std_fmi2Pending
} std_fmi2Status;

typedef enum {
    std_fmi2ModelExchange,
    std_fmi2CoSimulation
} std_fmi2Type;

typedef enum {
    std_fmi2DoStepStatus,
    std_fmi2PendingStatus,
    std_fmi2LastSuccessfulTime,
    std_fmi2Terminated
} std_fmi2StatusKind;

typedef void  (*std_fmi2CallbackLogger)(std_fmi2ComponentEnvironment, std_fmi2String, std_fmi2Status, std_fmi2String, std_fmi2String, ...);
typedef void* (*std_fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void  (*std_fmi2CallbackFreeMemory)(void*);
typedef void  (*std_fmi2StepFinished)(std_fmi2ComponentEnvironment, std_fmi2Status);

typedef struct {
    const std_fmi2CallbackLogger         logger;
    const std_fmi2CallbackAllocateMemory allocateMemory;
    const std_fmi2CallbackFreeMemory     freeMemory;
    const std_fmi2StepFinished           stepFinished;
    const std_fmi2ComponentEnvironment   componentEnvironment;
} std_fmi2CallbackFunctions;

/* Common functions */
typedef const char* std_fmi2GetTypesPlatformTYPE(void);
typedef const char* std_fmi2GetVersionTYPE(void);
typedef std_fmi2Status std_fmi2SetDebugLoggingTYPE(std_fmi2Component, std_fmi2Boolean, size_t, const std_fmi2String[]);
typedef std_fmi2Component std_fmi2InstantiateTYPE(std_fmi2String, std_fmi2Type, std_fmi2String, std_fmi2String, const std_fmi2CallbackFunctions*, std_fmi2Boolean, std_fmi2Boolean);
typedef void std_fmi2FreeInstanceTYPE(std_fmi2Component);
typedef std_fmi2Status std_fmi2SetupExperimentTYPE(std_fmi2Component, std_fmi2Boolean, std_fmi2Real, std_fmi2Real, std_fmi2Boolean, std_fmi2Real);
typedef std_fmi2Status std_fmi2EnterInitializationModeTYPE(std_fmi2Component);
typedef std_fmi2Status std_fmi2ExitInitializationModeTYPE(std_fmi2Component);
typedef std_fmi2Status std_fmi2TerminateTYPE(std_fmi2Component);
typedef std_fmi2Status std_fmi2ResetTYPE(std_fmi2Component);
typedef std_fmi2Status std_fmi2GetRealTYPE(std_fmi2Component, const std_fmi2ValueReference[], size_t, std_fmi2Real[]);
typedef std_fmi2Status std_fmi2GetIntegerTYPE(std_fmi2Component, const std_fmi2ValueReference[], size_t, std_fmi2Integer[]);
typedef std_fmi2Status std_fmi2GetBooleanTYPE(std_fmi2Component, const std_fmi2ValueReference[], size_t, std_fmi2Boolean[]);
typedef std_fmi2Status std_fmi2GetStringTYPE(std_fmi2Component, const std_fmi2ValueReference[], size_t, std_fmi2String[]);
typedef std_fmi2Status std_fmi2SetRealTYPE(std_fmi2Component, const std_fmi2ValueReference[], size_t, const std_fmi2Real[]);
typedef std_fmi2Status std_fmi2SetIntegerTYPE(std_fmi2Component, const std_fmi2ValueReference[], size_t, const std_fmi2Integer[]);
typedef std_fmi2Status std_fmi2SetBooleanTYPE(std_fmi2Component, const std_fmi2ValueReference[], size_t, const std_fmi2Boolean[]);
typedef std_fmi2Status std_fmi2SetStringTYPE(std_fmi2Component, const std_fmi2ValueReference[], size_t, const std_fmi2String[]);
typedef std_fmi2Status std_fmi2GetFMUstateTYPE(std_fmi2Component, std_fmi2FMUstate*);
typedef std_fmi2Status std_fmi2SetFMUstateTYPE(std_fmi2Component, std_fmi2FMUstate);
typedef std_fmi2Status std_fmi2FreeFMUstateTYPE(std_fmi2Component, std_fmi2FMUstate*);
typedef std_fmi2Status std_fmi2SerializedFMUstateSizeTYPE(std_fmi2Component, std_fmi2FMUstate, size_t*);
typedef std_fmi2Status std_fmi2SerializeFMUstateTYPE(std_fmi2Component, std_fmi2FMUstate, std_fmi2Byte[], size_t);
typedef std_fmi2Status std_fmi2DeSerializeFMUstateTYPE(std_fmi2Component, const std_fmi2Byte[], size_t, std_fmi2FMUstate*);
typedef std_fmi2Status std_fmi2GetDirectionalDerivativeTYPE(std_fmi2Component, const std_fmi2ValueReference[], size_t, const std_fmi2ValueReference[], size_t, const std_fmi2Real[], std_fmi2Real[]);

/* Co-Simulation functions */
typedef std_fmi2Status std_fmi2SetRealInputDerivativesTYPE(std_fmi2Component, const std_fmi2ValueReference[], size_t, const std_fmi2Integer[], const std_fmi2Real[]);
typedef std_fmi2Status std_fmi2GetRealOutputDerivativesTYPE(std_fmi2Component, const std_fmi2ValueReference[], size_t, const std_fmi2Integer[], std_fmi2Real[]);
typedef std_fmi2Status std_fmi2DoStepTYPE(std_fmi2Component, std_fmi2Real, std_fmi2Real, std_fmi2Boolean);
typedef std_fmi2Status std_fmi2CancelStepTYPE(std_fmi2Component);
typedef std_fmi2Status std_fmi2GetStatusTYPE(std_fmi2Component, const std_fmi2StatusKind, std_fmi2Status*);
typedef std_fmi2Status std_fmi2GetRealStatusTYPE(std_fmi2Component, const std_fmi2StatusKind, std_fmi2Real*);
typedef std_fmi2Status std_fmi2GetIntegerStatusTYPE(std_fmi2Component, const std_fmi2StatusKind, std_fmi2Integer*);
typedef std_fmi2Status std_fmi2GetBooleanStatusTYPE(std_fmi2Component, const std_fmi2StatusKind, std_fmi2Boolean*);
typedef std_fmi2Status std_fmi2GetStringStatusTYPE(std_fmi2Component, const std_fmi2StatusKind, std_fmi2String*);

/* Model Exchange (fmi2FunctionTypes.h, section 3.2) */
typedef struct {
    std_fmi2Boolean newDiscreteStatesNeeded;
    std_fmi2Boolean terminateSimulation;
    std_fmi2Boolean nominalsOfContinuousStatesChanged;
    std_fmi2Boolean valuesOfContinuousStatesChanged;
    std_fmi2Boolean nextEventTimeDefined;
    std_fmi2Real    nextEventTime;
} std_fmi2EventInfo;

typedef std_fmi2Status std_fmi2EnterEventModeTYPE(std_fmi2Component);
typedef std_fmi2Status std_fmi2NewDiscreteStatesTYPE(std_fmi2Component, std_fmi2EventInfo*);
typedef std_fmi2Status std_fmi2EnterContinuousTimeModeTYPE(std_fmi2Component);
typedef std_fmi2Status std_fmi2CompletedIntegratorStepTYPE(std_fmi2Component, std_fmi2Boolean, std_fmi2Boolean*, std_fmi2Boolean*);
typedef std_fmi2Status std_fmi2SetTimeTYPE(std_fmi2Component, std_fmi2Real);
typedef std_fmi2Status std_fmi2SetContinuousStatesTYPE(std_fmi2Component, const std_fmi2Real[], size_t);
typedef std_fmi2Status std_fmi2GetDerivativesTYPE(std_fmi2Component, std_fmi2Real[], size_t);
typedef std_fmi2Status std_fmi2GetEventIndicatorsTYPE(std_fmi2Component, std_fmi2Real[], size_t);
typedef std_fmi2Status std_fmi2GetContinuousStatesTYPE(std_fmi2Component, std_fmi2Real[], size_t);
typedef std_fmi2Status std_fmi2GetNominalsOfContinuousStatesTYPE(std_fmi2Component, std_fmi2Real[], size_t);

#endif /* FMI2_STANDARD_TYPES_H */
