/* A minimal FMI 2.0 co-simulation host in C, for the native-host tests.
 *
 *   fmi2_driver FMU_DIR MODEL_ID GUID STEP_SIZE STEPS [VR=VALUE ...] get [VR ...] [-- FMU_DIR ...]
 *
 * For each FMU (an unpacked FMU folder; several separated by "--", run one after the other in this
 * process) the driver dlopens binaries/linux64/MODEL_ID.so (RTLD_LOCAL, as FMI tools do),
 * instantiates a co-simulation slave, sets the real start values VR=VALUE, initialises at t = 0,
 * makes STEPS steps of STEP_SIZE (at t = i * STEP_SIZE), prints "VR VALUE" (%.17g) for every VR
 * after "get", terminates, frees the instance and dlcloses the library. Log messages go to stderr.
 * Exit codes: 0 done, 1 usage, 2 library or symbol missing, 3 fmi2Instantiate returned NULL,
 * 4 an FMI function returned an error.
 *
 *   fmi2_driver --script FMU_DIR MODEL_ID < SCRIPT
 *
 * Script mode (the FMI-call fuzzer and the conformance tests): one FMI call per line of SCRIPT,
 * on one instance at a time, whatever the status of the calls before it:
 *   instantiate GUID|NULL     setup START      enter      exit      terminate      reset      free
 *   setReal|setInteger|setBoolean|setString VR VALUE (VALUE NULL: a NULL string)
 *   getReal|getInteger|getBoolean|getString VR      step T|now H
 *   getState  setState  freeState  serialize  deserialize (one FMU state slot, one byte buffer)
 *   deserializeText TEXT (deserialise the bytes of TEXT: not a state of the FMU)
 *   freeKeep (fmi2FreeInstance, but the later calls use the freed instance: what no host may do)
 * Every log message is printed as "log STATUS MESSAGE" (newlines as spaces) when it arrives, every
 * call as "= COMMAND STATUS [VALUE]" after it returned (instantiate: 0, or 3 for NULL). "step now H"
 * steps from the driver's idea of the FMU's time: the last setup's START plus the H of every step
 * since that returned fmi2OK or fmi2Warning. Exit 0 at
 * the end of the script, 1 for a line it cannot parse; a crash shows as death by a signal.
 */
#include <dlfcn.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef struct {
    void (*logger)(void *, const char *, fmi2Status, const char *, const char *, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, fmi2Status);
    void *componentEnvironment;
} fmi2CallbackFunctions;

typedef fmi2Component (*instantiate_t)(const char *, int, const char *, const char *,
                                       const fmi2CallbackFunctions *, int, int);
typedef fmi2Status (*setup_t)(fmi2Component, int, double, double, int, double);
typedef fmi2Status (*call_t)(fmi2Component);
typedef fmi2Status (*set_real_t)(fmi2Component, const unsigned int *, size_t, const double *);
typedef fmi2Status (*get_real_t)(fmi2Component, const unsigned int *, size_t, double *);
typedef fmi2Status (*step_t)(fmi2Component, double, double, int);
typedef void (*free_t)(fmi2Component);
typedef fmi2Status (*set_int_t)(fmi2Component, const unsigned int *, size_t, const int *);
typedef fmi2Status (*get_int_t)(fmi2Component, const unsigned int *, size_t, int *);
typedef fmi2Status (*set_str_t)(fmi2Component, const unsigned int *, size_t, const char *const *);
typedef fmi2Status (*get_str_t)(fmi2Component, const unsigned int *, size_t, const char **);
typedef fmi2Status (*state_t)(fmi2Component, void **);
typedef fmi2Status (*set_state_t)(fmi2Component, void *);
typedef fmi2Status (*state_size_t)(fmi2Component, void *, size_t *);
typedef fmi2Status (*serialize_t)(fmi2Component, void *, char *, size_t);
typedef fmi2Status (*deserialize_t)(fmi2Component, const char *, size_t, void **);

