/* FMI 2.0 co-simulation loader for pythonfmu FMUs in hosts that are not Python.
 *
 * Built by `ballscrew build-fmus` as binaries/linux64/<modelIdentifier>.so. pythonfmu's own
 * library (kept next to it as PYTHONFMU_LIBRARY) calls the Python C API but is not linked to
 * libpython, so a plain C host cannot dlopen it. On the first fmi2Instantiate this loader
 *   1. opens libpython RTLD_GLOBAL (its symbols must be global: pythonfmu and every Python
 *      extension module resolve them from there), unless Python is already in the process;
 *   2. initialises the interpreter itself, isolated from the host's environment variables, in
 *      UTF-8 mode, with the home and module search path of the Python environment the FMU was
 *      built in (resources/python_environment.txt, or the file named by BALLSCREW_FMU_PYTHON_ENV),
 *      then releases the GIL so that pythonfmu's PyGILState_Ensure works from any thread. pythonfmu
 *      then finds Python initialised and neither initialises nor finalises it;
 *   3. opens pythonfmu's library and forwards every fmi2* function to it.
 * (Steps 1 and 2 are python_embedding.h; loading pythonfmu's library once, with its exit-time
 * double release of the interpreter state avoided, is loader_common.h, both shared with the FMI 3
 * loader.) Python is never finalised here: finalising at exit would run Python code while the
 * numerical libraries tear down. The OS reclaims everything.
 * Any failure makes fmi2Instantiate log the reason through the host's logger and return NULL.
 *
 * Status and log, per instance (struct instance wraps pythonfmu's instance):
 *   - pythonfmu drops every log message, errors included, unless loggingOn: the loader always turns
 *     pythonfmu's logging on and forwards warnings and errors whatever the host asked; informational
 *     messages only with loggingOn / fmi2SetDebugLogging(on). pythonfmu passes each message as the
 *     format string, so a '%' in it broke printf-style loggers: the loader doubles every '%'.
 *   - A refused call (the slave sets the Integer REFUSAL_VALUE_REFERENCE, see
 *     ballscrew_slave/guard.py) returns fmi2Error: read after fmi2ExitInitializationMode,
 *     fmi2Set*, fmi2Get* and fmi2DoStep, the calls a slave can refuse (an unknown value reference
 *     or a variable of another type, a step at the wrong time, a step with non-finite outputs...),
 *     when the call logged an error (every refusal does), and after every fmi2DeSerializeFMUstate.
 *   - fmi2Instantiate checks the GUID against the FMU's (read once from resources/model_guid.txt,
 *     which the build writes from modelDescription.xml): another GUID, or NULL, is logged with
 *     both GUIDs and returns NULL.
 *   - Arguments pythonfmu would dereference unchecked (a NULL array for n > 0 values, a NULL
 *     string in fmi2SetString, a NULL FMU state or size pointer) make the call return fmi2Error
 *     with a message, before pythonfmu sees them; the instance stays usable.
 *   - Every instance it hands out is in a set (loader_common.h): a call with a freed instance (or
 *     one the loader never returned), fmi2FreeInstance twice included, returns fmi2Error (or
 *     nothing) with a message on stderr; pythonfmu never sees it (it would work on freed memory).
 *   - fmi2DeSerializeFMUstate of bytes that are not a state of the FMU is refused by the slave
 *     (ballscrew_slave/rules.py: it returns a placeholder and the reason), which the loader frees:
 *     fmi2Error, the host's FMU-state pointer unchanged, the instance usable (a state saved before
 *     can be restored). fmi2SetFMUstate is refusable too.
 *   - Messages longer than LOG_MESSAGE_LIMIT bytes are cut at a UTF-8 character boundary (FMPy's
 *     FMI 2 logger proxy formats into 2048 bytes and cut one inside a character, which its
 *     logger then failed to decode).
 *   - pythonfmu answers a Python exception with fmi2Fatal, but it has then already released the
 *     slave object it will release again in fmi2FreeInstance / fmi2Reset and call into on the next
 *     call (a crash of the host). Such an instance is reported as fmi2Error (other instances are
 *     fine) and marked unusable: every later call returns fmi2Error with a message, and
 *     fmi2FreeInstance frees only this wrapper (pythonfmu's remains are leaked, not double-freed).
 */
