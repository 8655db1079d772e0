/*
 * fmi2_python.c: an FMI 2.0 co-simulation library that embeds Python and drives a
 * pythonfmu (0.7) Fmi2Slave, a replacement for pythonfmu's prebuilt native layer.
 *
 * The FMU stays pythonfmu's: resources/slavemodule.txt names the slave module, the slave
 * class is the non-abstract Fmi2Slave subclass with the longest MRO in that module (the
 * builder's rule), and its methods are called as pythonfmu's binary calls them
 * (setup_experiment, enter/exit_initialization_mode, do_step, terminate, get_/set_real,
 * _integer, _boolean, _string, _get_fmu_state, _set_fmu_state, _fmu_state_to_bytes,
 * _fmu_state_from_bytes, _get_log_queue).  What differs is how the interpreter is owned,
 * and that the returned statuses tell the truth.  C99; compiles clean with -Wall -Wextra
 * -Werror (compile.py), and runs clean under AddressSanitizer and UndefinedBehaviorSanitizer
 * (tests/test_native_sanitizers.py).
 *
 * Python part.  What is easier said in Python (find the slave class, read its variable
 * table, describe an exception) is fmu_src/native/fmi2_python_helpers.py, shipped in the
 * FMU's resources (FMI2_HELPERS_FILE) and run once per process into a private namespace;
 * this layer keeps strong references to its functions, set all at once or not at all.
 *
 * Interpreter.  In a Python host (fmpy: the library is called through ctypes, which
 * releases the GIL) Python is already initialised: every call takes the GIL with
 * PyGILState_Ensure and gives it back.  In a C host the first fmi2Instantiate initialises
 * Python once and releases the GIL (PyEval_SaveThread), so that later calls from any thread
 * take it the same way.  Nothing ever finalises Python: no Py_Finalize, no destructor, no
 * atexit handler, no C++ statics.  The library is linked with -z nodelete, so a host's
 * dlclose never unmaps it nor libpython, which Python's objects and threads still use.  No
 * C function is handed to Python, so nothing Python holds can point into this library.
 *
 * Statuses (the convention for slaves, also in fmu_src/native/__init__.py):
 *   - a Python exception gives fmi2Error and its message ("logStatusError");
 *     an exception whose class, or a base class, is named StepRefused gives fmi2Discard;
 *     an exception with an int attribute fmi2_status (2..4) gives that status; an exception
 *     is never fmi2Warning (a raised call did not complete: fmi2_status 1 gives fmi2Error),
 *     so the FMI state never advances after one;
 *   - a method that returns a non-bool int 0..4 (pythonfmu.enums.Fmi2Status) gives that
 *     status; do_step's other results count by truth value: true -> fmi2OK, false (or
 *     None, as in pythonfmu) -> fmi2Discard;
 *   - a call in the wrong FMI state, an unknown value reference or one of the wrong type
 *     gives fmi2Error with a message, before Python is called, and leaves the instance as
 *     it was (nothing inside it went wrong);
 *   - after the slave reported fmi2Error the instance is in the error state: only the
 *     getters, the FMU-state functions, fmi2Reset and fmi2FreeInstance are accepted;
 *     after fmi2Fatal only fmi2FreeInstance;
 *   - a failure inside this layer (an allocation, Python's set-up) is logged and gives
 *     fmi2Error and the error state, as a slave's error does.
 *
 * FMU states.  Each instance keeps the list of its live states; a state pointer a host
 * passes is looked up there before anything is read through it, so a freed, foreign or
 * garbage pointer gives fmi2Error and is never dereferenced.  fmi2FreeInstance frees the
 * states the host left.
 *
 * Logging.  The slave's self.log(...) queue (_get_log_queue()) is drained after every call
 * and forwarded like pythonfmu does: only with loggingOn, and only the categories set by
 * fmi2SetDebugLogging (all when none is given; NULL entries are ignored with a warning).
 * This layer's own messages explain a non-OK status and are always forwarded; messages
 * that could not be queued for want of memory are counted and reported.  The host's
 * logger is called after the GIL is released, so a logger that blocks or calls into
 * Python cannot deadlock with us.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <dlfcn.h>
#include <limits.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2_types.h"

/* The Python executable whose environment (e.g. its venv's site-packages) a C host gets
   when this library initialises Python; set by compile.py, used only if the file exists
   and PYTHONHOME is not set. */
#ifndef FMI2_PYTHON_EXECUTABLE
#define FMI2_PYTHON_EXECUTABLE ""
#endif

/* Files in the FMU's resources, written by install_native_library; their names have one home,
   compile.py (GUID_FILE, HELPERS_FILE), which defines them here:
   - FMI2_GUID_FILE: the GUID, for hosts that extract no modelDescription.xml (fmpy's
     simulate_fmu extracts only binaries/ and resources/);
   - FMI2_HELPERS_FILE: fmi2_python_helpers.py, the Python part of this layer. */
#ifndef FMI2_GUID_FILE
#error "FMI2_GUID_FILE is defined by fmu_src/native/compile.py (GUID_FILE)"
#endif
#ifndef FMI2_HELPERS_FILE
#error "FMI2_HELPERS_FILE is defined by fmu_src/native/compile.py (HELPERS_FILE)"
#endif
/* The largest helpers file read (it is a few kB). */
#define MAX_HELPERS_SIZE (1 << 20)

/* ---------------------------------------------------------------------------------------
 * Instance state
 * ------------------------------------------------------------------------------------- */

/* FMI 2.0 co-simulation states (bit masks, so that a function lists where it is allowed).
   "stepping" covers stepComplete and stepFailed: after fmi2Discard a master may step again
   (the slave was left at t), as fmpy's simulate_fmu and the project's masters do. */
typedef enum {
    MODE_INSTANTIATED = 1,
    MODE_INIT = 2,
    MODE_STEPPING = 4,
    MODE_TERMINATED = 8,
    MODE_ERROR = 16,
    MODE_FATAL = 32
} Mode;

#define ANY_BUT_FATAL (MODE_INSTANTIATED | MODE_INIT | MODE_STEPPING | MODE_TERMINATED | MODE_ERROR)
#define CAN_SET (MODE_INSTANTIATED | MODE_INIT | MODE_STEPPING)
#define CAN_GET (MODE_INIT | MODE_STEPPING | MODE_TERMINATED | MODE_ERROR)

/* Variable kinds, as pythonfmu.variables names them. */
enum { KIND_UNKNOWN = 0, KIND_REAL = 1, KIND_INTEGER = 2, KIND_BOOLEAN = 3, KIND_STRING = 4 };
static const char *const KIND_NAMES[] = {"unknown", "Real", "Integer", "Boolean", "String"};

typedef struct {
    fmi2Status status;
    char *category; /* NULL: none */
    char *message;
} Message;

typedef struct {
    char *name;
    char *resources; /* a file system path, without trailing slash */
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    int logging_on;
    char **categories; /* NULL: every category */
    size_t n_categories;
    int visible;

    int mode; /* a Mode */
    PyObject *cls;   /* the slave class */
    PyObject *slave; /* the slave object; NULL after a failed fmi2Reset */
    unsigned char *kinds; /* value reference -> KIND_*; NULL: let Python check */
    size_t n_kinds;

    double last_successful_time;
    int wants_to_terminate; /* after a discarded step, as pythonfmu */
    fmi2Status last_step_status;

    Message *pending; /* messages waiting for the host's logger */
    size_t n_pending, cap_pending;
    size_t n_lost; /* messages that could not be queued (out of memory) */
    struct State **states; /* the live FMU states of this instance (each belongs to one) */
    size_t n_states, cap_states;
    char **strings; /* what the last fmi2GetString returned, valid until the next call */
    size_t n_strings;
} Instance;

/* An FMU state: the slave's state object and this layer's part of it.  A pointer is a state
   only while it is in its instance's `states` list: nothing is read through a pointer
   before it has been found there (a freed or foreign one is never dereferenced). */
typedef struct State {
    PyObject *obj;
    PyObject *bytes; /* _fmu_state_to_bytes(obj), kept between Size and Serialize */
    int mode;        /* 0: unknown (deserialised from bytes without our trailer) */
    double last_successful_time;
    int wants_to_terminate;
} State;

