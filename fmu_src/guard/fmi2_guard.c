/* RoboFish FMI 2.0 guard: the binary a host loads, in front of pythonfmu's export layer.
 *
 * pythonfmu 0.7.0 turns every Python exception into fmi2Fatal and then frees the Python
 * instance it still uses (a later fmi2FreeInstance crashes the host), forwards log
 * messages only when debug logging is on, and checks no call sequence. This layer,
 * compiled per FMU at build time (orchestrator/building.py) and placed where the host
 * looks for the FMU's binary, forwards every call to pythonfmu's library (renamed
 * <modelIdentifier>_pythonfmu beside it) and adds what FMI 2.0 asks of a slave:
 *
 * - status: a call returns the worst of pythonfmu's status and of the statuses the
 *   Python code logged during it, so the FMU reports a user error as fmi2Error by logging
 *   it (robofish_fmi: Errors) without raising; messages of status warning and above
 *   always reach the host, others when the host turned logging on (and the category is
 *   one it asked for); a '%' in a message is doubled (the host's logger formats it);
 * - the state machine of FMI 2.0 section 4.3.1 (co-simulation): a call in a state that
 *   does not allow it, a communication step that is not a positive finite number, a
 *   wrong GUID or FMU type at instantiation: fmi2Error (NULL at instantiation) and one
 *   log line naming the instance, the call and the rule;
 * - after fmi2Error only getters, fmi2SetFMUstate, fmi2Reset and fmi2FreeInstance are
 *   accepted; after fmi2Fatal only fmi2FreeInstance, which then leaves pythonfmu's
 *   instance alone (freeing it again would crash the host);
 * - Real values without Python: the FMU's Python object keeps its Real variables in one
 *   array (fmu_src/robofish_reals.py) whose address it gives the guard while pythonfmu
 *   makes it; fmi2GetReal of Real variables and fmi2SetReal of inputs (of parameters
 *   before initialisation) then copy values in C, and only the rest (a message to give,
 *   another type) goes through pythonfmu: a step costs one Python call, not three;
 * - the step itself: with the arrays the object gives its do_step and its log queue, and
 *   fmi2DoStep calls it directly (`step_directly`: what pythonfmu's doStep does, without
 *   its method looked up by name and its log queue's attributes by built names): True
 *   is fmi2OK, False fmi2Discard, an exception fmi2Fatal with its text, the messages
 *   logged during the step passed on as pythonfmu's; the guard then answers
 *   fmi2GetRealStatus(fmi2LastSuccessfulTime) and fmi2GetBooleanStatus(fmi2Terminated)
 *   as pythonfmu's would (it keeps both for every step, whichever way it went);
 * - FMU states carry the state-machine phase they were taken in, serialized as one
 *   leading byte before pythonfmu's bytes;
 * - pythonfmu's slips in memory (pythonfmu 0.7.0, PySlaveInstance.cpp) are made good:
 *   at process exit its library's destructor (finalizePythonInterpreter) resets the
 *   static shared_ptr to its interpreter state that the C++ exit handlers destroyed just
 *   before, releasing a freed block a second time (the rare 'free(): corrupted unsorted
 *   chunks' after all work was done): the guard runs that reset in an exit handler of its
 *   own, registered after pythonfmu's library was loaded and so run before its
 *   destructors (the guard stays loaded to the end for it). Each fmi2Instantiate puts
 *   the FMU's resources folder at sys.path[0] with a reference too many: the guard
 *   drops that reference, and the entry when the folder is on sys.path already (else
 *   sys.path grows by one entry an instance, for good). It also releases a reference
 *   to the namespace of the entry module (orchestrator.hosts.guard.entry_members) it
 *   never took: the guard gives it back once the module knows it is guarded (its
 *   GUARDED name set by the guard); before, the module's code keeps one in its place.
 *
 * Defines: GUARD_GUID (the modelDescription's guid), GUARD_INNER (file name of
 * pythonfmu's library), GUARD_MODULE (the entry module, resources/slavemodule.txt).
 * Linux and macOS (dlopen).
 */
#define _GNU_SOURCE             /* dladdr */
#include <dlfcn.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* FMI 2.0 types (fmi2TypesPlatform.h, fmi2FunctionTypes.h) */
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
typedef int fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define EXPORT __attribute__((visibility("default")))
#define fmi2True 1

/* The phases of the co-simulation state machine; a bit each, so that a call names the
 * phases it is allowed in as a mask. */
enum { INSTANTIATED = 1, INITIALIZING = 2, STEPPING = 4, TERMINATED = 8, FAILED = 16, DEAD = 32 };
#define ALIVE (INSTANTIATED | INITIALIZING | STEPPING | TERMINATED | FAILED)
#define SETTABLE (INSTANTIATED | INITIALIZING | STEPPING)

/* An instance's Real values, shared with its Python object (fmu_src/robofish_reals.py):
 * one element per value reference, and its kind (REAL_* below). Given by the Python side
 * while pythonfmu makes the object (`take_reals`); count 0 when it did not. */