#define _GNU_SOURCE
#include "python_embedding.h" /* load_python(), fail(), own_folder(), read_first_line() */
#include "loader_common.h"    /* open_fmi_library(), load_once(), live_*(), token_mismatch(), utf8_prefix() */
#include "direct_calls.h"     /* direct_attach(), direct_call(): the Real gets and sets without pythonfmu */

#include <pthread.h>

#define PYTHONFMU_LIBRARY "libpythonfmu-export.so"
#define GUID_FILE "model_guid.txt"
#define EXPORT __attribute__((visibility("default")))
#define LOG_MESSAGE_LIMIT 2047 /* bytes: FMPy's FMI 2 logger proxy formats into char[2048] */
#define CUT_MARK " [message cut]"

/* The FMI 2.0 types this file needs (fmi2TypesPlatform.h, fmi2FunctionTypes.h). */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;
typedef struct {
    void (*logger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#ifndef REFUSAL_VALUE_REFERENCE
#error "compile with -DREFUSAL_VALUE_REFERENCE=<vr> (ballscrew_slave.guard.REFUSAL_VALUE_REFERENCE)"
#endif

/* Argument checks of the forwarders: a message if pythonfmu must not get these arguments, else NULL. */
#define NO_CHECK NULL
#define ARRAYS(n, a, b) ((n) && (!(a) || !(b)) ? "a NULL value-reference or value array for n > 0" : NULL)
#define POINTERS(a, b) (!(a) || !(b) ? "a NULL FMU state, size or buffer pointer" : NULL)

/* The fmi2* functions of FMI 2.0 CS a slave can refuse: (name, parameters, arguments, check). */
#define FMI2_REFUSABLE_FUNCTIONS(X)                                                                 \
    X(fmi2ExitInitializationMode, (fmi2Component c), (c), NO_CHECK)                                \
    X(fmi2SetInteger,                                                                               \
      (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]),            \
      (c, vr, n, v), ARRAYS(n, vr, v))                                                              \
    X(fmi2SetBoolean,                                                                               \
      (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]),            \
      (c, vr, n, v), ARRAYS(n, vr, v))                                                              \
    X(fmi2SetString,                                                                                \
      (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]),             \
      (c, vr, n, v), null_string(n, vr, v))                                                         \
    X(fmi2GetInteger, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]), \
      (c, vr, n, v), ARRAYS(n, vr, v))                                                              \
    X(fmi2GetBoolean, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]), \
      (c, vr, n, v), ARRAYS(n, vr, v))                                                              \
    X(fmi2GetString, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]),   \
      (c, vr, n, v), ARRAYS(n, vr, v))                                                              \
    X(fmi2DoStep, (fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior), (c, t, h, noSetPrior), \
      NO_CHECK)                                                                                     \
    X(fmi2SetFMUstate, (fmi2Component c, fmi2FMUstate s), (c, s), POINTERS(s, s))

/* The refusable ones the loader may make directly (direct_calls.h): fmi2GetReal, fmi2SetReal. */
#define FMI2_DIRECT_FUNCTIONS(X)                                                                    \
    X(fmi2GetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]),      \
      (c, vr, n, v), ARRAYS(n, vr, v))                                                              \
    X(fmi2SetReal, (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]), \
      (c, vr, n, v), ARRAYS(n, vr, v))

/* The other fmi2* functions that take an instance (fmi2SetDebugLogging, fmi2FreeFMUstate and
 * fmi2DeSerializeFMUstate are handled on their own). */
