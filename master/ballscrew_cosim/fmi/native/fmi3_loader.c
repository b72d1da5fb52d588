/* FMI 3.0 co-simulation loader for pythonfmu3 FMUs in any host, Python or not.
 *
 * Built by `ballscrew build-fmus --fmi-version 3` as binaries/x86_64-linux/<modelIdentifier>.so;
 * pythonfmu3's own library is kept next to it as PYTHONFMU3_LIBRARY. Like fmi2_loader.c for
 * pythonfmu 0.7, on the first fmi3InstantiateCoSimulation it starts Python if the host is not
 * Python (python_embedding.h), opens pythonfmu3's library and forwards the fmi3 functions to it.
 * Neither library is ever unloaded (RTLD_NODELETE). Every fmi3 function of the standard's
 * fmi3Functions.h is exported (hosts such as FMPy look all of them up); this file is compiled
 * against that header, so each definition has the standard's signature.
 *
 * What pythonfmu3 0.3.4 gets wrong, and what the loader does about it:
 *   - Exit: the same double release of its interpreter state as pythonfmu 0.7 (loader_common.h
 *     avoids it for both).
 *   - A Python exception in a slave method: pythonfmu3 releases the slave object (its
 *     cleanPyObject() leaves the pointers dangling) and reports fmi3Fatal; the next call on that
 *     instance, fmi3Reset or fmi3FreeInstance would use or release it again. The loader reports
 *     fmi3Error, marks the instance unusable (every later call: fmi3Error with a message) and its
 *     fmi3FreeInstance frees only the loader's wrapper (pythonfmu3's remains are leaked).
 *   - An import error of the slave module in fmi3InstantiateCoSimulation crashes the host
 *     (PyErr_Print clears the error, then pythonfmu3 calls PyObject_GetAttr on NULL). The loader
 *     imports the module first (resources/slavemodule.txt) and returns NULL with the exception.
 *   - Functions it does not implement throw a C++ exception through the C interface (std::terminate:
 *     the host aborts): fmi3GetFloat32 & co., clocks, intervals, shifts, dependencies, the adjoint
 *     derivative, fmi3InstantiateScheduledExecution. fmi3UpdateDiscreteStates and the Model
 *     Exchange functions call slave methods a co-simulation slave does not have (Python exception:
 *     the instance is lost). The loader answers all these itself (fmi3Error with a message, or
 *     NULL), never pythonfmu3; fmi3EnterEventMode / fmi3UpdateDiscreteStates / fmi3EnterStepMode
 *     are no-ops for an instance made with eventModeUsed (the FMU has no events or clocks).
 *   - fmi3Get*: pythonfmu3 copies nValues entries of the list the slave returns, whatever its
 *     length (a shorter list leaves a Python exception pending: the next call fails as fatal, or a
 *     Python host sees a SystemError); fmi3Set* with a wrong nValues raises in Python (fatal);
 *     fmi3SetString builds a list of nValueReferences items and fills nValues (String arrays crash).
 *     The loader checks every call against resources/value_references.txt (value reference, type,
 *     element count and causality of every variable, written by the build from modelDescription.xml):
 *     known value references of the function's type, nValues = the sum of their element counts, no
 *     NULL array or string, no set of the independent variable, no String arrays; else fmi3Error
 *     with a message and pythonfmu3 sees nothing.
 *   - fmi3EnterInitializationMode drops startTime (pythonfmu3 never calls the slave's
 *     setup_experiment; the slave takes the first step's currentCommunicationPoint as its start
 *     time): the loader refuses a first fmi3DoStep after initialisation that does not start at
 *     startTime (relative tolerance TIME_RELATIVE_TOLERANCE, the slave's rule for later steps).
 *   - fmi3DoStep writes *lastSuccessfulTime and *terminateSimulation without a NULL check and never
 *     sets *eventHandlingNeeded or *earlyReturn: the loader passes its own variables and sets all
 *     four of the host's (false, false, false and the time reached, unless the slave terminates).
 *   - FMU states: fmi3FreeFMUState leaves the host's pointer dangling (the loader sets it to NULL);
 *     fmi3GetFMUState / fmi3DeserializeFMUState overwrite a non-NULL *FMUState without releasing it
 *     (the loader frees the old state first: FMI 3 reuses it); fmi3SerializeFMUState copies `size`
 *     bytes whatever the state's size (an over-read: the loader refuses a buffer smaller than
 *     fmi3SerializedFMUStateSize and copies only the state's bytes); NULL states, sizes and buffers
 *     are dereferenced (the loader refuses them).
 *   - fmi3InstantiateCoSimulation ignores the instantiation token: the loader compares it with
 *     resources/model_guid.txt (written by the build from modelDescription.xml; FMPy's simulate_fmu
 *     unpacks no modelDescription.xml) and returns NULL for another one or NULL. A NULL
 *     resourcePath (pythonfmu3: std::string(NULL)) is replaced by this FMU's resources folder.
 *   - Logging: pythonfmu3's fmi3SetDebugLogging filters every message, errors included, by the
 *     categories; the loader keeps pythonfmu3's logging fully on and forwards warnings and errors
 *     always, other messages only with loggingOn and (if categories were given) their category.
 *     It never calls a NULL logMessage. fmi3Fatal from a slave is reported as fmi3Error (one
 *     instance failed, not the FMU). FMI 3 messages are not format strings: passed as they are.
 *   - A call with a freed instance (or one the loader never returned), fmi3FreeInstance twice
 *     included, would make pythonfmu3 work on freed memory: the loader keeps the instances it hands
 *     out in a set (loader_common.h) and refuses any other with fmi3Error and a message on stderr.
 *   - fmi3DeserializeFMUState of bytes that are not a state of the FMU: the slave refuses it
 *     (ballscrew_slave/rules.py: a placeholder and the reason, never a Python exception, which
 *     would lose the instance); the loader frees the placeholder and leaves the host's state as it
 *     was, so a state saved before can still be restored.
 *   - A refused call (the slave sets its Int32 variable REFUSAL_VARIABLE, see
 *     ballscrew_slave/guard.py) returns fmi3Error: read after fmi3EnterInitializationMode,
 *     fmi3ExitInitializationMode, fmi3Get* / fmi3Set*, fmi3DoStep and the FMU-state calls when the
 *     call logged an error (every refusal does), and after every fmi3DeserializeFMUState.
 * Any failure to load makes fmi3InstantiateCoSimulation log the reason and return NULL.
 */