typedef struct {
    double *values;
    const unsigned char *kinds;
    unsigned long long count;
} Reals;
enum { REAL_OTHER = 0, REAL_PARAMETER = 1, REAL_INPUT = 2, REAL_OUTPUT = 3 };
#define REALS_KEY "_robofish_reals_v2_" GUARD_MODULE     /* robofish_reals.handshake_key */

typedef struct PyObject PyObject;
typedef struct {
    void *inner;                       /* pythonfmu's component */
    Reals reals;                       /* its Real values, where the Python side gave them */
    PyObject *step;                    /* its do_step, and the list its log appends to (owned */
    PyObject *messages;                /* references), where the Python side gave them */
    double last_time;                  /* fmi2LastSuccessfulTime, as pythonfmu keeps it */
    int wants_to_terminate;            /* fmi2Terminated: a step was discarded */
    int inner_alive;                   /* a fatal step of the guard's own: pythonfmu freed nothing */
    int phase;
    int worst;                         /* worst status logged during the current call */
    int logging;                       /* the host turned debug logging on */
    size_t n_categories;
    char **categories;                 /* the host's categories (none: all) */
    char *name;
    fmi2CallbackFunctions host;        /* the host's callbacks */
    fmi2CallbackFunctions mine;        /* given to pythonfmu: our logger, this as environment */
} Guard;

typedef struct {
    void *inner;                       /* pythonfmu's FMU state */
    int phase;
} SavedState;

/* pythonfmu's functions, looked up once */
static struct {
    fmi2Component (*instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String, const fmi2CallbackFunctions *,
                                 fmi2Boolean, fmi2Boolean);
    void (*free_instance)(fmi2Component);
    fmi2Status (*setup_experiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
    fmi2Status (*enter_init)(fmi2Component);
    fmi2Status (*exit_init)(fmi2Component);
    fmi2Status (*terminate)(fmi2Component);
    fmi2Status (*reset)(fmi2Component);
    fmi2Status (*get_real)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
    fmi2Status (*get_integer)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Integer *);
    fmi2Status (*get_boolean)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Boolean *);
    fmi2Status (*get_string)(fmi2Component, const fmi2ValueReference *, size_t, fmi2String *);
    fmi2Status (*set_real)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2Real *);
    fmi2Status (*set_integer)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2Integer *);
    fmi2Status (*set_boolean)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2Boolean *);
    fmi2Status (*set_string)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2String *);
    fmi2Status (*get_state)(fmi2Component, fmi2FMUstate *);
    fmi2Status (*set_state)(fmi2Component, fmi2FMUstate);
    fmi2Status (*free_state)(fmi2Component, fmi2FMUstate *);
    fmi2Status (*state_size)(fmi2Component, fmi2FMUstate, size_t *);
    fmi2Status (*serialize)(fmi2Component, fmi2FMUstate, fmi2Byte *, size_t);
    fmi2Status (*deserialize)(fmi2Component, const fmi2Byte *, size_t, fmi2FMUstate *);
    fmi2Status (*do_step)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
    fmi2Status (*get_status)(fmi2Component, const fmi2StatusKind, fmi2Status *);
    fmi2Status (*get_real_status)(fmi2Component, const fmi2StatusKind, fmi2Real *);
    fmi2Status (*get_integer_status)(fmi2Component, const fmi2StatusKind, fmi2Integer *);
    fmi2Status (*get_boolean_status)(fmi2Component, const fmi2StatusKind, fmi2Boolean *);
    fmi2Status (*get_string_status)(fmi2Component, const fmi2StatusKind, fmi2String *);
} inner;
static void (*finalize_inner)(void);   /* pythonfmu's library destructor's reset of its interpreter state */

/* The CPython functions (stable ABI) the guard repairs pythonfmu's references with and
 * steps the Python object by, found in the process as pythonfmu's own are; opaque objects,
 * sizes and indices Py_ssize_t (pointer-sized: 64 bits on win64, where a long has 32). */
typedef ptrdiff_t py_ssize;
static struct {
    int (*is_initialized)(void);
    int (*gil_ensure)(void);
    void (*gil_release)(int);
    PyObject *(*sys_object)(const char *);
    int (*set_sys_object)(const char *, PyObject *);
    py_ssize (*tuple_size)(PyObject *);
    PyObject *(*tuple_item)(PyObject *, py_ssize);
    void *(*address)(PyObject *);
    unsigned long long (*unsigned_number)(PyObject *);
    PyObject *(*error)(void);
    void (*clear_error)(void);
    PyObject *(*modules)(void);
    PyObject *(*dict_item)(PyObject *, const char *);
    int (*set_dict_item)(PyObject *, const char *, PyObject *);
    PyObject *(*module_dict)(PyObject *);
    PyObject *(*boolean)(long);
    void (*incref)(PyObject *);
    py_ssize (*list_size)(PyObject *);
    PyObject *(*list_item)(PyObject *, py_ssize);
    int (*delete_item)(PyObject *, py_ssize);
    PyObject *(*text)(const char *);
    int (*equal)(PyObject *, PyObject *, int);
    void (*decref)(PyObject *);
    PyObject *(*call)(PyObject *, const char *, ...);
    int (*is_true)(PyObject *);
    PyObject *(*attribute)(PyObject *, const char *);
    long (*long_value)(PyObject *);
    const char *(*utf8)(PyObject *, py_ssize *);
    PyObject *(*str)(PyObject *);
    void (*fetch)(PyObject **, PyObject **, PyObject **);
    int (*set_slice)(PyObject *, py_ssize, py_ssize, PyObject *);
} py;
#define PY_EQ 2
static char load_error[1024];
static pthread_once_t loaded = PTHREAD_ONCE_INIT;