/* The serialised form is the slave's bytes followed by this trailer, so that a restored
   state also restores the FMI state (mode) and the last successful time. */
static const char TRAILER_MAGIC[8] = {'f', 'm', 'i', '2', 'p', 'y', 1, 0};
#define TRAILER_SIZE 24 /* time (8) mode (1) wants_to_terminate (1) pad (6) magic (8) */

/* ---------------------------------------------------------------------------------------
 * Messages
 * ------------------------------------------------------------------------------------- */

static char *copy_string(const char *s) {
    if (!s) return NULL;
    size_t n = strlen(s) + 1;
    char *d = malloc(n);
    if (d) memcpy(d, s, n);
    return d;
}

static const char *status_category(fmi2Status s) {
    switch (s) {
    case fmi2Warning: return "logStatusWarning";
    case fmi2Discard: return "logStatusDiscard";
    case fmi2Error: return "logStatusError";
    case fmi2Fatal: return "logStatusFatal";
    default: return "logAll";
    }
}

static int category_enabled(const Instance *in, const char *category) {
    if (!in->logging_on) return 0;
    if (!in->categories) return 1;
    for (size_t i = 0; i < in->n_categories; i++)
        if (category && in->categories[i] && strcmp(in->categories[i], category) == 0) return 1;
    return 0;
}

/* The logger's message is a printf format (FMI 2.0, 2.1.5): a literal '%' is written "%%",
   so that a host that formats it neither misreads nor crashes on a Python message. */
static char *escape_percent(const char *s) {
    size_t n = 0, extra = 0;
    for (; s[n]; n++) extra += s[n] == '%';
    char *d = malloc(n + extra + 1), *p = d;
    if (!d) return NULL;
    for (size_t i = 0; i < n; i++) {
        *p++ = s[i];
        if (s[i] == '%') *p++ = '%';
    }
    *p = '\0';
    return d;
}

/* Queue a message for the host; `forced` messages (this layer's) ignore loggingOn. */
static void queue_message(Instance *in, fmi2Status status, const char *category, const char *text, int forced) {
    if (!in->logger || !text) return;
    if (!forced && !category_enabled(in, category)) return;
    if (in->n_pending == in->cap_pending) {
        size_t cap = in->cap_pending ? 2 * in->cap_pending : 8;
        Message *p = realloc(in->pending, cap * sizeof *p);
        if (!p) {
            in->n_lost++;
            return;
        }
        in->pending = p;
        in->cap_pending = cap;
    }
    Message *m = &in->pending[in->n_pending];
    m->status = status;
    m->category = copy_string(category);
    m->message = escape_percent(text);
    if (m->message && (m->category || !category)) {
        in->n_pending++;
    } else {
        free(m->category);
        free(m->message);
        in->n_lost++;
    }
}

/* This layer's own message, "fmi2Xxx: text", of any length. */
static void layer_message(Instance *in, fmi2Status status, const char *function, const char *fmt, ...) {
    va_list ap, again;
    va_start(ap, fmt);
    va_copy(again, ap);
    int n = vsnprintf(NULL, 0, fmt, ap);
    va_end(ap);
    size_t head = strlen(function) + 2;
    char *text = n >= 0 ? malloc(head + (size_t)n + 1) : NULL;
    if (text) {
        snprintf(text, head + 1, "%s: ", function);
        vsnprintf(text + head, (size_t)n + 1, fmt, again);
        queue_message(in, status, status_category(status), text, 1);
        free(text);
    } else if (in->logger) {
        in->n_lost++;
    }
    va_end(again);
}

/* Hand the queued messages to the host, and say how many were lost; called without the GIL. */
static void emit(Instance *in) {
    for (size_t i = 0; i < in->n_pending; i++) {
        Message *m = &in->pending[i];
        in->logger(in->env, in->name, m->status, m->category, m->message);
        free(m->category);
        free(m->message);
    }
    in->n_pending = 0;
    if (in->n_lost && in->logger) {
        char text[128]; /* on the stack: this is the message for when the heap is full */
        snprintf(text, sizeof text, "fmi2_python: %zu message(s) lost: out of memory", in->n_lost);
        in->logger(in->env, in->name, fmi2Error, "logStatusError", text);
    }
    in->n_lost = 0;
}

/* After the slave reported a status: errors change the instance's state. */
static fmi2Status note_status(Instance *in, fmi2Status status) {
    if (status == fmi2Error) in->mode = MODE_ERROR;
    else if (status == fmi2Fatal) in->mode = MODE_FATAL;
    return status;
}

/* An allocation failed inside the FMU: logged, and the instance enters the error state. */
static fmi2Status out_of_memory(Instance *in, const char *function, const char *what) {
    layer_message(in, fmi2Error, function, "out of memory (%s)", what);
    return note_status(in, fmi2Error);
}

/* ---------------------------------------------------------------------------------------
 * Python: one-time set-up and helpers
 * ------------------------------------------------------------------------------------- */

static pthread_once_t python_once = PTHREAD_ONCE_INIT;
static char python_error[512]; /* why Python could not be initialised, "" if it could */

/* Called once per process (per copy of this library).  A Python host has initialised
   Python itself; a C host gets it initialised here, once, and never finalised. */
static void init_python(void) {
    if (Py_IsInitialized()) return;

    /* A host dlopens this library with RTLD_LOCAL, so libpython, loaded as its dependency,
       is not in the global scope, and Python's own extension modules (math, numpy...),
       which are not linked to libpython, could not resolve its symbols: make it global. */
    Dl_info info;
    if (dladdr((void *)&Py_IsInitialized, &info) && info.dli_fname)
        (void)dlopen(info.dli_fname, RTLD_NOW | RTLD_GLOBAL | RTLD_NOLOAD); /* never closed */

    PyPreConfig pre;
    PyPreConfig_InitPythonConfig(&pre);
    pre.configure_locale = 0; /* leave the host's locale alone */
    pre.utf8_mode = 1;        /* ... and so decide encodings without it */
    PyStatus st = Py_PreInitialize(&pre);
    if (PyStatus_Exception(st)) goto failed;

    PyConfig config;
    PyConfig_InitPythonConfig(&config);
    config.install_signal_handlers = 0; /* the host's signals stay the host's */
    config.configure_c_stdio = 0;       /* ... and so does its C stdio */
    config.buffered_stdio = 0;          /* nobody flushes Python's stdout: we never finalise */
    config.parse_argv = 0;
    const char *exe = FMI2_PYTHON_EXECUTABLE;
    if (exe[0] && !getenv("PYTHONHOME") && access(exe, X_OK) == 0) {
        st = PyConfig_SetBytesString(&config, &config.program_name, exe);
        if (PyStatus_Exception(st)) {
            PyConfig_Clear(&config);
            goto failed;
        }
    }
    st = Py_InitializeFromConfig(&config);
    PyConfig_Clear(&config);
    if (PyStatus_Exception(st)) goto failed;
    /* Give the GIL away for good: from now on every call takes it with PyGILState_Ensure,
       on whatever thread the host calls from. */
    PyEval_SaveThread();
    return;

failed:
    snprintf(python_error, sizeof python_error, "cannot initialise Python: %s%s%s", st.func ? st.func : "",
             st.func ? ": " : "", st.err_msg ? st.err_msg : "unknown error");
}

typedef struct {
    PyObject *load_class, *kinds, *describe;
    /* interned method names of the calls that are made at every step */
    PyObject *get_real, *set_real, *do_step, *get_log_queue;
} Helpers;

/* Set once, complete or not at all, under the GIL; never released (Python is never
   finalised).  H.describe marks it as set. */
static Helpers H;

/* str(obj) as UTF-8 into buf; never fails (errors become a placeholder). */
static void text_of(PyObject *obj, char *buf, size_t size);

/* The helpers file of the FMU's resources, NUL-terminated; NULL with *why set if it
   cannot be read. */
