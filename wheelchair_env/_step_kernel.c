/* The env's per-step outputs in C: sensor sample, tip test, observation, reward, info.
 *
 * `WheelchairEnv.step` spends more time building its outputs in Python (≈ 10 µs: float
 * arithmetic, seven numpy views, a 20-key dict) than MuJoCo spends on the physics step it
 * follows (≈ 25 µs). This module does that work from the live MjData arrays and returns the
 * same objects. It is optional: without it (no compiler at install time) the env runs the
 * Python path, which stays the reference; the two agree bit for bit (tests/test_step_kernel.py):
 * the same IEEE operations in the same order, compiled without floating-point contraction or
 * fast-math (setup.py: no fused multiply-add), libm's atan2 (what Python's math calls), IEEE
 * sqrt and floor (with math.floor's +0.0 for -0.0) and Python's own math.hypot.
 *
 * It never touches MuJoCo's structs: it reads numpy views of MjData (sensordata, the frame's
 * xmat row and xpos, the root's linear qvel) that the env passes in, so it does not depend on
 * MuJoCo's ABI. Anything unusual (terrain piece left, encoder reading not finite) returns None
 * before any state changes, and the env takes the Python path for that step. Arrays are
 * checked (dtype, byte order, alignment, contiguity, length) and indices bounded when the
 * kernel is built; a failed (re)build leaves it as it was. Module state is static (one
 * interpreter; the GIL is held throughout).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>

#define N_READINGS 10 /* encoder 2, gyro 3, accelerometer 3, push rim 2 */
#define N_BUFFER 16   /* readings, wheel spin 2, push torque 2, motor torque 2 */
#define N_NOISE 8     /* additive noise of gyro 3, accelerometer 3, push rim 2 */
#define N_TRUTH 8     /* sensordata indices: encoder 2, gyro 3, accelerometer 3 */

enum { KEY_TIME, KEY_PITCH, KEY_RATE, KEY_PHI, KEY_REGION, KEY_ROLL, KEY_HEADING,
       KEY_WHEEL_SPEED, KEY_FORWARD, KEY_DISTANCE, KEY_LATERAL, KEY_SLOPE, KEY_CASTERS,
       KEY_PUSH, KEY_MOTOR, KEY_POWER, KEY_TIPPED, KEY_R_PROGRESS, KEY_R_EFFORT, KEY_R_TIP,
       KEY_ENCODER, KEY_GYRO, KEY_ACCEL, KEY_PUSHRIM, N_KEYS };

static const char *KEY_NAMES[N_KEYS] = {
    "time_s", "pitch_rad", "pitch_rate_rad_s", "phi_rad", "region", "roll_rad",
    "heading_rad", "wheel_speed_rad_s", "forward_speed_m_s", "distance_m",
    "lateral_deviation_m", "slope_rad", "casters_on_ground", "push_torque_nm",
    "motor_torque_nm", "rider_power_w", "tipped", "reward_progress", "reward_rider_effort",
    "reward_tip", "encoder", "gyro", "accelerometer", "pushrim_torque"};

static PyObject *keys[N_KEYS];
static PyObject *region_a, *region_b, *region_c;
static PyObject *py_hypot; /* math.hypot: the env's pitch uses it, so the kernel does too */
/* The observation's and info's keys, in order, with None values: each step copies these
 * (a copy of a dict is a block copy) and replaces the values, so no dict ever resizes. */
static PyObject *obs_template, *info_template;

typedef struct {
    PyObject_HEAD
    PyArrayObject *sensordata, *xmat, *xpos, *root_vel; /* owned references */
    Py_ssize_t n_sensordata;
    int truth[N_TRUTH];
    int gyro_y, wheel_speed[2], caster[2], fall[4];
    double theta_tip, k, peak, tip_margin;
    double progress_weight, effort_weight, tip_penalty, dt;
    double encoder_step, sq[4], lo[N_READINGS], hi[N_READINGS];
} Kernel;

