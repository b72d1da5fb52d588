/* A minimal FMI 3.0 co-simulation host in C, for the native-host tests (compiled against the
 * standard's fmi3Functions.h).
 *
 *   fmi3_driver FMU_DIR MODEL_ID TOKEN STEP_SIZE STEPS [VR=VALUE[*N] ...] get [VR:N ...] [-- FMU_DIR ...]
 *
 * For each FMU (an unpacked FMU folder; several separated by "--", run one after the other in this
 * process) the driver dlopens binaries/x86_64-linux/MODEL_ID.so (RTLD_LOCAL, as FMI tools do),
 * instantiates a co-simulation instance, sets the Float64 start values (VR=VALUE: a scalar,
 * VR=VALUE*N: an array of N equal values, each with one fmi3SetFloat64), initialises at t = 0,
 * makes STEPS steps of STEP_SIZE (at t = i * STEP_SIZE), prints "VR VALUE..." (%.17g, N values of
 * one fmi3GetFloat64) for every VR:N after "get", terminates, frees the instance and dlcloses the
 * library. Log messages go to stderr. Exit codes: 0 done, 1 usage, 2 library or symbol missing,
 * 3 fmi3InstantiateCoSimulation returned NULL, 4 an FMI function returned an error.
 *
 *   fmi3_driver --script FMU_DIR MODEL_ID < SCRIPT
 *
 * Script mode (conformance and robustness tests): one FMI call per line of SCRIPT, on one instance
 * at a time, whatever the status of the calls before it:
 *   instantiate TOKEN|NULL   enter START   exit   terminate   reset   free
 *   setFloat64 VR N VALUE (N copies of VALUE: nan, inf allowed)   getFloat64 VR N
 *   setInt32|setBoolean VR VALUE   getInt32|getBoolean VR   setString VR VALUE|NULL   getString VR
 *   getFloat32 VR N (a type pythonfmu3 does not implement)   enterEventMode   updateDiscreteStates
 *   step T|now H      getState  setState  freeState  serialize  deserialize (one state, one buffer)
 *   deserializeText TEXT (deserialise the bytes of TEXT: not a state of the FMU)
 *   freeKeep (fmi3FreeInstance, but the later calls use the freed instance: what no host may do)
 *   rss (prints "= rss 0 KIB": the driver's resident set size from /proc/self/status)
 * Every log message is printed as "log STATUS MESSAGE" (newlines as spaces) when it arrives, every
 * call as "= COMMAND STATUS [VALUE ...]" after it returned (instantiate: 0, or 3 for NULL). "step
 * now H" steps from the driver's idea of the FMU's time: the last enter's START plus the H of every
 * step since that returned fmi3OK or fmi3Warning; a step prints its lastSuccessfulTime. Exit 0 at
 * the end of the script, 1 for a line it cannot parse; a crash shows as death by a signal.
 */
#include <dlfcn.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

/* FMI 3 log messages are plain text (no format). */
static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env;
    fprintf(stderr, "status %d %s: %s\n", status, category ? category : "", message ? message : "");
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

/* Exit 4 unless an FMI call returned fmi3OK or fmi3Warning. */
static void check(fmi3Status status, const char *what) {
    if (status > fmi3Warning) {
        fprintf(stderr, "%s returned status %d\n", what, status);
        exit(4);
    }
}

/* The FMU's library and its functions. */
typedef struct {
    void *lib;
    fmi3InstantiateCoSimulationTYPE *instantiate;
    fmi3EnterInitializationModeTYPE *enter;
    fmi3ExitInitializationModeTYPE *exit_init;
    fmi3TerminateTYPE *terminate;
    fmi3ResetTYPE *reset;
    fmi3FreeInstanceTYPE *free_instance;
    fmi3SetFloat64TYPE *set_float64;
    fmi3GetFloat64TYPE *get_float64;
    fmi3GetFloat32TYPE *get_float32;
    fmi3SetInt32TYPE *set_int32;
    fmi3GetInt32TYPE *get_int32;
    fmi3SetBooleanTYPE *set_boolean;
    fmi3GetBooleanTYPE *get_boolean;
    fmi3SetStringTYPE *set_string;
    fmi3GetStringTYPE *get_string;
    fmi3DoStepTYPE *do_step;
    fmi3EnterEventModeTYPE *enter_event_mode;
    fmi3UpdateDiscreteStatesTYPE *update_discrete_states;
    fmi3GetFMUStateTYPE *get_state;
    fmi3SetFMUStateTYPE *set_state;
    fmi3FreeFMUStateTYPE *free_state;
    fmi3SerializedFMUStateSizeTYPE *state_size;
    fmi3SerializeFMUStateTYPE *serialize;
    fmi3DeserializeFMUStateTYPE *deserialize;
} fmu;