static char *read_helpers(const char *path, const char **why) {
    FILE *f = fopen(path, "rb");
    if (!f) {
        *why = "cannot open it";
        return NULL;
    }
    char *text = malloc(MAX_HELPERS_SIZE + 1);
    size_t n = text ? fread(text, 1, MAX_HELPERS_SIZE + 1, f) : 0;
    int bad = !text ? 1 : ferror(f) ? 2 : n > MAX_HELPERS_SIZE ? 3 : 0;
    fclose(f);
    if (bad) {
        *why = bad == 1 ? "out of memory" : bad == 2 ? "read error" : "larger than 1 MiB";
        free(text);
        return NULL;
    }
    text[n] = '\0';
    return text;
}

/* Run resources/FMI2_HELPERS_FILE into a private namespace and keep strong references to
   what this layer calls.  Under the GIL.  0, or -1 with the reason queued (no Python
   error left set) and H untouched, so that a later instance tries again. */
static int init_helpers(Instance *in, const char *fn) {
    if (H.describe) return 0;
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", in->resources, FMI2_HELPERS_FILE);
    const char *why = NULL;
    char *source = read_helpers(path, &why);
    if (!source) {
        layer_message(in, fmi2Error, fn, "cannot read the Python helpers %s: %s", path, why);
        return -1;
    }
    Helpers h = {NULL, NULL, NULL, NULL, NULL, NULL, NULL};
    PyObject *code = Py_CompileString(source, path, Py_file_input);
    free(source);
    PyObject *ns = code ? PyDict_New() : NULL;
    PyObject *name = ns ? PyUnicode_FromString("fmi2_python_helpers") : NULL;
    PyObject *file = name ? PyUnicode_DecodeFSDefault(path) : NULL;
    int ok = file && PyDict_SetItemString(ns, "__builtins__", PyEval_GetBuiltins()) == 0 &&
             PyDict_SetItemString(ns, "__name__", name) == 0 && PyDict_SetItemString(ns, "__file__", file) == 0;
    PyObject *r = ok ? PyEval_EvalCode(code, ns, ns) : NULL;
    ok = r != NULL;
    Py_XDECREF(r);
    /* strong references, taken before the namespace goes */
    if (ok) {
        h.load_class = Py_XNewRef(PyDict_GetItemString(ns, "load_class"));
        h.kinds = Py_XNewRef(PyDict_GetItemString(ns, "kinds"));
        h.describe = Py_XNewRef(PyDict_GetItemString(ns, "describe"));
        h.get_real = PyUnicode_InternFromString("get_real");
        h.set_real = PyUnicode_InternFromString("set_real");
        h.do_step = PyUnicode_InternFromString("do_step");
        h.get_log_queue = PyUnicode_InternFromString("_get_log_queue");
        ok = h.load_class && h.kinds && h.describe && h.get_real && h.set_real && h.do_step && h.get_log_queue;
    }
    if (ok) {
        H = h; /* all at once: H is complete or untouched */
    } else {
        char text[1024] = "a function is missing";
        if (PyErr_Occurred()) {
            PyObject *type, *value, *tb;
            PyErr_Fetch(&type, &value, &tb);
            text_of(value ? value : type, text, sizeof text);
            Py_XDECREF(type);
            Py_XDECREF(value);
            Py_XDECREF(tb);
        }
        layer_message(in, fmi2Error, fn, "cannot set up the Python helpers %s: %s", path, text);
        Py_XDECREF(h.load_class);
        Py_XDECREF(h.kinds);
        Py_XDECREF(h.describe);
        Py_XDECREF(h.get_real);
        Py_XDECREF(h.set_real);
        Py_XDECREF(h.do_step);
        Py_XDECREF(h.get_log_queue);
    }
    Py_XDECREF(file);
    Py_XDECREF(name);
    Py_XDECREF(ns);
    Py_XDECREF(code);
    return ok ? 0 : -1;
}

/* str(obj) as UTF-8 into buf; never fails (errors become a placeholder). */
static void text_of(PyObject *obj, char *buf, size_t size) {
    PyObject *s = obj ? PyObject_Str(obj) : NULL;
    const char *u = s ? PyUnicode_AsUTF8(s) : NULL;
    if (!u) PyErr_Clear();
    snprintf(buf, size, "%s", u ? u : "<unprintable>");
    Py_XDECREF(s);
}

/* Forward what the slave queued with self.log(...): LogMsg objects with msg, category and
   status, as pythonfmu's binary reads them; the queue is emptied. */
static void drain_log_queue(Instance *in) {
    if (!in->slave) return;
    PyObject *q = PyObject_CallMethodNoArgs(in->slave, H.get_log_queue);
    if (!q || !PyList_Check(q)) {
        PyErr_Clear();
        Py_XDECREF(q);
        return;
    }
    Py_ssize_t n = PyList_GET_SIZE(q);
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *item = PyList_GET_ITEM(q, i);
        PyObject *msg = PyObject_GetAttrString(item, "msg");
        PyObject *cat = msg ? PyObject_GetAttrString(item, "category") : NULL;
        PyObject *st = cat ? PyObject_GetAttrString(item, "status") : NULL;
        if (st) {
            long status = PyLong_AsLong(st);
            const char *text = PyUnicode_Check(msg) ? PyUnicode_AsUTF8(msg) : NULL;
            const char *category = cat != Py_None && PyUnicode_Check(cat) ? PyUnicode_AsUTF8(cat) : NULL;
            if (status < fmi2OK || status > fmi2Fatal) status = fmi2OK;
            if (text) queue_message(in, (fmi2Status)status, category, text, 0);
        }
        PyErr_Clear();
        Py_XDECREF(msg);
        Py_XDECREF(cat);
        Py_XDECREF(st);
    }
    if (PyList_SetSlice(q, 0, n, NULL) < 0) PyErr_Clear();
    Py_DECREF(q);
}

/* A status a slave method returned: a non-bool int 0..4, or -1 if it is none. */
static int returned_status(PyObject *r) {
    if (!r || PyBool_Check(r) || !PyLong_Check(r)) return -1;
    long v = PyLong_AsLong(r);
    if (v == -1 && PyErr_Occurred()) {
        PyErr_Clear();
        return -1;
    }
    return v >= fmi2OK && v <= fmi2Fatal ? (int)v : -1;
}

/* The status of the Python error now set (it is cleared), its message queued. */
static fmi2Status exception_status(Instance *in, const char *function) {
    PyObject *type, *value, *tb;
    PyErr_Fetch(&type, &value, &tb);
    PyErr_NormalizeException(&type, &value, &tb);
    if (tb && value) PyException_SetTraceback(value, tb);
    drain_log_queue(in); /* what the slave logged before raising comes first */
    fmi2Status status = fmi2Error;
    PyObject *d = value ? PyObject_CallOneArg(H.describe, value) : NULL;
    long s;
    const char *u;
    /* describe() never makes an exception OK or a warning (the call did not complete, so
       the FMI state must not advance); a status outside Discard..Fatal stays fmi2Error */
    if (d && PyArg_ParseTuple(d, "ls", &s, &u)) {
        status = s >= fmi2Discard && s <= fmi2Fatal ? (fmi2Status)s : fmi2Error;
        layer_message(in, status, function, "%s", u);
    } else {
        char text[1024];
        PyErr_Clear();
        text_of(value, text, sizeof text);
        layer_message(in, status, function, "%s", value ? text : "unknown Python error");
    }
    Py_XDECREF(d);
    Py_XDECREF(type);
    Py_XDECREF(value);
    Py_XDECREF(tb);
    return status;
}

/* Finish a slave call: the status from the result `r` (stolen) or the exception, the log
   queue drained.  `stepping`: do_step's rules (false -> fmi2Discard). */
static fmi2Status finish(Instance *in, const char *function, PyObject *r, int stepping) {
    if (!r) return note_status(in, exception_status(in, function));
    int s = returned_status(r);
    fmi2Status status = fmi2OK;
    if (s >= 0) status = (fmi2Status)s;
    else if (stepping) {
        int truth = PyObject_IsTrue(r);
        if (truth < 0) {
            Py_DECREF(r);
            return note_status(in, exception_status(in, function));
        }
        status = truth ? fmi2OK : fmi2Discard;
    }
    Py_DECREF(r);
    drain_log_queue(in);
    if (status >= fmi2Error && s >= 0)
        layer_message(in, status, function, "the slave returned %s", status == fmi2Error ? "fmi2Error" : "fmi2Fatal");
    return note_status(in, status);
}

