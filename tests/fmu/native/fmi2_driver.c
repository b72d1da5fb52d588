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

int main(int argc, char **argv) {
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
