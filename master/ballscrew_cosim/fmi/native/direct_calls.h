/* Direct Real reads and writes (static functions, one copy per loader; included by fmi2_loader.c and
 * fmi3_loader.c after python_embedding.h).
 *
 * fmi2GetReal / fmi2SetReal and fmi3GetFloat64 / fmi3SetFloat64 carry every coupling value of an
 * exchange (the mechanical FMU's 727 inputs, the thermal FMU's 750 outputs). pythonfmu(3)'s C++
 * makes of each call a Python list of one float per value (and pythonfmu one int per value
 * reference), each with Py_BuildValue: about 0.1 us a value, 80 of the 100 us of the mechanical
 * FMU's inputs in FMI 3.0. The loader passes a valid call to the slave's direct_get_real /
 * direct_set_real (ballscrew_slave.native_calls) instead, with the host's two arrays as memoryviews
 * (valid for the call only; released after it). Only calls the slave takes: for any other (one it
 * would refuse, or an exception) it returns DIRECT_NOT_DONE with nothing logged and nothing
 * changed, and the loader makes the call through pythonfmu(3) as before, which refuses it with its
 * message. A direct call that logged (e.g. a failed solve) returns DIRECT_DONE_LOGGED: the loader
 * reads the refusal variable through pythonfmu(3), which passes the messages on.
 *
 * The slave is the one the entry module's take_created_slave() returns right after pythonfmu(3)
 * made it on this thread. Without it (an older entry module, a missing Python function, an
 * exception) the instance stays on pythonfmu(3)'s path: a direct call is never required.
 */
#ifndef BALLSCREW_DIRECT_CALLS_H
#define BALLSCREW_DIRECT_CALLS_H

#include <Python.h> /* types only: the functions are looked up with dlsym */
#include <dlfcn.h>
#include <stdint.h>

/* What the slave's direct methods return: -D defines from ballscrew_slave.native_calls (compile_loader). */
#if !defined(DIRECT_NOT_DONE) || !defined(DIRECT_DONE) || !defined(DIRECT_DONE_LOGGED)
#error "compile with -DDIRECT_NOT_DONE=<n> -DDIRECT_DONE=<n> -DDIRECT_DONE_LOGGED=<n> (ballscrew_slave.native_calls)"
#endif

typedef struct {
    PyGILState_STATE (*GILStateEnsure)(void);
    void (*GILStateRelease)(PyGILState_STATE);
    PyObject *(*ImportModule)(const char *);
    PyObject *(*GetAttrString)(PyObject *, const char *);
    PyObject *(*CallFunctionObjArgs)(PyObject *, ...);
    PyObject *(*MemoryViewFromMemory)(char *, Py_ssize_t, int);
    long (*LongAsLong)(PyObject *);
    void (*ErrClear)(void);
    void (*DecRef)(PyObject *);
    PyObject *none;
} direct_api;
static direct_api direct_py;
static int direct_ready; /* the functions were found (resolve_direct_api) */

/* Look up direct_api once Python is in the process; missing functions only switch direct calls off. */
static void resolve_direct_api(void) {
    const char *names[] = {"PyGILState_Ensure", "PyGILState_Release", "PyImport_ImportModule",
                           "PyObject_GetAttrString", "PyObject_CallFunctionObjArgs",
                           "PyMemoryView_FromMemory", "PyLong_AsLong", "PyErr_Clear", "Py_DecRef",
                           "_Py_NoneStruct"};
    void **slots = (void **)&direct_py; /* the fields, in the order of names */
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        if (!(slots[i] = dlsym(RTLD_DEFAULT, names[i]))) return;
    direct_ready = 1;
}

/* One instance's direct calls: the slave's bound methods (NULL: none). */
typedef struct {
    PyObject *get, *set;
} direct_calls;

/* Take the slave pythonfmu(3) just made on this thread from the entry module `module`. */
static void direct_attach(direct_calls *d, const char *module) {
    d->get = d->set = NULL;
    if (!direct_ready) return;
    PyGILState_STATE gil = direct_py.GILStateEnsure();
    PyObject *entry = direct_py.ImportModule(module); /* imported already: from sys.modules */
    PyObject *take = entry ? direct_py.GetAttrString(entry, "take_created_slave") : NULL;
    PyObject *slave = take ? direct_py.CallFunctionObjArgs(take, NULL) : NULL;
    if (slave && slave != direct_py.none) {
        d->get = direct_py.GetAttrString(slave, "direct_get_real");
        d->set = d->get ? direct_py.GetAttrString(slave, "direct_set_real") : NULL;
        if (!d->set) {
            direct_py.DecRef(d->get);
            d->get = NULL;
        }
    }
    direct_py.DecRef(slave);
    direct_py.DecRef(take);
    direct_py.DecRef(entry);
    direct_py.ErrClear();
    direct_py.GILStateRelease(gil);
}

/* Drop the slave's methods; `leak`: pythonfmu(3) lost the slave to an exception (it releases it
 * once too often), so the loader's references are kept rather than released. */
static void direct_detach(direct_calls *d, int leak) {
    if (d->get && !leak) {
        PyGILState_STATE gil = direct_py.GILStateEnsure();
        direct_py.DecRef(d->get);
        direct_py.DecRef(d->set);
        direct_py.GILStateRelease(gil);
    }
    d->get = d->set = NULL;
}

/* Release a memoryview over the host's memory: 0 if something still holds a view of it. */
static int release_view(PyObject *view) {
    if (!view) return 1;
    PyObject *release = direct_py.GetAttrString(view, "release");
    PyObject *done = release ? direct_py.CallFunctionObjArgs(release, NULL) : NULL;
    direct_py.DecRef(done);
    direct_py.DecRef(release);
    direct_py.DecRef(view);
    direct_py.ErrClear();
    return done != NULL;
}

/* `method` (d->get or d->set) with the nvr value references and n doubles of the call: what it
 * returned (DIRECT_NOT_DONE for an exception or no direct calls). */
static long direct_call(direct_calls *d, PyObject *method, const uint32_t *vr, size_t nvr, const double *values,
                        size_t n, int writable) {
    if (!method) return DIRECT_NOT_DONE;
    PyGILState_STATE gil = direct_py.GILStateEnsure();
    PyObject *refs = direct_py.MemoryViewFromMemory((char *)vr, (Py_ssize_t)(nvr * sizeof *vr), PyBUF_READ);
    PyObject *data = direct_py.MemoryViewFromMemory((char *)values, (Py_ssize_t)(n * sizeof *values),
                                                    writable ? PyBUF_WRITE : PyBUF_READ);
    PyObject *result = refs && data ? direct_py.CallFunctionObjArgs(method, refs, data, NULL) : NULL;
    long done = result ? direct_py.LongAsLong(result) : DIRECT_NOT_DONE;
    direct_py.DecRef(result);
    direct_py.ErrClear();
    int released = release_view(refs);
    released = release_view(data) && released;
    if (!released) { /* a view of the host's memory outlived the call: never again for this instance */
        direct_py.DecRef(d->get);
        direct_py.DecRef(d->set);
        d->get = d->set = NULL;
    }
    direct_py.GILStateRelease(gil);
    return done == DIRECT_DONE || done == DIRECT_DONE_LOGGED ? done : DIRECT_NOT_DONE;
}

#endif