/* FMI logger: the message is a printf format. */
static void logger(void *env, const char *instance, fmi2Status status, const char *category,
                   const char *message, ...) {
    va_list ap;
    (void)env;
    fprintf(stderr, "[%s] status %d %s: ", instance ? instance : "?", status, category ? category : "");
    va_start(ap, message);
    vfprintf(stderr, message, ap);
    va_end(ap);
    fputc('\n', stderr);
}

/* A function of the FMU's library, or exit 2. */
static void *symbol(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "missing %s: %s\n", name, dlerror());
        exit(2);
    }
    return f;
}

/* Exit 4 unless an FMI call returned fmi2OK or fmi2Warning. */
static void check(fmi2Status status, const char *what) {
    if (status > fmi2Warning) {
        fprintf(stderr, "%s returned status %d\n", what, status);
        exit(4);
    }
}

/* Run one FMU: argv holds FMU_DIR MODEL_ID GUID STEP_SIZE STEPS [VR=VALUE ...] get [VR ...]. */
static int run_fmu(int argc, char **argv) {
    char library[PATH_MAX], resources[PATH_MAX + 16];
    snprintf(library, sizeof library, "%s/binaries/linux64/%s.so", argv[0], argv[1]);
    snprintf(resources, sizeof resources, "file://%s/resources", argv[0]);
    double h = atof(argv[3]);
    int steps = atoi(argv[4]);

    void *lib = dlopen(library, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "cannot load %s: %s\n", library, dlerror());
        return 2;
    }
    instantiate_t instantiate = (instantiate_t)symbol(lib, "fmi2Instantiate");
    setup_t setup = (setup_t)symbol(lib, "fmi2SetupExperiment");
    call_t enter = (call_t)symbol(lib, "fmi2EnterInitializationMode");
    call_t exit_init = (call_t)symbol(lib, "fmi2ExitInitializationMode");
    call_t terminate = (call_t)symbol(lib, "fmi2Terminate");
    set_real_t set_real = (set_real_t)symbol(lib, "fmi2SetReal");
    get_real_t get_real = (get_real_t)symbol(lib, "fmi2GetReal");
    step_t do_step = (step_t)symbol(lib, "fmi2DoStep");
    free_t free_instance = (free_t)symbol(lib, "fmi2FreeInstance");

    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = instantiate(argv[1], 1 /* fmi2CoSimulation */, argv[2], resources, &callbacks, 0,
                                  1 /* loggingOn */);
    if (!c) {
        fprintf(stderr, "fmi2Instantiate returned NULL\n");
        dlclose(lib);
        return 3;
    }
    int arg = 5;
    for (; arg < argc && strcmp(argv[arg], "get"); arg++) { /* start values VR=VALUE */
        unsigned int vr = (unsigned int)strtoul(argv[arg], NULL, 10);
        const char *eq = strchr(argv[arg], '=');
        double value = eq ? atof(eq + 1) : 0.0;
        check(set_real(c, &vr, 1, &value), "fmi2SetReal");
    }
    check(setup(c, 0, 0.0, 0.0, 0, 0.0), "fmi2SetupExperiment");
    check(enter(c), "fmi2EnterInitializationMode");
    check(exit_init(c), "fmi2ExitInitializationMode");
    for (int i = 0; i < steps; i++) check(do_step(c, i * h, h, 1), "fmi2DoStep");
    for (arg++; arg < argc; arg++) { /* outputs after "get" */
        unsigned int vr = (unsigned int)strtoul(argv[arg], NULL, 10);
        double value;
        check(get_real(c, &vr, 1, &value), "fmi2GetReal");
        printf("%u %.17g\n", vr, value);
    }
    check(terminate(c), "fmi2Terminate");
    free_instance(c);
    dlclose(lib);
    return 0;
}

