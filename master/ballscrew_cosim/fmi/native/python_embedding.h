/* Python in a host that is not Python: what the FMI 2 and FMI 3 loaders share (static functions,
 * one copy per loader library; included by fmi2_loader.c and fmi3_loader.c).
 *
 * load_python(folder) makes the Python C API available in the process once: unless Python is
 * already there (a Python host, or an FMU loaded before), it opens libpython RTLD_GLOBAL (its
 * symbols must be global: pythonfmu and every Python extension module resolve them from there),
 * initialises the interpreter isolated from the host's environment variables, in UTF-8 mode, with
 * the home and module search path of the Python environment the FMU was built in
 * (resources/python_environment.txt, or the file named by BALLSCREW_FMU_PYTHON_ENV), and releases
 * the GIL so that pythonfmu's PyGILState_Ensure works from any thread. Python is never finalised
 * (finalising at exit would run Python code while the numerical libraries tear down) and libpython
 * is never unloaded (RTLD_NODELETE). A failure is recorded with fail() in `error` (-1 returned).
 */
#ifndef BALLSCREW_PYTHON_EMBEDDING_H
#define BALLSCREW_PYTHON_EMBEDDING_H

#include <Python.h> /* types only (PyConfig, PyStatus): the functions are looked up with dlsym */
#include <dlfcn.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define ENVIRONMENT_FILE "python_environment.txt"
#define ENVIRONMENT_VARIABLE "BALLSCREW_FMU_PYTHON_ENV"
#define MAX_PATHS 64

static char error[2 * PATH_MAX + 512]; /* why loading failed (fail()) */

/* Record why loading failed; returns -1. */
static int fail(const char *format, ...) {
    va_list ap;
    va_start(ap, format);
    vsnprintf(error, sizeof error, format, ap);
    va_end(ap);
    return -1;
}

/* The folder of this library (binaries/<platform> of the unpacked FMU), from dladdr; out: PATH_MAX. */
static int own_folder(char *out) {
    Dl_info info;
    if (!dladdr((void *)own_folder, &info) || !info.dli_fname || !realpath(info.dli_fname, out))
        return fail("cannot determine the location of this FMU's binary (dladdr)");
    *strrchr(out, '/') = '\0';
    return 0;
}

/* The first line of resources/<name> (written by the build) into out; `file` (PATH_MAX + 32) gets
 * the file's path; `what` says what the line is, for the message. */
static int read_first_line(const char *folder, const char *name, char *out, size_t size, char *file,
                           const char *what) {
    char given[PATH_MAX + 32];
    snprintf(given, sizeof given, "%s/../../resources/%s", folder, name);
    if (!realpath(given, file)) snprintf(file, PATH_MAX + 32, "%s", given);
    FILE *f = fopen(file, "r");
    if (!f) return fail("cannot read %s (%s)", file, what);
    char *got = fgets(out, (int)size, f);
    fclose(f);
    if (got) out[strcspn(out, "\r\n")] = '\0';
    if (!got || !out[0]) return fail("%s is empty (it should hold %s)", file, what);
    return 0;
}

/* The Python environment file: libpython, home (sys.base_prefix), executable, module search path. */
typedef struct {
    char libpython[PATH_MAX], home[PATH_MAX], executable[PATH_MAX];
    char path[MAX_PATHS][PATH_MAX];
    int n_path;
} python_environment;

/* Copy a key=value entry into the environment; unknown keys are ignored (forward compatible). */
static int set_entry(python_environment *env, const char *key, const char *value) {
    if (!strcmp(key, "libpython")) snprintf(env->libpython, PATH_MAX, "%s", value);
    else if (!strcmp(key, "home")) snprintf(env->home, PATH_MAX, "%s", value);
    else if (!strcmp(key, "executable")) snprintf(env->executable, PATH_MAX, "%s", value);
    else if (!strcmp(key, "path") && env->n_path == MAX_PATHS)
        return fail("more than %d path= entries", MAX_PATHS);
    else if (!strcmp(key, "path")) snprintf(env->path[env->n_path++], PATH_MAX, "%s", value);
    return 0;
}

/* Read a python_environment.txt file: lines key=value, '#' comments. */
static int read_environment(const char *file, python_environment *env) {
    FILE *f = fopen(file, "r");
    if (!f)
        return fail("cannot read the Python environment file %s (set %s to the environment file of "
                    "a Python environment with the FMU's dependencies)", file, ENVIRONMENT_VARIABLE);
    char line[PATH_MAX + 32];
    int failed = 0;
    while (!failed && fgets(line, sizeof line, f)) {
        line[strcspn(line, "\r\n")] = '\0';
        char *eq = strchr(line, '=');
        if (line[0] == '#' || !eq) continue;
        *eq = '\0';
        failed = set_entry(env, line, eq + 1);
    }
    fclose(f);
    if (failed) return -1;
    if (!env->libpython[0] || !env->home[0] || !env->executable[0] || !env->n_path)
        return fail("the Python environment file %s lacks libpython=, home=, executable= or path= "
                    "entries (%s)", file, ENVIRONMENT_VARIABLE);
    return 0;
}

/* Which environment file: $BALLSCREW_FMU_PYTHON_ENV, else resources/python_environment.txt. */
static void environment_file(const char *folder, char *out, size_t size) {
    const char *override = getenv(ENVIRONMENT_VARIABLE);
    if (override && override[0]) snprintf(out, size, "%s", override);
    else snprintf(out, size, "%s/../../resources/%s", folder, ENVIRONMENT_FILE);
}

