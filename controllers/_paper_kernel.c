/* One step of the paper's controller (PaperController.torques) in C.
 *
 * With the env's step kernel (wheelchair_env/_step_kernel.c) the closed loop's largest cost
 * was the controller's Python: about 53k instructions per act() on plain floats, against
 * 124k for a whole physics step. This module does the same arithmetic in C.
 *
 * It keeps no state of its own. The parts' Python objects stay the one place where the
 * controller's state lives: each call reads that state from the parts' instance dicts, works
 * on C doubles, and writes back exactly what the Python path writes (estimates, lags, nominal
 * models, the controller's _prev/_v/_last for `record`). So reading or changing a part between
 * steps, pickling, and switching to the Python path at any step all behave as before.
 *
 * Anything unusual returns None *before* anything is written, and PaperController takes the
 * Python path for that step, from the same state: a reading that is not finite (the missing-
 * channel rules), a part that has not started (the first step), a state value that is not a
 * float, an observation that is not a dict of float64 vectors, or any change to the set-up
 * since the kernel was built. For that, each step walks every part's instance dict (the walk
 * also collects the state values, so it costs less than looking them up): the same dict, the
 * same keys in the same order, and every entry that is not stepped state the very object it
 * was (a part reset on its own, a setting or a part replaced, an attribute added: all hand
 * back), each part's class still has the version tag it had (CPython gives a class a new
 * one whenever an attribute of it or of a base changes: a method patched on the class), and
 * the module functions the Python path calls are still the ones it had. The
 * configuration (gains, coefficients, limits) is read once, when the kernel is built at the
 * controller's reset, by controllers/compiled.py, which also decides which set-ups the
 * kernel covers.
 *
 * Bit for bit the Python path's numbers (tests/test_paper_kernel.py): the same IEEE operations
 * in the same order, compiled without floating-point contraction or fast-math (setup.py: no
 * fused multiply-add), libm's exp (what Python's math.exp calls), fabs and copysign. (Which NaN
 * an operation on two NaNs returns, sign and payload, follows the operand order each compiler
 * chose; no finite value depends on it.)
 * Module state is static (one interpreter; the GIL is held throughout).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>

/* ---- interned keys ------------------------------------------------------------------- */
enum {
    K_GYRO, K_ENCODER, K_ACCEL, K_PUSHRIM,                             /* observation */
    K_PREV, K_V, K_LAST,                                               /* controller */
    K_OMEGA_P, K_OMEGA_F, K_THETA_P, K_THETA_F, K_D_P, K_D_F,          /* observer */
    K_OMEGA_DIFF, K_THETA_DIFF, K_D_DIFF, K_STARTED, K_VALID, K_MEAN_GAIN,
    K_YL, K_YR, K_TL, K_TR, K_ALPHA, K_SAFETY, K_SPEED_FACTOR, K_LAG,  /* assistance */
    K_THETA_TIP,                                                       /* ratio laws */
    K_THETA_PREV, K_W, K_PERIODS, K_A, K_RADIUS,                       /* speed sources */
    K_WN, K_THN, K_E_PREV, K_R_PREV, K_U, K_W_HAT, K_K_TERM, K_E_BEFORE, K_D_TERM,
    K_D_BEFORE, K_PN, K_TH_HAT,                                        /* compensators */
    K_KERNEL, K_USE_KERNEL,                                            /* controller */
    N_KEYS
};

static const char *KEY_NAMES[N_KEYS] = {
    "gyro", "encoder", "accelerometer", "pushrim_torque",
    "_prev", "_v", "_last",
    "omega_p", "omega_f", "theta_p", "theta_f", "d_p", "d_f",
    "omega_diff", "theta_diff", "d_diff", "_started", "_valid", "_mean_gain",
    "_yl", "_yr", "_tl", "_tr", "alpha", "safety", "speed_factor", "_lag",
    "theta_tip",
    "_theta_prev", "_w", "_periods", "_a", "_radius",
    "_wn", "_thn", "_e_prev", "_r_prev", "_u", "_w_hat", "_k_term", "_e_before", "_d_term",
    "_d_before", "_pn", "_th_hat", "_kernel", "_use_kernel"};

static PyObject *keys[N_KEYS];

/* the parts, in this order; a part the controller does not have is not walked */
enum { P_CTRL, P_OBS, P_ASSIST, P_LAW, P_GATE, P_SPEED, P_COMP0, P_COMP1, N_PARTS };
static const char *PART_NAMES[N_PARTS] = {"controller", "observer", "assistance", "law",
                                          "gate_law", "speed", "compensator 0",
                                          "compensator 1"};

enum { LAW_CONSTANT, LAW_PHASE_PLANE };
enum { SPEED_OBSERVER, SPEED_ENCODER };
enum { COMP_GRAVITY, COMP_LATERAL };

/* The state entries of each kind of part: what a step reads or writes (the controller's own
 * kernel and its switch are left alone). Every other entry of a part's dict is its
 * configuration, checked by identity at every step. */
static const int STATE_CTRL[] = {K_PREV, K_V, K_LAST, K_KERNEL, K_USE_KERNEL, -1};
static const int STATE_OBS[] = {K_OMEGA_P, K_OMEGA_F, K_THETA_P, K_THETA_F, K_D_P, K_D_F,
                                K_OMEGA_DIFF, K_THETA_DIFF, K_D_DIFF, K_STARTED, K_VALID, -1};
static const int STATE_ASSIST[] = {K_YL, K_YR, K_TL, K_TR, K_ALPHA, K_SAFETY, K_SPEED_FACTOR,
                                   -1};
static const int STATE_LAW[] = {K_SAFETY, -1};
static const int STATE_NONE[] = {-1};
static const int STATE_ENCODER[] = {K_THETA_PREV, K_W, K_PERIODS, -1};
static const int STATE_GRAVITY[] = {K_WN, K_THN, K_E_PREV, K_R_PREV, K_U, K_W_HAT, K_K_TERM,
                                    K_E_BEFORE, K_D_TERM, K_D_BEFORE, K_STARTED, -1};
static const int STATE_LATERAL[] = {K_WN, K_THN, K_R_PREV, K_U, K_W_HAT, K_TH_HAT, K_STARTED,
                                    -1};

typedef struct {
    int kind, speed_cut, anti_windup;
    double pn[4];                    /* (a, c, gω, gθ) of the nominal model */
    double bd, jd, kd, lim, peak;    /* gravity: lim = |u| limit, peak = per wheel */
    double d_pole, d_span, d_gain;   /* gravity: the Jd·s term */
    double deadband;                 /* lateral */
} Comp;

/* One part: its instance dict as it was when the kernel was built, entry by entry. */
typedef struct {
    /* owned, NULL where the part is absent; for the controller both are borrowed (it holds
     * this kernel: owning it would make a cycle that only the cyclic collector frees), obj
     * taken from a weak reference at every call */
    PyObject *obj, *dict;
    int borrowed;
    Py_ssize_t n;                    /* entries */
    PyObject **key;                  /* n keys, in the dict's order (owned) */
    PyObject **value;                /* n configuration values (owned), NULL at state entries */
    signed char *slot;               /* n: the K_ key of a state entry, -1 for configuration */
    PyObject *cur[N_KEYS];           /* this step's state values (borrowed, by K_ key) */
} Part;

#define MAX_TYPES 12
#define MAX_METHODS 6
#define MAX_FUNCTIONS 8
#define MAX_CODES (MAX_TYPES * MAX_METHODS + MAX_FUNCTIONS)
#define MAX_WATCHED 4

/* A class the kernel stands for: the object's class must stay this one, and while its version
 * tag is the one recorded nothing of it changed (CPython gives a class a new tag whenever an
 * attribute of it or of a base changes). A new tag (a cache written into the class by pickle,
 * say) is adopted when, looked up raw (_PyType_Lookup: the MRO's dicts, no __get__, no code
 * run), the methods are the same objects, no data descriptor has come to shadow an entry of
 * the part's dict, and attribute access is what it was. */