static void *symbol(void *library, const char *name)
{
    void *found = dlsym(library, name);
    if (!found && !load_error[0])
        snprintf(load_error, sizeof load_error, "%s has no %s", library == RTLD_DEFAULT ? "the process" : GUARD_INNER,
                 name);
    return found;
}

/* At exit, before the C++ exit handlers destroy pythonfmu's static state (they were
 * registered before this handler, so they run after it). */
static void release_inner_at_exit(void)
{
    finalize_inner();
}

static void load_inner(void)
{
    Dl_info self;
    char path[4096];
    if (!dladdr((void *)load_inner, &self) || !self.dli_fname) {
        snprintf(load_error, sizeof load_error, "cannot find the guard's own file");
        return;
    }
    snprintf(path, sizeof path, "%s", self.dli_fname);
    char *slash = strrchr(path, '/');
    snprintf(slash ? slash + 1 : path, sizeof path - (slash ? (size_t)(slash + 1 - path) : 0), "%s", GUARD_INNER);
    void *library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!library) {
        snprintf(load_error, sizeof load_error, "cannot load %s: %s", path, dlerror());
        return;
    }
#define LOAD(field, name) *(void **)&inner.field = symbol(library, name)
    LOAD(instantiate, "fmi2Instantiate");
    LOAD(free_instance, "fmi2FreeInstance");
    LOAD(setup_experiment, "fmi2SetupExperiment");
    LOAD(enter_init, "fmi2EnterInitializationMode");
    LOAD(exit_init, "fmi2ExitInitializationMode");
    LOAD(terminate, "fmi2Terminate");
    LOAD(reset, "fmi2Reset");
    LOAD(get_real, "fmi2GetReal");
    LOAD(get_integer, "fmi2GetInteger");
    LOAD(get_boolean, "fmi2GetBoolean");
    LOAD(get_string, "fmi2GetString");
    LOAD(set_real, "fmi2SetReal");
    LOAD(set_integer, "fmi2SetInteger");
    LOAD(set_boolean, "fmi2SetBoolean");
    LOAD(set_string, "fmi2SetString");
    LOAD(get_state, "fmi2GetFMUstate");
    LOAD(set_state, "fmi2SetFMUstate");
    LOAD(free_state, "fmi2FreeFMUstate");
    LOAD(state_size, "fmi2SerializedFMUstateSize");
    LOAD(serialize, "fmi2SerializeFMUstate");
    LOAD(deserialize, "fmi2DeSerializeFMUstate");
    LOAD(do_step, "fmi2DoStep");
    LOAD(get_status, "fmi2GetStatus");
    LOAD(get_real_status, "fmi2GetRealStatus");
    LOAD(get_integer_status, "fmi2GetIntegerStatus");
    LOAD(get_boolean_status, "fmi2GetBooleanStatus");
    LOAD(get_string_status, "fmi2GetStringStatus");
#undef LOAD
#define PY(field, name) *(void **)&py.field = symbol(RTLD_DEFAULT, name)
    PY(is_initialized, "Py_IsInitialized");
    PY(gil_ensure, "PyGILState_Ensure");
    PY(gil_release, "PyGILState_Release");
    PY(sys_object, "PySys_GetObject");
    PY(set_sys_object, "PySys_SetObject");
    PY(tuple_size, "PyTuple_Size");
    PY(tuple_item, "PyTuple_GetItem");
    PY(address, "PyLong_AsVoidPtr");
    PY(unsigned_number, "PyLong_AsUnsignedLongLong");
    PY(error, "PyErr_Occurred");
    PY(clear_error, "PyErr_Clear");
    PY(modules, "PyImport_GetModuleDict");
    PY(dict_item, "PyDict_GetItemString");
    PY(set_dict_item, "PyDict_SetItemString");
    PY(module_dict, "PyModule_GetDict");
    PY(boolean, "PyBool_FromLong");
    PY(incref, "Py_IncRef");
    PY(list_size, "PyList_Size");
    PY(list_item, "PyList_GetItem");
    PY(delete_item, "PySequence_DelItem");
    PY(text, "PyUnicode_FromString");
    PY(equal, "PyObject_RichCompareBool");
    PY(decref, "Py_DecRef");
    PY(call, "PyObject_CallFunction");
    PY(is_true, "PyObject_IsTrue");
    PY(attribute, "PyObject_GetAttrString");
    PY(long_value, "PyLong_AsLong");
    PY(utf8, "PyUnicode_AsUTF8AndSize");
    PY(str, "PyObject_Str");
    PY(fetch, "PyErr_Fetch");
    PY(set_slice, "PyList_SetSlice");