#define _GNU_SOURCE
#include "python_embedding.h"
#include "loader_common.h" /* open_fmi_library(), load_once(), live_*(), token_mismatch(), utf8_prefix() */
#include "direct_calls.h"  /* direct_attach(), direct_call(): the Float64 gets and sets without pythonfmu3 */

#include <math.h>
#include <pthread.h>
#include <stdbool.h>

#include "fmi3Functions.h"

#define PYTHONFMU3_LIBRARY "libpythonfmu3-export.so"
#define TOKEN_FILE "model_guid.txt"
#define VARIABLES_FILE "value_references.txt"
#define SLAVE_MODULE_FILE "slavemodule.txt"
#define MAX_VALUE_REFERENCE 10000000u

#if !defined(REFUSAL_VARIABLE) || !defined(TIME_RELATIVE_TOLERANCE)
#error "compile with -DREFUSAL_VARIABLE='\"<name>\"' -DTIME_RELATIVE_TOLERANCE=<tol> (ballscrew_slave.rules)"
#endif

/* ---- the FMU's variables (resources/VARIABLES_FILE) ---- */

typedef enum {
    NO_TYPE, FLOAT32, FLOAT64, INT8, UINT8, INT16, UINT16, INT32, UINT32, INT64, UINT64, BOOLEAN,
    STRING, BINARY, CLOCK, N_TYPES
} value_type;
static const char *const type_names[N_TYPES] = {"", "Float32", "Float64", "Int8", "UInt8", "Int16",
                                                "UInt16", "Int32", "UInt32", "Int64", "UInt64",
                                                "Boolean", "String", "Binary", "Clock"};
typedef struct {
    value_type type; /* NO_TYPE: no variable has this value reference */
    size_t count;    /* number of elements (1: a scalar) */
    bool independent;
    char name[120];
} variable;

static variable *variables; /* indexed by value reference */
static size_t n_variables;  /* largest value reference + 1 */
static fmi3ValueReference refusal_vr;

/* ---- what load_steps() sets up once per process ---- */

static char model_token[256];          /* the instantiationToken of this FMU's modelDescription.xml */
static char token_file[PATH_MAX + 32]; /* the file it was read from */
static char resources[PATH_MAX + 2];   /* this FMU's resources folder, with a trailing '/' */
static char slave_module[256];         /* pythonfmu3's slave module (resources/slavemodule.txt) */

/* One variable line "VR TYPE COUNT CAUSALITY NAME" into the table. */
static int add_variable(const char *file, const char *line) {
    unsigned vr;
    size_t count;
    char type[32], causality[32];
    int name_at = 0;
    if (sscanf(line, "%u %31s %zu %31s %n", &vr, type, &count, causality, &name_at) < 4 || !name_at ||
        vr >= MAX_VALUE_REFERENCE || !count)
        return fail("%s: cannot read the line \"%.200s\" (allowed: VR TYPE COUNT CAUSALITY NAME)", file, line);
    value_type t = NO_TYPE;
    for (int i = 1; i < N_TYPES; i++)
        if (!strcmp(type, type_names[i])) t = (value_type)i;
    if (t == NO_TYPE) return fail("%s: unknown type %s of value reference %u", file, type, vr);
    if (vr >= n_variables) {
        variable *grown = realloc(variables, (vr + 1) * sizeof *grown);
        if (!grown) return fail("out of memory reading %s", file);
        memset(grown + n_variables, 0, (vr + 1 - n_variables) * sizeof *grown);
        variables = grown;
        n_variables = vr + 1;
    }
    variable *v = &variables[vr];
    v->type = t;
    v->count = count;
    v->independent = !strcmp(causality, "independent");
    snprintf(v->name, sizeof v->name, "%s", line + name_at);
    v->name[strcspn(v->name, "\r\n")] = '\0';
    return 0;
}

/* The variable table and the refusal variable. */
static int read_variables(const char *folder) {
    char file[PATH_MAX + 32], line[512];
    snprintf(file, sizeof file, "%s/../../resources/%s", folder, VARIABLES_FILE);
    FILE *f = fopen(file, "r");
    if (!f) return fail("cannot read %s (the FMU's value references, written by the build)", file);
    int failed = 0;
    while (!failed && fgets(line, sizeof line, f))
        if (line[0] != '#' && line[0] != '\n') failed = add_variable(file, line);
    fclose(f);
    if (failed) return -1;
    for (size_t vr = 0; vr < n_variables; vr++) {
        const variable *v = &variables[vr];
        if (v->type == INT32 && v->count == 1 && !strcmp(v->name, REFUSAL_VARIABLE)) {
            refusal_vr = (fmi3ValueReference)vr;
            return 0;
        }
    }
    return fail("%s has no scalar Int32 variable %s (the refusal variable of ballscrew_slave.rules)", file,
                REFUSAL_VARIABLE);
}

/* This FMU's resources folder (absolute, with a trailing '/') and pythonfmu3's slave module. */
static int read_resources(const char *folder) {
    char given[PATH_MAX + 32], file[PATH_MAX + 32];
    snprintf(given, sizeof given, "%s/../../resources", folder);
    if (!realpath(given, file)) return fail("this FMU has no resources folder %s", given);
    snprintf(resources, sizeof resources, "%s/", file);
    return read_first_line(folder, SLAVE_MODULE_FILE, slave_module, sizeof slave_module, file,
                           "the name of the FMU's Python slave module");
}