/* ---------------------------------------------------------------------------------------
 * Entry checks
 * ------------------------------------------------------------------------------------- */

static const char *mode_name(int mode) {
    switch (mode) {
    case MODE_INSTANTIATED: return "instantiated";
    case MODE_INIT: return "initializationMode";
    case MODE_STEPPING: return "stepping";
    case MODE_TERMINATED: return "terminated";
    case MODE_ERROR: return "error (after fmi2Error)";
    case MODE_FATAL: return "fatal (after fmi2Fatal)";
    default: return "unknown";
    }
}

static void allowed_list(int mask, char *buf, size_t size) {
    buf[0] = '\0';
    for (int m = MODE_INSTANTIATED; m <= MODE_FATAL; m <<= 1) {
        if (!(mask & m)) continue;
        if (buf[0]) strncat(buf, ", ", size - strlen(buf) - 1);
        strncat(buf, mode_name(m), size - strlen(buf) - 1);
    }
}

/* May `function` be called now?  If not, say why (the instance is left as it is). */
static int allowed(Instance *in, const char *function, int mask, int needs_slave) {
    if (!(in->mode & mask)) {
        char list[256];
        allowed_list(mask, list, sizeof list);
        layer_message(in, fmi2Error, function, "not allowed in state %s (allowed in: %s)", mode_name(in->mode), list);
        emit(in);
        return 0;
    }
    if (needs_slave && !in->slave) {
        layer_message(in, fmi2Error, function, "the instance has no slave object (fmi2Reset failed); call fmi2Reset or fmi2FreeInstance");
        emit(in);
        return 0;
    }
    if (!Py_IsInitialized()) {
        layer_message(in, fmi2Error, function, "the Python interpreter is not running (finalised by the host)");
        emit(in);
        return 0;
    }
    return 1;
}

/* Do the value references name variables of `kind`?  Checked before Python is called, so
   that an unknown one gives a clear message; without a table, Python checks. */
static int check_refs(Instance *in, const char *function, const fmi2ValueReference vr[], size_t nvr, const void *values,
                      int kind) {
    if (nvr > 0 && (!vr || !values)) {
        layer_message(in, fmi2Error, function, "NULL array for %zu values", nvr);
        emit(in);
        return 0;
    }
    if (!in->kinds) return 1;
    for (size_t i = 0; i < nvr; i++) {
        int k = vr[i] < in->n_kinds ? in->kinds[vr[i]] : KIND_UNKNOWN;
        if (k == kind) continue;
        if (k == KIND_UNKNOWN)
            layer_message(in, fmi2Error, function, "unknown value reference %u", vr[i]);
        else
            layer_message(in, fmi2Error, function, "value reference %u is a %s variable, not %s", vr[i], KIND_NAMES[k],
                          KIND_NAMES[kind]);
        emit(in);
        return 0;
    }
    return 1;
}

/* ---------------------------------------------------------------------------------------
 * Resources and GUID
 * ------------------------------------------------------------------------------------- */

static int hex_value(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/* fmuResourceLocation (file:///path, file://localhost/path, file:/path, or a plain path)
   -> a path, percent-decoded, without trailing slash. */
static char *resource_path(const char *uri) {
    if (!uri) return copy_string("");
    const char *p = uri;
    if (strncmp(p, "file://localhost/", 17) == 0) p += 16;
    else if (strncmp(p, "file:///", 8) == 0) p += 7;
    else if (strncmp(p, "file:/", 6) == 0) p += 5;
    char *out = malloc(strlen(p) + 1), *o = out;
    if (!out) return NULL;
    for (; *p; p++) {
        int hi, lo;
        if (p[0] == '%' && (hi = hex_value(p[1])) >= 0 && (lo = hex_value(p[2])) >= 0) {
            *o++ = (char)(hi * 16 + lo);
            p += 2;
        } else {
            *o++ = *p;
        }
    }
    *o = '\0';
    while (o > out + 1 && o[-1] == '/') *--o = '\0';
    return out;
}

/* The first line of a small file, trimmed; NULL if it cannot be read (*oom set when for
   want of memory). */
static char *first_line(const char *dir, const char *name, int *oom) {
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "r");
    if (!f) return NULL;
    char line[1024];
    char *ok = fgets(line, sizeof line, f);
    fclose(f);
    if (!ok) return NULL;
    line[strcspn(line, "\r\n")] = '\0';
    char *s = line, *e = line + strlen(line);
    while (*s == ' ' || *s == '\t') s++;
    while (e > s && (e[-1] == ' ' || e[-1] == '\t')) *--e = '\0';
    char *copy = copy_string(s);
    if (!copy) *oom = 1;
    return copy;
}

static int is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

/* The guid attribute of <fmiModelDescription> in resources/../modelDescription.xml: its
   attributes are read one by one, so that no text inside another value can match.  NULL
   if there is none (*oom set when for want of memory). */
static char *model_description_guid(const char *resources, int *oom) {
    char path[4096];
    snprintf(path, sizeof path, "%s/../modelDescription.xml", resources);
    FILE *f = fopen(path, "r");
    if (!f) return NULL;
    static const size_t size = 1 << 16; /* the root element's start tag comes first */
    char *head = malloc(size);
    size_t n = head ? fread(head, 1, size - 1, f) : 0;
    fclose(f);
    if (!head) {
        *oom = 1;
        return NULL;
    }
    head[n] = '\0';
    char *guid = NULL, *p = strstr(head, "<fmiModelDescription");
    if (p) p += strlen("<fmiModelDescription");
    while (p && !guid) {
        while (is_space(*p)) p++;
        char *name = p;
        while (*p && *p != '=' && *p != '>' && *p != '/' && !is_space(*p)) p++;
        size_t len = (size_t)(p - name);
        while (is_space(*p)) p++;
        if (len == 0 || *p != '=') break; /* end of the tag, or not well-formed */
        p++;
        while (is_space(*p)) p++;
        char quote = *p;
        char *close = quote == '"' || quote == '\'' ? strchr(p + 1, quote) : NULL;
        if (!close) break;
        if (len == 4 && strncmp(name, "guid", 4) == 0) {
            *close = '\0';
            guid = copy_string(p + 1);
            if (!guid) *oom = 1;
            break;
        }
        p = close + 1;
    }
    free(head);
    return guid;
}

/* ---------------------------------------------------------------------------------------
 * Instance life cycle
 * ------------------------------------------------------------------------------------- */

static void free_strings(Instance *in) {
    for (size_t i = 0; i < in->n_strings; i++) free(in->strings[i]);
    free(in->strings);
    in->strings = NULL;
    in->n_strings = 0;
}

static void free_categories(Instance *in) {
    for (size_t i = 0; i < in->n_categories; i++) free(in->categories[i]);
    free(in->categories);
    in->categories = NULL;
    in->n_categories = 0;
}

/* Free every live FMU state of the instance (with_python: their Python objects too, under
   the GIL the caller holds). */
static void free_states(Instance *in, int with_python) {
    for (size_t i = 0; i < in->n_states; i++) {
        if (with_python) {
            Py_CLEAR(in->states[i]->obj);
            Py_CLEAR(in->states[i]->bytes);
        }
        free(in->states[i]);
    }
    free(in->states);
    in->states = NULL;
    in->n_states = in->cap_states = 0;
}

static void free_instance_memory(Instance *in) {
    emit(in);
    free_states(in, 0); /* none left with Python objects: fmi2FreeInstance freed those */
    free(in->pending);
    free_strings(in);
    free_categories(in);
    free(in->kinds);
    free(in->name);
    free(in->resources);
    free(in);
}

/* A new slave object of in->cls, with pythonfmu's keyword arguments; its variable table
   read.  Under the GIL.  Returns 0, or -1 with the Python error set. */