/* Script mode: logger lines on stdout, in order with the calls. */
static void script_logger(void *env, const char *instance, fmi2Status status, const char *category,
                          const char *message, ...) {
    char text[4096];
    va_list ap;
    (void)env, (void)instance, (void)category;
    va_start(ap, message);
    vsnprintf(text, sizeof text, message ? message : "", ap);
    va_end(ap);
    for (char *p = text; *p; p++)
        if (*p == '\n' || *p == '\r') *p = ' ';
    printf("log %d %s\n", status, text);
    fflush(stdout);
}

static void report(const char *call, fmi2Status status) {
    printf("= %s %d\n", call, status);
    fflush(stdout);
}

/* Run the call script on stdin against one FMU (see the top). */
static int run_script(const char *dir, const char *id) {
    char library[PATH_MAX], resources[PATH_MAX + 16], line[8192];
    snprintf(library, sizeof library, "%s/binaries/linux64/%s.so", dir, id);
    snprintf(resources, sizeof resources, "file://%s/resources", dir);
    void *lib = dlopen(library, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "cannot load %s: %s\n", library, dlerror());
        return 2;
    }
    instantiate_t instantiate = (instantiate_t)symbol(lib, "fmi2Instantiate");
    setup_t setup = (setup_t)symbol(lib, "fmi2SetupExperiment");
    call_t enter = (call_t)symbol(lib, "fmi2EnterInitializationMode");
    call_t exit_init = (call_t)symbol(lib, "fmi2ExitInitializationMode");
    call_t terminate = (call_t)symbol(lib, "fmi2Terminate");
    call_t reset = (call_t)symbol(lib, "fmi2Reset");
    set_real_t set_real = (set_real_t)symbol(lib, "fmi2SetReal");
    get_real_t get_real = (get_real_t)symbol(lib, "fmi2GetReal");
    set_int_t set_integer = (set_int_t)symbol(lib, "fmi2SetInteger");
    get_int_t get_integer = (get_int_t)symbol(lib, "fmi2GetInteger");
    set_int_t set_boolean = (set_int_t)symbol(lib, "fmi2SetBoolean");
    get_int_t get_boolean = (get_int_t)symbol(lib, "fmi2GetBoolean");
    set_str_t set_string = (set_str_t)symbol(lib, "fmi2SetString");
    get_str_t get_string = (get_str_t)symbol(lib, "fmi2GetString");
    step_t do_step = (step_t)symbol(lib, "fmi2DoStep");
    state_t get_state = (state_t)symbol(lib, "fmi2GetFMUstate");
    set_state_t set_state = (set_state_t)symbol(lib, "fmi2SetFMUstate");
    state_t free_state = (state_t)symbol(lib, "fmi2FreeFMUstate");
    state_size_t state_size = (state_size_t)symbol(lib, "fmi2SerializedFMUstateSize");
    serialize_t serialize = (serialize_t)symbol(lib, "fmi2SerializeFMUstate");
    deserialize_t deserialize = (deserialize_t)symbol(lib, "fmi2DeSerializeFMUstate");
    free_t free_instance = (free_t)symbol(lib, "fmi2FreeInstance");

    fmi2CallbackFunctions callbacks = {script_logger, calloc, free, NULL, NULL};
    fmi2Component c = NULL;
    void *state = NULL;
    char *bytes = NULL;
    size_t n_bytes = 0;
    double now = 0.0;
    while (fgets(line, sizeof line, stdin)) {
        char call[64] = "", a[4096] = "", b[4096] = "";
        int n = sscanf(line, "%63s %4095s %4095s", call, a, b);
        if (n <= 0) continue;
        unsigned int vr = (unsigned int)strtoul(a, NULL, 10);
        fmi2Status s;
        if (!strcmp(call, "instantiate")) {
            c = instantiate(id, 1 /* fmi2CoSimulation */, strcmp(a, "NULL") ? a : NULL, resources,
                            &callbacks, 0, 0 /* loggingOn: errors and warnings are logged anyway */);
            report(call, c ? fmi2OK : fmi2Error);
            continue;
        } else if (!strcmp(call, "freeKeep")) { /* free, keep the handle: the next calls use a freed instance */
            free_instance(c);
            state = NULL; /* freed with the instance: only the instance handle is kept */
            report(call, fmi2OK);
            continue;
        } else if (!strcmp(call, "free")) {
            free_instance(c);
            c = NULL;
            state = NULL; /* freed with the instance */
            report(call, fmi2OK);
            continue;
        } else if (!strcmp(call, "setup")) {
            now = strtod(a, NULL);
            s = setup(c, 0, 0.0, now, 0, 0.0);
        }
        else if (!strcmp(call, "enter")) s = enter(c);
        else if (!strcmp(call, "exit")) s = exit_init(c);
        else if (!strcmp(call, "terminate")) s = terminate(c);
        else if (!strcmp(call, "reset")) s = reset(c);
        else if (!strcmp(call, "step")) {
            double h = strtod(b, NULL);
            s = do_step(c, strcmp(a, "now") ? strtod(a, NULL) : now, h, 1);
            if (s <= fmi2Warning) now += h;
        }
        else if (!strcmp(call, "setReal")) {
            double v = strtod(b, NULL);
            s = set_real(c, &vr, 1, &v);
        } else if (!strcmp(call, "setInteger") || !strcmp(call, "setBoolean")) {
            int v = (int)strtol(b, NULL, 10);
            s = (call[3] == 'I' ? set_integer : set_boolean)(c, &vr, 1, &v);
        } else if (!strcmp(call, "setString")) {
            const char *v = strcmp(b, "NULL") ? b : NULL;
            s = set_string(c, &vr, 1, &v);
        } else if (!strcmp(call, "getReal")) {
            double v = 0.0;
            s = get_real(c, &vr, 1, &v);
            printf("= %s %d %.17g\n", call, s, v);
            fflush(stdout);
            continue;
        } else if (!strcmp(call, "getInteger") || !strcmp(call, "getBoolean")) {
            int v = 0;
            s = (call[3] == 'I' ? get_integer : get_boolean)(c, &vr, 1, &v);
            printf("= %s %d %d\n", call, s, v);
            fflush(stdout);
            continue;
        } else if (!strcmp(call, "getString")) {
            const char *v = NULL;
            s = get_string(c, &vr, 1, &v);
            printf("= %s %d %s\n", call, s, v ? v : "NULL");
            fflush(stdout);
            continue;
        } else if (!strcmp(call, "getState")) s = get_state(c, &state);
        else if (!strcmp(call, "setState")) s = set_state(c, state);
        else if (!strcmp(call, "freeState")) s = free_state(c, &state);
        else if (!strcmp(call, "serialize")) {
            s = state_size(c, state, &n_bytes);
            if (s <= fmi2Warning) {
                free(bytes);
                bytes = malloc(n_bytes ? n_bytes : 1);
                s = serialize(c, state, bytes, n_bytes);
            }
        } else if (!strcmp(call, "deserialize")) s = deserialize(c, bytes, bytes ? n_bytes : 0, &state);
        else if (!strcmp(call, "deserializeText")) s = deserialize(c, a, strlen(a), &state);
        else {
            fprintf(stderr, "cannot parse the script line: %s", line);
            return 1;
        }
        report(call, s);
    }
    free(bytes);
    return 0;
}

int main(int argc, char **argv) {
    if (argc == 4 && !strcmp(argv[1], "--script")) return run_script(argv[2], argv[3]);
    for (int first = 1, last; first == 1 || first < argc; first = last + 1) {
        for (last = first; last < argc && strcmp(argv[last], "--"); last++) {
        }
        if (last - first < 6) {
            fprintf(stderr, "usage: %s FMU_DIR MODEL_ID GUID STEP_SIZE STEPS [VR=VALUE ...] get [VR ...] "
                            "[-- FMU_DIR ...]\n", argv[0]);
            return 1;
        }
        int code = run_fmu(last - first, argv + first);
        if (code) return code;
        printf("--\n");
        fflush(stdout);
    }
    return 0;
}
