/* SPDX-License-Identifier: MIT */
/*
 * qimu._core: the C library (lib/) as a CPython extension module. The filter steps through
 * ports/host/filter_run.c, the code qimu-replay runs, so that the same samples give the same
 * floats. The public Python API is qimu.filter and qimu.core (typed wrappers, docs there);
 * this module takes plain numbers and buffers only, so it needs no numpy headers to build.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include "filter_run.h"
#include "qimu/cf_config.h"
#include "qimu/fix.h"
#include "qimu/quat_f32.h"
#include "qimu/quat_q30.h"
#include "qimu/quat_q30_float.h"
#include "qimu/version.h"

/* ---- configuration ------------------------------------------------------------------------ */

typedef struct {
    const char *name;
    size_t offset;
} float_field;

#define FIELD(n)                                                                                   \
    {                                                                                              \
#n, offsetof(qimu_cf_config_f32, n)                                                        \
    }
/* Every float field of qimu_cf_config_f32, in the order of cf_config.h. */
static const float_field FIELDS[] = {
    FIELD(sample_rate_hz),   FIELD(tau_accel_s),       FIELD(tau_mag_s),
    FIELD(startup_s),        FIELD(bias_tau_motion_s), FIELD(rest_tau_s),
    FIELD(bias_limit_rad_s), FIELD(rest_gyro_rad_s),   FIELD(rest_accel_m_s2),
    FIELD(rest_time_s),      FIELD(accel_reject_rad),  FIELD(accel_recovery_s),
    FIELD(mag_tol),          FIELD(mag_reject_max_s),  FIELD(gyro_range_rad_s),
    FIELD(max_gap_s),        FIELD(mag_rate_hz),
};
#define N_FIELDS (sizeof FIELDS / sizeof FIELDS[0])

static float *field_ptr(qimu_cf_config_f32 *cfg, size_t i)
{
    return (float *)(void *)((char *)cfg + FIELDS[i].offset);
}

/* config_defaults() -> dict: qimu_cf_config_default_f32() as Python values (earth_frame an int,
 * alignment a 4-tuple w x y z). */
static PyObject *config_defaults(PyObject *self, PyObject *unused)
{
    (void)self;
    (void)unused;
    qimu_cf_config_f32 cfg;
    qimu_cf_config_default_f32(&cfg);
    PyObject *d = PyDict_New();
    if (d == NULL) {
        return NULL;
    }
    for (size_t i = 0; i < N_FIELDS; i++) {
        PyObject *v = PyFloat_FromDouble((double)*field_ptr(&cfg, i));
        if (v == NULL || PyDict_SetItemString(d, FIELDS[i].name, v) != 0) {
            Py_XDECREF(v);
            Py_DECREF(d);
            return NULL;
        }
        Py_DECREF(v);
    }
    PyObject *frame = PyLong_FromLong((long)cfg.earth_frame);
    PyObject *align = Py_BuildValue("(dddd)", (double)cfg.alignment.w, (double)cfg.alignment.x,
                                    (double)cfg.alignment.y, (double)cfg.alignment.z);
    int bad = frame == NULL || align == NULL ||
              PyDict_SetItemString(d, "earth_frame", frame) != 0 ||
              PyDict_SetItemString(d, "alignment", align) != 0;
    Py_XDECREF(frame);
    Py_XDECREF(align);
    if (bad) {
        Py_DECREF(d);
        return NULL;
    }
    return d;
}

/* A config from a dict holding every key of config_defaults(); -1 with an exception set. */
static int config_from_dict(PyObject *d, qimu_cf_config_f32 *cfg)
{
    qimu_cf_config_default_f32(cfg);
    if (!PyDict_Check(d)) {
        PyErr_SetString(PyExc_TypeError, "config must be a dict");
        return -1;
    }
    for (size_t i = 0; i < N_FIELDS; i++) {
        PyObject *v = PyDict_GetItemString(d, FIELDS[i].name);
        if (v == NULL) {
            PyErr_Format(PyExc_KeyError, "config lacks '%s'", FIELDS[i].name);
            return -1;
        }
        double x = PyFloat_AsDouble(v);
        if (x == -1.0 && PyErr_Occurred()) {
            return -1;
        }
        *field_ptr(cfg, i) = (float)x;
    }
    PyObject *frame = PyDict_GetItemString(d, "earth_frame");
    PyObject *align = PyDict_GetItemString(d, "alignment");
    if (frame == NULL || align == NULL) {
        PyErr_SetString(PyExc_KeyError, "config lacks 'earth_frame' or 'alignment'");
        return -1;
    }
    long f = PyLong_AsLong(frame);
    if (f == -1 && PyErr_Occurred()) {
        return -1;
    }
    if (f != QIMU_EARTH_ENU && f != QIMU_EARTH_NED && f != QIMU_EARTH_NWU) {
        PyErr_SetString(PyExc_ValueError, "earth_frame is not one of the qimu_earth_frame values");
        return -1;
    }
    cfg->earth_frame = (qimu_earth_frame)f;
    double w, x, y, z;
    if (!PyArg_ParseTuple(align, "dddd;alignment must be 4 numbers w x y z", &w, &x, &y, &z)) {
        return -1;
    }
    cfg->alignment.w = (float)w;
    cfg->alignment.x = (float)x;
    cfg->alignment.y = (float)y;
    cfg->alignment.z = (float)z;
    return 0;
}