#undef PY
    *(void **)&finalize_inner = dlsym(library, "finalizePythonInterpreter");
    if (finalize_inner && dlopen(self.dli_fname, RTLD_NOW | RTLD_NOLOAD | RTLD_NODELETE))
        atexit(release_inner_at_exit);      /* kept loaded: the handler must not run at a dlclose */
}

/* After pythonfmu's fmi2Instantiate (its PySlaveInstance constructor ran, whatever the
 * outcome): the reference to the entry module's namespace it released given back, or,
 * the first time (the module's code kept one in its place), GUARDED set there; the
 * extra reference to the sys.path[0] it inserted, the resources folder `folder`,
 * dropped, and that entry removed if it is further down too. */
static void repair_instantiation(const char *folder)
{
    if (!py.is_initialized())
        return;
    int gil = py.gil_ensure();
    PyObject *module = py.dict_item(py.modules(), GUARD_MODULE);
    PyObject *names = module ? py.module_dict(module) : NULL;
    if (names && py.dict_item(names, "GUARDED"))
        py.incref(names);
    else if (names) {
        PyObject *yes = py.boolean(1);
        py.set_dict_item(names, "GUARDED", yes);
        py.decref(yes);
    }
    PyObject *path = py.sys_object("path");
    PyObject *entry = folder ? py.text(folder) : NULL;
    py_ssize n = path && entry ? py.list_size(path) : 0;
    if (n > 0 && py.equal(py.list_item(path, 0), entry, PY_EQ) == 1) {
        py.decref(py.list_item(path, 0));
        for (py_ssize i = 1; i < n; i++)
            if (py.equal(py.list_item(path, i), entry, PY_EQ) == 1) {
                py.delete_item(path, 0);
                break;
            }
    }
    if (entry)
        py.decref(entry);
    py.gil_release(gil);
}

/* The Python object's do_step and log queue let go (before pythonfmu frees or remakes it). */
static void drop_step(Guard *g)
{
    if (g->step && py.is_initialized()) {
        int gil = py.gil_ensure();
        py.decref(g->step);
        py.decref(g->messages);
        py.gil_release(gil);
    }
    g->step = g->messages = NULL;
}

/* Around pythonfmu's making of an instance's Python object (fmi2Instantiate, fmi2Reset),
 * under `making` (one instance of this FMU made at a time, so that an answer is its
 * own): before (`asking`), the offer to take its Real values, True under REALS_KEY in
 * sys; after, the Python side's answer there, (values address, kinds address, count,
 * do_step, log queue), taken into g->reals (count 0 without one) and g->step, and the
 * key removed. */
static pthread_mutex_t making = PTHREAD_MUTEX_INITIALIZER;

static void take_reals(Guard *g, int asking)
{
    g->reals.count = 0;
    drop_step(g);
    if (!py.is_initialized())
        return;
    int gil = py.gil_ensure();
    if (asking) {
        PyObject *yes = py.boolean(1);
        py.set_sys_object(REALS_KEY, yes);
        py.decref(yes);
    } else {
        PyObject *answer = py.sys_object(REALS_KEY);
        if (answer && py.tuple_size(answer) == 5) {
            Reals given = {py.address(py.tuple_item(answer, 0)), py.address(py.tuple_item(answer, 1)),
                           py.unsigned_number(py.tuple_item(answer, 2))};
            if (!py.error() && given.values && given.kinds) {
                g->reals = given;
                g->step = py.tuple_item(answer, 3);
                g->messages = py.tuple_item(answer, 4);
                py.incref(g->step);
                py.incref(g->messages);
            }
        }
        py.clear_error();
        py.set_sys_object(REALS_KEY, NULL);
        py.clear_error();
    }
    py.gil_release(gil);
}

/* 1 if the guard serves fmi2SetReal of `vr` itself: the Python side gave the values, and
 * each is an input, or a parameter before initialisation (else the Python way, which
 * accepts or refuses as before). */
static int sets_itself(const Guard *g, const fmi2ValueReference vr[], size_t n)
{
    if (!g->reals.count || (n && !vr))
        return 0;
    int before_init = (g->phase & (INSTANTIATED | INITIALIZING)) != 0;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= g->reals.count)
            return 0;
        int kind = g->reals.kinds[vr[i]];
        if (kind != REAL_INPUT && !(kind == REAL_PARAMETER && before_init))
            return 0;
    }
    return 1;
}

/* 1 if the guard serves fmi2GetReal of `vr` itself: every one a Real variable. */
static int gets_itself(const Guard *g, const fmi2ValueReference vr[], size_t n)
{
    if (!g->reals.count || (n && !vr))
        return 0;
    for (size_t i = 0; i < n; i++)
        if (vr[i] >= g->reals.count || g->reals.kinds[vr[i]] == REAL_OTHER)
            return 0;
    return 1;
}