#define FMI2_PLAIN_FUNCTIONS(X)                                                                     \
    X(fmi2SetupExperiment, (fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start, \
                            fmi2Boolean stopDefined, fmi2Real stop),                                \
      (c, tolDefined, tol, start, stopDefined, stop), NO_CHECK)                                     \
    X(fmi2EnterInitializationMode, (fmi2Component c), (c), NO_CHECK)                               \
    X(fmi2Terminate, (fmi2Component c), (c), NO_CHECK)                                             \
    X(fmi2Reset, (fmi2Component c), (c), NO_CHECK)                                                 \
    X(fmi2GetFMUstate, (fmi2Component c, fmi2FMUstate *s), (c, s), POINTERS(s, s))                 \
    X(fmi2SerializedFMUstateSize, (fmi2Component c, fmi2FMUstate s, size_t *size), (c, s, size),   \
      POINTERS(s, size))                                                                            \
    X(fmi2SerializeFMUstate, (fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size),          \
      (c, s, b, size), POINTERS(s, b))                                                              \
    X(fmi2GetDirectionalDerivative,                                                                 \
      (fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[],      \
       size_t nz, const fmi2Real du[], fmi2Real dz[]),                                              \
      (c, u, nu, z, nz, du, dz), NO_CHECK)                                                          \
    X(fmi2SetRealInputDerivatives,                                                                  \
      (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[],         \
       const fmi2Real v[]),                                                                         \
      (c, vr, n, order, v), NO_CHECK)                                                               \
    X(fmi2GetRealOutputDerivatives,                                                                 \
      (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer order[],         \
       fmi2Real v[]),                                                                               \
      (c, vr, n, order, v), NO_CHECK)                                                               \
    X(fmi2CancelStep, (fmi2Component c), (c), NO_CHECK)                                            \
    X(fmi2GetStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Status *v), (c, k, v), NO_CHECK) \
    X(fmi2GetRealStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Real *v), (c, k, v), NO_CHECK) \
    X(fmi2GetIntegerStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Integer *v), (c, k, v),  \
      NO_CHECK)                                                                                     \
    X(fmi2GetBooleanStatus, (fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v), (c, k, v),  \
      NO_CHECK)                                                                                     \
    X(fmi2GetStringStatus, (fmi2Component c, const fmi2StatusKind k, fmi2String *v), (c, k, v),    \
      NO_CHECK)