/* strtof(text): a header value as the C tools parse it (one rounding, decimal to float). */
static PyObject *parse_f32(PyObject *self, PyObject *arg)
{
    (void)self;
    const char *s = PyUnicode_AsUTF8(arg);
    if (s == NULL) {
        return NULL;
    }
    char *end;
    float v = strtof(s, &end);
    if (end == s || *end != '\0') {
        PyErr_Format(PyExc_ValueError, "'%s' is not a number", s);
        return NULL;
    }
    return PyFloat_FromDouble((double)v);
}

/* n numbers of a sequence (a tuple, a list, a numpy array) into v as doubles, or as int32
 * for the fixed-point functions (ints only); 0 with an exception set. */
static int seq_numbers(PyObject *o, Py_ssize_t n, double *v, int32_t *iv, const char *what)
{
    PyObject *t = PySequence_Fast(o, what);
    if (t == NULL) {
        return 0;
    }
    int ok = PySequence_Fast_GET_SIZE(t) == n;
    if (!ok) {
        PyErr_Format(PyExc_ValueError, "%s", what);
    }
    PyObject **it = PySequence_Fast_ITEMS(t);
    for (Py_ssize_t i = 0; ok && i < n; i++) {
        if (iv != NULL) {
            long x = PyLong_AsLong(it[i]);
            ok = !(x == -1 && PyErr_Occurred()) && x >= INT32_MIN && x <= INT32_MAX;
            if (!ok && !PyErr_Occurred()) {
                PyErr_Format(PyExc_OverflowError, "%s: a value is beyond int32", what);
            }
            iv[i] = (int32_t)x;
        } else {
            v[i] = PyFloat_AsDouble(it[i]);
            ok = !(v[i] == -1.0 && PyErr_Occurred());
        }
    }
    Py_DECREF(t);
    return ok;
}

static int quat_arg(PyObject *o, qimu_quat_f32 *q)
{
    double v[4];
    if (!seq_numbers(o, 4, v, NULL, "a quaternion is 4 numbers w x y z")) {
        return 0;
    }
    *q = (qimu_quat_f32){(float)v[0], (float)v[1], (float)v[2], (float)v[3]};
    return 1;
}

static int vec_arg(PyObject *o, qimu_vec3_f32 *v)
{
    double d[3];
    if (!seq_numbers(o, 3, d, NULL, "a vector is 3 numbers x y z")) {
        return 0;
    }
    *v = (qimu_vec3_f32){(float)d[0], (float)d[1], (float)d[2]};
    return 1;
}

static int quatq_arg(PyObject *o, qimu_quat_q30 *q)
{
    int32_t v[4];
    if (!seq_numbers(o, 4, NULL, v, "a Q2.30 quaternion is 4 ints w x y z")) {
        return 0;
    }
    *q = (qimu_quat_q30){v[0], v[1], v[2], v[3]};
    return 1;
}

static int vecq_arg(PyObject *o, qimu_vec3_i32 *v)
{
    int32_t d[3];
    if (!seq_numbers(o, 3, NULL, d, "a fixed-point vector is 3 ints x y z")) {
        return 0;
    }
    *v = (qimu_vec3_i32){d[0], d[1], d[2]};
    return 1;
}

/* ---- the filter --------------------------------------------------------------------------- */

typedef struct {
    PyObject_HEAD qimu_filter_run run;
    qimu_filter_out last;
    int use_q30;
} FilterObject;