static int create_slave(Instance *in) {
    PyObject *resources = PyUnicode_DecodeFSDefault(in->resources); /* a path: any bytes */
    if (!resources) return -1;
    PyObject *kwargs = Py_BuildValue("{s:s,s:N,s:O,s:O}", "instance_name", in->name, "resources", resources,
                                     "logger", Py_None, "visible", in->visible ? Py_True : Py_False);
    if (!kwargs) return -1;
    PyObject *args = PyTuple_New(0);
    PyObject *slave = args ? PyObject_Call(in->cls, args, kwargs) : NULL;
    Py_XDECREF(args);
    Py_DECREF(kwargs);
    if (!slave) return -1;
    /* tell the slave its returned statuses are honoured (pythonfmu's binary ignores them) */
    if (PyObject_SetAttrString(slave, "native_statuses", Py_True) < 0) PyErr_Clear();
    Py_XSETREF(in->slave, slave);

    free(in->kinds);
    in->kinds = NULL;
    in->n_kinds = 0;
    PyObject *table = PyObject_CallOneArg(H.kinds, slave);
    if (!table) return -1;
    if (PyBytes_Check(table)) {
        in->n_kinds = (size_t)PyBytes_GET_SIZE(table);
        in->kinds = malloc(in->n_kinds ? in->n_kinds : 1);
        if (!in->kinds) {
            in->n_kinds = 0;
            Py_DECREF(table);
            PyErr_NoMemory();
            return -1;
        }
        memcpy(in->kinds, PyBytes_AS_STRING(table), in->n_kinds);
    }
    Py_DECREF(table);
    return 0;
}

/* Log through the host's logger before an instance exists. */
static void early_log(const fmi2CallbackFunctions *functions, fmi2String name, const char *fmt, ...) {
    if (!functions || !functions->logger) return;
    char body[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(body, sizeof body, fmt, ap);
    va_end(ap);
    char *text = escape_percent(body);
    functions->logger(functions->componentEnvironment, name ? name : "", fmi2Error, "logStatusError",
                      text ? text : "fmi2Instantiate: out of memory");
    free(text);
}

FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

/* The GUID: from the modelDescription.xml beside the resources (what the host read), or
   from the file the installer wrote (for hosts that extract no modelDescription.xml).  0 if
   it matches or cannot be read (a warning), -1 with the reason queued. */
static int check_guid(Instance *in, const char *fn, fmi2String fmuGUID) {
    int oom = 0;
    char *guid = model_description_guid(in->resources, &oom);
    if (!guid && !oom) guid = first_line(in->resources, FMI2_GUID_FILE, &oom);
    if (oom) {
        layer_message(in, fmi2Error, fn, "out of memory (reading the GUID)");
        return -1;
    }
    int ok = 1;
    if (!guid) {
        layer_message(in, fmi2Warning, fn, "cannot read the FMU's GUID (no %s/../modelDescription.xml nor %s); not checked",
                      in->resources, FMI2_GUID_FILE);
    } else if (!fmuGUID || strcmp(guid, fmuGUID) != 0) {
        layer_message(in, fmi2Error, fn, "wrong GUID %s: this FMU is %s", fmuGUID ? fmuGUID : "(NULL)", guid);
        ok = 0;
    }
    free(guid);
    return ok ? 0 : -1;
}

/* The helpers, the slave class of `module` and a slave object; takes the GIL.  0, or -1
   with the reason queued and nothing Python left in the instance. */
static int load_slave(Instance *in, const char *fn, const char *module) {
    PyGILState_STATE g = PyGILState_Ensure();
    int ok = init_helpers(in, fn) == 0; /* it says why not */
    if (ok) {
        PyObject *path = PyUnicode_DecodeFSDefault(in->resources);
        in->cls = path ? PyObject_CallFunction(H.load_class, "Os", path, module) : NULL;
        Py_XDECREF(path);
        ok = in->cls && create_slave(in) == 0;
        if (!ok) exception_status(in, fn);
    }
    if (!ok) {
        Py_CLEAR(in->slave);
        Py_CLEAR(in->cls);
    } else {
        drain_log_queue(in);
    }
    PyGILState_Release(g);
    return ok ? 0 : -1;
}

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                          fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn) {
    static const char *fn = "fmi2Instantiate";
    if (fmuType != fmi2CoSimulation) {
        early_log(functions, instanceName, "%s: this FMU supports co-simulation only", fn);
        return NULL;
    }
    Instance *in = calloc(1, sizeof *in);
    if (!in) {
        early_log(functions, instanceName, "%s: out of memory (the instance)", fn);
        return NULL;
    }
    in->name = copy_string(instanceName ? instanceName : "");
    in->resources = resource_path(fmuResourceLocation);
    in->logger = functions ? functions->logger : NULL;
    in->env = functions ? functions->componentEnvironment : NULL;
    in->logging_on = loggingOn != fmi2False;
    in->visible = visible != fmi2False;
    in->mode = MODE_INSTANTIATED;
    in->last_step_status = fmi2OK;
    if (!in->name || !in->resources) {
        early_log(functions, instanceName, "%s: out of memory (the instance's name and resources path)", fn);
        free_instance_memory(in);
        return NULL;
    }

    if (check_guid(in, fn, fmuGUID) < 0) {
        free_instance_memory(in);
        return NULL;
    }

    int oom = 0;
    char *module = first_line(in->resources, "slavemodule.txt", &oom);
    if (!module || !module[0]) {
        layer_message(in, fmi2Error, fn, "%s %s/slavemodule.txt", oom ? "out of memory reading" : "cannot read",
                      in->resources);
        free(module);
        free_instance_memory(in);
        return NULL;
    }

    pthread_once(&python_once, init_python);
    if (!Py_IsInitialized()) {
        layer_message(in, fmi2Error, fn, "%s", python_error[0] ? python_error : "Python is not initialised");
        free(module);
        free_instance_memory(in);
        return NULL;
    }

    int ok = load_slave(in, fn, module) == 0;
    free(module);
    emit(in);
    if (!ok) {
        free_instance_memory(in);
        return NULL;
    }
    return in;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c) {
    Instance *in = c;
    if (!in) return;
    if (Py_IsInitialized()) {
        PyGILState_STATE g = PyGILState_Ensure();
        drain_log_queue(in);
        free_states(in, 1); /* the host's states of this instance go with it */
        Py_CLEAR(in->slave);
        Py_CLEAR(in->cls);
        PyGILState_Release(g);
    } /* else: the host finalised Python; its objects are gone with it */
    free_instance_memory(in);
}

/* NULL-safe: categories may be NULL when nCategories is 0 (every category), and a NULL
   entry is ignored with a warning.  The new settings replace the old ones only when they
   could be stored. */
FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                                           const fmi2String categories[]) {
    Instance *in = c;
    static const char *fn = "fmi2SetDebugLogging";
    if (!in) return fmi2Error;
    if (nCategories > 0 && !categories) {
        layer_message(in, fmi2Error, fn, "NULL array for %zu categories", nCategories);
        emit(in); /* a host mistake: the instance is left as it was */
        return fmi2Error;
    }
    char **list = nCategories > 0 ? calloc(nCategories, sizeof *list) : NULL;
    size_t n = 0, n_null = 0;
    if (nCategories > 0 && !list) {
        fmi2Status s = out_of_memory(in, fn, "the categories");
        emit(in);
        return s;
    }
    for (size_t i = 0; i < nCategories; i++) {
        if (!categories[i]) {
            n_null++;
        } else if (!(list[n++] = copy_string(categories[i]))) {
            while (n > 0) free(list[--n]);
            free(list);
            fmi2Status s = out_of_memory(in, fn, "the categories");
            emit(in);
            return s;
        }
    }
    free_categories(in);
    in->categories = list;
    in->n_categories = n;
    in->logging_on = loggingOn != fmi2False;
    if (!n_null) return fmi2OK;
    layer_message(in, fmi2Warning, fn, "%zu of the %zu categories are NULL; ignored", n_null, nCategories);
    emit(in);
    return fmi2Warning;
}

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                           fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Instance *in = c;
    static const char *fn = "fmi2SetupExperiment";
    if (!in || !allowed(in, fn, MODE_INSTANTIATED, 1)) return fmi2Error;
    PyGILState_STATE g = PyGILState_Ensure();
    PyObject *stop = stopTimeDefined ? PyFloat_FromDouble(stopTime) : Py_NewRef(Py_None);
    PyObject *tol = toleranceDefined ? PyFloat_FromDouble(tolerance) : Py_NewRef(Py_None);
    PyObject *r = stop && tol ? PyObject_CallMethod(in->slave, "setup_experiment", "(dOO)", startTime, stop, tol) : NULL;
    Py_XDECREF(stop);
    Py_XDECREF(tol);
    fmi2Status s = finish(in, fn, r, 0);
    PyGILState_Release(g);
    emit(in);
    return s;
}