static void Kernel_dealloc(Kernel *self) {
    Py_XDECREF(self->sensordata);
    Py_XDECREF(self->xmat);
    Py_XDECREF(self->xpos);
    Py_XDECREF(self->root_vel);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

/* A new reference to `obj` if it is a C-contiguous float64 vector of `n` items (n < 0: any). */
static PyArrayObject *float_vector(PyObject *obj, Py_ssize_t n, const char *name) {
    if (!PyArray_Check(obj)) {
        PyErr_Format(PyExc_TypeError, "%s must be a numpy array", name);
        return NULL;
    }
    PyArrayObject *a = (PyArrayObject *)obj;
    if (PyArray_TYPE(a) != NPY_DOUBLE || !PyArray_ISNOTSWAPPED(a) || !PyArray_ISALIGNED(a)
        || PyArray_NDIM(a) != 1 || !PyArray_IS_C_CONTIGUOUS(a)
        || (n >= 0 && PyArray_DIM(a, 0) != n)) {
        PyErr_Format(PyExc_ValueError,
                     "%s must be an aligned, native-order, C-contiguous float64 vector%s", name,
                     n >= 0 ? " of the expected length" : "");
        return NULL;
    }
    Py_INCREF(obj);
    return a;
}

static int read_doubles(PyObject *seq, double *out, Py_ssize_t n, const char *name) {
    PyObject *fast = PySequence_Fast(seq, name);
    if (fast == NULL) return -1;
    if (PySequence_Fast_GET_SIZE(fast) != n) {
        PyErr_Format(PyExc_ValueError, "%s must have %zd items", name, n);
        Py_DECREF(fast);
        return -1;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        out[i] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(fast, i));
        if (out[i] == -1.0 && PyErr_Occurred()) {
            Py_DECREF(fast);
            return -1;
        }
    }
    Py_DECREF(fast);
    return 0;
}

static int read_index(PyObject *seq, Py_ssize_t i, Py_ssize_t n, int *out) {
    long v = PyLong_AsLong(PySequence_Fast_GET_ITEM(seq, i));
    if (v == -1 && PyErr_Occurred()) return -1;
    if (v < 0 || v >= n) {
        PyErr_Format(PyExc_ValueError, "sensordata index %ld outside [0, %zd)", v, n);
        return -1;
    }
    *out = (int)v;
    return 0;
}

/* Kernel(sensordata, frame_xmat, frame_xpos, root_vel, indices, constants, lo, hi)
 *   indices: 17 ints: truth (8: encoder 2, gyro 3, accelerometer 3), gyro y, wheel speed 2,
 *            caster contact 2, fall contact 4 (all sensordata indices);
 *   constants: 13 floats: θtip (rad), k (1/s), peak motor torque (N·m), tip margin (rad),
 *            progress weight, effort weight, tip penalty, control period (s), encoder step
 *            (rad, 0 = none), squared full scales of encoder, gyro, accelerometer, push rim;
 *   lo, hi: the 10 readings' bounds. */