static int Filter_init(FilterObject *self, PyObject *args, PyObject *kwds)
{
    static char *kwlist[] = {"config", "use_q30", NULL};
    PyObject *d;
    int use_q30 = 0;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "O|p", kwlist, &d, &use_q30)) {
        return -1;
    }
    qimu_cf_config_f32 cfg;
    if (config_from_dict(d, &cfg) != 0) {
        return -1;
    }
    if (qimu_filter_run_init(&self->run, &cfg, use_q30) != 0) {
        PyErr_SetString(PyExc_ValueError,
                        use_q30 ? "the configuration is out of range for the fixed-point filter "
                                  "(see qimu/cf_q30.h)"
                                : "the configuration is out of range (see qimu/cf_f32.h)");
        return -1;
    }
    self->use_q30 = use_q30;
    memset(&self->last, 0, sizeof self->last);
    self->last.q = self->use_q30 ? qimu_quat_q30_to_f32(qimu_cf_quat_q30(&self->run.cfq))
                                 : qimu_cf_quat_f32(&self->run.cf);
    return 0;
}

static PyObject *out_tuple(const qimu_filter_out *o)
{
    return Py_BuildValue("(dddd)I(ddd)", (double)o->q.w, (double)o->q.x, (double)o->q.y,
                         (double)o->q.z, o->flags, (double)o->bias_rad_s.x, (double)o->bias_rad_s.y,
                         (double)o->bias_rad_s.z);
}

static int seq3(PyObject *o, qimu_vec3_f32 *v, const char *what)
{
    double d[3];
    if (!seq_numbers(o, 3, d, NULL, what)) {
        return 0;
    }
    *v = (qimu_vec3_f32){(float)d[0], (float)d[1], (float)d[2]};
    return 1;
}

/* update(gyr, acc, mag or None, dt or None) -> ((w, x, y, z), flags, (bx, by, bz)) */
static PyObject *Filter_update(FilterObject *self, PyObject *args)
{
    PyObject *go, *ao, *mo, *dto;
    if (!PyArg_ParseTuple(args, "OOOO", &go, &ao, &mo, &dto)) {
        return NULL;
    }
    qimu_vec3_f32 g, a, m;
    if (!seq3(go, &g, "gyr must have 3 values") || !seq3(ao, &a, "acc must have 3 values") ||
        (mo != Py_None && !seq3(mo, &m, "mag must have 3 values"))) {
        return NULL;
    }
    double dt = 0.0;
    if (dto != Py_None && (dt = PyFloat_AsDouble(dto)) == -1.0 && PyErr_Occurred()) {
        return NULL;
    }
    qimu_filter_run_update(&self->run, &g, &a, mo != Py_None ? &m : NULL, dto == Py_None, (float)dt,
                           &self->last);
    return out_tuple(&self->last);
}

/* A C-contiguous buffer of n * width items of the struct format fmt ('d' or 'I'). */
static int get_buffer(PyObject *o, Py_buffer *b, Py_ssize_t n, Py_ssize_t width, char fmt,
                      int writable, const char *what)
{
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(o, b, flags) != 0) {
        return -1;
    }
    const char *f = b->format != NULL ? b->format : "B";
    if (f[0] == '=' || f[0] == '<' || f[0] == '@') {
        f++;
    }
    Py_ssize_t size = fmt == 'd' ? (Py_ssize_t)sizeof(double) : (Py_ssize_t)sizeof(unsigned);
    if (f[0] != fmt || f[1] != '\0' || b->itemsize != size || b->len != n * width * size) {
        PyErr_Format(PyExc_ValueError, "%s: expected %zd x %zd C-contiguous items of '%c'", what, n,
                     width, fmt);
        PyBuffer_Release(b);
        return -1;
    }
    return 0;
}

/* update_batch(n, gyr, acc, mag or None, dt or None, quat_out, flags_out, bias_out): the
 * inputs float64 (n x 3, dt n), outputs float64 n x 4, uint32 n, float64 n x 3. A magnetometer
 * row of three NaN is no sample (NULL), as an empty trace row. */