/* The Python C API functions used to start Python, looked up in libpython (names in
 * resolve_python_api). */
typedef struct {
    const char *(*GetVersion)(void);
    int (*IsInitialized)(void);
    void (*PreConfigInit)(PyPreConfig *);
    PyStatus (*PreInitialize)(const PyPreConfig *);
    void (*ConfigInit)(PyConfig *);
    PyStatus (*ConfigSetString)(PyConfig *, wchar_t **, const char *);
    PyStatus (*ListAppend)(PyWideStringList *, const wchar_t *);
    wchar_t *(*DecodeLocale)(const char *, size_t *);
    void (*RawFree)(void *);
    PyStatus (*InitializeFromConfig)(const PyConfig *);
    int (*StatusException)(PyStatus);
    void (*ConfigClear)(PyConfig *);
    PyThreadState *(*SaveThread)(void);
} python_api;

/* Look up the functions of python_api in the library handle. */
static int resolve_python_api(void *lib, const char *file, python_api *api) {
    const char *names[] = {"Py_GetVersion", "Py_IsInitialized", "PyPreConfig_InitIsolatedConfig",
                           "Py_PreInitialize", "PyConfig_InitIsolatedConfig",
                           "PyConfig_SetBytesString", "PyWideStringList_Append", "Py_DecodeLocale",
                           "PyMem_RawFree", "Py_InitializeFromConfig", "PyStatus_Exception",
                           "PyConfig_Clear", "PyEval_SaveThread"};
    void **slots = (void **)api; /* the fields, in the order of names */
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        if (!(slots[i] = dlsym(lib, names[i])))
            return fail("%s is not a Python library: no symbol %s", file, names[i]);
    return 0;
}

/* Fill a PyConfig from the environment file: isolated from the host's environment variables, with
 * the build environment's home, executable (so that site.py finds its pyvenv.cfg) and sys.path.
 * UTF-8 mode as in a python started in the C locale: the host's locale must not change how files
 * are decoded. */
static int fill_config(const python_api *api, const python_environment *env, PyConfig *config) {
    PyPreConfig preconfig;
    api->PreConfigInit(&preconfig);
    preconfig.utf8_mode = 1;
    PyStatus status = api->PreInitialize(&preconfig);
    api->ConfigInit(config);
    if (api->StatusException(status))
        return fail("pre-initialising Python failed: %s", status.err_msg ? status.err_msg : "unknown error");
    status = api->ConfigSetString(config, &config->home, env->home);
    if (!api->StatusException(status))
        status = api->ConfigSetString(config, &config->executable, env->executable);
    for (int i = 0; i < env->n_path && !api->StatusException(status); i++) {
        wchar_t *entry = api->DecodeLocale(env->path[i], NULL);
        if (!entry) return fail("cannot decode the path entry %s", env->path[i]);
        status = api->ListAppend(&config->module_search_paths, entry);
        api->RawFree(entry);
    }
    config->module_search_paths_set = 1;
    if (api->StatusException(status))
        return fail("configuring Python failed: %s", status.err_msg ? status.err_msg : "unknown error");
    return 0;
}

/* Initialise the interpreter of libpython (if nobody did), then release the GIL for good. */
static int initialise_python(const python_api *api, const python_environment *env, const char *file) {
    if (api->IsInitialized()) return 0;
    char landmark[PATH_MAX + 32];
    snprintf(landmark, sizeof landmark, "%s/lib/python%d.%d/os.py", env->home, PY_MAJOR_VERSION,
             PY_MINOR_VERSION);
    if (access(landmark, R_OK))
        return fail("Python's standard library is missing: no %s (home= in %s; set %s to the "
                    "environment file of a Python %d.%d environment)", landmark, file,
                    ENVIRONMENT_VARIABLE, PY_MAJOR_VERSION, PY_MINOR_VERSION);
    PyConfig config;
    if (fill_config(api, env, &config)) {
        api->ConfigClear(&config);
        return -1;
    }
    PyStatus status = api->InitializeFromConfig(&config);
    api->ConfigClear(&config);
    if (api->StatusException(status))
        return fail("initialising Python from %s failed: %s", file,
                    status.err_msg ? status.err_msg : "unknown error");
    api->SaveThread(); /* the thread state is never restored: Python is never finalised */
    return 0;
}

/* Make the Python C API available in the process: libpython global, interpreter initialised. */
static int load_python(const char *folder) {
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized")) return 0; /* a Python host, or loaded before */
    char file[PATH_MAX + 64];
    static python_environment env; /* large: not on a host thread's stack; load() runs once */
    environment_file(folder, file, sizeof file);
    if (read_environment(file, &env)) return -1;
    void *lib = dlopen(env.libpython, RTLD_NOW | RTLD_GLOBAL | RTLD_NODELETE);
    if (!lib)
        return fail("cannot load libpython %s (libpython= in %s; set %s to another environment "
                    "file): %s", env.libpython, file, ENVIRONMENT_VARIABLE, dlerror());
    python_api api;
    if (resolve_python_api(lib, env.libpython, &api)) return -1;
    char expected[16];
    snprintf(expected, sizeof expected, "%d.%d.", PY_MAJOR_VERSION, PY_MINOR_VERSION);
    if (strncmp(api.GetVersion(), expected, strlen(expected)))
        return fail("%s is Python %.8s, this FMU needs Python %d.%d (set %s)", env.libpython,
                    api.GetVersion(), PY_MAJOR_VERSION, PY_MINOR_VERSION, ENVIRONMENT_VARIABLE);
    return initialise_python(&api, &env, file);
}

#endif