typedef struct {
    PyObject *obj;                   /* owned; NULL: the controller (borrowed, see Part) */
    PyObject *type;                  /* owned */
    unsigned int tag;
    getattrofunc getattro;           /* the class's attribute access when built */
    setattrofunc setattro;
    int part;                        /* the part (or watched object) of this class, or -1 */
    int n;
    PyObject *name[MAX_METHODS], *attr[MAX_METHODS]; /* owned: the methods as looked up */
} TypeCheck;

/* A function whose code, defaults and keyword defaults must stay the same objects (replacing
 * __code__ in place, as autoreloaders do, changes neither its identity nor any class tag). */
typedef struct {
    PyObject *fn, *code, *defaults, *kwdefaults; /* owned (defaults may be NULL) */
} CodeCheck;

typedef struct {
    PyObject_HEAD
    Part part[N_PARTS + MAX_WATCHED]; /* the parts, then configuration objects walked too */
    int n_watched;
    PyObject *ctrl_ref;              /* a weak reference to the controller (owned) */
    TypeCheck types[MAX_TYPES];
    int n_types;
    CodeCheck codes[MAX_CODES];
    int n_codes;
    /* the module functions the Python path calls at every step: (module dict, name, the
     * function when built), owned; checked by identity at every step (one patched: hand back) */
    PyObject *fn_dict[MAX_FUNCTIONS], *fn_name[MAX_FUNCTIONS], *fn_obj[MAX_FUNCTIONS];
    int n_functions;
    PyObject *nan, *all_valid;       /* the Python path's NaN and _ALL_VALID objects (owned) */
    int has_observer, law, has_gate_law, has_limit, speed, gate_on, monotone, has_safety;
    int n_comp;
    double mean_coef[15], mean_gain[18], diff_coef[6], diff_gain[3];
    double lag[5];
    double law_theta_tip, law_beta, law_alpha_max, const_alpha, top;
    double gate_theta_tip, gate_beta;
    double limit_lo, limit_hi;
    double radius, enc_a, enc_dt;
    double peak;
    Comp comp[2];
} PaperKernel;

static void clear_part(Part *p) {
    for (Py_ssize_t j = 0; j < p->n; j++) {
        Py_XDECREF(p->key[j]);
        Py_XDECREF(p->value[j]);
    }
    PyMem_Free(p->key);
    PyMem_Free(p->value);
    PyMem_Free(p->slot);
    p->key = p->value = NULL;
    p->slot = NULL;
    p->n = 0;
    if (p->borrowed) {
        p->obj = p->dict = NULL;
        p->borrowed = 0;
    } else {
        Py_CLEAR(p->obj);
        Py_CLEAR(p->dict);
    }
}

static void clear(PaperKernel *self) {
    for (int i = 0; i < N_PARTS + MAX_WATCHED; i++) clear_part(&self->part[i]);
    self->n_watched = 0;
    Py_CLEAR(self->ctrl_ref);
    for (int i = 0; i < self->n_types; i++) {
        TypeCheck *t = &self->types[i];
        Py_CLEAR(t->obj);
        Py_CLEAR(t->type);
        for (int j = 0; j < t->n; j++) {
            Py_CLEAR(t->name[j]);
            Py_CLEAR(t->attr[j]);
        }
        t->n = 0;
    }
    self->n_types = 0;
    for (int i = 0; i < self->n_codes; i++) {
        CodeCheck *c = &self->codes[i];
        Py_CLEAR(c->fn);
        Py_CLEAR(c->code);
        Py_CLEAR(c->defaults);
        Py_CLEAR(c->kwdefaults);
    }
    self->n_codes = 0;
    for (int i = 0; i < self->n_functions; i++) {
        Py_CLEAR(self->fn_dict[i]);
        Py_CLEAR(self->fn_name[i]);
        Py_CLEAR(self->fn_obj[i]);
    }
    self->n_functions = 0;
    Py_CLEAR(self->nan);
    Py_CLEAR(self->all_valid);
}

/* The kernel borrows the controller and its dict (which holds the kernel), so it makes no
 * cycle with them; it still takes part in garbage collection, as any container should. */
static int PaperKernel_traverse(PaperKernel *self, visitproc visit, void *arg) {
    for (int i = 0; i < N_PARTS + MAX_WATCHED; i++) {
        Part *p = &self->part[i];
        if (!p->borrowed) {
            Py_VISIT(p->obj);
            Py_VISIT(p->dict);
        }
        for (Py_ssize_t j = 0; j < p->n; j++) {
            Py_VISIT(p->key[j]);
            Py_VISIT(p->value[j]);
        }
    }
    Py_VISIT(self->ctrl_ref);
    for (int i = 0; i < self->n_types; i++) {
        TypeCheck *t = &self->types[i];
        Py_VISIT(t->obj);
        Py_VISIT(t->type);
        for (int j = 0; j < t->n; j++) Py_VISIT(t->attr[j]);
    }
    for (int i = 0; i < self->n_codes; i++) {
        CodeCheck *c = &self->codes[i];
        Py_VISIT(c->fn);
        Py_VISIT(c->code);
        Py_VISIT(c->defaults);
        Py_VISIT(c->kwdefaults);
    }
    for (int i = 0; i < self->n_functions; i++) {
        Py_VISIT(self->fn_dict[i]);
        Py_VISIT(self->fn_name[i]);
        Py_VISIT(self->fn_obj[i]);
    }
    Py_VISIT(self->nan);
    Py_VISIT(self->all_valid);
    return 0;
}

static int PaperKernel_clear(PaperKernel *self) {
    clear(self);
    return 0;
}