static PyObject *Filter_update_batch(FilterObject *self, PyObject *args)
{
    Py_ssize_t n;
    PyObject *go, *ao, *mo, *dto, *qo, *fo, *bo;
    if (!PyArg_ParseTuple(args, "nOOOOOOO", &n, &go, &ao, &mo, &dto, &qo, &fo, &bo)) {
        return NULL;
    }
    Py_buffer gb, ab, mb, db, qb, fb, bb;
    Py_buffer *all[] = {&gb, &ab, &mb, &db, &qb, &fb, &bb};
    int got = 0, rc = -1;
    if (get_buffer(go, &gb, n, 3, 'd', 0, "gyr") == 0 && ++got &&
        get_buffer(ao, &ab, n, 3, 'd', 0, "acc") == 0 && ++got &&
        (mo == Py_None ? (memset(&mb, 0, sizeof mb), 0)
                       : get_buffer(mo, &mb, n, 3, 'd', 0, "mag")) == 0 &&
        ++got &&
        (dto == Py_None ? (memset(&db, 0, sizeof db), 0)
                        : get_buffer(dto, &db, n, 1, 'd', 0, "dt")) == 0 &&
        ++got && get_buffer(qo, &qb, n, 4, 'd', 1, "quat") == 0 && ++got &&
        get_buffer(fo, &fb, n, 1, 'I', 1, "flags") == 0 && ++got &&
        get_buffer(bo, &bb, n, 3, 'd', 1, "bias") == 0 && ++got) {
        const double *g = gb.buf, *a = ab.buf, *m = mb.buf, *dt = db.buf;
        double *q = qb.buf, *b = bb.buf;
        unsigned *fl = fb.buf;
        for (Py_ssize_t i = 0; i < n; i++) {
            qimu_vec3_f32 gv = {(float)g[3 * i], (float)g[3 * i + 1], (float)g[3 * i + 2]};
            qimu_vec3_f32 av = {(float)a[3 * i], (float)a[3 * i + 1], (float)a[3 * i + 2]};
            qimu_vec3_f32 mv = {0.0f, 0.0f, 0.0f};
            const qimu_vec3_f32 *mp = NULL;
            if (m != NULL && !(isnan(m[3 * i]) && isnan(m[3 * i + 1]) && isnan(m[3 * i + 2]))) {
                mv.x = (float)m[3 * i];
                mv.y = (float)m[3 * i + 1];
                mv.z = (float)m[3 * i + 2];
                mp = &mv;
            }
            qimu_filter_run_update(&self->run, &gv, &av, mp, dt == NULL,
                                   dt != NULL ? (float)dt[i] : 0.0f, &self->last);
            const qimu_filter_out *o = &self->last;
            q[4 * i] = (double)o->q.w;
            q[4 * i + 1] = (double)o->q.x;
            q[4 * i + 2] = (double)o->q.y;
            q[4 * i + 3] = (double)o->q.z;
            fl[i] = o->flags;
            b[3 * i] = (double)o->bias_rad_s.x;
            b[3 * i + 1] = (double)o->bias_rad_s.y;
            b[3 * i + 2] = (double)o->bias_rad_s.z;
        }
        rc = 0;
    }
    for (int i = 0; i < got; i++) {
        if (all[i]->obj != NULL) {
            PyBuffer_Release(all[i]);
        }
    }
    if (rc != 0) {
        return NULL;
    }
    Py_RETURN_NONE;
}

/* state() -> ((w, x, y, z), flags, (bx, by, bz), (skipped samples, accel, mag)) */
static PyObject *Filter_state(FilterObject *self, PyObject *unused)
{
    (void)unused;
    qimu_filter_out o = self->last;
    if (self->use_q30) {
        o.q = qimu_quat_q30_to_f32(qimu_cf_quat_q30(&self->run.cfq));
        o.bias_rad_s = qimu_vec3_i32_to_f32(qimu_cf_bias_q30(&self->run.cfq), QIMU_RATE_FRAC);
        o.flags = qimu_cf_flags_q30(&self->run.cfq);
        o.skipped = qimu_cf_skipped_q30(&self->run.cfq);
    } else {
        o.q = qimu_cf_quat_f32(&self->run.cf);
        o.bias_rad_s = qimu_cf_bias_f32(&self->run.cf);
        o.flags = qimu_cf_flags_f32(&self->run.cf);
        o.skipped = qimu_cf_skipped_f32(&self->run.cf);
    }
    PyObject *head = out_tuple(&o);
    if (head == NULL) {
        return NULL;
    }
    PyObject *r =
        Py_BuildValue("OOO(HHH)", PyTuple_GET_ITEM(head, 0), PyTuple_GET_ITEM(head, 1),
                      PyTuple_GET_ITEM(head, 2), o.skipped.samples, o.skipped.accel, o.skipped.mag);
    Py_DECREF(head);
    return r;
}

static PyObject *Filter_reset(FilterObject *self, PyObject *unused)
{
    (void)unused;
    if (self->use_q30) {
        qimu_cf_reset_q30(&self->run.cfq);
    } else {
        qimu_cf_reset_f32(&self->run.cf);
    }
    Py_RETURN_NONE;
}