/* The folder pythonfmu makes of the resource URI: the first "file://" removed, every
 * "%20" a space (fmi2.cpp); NULL if it does not fit. */
static char *resource_folder(const char *uri, char *folder, size_t size)
{
    const char *start = strstr(uri, "file://");
    size_t n = 0;
    for (const char *p = uri; *p; p++) {
        if (p == start) {
            p += 6;
            continue;
        }
        if (n + 1 >= size)
            return NULL;
        if (strncmp(p, "%20", 3) == 0) {
            folder[n++] = ' ';
            p += 2;
        } else
            folder[n++] = *p;
    }
    folder[n] = '\0';
    return folder;
}

static int wanted(const Guard *g, fmi2Status status, fmi2String category)
{
    if (status >= fmi2Warning)
        return 1;
    if (!g->logging)
        return 0;
    for (size_t i = 0; i < g->n_categories; i++)
        if (category && strcmp(category, g->categories[i]) == 0)
            return 1;
    return g->n_categories == 0;
}

/* A message to the host's logger, which takes it as a printf format: a '%' doubled (a
 * host that does not format, such as a Python one, gets the text itself when it has none). */
static void tell(const Guard *g, fmi2String name, fmi2Status status, fmi2String category, const char *message)
{
    char escaped[4096];
    size_t n = 0;
    for (const char *p = message ? message : ""; *p && n + 2 < sizeof escaped; p++) {
        if (*p == '%')
            escaped[n++] = '%';
        escaped[n++] = *p;
    }
    escaped[n] = '\0';
    g->host.logger(g->host.componentEnvironment, name, status, category, escaped);
}

/* pythonfmu's messages: passed on to the host, their status remembered for the call. */
static void relay(fmi2ComponentEnvironment environment, fmi2String name, fmi2Status status, fmi2String category,
                  fmi2String message, ...)
{
    Guard *g = environment;
    if ((int)status > g->worst)
        g->worst = status;
    if (wanted(g, status, category))
        tell(g, name, status, category, message);
}

static void complain(const Guard *g, fmi2Status status, const char *format, ...)
{
    char message[1024];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    tell(g, g->name, status, status == fmi2Fatal   ? "logStatusFatal"
                             : status == fmi2Error ? "logStatusError"
                                                   : "logStatusWarning", message);
}

static const char *phase_name(int phase)
{
    switch (phase) {
    case INSTANTIATED: return "instantiated";
    case INITIALIZING: return "initialization mode";
    case STEPPING: return "stepping";
    case TERMINATED: return "terminated";
    case FAILED: return "error (only getters, fmi2SetFMUstate, fmi2Reset and fmi2FreeInstance are allowed)";
    default: return "fatal (only fmi2FreeInstance is allowed)";
    }
}

/* 1 if `call` may run in the instance's phase, else an error logged and 0. */
static int allowed(Guard *g, int phases, const char *call)
{
    if (g->phase & phases)
        return 1;
    complain(g, fmi2Error, "%s: %s is not allowed in state %s", g->name, call, phase_name(g->phase));
    if (g->phase != DEAD)
        g->phase = FAILED;
    return 0;
}

/* The call's status: the worst of pythonfmu's and of what was logged; the phase follows. */
static fmi2Status settle(Guard *g, fmi2Status status, int next_phase)
{
    if (g->worst > (int)status)
        status = g->worst;
    if (status == fmi2Fatal)
        g->phase = DEAD;
    else if (status == fmi2Error)
        g->phase = FAILED;
    else if (next_phase)
        g->phase = next_phase;
    return status;
}

/* Start a call: 1 if allowed (the worst logged status reset), else 0 (error logged). */
static int begin(Guard *g, int phases, const char *call)
{
    if (!g || !allowed(g, phases, call))
        return 0;
    g->worst = fmi2OK;
    return 1;
}

#define CALL(phases, call, next_phase, expression)                                                            \
    do {                                                                                                     \
        Guard *g = c;                                                                                        \
        if (!begin(g, phases, call))                                                                         \
            return fmi2Error;                                                                                \
        return settle(g, (expression), next_phase);                                                          \
    } while (0)

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

static void free_categories(Guard *g)
{
    for (size_t i = 0; i < g->n_categories; i++)
        free(g->categories[i]);
    free(g->categories);
    g->categories = NULL;
    g->n_categories = 0;
}