static int Kernel_init(Kernel *self, PyObject *args, PyObject *kwds) {
    PyObject *sd, *xmat, *xpos, *vel, *indices, *constants, *lo, *hi;
    if (kwds != NULL && PyDict_GET_SIZE(kwds) > 0) {
        PyErr_SetString(PyExc_TypeError, "Kernel takes positional arguments only");
        return -1;
    }
    if (!PyArg_ParseTuple(args, "OOOOOOOO", &sd, &xmat, &xpos, &vel, &indices, &constants,
                          &lo, &hi))
        return -1;
    /* everything is read and checked into a copy first: a failed (re)initialisation leaves
     * the kernel as it was */
    Kernel k = *self;
    k.sensordata = k.xmat = k.xpos = k.root_vel = NULL;
    if ((k.sensordata = float_vector(sd, -1, "sensordata")) == NULL
        || (k.xmat = float_vector(xmat, 9, "frame_xmat")) == NULL
        || (k.xpos = float_vector(xpos, 3, "frame_xpos")) == NULL
        || (k.root_vel = float_vector(vel, 3, "root_vel")) == NULL)
        goto fail;
    Py_ssize_t n = PyArray_DIM(k.sensordata, 0);
    k.n_sensordata = n;

    PyObject *idx = PySequence_Fast(indices, "indices");
    if (idx == NULL) goto fail;
    if (PySequence_Fast_GET_SIZE(idx) != 17) {
        PyErr_SetString(PyExc_ValueError, "indices must have 17 items");
        Py_DECREF(idx);
        goto fail;
    }
    int *slots[17];
    for (int i = 0; i < N_TRUTH; i++) slots[i] = &k.truth[i];
    slots[8] = &k.gyro_y;
    slots[9] = &k.wheel_speed[0];
    slots[10] = &k.wheel_speed[1];
    slots[11] = &k.caster[0];
    slots[12] = &k.caster[1];
    for (int i = 0; i < 4; i++) slots[13 + i] = &k.fall[i];
    for (int i = 0; i < 17; i++) {
        if (read_index(idx, i, n, slots[i]) < 0) {
            Py_DECREF(idx);
            goto fail;
        }
    }
    Py_DECREF(idx);

    double c[13];
    if (read_doubles(constants, c, 13, "constants") < 0) goto fail;
    k.theta_tip = c[0];
    k.k = c[1];
    k.peak = c[2];
    k.tip_margin = c[3];
    k.progress_weight = c[4];
    k.effort_weight = c[5];
    k.tip_penalty = c[6];
    k.dt = c[7];
    k.encoder_step = c[8];
    for (int i = 0; i < 4; i++) k.sq[i] = c[9 + i];
    if (read_doubles(lo, k.lo, N_READINGS, "lo") < 0) goto fail;
    if (read_doubles(hi, k.hi, N_READINGS, "hi") < 0) goto fail;

    PyArrayObject *old[4] = {self->sensordata, self->xmat, self->xpos, self->root_vel};
    memcpy((char *)self + sizeof(PyObject), (char *)&k + sizeof(PyObject),
           sizeof(Kernel) - sizeof(PyObject));
    for (int i = 0; i < 4; i++) Py_XDECREF(old[i]);
    return 0;
fail:
    Py_XDECREF(k.sensordata);
    Py_XDECREF(k.xmat);
    Py_XDECREF(k.xpos);
    Py_XDECREF(k.root_vel);
    return -1;
}

static inline int set_key(PyObject *dict, int key, PyObject *value) {
    if (value == NULL) return -1;
    int rc = PyDict_SetItem(dict, keys[key], value);
    Py_DECREF(value);
    return rc;
}

/* A view of `n` doubles of `base` from `offset`, new reference. */
static PyObject *view(PyArrayObject *base, npy_intp offset, npy_intp n) {
    PyArray_Descr *descr = PyArray_DescrFromType(NPY_DOUBLE); /* new reference, stolen */
    PyObject *v = PyArray_NewFromDescr(&PyArray_Type, descr, 1, &n, NULL,
                                       (double *)PyArray_DATA(base) + offset,
                                       NPY_ARRAY_CARRAY, NULL);
    if (v == NULL) return NULL;
    Py_INCREF(base);
    if (PyArray_SetBaseObject((PyArrayObject *)v, (PyObject *)base) < 0) {
        Py_DECREF(v);
        return NULL;
    }
    return v;
}

static PyObject *float_of(PyObject *obj, double *out) {
    *out = PyFloat_AsDouble(obj);
    if (*out == -1.0 && PyErr_Occurred()) return NULL;
    return obj;
}

/* step(t, p0, p1, a0, a1, noise, row, distance, piece)
 *     -> (obs, reward, tipped, info, distance), or None: take the Python path for this step.
 *   t: time after the step, s; p0, p1: push torques applied, N·m; a0, a1: motor commands
 *   applied, fraction of peak; noise, row: the sensors' noise block (a C-contiguous float64
 *   array of rows of 8 additive noises) and the row of this sample, or None and 0 (ideal
 *   sensors); distance: path distance at the previous step, m; piece: (x0, x1, s_ref, x_ref,
 *   cos of its slope, surface normal x, y, z, slope reported in info) of the terrain piece
 *   in use, or None. */