/* set_quat((w, x, y, z)): sensor -> earth; set_bias((x, y, z)) [rad/s]. */
static PyObject *Filter_set_quat(FilterObject *self, PyObject *args)
{
    double w, x, y, z;
    if (!PyArg_ParseTuple(args, "(dddd)", &w, &x, &y, &z)) {
        return NULL;
    }
    qimu_quat_f32 q = {(float)w, (float)x, (float)y, (float)z};
    if (self->use_q30) {
        qimu_quat_q30 qq = qimu_quat_q30_from_f32(q);
        qimu_cf_set_quat_q30(&self->run.cfq, &qq);
    } else {
        qimu_cf_set_quat_f32(&self->run.cf, &q);
    }
    Py_RETURN_NONE;
}

static PyObject *Filter_set_bias(FilterObject *self, PyObject *args)
{
    double x, y, z;
    if (!PyArg_ParseTuple(args, "(ddd)", &x, &y, &z)) {
        return NULL;
    }
    qimu_vec3_f32 b = {(float)x, (float)y, (float)z};
    if (self->use_q30) {
        qimu_vec3_i32 bq = qimu_vec3_i32_from_f32(b, QIMU_RATE_FRAC);
        qimu_cf_set_bias_q30(&self->run.cfq, &bq);
    } else {
        qimu_cf_set_bias_f32(&self->run.cf, &b);
    }
    Py_RETURN_NONE;
}

static PyMethodDef Filter_methods[] = {
    {"update", (PyCFunction)Filter_update, METH_VARARGS, "one sample"},
    {"update_batch", (PyCFunction)Filter_update_batch, METH_VARARGS, "n samples"},
    {"state", (PyCFunction)Filter_state, METH_NOARGS, "the state after the last update"},
    {"reset", (PyCFunction)Filter_reset, METH_NOARGS, "back to the state after init"},
    {"set_quat", (PyCFunction)Filter_set_quat, METH_VARARGS, "set the orientation"},
    {"set_bias", (PyCFunction)Filter_set_bias, METH_VARARGS, "set the gyro bias"},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject FilterType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "qimu._core.Filter",
    .tp_basicsize = sizeof(FilterObject),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "Filter(config: dict, use_q30: bool): the float or fixed-point filter",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Filter_init,
    .tp_methods = Filter_methods,
};

/* ---- quaternion functions of the core ----------------------------------------------------- */
/* Float: quaternions as (w, x, y, z), vectors as (x, y, z) of Python floats (rounded to float
 * on the way in). Fixed point: Q2.30 quaternions and raw int32 vectors, as in quat_q30.h. */

static PyObject *quat_ret(qimu_quat_f32 q)
{
    return Py_BuildValue("(dddd)", (double)q.w, (double)q.x, (double)q.y, (double)q.z);
}

static PyObject *vec_ret(qimu_vec3_f32 v)
{
    return Py_BuildValue("(ddd)", (double)v.x, (double)v.y, (double)v.z);
}

static PyObject *quatq_ret(qimu_quat_q30 q)
{
    return Py_BuildValue("(iiii)", q.w, q.x, q.y, q.z);
}

static PyObject *vecq_ret(qimu_vec3_i32 v)
{
    return Py_BuildValue("(iii)", v.x, v.y, v.z);
}

/* Argument lists: (q), (q, q), (q, v), (q, q, t) in float; the same in fixed point. */
static int args_q(PyObject *args, qimu_quat_f32 *p)
{
    PyObject *a;
    return PyArg_ParseTuple(args, "O", &a) && quat_arg(a, p);
}

static int args_qq(PyObject *args, qimu_quat_f32 *p, qimu_quat_f32 *q)
{
    PyObject *a, *b;
    return PyArg_ParseTuple(args, "OO", &a, &b) && quat_arg(a, p) && quat_arg(b, q);
}

static int args_qv(PyObject *args, qimu_quat_f32 *p, qimu_vec3_f32 *v)
{
    PyObject *a, *b;
    return PyArg_ParseTuple(args, "OO", &a, &b) && quat_arg(a, p) && vec_arg(b, v);
}

static int args_qqt(PyObject *args, qimu_quat_f32 *p, qimu_quat_f32 *q, float *t)
{
    PyObject *a, *b;
    double d;
    int ok = PyArg_ParseTuple(args, "OOd", &a, &b, &d) && quat_arg(a, p) && quat_arg(b, q);
    *t = (float)d;
    return ok;
}