static void free_guard(Guard *g)
{
    free_categories(g);
    free(g->name);
    free(g);
}

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                                     const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                     fmi2Boolean logging_on)
{
    if (!functions || !functions->logger)
        return NULL;
    Guard *g = calloc(1, sizeof *g);
    if (!g)
        return NULL;
    g->name = strdup(name ? name : "");
    g->host = *functions;
    g->mine = *functions;
    g->mine.logger = relay;
    g->mine.componentEnvironment = g;
    g->logging = logging_on;
    g->last_time = NAN;
    pthread_once(&loaded, load_inner);
    const char *problem = NULL;
    if (load_error[0])
        problem = load_error;
    else if (type != fmi2CoSimulation)
        problem = "this FMU is for co-simulation only (fmuType must be fmi2CoSimulation)";
    else if (!guid || strcmp(guid, GUARD_GUID) != 0)
        problem = "the GUID is not this FMU's (expected " GUARD_GUID ")";
    else if (!resources)
        problem = "no fmuResourceLocation";
    if (!problem) {
        char folder[4096];
        pthread_mutex_lock(&making);
        take_reals(g, 1);
        g->inner = inner.instantiate(g->name, type, guid, resources, &g->mine, visible, fmi2True);
        take_reals(g, 0);
        pthread_mutex_unlock(&making);
        repair_instantiation(resource_folder(resources, folder, sizeof folder));
        if (!g->inner)
            problem = "pythonfmu could not instantiate the model (see the messages above)";
    }
    if (problem) {
        complain(g, fmi2Error, "%s: fmi2Instantiate: %s%s%s", g->name, problem,
                 guid && strcmp(guid, GUARD_GUID) != 0 ? ", got " : "",
                 guid && strcmp(guid, GUARD_GUID) != 0 ? guid : "");
        free_guard(g);
        return NULL;
    }
    g->phase = INSTANTIATED;
    return g;
}

EXPORT void fmi2FreeInstance(fmi2Component c)
{
    Guard *g = c;
    if (!g)
        return;
    drop_step(g);
    if (g->phase != DEAD || g->inner_alive)
        inner.free_instance(g->inner);      /* a dead pythonfmu instance has freed its Python objects */
    free_guard(g);
}

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean logging_on, size_t n, const fmi2String categories[])
{
    Guard *g = c;
    if (!g)
        return fmi2Error;
    free_categories(g);
    g->categories = n && categories ? calloc(n, sizeof *g->categories) : NULL;
    g->n_categories = g->categories ? n : 0;
    for (size_t i = 0; i < g->n_categories; i++)
        g->categories[i] = strdup(categories[i] ? categories[i] : "");
    g->logging = logging_on;
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolerance_defined, fmi2Real tolerance,
                                      fmi2Real start, fmi2Boolean stop_defined, fmi2Real stop)
{
    Guard *g = c;
    if (g && (!isfinite(start) || (stop_defined && !(stop >= start)))) {
        complain(g, fmi2Error, "%s: fmi2SetupExperiment: startTime must be finite and stopTime >= startTime, "
                 "got %g and %g", g->name, start, stop);
        g->phase = FAILED;
        return fmi2Error;
    }
    CALL(INSTANTIATED, "fmi2SetupExperiment", 0,
         inner.setup_experiment(g->inner, tolerance_defined, tolerance, start, stop_defined, stop));
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    CALL(INSTANTIATED, "fmi2EnterInitializationMode", INITIALIZING, inner.enter_init(g->inner));
}

EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    CALL(INITIALIZING, "fmi2ExitInitializationMode", STEPPING, inner.exit_init(g->inner));
}

EXPORT fmi2Status fmi2Terminate(fmi2Component c)
{
    CALL(STEPPING, "fmi2Terminate", TERMINATED, inner.terminate(g->inner));
}

EXPORT fmi2Status fmi2Reset(fmi2Component c)
{
    Guard *g = c;
    if (!begin(g, ALIVE, "fmi2Reset"))
        return fmi2Error;
    pthread_mutex_lock(&making);             /* pythonfmu makes a new Python object */
    take_reals(g, 1);
    fmi2Status status = inner.reset(g->inner);
    take_reals(g, 0);
    pthread_mutex_unlock(&making);
    return settle(g, status, INSTANTIATED);
}

/* Getters (allowed in every live phase) and setters (before termination); the Python
 * side checks the variables' types and causalities. Real values the Python side shares
 * (Reals) are copied here where that is all the Python way would do (sets_itself,
 * gets_itself): no message, fmi2OK. */
#define ACCESS(function, field, type, phases)                                                                \
    EXPORT fmi2Status function(fmi2Component c, const fmi2ValueReference vr[], size_t n, type value[])       \
    {                                                                                                        \
        CALL(phases, #function, 0, inner.field(g->inner, vr, n, value));                                     \
    }
ACCESS(fmi2GetInteger, get_integer, fmi2Integer, ALIVE)
ACCESS(fmi2GetBoolean, get_boolean, fmi2Boolean, ALIVE)
ACCESS(fmi2GetString, get_string, fmi2String, ALIVE)
ACCESS(fmi2SetInteger, set_integer, const fmi2Integer, SETTABLE)
ACCESS(fmi2SetBoolean, set_boolean, const fmi2Boolean, SETTABLE)
ACCESS(fmi2SetString, set_string, const fmi2String, SETTABLE)

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[])
{
    Guard *g = c;
    if (!begin(g, ALIVE, "fmi2GetReal"))
        return fmi2Error;
    if ((n && !value) || !gets_itself(g, vr, n))
        return settle(g, inner.get_real(g->inner, vr, n, value), 0);
    for (size_t i = 0; i < n; i++)
        value[i] = g->reals.values[vr[i]];
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[])
{
    Guard *g = c;
    if (!begin(g, SETTABLE, "fmi2SetReal"))
        return fmi2Error;
    if ((n && !value) || !sets_itself(g, vr, n))
        return settle(g, inner.set_real(g->inner, vr, n, value), 0);
    for (size_t i = 0; i < n; i++)
        g->reals.values[vr[i]] = value[i];
    return fmi2OK;
}