static PyObject *Kernel_step(Kernel *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 9) {
        PyErr_SetString(PyExc_TypeError, "step takes 9 arguments");
        return NULL;
    }
    if (self->sensordata == NULL) {
        PyErr_SetString(PyExc_RuntimeError, "Kernel was not initialised");
        return NULL;
    }
    double t, p0, p1, a0, a1, prev_distance;
    if (!float_of(args[0], &t) || !float_of(args[1], &p0) || !float_of(args[2], &p1)
        || !float_of(args[3], &a0) || !float_of(args[4], &a1)
        || !float_of(args[7], &prev_distance))
        return NULL;
    PyObject *noise = args[5], *piece = args[8];
    if (piece == Py_None) Py_RETURN_NONE;
    if (!PyTuple_Check(piece) || PyTuple_GET_SIZE(piece) != 9) {
        PyErr_SetString(PyExc_TypeError, "piece must be a tuple of 9 floats or None");
        return NULL;
    }
    double pc[9];
    for (int i = 0; i < 9; i++)
        if (!float_of(PyTuple_GET_ITEM(piece, i), &pc[i])) return NULL;
    const double *nz = NULL;
    if (noise != Py_None) {
        Py_ssize_t row = PyLong_AsSsize_t(args[6]);
        if (row == -1 && PyErr_Occurred()) return NULL;
        PyArrayObject *block = (PyArrayObject *)noise;
        if (!PyArray_Check(noise) || PyArray_TYPE(block) != NPY_DOUBLE
            || !PyArray_ISNOTSWAPPED(block) || !PyArray_ISALIGNED(block)
            || PyArray_NDIM(block) != 2 || !PyArray_IS_C_CONTIGUOUS(block)
            || PyArray_DIM(block, 1) != N_NOISE || row < 0 || row >= PyArray_DIM(block, 0)) {
            PyErr_SetString(PyExc_ValueError,
                            "noise must be a C-contiguous float64 array of rows of 8, and "
                            "row one of its rows");
            return NULL;
        }
        nz = (const double *)PyArray_DATA(block) + row * N_NOISE;
    }

    const double *s = (const double *)PyArray_DATA(self->sensordata);
    const double *r = (const double *)PyArray_DATA(self->xmat);
    const double *xp = (const double *)PyArray_DATA(self->xpos);
    const double *v = (const double *)PyArray_DATA(self->root_vel);

    double x = xp[0], y = xp[1];
    if (!(pc[0] <= x && x < pc[1])) Py_RETURN_NONE; /* another piece: the env looks it up */

    /* the sample (SensorSuite.sample_values) */
    double m[N_READINGS];
    for (int i = 0; i < N_TRUTH; i++) m[i] = s[self->truth[i]];
    m[8] = p0;
    m[9] = p1;
    if (nz != NULL)
        for (int i = 0; i < N_NOISE; i++) m[2 + i] += nz[i];
    double st = self->encoder_step;
    if (st != 0.0) {
        if (!isfinite(m[0]) || !isfinite(m[1])) Py_RETURN_NONE; /* Python's floor raises */
        /* + 0.0: Python's math.floor returns an int, so floor(-0.0) reads +0.0 there */
        m[0] = (floor(m[0] / st) + 0.0) * st;
        m[1] = (floor(m[1] / st) + 0.0) * st;
    }
    if (!(m[0] * m[0] + m[1] * m[1] < self->sq[0]
          && m[2] * m[2] + m[3] * m[3] + m[4] * m[4] < self->sq[1]
          && m[5] * m[5] + m[6] * m[6] + m[7] * m[7] < self->sq[2]
          && m[8] * m[8] + m[9] * m[9] < self->sq[3])) {
        for (int i = 0; i < N_READINGS; i++) {
            if (m[i] < self->lo[i])
                m[i] = self->lo[i];
            else if (m[i] > self->hi[i])
                m[i] = self->hi[i];
        }
    }

    /* pitch as ChairPhysics.frame_angles: atan2(r6, math.hypot(r0, r3)) */
    PyObject *h = NULL, *hx = PyFloat_FromDouble(r[0]), *hy = PyFloat_FromDouble(r[3]);
    if (hx != NULL && hy != NULL) {
        PyObject *hargs[2] = {hx, hy};
        h = PyObject_Vectorcall(py_hypot, hargs, 2, NULL);
    }
    Py_XDECREF(hx);
    Py_XDECREF(hy);
    if (h == NULL) return NULL;
    double hyp = PyFloat_AsDouble(h);
    Py_DECREF(h);
    double pitch = atan2(r[6], hyp);

    int tipped = (pitch - self->theta_tip > self->tip_margin || s[self->fall[0]] > 0
                  || s[self->fall[1]] > 0 || s[self->fall[2]] > 0 || s[self->fall[3]] > 0);
    double rate = -s[self->gyro_y];
    double phi = pitch - self->theta_tip;
    double rel0 = s[self->wheel_speed[0]], rel1 = s[self->wheel_speed[1]];
    double distance = pc[2] + (x - pc[3]) / pc[4];
    double roll = atan2(r[7], r[8]);
    double heading = atan2(r[3], r[0]);
    double f0 = r[4] * pc[7] - r[7] * pc[6];
    double f1 = r[7] * pc[5] - r[1] * pc[7];
    double f2 = r[1] * pc[6] - r[4] * pc[5];
    double forward = (v[0] * f0 + v[1] * f1 + v[2] * f2) / sqrt(f0 * f0 + f1 * f1 + f2 * f2);
    double progress = distance - prev_distance;
    double w0 = p0 * rel0, w1 = p1 * rel1;
    double rider_power = (w0 > 0.0 ? w0 : 0.0) + (w1 > 0.0 ? w1 : 0.0);
    PyObject *region = rate > -self->k * phi ? region_c : (rate < 0.0 ? region_a : region_b);
    double r_progress = self->progress_weight * progress;
    double r_effort = -self->effort_weight * rider_power * self->dt;
    double r_tip = tipped ? -self->tip_penalty : 0.0;
    double reward = r_progress + r_effort + r_tip;

    npy_intp n_buffer = N_BUFFER;
    PyArrayObject *buf = (PyArrayObject *)PyArray_SimpleNew(1, &n_buffer, NPY_DOUBLE);
    if (buf == NULL) return NULL;
    double *b = (double *)PyArray_DATA(buf);
    memcpy(b, m, sizeof m);
    b[10] = rel0 - rate;
    b[11] = rel1 - rate;
    b[12] = p0;
    b[13] = p1;
    b[14] = self->peak * a0;
    b[15] = self->peak * a1;

    PyObject *obs = PyDict_Copy(obs_template), *info = PyDict_Copy(info_template);
    PyObject *result = NULL;
    if (obs == NULL || info == NULL) goto done;
    if (set_key(obs, KEY_ENCODER, view(buf, 0, 2)) < 0
        || set_key(obs, KEY_GYRO, view(buf, 2, 3)) < 0
        || set_key(obs, KEY_ACCEL, view(buf, 5, 3)) < 0
        || set_key(obs, KEY_PUSHRIM, view(buf, 8, 2)) < 0)
        goto done;
    /* same keys, same order as WheelchairEnv._outputs */
    int casters = s[self->caster[0]] > 0 && s[self->caster[1]] > 0;
    if (set_key(info, KEY_TIME, PyFloat_FromDouble(t)) < 0
        || set_key(info, KEY_PITCH, PyFloat_FromDouble(pitch)) < 0
        || set_key(info, KEY_RATE, PyFloat_FromDouble(rate)) < 0
        || set_key(info, KEY_PHI, PyFloat_FromDouble(phi)) < 0
        || PyDict_SetItem(info, keys[KEY_REGION], region) < 0
        || set_key(info, KEY_ROLL, PyFloat_FromDouble(roll)) < 0
        || set_key(info, KEY_HEADING, PyFloat_FromDouble(heading)) < 0
        || set_key(info, KEY_WHEEL_SPEED, view(buf, 10, 2)) < 0
        || set_key(info, KEY_FORWARD, PyFloat_FromDouble(forward)) < 0
        || set_key(info, KEY_DISTANCE, PyFloat_FromDouble(distance)) < 0
        || set_key(info, KEY_LATERAL, PyFloat_FromDouble(y)) < 0
        || set_key(info, KEY_SLOPE, PyFloat_FromDouble(pc[8])) < 0
        || PyDict_SetItem(info, keys[KEY_CASTERS], casters ? Py_True : Py_False) < 0
        || set_key(info, KEY_PUSH, view(buf, 12, 2)) < 0
        || set_key(info, KEY_MOTOR, view(buf, 14, 2)) < 0
        || set_key(info, KEY_POWER, PyFloat_FromDouble(rider_power)) < 0
        || PyDict_SetItem(info, keys[KEY_TIPPED], tipped ? Py_True : Py_False) < 0
        || set_key(info, KEY_R_PROGRESS, PyFloat_FromDouble(r_progress)) < 0
        || set_key(info, KEY_R_EFFORT, PyFloat_FromDouble(r_effort)) < 0
        || set_key(info, KEY_R_TIP, PyFloat_FromDouble(r_tip)) < 0)
        goto done;
    result = Py_BuildValue("(OdOOd)", obs, reward, tipped ? Py_True : Py_False, info,
                           distance);