/* dlopen binaries/x86_64-linux/ID.so of the unpacked FMU in dir and look up its functions (exit 2). */
static fmu open_fmu(const char *dir, const char *id) {
    char library[PATH_MAX];
    snprintf(library, sizeof library, "%s/binaries/x86_64-linux/%s.so", dir, id);
    fmu f;
    f.lib = dlopen(library, RTLD_NOW | RTLD_LOCAL);
    if (!f.lib) {
        fprintf(stderr, "cannot load %s: %s\n", library, dlerror());
        exit(2);
    }
    f.instantiate = symbol(f.lib, "fmi3InstantiateCoSimulation");
    f.enter = symbol(f.lib, "fmi3EnterInitializationMode");
    f.exit_init = symbol(f.lib, "fmi3ExitInitializationMode");
    f.terminate = symbol(f.lib, "fmi3Terminate");
    f.reset = symbol(f.lib, "fmi3Reset");
    f.free_instance = symbol(f.lib, "fmi3FreeInstance");
    f.set_float64 = symbol(f.lib, "fmi3SetFloat64");
    f.get_float64 = symbol(f.lib, "fmi3GetFloat64");
    f.get_float32 = symbol(f.lib, "fmi3GetFloat32");
    f.set_int32 = symbol(f.lib, "fmi3SetInt32");
    f.get_int32 = symbol(f.lib, "fmi3GetInt32");
    f.set_boolean = symbol(f.lib, "fmi3SetBoolean");
    f.get_boolean = symbol(f.lib, "fmi3GetBoolean");
    f.set_string = symbol(f.lib, "fmi3SetString");
    f.get_string = symbol(f.lib, "fmi3GetString");
    f.do_step = symbol(f.lib, "fmi3DoStep");
    f.enter_event_mode = symbol(f.lib, "fmi3EnterEventMode");
    f.update_discrete_states = symbol(f.lib, "fmi3UpdateDiscreteStates");
    f.get_state = symbol(f.lib, "fmi3GetFMUState");
    f.set_state = symbol(f.lib, "fmi3SetFMUState");
    f.free_state = symbol(f.lib, "fmi3FreeFMUState");
    f.state_size = symbol(f.lib, "fmi3SerializedFMUStateSize");
    f.serialize = symbol(f.lib, "fmi3SerializeFMUState");
    f.deserialize = symbol(f.lib, "fmi3DeserializeFMUState");
    return f;
}

/* n copies of value (malloc'ed). */
static double *filled(size_t n, double value) {
    double *v = malloc((n ? n : 1) * sizeof *v);
    for (size_t i = 0; i < n; i++) v[i] = value;
    return v;
}