/* ---- importing the slave module before pythonfmu3 does (its import error crashes the host) ---- */

typedef struct {
    PyGILState_STATE (*GILStateEnsure)(void);
    void (*GILStateRelease)(PyGILState_STATE);
    PyObject *(*SysGetObject)(const char *);
    PyObject *(*DecodeFSDefault)(const char *);
    int (*SequenceContains)(PyObject *, PyObject *);
    int (*ListInsert)(PyObject *, Py_ssize_t, PyObject *);
    PyObject *(*ImportModule)(const char *);
    void (*ErrFetch)(PyObject **, PyObject **, PyObject **);
    void (*ErrNormalize)(PyObject **, PyObject **, PyObject **);
    PyObject *(*ObjectStr)(PyObject *);
    const char *(*UnicodeAsUTF8)(PyObject *);
    void (*ErrClear)(void);
    void (*DecRef)(PyObject *);
} import_api;
static import_api py;

static int resolve_import_api(void) {
    const char *names[] = {"PyGILState_Ensure", "PyGILState_Release", "PySys_GetObject",
                           "PyUnicode_DecodeFSDefault", "PySequence_Contains", "PyList_Insert",
                           "PyImport_ImportModule", "PyErr_Fetch", "PyErr_NormalizeException",
                           "PyObject_Str", "PyUnicode_AsUTF8", "PyErr_Clear", "Py_DecRef"};
    void **slots = (void **)&py; /* the fields, in the order of names */
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        if (!(slots[i] = dlsym(RTLD_DEFAULT, names[i]))) return fail("Python lacks %s", names[i]);
    return 0;
}

/* Import the slave module (resources/ first on sys.path, as pythonfmu3 puts it): 0, or -1 with
 * "ExceptionType: message" in out. Once imported, pythonfmu3 gets it from sys.modules. */
static int import_slave_module(char *out, size_t size) {
    PyGILState_STATE gil = py.GILStateEnsure();
    PyObject *path = py.SysGetObject("path"); /* borrowed */
    PyObject *folder = py.DecodeFSDefault(resources);
    if (path && folder && py.SequenceContains(path, folder) == 0) py.ListInsert(path, 0, folder);
    py.DecRef(folder);
    py.ErrClear();
    PyObject *module = py.ImportModule(slave_module);
    int failed = !module;
    if (failed) {
        PyObject *type, *value, *traceback;
        py.ErrFetch(&type, &value, &traceback);
        py.ErrNormalize(&type, &value, &traceback);
        PyObject *text = value ? py.ObjectStr(value) : NULL;
        const char *message = text ? py.UnicodeAsUTF8(text) : NULL;
        snprintf(out, size, "%s: %s", type ? ((PyTypeObject *)type)->tp_name : "unknown error",
                 message ? message : "");
        py.DecRef(text);
        py.DecRef(type);
        py.DecRef(value);
        py.DecRef(traceback);
        py.ErrClear();
    }
    py.DecRef(module);
    py.GILStateRelease(gil);
    return failed ? -1 : 0;
}

/* ---- pythonfmu3's functions ---- */

static fmi3InstantiateCoSimulationTYPE *p_fmi3InstantiateCoSimulation;
static fmi3FreeInstanceTYPE *p_fmi3FreeInstance;
/* The ones the loader forwards (name, resolved by load_pythonfmu3). */
#define FORWARDED(X)                                                                                \
    X(fmi3EnterInitializationMode) X(fmi3ExitInitializationMode) X(fmi3Terminate) X(fmi3Reset)      \
    X(fmi3GetFloat64) X(fmi3GetInt32) X(fmi3GetInt64) X(fmi3GetUInt64) X(fmi3GetBoolean)            \
    X(fmi3GetString) X(fmi3SetFloat64) X(fmi3SetInt32) X(fmi3SetInt64) X(fmi3SetUInt64)             \
    X(fmi3SetBoolean) X(fmi3SetString) X(fmi3GetFMUState) X(fmi3SetFMUState) X(fmi3FreeFMUState)    \
    X(fmi3SerializedFMUStateSize) X(fmi3SerializeFMUState) X(fmi3DeserializeFMUState) X(fmi3DoStep)
#define DECLARE_POINTER(name) static name##TYPE *p_##name;
FORWARDED(DECLARE_POINTER)