done:
    Py_DECREF(buf);
    Py_XDECREF(obs);
    Py_XDECREF(info);
    return result;
}

static PyMethodDef Kernel_methods[] = {
    {"step", (PyCFunction)(void (*)(void))Kernel_step, METH_FASTCALL,
     "step(t, p0, p1, a0, a1, noise, row, distance, piece) -> (obs, reward, tipped, info, "
     "distance) or None"},
    {NULL, NULL, 0, NULL}};

static PyTypeObject KernelType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "wheelchair_env._step_kernel.Kernel",
    .tp_doc = "The env's per-step outputs from live MjData views (see the module docstring).",
    .tp_basicsize = sizeof(Kernel),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Kernel_init,
    .tp_dealloc = (destructor)Kernel_dealloc,
    .tp_methods = Kernel_methods,
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT,
    .m_name = "_step_kernel",
    .m_doc = "The env's per-step outputs in C (optional; the Python path is the reference).",
    .m_size = -1,
};

PyMODINIT_FUNC PyInit__step_kernel(void) {
    import_array();
    if (PyType_Ready(&KernelType) < 0) return NULL;
    for (int i = 0; i < N_KEYS; i++)
        if ((keys[i] = PyUnicode_InternFromString(KEY_NAMES[i])) == NULL) return NULL;
    if ((region_a = PyUnicode_InternFromString("A")) == NULL
        || (region_b = PyUnicode_InternFromString("B")) == NULL
        || (region_c = PyUnicode_InternFromString("C")) == NULL)
        return NULL;
    obs_template = PyDict_New();
    info_template = PyDict_New();
    if (obs_template == NULL || info_template == NULL) return NULL;
    for (int i = 0; i < N_KEYS; i++)
        if (PyDict_SetItem(i < KEY_ENCODER ? info_template : obs_template, keys[i], Py_None) < 0)
            return NULL;
    PyObject *math = PyImport_ImportModule("math");
    if (math == NULL) return NULL;
    py_hypot = PyObject_GetAttrString(math, "hypot");
    Py_DECREF(math);
    if (py_hypot == NULL) return NULL;
    PyObject *m = PyModule_Create(&module);
    if (m == NULL) return NULL;
    Py_INCREF(&KernelType);
    if (PyModule_AddObject(m, "Kernel", (PyObject *)&KernelType) < 0) {
        Py_DECREF(&KernelType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