/* The text of the Python exception raised (cleared), into `text`. */
static void exception_text(char *text, size_t size)
{
    PyObject *type = NULL, *value = NULL, *trace = NULL;
    py.fetch(&type, &value, &trace);
    PyObject *shown = value ? py.str(value) : NULL;
    PyObject *kind = type ? py.attribute(type, "__name__") : NULL;
    const char *message = shown ? py.utf8(shown, NULL) : NULL;
    const char *name = kind ? py.utf8(kind, NULL) : NULL;
    snprintf(text, size, "%s: %s", name ? name : "exception", message ? message : "");
    py.clear_error();
    PyObject *held[] = {shown, kind, type, value, trace};
    for (size_t i = 0; i < sizeof held / sizeof *held; i++)
        if (held[i])
            py.decref(held[i]);
}

/* The messages the Python object logged (pythonfmu's LogMsg: status, category, msg),
 * passed on as pythonfmu passes them (relay), and the queue emptied. */
static void relay_logged(Guard *g)
{
    py_ssize n = py.list_size(g->messages);
    for (py_ssize i = 0; i < n; i++) {
        PyObject *entry = py.list_item(g->messages, i);
        PyObject *status = py.attribute(entry, "status");
        PyObject *category = py.attribute(entry, "category");
        PyObject *message = py.attribute(entry, "msg");
        long level = status ? py.long_value(status) : fmi2Error;
        const char *category_text = category ? py.utf8(category, NULL) : NULL;
        py.clear_error();                       /* a category None has no text: "" */
        const char *message_text = message ? py.utf8(message, NULL) : NULL;
        py.clear_error();
        relay(g, g->name, (fmi2Status)level, category_text ? category_text : "", message_text ? message_text : "");
        PyObject *held[] = {status, category, message};
        for (size_t k = 0; k < 3; k++)
            if (held[k])
                py.decref(held[k]);
    }
    if (n > 0)
        py.set_slice(g->messages, 0, n, NULL);
    py.clear_error();
}

/* pythonfmu's doStep (PySlaveInstance::Step and fmi2DoStep) done here: do_step(t, h)
 * called, True fmi2OK, False fmi2Discard, an exception fmi2Fatal naming it; the log
 * relayed. */
static fmi2Status step_directly(Guard *g, fmi2Real t, fmi2Real h)
{
    int gil = py.gil_ensure();
    PyObject *done = py.call(g->step, "dd", t, h);
    fmi2Status status;
    char text[1024];
    if (done) {
        int ok = py.is_true(done);
        py.decref(done);
        py.clear_error();
        status = ok > 0 ? fmi2OK : fmi2Discard;
    } else {
        exception_text(text, sizeof text);
        status = fmi2Fatal;
    }
    relay_logged(g);
    py.gil_release(gil);
    if (status == fmi2Fatal) {
        complain(g, fmi2Fatal, "%s: fmi2DoStep: the model raised %s", g->name, text);
        g->inner_alive = 1;
    }
    return status;
}

EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior_state)
{
    Guard *g = c;
    if (g && g->phase == STEPPING && !(isfinite(t) && isfinite(h) && h > 0.0)) {
        complain(g, fmi2Error, "%s: fmi2DoStep: the communication step must be a positive finite number of "
                 "seconds from a finite time, got %g s from t = %g s", g->name, h, t);
        g->phase = FAILED;
        return fmi2Error;
    }
    if (!begin(g, STEPPING, "fmi2DoStep"))
        return fmi2Error;
    fmi2Status status = g->step ? step_directly(g, t, h) : inner.do_step(g->inner, t, h, no_prior_state);
    if (status == fmi2OK)                       /* as pythonfmu's fmi2DoStep keeps them */
        g->last_time = t + h;
    else if (status == fmi2Discard) {
        g->last_time = t;
        g->wants_to_terminate = 1;
    }
    return settle(g, status, 0);
}


/* FMU states: pythonfmu's state with the phase it was taken in. */
#define STATEFUL (INITIALIZING | STEPPING | TERMINATED)

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    Guard *g = c;
    if (!state || !begin(g, STATEFUL, "fmi2GetFMUstate"))
        return fmi2Error;
    SavedState *saved = *state ? *state : calloc(1, sizeof *saved);
    if (!saved)
        return fmi2Error;
    if (saved->inner)
        inner.free_state(g->inner, &saved->inner);
    saved->inner = NULL;
    saved->phase = g->phase;
    fmi2Status status = settle(g, inner.get_state(g->inner, &saved->inner), 0);
    if (status > fmi2Warning && !*state)
        free(saved);
    else
        *state = saved;
    return status;
}

EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    Guard *g = c;
    SavedState *saved = state;
    if (!saved || !begin(g, STATEFUL | FAILED, "fmi2SetFMUstate"))
        return fmi2Error;
    return settle(g, inner.set_state(g->inner, saved->inner), saved->phase);
}

EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    Guard *g = c;
    if (!state || !*state)
        return fmi2OK;
    SavedState *saved = *state;
    fmi2Status status = fmi2OK;
    if (saved->inner && begin(g, ALIVE, "fmi2FreeFMUstate"))
        status = settle(g, inner.free_state(g->inner, &saved->inner), 0);
    free(saved);
    *state = NULL;
    return status;
}

EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    Guard *g = c;
    SavedState *saved = state;
    if (!saved || !size || !begin(g, ALIVE, "fmi2SerializedFMUstateSize"))
        return fmi2Error;
    fmi2Status status = settle(g, inner.state_size(g->inner, saved->inner, size), 0);
    *size += 1;
    return status;
}

EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    Guard *g = c;
    SavedState *saved = state;
    if (!saved || !bytes || size < 1 || !begin(g, ALIVE, "fmi2SerializeFMUstate"))
        return fmi2Error;
    bytes[0] = (fmi2Byte)saved->phase;
    return settle(g, inner.serialize(g->inner, saved->inner, bytes + 1, size - 1), 0);
}

EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state)
{
    Guard *g = c;
    if (!bytes || !state || !begin(g, ALIVE, "fmi2DeSerializeFMUstate"))
        return fmi2Error;
    int phase = (unsigned char)bytes[0];
    if (size < 1 || !(phase & STATEFUL) || (phase & (phase - 1))) {
        complain(g, fmi2Error, "%s: fmi2DeSerializeFMUstate: these bytes are not a state of this FMU", g->name);
        g->phase = FAILED;
        return fmi2Error;
    }
    SavedState *saved = calloc(1, sizeof *saved);
    if (!saved)
        return fmi2Error;
    saved->phase = phase;
    fmi2Status status = settle(g, inner.deserialize(g->inner, bytes + 1, size - 1, &saved->inner), 0);
    if (status > fmi2Warning) {
        free(saved);
        return status;
    }
    *state = saved;
    return status;
}

/* Model-exchange and derivative functions: not provided (the capability flags say so). */
static fmi2Status unsupported(fmi2Component c, const char *call)
{
    Guard *g = c;
    if (g)
        complain(g, fmi2Error, "%s: %s is not provided by this FMU", g->name, call);
    return fmi2Error;
}

EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                               const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                               fmi2Real dz[])
{
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                              const fmi2Integer order[], const fmi2Real value[])
{
    return unsupported(c, "fmi2SetRealInputDerivatives");
}

EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                               const fmi2Integer order[], fmi2Real value[])
{
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

EXPORT fmi2Status fmi2CancelStep(fmi2Component c)
{
    return unsupported(c, "fmi2CancelStep (steps are never asynchronous)");
}

#define STATUS(function, field, type)                                                                        \
    EXPORT fmi2Status function(fmi2Component c, const fmi2StatusKind kind, type *value)                      \
    {                                                                                                        \
        CALL(ALIVE, #function, 0, inner.field(g->inner, kind, value));                                       \
    }
STATUS(fmi2GetStatus, get_status, fmi2Status)
STATUS(fmi2GetIntegerStatus, get_integer_status, fmi2Integer)
STATUS(fmi2GetStringStatus, get_string_status, fmi2String)

/* The two statuses pythonfmu keeps of its steps, kept by the guard (fmi2DoStep); the
 * other kinds go to pythonfmu (which refuses them). */
enum { LAST_SUCCESSFUL_TIME = 2, TERMINATED_KIND = 3 };

#define KEPT_STATUS(function, field, type, kept_kind, kept)                                                 \
    EXPORT fmi2Status function(fmi2Component c, const fmi2StatusKind kind, type *value)                      \
    {                                                                                                        \
        Guard *g = c;                                                                                        \
        if (!begin(g, ALIVE, #function))                                                                     \
            return fmi2Error;                                                                                \
        if (kind == kept_kind && value) {                                                                    \
            *value = g->kept;                                                                                \
            return fmi2OK;                                                                                   \
        }                                                                                                    \
        return settle(g, inner.field(g->inner, kind, value), 0);                                             \
    }
KEPT_STATUS(fmi2GetRealStatus, get_real_status, fmi2Real, LAST_SUCCESSFUL_TIME, last_time)
KEPT_STATUS(fmi2GetBooleanStatus, get_boolean_status, fmi2Boolean, TERMINATED_KIND, wants_to_terminate)