/* Open pythonfmu3's library next to this one and resolve the forwarded functions. */
static int load_pythonfmu3(const char *folder) {
    char file[PATH_MAX + 32];
    void *lib = open_fmi_library(folder, PYTHONFMU3_LIBRARY, "pythonfmu3 0.3", file);
    if (!lib) return -1;
#define RESOLVE(name) \
    if (!(p_##name = (name##TYPE *)dlsym(lib, #name))) return fail("%s lacks " #name, file);
    FORWARDED(RESOLVE)
    RESOLVE(fmi3InstantiateCoSimulation)
    RESOLVE(fmi3FreeInstance)
    return 0;
}

/* What load_once() does the first time. */
static int load_steps(const char *folder) {
    return read_first_line(folder, TOKEN_FILE, model_token, sizeof model_token, token_file,
                           "the FMU's instantiationToken, to check the one given to fmi3InstantiateCoSimulation") ||
           read_variables(folder) || read_resources(folder) || load_python(folder) || resolve_import_api() ||
           load_pythonfmu3(folder) || (resolve_direct_api(), 0);
}

/* ---- instances ---- */

/* One instance as the host sees it: pythonfmu3's instance, the host's logger, the log switches. */
typedef struct {
    fmi3Instance inner; /* pythonfmu3's instance */
    fmi3InstanceEnvironment host_environment;
    fmi3LogMessageCallback host_logger;
    bool logging_on;    /* the host's loggingOn / last fmi3SetDebugLogging */
    char **categories;  /* the categories of the last fmi3SetDebugLogging (none: all) */
    size_t n_categories;
    bool event_mode;    /* instantiated with eventModeUsed */
    bool first_step;    /* initialised, no step made yet: the step must start at start_time */
    double start_time;  /* fmi3EnterInitializationMode's startTime */
    bool unusable;      /* pythonfmu3 reported fmi3Fatal: its instance must not be called */
    bool error_logged;  /* pythonfmu3 logged an error since the refusal was last read */
    direct_calls direct; /* the slave's direct Float64 get / set (direct_calls.h) */
} instance;

static bool category_on(const instance *w, fmi3String category) {
    if (!w->n_categories) return true;
    for (size_t i = 0; i < w->n_categories; i++)
        if (category && !strcmp(category, w->categories[i])) return true;
    return false;
}

/* pythonfmu3's log messages: warnings and errors always, the rest with logging on (see the top). */
static void filter_logger(fmi3InstanceEnvironment environment, fmi3Status status, fmi3String category,
                          fmi3String message) {
    instance *w = (instance *)environment;
    if (status >= fmi3Error) w->error_logged = true; /* before the filter: refusal() needs it without a logger */
    if (!w->host_logger || (status < fmi3Warning && (!w->logging_on || !category_on(w, category)))) return;
    if (status == fmi3Fatal) status = fmi3Error; /* see the top: one instance failed, not the FMU */
    w->host_logger(w->host_environment, status, category ? category : "", message ? message : "");
}

/* Log an error of the loader itself through the host's logger (stderr without one). */
static void host_error(fmi3InstanceEnvironment environment, fmi3LogMessageCallback logger, const char *message) {
    if (logger) logger(environment, fmi3Error, "logStatusError", message);
    else fprintf(stderr, "%s\n", message);
}

/* fmi3Error for a call the loader does not pass on (why: the reason). */
static fmi3Status refuse(const instance *w, const char *function, const char *why) {
    char message[1024];
    snprintf(message, sizeof message, "%s refused: %s; nothing was done", function, why);
    if (w) host_error(w->host_environment, w->host_logger, message);
    return fmi3Error;
}

/* The instance c as the loader's wrapper, or NULL (after a message) if it cannot take a call. */
static instance *usable(fmi3Instance c, const char *function) {
    instance *w = live_or_refuse(c, function) ? (instance *)c : NULL;
    if (w && w->unusable) {
        refuse(w, function, "an earlier call of this instance failed with a Python exception (see the "
               "log), so it cannot be used any more; free it and instantiate a new one");
        return NULL;
    }
    return w;
}

/* The status the host gets for pythonfmu3's status s of a call on w. */
static fmi3Status checked(instance *w, fmi3Status s) {
    if (s != fmi3Fatal) return s;
    w->unusable = true;
    return fmi3Error;
}

/* After a call the slave can refuse returned OK, Warning or Discard: fmi3Error if it refused it,
 * read from the slave's refusal variable (read_refusal). */
static fmi3Status read_refusal(instance *w, fmi3Status s);
static fmi3Status refusal(instance *w, fmi3Status s) {
    /* A refusal always logs an error in its own call (ballscrew_slave.rules: refuse), and pythonfmu3
     * passes a call's messages on before it returns: without one the slave refused nothing, and the
     * read, a second call into Python, is skipped (it was one in three of the calls per exchange). */
    return w->error_logged ? read_refusal(w, s) : checked(w, s);
}

/* refusal() with the variable read whatever was logged: after fmi3DeserializeFMUState, whose
 * refusal the slave makes (and logs) in this read (ballscrew_slave.rules, _PENDING_REFUSAL). */
static fmi3Status read_refusal(instance *w, fmi3Status s) {
    s = checked(w, s);
    if (s > fmi3Discard) return s;
    fmi3Int32 refused = 0;
    fmi3Status read = checked(w, p_fmi3GetInt32(w->inner, &refusal_vr, 1, &refused, 1));
    w->error_logged = false; /* after the read: a refusal it made logged too */
    return read != fmi3OK ? read : refused ? fmi3Error : s;
}

/* Why the value references and values of an fmi3Get / fmi3Set call of `type` cannot be passed to
 * pythonfmu3 (message in why, size bytes), or 0 if they can. */
static int bad_values(const fmi3ValueReference vr[], size_t nvr, const void *values, size_t n_values,
                      value_type type, bool set, char *why, size_t size) {
    if (nvr && (!vr || !values)) return snprintf(why, size, "a NULL value-reference or value array for "
                                                 "nValueReferences = %zu", nvr);
    size_t expected = 0;
    for (size_t i = 0; i < nvr; i++) {
        const variable *v = vr[i] < n_variables ? &variables[vr[i]] : NULL;
        if (!v || v->type == NO_TYPE)
            return snprintf(why, size, "value reference %u is unknown; allowed: the value references of "
                            "the FMU's modelDescription.xml, 0 to %zu", vr[i], n_variables - 1);
        if (v->type != type)
            return snprintf(why, size, "value reference %u (%s) is a %s variable, not %s; allowed: "
                            "fmi3%s%s for it", vr[i], v->name, type_names[v->type], type_names[type],
                            set ? "Set" : "Get", type_names[v->type]);
        if (set && v->independent)
            return snprintf(why, size, "value reference %u (%s) is the independent variable; allowed: "
                            "fmi3EnterInitializationMode's startTime sets the FMU's start time", vr[i], v->name);
        if (set && type == STRING && v->count != 1)
            return snprintf(why, size, "value reference %u (%s) is a String array, which pythonfmu3 "
                            "0.3.4 cannot set", vr[i], v->name);
        expected += v->count;
    }
    if (n_values != expected)
        return snprintf(why, size, "nValues = %zu, but the %zu value reference(s) have %zu value(s) "
                        "together (array variables count their elements); allowed: nValues = %zu",
                        n_values, nvr, expected, expected);
    if (set && type == STRING)
        for (size_t i = 0; i < n_values; i++)
            if (!((const fmi3String *)values)[i]) return snprintf(why, size, "a NULL string value");
    return 0;
}

/* fmi3Get<Type> / fmi3Set<Type>: the checks of bad_values(), then `forward` (pythonfmu3's function,
 * which the slave may refuse, or a refusal for the types pythonfmu3 does not implement). */
#define IS_SET_Get false
#define IS_SET_Set true
#define ACCESSOR(Action, Type, TYPE, qualifier, forward)                                            \
    fmi3Status fmi3##Action##Type(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,        \
                                  qualifier fmi3##Type values[], size_t nValues) {                  \
        instance *w = usable(c, "fmi3" #Action #Type);                                              \
        char why[600];                                                                              \
        if (!w) return fmi3Error;                                                                   \
        if (bad_values(vr, nvr, values, nValues, TYPE, IS_SET_##Action, why, sizeof why))           \
            return refuse(w, "fmi3" #Action #Type, why);                                            \
        return nvr ? forward : fmi3OK;                                                              \
    }
#define GETTER(Type, TYPE) ACCESSOR(Get, Type, TYPE, , refusal(w, p_fmi3Get##Type(w->inner, vr, nvr, values, nValues)))
#define SETTER(Type, TYPE) \
    ACCESSOR(Set, Type, TYPE, const, refusal(w, p_fmi3Set##Type(w->inner, vr, nvr, values, nValues)))
/* Types pythonfmu3 has no variables of (its functions throw through C): only nValueReferences = 0. */
#define NOT_IMPLEMENTED(action) refuse(w, "fmi3" #action, "pythonfmu3 0.3.4 does not implement it")
#define MISSING(Type, TYPE)                                          \
    ACCESSOR(Get, Type, TYPE, , NOT_IMPLEMENTED(Get##Type))          \
    ACCESSOR(Set, Type, TYPE, const, NOT_IMPLEMENTED(Set##Type))
/* fmi3GetFloat64 / fmi3SetFloat64: directly when the slave takes the call (direct_calls.h), else
 * through pythonfmu3; a direct call that logged passes its messages on with the refusal read. */
static fmi3Status get_float64(instance *w, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 values[],
                              size_t nValues) {
    long done = direct_call(&w->direct, w->direct.get, vr, nvr, values, nValues, 1);
    if (done == DIRECT_DONE) return fmi3OK;
    if (done == DIRECT_DONE_LOGGED) return read_refusal(w, fmi3OK);
    return refusal(w, p_fmi3GetFloat64(w->inner, vr, nvr, values, nValues));
}
static fmi3Status set_float64(instance *w, const fmi3ValueReference vr[], size_t nvr, const fmi3Float64 values[],
                              size_t nValues) {
    long done = direct_call(&w->direct, w->direct.set, vr, nvr, values, nValues, 0);
    if (done == DIRECT_DONE) return fmi3OK;
    if (done == DIRECT_DONE_LOGGED) return read_refusal(w, fmi3OK);
    return refusal(w, p_fmi3SetFloat64(w->inner, vr, nvr, values, nValues));
}
ACCESSOR(Get, Float64, FLOAT64, , get_float64(w, vr, nvr, values, nValues))
ACCESSOR(Set, Float64, FLOAT64, const, set_float64(w, vr, nvr, values, nValues))
GETTER(Int32, INT32) GETTER(Int64, INT64) GETTER(UInt64, UINT64)
GETTER(Boolean, BOOLEAN) GETTER(String, STRING)
SETTER(Int32, INT32) SETTER(Int64, INT64) SETTER(UInt64, UINT64)
SETTER(Boolean, BOOLEAN) SETTER(String, STRING)
MISSING(Float32, FLOAT32) MISSING(Int8, INT8) MISSING(UInt8, UINT8) MISSING(Int16, INT16)
MISSING(UInt16, UINT16) MISSING(UInt32, UINT32)

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, size_t sizes[],
                         fmi3Binary values[], size_t nValues) {
    instance *w = usable(c, "fmi3GetBinary");
    char why[600];
    if (!w) return fmi3Error;
    if (nvr && !sizes) return refuse(w, "fmi3GetBinary", "a NULL valueSizes array");
    if (bad_values(vr, nvr, values, nValues, BINARY, false, why, sizeof why)) return refuse(w, "fmi3GetBinary", why);
    return nvr ? refuse(w, "fmi3GetBinary", "pythonfmu3 0.3.4 does not implement it") : fmi3OK;
}

fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, const size_t sizes[],
                         const fmi3Binary values[], size_t nValues) {
    instance *w = usable(c, "fmi3SetBinary");
    char why[600];
    if (!w) return fmi3Error;
    if (nvr && !sizes) return refuse(w, "fmi3SetBinary", "a NULL valueSizes array");
    if (bad_values(vr, nvr, values, nValues, BINARY, true, why, sizeof why)) return refuse(w, "fmi3SetBinary", why);
    return nvr ? refuse(w, "fmi3SetBinary", "pythonfmu3 0.3.4 does not implement it") : fmi3OK;
}

/* ---- what the loader answers itself (never pythonfmu3, see the top) ---- */

#define NO_CLOCKS "this FMU has no clocks (and pythonfmu3 0.3.4 does not implement it)"
#define NO_DERIVATIVES "this FMU provides no derivatives (providesDirectionalDerivatives, " \
                       "providesAdjointDerivatives, maxOutputDerivativeOrder are not set)"
#define MODEL_EXCHANGE "a Model Exchange function; this FMU is co-simulation only"
/* (name, parameters after the instance, reason) */
#define REFUSED(X)                                                                                  \
    X(fmi3GetClock, (const fmi3ValueReference vr[], size_t n, fmi3Clock v[]), NO_CLOCKS)            \
    X(fmi3SetClock, (const fmi3ValueReference vr[], size_t n, const fmi3Clock v[]), NO_CLOCKS)      \
    X(fmi3GetIntervalDecimal, (const fmi3ValueReference vr[], size_t n, fmi3Float64 i[],            \
                               fmi3IntervalQualifier q[]), NO_CLOCKS)                               \
    X(fmi3GetIntervalFraction, (const fmi3ValueReference vr[], size_t n, fmi3UInt64 c[],            \
                                fmi3UInt64 r[], fmi3IntervalQualifier q[]), NO_CLOCKS)              \
    X(fmi3GetShiftDecimal, (const fmi3ValueReference vr[], size_t n, fmi3Float64 s[]), NO_CLOCKS)   \
    X(fmi3GetShiftFraction, (const fmi3ValueReference vr[], size_t n, fmi3UInt64 c[],               \
                             fmi3UInt64 r[]), NO_CLOCKS)                                            \
    X(fmi3SetIntervalDecimal, (const fmi3ValueReference vr[], size_t n, const fmi3Float64 i[]),     \
      NO_CLOCKS)                                                                                    \
    X(fmi3SetIntervalFraction, (const fmi3ValueReference vr[], size_t n, const fmi3UInt64 c[],      \
                                const fmi3UInt64 r[]), NO_CLOCKS)                                   \
    X(fmi3SetShiftDecimal, (const fmi3ValueReference vr[], size_t n, const fmi3Float64 s[]),        \
      NO_CLOCKS)                                                                                    \
    X(fmi3SetShiftFraction, (const fmi3ValueReference vr[], size_t n, const fmi3UInt64 c[],         \
                             const fmi3UInt64 r[]), NO_CLOCKS)                                      \
    X(fmi3EvaluateDiscreteStates, (), "this FMU has no clocks or discrete states")              \
    X(fmi3ActivateModelPartition, (fmi3ValueReference clock, fmi3Float64 t),                        \
      "a Scheduled Execution function; this FMU is co-simulation only")                             \
    X(fmi3GetNumberOfVariableDependencies, (fmi3ValueReference vr, size_t *n),                      \
      "this FMU does not provide variable dependencies (pythonfmu3 0.3.4 does not implement it)")   \
    X(fmi3GetVariableDependencies, (fmi3ValueReference d, size_t ed[], fmi3ValueReference i[],      \
                                    size_t ei[], fmi3DependencyKind k[], size_t n),                 \
      "this FMU does not provide variable dependencies (pythonfmu3 0.3.4 does not implement it)")   \
    X(fmi3GetDirectionalDerivative, (const fmi3ValueReference u[], size_t nu,                       \
                                     const fmi3ValueReference k[], size_t nk, const fmi3Float64 s[],\
                                     size_t ns, fmi3Float64 d[], size_t nd), NO_DERIVATIVES)        \
    X(fmi3GetAdjointDerivative, (const fmi3ValueReference u[], size_t nu,                           \
                                 const fmi3ValueReference k[], size_t nk, const fmi3Float64 s[],    \
                                 size_t ns, fmi3Float64 d[], size_t nd), NO_DERIVATIVES)            \
    X(fmi3GetOutputDerivatives, (const fmi3ValueReference vr[], size_t n, const fmi3Int32 o[],      \
                                 fmi3Float64 v[], size_t nv), NO_DERIVATIVES)                       \
    X(fmi3EnterConfigurationMode, (), "this FMU has no structural parameters")                  \
    X(fmi3ExitConfigurationMode, (), "this FMU has no structural parameters")                   \
    X(fmi3EnterContinuousTimeMode, (), MODEL_EXCHANGE)                                          \
    X(fmi3CompletedIntegratorStep, (fmi3Boolean no, fmi3Boolean *e, fmi3Boolean *t), MODEL_EXCHANGE)\
    X(fmi3SetTime, (fmi3Float64 t), MODEL_EXCHANGE)                                                 \
    X(fmi3SetContinuousStates, (const fmi3Float64 x[], size_t n), MODEL_EXCHANGE)                   \
    X(fmi3GetContinuousStateDerivatives, (fmi3Float64 d[], size_t n), MODEL_EXCHANGE)               \
    X(fmi3GetEventIndicators, (fmi3Float64 z[], size_t n), MODEL_EXCHANGE)                          \
    X(fmi3GetContinuousStates, (fmi3Float64 x[], size_t n), MODEL_EXCHANGE)                         \
    X(fmi3GetNominalsOfContinuousStates, (fmi3Float64 x[], size_t n), MODEL_EXCHANGE)               \
    X(fmi3GetNumberOfEventIndicators, (size_t *n), MODEL_EXCHANGE)                                  \
    X(fmi3GetNumberOfContinuousStates, (size_t *n), MODEL_EXCHANGE)
#define ARGUMENTS_AFTER(...) , ##__VA_ARGS__
#define DEFINE_REFUSED(name, params, why)                                                           \
    fmi3Status name(fmi3Instance self ARGUMENTS_AFTER params) {                                     \
        instance *w = usable(self, #name);                                                          \
        return w ? refuse(w, #name, why) : fmi3Error;                                               \
    }
REFUSED(DEFINE_REFUSED)

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resource_path,
                                          fmi3Boolean visible, fmi3Boolean logging_on,
                                          fmi3InstanceEnvironment environment, fmi3LogMessageCallback logger) {
    (void)name, (void)token, (void)resource_path, (void)visible, (void)logging_on;
    host_error(environment, logger, "fmi3InstantiateModelExchange: this FMU is co-simulation only; allowed: "
               "fmi3InstantiateCoSimulation");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String resource_path,
                                               fmi3Boolean visible, fmi3Boolean logging_on,
                                               fmi3InstanceEnvironment environment, fmi3LogMessageCallback logger,
                                               fmi3ClockUpdateCallback clock_update,
                                               fmi3LockPreemptionCallback lock,
                                               fmi3UnlockPreemptionCallback unlock) {
    (void)name, (void)token, (void)resource_path, (void)visible, (void)logging_on, (void)clock_update;
    (void)lock, (void)unlock;
    host_error(environment, logger, "fmi3InstantiateScheduledExecution: this FMU is co-simulation only; "
               "allowed: fmi3InstantiateCoSimulation");
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resource_path,
                                         fmi3Boolean visible, fmi3Boolean logging_on, fmi3Boolean event_mode_used,
                                         fmi3Boolean early_return_allowed,
                                         const fmi3ValueReference required[], size_t n_required,
                                         fmi3InstanceEnvironment environment, fmi3LogMessageCallback logger,
                                         fmi3IntermediateUpdateCallback intermediate_update) {
    (void)early_return_allowed, (void)required, (void)n_required, (void)intermediate_update;
    char message[sizeof model_token + sizeof token_file + 1024];
    if (load_once(load_steps)) {
        snprintf(message, sizeof message, "fmi3InstantiateCoSimulation: %s", error);
        host_error(environment, logger, message);
        return NULL;
    }
    if (!name) {
        host_error(environment, logger, "fmi3InstantiateCoSimulation: instanceName is NULL; allowed: a string");
        return NULL;
    }
    if (!token || strcmp(token, model_token)) {
        token_mismatch(message, sizeof message, "fmi3InstantiateCoSimulation", "instantiationToken", token,
                       model_token, token_file);
        host_error(environment, logger, message);
        return NULL;
    }
    int n = snprintf(message, sizeof message, "fmi3InstantiateCoSimulation: importing the FMU's Python module "
                     "%s from %s failed: ", slave_module, resources);
    if (import_slave_module(message + n, sizeof message - (size_t)n)) {
        host_error(environment, logger, message);
        return NULL;
    }
    instance *w = calloc(1, sizeof *w);
    if (!w) return NULL;
    w->host_environment = environment;
    w->host_logger = logger;
    w->logging_on = logging_on;
    w->event_mode = event_mode_used;
    w->inner = p_fmi3InstantiateCoSimulation(name, token, resource_path ? resource_path : resources, visible,
                                             fmi3True, fmi3False, fmi3False, NULL, 0, w, filter_logger, NULL);
    if (w->inner && live_add(w)) {
        host_error(environment, logger, "fmi3InstantiateCoSimulation: out of memory");
        p_fmi3FreeInstance(w->inner);
        w->inner = NULL;
    }
    if (!w->inner) {
        free(w);
        return NULL;
    }
    direct_attach(&w->direct, slave_module);
    return w;
}

static void free_categories(instance *w) {
    for (size_t i = 0; i < w->n_categories; i++) free(w->categories[i]);
    free(w->categories);
    w->categories = NULL;
    w->n_categories = 0;
}

void fmi3FreeInstance(fmi3Instance c) {
    instance *w = (instance *)c;
    if (!w) return;
    if (!live_check(w, 1)) {
        live_or_refuse(w, "fmi3FreeInstance"); /* the message (it is not live) */
        return;
    }
    direct_detach(&w->direct, w->unusable);
    if (!w->unusable) p_fmi3FreeInstance(w->inner);
    free_categories(w);
    free(w);
}

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String categories[]) {
    instance *w = usable(c, "fmi3SetDebugLogging");
    if (!w) return fmi3Error;
    for (size_t i = 0; i < n; i++)
        if (!categories || !categories[i]) return refuse(w, "fmi3SetDebugLogging", "a NULL category");
    char **copy = n ? calloc(n, sizeof *copy) : NULL;
    if (n && !copy) return refuse(w, "fmi3SetDebugLogging", "out of memory");
    for (size_t i = 0; i < n; i++) copy[i] = strdup(categories[i]);
    free_categories(w); /* pythonfmu3's own logging stays on and unfiltered: it would drop errors */
    w->categories = copy;
    w->n_categories = n;
    w->logging_on = on;
    return fmi3OK;
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tolerance_defined, fmi3Float64 tolerance,
                                       fmi3Float64 start_time, fmi3Boolean stop_time_defined,
                                       fmi3Float64 stop_time) {
    instance *w = usable(c, "fmi3EnterInitializationMode");
    if (!w) return fmi3Error;
    w->first_step = false;
    w->start_time = start_time;
    return refusal(w, p_fmi3EnterInitializationMode(w->inner, tolerance_defined, tolerance, start_time,
                                                    stop_time_defined, stop_time));
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    instance *w = usable(c, "fmi3ExitInitializationMode");
    if (!w) return fmi3Error;
    fmi3Status s = refusal(w, p_fmi3ExitInitializationMode(w->inner));
    w->first_step = s <= fmi3Warning;
    return s;
}

fmi3Status fmi3Terminate(fmi3Instance c) {
    instance *w = usable(c, "fmi3Terminate");
    return w ? checked(w, p_fmi3Terminate(w->inner)) : fmi3Error;
}

fmi3Status fmi3Reset(fmi3Instance c) {
    instance *w = usable(c, "fmi3Reset");
    if (!w) return fmi3Error;
    w->first_step = false;
    return checked(w, p_fmi3Reset(w->inner));
}

/* Event Mode: nothing happens in this FMU (no events, clocks or discrete states). */
fmi3Status fmi3EnterEventMode(fmi3Instance c) {
    instance *w = usable(c, "fmi3EnterEventMode");
    if (!w) return fmi3Error;
    return w->event_mode ? fmi3OK : refuse(w, "fmi3EnterEventMode", "the instance was made with eventModeUsed = false");
}

fmi3Status fmi3EnterStepMode(fmi3Instance c) {
    instance *w = usable(c, "fmi3EnterStepMode");
    if (!w) return fmi3Error;
    return w->event_mode ? fmi3OK : refuse(w, "fmi3EnterStepMode", "the instance was made with eventModeUsed = false");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *update_again, fmi3Boolean *terminate,
                                    fmi3Boolean *nominals_changed, fmi3Boolean *values_changed,
                                    fmi3Boolean *next_time_defined, fmi3Float64 *next_time) {
    instance *w = usable(c, "fmi3UpdateDiscreteStates");
    if (!w) return fmi3Error;
    if (!w->event_mode) return refuse(w, "fmi3UpdateDiscreteStates", "the instance was made with eventModeUsed = false");
    if (!update_again || !terminate || !nominals_changed || !values_changed || !next_time_defined || !next_time)
        return refuse(w, "fmi3UpdateDiscreteStates", "a NULL output pointer");
    *update_again = *terminate = *nominals_changed = *values_changed = *next_time_defined = fmi3False;
    *next_time = 0.0;
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_set_prior,
                      fmi3Boolean *event_handling_needed, fmi3Boolean *terminate_simulation,
                      fmi3Boolean *early_return, fmi3Float64 *last_successful_time) {
    if (!event_handling_needed || !terminate_simulation || !early_return || !last_successful_time)
        return refuse(usable(c, "fmi3DoStep"), "fmi3DoStep", "a NULL eventHandlingNeeded, terminateSimulation, "
                      "earlyReturn or lastSuccessfulTime pointer");
    *event_handling_needed = *early_return = *terminate_simulation = fmi3False;
    *last_successful_time = t;
    instance *w = usable(c, "fmi3DoStep");
    if (!w) return fmi3Error;
    double start = w->start_time;
    if (w->first_step && !(isfinite(t) && fabs(t - start) <= TIME_RELATIVE_TOLERANCE * fmax(fabs(start), h))) {
        char why[400];
        snprintf(why, sizeof why, "the first step after initialisation at currentCommunicationPoint = %.17g, "
                 "but the start time (fmi3EnterInitializationMode's startTime) is %.17g; allowed: %.17g "
                 "(relative tolerance %g)", t, start, start, TIME_RELATIVE_TOLERANCE);
        return refuse(w, "fmi3DoStep", why);
    }
    fmi3Boolean event = fmi3False, terminate = fmi3False, early = fmi3False;
    fmi3Float64 reached = t;
    fmi3Status s = refusal(w, p_fmi3DoStep(w->inner, t, h, no_set_prior, &event, &terminate, &early, &reached));
    if (s <= fmi3Warning) w->first_step = false;
    *terminate_simulation = terminate;
    if (s <= fmi3Warning) *last_successful_time = reached;
    return s;
}

/* ---- FMU states ---- */

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *state) {
    instance *w = usable(c, "fmi3GetFMUState");
    if (!w) return fmi3Error;
    if (!state) return refuse(w, "fmi3GetFMUState", "a NULL FMUState pointer");
    if (*state) { /* FMI 3: overwrite it; pythonfmu3 would drop it without releasing it */
        fmi3Status s = checked(w, p_fmi3FreeFMUState(w->inner, state));
        *state = NULL;
        if (s > fmi3Warning) return s;
    }
    return refusal(w, p_fmi3GetFMUState(w->inner, state));
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState state) {
    instance *w = usable(c, "fmi3SetFMUState");
    if (!w) return fmi3Error;
    if (!state) return refuse(w, "fmi3SetFMUState", "a NULL FMU state");
    w->first_step = false; /* the state holds the FMU's time */
    return refusal(w, p_fmi3SetFMUState(w->inner, state));
}

/* FMI 3: a NULL *state is ignored, and *state is NULL afterwards (pythonfmu3 leaves it dangling). */
fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *state) {
    instance *w = usable(c, "fmi3FreeFMUState");
    if (!w) return fmi3Error;
    if (!state || !*state) return fmi3OK;
    fmi3Status s = checked(w, p_fmi3FreeFMUState(w->inner, state));
    *state = NULL;
    return s;
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState state, size_t *size) {
    instance *w = usable(c, "fmi3SerializedFMUStateSize");
    if (!w) return fmi3Error;
    if (!state || !size) return refuse(w, "fmi3SerializedFMUStateSize", "a NULL FMU state or size pointer");
    return checked(w, p_fmi3SerializedFMUStateSize(w->inner, state, size));
}

fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState state, fmi3Byte bytes[], size_t size) {
    instance *w = usable(c, "fmi3SerializeFMUState");
    if (!w) return fmi3Error;
    if (!state || !bytes) return refuse(w, "fmi3SerializeFMUState", "a NULL FMU state or byte buffer");
    size_t needed = 0;
    fmi3Status s = checked(w, p_fmi3SerializedFMUStateSize(w->inner, state, &needed));
    if (s > fmi3Warning) return s;
    if (size < needed) {
        char why[200];
        snprintf(why, sizeof why, "size = %zu, but the state needs %zu bytes; allowed: the size "
                 "fmi3SerializedFMUStateSize returns", size, needed);
        return refuse(w, "fmi3SerializeFMUState", why);
    }
    return checked(w, p_fmi3SerializeFMUState(w->inner, state, bytes, needed));
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte bytes[], size_t size, fmi3FMUState *state) {
    instance *w = usable(c, "fmi3DeserializeFMUState");
    if (!w) return fmi3Error;
    if (!bytes || !state) return refuse(w, "fmi3DeserializeFMUState", "a NULL byte buffer or FMUState pointer");
    fmi3FMUState made = NULL;
    fmi3Status s = read_refusal(w, p_fmi3DeserializeFMUState(w->inner, bytes, size, &made));
    if (s > fmi3Warning) { /* refused: the slave's placeholder is not the host's (see the top) */
        if (made && !w->unusable) p_fmi3FreeFMUState(w->inner, &made);
        return s;
    }
    if (*state) { /* FMI 3: overwrite it (pythonfmu3 would drop it without releasing it) */
        fmi3Status freed = checked(w, p_fmi3FreeFMUState(w->inner, state));
        if (freed > fmi3Warning) return freed;
    }
    *state = made;
    return s;
}