/* A call without arguments and a state change on success. */
static fmi2Status simple_call(Instance *in, const char *fn, const char *method, int mask, Mode next) {
    if (!in || !allowed(in, fn, mask, 1)) return fmi2Error;
    PyGILState_STATE g = PyGILState_Ensure();
    fmi2Status s = finish(in, fn, PyObject_CallMethod(in->slave, method, NULL), 0);
    PyGILState_Release(g);
    emit(in);
    if (s <= fmi2Warning) in->mode = next;
    return s;
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    return simple_call(c, "fmi2EnterInitializationMode", "enter_initialization_mode", MODE_INSTANTIATED, MODE_INIT);
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    return simple_call(c, "fmi2ExitInitializationMode", "exit_initialization_mode", MODE_INIT, MODE_STEPPING);
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c) {
    return simple_call(c, "fmi2Terminate", "terminate", MODE_STEPPING, MODE_TERMINATED);
}

/* As pythonfmu: a new slave object of the same class, i.e. the state after fmi2Instantiate. */
FMI2_Export fmi2Status fmi2Reset(fmi2Component c) {
    Instance *in = c;
    static const char *fn = "fmi2Reset";
    if (!in || !allowed(in, fn, ANY_BUT_FATAL, 0)) return fmi2Error;
    PyGILState_STATE g = PyGILState_Ensure();
    drain_log_queue(in);
    Py_CLEAR(in->slave);
    fmi2Status s = fmi2OK;
    if (create_slave(in) == 0) {
        drain_log_queue(in);
        in->mode = MODE_INSTANTIATED;
        in->last_successful_time = 0.0;
        in->wants_to_terminate = 0;
        in->last_step_status = fmi2OK;
    } else {
        Py_CLEAR(in->slave);
        s = note_status(in, exception_status(in, fn));
        if (s < fmi2Error) s = note_status(in, fmi2Error); /* no slave: unusable until reset */
    }
    PyGILState_Release(g);
    emit(in);
    return s;
}

/* ---------------------------------------------------------------------------------------
 * Values
 * ------------------------------------------------------------------------------------- */

static PyObject *ref_list(const fmi2ValueReference vr[], size_t nvr) {
    PyObject *list = PyList_New((Py_ssize_t)nvr);
    for (size_t i = 0; list && i < nvr; i++) {
        PyObject *v = PyLong_FromUnsignedLong(vr[i]);
        if (!v) Py_CLEAR(list);
        else PyList_SET_ITEM(list, (Py_ssize_t)i, v);
    }
    return list;
}

/* get_<kind>(vrs) -> the result as a sequence of nvr items (NULL with an error set). */
static PyObject *call_getter(Instance *in, PyObject *name, const fmi2ValueReference vr[], size_t nvr) {
    PyObject *refs = ref_list(vr, nvr);
    if (!refs) return NULL;
    PyObject *r = PyObject_CallMethodOneArg(in->slave, name, refs);
    Py_DECREF(refs);
    if (!r) return NULL;
    PyObject *seq = PySequence_Fast(r, "the getter did not return a sequence");
    Py_DECREF(r);
    if (seq && (size_t)PySequence_Fast_GET_SIZE(seq) != nvr) {
        PyErr_Format(PyExc_ValueError, "the getter returned %zd values for %zu value references",
                     PySequence_Fast_GET_SIZE(seq), nvr);
        Py_CLEAR(seq);
    }
    return seq;
}

typedef int (*Convert)(PyObject *item, void *values, size_t i);

static int to_real(PyObject *item, void *values, size_t i) {
    double v = PyFloat_AsDouble(item);
    if (v == -1.0 && PyErr_Occurred()) return -1;
    ((fmi2Real *)values)[i] = v;
    return 0;
}

static int to_integer(PyObject *item, void *values, size_t i) {
    long v = PyLong_AsLong(item);
    if (v == -1 && PyErr_Occurred()) return -1;
    if (v < INT_MIN || v > INT_MAX) {
        PyErr_Format(PyExc_OverflowError, "Integer value %ld does not fit fmi2Integer", v);
        return -1;
    }
    ((fmi2Integer *)values)[i] = (fmi2Integer)v;
    return 0;
}

static int to_boolean(PyObject *item, void *values, size_t i) {
    int v = PyObject_IsTrue(item);
    if (v < 0) return -1;
    ((fmi2Boolean *)values)[i] = v ? fmi2True : fmi2False;
    return 0;
}

static fmi2Status get_values(Instance *in, const char *fn, const char *method, PyObject *name, int kind,
                             const fmi2ValueReference vr[], size_t nvr, void *values, Convert convert) {
    if (!in || !allowed(in, fn, CAN_GET, 1) || !check_refs(in, fn, vr, nvr, values, kind)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    PyGILState_STATE g = PyGILState_Ensure();
    PyObject *seq = name ? call_getter(in, name, vr, nvr) : NULL;
    if (!name) {
        PyObject *n = PyUnicode_FromString(method);
        seq = n ? call_getter(in, n, vr, nvr) : NULL;
        Py_XDECREF(n);
    }
    int failed = !seq;
    for (size_t i = 0; !failed && i < nvr; i++) failed = convert(PySequence_Fast_GET_ITEM(seq, i), values, i) < 0;
    Py_XDECREF(seq);
    fmi2Status s = fmi2OK;
    if (failed) s = note_status(in, exception_status(in, fn));
    else drain_log_queue(in);
    PyGILState_Release(g);
    emit(in);
    return s;
}

FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    return get_values(c, "fmi2GetReal", "get_real", H.get_real, KIND_REAL, vr, nvr, value, to_real);
}

FMI2_Export fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    return get_values(c, "fmi2GetInteger", "get_integer", NULL, KIND_INTEGER, vr, nvr, value, to_integer);
}

FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    return get_values(c, "fmi2GetBoolean", "get_boolean", NULL, KIND_BOOLEAN, vr, nvr, value, to_boolean);
}

FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    Instance *in = c;
    static const char *fn = "fmi2GetString";
    if (!in || !allowed(in, fn, CAN_GET, 1) || !check_refs(in, fn, vr, nvr, value, KIND_STRING)) return fmi2Error;
    free_strings(in); /* the strings of the previous call are no longer valid (FMI 2.0, 2.1.7) */
    if (nvr == 0) return fmi2OK;
    in->strings = calloc(nvr, sizeof *in->strings);
    if (!in->strings) {
        fmi2Status s = out_of_memory(in, fn, "the strings");
        emit(in);
        return s;
    }
    PyGILState_STATE g = PyGILState_Ensure();
    PyObject *name = PyUnicode_FromString("get_string");
    PyObject *seq = name ? call_getter(in, name, vr, nvr) : NULL;
    Py_XDECREF(name);
    int failed = !seq;
    for (size_t i = 0; !failed && i < nvr; i++) {
        PyObject *s = PyObject_Str(PySequence_Fast_GET_ITEM(seq, i));
        const char *u = s ? PyUnicode_AsUTF8(s) : NULL;
        char *copy = u ? copy_string(u) : NULL;
        Py_XDECREF(s);
        if (!copy) {
            if (!PyErr_Occurred()) PyErr_NoMemory();
            failed = 1;
            break;
        }
        in->strings[in->n_strings++] = copy;
        value[i] = copy;
    }
    Py_XDECREF(seq);
    fmi2Status s = fmi2OK;
    if (failed) s = note_status(in, exception_status(in, fn));
    else drain_log_queue(in);
    PyGILState_Release(g);
    emit(in);
    return s;
}

typedef PyObject *(*Make)(const void *values, size_t i);