/* pythonfmu's functions, resolved once by load_pythonfmu(). */
#define DECLARE_POINTER(name, params, args, check) static fmi2Status (*p_##name) params;
FMI2_REFUSABLE_FUNCTIONS(DECLARE_POINTER)
FMI2_DIRECT_FUNCTIONS(DECLARE_POINTER)
FMI2_PLAIN_FUNCTIONS(DECLARE_POINTER)
static fmi2Component (*p_fmi2Instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                          const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
static void (*p_fmi2FreeInstance)(fmi2Component);
static fmi2Status (*p_fmi2FreeFMUstate)(fmi2Component, fmi2FMUstate *);
static fmi2Status (*p_fmi2DeSerializeFMUstate)(fmi2Component, const fmi2Byte[], size_t, fmi2FMUstate *);

/* "a NULL string" if fmi2SetString got one (pythonfmu would read it), else the array check. */
static const char *null_string(size_t n, const fmi2ValueReference vr[], const fmi2String v[]) {
    if (ARRAYS(n, vr, v)) return ARRAYS(n, vr, v);
    for (size_t i = 0; i < n; i++)
        if (!v[i]) return "a NULL string value";
    return NULL;
}

static char model_guid[256];       /* the guid attribute of this FMU's modelDescription.xml */
static char slave_module[256];     /* pythonfmu's entry module (resources/slavemodule.txt) */
static char guid_file[PATH_MAX + 32]; /* the file it was read from (resources/GUID_FILE) */

/* Open pythonfmu's library next to this one and resolve every forwarded function. */
static int load_pythonfmu(const char *folder) {
    char file[PATH_MAX + 32];
    void *lib = open_fmi_library(folder, PYTHONFMU_LIBRARY, "pythonfmu 0.7", file);
    if (!lib) return -1;
#define RESOLVE(name, params, args, check) \
    if (!(p_##name = (fmi2Status(*) params)dlsym(lib, #name))) return fail("%s lacks " #name, file);
    FMI2_REFUSABLE_FUNCTIONS(RESOLVE)
    FMI2_DIRECT_FUNCTIONS(RESOLVE)
    FMI2_PLAIN_FUNCTIONS(RESOLVE)
    if (!(p_fmi2Instantiate = dlsym(lib, "fmi2Instantiate")) ||
        !(p_fmi2FreeInstance = dlsym(lib, "fmi2FreeInstance")) ||
        !(p_fmi2FreeFMUstate = (fmi2Status(*)(fmi2Component, fmi2FMUstate *))dlsym(lib, "fmi2FreeFMUstate")) ||
        !(p_fmi2DeSerializeFMUstate = (fmi2Status(*)(fmi2Component, const fmi2Byte[], size_t, fmi2FMUstate *))
              dlsym(lib, "fmi2DeSerializeFMUstate")))
        return fail("%s lacks fmi2Instantiate, fmi2FreeInstance, fmi2FreeFMUstate or fmi2DeSerializeFMUstate", file);
    return 0;
}

/* What load_once() does the first time. */
static int load_steps(const char *folder) {
    char file[PATH_MAX + 32];
    int failed = read_first_line(folder, GUID_FILE, model_guid, sizeof model_guid, guid_file,
                                 "the FMU's GUID, to check the one given to fmi2Instantiate") ||
                 read_first_line(folder, "slavemodule.txt", slave_module, sizeof slave_module, file,
                                 "the name of the FMU's Python slave module") ||
                 load_python(folder) || load_pythonfmu(folder);
    if (!failed) resolve_direct_api();
    return failed;
}

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }

EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

/* One instance as the host sees it: pythonfmu's instance, the host's callbacks, the log switch. */
typedef struct {
    fmi2Component inner;         /* pythonfmu's instance */
    fmi2CallbackFunctions host;  /* the host's callbacks */
    fmi2CallbackFunctions ours;  /* given to pythonfmu: our logger, componentEnvironment = this */
    int logging_on;              /* the host's loggingOn / last fmi2SetDebugLogging */
    int unusable;                /* pythonfmu reported fmi2Fatal: its instance must not be called */
    int error_logged;            /* pythonfmu logged an error since the refusal was last read */
    direct_calls direct;         /* the slave's direct Real get / set (direct_calls.h) */
    char name[256];
} instance;

/* Send text to the host's logger as the format string with every '%' doubled and no arguments:
 * exact in hosts that format it (the standard), and safe in hosts that print it as it is (FMPy's
 * Python loggers without its C proxy), where a '%' shows doubled. */
static void emit(const fmi2CallbackFunctions *host, fmi2String name, fmi2Status status,
                 fmi2String category, const char *text) {
    /* formatted, the doubled '%' is one again: the cut counts the bytes the host's formatting gives */
    size_t keep = strlen(text) > LOG_MESSAGE_LIMIT ? utf8_prefix(text, LOG_MESSAGE_LIMIT - strlen(CUT_MARK))
                                                  : strlen(text);
    char *escaped = malloc(2 * keep + sizeof CUT_MARK);
    if (!escaped) return;
    char *out = escaped;
    for (const char *in = text; in < text + keep; in++) {
        if (*in == '%') *out++ = '%';
        *out++ = *in;
    }
    *out = '\0';
    if (keep < strlen(text)) strcat(escaped, CUT_MARK);
    host->logger(host->componentEnvironment, name, status, category, escaped);
    free(escaped);
}

/* pythonfmu's log messages: warnings and errors always, the rest only with logging on. */
static void filter_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                          fmi2String category, fmi2String message, ...) {
    instance *w = (instance *)env;
    if (status >= fmi2Error) w->error_logged = 1; /* before the filter: refusal() needs it without a logger */
    if (!w->host.logger || (status < fmi2Warning && !w->logging_on)) return;
    if (status == fmi2Fatal) status = fmi2Error; /* see the top: one instance failed, not the FMU */
    emit(&w->host, name, status, category ? category : "", message ? message : "");
}

/* Log an error of the loader itself for instance w. */
static void log_error(const instance *w, const char *message) {
    if (w->host.logger) emit(&w->host, w->name, fmi2Error, "logStatusError", message);
}

/* The status the host gets for pythonfmu's status s of a call on w. */
static fmi2Status checked(instance *w, fmi2Status s) {
    if (s != fmi2Fatal) return s;
    w->unusable = 1;
    return fmi2Error;
}

/* After a refusable call returned OK, Warning or Discard (pythonfmu's status of a step the slave
 * did not make): fmi2Error if the slave refused it, read from the slave's refusal variable
 * (read_refusal). */
static fmi2Status read_refusal(instance *w, fmi2Status s);
static fmi2Status refusal(instance *w, fmi2Status s) {
    /* A refusal always logs an error in its own call (ballscrew_slave.rules: refuse), and pythonfmu
     * passes a call's messages on before it returns: without one the slave refused nothing, and the
     * read, a second call into Python, is skipped (it was one in three of the calls per exchange). */
    return w->error_logged ? read_refusal(w, s) : checked(w, s);
}

/* refusal() with the variable read whatever was logged: after fmi2DeSerializeFMUstate, whose
 * refusal the slave makes (and logs) in this read (ballscrew_slave.rules, _PENDING_REFUSAL). */
static fmi2Status read_refusal(instance *w, fmi2Status s) {
    s = checked(w, s);
    if (s > fmi2Discard) return s;
    const fmi2ValueReference vr = REFUSAL_VALUE_REFERENCE;
    fmi2Integer refused = 0;
    fmi2Status read = checked(w, p_fmi2GetInteger(w->inner, &vr, 1, &refused));
    w->error_logged = 0; /* after the read: a refusal it made logged too */
    return read != fmi2OK ? read : refused ? fmi2Error : s;
}

/* fmi2Error for a call on an instance that cannot take it. */
static fmi2Status refuse_unusable(const instance *w, const char *function) {
    char message[512];
    snprintf(message, sizeof message, "%s refused: an earlier call of this instance failed with a "
             "Python exception (see the log), so it cannot be used any more; free it and instantiate "
             "a new one", function);
    log_error(w, message);
    return fmi2Error;
}

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                                     fmi2String resources, const fmi2CallbackFunctions *functions,
                                     fmi2Boolean visible, fmi2Boolean loggingOn) {
    if (load_once(load_steps)) {
        if (functions && functions->logger)
            emit(functions, name, fmi2Error, "logStatusError", error);
        else
            fprintf(stderr, "fmi2Instantiate: %s\n", error);
        return NULL;
    }
    if (!guid || strcmp(guid, model_guid)) {
        char message[sizeof model_guid + sizeof guid_file + 512];
        token_mismatch(message, sizeof message, "fmi2Instantiate", "GUID", guid, model_guid, guid_file);
        if (functions && functions->logger)
            emit(functions, name, fmi2Error, "logStatusError", message);
        else
            fprintf(stderr, "%s\n", message);
        return NULL;
    }
    instance *w = calloc(1, sizeof *w);
    if (!w) return NULL;
    if (functions) w->host = *functions;
    w->ours = w->host;
    w->ours.logger = filter_logger;
    w->ours.componentEnvironment = w;
    w->logging_on = loggingOn;
    snprintf(w->name, sizeof w->name, "%s", name ? name : "");
    w->inner = p_fmi2Instantiate(name, type, guid, resources, &w->ours, visible, 1);
    if (w->inner && live_add(w)) {
        log_error(w, "fmi2Instantiate: out of memory");
        p_fmi2FreeInstance(w->inner);
        w->inner = NULL;
    }
    if (!w->inner) {
        free(w);
        return NULL;
    }
    direct_attach(&w->direct, slave_module);
    return w;
}