/* Run one FMU: argv holds FMU_DIR MODEL_ID TOKEN STEP_SIZE STEPS [VR=VALUE[*N] ...] get [VR:N ...]. */
static int run_fmu(int argc, char **argv) {
    char resources[PATH_MAX + 16];
    snprintf(resources, sizeof resources, "%s/resources/", argv[0]);
    double h = atof(argv[3]);
    int steps = atoi(argv[4]);
    fmu f = open_fmu(argv[0], argv[1]);
    fmi3Instance c = f.instantiate(argv[1], argv[2], resources, fmi3False, fmi3True, fmi3False, fmi3False,
                                   NULL, 0, NULL, logger, NULL);
    if (!c) {
        fprintf(stderr, "fmi3InstantiateCoSimulation returned NULL\n");
        dlclose(f.lib);
        return 3;
    }
    int arg = 5;
    for (; arg < argc && strcmp(argv[arg], "get"); arg++) { /* start values VR=VALUE[*N] */
        fmi3ValueReference vr = (fmi3ValueReference)strtoul(argv[arg], NULL, 10);
        const char *eq = strchr(argv[arg], '=');
        const char *times = strchr(argv[arg], '*');
        size_t n = times ? strtoul(times + 1, NULL, 10) : 1;
        double *values = filled(n, eq ? strtod(eq + 1, NULL) : 0.0);
        check(f.set_float64(c, &vr, 1, values, n), "fmi3SetFloat64");
        free(values);
    }
    check(f.enter(c, fmi3False, 0.0, 0.0, fmi3False, 0.0), "fmi3EnterInitializationMode");
    check(f.exit_init(c), "fmi3ExitInitializationMode");
    for (int i = 0; i < steps; i++) {
        fmi3Boolean event, terminate, early;
        fmi3Float64 reached;
        check(f.do_step(c, i * h, h, fmi3True, &event, &terminate, &early, &reached), "fmi3DoStep");
    }
    for (arg++; arg < argc; arg++) { /* outputs VR:N after "get" */
        fmi3ValueReference vr = (fmi3ValueReference)strtoul(argv[arg], NULL, 10);
        const char *colon = strchr(argv[arg], ':');
        size_t n = colon ? strtoul(colon + 1, NULL, 10) : 1;
        double *values = filled(n, 0.0);
        check(f.get_float64(c, &vr, 1, values, n), "fmi3GetFloat64");
        printf("%u", vr);
        for (size_t i = 0; i < n; i++) printf(" %.17g", values[i]);
        printf("\n");
        free(values);
    }
    check(f.terminate(c), "fmi3Terminate");
    f.free_instance(c);
    dlclose(f.lib);
    return 0;
}

/* Script mode: logger lines on stdout, in order with the calls. */
static void script_logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                          fmi3String message) {
    (void)env, (void)category;
    printf("log %d ", status);
    for (const char *p = message ? message : ""; *p; p++) putchar(*p == '\n' || *p == '\r' ? ' ' : *p);
    putchar('\n');
    fflush(stdout);
}

static void report(const char *call, fmi3Status status) {
    printf("= %s %d\n", call, status);
    fflush(stdout);
}

/* The resident set size of this process in KiB (VmRSS of /proc/self/status), -1 if unknown. */
static long rss_kib(void) {
    char line[256];
    long kib = -1;
    FILE *f = fopen("/proc/self/status", "r");
    if (!f) return -1;
    while (fgets(line, sizeof line, f))
        if (!strncmp(line, "VmRSS:", 6)) kib = strtol(line + 6, NULL, 10);
    fclose(f);
    return kib;
}