static PyObject *from_real(const void *values, size_t i) { return PyFloat_FromDouble(((const fmi2Real *)values)[i]); }
static PyObject *from_integer(const void *values, size_t i) { return PyLong_FromLong(((const fmi2Integer *)values)[i]); }
static PyObject *from_boolean(const void *values, size_t i) { return PyBool_FromLong(((const fmi2Boolean *)values)[i]); }
static PyObject *from_string(const void *values, size_t i) {
    fmi2String s = ((const fmi2String *)values)[i];
    return s ? PyUnicode_FromString(s) : Py_NewRef(Py_None);
}

static fmi2Status set_values(Instance *in, const char *fn, const char *method, PyObject *name, int kind,
                             const fmi2ValueReference vr[], size_t nvr, const void *values, Make make) {
    if (!in || !allowed(in, fn, CAN_SET, 1) || !check_refs(in, fn, vr, nvr, values, kind)) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    PyGILState_STATE g = PyGILState_Ensure();
    PyObject *refs = ref_list(vr, nvr);
    PyObject *vals = refs ? PyList_New((Py_ssize_t)nvr) : NULL;
    for (size_t i = 0; vals && i < nvr; i++) {
        PyObject *v = make(values, i);
        if (!v) Py_CLEAR(vals);
        else PyList_SET_ITEM(vals, (Py_ssize_t)i, v);
    }
    PyObject *r = NULL;
    if (vals) {
        if (name) r = PyObject_CallMethodObjArgs(in->slave, name, refs, vals, NULL);
        else r = PyObject_CallMethod(in->slave, method, "(OO)", refs, vals);
    }
    Py_XDECREF(refs);
    Py_XDECREF(vals);
    fmi2Status s = finish(in, fn, r, 0);
    PyGILState_Release(g);
    emit(in);
    return s;
}

FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    return set_values(c, "fmi2SetReal", "set_real", H.set_real, KIND_REAL, vr, nvr, value, from_real);
}

FMI2_Export fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      const fmi2Integer value[]) {
    return set_values(c, "fmi2SetInteger", "set_integer", NULL, KIND_INTEGER, vr, nvr, value, from_integer);
}

FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      const fmi2Boolean value[]) {
    return set_values(c, "fmi2SetBoolean", "set_boolean", NULL, KIND_BOOLEAN, vr, nvr, value, from_boolean);
}

FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     const fmi2String value[]) {
    return set_values(c, "fmi2SetString", "set_string", NULL, KIND_STRING, vr, nvr, value, from_string);
}

/* ---------------------------------------------------------------------------------------
 * Stepping
 * ------------------------------------------------------------------------------------- */

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                                  fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *in = c;
    static const char *fn = "fmi2DoStep";
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!in || !allowed(in, fn, MODE_STEPPING, 1)) return fmi2Error;
    PyGILState_STATE g = PyGILState_Ensure();
    PyObject *t = PyFloat_FromDouble(currentCommunicationPoint);
    PyObject *h = t ? PyFloat_FromDouble(communicationStepSize) : NULL;
    PyObject *r = h ? PyObject_CallMethodObjArgs(in->slave, H.do_step, t, h, NULL) : NULL;
    Py_XDECREF(t);
    Py_XDECREF(h);
    fmi2Status s = finish(in, fn, r, 1);
    PyGILState_Release(g);
    emit(in);
    in->last_step_status = s;
    if (s <= fmi2Warning) {
        in->last_successful_time = currentCommunicationPoint + communicationStepSize;
        in->wants_to_terminate = 0;
    } else if (s == fmi2Discard) {
        /* as pythonfmu: the slave stayed at t and cannot go on by itself; fmpy's
           simulate_fmu then ends the run instead of retrying forever */
        in->last_successful_time = currentCommunicationPoint;
        in->wants_to_terminate = 1;
    }
    return s;
}

FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c) {
    Instance *in = c;
    if (!in) return fmi2Error;
    layer_message(in, fmi2Error, "fmi2CancelStep", "not supported: fmi2DoStep runs synchronously");
    emit(in);
    return fmi2Error;
}

#define STATUS_MODES (MODE_STEPPING | MODE_TERMINATED)

FMI2_Export fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    Instance *in = c;
    static const char *fn = "fmi2GetStatus";
    if (!in || !allowed(in, fn, STATUS_MODES, 0)) return fmi2Error;
    if (s == fmi2DoStepStatus && value) {
        *value = in->last_step_status;
        return fmi2OK;
    }
    layer_message(in, fmi2Discard, fn, "status kind %d is not available (doStep is synchronous)", (int)s);
    emit(in);
    return fmi2Discard;
}

FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *in = c;
    static const char *fn = "fmi2GetRealStatus";
    if (!in || !allowed(in, fn, STATUS_MODES, 0)) return fmi2Error;
    if (s == fmi2LastSuccessfulTime && value) {
        *value = in->last_successful_time;
        return fmi2OK;
    }
    layer_message(in, fmi2Discard, fn, "status kind %d is not available", (int)s);
    emit(in);
    return fmi2Discard;
}

FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    Instance *in = c;
    static const char *fn = "fmi2GetIntegerStatus";
    (void)value;
    if (!in || !allowed(in, fn, STATUS_MODES, 0)) return fmi2Error;
    layer_message(in, fmi2Discard, fn, "status kind %d is not available", (int)s);
    emit(in);
    return fmi2Discard;
}

FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    Instance *in = c;
    static const char *fn = "fmi2GetBooleanStatus";
    if (!in || !allowed(in, fn, STATUS_MODES, 0)) return fmi2Error;
    if (s == fmi2Terminated && value) {
        *value = in->wants_to_terminate ? fmi2True : fmi2False;
        return fmi2OK;
    }
    layer_message(in, fmi2Discard, fn, "status kind %d is not available", (int)s);
    emit(in);
    return fmi2Discard;
}

FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    Instance *in = c;
    static const char *fn = "fmi2GetStringStatus";
    (void)value;
    if (!in || !allowed(in, fn, STATUS_MODES, 0)) return fmi2Error;
    layer_message(in, fmi2Discard, fn, "status kind %d is not available (doStep is synchronous)", (int)s);
    emit(in);
    return fmi2Discard;
}

/* ---------------------------------------------------------------------------------------
 * Unsupported (the modelDescription says so: no derivatives)
 * ------------------------------------------------------------------------------------- */

static fmi2Status unsupported(fmi2Component c, const char *fn) {
    Instance *in = c;
    if (!in) return fmi2Error;
    layer_message(in, fmi2Error, fn, "not supported by this FMU");
    emit(in);
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                                    size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                                    size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}

FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                   const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}

FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                                    const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

/* ---------------------------------------------------------------------------------------
 * FMU state
 * ------------------------------------------------------------------------------------- */

static fmi2Status null_argument(Instance *in, const char *fn) {
    layer_message(in, fmi2Error, fn, "NULL pointer argument");
    emit(in);
    return fmi2Error;
}

/* Where `s` is in the instance's list of live states, or -1: a pointer comparison only. */
static long state_index(const Instance *in, fmi2FMUstate s) {
    for (size_t i = 0; s && i < in->n_states; i++)
        if ((void *)in->states[i] == s) return (long)i;
    return -1;
}

/* The live state `s` of this instance, or NULL with a message (a host mistake: the instance
   is left as it was). */
static State *valid_state(Instance *in, const char *fn, fmi2FMUstate s) {
    if (state_index(in, s) < 0) {
        layer_message(in, fmi2Error, fn, "not a live FMU state of this instance (NULL, freed, or another instance's)");
        emit(in);
        return NULL;
    }
    return s;
}

/* A new empty state in the instance's list; NULL (logged, error state) without memory. */
static State *new_state(Instance *in, const char *fn) {
    if (in->n_states == in->cap_states) {
        size_t cap = in->cap_states ? 2 * in->cap_states : 4;
        State **p = realloc(in->states, cap * sizeof *p);
        if (!p) {
            out_of_memory(in, fn, "the list of FMU states");
            return NULL;
        }
        in->states = p;
        in->cap_states = cap;
    }
    State *st = calloc(1, sizeof *st);
    if (!st) {
        out_of_memory(in, fn, "an FMU state");
        return NULL;
    }
    in->states[in->n_states++] = st;
    return st;
}