static int args_Q(PyObject *args, qimu_quat_q30 *p)
{
    PyObject *a;
    return PyArg_ParseTuple(args, "O", &a) && quatq_arg(a, p);
}

static int args_QQ(PyObject *args, qimu_quat_q30 *p, qimu_quat_q30 *q)
{
    PyObject *a, *b;
    return PyArg_ParseTuple(args, "OO", &a, &b) && quatq_arg(a, p) && quatq_arg(b, q);
}

static int args_QV(PyObject *args, qimu_quat_q30 *p, qimu_vec3_i32 *v)
{
    PyObject *a, *b;
    return PyArg_ParseTuple(args, "OO", &a, &b) && quatq_arg(a, p) && vecq_arg(b, v);
}

static int args_QQT(PyObject *args, qimu_quat_q30 *p, qimu_quat_q30 *q, int32_t *t)
{
    PyObject *a, *b;
    return PyArg_ParseTuple(args, "OOi", &a, &b, t) && quatq_arg(a, p) && quatq_arg(b, q);
}

static PyObject *float_ret(float x)
{
    return PyFloat_FromDouble((double)x);
}

static PyObject *int_ret(int32_t x)
{
    return PyLong_FromLong((long)x);
}

/* py_FN(args): parse with PARSE (declaring DECL), return RET(the call). */
#define WRAP(fn, decl, parse, call, ret)                                                           \
    static PyObject *py_##fn(PyObject *s, PyObject *args)                                          \
    {                                                                                              \
        (void)s;                                                                                   \
        decl;                                                                                      \
        return parse ? ret(call) : NULL;                                                           \
    }
