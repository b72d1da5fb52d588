/* What both native loaders (fmi2_loader.c, fmi3_loader.c) share besides starting Python
 * (python_embedding.h): loading the FMI library once, the set of live instances, the check of the
 * token given to Instantiate, and cutting a message at a UTF-8 character boundary.
 *
 * Loading: the Python library's own binary (pythonfmu's or pythonfmu3's, kept next to the loader)
 * is opened RTLD_LOCAL (both load into one process) and RTLD_NODELETE (extension modules are bound
 * to libpython, and the exit function below lives in it). pythonfmu 0.7.0 and pythonfmu3 0.3.4
 * release their global std::shared_ptr<PyState> twice at process exit (an __attribute__((destructor))
 * assigns nullptr after the C++ static destructor released it: heap corruption, glibc aborts later);
 * the loader registers the library's finalizePythonInterpreter() with atexit, so the state is
 * released once, before the static destructor runs.
 *
 * Live instances: FMI says nothing of a call with a freed instance (undefined behaviour for the
 * host), but pythonfmu and pythonfmu3 then work on freed memory (SIGSEGV, "double free or
 * corruption"). The loader owns every instance it hands out, so it keeps them in a set: a call with
 * an instance that is not in it (freed, or never returned by the loader) is refused with a message
 * on stderr (the host's logger belonged to the freed instance: FMI lets a host release it with the
 * instance) and touches nothing. A freed address that the allocator later hands out for a new
 * instance is that new instance again, which no loader can tell apart.
 */
#ifndef BALLSCREW_LOADER_COMMON_H
#define BALLSCREW_LOADER_COMMON_H

#include "python_embedding.h" /* fail(), own_folder() */

#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Open the FMI library `name` (e.g. libpythonfmu-export.so) in `folder` and register its
 * finalizePythonInterpreter with atexit (see the top); `file` (PATH_MAX + 32) gets its path. NULL
 * (with fail()) if it cannot. */
static void *open_fmi_library(const char *folder, const char *name, const char *library, char *file) {
    snprintf(file, PATH_MAX + 32, "%s/%s", folder, name);
    void *lib = dlopen(file, RTLD_NOW | RTLD_LOCAL | RTLD_NODELETE);
    if (!lib) {
        fail("cannot load %s's library %s: %s", library, file, dlerror());
        return NULL;
    }
    void (*release_state)(void) = (void (*)(void))dlsym(lib, "finalizePythonInterpreter");
    if (!release_state || atexit(release_state)) {
        fail("%s lacks finalizePythonInterpreter (not the %s this loader was written for?)", file, library);
        return NULL;
    }
    return lib;
}

/* Run steps(folder of this library) once per process (thread safe); 0 when it succeeded, else -1
 * (each later call too; `error` holds the reason). */
static int load_once(int (*steps)(const char *folder)) {
    static pthread_mutex_t load_mutex = PTHREAD_MUTEX_INITIALIZER;
    static int load_state; /* 0: not tried, 1: loaded, -1: failed */
    pthread_mutex_lock(&load_mutex);
    if (!load_state) {
        char folder[PATH_MAX];
        load_state = own_folder(folder) || steps(folder) ? -1 : 1;
    }
    pthread_mutex_unlock(&load_mutex);
    return load_state == 1 ? 0 : -1;
}


static pthread_mutex_t live_mutex = PTHREAD_MUTEX_INITIALIZER;
static void **live_instances; /* the instances handed out and not freed, in no order */
static size_t n_live, live_capacity;

/* Add w to the live set; 0 on success, -1 out of memory. */
static int live_add(void *w) {
    int failed = 0;
    pthread_mutex_lock(&live_mutex);
    if (n_live == live_capacity) {
        size_t capacity = live_capacity ? 2 * live_capacity : 16;
        void **grown = realloc(live_instances, capacity * sizeof *grown);
        if (grown) {
            live_instances = grown;
            live_capacity = capacity;
        } else {
            failed = -1;
        }
    }
    if (!failed) live_instances[n_live++] = w;
    pthread_mutex_unlock(&live_mutex);
    return failed;
}

/* 1 if c is live (and, with remove, no longer: fmiFreeInstance), else 0. */
static int live_check(const void *c, int remove) {
    int found = 0;
    pthread_mutex_lock(&live_mutex);
    for (size_t i = 0; i < n_live; i++) {
        if (live_instances[i] != c) continue;
        found = 1;
        if (remove) live_instances[i] = live_instances[--n_live];
        break;
    }
    pthread_mutex_unlock(&live_mutex);
    return found;
}

/* 1 if c is a live instance; else the message on stderr and 0 (a NULL instance: 0, no message). */
static int live_or_refuse(const void *c, const char *function) {
    if (!c) return 0;
    if (live_check(c, 0)) return 1;
    fprintf(stderr, "%s refused: the instance %p is not a live instance of this FMU (freed by FreeInstance, or "
            "never returned by Instantiate); nothing was done\n", function, c);
    fflush(stderr);
    return 0;
}

/* The length of the longest prefix of s of at most max bytes that ends at a UTF-8 character
 * boundary (a cut never leaves half a character: hosts such as FMPy decode messages strictly). */
static size_t utf8_prefix(const char *s, size_t max) {
    size_t n = strnlen(s, max + 1);
    if (n <= max) return n;
    n = max;
    while (n > 0 && ((unsigned char)s[n] & 0xC0) == 0x80) n--; /* s[n] continues a character */
    return n;
}

/* The message for a token given to Instantiate (`given`, maybe NULL) that is not the FMU's
 * (`expected`, read from `file`): `what` names it (GUID, instantiationToken). */
static void token_mismatch(char *out, size_t size, const char *function, const char *what, const char *given,
                           const char *expected, const char *file) {
    snprintf(out, size, "%s: the %s %s%.*s%s does not match this FMU's %s \"%s\" (%s); allowed: the %s of the "
             "modelDescription.xml of the unpacked FMU (an FMU of another build?)", function, what,
             given ? "\"" : "", given ? (int)utf8_prefix(given, 256) : 4, given ? given : "NULL", given ? "\"" : "",
             what, expected, file, what);
}

#endif