/* Take state i out of the list and free it (its Python objects under the GIL, if any). */
static void drop_state(Instance *in, size_t i) {
    State *st = in->states[i];
    in->states[i] = in->states[--in->n_states];
    if (st->obj || st->bytes) {
        PyGILState_STATE g = PyGILState_Ensure();
        Py_CLEAR(st->obj);
        Py_CLEAR(st->bytes);
        PyGILState_Release(g);
    }
    free(st);
}

/* Replace the state's contents; the old object and serialisation go (under the GIL). */
static void state_reset(State *st, PyObject *obj) {
    Py_XSETREF(st->obj, obj);
    Py_CLEAR(st->bytes);
}

/* Store `obj` (stolen) and the FMI part into *FMUstate: the state given (to overwrite) or a
   new one.  Under the GIL.  fmi2Error (logged, error state) without memory. */
static fmi2Status store_state(Instance *in, const char *fn, fmi2FMUstate *FMUstate, State *st, PyObject *obj,
                              int mode, double time, int wants) {
    if (!st && !(st = new_state(in, fn))) {
        Py_DECREF(obj);
        return fmi2Error;
    }
    state_reset(st, obj);
    st->mode = mode;
    st->last_successful_time = time;
    st->wants_to_terminate = wants;
    *FMUstate = st;
    drain_log_queue(in);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Instance *in = c;
    static const char *fn = "fmi2GetFMUstate";
    if (!in || !allowed(in, fn, ANY_BUT_FATAL, 1)) return fmi2Error;
    if (!FMUstate) return null_argument(in, fn);
    State *st = NULL; /* *FMUstate non-NULL: a state of ours to overwrite (FMI 2.0, 2.1.8) */
    if (*FMUstate && !(st = valid_state(in, fn, *FMUstate))) return fmi2Error;
    PyGILState_STATE g = PyGILState_Ensure();
    PyObject *obj = PyObject_CallMethod(in->slave, "_get_fmu_state", NULL);
    fmi2Status s = obj ? store_state(in, fn, FMUstate, st, obj, in->mode, in->last_successful_time,
                                     in->wants_to_terminate)
                       : note_status(in, exception_status(in, fn));
    PyGILState_Release(g);
    emit(in);
    return s;
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    Instance *in = c;
    static const char *fn = "fmi2SetFMUstate";
    if (!in || !allowed(in, fn, ANY_BUT_FATAL, 1)) return fmi2Error;
    State *st = valid_state(in, fn, FMUstate);
    if (!st) return fmi2Error;
    PyGILState_STATE g = PyGILState_Ensure();
    Mode before = in->mode;
    fmi2Status s = finish(in, fn, PyObject_CallMethod(in->slave, "_set_fmu_state", "(O)", st->obj), 0);
    PyGILState_Release(g);
    emit(in);
    if (s <= fmi2Warning) {
        /* the FMI state goes with the slave's; unknown for states deserialised from bytes
           without our trailer: then only an error state is left for stepping */
        if (st->mode) in->mode = st->mode;
        else if (before == MODE_ERROR) in->mode = MODE_STEPPING;
        in->last_successful_time = st->last_successful_time;
        in->wants_to_terminate = st->wants_to_terminate;
    }
    return s;
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Instance *in = c;
    static const char *fn = "fmi2FreeFMUstate";
    if (!in) return fmi2Error;
    if (!FMUstate || !*FMUstate) return fmi2OK;
    long i = state_index(in, *FMUstate);
    if (i < 0) {
        (void)valid_state(in, fn, *FMUstate); /* says why */
        return fmi2Error;
    }
    if (Py_IsInitialized()) {
        drop_state(in, (size_t)i);
    } else { /* the host finalised Python: the objects are gone with it */
        free(in->states[i]);
        in->states[i] = in->states[--in->n_states];
    }
    *FMUstate = NULL;
    return fmi2OK;
}

/* The slave's bytes of a state, made once and kept with it; a new reference or NULL. */
static PyObject *state_bytes(Instance *in, State *st) {
    if (!st->bytes) {
        PyObject *r = PyObject_CallMethod(in->slave, "_fmu_state_to_bytes", "(O)", st->obj);
        if (!r) return NULL;
        if (!PyBytes_Check(r)) {
            PyObject *b = PyBytes_FromObject(r);
            Py_DECREF(r);
            if (!b) return NULL;
            r = b;
        }
        st->bytes = r;
    }
    return Py_NewRef(st->bytes);
}

FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    Instance *in = c;
    static const char *fn = "fmi2SerializedFMUstateSize";
    if (!in || !allowed(in, fn, ANY_BUT_FATAL, 1)) return fmi2Error;
    State *st = valid_state(in, fn, FMUstate);
    if (!st) return fmi2Error;
    if (!size) return null_argument(in, fn);
    PyGILState_STATE g = PyGILState_Ensure();
    PyObject *b = state_bytes(in, st);
    fmi2Status s;
    if (!b) {
        s = note_status(in, exception_status(in, fn));
    } else {
        *size = (size_t)PyBytes_GET_SIZE(b) + TRAILER_SIZE;
        Py_DECREF(b);
        drain_log_queue(in);
        s = fmi2OK;
    }
    PyGILState_Release(g);
    emit(in);
    return s;
}

FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                             size_t size) {
    Instance *in = c;
    static const char *fn = "fmi2SerializeFMUstate";
    if (!in || !allowed(in, fn, ANY_BUT_FATAL, 1)) return fmi2Error;
    State *st = valid_state(in, fn, FMUstate);
    if (!st) return fmi2Error;
    if (!serializedState) return null_argument(in, fn);
    PyGILState_STATE g = PyGILState_Ensure();
    PyObject *b = state_bytes(in, st);
    fmi2Status s = fmi2OK;
    if (!b) {
        s = note_status(in, exception_status(in, fn));
    } else {
        size_t n = (size_t)PyBytes_GET_SIZE(b);
        if (size != n + TRAILER_SIZE) {
            layer_message(in, fmi2Error, fn, "buffer of %zu bytes for a state of %zu bytes (see fmi2SerializedFMUstateSize)",
                          size, n + TRAILER_SIZE);
            s = fmi2Error;
        } else {
            char *t = serializedState + n;
            memcpy(serializedState, PyBytes_AS_STRING(b), n);
            memset(t, 0, TRAILER_SIZE);
            memcpy(t, &st->last_successful_time, sizeof(double));
            t[8] = (char)st->mode;
            t[9] = (char)st->wants_to_terminate;
            memcpy(t + 16, TRAILER_MAGIC, sizeof TRAILER_MAGIC);
        }
        Py_DECREF(b);
        drain_log_queue(in);
    }
    PyGILState_Release(g);
    emit(in);
    return s;
}

FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                               fmi2FMUstate *FMUstate) {
    Instance *in = c;
    static const char *fn = "fmi2DeSerializeFMUstate";
    if (!in || !allowed(in, fn, ANY_BUT_FATAL, 1)) return fmi2Error;
    if (!FMUstate || (size && !serializedState)) return null_argument(in, fn);
    State *st = NULL;
    if (*FMUstate && !(st = valid_state(in, fn, *FMUstate))) return fmi2Error;
    size_t n = size;
    int mode = 0, wants = 0;
    double time = 0.0;
    const char *t = size >= TRAILER_SIZE ? serializedState + size - TRAILER_SIZE : NULL;
    if (t && memcmp(t + 16, TRAILER_MAGIC, sizeof TRAILER_MAGIC) == 0) {
        n = size - TRAILER_SIZE;
        memcpy(&time, t, sizeof(double));
        mode = (unsigned char)t[8];
        wants = t[9] != 0;
        if (!(mode & ANY_BUT_FATAL) || (mode & (mode - 1))) mode = 0; /* not one valid state */
    }
    PyGILState_STATE g = PyGILState_Ensure();
    PyObject *bytes = PyBytes_FromStringAndSize(serializedState, (Py_ssize_t)n);
    PyObject *obj = bytes ? PyObject_CallMethod(in->slave, "_fmu_state_from_bytes", "(O)", bytes) : NULL;
    Py_XDECREF(bytes);
    fmi2Status s = obj ? store_state(in, fn, FMUstate, st, obj, mode, time, wants)
                       : note_status(in, exception_status(in, fn));
    PyGILState_Release(g);
    emit(in);
    return s;
}