/* Run the call script on stdin against one FMU (see the top). */
static int run_script(const char *dir, const char *id) {
    char resources[PATH_MAX + 16], line[8192];
    snprintf(resources, sizeof resources, "%s/resources/", dir);
    fmu f = open_fmu(dir, id);
    fmi3Instance c = NULL;
    fmi3FMUState state = NULL;
    fmi3Byte *bytes = NULL;
    size_t n_bytes = 0;
    double now = 0.0;
    while (fgets(line, sizeof line, stdin)) {
        char call[64] = "", a[4096] = "", b[4096] = "", d[4096] = "";
        int n = sscanf(line, "%63s %4095s %4095s %4095s", call, a, b, d);
        if (n <= 0) continue;
        fmi3ValueReference vr = (fmi3ValueReference)strtoul(a, NULL, 10);
        size_t count = strtoul(b, NULL, 10);
        fmi3Status s;
        if (!strcmp(call, "instantiate")) {
            c = f.instantiate(id, strcmp(a, "NULL") ? a : NULL, resources, fmi3False, fmi3False, fmi3False,
                              fmi3False, NULL, 0, NULL, script_logger, NULL);
            report(call, c ? fmi3OK : fmi3Error);
            continue;
        } else if (!strcmp(call, "freeKeep")) { /* free, keep the handle: the next calls use a freed instance */
            f.free_instance(c);
            state = NULL; /* freed with the instance: only the instance handle is kept */
            report(call, fmi3OK);
            continue;
        } else if (!strcmp(call, "free")) {
            f.free_instance(c);
            c = NULL;
            state = NULL; /* freed with the instance */
            report(call, fmi3OK);
            continue;
        } else if (!strcmp(call, "rss")) {
            printf("= rss 0 %ld\n", rss_kib());
            fflush(stdout);
            continue;
        } else if (!strcmp(call, "enter")) {
            now = strtod(a, NULL);
            s = f.enter(c, fmi3False, 0.0, now, fmi3False, 0.0);
        } else if (!strcmp(call, "exit")) s = f.exit_init(c);
        else if (!strcmp(call, "terminate")) s = f.terminate(c);
        else if (!strcmp(call, "reset")) s = f.reset(c);
        else if (!strcmp(call, "enterEventMode")) s = f.enter_event_mode(c);
        else if (!strcmp(call, "updateDiscreteStates")) {
            fmi3Boolean again, terminate, nominals, values, defined;
            fmi3Float64 next;
            s = f.update_discrete_states(c, &again, &terminate, &nominals, &values, &defined, &next);
        } else if (!strcmp(call, "step")) {
            double h = strtod(b, NULL), t = strcmp(a, "now") ? strtod(a, NULL) : now;
            fmi3Boolean event = fmi3True, terminate = fmi3True, early = fmi3True; /* the FMU must set them */
            fmi3Float64 reached = -1.0;
            s = f.do_step(c, t, h, fmi3True, &event, &terminate, &early, &reached);
            if (s <= fmi3Warning) now += h;
            printf("= %s %d %.17g %d %d %d\n", call, s, reached, event, terminate, early);
            fflush(stdout);
            continue;
        } else if (!strcmp(call, "setFloat64")) {
            double *v = filled(count, strtod(d, NULL));
            s = f.set_float64(c, &vr, 1, v, count);
            free(v);
        } else if (!strcmp(call, "getFloat64") || !strcmp(call, "getFloat32")) {
            double *v = filled(count, 0.0);
            float *v32 = calloc(count ? count : 1, sizeof *v32);
            s = call[8] == '6' ? f.get_float64(c, &vr, 1, v, count) : f.get_float32(c, &vr, 1, v32, count);
            printf("= %s %d", call, s);
            for (size_t i = 0; i < count; i++) printf(" %.17g", call[8] == '6' ? v[i] : v32[i]);
            printf("\n");
            fflush(stdout);
            free(v);
            free(v32);
            continue;
        } else if (!strcmp(call, "setInt32")) {
            fmi3Int32 v = (fmi3Int32)strtol(b, NULL, 10);
            s = f.set_int32(c, &vr, 1, &v, 1);
        } else if (!strcmp(call, "setBoolean")) {
            fmi3Boolean v = strtol(b, NULL, 10) != 0;
            s = f.set_boolean(c, &vr, 1, &v, 1);
        } else if (!strcmp(call, "setString")) {
            fmi3String v = strcmp(b, "NULL") ? b : NULL;
            s = f.set_string(c, &vr, 1, &v, 1);
        } else if (!strcmp(call, "getInt32") || !strcmp(call, "getBoolean")) {
            fmi3Int32 v = 0;
            fmi3Boolean flag = fmi3False;
            s = call[3] == 'I' ? f.get_int32(c, &vr, 1, &v, 1) : f.get_boolean(c, &vr, 1, &flag, 1);
            printf("= %s %d %d\n", call, s, call[3] == 'I' ? (int)v : (int)flag);
            fflush(stdout);
            continue;
        } else if (!strcmp(call, "getString")) {
            fmi3String v = NULL;
            s = f.get_string(c, &vr, 1, &v, 1);
            printf("= %s %d %s\n", call, s, v ? v : "NULL");
            fflush(stdout);
            continue;
        } else if (!strcmp(call, "getState")) s = f.get_state(c, &state);
        else if (!strcmp(call, "setState")) s = f.set_state(c, state);
        else if (!strcmp(call, "freeState")) s = f.free_state(c, &state);
        else if (!strcmp(call, "serialize")) {
            s = f.state_size(c, state, &n_bytes);
            if (s <= fmi3Warning) {
                free(bytes);
                bytes = malloc(n_bytes ? n_bytes : 1);
                s = f.serialize(c, state, bytes, n_bytes);
            }
        } else if (!strcmp(call, "deserialize")) s = f.deserialize(c, bytes, bytes ? n_bytes : 0, &state);
        else if (!strcmp(call, "deserializeText")) s = f.deserialize(c, (const fmi3Byte *)a, strlen(a), &state);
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
            fprintf(stderr, "usage: %s FMU_DIR MODEL_ID TOKEN STEP_SIZE STEPS [VR=VALUE[*N] ...] get [VR:N ...] "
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