#define F_Q(fn, ret) WRAP(fn, qimu_quat_f32 q, args_q(args, &q), qimu_##fn(q), ret)
#define F_QQ(fn, ret)                                                                              \
    WRAP(fn, qimu_quat_f32 p; qimu_quat_f32 q, args_qq(args, &p, &q), qimu_##fn(p, q), ret)
#define F_QV(fn)                                                                                   \
    WRAP(fn, qimu_quat_f32 q; qimu_vec3_f32 v, args_qv(args, &q, &v), qimu_##fn(q, v), vec_ret)
#define F_QQT(fn)                                                                                  \
    WRAP(fn, qimu_quat_f32 p; qimu_quat_f32 q;                                                     \
         float t, args_qqt(args, &p, &q, &t), qimu_##fn(p, q, t), quat_ret)
#define X_Q(fn, ret) WRAP(fn, qimu_quat_q30 q, args_Q(args, &q), qimu_##fn(q), ret)
#define X_QQ(fn, ret)                                                                              \
    WRAP(fn, qimu_quat_q30 p; qimu_quat_q30 q, args_QQ(args, &p, &q), qimu_##fn(p, q), ret)
#define X_QV(fn)                                                                                   \
    WRAP(fn, qimu_quat_q30 q; qimu_vec3_i32 v, args_QV(args, &q, &v), qimu_##fn(q, v), vecq_ret)
#define X_QQT(fn)                                                                                  \
    WRAP(fn, qimu_quat_q30 p; qimu_quat_q30 q;                                                     \
         int32_t t, args_QQT(args, &p, &q, &t), qimu_##fn(p, q, t), quatq_ret)

F_Q(quat_conj_f32, quat_ret)
F_Q(quat_inv_f32, quat_ret)
F_Q(quat_normalize_f32, quat_ret)
F_Q(quat_renormalize_f32, quat_ret)
F_Q(quat_canonical_f32, quat_ret)
F_Q(quat_norm_f32, float_ret)
F_Q(quat_log_f32, vec_ret)
F_QQ(quat_mul_f32, quat_ret)
F_QQ(quat_compose_f32, quat_ret)
F_QQ(quat_dot_f32, float_ret)
F_QQ(quat_angle_between_f32, float_ret)
F_QV(quat_rotate_f32)
F_QV(quat_rotate_inv_f32)
F_QQT(quat_slerp_f32)
F_QQT(quat_nlerp_f32)
X_Q(quat_conj_q30, quatq_ret)
X_Q(quat_normalize_q30, quatq_ret)
X_Q(quat_renormalize_q30, quatq_ret)
X_Q(quat_norm_q30, int_ret)
X_QQ(quat_mul_q30, quatq_ret)
X_QQ(quat_dot_q30, int_ret)
X_QV(quat_rotate_q30)
X_QV(quat_rotate_inv_q30)
X_QQT(quat_slerp_q30)
X_QQT(quat_nlerp_q30)

static PyObject *py_quat_from_axis_angle_f32(PyObject *s, PyObject *args)
{
    (void)s;
    PyObject *a;
    double angle;
    qimu_vec3_f32 v;
    if (!PyArg_ParseTuple(args, "Od", &a, &angle) || !vec_arg(a, &v)) {
        return NULL;
    }
    return quat_ret(qimu_quat_from_axis_angle_f32(v, (float)angle));
}

static PyObject *py_quat_to_axis_angle_f32(PyObject *s, PyObject *args)
{
    (void)s;
    PyObject *a, *axis;
    qimu_quat_f32 q;
    qimu_vec3_f32 v;
    float angle;
    if (!PyArg_ParseTuple(args, "O", &a) || !quat_arg(a, &q)) {
        return NULL;
    }
    qimu_quat_to_axis_angle_f32(q, &v, &angle);
    if ((axis = vec_ret(v)) == NULL) {
        return NULL;
    }
    return Py_BuildValue("(Nd)", axis, (double)angle);
}

static PyObject *py_quat_to_euler_zyx_f32(PyObject *s, PyObject *args)
{
    (void)s;
    PyObject *a;
    qimu_quat_f32 q;
    float yaw, pitch, roll;
    if (!PyArg_ParseTuple(args, "O", &a) || !quat_arg(a, &q)) {
        return NULL;
    }
    qimu_quat_to_euler_zyx_f32(q, &yaw, &pitch, &roll);
    return Py_BuildValue("(ddd)", (double)yaw, (double)pitch, (double)roll);
}

static PyObject *py_quat_from_euler_zyx_f32(PyObject *s, PyObject *args)
{
    (void)s;
    double yaw, pitch, roll;
    if (!PyArg_ParseTuple(args, "ddd", &yaw, &pitch, &roll)) {
        return NULL;
    }
    return quat_ret(qimu_quat_from_euler_zyx_f32((float)yaw, (float)pitch, (float)roll));
}

static PyObject *py_quat_to_matrix_f32(PyObject *s, PyObject *args)
{
    (void)s;
    PyObject *a;
    qimu_quat_f32 q;
    float m[3][3];
    if (!PyArg_ParseTuple(args, "O", &a) || !quat_arg(a, &q)) {
        return NULL;
    }
    qimu_quat_to_matrix_f32(q, m);
    return Py_BuildValue("((ddd)(ddd)(ddd))", (double)m[0][0], (double)m[0][1], (double)m[0][2],
                         (double)m[1][0], (double)m[1][1], (double)m[1][2], (double)m[2][0],
                         (double)m[2][1], (double)m[2][2]);
}

static PyObject *py_quat_from_matrix_f32(PyObject *s, PyObject *args)
{
    (void)s;
    double d[3][3];
    float m[3][3];
    if (!PyArg_ParseTuple(args, "((ddd)(ddd)(ddd))", &d[0][0], &d[0][1], &d[0][2], &d[1][0],
                          &d[1][1], &d[1][2], &d[2][0], &d[2][1], &d[2][2])) {
        return NULL;
    }
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) {
            m[i][j] = (float)d[i][j];
        }
    }
    return quat_ret(qimu_quat_from_matrix_f32((const float(*)[3])m));
}

static PyObject *py_quat_exp_f32(PyObject *s, PyObject *args)
{
    (void)s;
    PyObject *a;
    qimu_vec3_f32 v;
    if (!PyArg_ParseTuple(args, "O", &a) || !vec_arg(a, &v)) {
        return NULL;
    }
    return quat_ret(qimu_quat_exp_f32(v));
}

static PyObject *py_quat_from_two_vectors_f32(PyObject *s, PyObject *args)
{
    (void)s;
    PyObject *a, *b;
    qimu_vec3_f32 u, v;
    if (!PyArg_ParseTuple(args, "OO", &a, &b) || !vec_arg(a, &u) || !vec_arg(b, &v)) {
        return NULL;
    }
    return quat_ret(qimu_quat_from_two_vectors_f32(u, v));
}

static PyObject *py_quat_integrate_gyro_f32(PyObject *s, PyObject *args)
{
    (void)s;
    PyObject *a, *b;
    double dt;
    qimu_quat_f32 q;
    qimu_vec3_f32 w;
    if (!PyArg_ParseTuple(args, "OOd", &a, &b, &dt) || !quat_arg(a, &q) || !vec_arg(b, &w)) {
        return NULL;
    }
    return quat_ret(qimu_quat_integrate_gyro_f32(q, w, (float)dt));
}

static PyObject *py_quat_from_axis_angle_q30(PyObject *s, PyObject *args)
{
    (void)s;
    PyObject *a;
    int32_t angle;
    qimu_vec3_i32 v;
    if (!PyArg_ParseTuple(args, "Oi", &a, &angle) || !vecq_arg(a, &v)) {
        return NULL;
    }
    return quatq_ret(qimu_quat_from_axis_angle_q30(v, angle));
}

static PyObject *py_quat_integrate_gyro_q30(PyObject *s, PyObject *args)
{
    (void)s;
    PyObject *a, *b;
    unsigned int dt;
    qimu_quat_q30 q;
    qimu_vec3_i32 w;
    if (!PyArg_ParseTuple(args, "OOI", &a, &b, &dt) || !quatq_arg(a, &q) || !vecq_arg(b, &w)) {
        return NULL;
    }
    return quatq_ret(qimu_quat_integrate_gyro_q30(q, w, (uint32_t)dt));
}

static PyObject *py_quat_to_euler_zyx_q30(PyObject *s, PyObject *args)
{
    (void)s;
    PyObject *a;
    qimu_quat_q30 q;
    int32_t yaw, pitch, roll;
    if (!PyArg_ParseTuple(args, "O", &a) || !quatq_arg(a, &q)) {
        return NULL;
    }
    qimu_quat_to_euler_zyx_q30(q, &yaw, &pitch, &roll);
    return Py_BuildValue("(iii)", yaw, pitch, roll);
}

#define M(fn)                                                                                      \
    {                                                                                              \
#fn, py_##fn, METH_VARARGS, NULL                                                           \
    }
static PyMethodDef module_methods[] = {
    {"config_defaults", config_defaults, METH_NOARGS, "qimu_cf_config_default_f32() as a dict"},
    {"parse_f32", parse_f32, METH_O, "strtof() of a string"},
    M(quat_conj_f32),
    M(quat_inv_f32),
    M(quat_normalize_f32),
    M(quat_renormalize_f32),
    M(quat_canonical_f32),
    M(quat_mul_f32),
    M(quat_compose_f32),
    M(quat_norm_f32),
    M(quat_dot_f32),
    M(quat_angle_between_f32),
    M(quat_rotate_f32),
    M(quat_rotate_inv_f32),
    M(quat_slerp_f32),
    M(quat_nlerp_f32),
    M(quat_from_axis_angle_f32),
    M(quat_to_axis_angle_f32),
    M(quat_to_euler_zyx_f32),
    M(quat_from_euler_zyx_f32),
    M(quat_to_matrix_f32),
    M(quat_from_matrix_f32),
    M(quat_exp_f32),
    M(quat_log_f32),
    M(quat_from_two_vectors_f32),
    M(quat_integrate_gyro_f32),
    M(quat_conj_q30),
    M(quat_normalize_q30),
    M(quat_renormalize_q30),
    M(quat_mul_q30),
    M(quat_norm_q30),
    M(quat_dot_q30),
    M(quat_rotate_q30),
    M(quat_rotate_inv_q30),
    M(quat_slerp_q30),
    M(quat_nlerp_q30),
    M(quat_from_axis_angle_q30),
    M(quat_integrate_gyro_q30),
    M(quat_to_euler_zyx_q30),
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT,
    "qimu._core",
    "The qimu C library (lib/) for Python.",
    -1,
    module_methods,
    NULL,
    NULL,
    NULL,
    NULL,
};

PyMODINIT_FUNC PyInit__core(void)
{
    if (PyType_Ready(&FilterType) < 0) {
        return NULL;
    }
    PyObject *m = PyModule_Create(&module);
    if (m == NULL) {
        return NULL;
    }
    Py_INCREF(&FilterType);
    if (PyModule_AddObject(m, "Filter", (PyObject *)&FilterType) < 0 ||
        PyModule_AddStringConstant(m, "LIB_VERSION", QIMU_VERSION_STRING) < 0 ||
        PyModule_AddIntConstant(m, "RATE_FRAC", QIMU_RATE_FRAC) < 0 ||
        PyModule_AddIntConstant(m, "ACCEL_FRAC", QIMU_ACCEL_FRAC) < 0 ||
        PyModule_AddIntConstant(m, "MAG_FRAC", QIMU_MAG_FRAC_Q30) < 0 ||
        PyModule_AddIntConstant(m, "ANGLE_FRAC", QIMU_ANGLE_FRAC) < 0) {
        Py_DECREF(&FilterType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