/* The instance c, or NULL (with a message) if it is not a live instance of this loader. */
static instance *live(fmi2Component c, const char *function) {
    return live_or_refuse(c, function) ? (instance *)c : NULL;
}

EXPORT void fmi2FreeInstance(fmi2Component c) {
    instance *w = (instance *)c;
    if (!w) return;
    if (!live_check(w, 1)) {
        live_or_refuse(w, "fmi2FreeInstance"); /* the message (it is not live) */
        return;
    }
    direct_detach(&w->direct, w->unusable);
    if (!w->unusable) p_fmi2FreeInstance(w->inner);
    free(w);
}

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    instance *w = live(c, "fmi2SetDebugLogging");
    (void)n;
    (void)cat;
    if (!w) return fmi2Error;
    w->logging_on = on; /* pythonfmu's own logging stays on: it would drop errors too */
    return fmi2OK;
}

/* fmi2Error for arguments pythonfmu must not get (why: a check's message). */
static fmi2Status refuse_arguments(const instance *w, const char *function, const char *why) {
    char message[512];
    snprintf(message, sizeof message, "%s refused: %s; nothing was done", function, why);
    log_error(w, message);
    return fmi2Error;
}

/* FMI 2.0: a NULL *s is ignored, and *s is NULL afterwards (pythonfmu leaves it dangling, so a
 * host's next fmi2SetFMUstate with it read freed memory: found by the FMI-call fuzzer). */
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    instance *w = live(c, "fmi2FreeFMUstate");
    if (!w) return fmi2Error;
    if (!s || !*s) return fmi2OK;
    if (w->unusable) return refuse_unusable(w, "fmi2FreeFMUstate");
    fmi2Status status = checked(w, p_fmi2FreeFMUstate(w->inner, s));
    *s = NULL;
    return status;
}