static void PaperKernel_dealloc(PaperKernel *self) {
    PyObject_GC_UnTrack(self);
    clear(self);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

/* Record `obj`'s dict entry by entry: the entries named in `state` (which must all be there)
 * as state, every other as configuration. */
static int setup_part(Part *p, PyObject *obj, const int *state, const char *name,
                      int borrowed) {
    PyObject *d = PyObject_GenericGetDict(obj, NULL);
    if (d == NULL) return -1;
    if (borrowed) {
        p->borrowed = 1;
        p->obj = obj;
        p->dict = d;
        Py_DECREF(d); /* the object keeps it */
    } else {
        p->obj = Py_NewRef(obj);
        p->dict = d;
    }
    if (!PyDict_CheckExact(d)) {
        PyErr_Format(PyExc_TypeError, "the %s's __dict__ is not a dict", name);
        return -1;
    }
    Py_ssize_t n = PyDict_GET_SIZE(d), pos = 0, j = 0;
    p->key = PyMem_Calloc(n + 1, sizeof(PyObject *));
    p->value = PyMem_Calloc(n + 1, sizeof(PyObject *));
    p->slot = PyMem_Calloc(n + 1, 1);
    if (p->key == NULL || p->value == NULL || p->slot == NULL) {
        PyErr_NoMemory();
        return -1;
    }
    p->n = n;
    int seen[N_KEYS] = {0};
    PyObject *key, *value;
    while (PyDict_Next(d, &pos, &key, &value) && j < n) {
        p->key[j] = Py_NewRef(key);
        int s = -1;
        for (const int *q = state; *q >= 0; q++) {
            if (key == keys[*q]
                || (PyUnicode_Check(key) && PyUnicode_Compare(key, keys[*q]) == 0)) {
                s = *q;
                break;
            }
        }
        p->slot[j] = (signed char)s;
        if (s < 0)
            p->value[j] = Py_NewRef(value);
        else
            seen[s] = 1;
        j++;
    }
    for (const int *q = state; *q >= 0; q++) {
        if (!seen[*q]) {
            PyErr_Format(PyExc_ValueError, "the %s has no %s (not reset?)", name,
                         KEY_NAMES[*q]);
            return -1;
        }
    }
    return 0;
}

/* ---- configuration (read once) -------------------------------------------------------- */
static int cfg_item(PyObject *cfg, const char *name, PyObject **out) {
    *out = PyDict_GetItemString(cfg, name); /* borrowed */
    if (*out == NULL) {
        PyErr_Format(PyExc_KeyError, "kernel configuration lacks %s", name);
        return -1;
    }
    return 0;
}

static int cfg_double(PyObject *cfg, const char *name, double *out) {
    PyObject *v;
    if (cfg_item(cfg, name, &v) < 0) return -1;
    if (!PyFloat_CheckExact(v)) {
        PyErr_Format(PyExc_TypeError, "kernel configuration %s must be a float", name);
        return -1;
    }
    *out = PyFloat_AS_DOUBLE(v);
    return 0;
}

static int cfg_int(PyObject *cfg, const char *name, int *out) {
    PyObject *v;
    if (cfg_item(cfg, name, &v) < 0) return -1;
    long x = PyLong_AsLong(v);
    if (x == -1 && PyErr_Occurred()) return -1;
    *out = (int)x;
    return 0;
}

static int cfg_doubles(PyObject *cfg, const char *name, double *out, Py_ssize_t n) {
    PyObject *v;
    if (cfg_item(cfg, name, &v) < 0) return -1;
    if (!PyTuple_CheckExact(v) || PyTuple_GET_SIZE(v) != n) {
        PyErr_Format(PyExc_ValueError, "kernel configuration %s must be a tuple of %zd floats",
                     name, n);
        return -1;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *x = PyTuple_GET_ITEM(v, i);
        if (!PyFloat_CheckExact(x)) {
            PyErr_Format(PyExc_TypeError, "kernel configuration %s[%zd] must be a float", name,
                         i);
            return -1;
        }
        out[i] = PyFloat_AS_DOUBLE(x);
    }
    return 0;
}

static int read_comp(PyObject *cfg, int i, Comp *c) {
    char name[32];
#define CFG(field) (snprintf(name, sizeof name, "comp%d_%s", i, #field), name)
    if (cfg_int(cfg, CFG(kind), &c->kind) < 0 || cfg_int(cfg, CFG(speed_cut), &c->speed_cut) < 0
        || cfg_int(cfg, CFG(anti_windup), &c->anti_windup) < 0
        || cfg_doubles(cfg, CFG(pn), c->pn, 4) < 0 || cfg_double(cfg, CFG(bd), &c->bd) < 0
        || cfg_double(cfg, CFG(kd), &c->kd) < 0 || cfg_double(cfg, CFG(peak), &c->peak) < 0)
        return -1;
    if (c->kind == COMP_GRAVITY) {
        if (cfg_double(cfg, CFG(jd), &c->jd) < 0 || cfg_double(cfg, CFG(lim), &c->lim) < 0
            || cfg_double(cfg, CFG(d_pole), &c->d_pole) < 0
            || cfg_double(cfg, CFG(d_span), &c->d_span) < 0
            || cfg_double(cfg, CFG(d_gain), &c->d_gain) < 0)
            return -1;
    } else if (c->kind == COMP_LATERAL) {
        if (cfg_double(cfg, CFG(deadband), &c->deadband) < 0) return -1;
    } else {
        PyErr_Format(PyExc_ValueError, "compensator %d: unknown kind %d", i, c->kind);
        return -1;
    }
#undef CFG
    return 0;
}

/* PaperKernel(parts, watched, types, functions, config, nan, all_valid)
 *   parts: 8 objects or None, in the order of PART_NAMES (their __dict__s are walked);
 *   watched: configuration objects the Python path reads at every step (a constant ratio, the
 *            speed limit, the gravity parameters): walked too, with no state;
 *   types: (object, (method name, ...)) pairs: the classes checked at every step (TypeCheck);
 *   functions: (module dict, name, function) triples, checked by identity at every step;
 *   config: a dict of the constants (controllers/compiled.py writes it);
 *   nan, all_valid: the objects the Python path stores for an unknown speed and all channels
 *   valid. A failed (re)build leaves the kernel as it was. */
static int PaperKernel_init(PaperKernel *self, PyObject *args, PyObject *kwds) {
    PyObject *parts, *watched, *types, *functions, *cfg, *nan, *all_valid;
    if (kwds != NULL && PyDict_GET_SIZE(kwds) > 0) {
        PyErr_SetString(PyExc_TypeError, "PaperKernel takes positional arguments only");
        return -1;
    }
    if (!PyArg_ParseTuple(args, "O!O!O!O!O!O!O!", &PyTuple_Type, &parts, &PyTuple_Type,
                          &watched, &PyTuple_Type, &types, &PyTuple_Type, &functions,
                          &PyDict_Type, &cfg, &PyFloat_Type, &nan, &PyLong_Type, &all_valid))
        return -1;
    if (PyTuple_GET_SIZE(watched) > MAX_WATCHED) {
        PyErr_Format(PyExc_ValueError, "watched must have at most %d items", MAX_WATCHED);
        return -1;
    }
    if (PyTuple_GET_SIZE(functions) > MAX_FUNCTIONS) {
        PyErr_Format(PyExc_ValueError, "functions must have at most %d items", MAX_FUNCTIONS);
        return -1;
    }
    if (PyTuple_GET_SIZE(parts) != N_PARTS) {
        PyErr_Format(PyExc_ValueError, "parts must have %d items", N_PARTS);
        return -1;
    }
    if (PyTuple_GET_SIZE(types) > MAX_TYPES) {
        PyErr_Format(PyExc_ValueError, "types must have at most %d items", MAX_TYPES);
        return -1;
    }
    PaperKernel k;
    memset(&k, 0, sizeof k);
    if (cfg_int(cfg, "has_observer", &k.has_observer) < 0 || cfg_int(cfg, "law", &k.law) < 0
        || cfg_int(cfg, "has_gate_law", &k.has_gate_law) < 0
        || cfg_int(cfg, "has_limit", &k.has_limit) < 0 || cfg_int(cfg, "speed", &k.speed) < 0
        || cfg_int(cfg, "gate_on", &k.gate_on) < 0 || cfg_int(cfg, "monotone", &k.monotone) < 0
        || cfg_int(cfg, "has_safety", &k.has_safety) < 0
        || cfg_int(cfg, "n_comp", &k.n_comp) < 0 || cfg_doubles(cfg, "lag", k.lag, 5) < 0
        || cfg_double(cfg, "peak", &k.peak) < 0 || cfg_double(cfg, "top", &k.top) < 0)
        return -1;
    if (k.n_comp < 0 || k.n_comp > 2 || (k.n_comp > 0 && !k.has_observer)) {
        PyErr_SetString(PyExc_ValueError, "n_comp must be 0 (or up to 2 with an observer)");
        return -1;
    }
    if (k.has_observer
        && (cfg_doubles(cfg, "mean_coef", k.mean_coef, 15) < 0
            || cfg_doubles(cfg, "mean_gain", k.mean_gain, 18) < 0
            || cfg_doubles(cfg, "diff_coef", k.diff_coef, 6) < 0
            || cfg_doubles(cfg, "diff_gain", k.diff_gain, 3) < 0))
        return -1;
    if (k.law == LAW_PHASE_PLANE) {
        if (cfg_double(cfg, "law_theta_tip", &k.law_theta_tip) < 0
            || cfg_double(cfg, "law_beta", &k.law_beta) < 0
            || cfg_double(cfg, "law_alpha_max", &k.law_alpha_max) < 0)
            return -1;
    } else if (k.law == LAW_CONSTANT) {
        if (cfg_double(cfg, "const_alpha", &k.const_alpha) < 0) return -1;
    } else {
        PyErr_Format(PyExc_ValueError, "unknown law %d", k.law);
        return -1;
    }
    if (k.has_gate_law && (cfg_double(cfg, "gate_theta_tip", &k.gate_theta_tip) < 0
                           || cfg_double(cfg, "gate_beta", &k.gate_beta) < 0))
        return -1;
    if (k.has_limit) {
        if (cfg_double(cfg, "limit_lo", &k.limit_lo) < 0
            || cfg_double(cfg, "limit_hi", &k.limit_hi) < 0 || cfg_int(cfg, "speed", &k.speed) < 0
            || cfg_double(cfg, "radius", &k.radius) < 0)
            return -1;
        if (k.speed == SPEED_ENCODER) {
            if (cfg_double(cfg, "enc_a", &k.enc_a) < 0 || cfg_double(cfg, "enc_dt", &k.enc_dt) < 0)
                return -1;
        } else if (k.speed != SPEED_OBSERVER || !k.has_observer) {
            PyErr_SetString(PyExc_ValueError, "speed must be the encoder's, or the observer's "
                                              "with an observer");
            return -1;
        }
    }
    for (int i = 0; i < k.n_comp; i++)
        if (read_comp(cfg, i, &k.comp[i]) < 0) return -1;

    /* the parts that must be present, and the state entries of each */
    int need[N_PARTS] = {1, k.has_observer, 1, k.law == LAW_PHASE_PLANE, k.has_gate_law,
                         k.has_limit, k.n_comp > 0, k.n_comp > 1};
    const int *state[N_PARTS] = {
        STATE_CTRL, STATE_OBS, STATE_ASSIST, STATE_LAW, STATE_LAW,
        k.speed == SPEED_ENCODER ? STATE_ENCODER : STATE_NONE,
        k.comp[0].kind == COMP_GRAVITY ? STATE_GRAVITY : STATE_LATERAL,
        k.comp[1].kind == COMP_GRAVITY ? STATE_GRAVITY : STATE_LATERAL};
    for (int i = 0; i < N_PARTS; i++) {
        PyObject *part = PyTuple_GET_ITEM(parts, i);
        if (!need[i]) continue;
        if (part == Py_None) {
            PyErr_Format(PyExc_ValueError, "the %s is needed by this configuration",
                         PART_NAMES[i]);
            goto fail;
        }
        if (setup_part(&k.part[i], part, state[i], PART_NAMES[i], i == P_CTRL) < 0) goto fail;
        for (int m = 0; m < i; m++) { /* one object (or dict) as two parts: read twice */
            if (k.part[m].obj == part || k.part[m].dict == k.part[i].dict) {
                PyErr_Format(PyExc_ValueError, "the %s is also the %s", PART_NAMES[i],
                             PART_NAMES[m]);
                goto fail;
            }
        }
    }
    if ((k.ctrl_ref = PyWeakref_NewRef(PyTuple_GET_ITEM(parts, P_CTRL), NULL)) == NULL)
        goto fail;
    for (Py_ssize_t i = 0; i < PyTuple_GET_SIZE(watched); i++) {
        if (setup_part(&k.part[N_PARTS + i], PyTuple_GET_ITEM(watched, i), STATE_NONE,
                       "watched configuration", 0) < 0)
            goto fail;
        k.n_watched++;
    }
    for (Py_ssize_t i = 0; i < PyTuple_GET_SIZE(types); i++) {
        PyObject *obj, *names;
        PyObject *item = PyTuple_GET_ITEM(types, i);
        if (!PyTuple_Check(item)) {
            PyErr_SetString(PyExc_TypeError, "types must be (object, method names) pairs");
            goto fail;
        }
        if (!PyArg_ParseTuple(item, "OO!", &obj, &PyTuple_Type, &names)) goto fail;
        if (PyTuple_GET_SIZE(names) > MAX_METHODS) {
            PyErr_Format(PyExc_ValueError, "at most %d methods per class", MAX_METHODS);
            goto fail;
        }
        TypeCheck *t = &k.types[k.n_types++];
        t->obj = obj == PyTuple_GET_ITEM(parts, P_CTRL) ? NULL : Py_NewRef(obj);
        t->type = Py_NewRef((PyObject *)Py_TYPE(obj));
        t->getattro = Py_TYPE(obj)->tp_getattro;
        t->setattro = Py_TYPE(obj)->tp_setattro;
        t->part = -1;
        for (int m = 0; m < N_PARTS + k.n_watched; m++)
            if (k.part[m].obj == obj) t->part = m;
        for (Py_ssize_t j = 0; j < PyTuple_GET_SIZE(names); j++) {
            PyObject *name = PyTuple_GET_ITEM(names, j);
            if (!PyUnicode_Check(name)) {
                PyErr_SetString(PyExc_TypeError, "method names must be str");
                goto fail;
            }
            /* raw, as revalidate() looks; it also gives the class a version tag */
            PyObject *attr = _PyType_Lookup(Py_TYPE(obj), name);
            if (attr == NULL) {
                if (!PyErr_Occurred())
                    PyErr_Format(PyExc_AttributeError, "%s has no %U", Py_TYPE(obj)->tp_name,
                                 name);
                goto fail;
            }
            Py_INCREF(attr);
            t->name[t->n] = Py_NewRef(name);
            t->attr[t->n++] = attr;
            PyObject *fn = attr;
            if (!PyFunction_Check(fn)) { /* a property: its getter */
                fn = PyObject_GetAttrString(attr, "fget");
                if (fn == NULL) goto fail;
                Py_DECREF(fn); /* the property keeps it */
                if (!PyFunction_Check(fn)) {
                    PyErr_Format(PyExc_TypeError, "%R is not a function or property", attr);
                    goto fail;
                }
            }
            if (k.n_codes >= MAX_CODES) {
                PyErr_SetString(PyExc_ValueError, "too many functions to check");
                goto fail;
            }
            CodeCheck *c = &k.codes[k.n_codes++];
            c->fn = Py_NewRef(fn);
            c->code = Py_NewRef(PyFunction_GET_CODE(fn));
            c->defaults = Py_XNewRef(PyFunction_GET_DEFAULTS(fn));
            c->kwdefaults = Py_XNewRef(PyFunction_GET_KW_DEFAULTS(fn));
        }
        PyTypeObject *tp = (PyTypeObject *)t->type;
        (void)_PyType_Lookup(tp, keys[K_KERNEL]); /* a lookup gives the class a version tag */
        if (tp->tp_version_tag == 0) {
            PyErr_Format(PyExc_ValueError, "class %s has no version tag", tp->tp_name);
            goto fail;
        }
        t->tag = tp->tp_version_tag;
    }
    for (Py_ssize_t i = 0; i < PyTuple_GET_SIZE(functions); i++) {
        PyObject *f = PyTuple_GET_ITEM(functions, i), *d, *name, *fn;
        if (!PyTuple_Check(f) || !PyArg_ParseTuple(f, "O!UO", &PyDict_Type, &d, &name, &fn)) {
            if (!PyErr_Occurred())
                PyErr_SetString(PyExc_TypeError, "functions must be (dict, str, object) triples");
            goto fail;
        }
        if (!PyFunction_Check(fn) || k.n_codes >= MAX_CODES) {
            PyErr_SetString(PyExc_TypeError, "functions must name Python functions");
            goto fail;
        }
        k.fn_dict[k.n_functions] = Py_NewRef(d);
        k.fn_name[k.n_functions] = Py_NewRef(name);
        k.fn_obj[k.n_functions++] = Py_NewRef(fn);
        CodeCheck *c = &k.codes[k.n_codes++];
        c->fn = Py_NewRef(fn);
        c->code = Py_NewRef(PyFunction_GET_CODE(fn));
        c->defaults = Py_XNewRef(PyFunction_GET_DEFAULTS(fn));
        c->kwdefaults = Py_XNewRef(PyFunction_GET_KW_DEFAULTS(fn));
    }
    k.nan = Py_NewRef(nan);
    k.all_valid = Py_NewRef(all_valid);

    /* swap the new state in first, then release the old: releasing may run any code (a
     * __del__, a collection), which must only ever see a whole kernel */
    PaperKernel old;
    memcpy((char *)&old + sizeof(PyObject), (char *)self + sizeof(PyObject),
           sizeof(PaperKernel) - sizeof(PyObject));
    memcpy((char *)self + sizeof(PyObject), (char *)&k + sizeof(PyObject),
           sizeof(PaperKernel) - sizeof(PyObject));
    clear(&old);
    return 0;
fail:
    clear(&k);
    return -1;
}

/* ---- per-step helpers ----------------------------------------------------------------- */
#define BAIL 1 /* take the Python path (no exception set) */

/* A float state value: 0, or BAIL when it is not an exact float. */
static inline int get(const Part *p, int key, double *out) {
    PyObject *v = p->cur[key];
    if (!PyFloat_CheckExact(v)) return BAIL;
    *out = PyFloat_AS_DOUBLE(v);
    return 0;
}

/* BAIL unless the part has started (its _started is True). */
static inline int started(const Part *p) { return p->cur[K_STARTED] == Py_True ? 0 : BAIL; }

/* Walk the part's dict: BAIL unless it is the same dict with the same keys in the same order
 * and every configuration entry the same object; the state entries into cur. (The
 * controller's dict, borrowed, step() has already compared with its current one and holds.) */
static inline int walk(Part *p) {
    PyObject *d = p->dict;
    if (!p->borrowed) { /* __dict__ not replaced */
        PyObject *now = PyObject_GenericGetDict(p->obj, NULL);
        if (now == NULL) return -1;
        Py_DECREF(now);
        if (now != d) return BAIL;
    }
    if (PyDict_GET_SIZE(d) != p->n) return BAIL;
    Py_ssize_t pos = 0, j = 0;
    PyObject *key, *value;
    while (PyDict_Next(d, &pos, &key, &value)) {
        if (j >= p->n || key != p->key[j]) return BAIL;
        int s = p->slot[j];
        if (s < 0) {
            if (value != p->value[j]) return BAIL;
        } else {
            p->cur[s] = value;
        }
        j++;
    }
    return 0;
}

static inline int put(PyObject *d, int key, double value) {
    PyObject *v = PyFloat_FromDouble(value);
    if (v == NULL) return -1;
    int rc = PyDict_SetItem(d, keys[key], v);
    Py_DECREF(v);
    return rc;
}

static inline int put_obj(PyObject *d, int key, PyObject *v) {
    return PyDict_SetItem(d, keys[key], v);
}

/* the observation's vector `key`: float64, 1-d, length n (any stride); BAIL otherwise */
static inline int vector(PyObject *obs, int key, Py_ssize_t n, char **data, npy_intp *stride) {
    PyObject *v = PyDict_GetItemWithError(obs, keys[key]);
    if (v == NULL) return PyErr_Occurred() ? -1 : BAIL;
    if (!PyArray_CheckExact(v)) return BAIL; /* a subclass (masked array) may mean more */
    PyArrayObject *a = (PyArrayObject *)v;
    if (PyArray_TYPE(a) != NPY_DOUBLE || !PyArray_ISNOTSWAPPED(a) || !PyArray_ISALIGNED(a)
        || PyArray_NDIM(a) != 1 || PyArray_DIM(a, 0) != n)
        return BAIL;
    *data = PyArray_BYTES(a);
    *stride = PyArray_STRIDE(a, 0);
    return 0;
}
#define AT(data, stride, i) (*(double *)((data) + (i) * (stride)))

static inline double clip(double x, double peak) {
    return x > peak ? peak : (x < -peak ? -peak : x);
}

/* phase_plane.alpha_law(φ, ωp, 1.0, β) */
static inline double safety_law(double phi, double omega_p, double beta) {
    if (!(phi < 0.0 && omega_p - omega_p == 0.0)) return 0.0;
    if (omega_p <= 0.0) return 1.0;
    return 1.0 * exp(beta * omega_p / phi);
}

/* composed._delivered */
static inline double delivered(double total, double assist, double comp, double peak) {
    if (comp == 0.0) return 1.0;
    double a = clip(assist, peak);
    double f = (total - a) / comp;
    return f < 0.0 ? 0.0 : (f > 1.0 ? 1.0 : f);
}

/* the state of a compensator, as GravityCompensator / LateralCompensator keep it */
typedef struct {
    double wn, thn, e_prev, r_prev, u, w_hat, k_term, e_before, d_term, d_before, th_hat;
} CompState;

static int load_comp(const Part *d, const Comp *c, CompState *s) {
    int rc;
    if ((rc = started(d)) || (rc = get(d, K_WN, &s->wn)) || (rc = get(d, K_THN, &s->thn))
        || (rc = get(d, K_R_PREV, &s->r_prev)) || (rc = get(d, K_U, &s->u))
        || (rc = get(d, K_W_HAT, &s->w_hat)))
        return rc;
    if (c->kind == COMP_GRAVITY) {
        if ((rc = get(d, K_E_PREV, &s->e_prev)) || (rc = get(d, K_K_TERM, &s->k_term))
            || (rc = get(d, K_E_BEFORE, &s->e_before)) || (rc = get(d, K_D_TERM, &s->d_term))
            || (rc = get(d, K_D_BEFORE, &s->d_before)))
            return rc;
    } else if ((rc = get(d, K_TH_HAT, &s->th_hat))) {
        return rc;
    }
    return 0;
}

static int store_comp(PyObject *d, const Comp *c, const CompState *s) { /* d: the dict */
    if (put(d, K_WN, s->wn) < 0 || put(d, K_THN, s->thn) < 0 || put(d, K_R_PREV, s->r_prev) < 0
        || put(d, K_U, s->u) < 0 || put(d, K_W_HAT, s->w_hat) < 0)
        return -1;
    if (c->kind == COMP_GRAVITY)
        return (put(d, K_E_PREV, s->e_prev) < 0 || put(d, K_K_TERM, s->k_term) < 0
                || put(d, K_E_BEFORE, s->e_before) < 0 || put(d, K_D_TERM, s->d_term) < 0
                || put(d, K_D_BEFORE, s->d_before) < 0) ? -1 : 0;
    return put(d, K_TH_HAT, s->th_hat);
}

/* GravityCompensator._back_calculate */
static inline void back_calculate(const Comp *c, CompState *s, double u_applied) {
    double g = c->d_gain;
    double gain = c->bd + g;
    if (gain <= 0.0 || !isfinite(s->w_hat)) return;
    double d_rest = c->d_pole * s->d_before - g * s->e_before;
    double e = (u_applied - s->k_term - d_rest) / gain;
    s->e_prev = e;
    s->d_term = d_rest + g * e;
    s->wn = s->w_hat + e;
}

/* GravityCompensator.torque (direct form) → u; the torque per wheel is (u/2, u/2) */
static inline void gravity_torque(const Comp *c, CompState *s, double omega_hat,
                                  double theta_hat, double pl, double pr, double al, double ar,
                                  double *tl, double *tr) {
    double lim = c->lim;
    double r = pl + pr + s->r_prev;
    double peak = c->peak;
    al = clip(al, peak);
    ar = clip(ar, peak);
    s->r_prev = al + ar;
    double wn = s->wn;
    s->wn = c->pn[0] * wn + c->pn[2] * r;
    s->thn = s->thn + c->pn[1] * wn + c->pn[3] * r;
    double e = s->wn - omega_hat;
    double e_prev = s->e_before = s->e_prev;
    double d_prev = s->d_before = s->d_term;
    double d_term = s->d_term = c->d_pole * d_prev + c->jd * ((e - e_prev) / c->d_span);
    s->e_prev = e;
    s->w_hat = omega_hat;
    double kd = c->kd;
    double k_term = s->k_term = kd > 0.0 ? kd * (s->thn - theta_hat) : 0.0;
    double u = c->bd * e + d_term + k_term;
    if (!(-lim < u && u < lim)) {
        if (u - u != 0.0) {
            u = 0.0;
            if (s->d_term - s->d_term != 0.0) s->d_term = 0.0;
        } else if (u > lim || u < -lim) {
            u = u > lim ? lim : -lim;
            back_calculate(c, s, u);
        }
    }
    s->u = u;
    double half = 0.5 * u;
    *tl = half;
    *tr = half;
}

/* GravityCompensator.applied */
static inline void gravity_applied(const Comp *c, CompState *s, double left, double right) {
    double u_applied = left + right;
    if (u_applied != s->u && c->anti_windup) {
        back_calculate(c, s, u_applied);
        s->u = u_applied;
    }
}

static inline void lateral_rescale(CompState *s, double lam) {
    s->wn = s->w_hat + lam * (s->wn - s->w_hat);
    s->thn = s->th_hat + lam * (s->thn - s->th_hat);
}

/* LateralCompensator.torque → (u, −u) */
static inline void lateral_torque(const Comp *c, CompState *s, double w_hat, double th_hat,
                                  double pl, double pr, double al, double ar, double *tl,
                                  double *tr) {
    double db = c->deadband;
    double p = 0.5 * (pl - pr);
    int steering = p > db || p < -db || !c->anti_windup;
    double r = steering ? p + s->r_prev : 0.0;
    r = r > db ? r - db : (r < -db ? r + db : 0.0);
    double wn = s->wn;
    double thn = s->thn + c->pn[1] * wn + c->pn[3] * r;
    wn = c->pn[0] * wn + c->pn[2] * r;
    s->wn = wn;
    s->thn = thn;
    s->w_hat = w_hat;
    s->th_hat = th_hat;
    s->r_prev = 0.5 * (al - ar);
    double u = c->kd * (thn - th_hat) + c->bd * (wn - w_hat);
    if (u != u) {
        s->u = 0.0;
        *tl = *tr = 0.0;
        return;
    }
    double peak = c->peak;
    if (u > peak || u < -peak) {
        double lam = peak / fabs(u);
        lateral_rescale(s, lam);
        u *= lam;
    }
    s->u = u;
    *tl = u;
    *tr = -u;
}

/* LateralCompensator.applied */
static inline void lateral_applied(const Comp *c, CompState *s, double left, double right) {
    double u = s->u;
    if (u == 0.0 || !c->anti_windup) return;
    double lam = 0.5 * (left - right) / u;
    if (lam >= 1.0) return;
    lam = lam > 0.0 ? lam : 0.0;
    lateral_rescale(s, lam);
    s->u = lam * u;
}

/* ---- the step ------------------------------------------------------------------------- */

/* A class check that failed on its tag: adopt the new tag when nothing that matters changed
 * (TypeCheck). Raw lookups only: no code runs. 0 or BAIL. */
static int revalidate(PaperKernel *self, TypeCheck *t) {
    PyTypeObject *tp = (PyTypeObject *)t->type;
    if (tp->tp_getattro != t->getattro || tp->tp_setattro != t->setattro) return BAIL;
    for (int j = 0; j < t->n; j++)
        if (_PyType_Lookup(tp, t->name[j]) != t->attr[j]) return BAIL;
    if (t->part >= 0) { /* no data descriptor over an instance entry (it would win) */
        const Part *p = &self->part[t->part];
        for (Py_ssize_t j = 0; j < p->n; j++) {
            PyObject *attr = _PyType_Lookup(tp, p->key[j]);
            if (attr != NULL && Py_TYPE(attr)->tp_descr_set != NULL) return BAIL;
        }
    }
    if (PyErr_Occurred()) PyErr_Clear(); /* (a lookup never raises; be sure) */
    if (tp->tp_version_tag == 0) return BAIL; /* the lookups assign one when they can */
    t->tag = tp->tp_version_tag;
    return 0;
}

static PyObject *step(PaperKernel *self, PyObject *ctrl, PyObject *observation);

/* kernel(observation) -> (left, right) motor torques, N·m, or None: take the Python path. */
static PyObject *PaperKernel_call(PaperKernel *self, PyObject *args, PyObject *kwds) {
    PyObject *observation;
    if (kwds != NULL && PyDict_GET_SIZE(kwds) > 0) {
        PyErr_SetString(PyExc_TypeError, "PaperKernel takes the observation only");
        return NULL;
    }
    if (!PyArg_ParseTuple(args, "O", &observation)) return NULL;
    if (self->ctrl_ref == NULL) {
        PyErr_SetString(PyExc_RuntimeError, "PaperKernel was never initialised");
        return NULL;
    }
    /* the controller, held for the call (the kernel itself only borrows it) */
#if PY_VERSION_HEX >= 0x030D0000
    PyObject *ctrl;
    if (PyWeakref_GetRef(self->ctrl_ref, &ctrl) < 0) return NULL;
#else
    PyObject *ctrl = PyWeakref_GetObject(self->ctrl_ref);
    if (ctrl == NULL) return NULL;
    ctrl = ctrl == Py_None ? NULL : Py_NewRef(ctrl);
#endif
    if (ctrl == NULL) {
        PyErr_SetString(PyExc_RuntimeError, "the controller of this PaperKernel is gone");
        return NULL;
    }
    self->part[P_CTRL].obj = ctrl;
    PyObject *out = step(self, ctrl, observation);
    Py_DECREF(ctrl);
    return out;
}

/* What a step allocates before it borrows any state (an allocation of a container may start
 * a collection, which may run any code), and what it holds until it is done. */
#define MAX_GRAVE 128
typedef struct {
    PyObject *out, *assist, *comps, *last, *pair[2];
    PyObject *held[N_PARTS + MAX_WATCHED];
    PyObject *grave[MAX_GRAVE];
    int n_grave;
} Box;

static inline int fill_pair(PyObject *t, double a, double b) {
    PyObject *x = PyFloat_FromDouble(a), *y = PyFloat_FromDouble(b);
    if (x == NULL || y == NULL) {
        Py_XDECREF(x);
        Py_XDECREF(y);
        return -1;
    }
    PyTuple_SET_ITEM(t, 0, x);
    PyTuple_SET_ITEM(t, 1, y);
    return 0;
}

#define CTRY(expr)                                                                           \
    do {                                                                                     \
        int rc_ = (expr);                                                                    \
        if (rc_ != 0) return rc_;                                                            \
    } while (0)

static int core(PaperKernel *self, PyObject *ctrl, PyObject *observation, Box *b);

static PyObject *step(PaperKernel *self, PyObject *ctrl, PyObject *observation) {
    /* First what may run Python code (a dict lookup can call a key's __eq__), before any
     * borrowed state is taken: the module functions, then the observation (every key an
     * exact str, so that its four lookups run none). */
    for (int i = 0; i < self->n_functions; i++) {
        PyObject *fn = PyDict_GetItemWithError(self->fn_dict[i], self->fn_name[i]);
        if (fn != self->fn_obj[i]) {
            if (fn == NULL && PyErr_Occurred()) return NULL;
            Py_RETURN_NONE;
        }
    }
    for (int i = 0; i < self->n_codes; i++) {
        const CodeCheck *c = &self->codes[i];
        if (PyFunction_GET_CODE(c->fn) != c->code
            || PyFunction_GET_DEFAULTS(c->fn) != c->defaults
            || PyFunction_GET_KW_DEFAULTS(c->fn) != c->kwdefaults)
            Py_RETURN_NONE;
    }
    if (!PyDict_CheckExact(observation)) Py_RETURN_NONE;
    {
        Py_ssize_t pos = 0;
        PyObject *key, *value;
        while (PyDict_Next(observation, &pos, &key, &value))
            if (!PyUnicode_CheckExact(key)) Py_RETURN_NONE;
    }
    /* allocate, and hold every dict (the controller's only if it is still its dict) */
    Box b;
    memset(&b, 0, sizeof b);
    PyObject *result = NULL;
    b.out = PyTuple_New(2);
    b.assist = PyTuple_New(2);
    b.comps = PyList_New(self->n_comp);
    b.last = PyTuple_New(8);
    if (b.out == NULL || b.assist == NULL || b.comps == NULL || b.last == NULL) goto done;
    for (int i = 0; i < self->n_comp; i++)
        if ((b.pair[i] = PyTuple_New(2)) == NULL) goto done;
    PyObject *d = PyObject_GenericGetDict(ctrl, NULL);
    if (d == NULL) goto done;
    b.held[P_CTRL] = d;
    if (d != self->part[P_CTRL].dict) { /* __dict__ replaced: compared before any read */
        result = Py_NewRef(Py_None);
        goto done;
    }
    for (int i = 1; i < N_PARTS + self->n_watched; i++)
        if (self->part[i].dict != NULL) b.held[i] = Py_NewRef(self->part[i].dict);
    int rc = core(self, ctrl, observation, &b);
    if (rc == 0) {
        result = b.out;
        b.out = NULL;
    } else if (rc > 0) {
        result = Py_NewRef(Py_None);
    }
done:
    Py_XDECREF(b.out);
    Py_XDECREF(b.assist);
    Py_XDECREF(b.comps);
    Py_XDECREF(b.last);
    Py_XDECREF(b.pair[0]);
    Py_XDECREF(b.pair[1]);
    for (int i = 0; i < b.n_grave; i++) Py_DECREF(b.grave[i]);
    for (int i = 0; i < N_PARTS + MAX_WATCHED; i++) Py_XDECREF(b.held[i]);
    return result;
}

static int core(PaperKernel *self, PyObject *ctrl, PyObject *observation, Box *b) {
    /* measurements.read_signals (finite readings only) */
    char *g_, *e_, *a_, *p_;
    npy_intp gs, es, as, ps;
    CTRY(vector(observation, K_GYRO, 3, &g_, &gs));
    CTRY(vector(observation, K_ENCODER, 2, &e_, &es));
    CTRY(vector(observation, K_ACCEL, 3, &a_, &as));
    CTRY(vector(observation, K_PUSHRIM, 2, &p_, &ps));
    double w = -AT(g_, gs, 1), el = AT(e_, es, 0), er = AT(e_, es, 1), acc = AT(a_, as, 0);
    double pl = AT(p_, ps, 0), pr = AT(p_, ps, 1);

    /* an unchanged set-up: the classes, then every part's dict the same but for its state */
    for (int i = 0; i < self->n_types; i++) {
        TypeCheck *t = &self->types[i];
        PyObject *obj = t->obj != NULL ? t->obj : ctrl;
        if ((PyObject *)Py_TYPE(obj) != t->type) return BAIL; /* __class__ assigned */
        if (((PyTypeObject *)t->type)->tp_version_tag != t->tag) CTRY(revalidate(self, t));
    }
    for (int i = 0; i < N_PARTS + self->n_watched; i++)
        if (self->part[i].obj != NULL) CTRY(walk(&self->part[i]));
    double s = w + el + er + acc;
    if (s - s != 0.0) return BAIL;
    s = pl + pr;
    if (s - s != 0.0) return BAIL;

    const Part *pc = &self->part[P_CTRL], *po = &self->part[P_OBS], *pa = &self->part[P_ASSIST];
    PyObject *dc = pc->dict, *dobs = po->dict, *da = pa->dict;
    /* the observer: KalmanObserver.step_values, steady-state, every channel valid */
    double wp = 0, wf = 0, tp = 0, tf = 0, dp = 0, df = 0, wd = 0, thd = 0, dd = 0;
    if (self->has_observer) {
        PyObject *prev = pc->cur[K_PREV];
        if (!PyTuple_CheckExact(prev) || PyTuple_GET_SIZE(prev) != 2
            || !PyFloat_CheckExact(PyTuple_GET_ITEM(prev, 0))
            || !PyFloat_CheckExact(PyTuple_GET_ITEM(prev, 1)))
            return BAIL;
        double tl = pl + PyFloat_AS_DOUBLE(PyTuple_GET_ITEM(prev, 0));
        double tr = pr + PyFloat_AS_DOUBLE(PyTuple_GET_ITEM(prev, 1));
        CTRY(started(po));
        CTRY(get(po, K_OMEGA_P, &wp));
        CTRY(get(po, K_OMEGA_F, &wf));
        CTRY(get(po, K_THETA_P, &tp));
        CTRY(get(po, K_THETA_F, &tf));
        CTRY(get(po, K_D_P, &dp));
        CTRY(get(po, K_D_F, &df));
        CTRY(get(po, K_OMEGA_DIFF, &wd));
        CTRY(get(po, K_THETA_DIFF, &thd));
        CTRY(get(po, K_D_DIFF, &dd));
        double u = tl + tr, ud = 0.5 * (tl - tr);
        double enc_mean = 0.5 * (el + er), enc_diff = 0.5 * (el - er);
        const double *c = self->mean_coef;
        tp = c[4] * wp + tp + c[5] * dp;
        tf = c[6] * wf + tf + c[7] * df + c[9] * u;
        wp = c[0] * wp + c[1] * dp;
        wf = c[2] * wf + c[3] * df + c[8] * u;
        double n0 = w - wp;
        double n1 = enc_mean - (c[10] * tp + tf);
        double n2 = acc - (c[11] * wf + c[12] * tp + c[13] * df + c[14] * u);
        s = w + enc_mean + acc;
        if (!(s - s == 0.0)) return BAIL; /* a channel read as missing: the Python path */
        const double *k = self->mean_gain;
        wp = wp + k[0] * n0 + k[1] * n1 + k[2] * n2;
        wf = wf + k[3] * n0 + k[4] * n1 + k[5] * n2;
        tp = tp + k[6] * n0 + k[7] * n1 + k[8] * n2;
        tf = tf + k[9] * n0 + k[10] * n1 + k[11] * n2;
        dp = dp + k[12] * n0 + k[13] * n1 + k[14] * n2;
        df = df + k[15] * n0 + k[16] * n1 + k[17] * n2;
        const double *e = self->diff_coef;
        double th = e[2] * wd + thd + e[3] * dd + e[5] * ud;
        wd = e[0] * wd + e[1] * dd + e[4] * ud;
        double n = enc_diff - th;
        if (!(enc_diff - enc_diff == 0.0)) return BAIL;
        const double *kd = self->diff_gain;
        wd = wd + kd[0] * n;
        thd = th + kd[1] * n;
        dd = dd + kd[2] * n;
    }

    /* the speed source */
    double v = NAN, enc_theta = 0.0, enc_w = 0.0;
    const Part *ps_ = &self->part[P_SPEED];
    PyObject *dsp = ps_->dict;
    if (self->has_limit) {
        if (self->speed == SPEED_OBSERVER) {
            v = self->radius * wf;
        } else { /* EncoderSpeed.update */
            double theta = 0.5 * (el + er);
            if (theta - theta != 0.0) return BAIL;
            double prev;
            CTRY(get(ps_, K_THETA_PREV, &prev));
            CTRY(get(ps_, K_W, &enc_w));
            PyObject *np_ = ps_->cur[K_PERIODS];
            if (!PyLong_CheckExact(np_)) return BAIL;
            int overflow = 0;
            long long periods = PyLong_AsLongLongAndOverflow(np_, &overflow);
            if (periods == -1 && PyErr_Occurred()) return -1;
            /* a count Python's int * float converts exactly, else the Python path */
            if (overflow || periods < 1 || periods > (1LL << 52)) return BAIL;
            enc_theta = theta;
            if (prev != prev) {
                enc_w = 0.0;
            } else {
                double raw = (theta - prev) / ((double)periods * self->enc_dt);
                double a = self->enc_a;
                enc_w = a * enc_w + (1.0 - a) * raw;
            }
            v = self->radius * enc_w;
        }
    }

    /* the assistance: PowerAssist.torque */
    double yl, yr, ptl, ptr;
    CTRY(get(pa, K_YL, &yl));
    CTRY(get(pa, K_YR, &yr));
    CTRY(get(pa, K_TL, &ptl));
    CTRY(get(pa, K_TR, &ptr));
    const double *lag = self->lag; /* deadband, a_rise, b_rise, a_fall, b_fall */
    double db = lag[0];
    int rise_l = (pl > db || pl < -db) && pl * (pl - yl) > 0.0;
    int rise_r = (pr > db || pr < -db) && pr * (pr - yr) > 0.0;
    yl = rise_l ? lag[1] * yl + lag[2] * pl : lag[3] * yl + lag[4] * pl;
    yr = rise_r ? lag[1] * yr + lag[2] * pr : lag[3] * yr + lag[4] * pr;
    double alpha, law_safety = 0.0;
    if (self->law == LAW_CONSTANT) {
        alpha = self->const_alpha;
    } else {
        law_safety = self->has_observer
                         ? safety_law(tp - self->law_theta_tip, wp, self->law_beta)
                         : 0.0;
        alpha = self->has_observer ? self->law_alpha_max * law_safety : 0.0;
    }
    double pa_safety = self->has_safety ? law_safety
                                        : (self->top > 0.0 ? alpha / self->top : 1.0);
    double al = alpha * yl, ar = alpha * yr, g = 1.0;
    if (self->has_limit) { /* AssistSpeedLimit.factor */
        double speed = fabs(v), lo = self->limit_lo, hi = self->limit_hi;
        g = speed <= lo ? 1.0 : (speed < hi ? (hi - speed) / (hi - lo) : 0.0);
        if (g < 1.0) {
            if (!(al * v < 0.0)) al *= g;
            if (!(ar * v < 0.0)) ar *= g;
        }
    }
    if (self->monotone) {
        if (!rise_l && fabs(al) > fabs(ptl)) al = copysign(ptl, al);
        if (!rise_r && fabs(ar) > fabs(ptr)) ar = copysign(ptr, ar);
    }

    /* the compensators */
    CompState cs[2];
    double ct[2][2];
    double sl = 0.0, sr = 0.0;
    for (int i = 0; i < self->n_comp; i++) {
        const Comp *c = &self->comp[i];
        CTRY(load_comp(&self->part[P_COMP0 + i], c, &cs[i]));
        if (c->kind == COMP_GRAVITY)
            gravity_torque(c, &cs[i], wf, tf, pl, pr, al, ar, &ct[i][0], &ct[i][1]);
        else
            lateral_torque(c, &cs[i], wd, thd, pl, pr, al, ar, &ct[i][0], &ct[i][1]);
        sl += ct[i][0];
        sr += ct[i][1];
    }
    double gl = 1.0, gr = 1.0, gate_safety = 0.0;
    int gate_evaluated = 0;
    if (self->gate_on && (sl > 0.0 || sr > 0.0)) {
        double sf;
        if (!self->has_gate_law) {
            sf = pa_safety;
        } else {
            gate_safety = safety_law(tp - self->gate_theta_tip, wp, self->gate_beta);
            gate_evaluated = 1;
            sf = gate_safety;
        }
        gl = sl > 0.0 ? sf : 1.0;
        gr = sr > 0.0 ? sf : 1.0;
    }
    double hl = 1.0, hr = 1.0;
    if (self->has_limit && g < 1.0) {
        if (!(sl * v < 0.0)) hl = g;
        if (!(sr * v < 0.0)) hr = g;
    }
    double ul = al + gl * hl * sl, ur = ar + gr * hr * sr;
    double peak = self->peak;
    double cl = clip(ul, peak), cr = clip(ur, peak);
    int saturated = cl != ul || cr != ur;
    double ml = 1.0, mr = 1.0;
    if (saturated) {
        ml = delivered(cl, al, gl * hl * sl, peak);
        mr = delivered(cr, ar, gr * hr * sr, peak);
        hl *= ml;
        hr *= mr;
    }
    if (hl != 1.0 || hr != 1.0) { /* tell the compensators what the motors deliver */
        int motor_cut = saturated && (ml != 1.0 || mr != 1.0);
        for (int i = 0; i < self->n_comp; i++) {
            const Comp *c = &self->comp[i];
            double l, r;
            if (c->speed_cut) {
                l = hl * ct[i][0];
                r = hr * ct[i][1];
            } else if (motor_cut) {
                l = ml * ct[i][0];
                r = mr * ct[i][1];
            } else {
                continue;
            }
            if (c->kind == COMP_GRAVITY)
                gravity_applied(c, &cs[i], l, r);
            else
                lateral_applied(c, &cs[i], l, r);
        }
    }

    /* write back what the Python path writes (nothing was written before this point); the
     * values replaced are kept alive until the step is done (their release may run code) */
    for (int i = 0; i < N_PARTS; i++) {
        const Part *p = &self->part[i];
        if (p->obj == NULL) continue;
        for (Py_ssize_t j = 0; j < p->n; j++)
            if (p->slot[j] >= 0 && b->n_grave < MAX_GRAVE)
                b->grave[b->n_grave++] = Py_NewRef(p->cur[p->slot[j]]);
    }
    if (self->has_observer
        && (put(dobs, K_OMEGA_P, wp) < 0 || put(dobs, K_OMEGA_F, wf) < 0
            || put(dobs, K_THETA_P, tp) < 0 || put(dobs, K_THETA_F, tf) < 0
            || put(dobs, K_D_P, dp) < 0 || put(dobs, K_D_F, df) < 0
            || put_obj(dobs, K_VALID, self->all_valid) < 0 || put(dobs, K_OMEGA_DIFF, wd) < 0
            || put(dobs, K_THETA_DIFF, thd) < 0 || put(dobs, K_D_DIFF, dd) < 0))
        return -1;
    if (self->has_limit && self->speed == SPEED_ENCODER) {
        PyObject *one = PyLong_FromLong(1);
        if (one == NULL) return -1;
        int rc = put_obj(dsp, K_PERIODS, one);
        Py_DECREF(one);
        if (rc < 0 || put(dsp, K_THETA_PREV, enc_theta) < 0 || put(dsp, K_W, enc_w) < 0)
            return -1;
    }
    if (self->has_limit) {
        if (put(dc, K_V, v) < 0) return -1;
    } else if (put_obj(dc, K_V, self->nan) < 0) {
        return -1;
    }
    if (put(da, K_YL, yl) < 0 || put(da, K_YR, yr) < 0 || put(da, K_ALPHA, alpha) < 0)
        return -1;
    if (self->law == LAW_PHASE_PLANE && put(self->part[P_LAW].dict, K_SAFETY, law_safety) < 0)
        return -1;
    if (put(da, K_SAFETY, pa_safety) < 0) return -1;
    if (self->has_limit && put(da, K_SPEED_FACTOR, g) < 0) return -1;
    if (put(da, K_TL, al) < 0 || put(da, K_TR, ar) < 0) return -1;
    for (int i = 0; i < self->n_comp; i++)
        if (store_comp(self->part[P_COMP0 + i].dict, &self->comp[i], &cs[i]) < 0) return -1;
    if (gate_evaluated && put(self->part[P_GATE].dict, K_SAFETY, gate_safety) < 0) return -1;

    /* _prev = out = (cl, cr); _last = (push_missing, assist, comps, gl, hl, gr, hr, saturated),
     * in the containers allocated before the walk */
    if (fill_pair(b->out, cl, cr) < 0 || fill_pair(b->assist, al, ar) < 0) return -1;
    for (int i = 0; i < self->n_comp; i++) {
        if (fill_pair(b->pair[i], ct[i][0], ct[i][1]) < 0) return -1;
        PyList_SET_ITEM(b->comps, i, b->pair[i]);
        b->pair[i] = NULL;
    }
    PyObject *items[8] = {Py_NewRef(Py_False), b->assist, b->comps, PyFloat_FromDouble(gl),
                          PyFloat_FromDouble(hl), PyFloat_FromDouble(gr),
                          PyFloat_FromDouble(hr), Py_NewRef(saturated ? Py_True : Py_False)};
    b->assist = b->comps = NULL; /* now in items */
    int ok = 1;
    for (int i = 0; i < 8; i++) {
        if (items[i] == NULL) ok = 0;
        PyTuple_SET_ITEM(b->last, i, items[i] != NULL ? items[i] : Py_NewRef(Py_None));
    }
    if (!ok || put_obj(dc, K_LAST, b->last) < 0 || put_obj(dc, K_PREV, b->out) < 0) return -1;
    return 0;
}

static PyTypeObject PaperKernelType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "controllers._paper_kernel.PaperKernel",
    .tp_doc = "PaperController.torques in C on the parts' own state (see the module docstring).",
    .tp_basicsize = sizeof(PaperKernel),
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_HAVE_GC,
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)PaperKernel_init,
    .tp_dealloc = (destructor)PaperKernel_dealloc,
    .tp_traverse = (traverseproc)PaperKernel_traverse,
    .tp_clear = (inquiry)PaperKernel_clear,
    .tp_call = (ternaryfunc)PaperKernel_call,
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT,
    .m_name = "_paper_kernel",
    .m_doc = "The paper controller's step in C (optional; the Python path is the reference).",
    .m_size = -1,
};

PyMODINIT_FUNC PyInit__paper_kernel(void) {
    import_array();
    if (PyType_Ready(&PaperKernelType) < 0) return NULL;
    for (int i = 0; i < N_KEYS; i++)
        if ((keys[i] = PyUnicode_InternFromString(KEY_NAMES[i])) == NULL) return NULL;
    PyObject *m = PyModule_Create(&module);
    if (m == NULL) return NULL;
    Py_INCREF(&PaperKernelType);
    if (PyModule_AddObject(m, "PaperKernel", (PyObject *)&PaperKernelType) < 0) {
        Py_DECREF(&PaperKernelType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