/* The host's *s is set only for a state of the FMU; bytes the slave refuses give it nothing (the
 * slave's placeholder is freed here; see the top). */
EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t size, fmi2FMUstate *s) {
    instance *w = live(c, "fmi2DeSerializeFMUstate");
    if (!w) return fmi2Error;
    if (w->unusable) return refuse_unusable(w, "fmi2DeSerializeFMUstate");
    if (!b || !s) return refuse_arguments(w, "fmi2DeSerializeFMUstate", "a NULL byte buffer or FMU-state pointer");
    fmi2FMUstate made = NULL;
    fmi2Status status = read_refusal(w, p_fmi2DeSerializeFMUstate(w->inner, b, size, &made));
    if (status <= fmi2Warning) {
        *s = made;
        return status;
    }
    if (made && !w->unusable) p_fmi2FreeFMUstate(w->inner, &made);
    return status;
}

/* The forwarders: unwrap the instance (parameter c is rebound to pythonfmu's instance); `first`
 * runs before the call is passed on (it may return). */
#define FORWARD(name, params, args, check, first, after)              \
    EXPORT fmi2Status name params {                                   \
        instance *w = live(c, #name);                                 \
        if (!w) return fmi2Error;                                     \
        if (w->unusable) return refuse_unusable(w, #name);            \
        const char *why = check;                                      \
        if (why) return refuse_arguments(w, #name, why);              \
        first                                                         \
        c = w->inner;                                                 \
        return after(w, p_##name args);                               \
    }
#define FORWARD_REFUSABLE(name, params, args, check) FORWARD(name, params, args, check, , refusal)
#define FORWARD_PLAIN(name, params, args, check) FORWARD(name, params, args, check, , checked)
FMI2_REFUSABLE_FUNCTIONS(FORWARD_REFUSABLE)

/* fmi2GetReal / fmi2SetReal: directly when the slave takes the call (direct_calls.h), else as the
 * other refusable calls; a direct call that logged passes its messages on with the refusal read. */
#define IS_SET_fmi2GetReal 0
#define IS_SET_fmi2SetReal 1
#define DIRECT_FIRST(name)                                                                          \
    {                                                                                               \
        long done = n ? direct_call(&w->direct, IS_SET_##name ? w->direct.set : w->direct.get,      \
                                    (const uint32_t *)vr, n, v, n, !IS_SET_##name)                 \
                      : DIRECT_NOT_DONE;                                                           \
        if (done == DIRECT_DONE) return fmi2OK;                                                    \
        if (done == DIRECT_DONE_LOGGED) return read_refusal(w, fmi2OK);                            \
    }
#define FORWARD_DIRECT(name, params, args, check) FORWARD(name, params, args, check, DIRECT_FIRST(name), refusal)
FMI2_DIRECT_FUNCTIONS(FORWARD_DIRECT)
FMI2_PLAIN_FUNCTIONS(FORWARD_PLAIN)
