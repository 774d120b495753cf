/* SPDX-License-Identifier: Apache-2.0
 *
 * kinodyn.core._chain: the FK check, Jacobian and Newton refinement of chain_ik, compiled.
 *
 * A Chain holds a serial chain of revolute joints as Pinocchio's model has it (ChainIK reads it
 * from pin.Model): per joint its placement in the parent joint's frame at q = 0 and its axis in
 * its own frame, and the tip frame's placement in the last joint's frame. Forward kinematics is
 * Pinocchio's: oMi = oMparent * jointPlacement * exp(q a), oMtip = oMn * tipPlacement. The
 * functions mirror chain_ik's Python ones (docs there); the tests hold them to Pinocchio's
 * forwardKinematics, computeFrameJacobian (LOCAL) and log6. Units: m, rad. BENCHMARKS.md says
 * why this is compiled.
 *
 * Rotations are 3x3 row-major; a placement is (R, p) with x_parent = R x_child + p.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stddef.h>
#include <string.h>

#define MAX_JOINTS 32
#define MAX_SOLVED 6
/* EAIK's branches of one pose: 16 at most for six joints; far more is no answer of EAIK's */
#define MAX_BRANCHES 4096

typedef struct {
    double R[9];
    double p[3];
} Placement;

typedef struct {
    PyObject_HEAD
    int ready;                      /* set once, by a successful __init__: then immutable */
    int n;                          /* joints of the chain */
    int k;                          /* solved joints (the Jacobian's columns) */
    int solved[MAX_SOLVED];
    Placement joint[MAX_JOINTS];    /* each joint's placement in its parent's frame */
    double axis[MAX_JOINTS][3];     /* each joint's axis, in its own frame (unit) */
    int kind[MAX_JOINTS];           /* 0, 1, 2: the axis is +-x, +-y, +-z exactly; else -1 */
    Placement tip;                  /* the tip frame in the last joint's frame */
    Placement base;                 /* base_link in the root frame */
    Placement tool;                 /* EAIK's tool frame in the tip's */
    double sign[MAX_JOINTS];        /* EAIK's angle of each joint times this is the joint's */
    int continuous[MAX_JOINTS];     /* no position limits */
    double lower[MAX_JOINTS], upper[MAX_JOINTS];            /* the limits [rad] */
    double lower_check[MAX_JOINTS], upper_check[MAX_JOINTS]; /* widened by ANGLE_TOLERANCE */
    int nfree;
    int free_index[MAX_JOINTS];     /* joints whose value the seed gives */
    /* chain_ik's constants (given by ChainIK, written there) */
    double position_tolerance, orientation_tolerance;
    int newton_steps, stall_steps;
    double damping, min_damping, max_damping, undamped, max_step, rcond, singular_tolerance;
    double refine_radius, perturb_radius, idealised_radius;
    double search_duplicate_tolerance, duplicate_tolerance;
    double merging_tolerance, limit_snap, near, quaternion_tolerance;
} Chain;

/* ------------------------------------------------------------------------------------------
 * Placements
 * ------------------------------------------------------------------------------------------ */

static void compose(const Placement *a, const Placement *b, Placement *out)
{
    /* out = a * b (out may not alias a or b) */
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++)
            out->R[3 * i + j] = a->R[3 * i] * b->R[j] + a->R[3 * i + 1] * b->R[3 + j]
                                + a->R[3 * i + 2] * b->R[6 + j];
        out->p[i] = a->R[3 * i] * b->p[0] + a->R[3 * i + 1] * b->p[1] + a->R[3 * i + 2] * b->p[2]
                    + a->p[i];
    }
}

static void inverse_times(const Placement *a, const Placement *b, Placement *out)
{
    /* out = a^-1 * b */
    double d[3] = {b->p[0] - a->p[0], b->p[1] - a->p[1], b->p[2] - a->p[2]};
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++)
            out->R[3 * i + j] = a->R[i] * b->R[j] + a->R[3 + i] * b->R[3 + j]
                                + a->R[6 + i] * b->R[6 + j];
        out->p[i] = a->R[i] * d[0] + a->R[3 + i] * d[1] + a->R[6 + i] * d[2];
    }
}

/* R = A exp(angle [a]x) for a unit axis a (Rodrigues); about x, y or z only two columns mix. */
static void turned(const double *A, const double a[3], int kind, double angle, double *R)
{
    double s = sin(angle), c = cos(angle);
    if (kind >= 0) {
        int u = (kind + 1) % 3, v = (kind + 2) % 3;     /* the two columns that turn */
        double sign = a[kind];                          /* +1 or -1 */
        for (int r = 0; r < 3; r++) {
            double au = A[3 * r + u], av = A[3 * r + v];
            R[3 * r + kind] = A[3 * r + kind];
            R[3 * r + u] = c * au + sign * s * av;
            R[3 * r + v] = c * av - sign * s * au;
        }
        return;
    }
    double w = 1.0 - c, x = a[0], y = a[1], z = a[2];
    double E[9] = {c + w * x * x, w * x * y - s * z, w * x * z + s * y,
                   w * x * y + s * z, c + w * y * y, w * y * z - s * x,
                   w * x * z - s * y, w * y * z + s * x, c + w * z * z};
    for (int r = 0; r < 3; r++)
        for (int j = 0; j < 3; j++)
            R[3 * r + j] = A[3 * r] * E[j] + A[3 * r + 1] * E[3 + j] + A[3 * r + 2] * E[6 + j];
}

/* The joints' placements in the root frame (oMi) and the tip's, at q. */
static void forward(const Chain *chain, const double *q, Placement *joints, Placement *tip)
{
    Placement before;
    for (int i = 0; i < chain->n; i++) {
        if (i == 0)
            before = chain->joint[0];
        else
            compose(&joints[i - 1], &chain->joint[i], &before);
        /* (a rotation about the joint's own origin: the translation stays) */
        turned(before.R, chain->axis[i], chain->kind[i], q[i], joints[i].R);
        memcpy(joints[i].p, before.p, sizeof(before.p));
    }
    compose(&joints[chain->n - 1], &chain->tip, tip);
}

/* Position error [m] and rotation angle [rad] of the tip against the target (target^-1 tip). */
static void errors(const Placement *tip, const Placement *target, double out[2])
{
    Placement e;
    inverse_times(target, tip, &e);
    out[0] = sqrt(e.p[0] * e.p[0] + e.p[1] * e.p[1] + e.p[2] * e.p[2]);
    double x = e.R[7] - e.R[5], y = e.R[2] - e.R[6], z = e.R[3] - e.R[1];
    /* (atan2 of sine and cosine: accurate at every angle) */
    out[1] = atan2(0.5 * sqrt(x * x + y * y + z * z), 0.5 * (e.R[0] + e.R[4] + e.R[8] - 1.0));
}

/* Pinocchio's log6 of m: (v, w), the twist that moves the identity onto m in one unit time. */
static void log6(const Placement *m, double out[6])
{
    const double *R = m->R;
    double x = R[7] - R[5], y = R[2] - R[6], z = R[3] - R[1];
    double s = 0.5 * sqrt(x * x + y * y + z * z), c = 0.5 * (R[0] + R[4] + R[8] - 1.0);
    double t = atan2(s, c);
    double w[3];
    if (t < 3.0) {
        /* w = t / (2 sin t) vee(R - R^T); t / sin t -> 1 + t^2 / 6 */
        double f = (s > 1e-8) ? 0.5 * t / s : 0.5 * (1.0 + t * t / 6.0);
        w[0] = f * x; w[1] = f * y; w[2] = f * z;
    } else {
        /* near pi: the axis from the symmetric part, R + R^T = 2 c I + 2 (1 - c) a a^T: its
         * largest component from the diagonal, the others from that one's row (no square
         * root of a difference of nearly equal numbers) */
        double d = 1.0 - c, a[3];
        int big = (R[0] >= R[4] && R[0] >= R[8]) ? 0 : (R[4] >= R[8] ? 1 : 2);
        double v = (R[4 * big] - c) / d;
        a[big] = sqrt(v > 0.0 ? v : 0.0);
        for (int i = 0; i < 3; i++)
            if (i != big)
                a[i] = (R[3 * big + i] + R[3 * i + big]) / (2.0 * d * a[big]);
        /* and the whole axis by the antisymmetric part, where it says anything */
        double vee[3] = {x, y, z};
        if (a[0] * vee[0] + a[1] * vee[1] + a[2] * vee[2] < 0.0)
            for (int i = 0; i < 3; i++) a[i] = -a[i];
        double norm = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
        for (int i = 0; i < 3; i++) w[i] = t * a[i] / norm;
    }
    double alpha, beta, tt = t * t;
    if (t > 1e-4) {
        /* t sin t / (2 (1 - cos t)), without 1 - cos t's cancellation at small t */
        alpha = 0.5 * t / tan(0.5 * t);
        beta = (1.0 - alpha) / tt;
    } else {
        alpha = 1.0 - tt / 12.0 - tt * tt / 720.0;
        beta = 1.0 / 12.0 + tt / 720.0;
    }
    const double *p = m->p;
    double wp = w[0] * p[0] + w[1] * p[1] + w[2] * p[2];
    double cross[3] = {w[1] * p[2] - w[2] * p[1], w[2] * p[0] - w[0] * p[2],
                       w[0] * p[1] - w[1] * p[0]};
    for (int i = 0; i < 3; i++) {
        out[i] = alpha * p[i] - 0.5 * cross[i] + beta * wp * w[i];
        out[3 + i] = w[i];
    }
}

/* The tip's LOCAL Jacobian (6 x k, row-major) of the solved joints, from the placements. */
static void jacobian(const Chain *chain, const Placement *joints, const Placement *tip,
                     double *J)
{
    const double *Rt = tip->R;
    for (int c = 0; c < chain->k; c++) {
        int i = chain->solved[c];
        const double *R = joints[i].R, *a = chain->axis[i];
        double w[3], d[3], v[3];
        for (int r = 0; r < 3; r++) {
            w[r] = R[3 * r] * a[0] + R[3 * r + 1] * a[1] + R[3 * r + 2] * a[2];
            d[r] = tip->p[r] - joints[i].p[r];
        }
        v[0] = w[1] * d[2] - w[2] * d[1];
        v[1] = w[2] * d[0] - w[0] * d[2];
        v[2] = w[0] * d[1] - w[1] * d[0];
        for (int r = 0; r < 3; r++) {
            J[r * chain->k + c] = Rt[r] * v[0] + Rt[3 + r] * v[1] + Rt[6 + r] * v[2];
            J[(3 + r) * chain->k + c] = Rt[r] * w[0] + Rt[3 + r] * w[1] + Rt[6 + r] * w[2];
        }
    }
}

/* ------------------------------------------------------------------------------------------
 * Small dense linear algebra (6 x k, k <= 6)
 * ------------------------------------------------------------------------------------------ */

/* One-sided Jacobi SVD of A (6 x k, row-major): A = U diag(s) V^T. U overwrites a copy. */
static void svd(const double *A, int k, double *U, double *s, double *V)
{
    memcpy(U, A, sizeof(double) * 6 * k);
    for (int i = 0; i < k; i++)
        for (int j = 0; j < k; j++) V[i * k + j] = (i == j) ? 1.0 : 0.0;
    for (int sweep = 0; sweep < 60; sweep++) {
        int rotated = 0;
        for (int p = 0; p < k - 1; p++) {
            for (int q = p + 1; q < k; q++) {
                double alpha = 0.0, beta = 0.0, gamma = 0.0;
                for (int r = 0; r < 6; r++) {
                    double up = U[r * k + p], uq = U[r * k + q];
                    alpha += up * up; beta += uq * uq; gamma += up * uq;
                }
                if (gamma == 0.0 || fabs(gamma) <= 1e-15 * sqrt(alpha * beta))
                    continue;
                rotated = 1;
                double zeta = (beta - alpha) / (2.0 * gamma);
                double t = (zeta >= 0.0 ? 1.0 : -1.0) / (fabs(zeta) + sqrt(1.0 + zeta * zeta));
                double c = 1.0 / sqrt(1.0 + t * t), sn = c * t;
                for (int r = 0; r < 6; r++) {
                    double up = U[r * k + p], uq = U[r * k + q];
                    U[r * k + p] = c * up - sn * uq;
                    U[r * k + q] = sn * up + c * uq;
                }
                for (int r = 0; r < k; r++) {
                    double vp = V[r * k + p], vq = V[r * k + q];
                    V[r * k + p] = c * vp - sn * vq;
                    V[r * k + q] = sn * vp + c * vq;
                }
            }
        }
        if (!rotated)
            break;
    }
    for (int j = 0; j < k; j++) {
        double norm = 0.0;
        for (int r = 0; r < 6; r++) norm += U[r * k + j] * U[r * k + j];
        s[j] = sqrt(norm);
    }
}

/* Whether J^T J - 2 tolerance^2 trace(J^T J) I (J 6 x 6, row-major) is positive definite: its
 * LDL^T factors with every pivot d_j > 0 (one division per pivot, no square root). */
static int well_conditioned(const double *J, double tolerance)
{
    double N[36], L[36], d[6], inverse[6], trace = 0.0;
    for (int i = 0; i < 6; i++) {
        for (int j = 0; j <= i; j++) {
            double sum = 0.0;
            for (int r = 0; r < 6; r++) sum += J[6 * r + i] * J[6 * r + j];
            N[6 * i + j] = sum;
        }
        trace += N[7 * i];
    }
    double shift = 2.0 * tolerance * tolerance * trace;
    for (int j = 0; j < 6; j++) {
        double pivot = N[7 * j] - shift;
        for (int m = 0; m < j; m++) pivot -= L[6 * j + m] * L[6 * j + m] * d[m];
        if (!(pivot > 0.0))
            return 0;
        d[j] = pivot;
        inverse[j] = 1.0 / pivot;
        for (int i = j + 1; i < 6; i++) {
            double sum = N[6 * i + j];
            for (int m = 0; m < j; m++) sum -= L[6 * i + m] * L[6 * j + m] * d[m];
            L[6 * i + j] = sum * inverse[j];
        }
    }
    return 1;
}

/* Least squares x = A^+ b (minimal norm), singular values <= rcond * largest set to zero. */
static void lstsq(const double *A, int k, const double *b, double rcond, double *x)
{
    double U[36], s[MAX_SOLVED], V[36];
    svd(A, k, U, s, V);
    double largest = 0.0;
    for (int j = 0; j < k; j++) largest = s[j] > largest ? s[j] : largest;
    for (int i = 0; i < k; i++) x[i] = 0.0;
    for (int j = 0; j < k; j++) {
        if (!(s[j] > rcond * largest))
            continue;
        double dot = 0.0;                   /* u_j . b / s_j, u_j = U_j / s_j */
        for (int r = 0; r < 6; r++) dot += U[r * k + j] * b[r];
        double f = dot / (s[j] * s[j]);
        for (int i = 0; i < k; i++) x[i] += f * V[i * k + j];
    }
}

/* Solve (J^T J + damping I) x = J^T e by Cholesky; 0 when the matrix is not positive. */
static int damped_step(const double *J, int k, const double *e, double damping, double *x)
{
    double N[36], L[36], y[MAX_SOLVED], g[MAX_SOLVED];
    for (int i = 0; i < k; i++) {
        g[i] = 0.0;
        for (int r = 0; r < 6; r++) g[i] += J[r * k + i] * e[r];
        for (int j = 0; j < k; j++) {
            double sum = 0.0;
            for (int r = 0; r < 6; r++) sum += J[r * k + i] * J[r * k + j];
            N[i * k + j] = sum + (i == j ? damping : 0.0);
        }
    }
    for (int i = 0; i < k; i++) {
        for (int j = 0; j <= i; j++) {
            double sum = N[i * k + j];
            for (int m = 0; m < j; m++) sum -= L[i * k + m] * L[j * k + m];
            if (i == j) {
                if (!(sum > 0.0))
                    return 0;
                L[i * k + i] = sqrt(sum);
            } else {
                L[i * k + j] = sum / L[j * k + j];
            }
        }
    }
    for (int i = 0; i < k; i++) {
        double sum = g[i];
        for (int m = 0; m < i; m++) sum -= L[i * k + m] * y[m];
        y[i] = sum / L[i * k + i];
    }
    for (int i = k - 1; i >= 0; i--) {
        double sum = y[i];
        for (int m = i + 1; m < k; m++) sum -= L[m * k + i] * x[m];
        x[i] = sum / L[i * k + i];
    }
    return 1;
}

/* ------------------------------------------------------------------------------------------
 * Arguments
 * ------------------------------------------------------------------------------------------ */

/*
 * A C-contiguous float64 buffer of the given shape: ndim dimensions, each of shape[i] (-1: any).
 * On failure an exception is set and nothing is held.
 */
static int get_shaped(PyObject *obj, Py_buffer *view, int writable, int ndim,
                      const Py_ssize_t *shape, const char *what)
{
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) < 0)
        return 0;
    int ok = view->format != NULL && strcmp(view->format, "d") == 0 && view->ndim == ndim;
    for (int i = 0; ok && i < ndim; i++)
        ok = shape[i] < 0 || view->shape[i] == shape[i];
    if (!ok) {
        PyBuffer_Release(view);
        PyErr_Format(PyExc_ValueError, "%s: a C-contiguous float64 array of that shape", what);
    }
    return ok;
}

/* Rows of `row` doubles: shape (B, row), or (row,) for one. */
static int get_rows_buffer(PyObject *obj, Py_buffer *view, Py_ssize_t row, const char *what)
{
    Py_ssize_t one[1] = {row}, many[2] = {-1, row};
    if (PyObject_CheckBuffer(obj)) {
        Py_buffer probe;
        if (PyObject_GetBuffer(obj, &probe, PyBUF_ND) == 0) {
            int ndim = probe.ndim;
            PyBuffer_Release(&probe);
            if (ndim == 1)
                return get_shaped(obj, view, 0, 1, one, what);
        } else {
            PyErr_Clear();
        }
    }
    return get_shaped(obj, view, 0, 2, many, what);
}

/* A target placement from a 4x4 homogeneous matrix (row-major float64). */
static int get_target(PyObject *obj, Placement *target)
{
    Py_buffer view;
    static const Py_ssize_t shape[2] = {4, 4};
    if (!get_shaped(obj, &view, 0, 2, shape, "a placement (4x4 homogeneous)"))
        return 0;
    const double *h = view.buf;
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) target->R[3 * i + j] = h[4 * i + j];
        target->p[i] = h[4 * i + 3];
    }
    PyBuffer_Release(&view);
    return 1;
}

static PyObject *errors_tuple(const double e[2])
{
    return Py_BuildValue("(dd)", e[0], e[1]);
}

/* ------------------------------------------------------------------------------------------
 * Chain
 * ------------------------------------------------------------------------------------------ */

/* Read n doubles from a sequence (any floats) into out. */
static int get_sequence(PyObject *obj, int n, double *out, const char *what)
{
    if (PyObject_CheckBuffer(obj)) {            /* (a float64 array: one copy) */
        Py_buffer view;
        if (PyObject_GetBuffer(obj, &view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) == 0) {
            int doubles = view.format != NULL && strcmp(view.format, "d") == 0
                          && view.ndim == 1 && view.len == n * (Py_ssize_t)sizeof(double);
            if (doubles)
                memcpy(out, view.buf, sizeof(double) * n);
            PyBuffer_Release(&view);
            if (doubles)
                return 1;
        } else {
            PyErr_Clear();                      /* (read it as a sequence) */
        }
    }
    /* (a tuple of its own: an item's __float__ may change the sequence it came from) */
    PyObject *seq = PySequence_Check(obj) ? PySequence_Tuple(obj) : NULL;
    if (seq == NULL) {
        if (!PyErr_Occurred() || PyErr_ExceptionMatches(PyExc_TypeError)) {
            PyErr_Clear();
            PyErr_Format(PyExc_TypeError, "%s: a sequence of %d numbers", what, n);
        }
        return 0;
    }
    if (PyTuple_GET_SIZE(seq) != n) {
        Py_DECREF(seq);
        PyErr_Format(PyExc_ValueError, "%s: %d values", what, n);
        return 0;
    }
    for (int i = 0; i < n; i++) {
        out[i] = PyFloat_AsDouble(PyTuple_GET_ITEM(seq, i));
        if (out[i] == -1.0 && PyErr_Occurred()) {
            Py_DECREF(seq);
            return 0;
        }
    }
    Py_DECREF(seq);
    return 1;
}

/* Read a sequence of joint indices (each in [0, n)) into out; their count, or -1. */
static int get_indices(PyObject *obj, int n, int most, int *out, const char *what)
{
    PyObject *seq = PySequence_Tuple(obj);      /* (its own: see get_sequence) */
    if (seq == NULL)
        return -1;
    Py_ssize_t count = PyTuple_GET_SIZE(seq);
    if (count > most) {
        Py_DECREF(seq);
        PyErr_Format(PyExc_ValueError, "%s: at most %d", what, most);
        return -1;
    }
    for (Py_ssize_t c = 0; c < count; c++) {
        long index = PyLong_AsLong(PyTuple_GET_ITEM(seq, c));
        if (index < 0 || index >= n) {
            Py_DECREF(seq);
            if (!PyErr_Occurred())
                PyErr_Format(PyExc_ValueError, "%s: index %ld outside the chain", what, index);
            return -1;
        }
        out[c] = (int)index;
    }
    Py_DECREF(seq);
    return (int)count;
}

static int get_constant(PyObject *constants, const char *name, double *out)
{
    PyObject *value = PyDict_GetItemString(constants, name);      /* borrowed */
    if (value == NULL) {
        PyErr_Format(PyExc_KeyError, "constants: %s missing", name);
        return 0;
    }
    *out = PyFloat_AsDouble(value);
    return !(*out == -1.0 && PyErr_Occurred());
}

static int Chain_init(Chain *chain, PyObject *args, PyObject *kwargs)
{
    /* (read into a copy, given to the object only when all is read: a Chain never changes
     * once made, so the threads of ChainIK.with_own_data's twins may share it) */
    Chain copy, *self = &copy;
    if (chain->ready) {
        PyErr_SetString(PyExc_TypeError, "a Chain is made once: make another one");
        return -1;
    }
    memset(&copy, 0, sizeof(copy));
    static char *names[] = {"placements", "axes", "tip", "base", "tool", "solved", "signs",
                            "continuous", "limits", "check_limits", "free", "constants", NULL};
    PyObject *placements, *axes, *tip, *base, *tool, *solved, *signs, *continuous, *limits;
    PyObject *check_limits, *free, *constants;
    if (!PyArg_ParseTupleAndKeywords(args, kwargs, "OOOOOOOOOOOO!", names, &placements, &axes,
                                     &tip, &base, &tool, &solved, &signs, &continuous, &limits,
                                     &check_limits, &free, &PyDict_Type, &constants))
        return -1;
    Py_buffer pv, av;
    static const Py_ssize_t placement_shape[3] = {-1, 4, 4};
    if (!get_shaped(placements, &pv, 0, 3, placement_shape, "placements (n, 4, 4)"))
        return -1;
    int n = (int)pv.shape[0];
    if (n < 1 || n > MAX_JOINTS) {
        PyBuffer_Release(&pv);
        PyErr_Format(PyExc_ValueError, "a chain of 1 to %d joints, got %d", MAX_JOINTS, n);
        return -1;
    }
    Py_ssize_t axes_shape[2] = {n, 3};
    if (!get_shaped(axes, &av, 0, 2, axes_shape, "axes (n, 3)")) {
        PyBuffer_Release(&pv);
        return -1;
    }
    self->n = n;
    const double *h = pv.buf, *a = av.buf;
    for (int i = 0; i < n; i++) {
        for (int r = 0; r < 3; r++) {
            for (int c = 0; c < 3; c++) self->joint[i].R[3 * r + c] = h[16 * i + 4 * r + c];
            self->joint[i].p[r] = h[16 * i + 4 * r + 3];
            self->axis[i][r] = a[3 * i + r];
        }
        self->kind[i] = -1;
        for (int r = 0; r < 3; r++)
            if (fabs(a[3 * i + r]) == 1.0 && a[3 * i + (r + 1) % 3] == 0.0
                && a[3 * i + (r + 2) % 3] == 0.0)
                self->kind[i] = r;
    }
    PyBuffer_Release(&pv);
    PyBuffer_Release(&av);
    if (!get_target(tip, &self->tip) || !get_target(base, &self->base)
        || !get_target(tool, &self->tool))
        return -1;
    self->k = get_indices(solved, n, MAX_SOLVED, self->solved, "solved");
    if (self->k < 0)
        return -1;
    if (self->k < 1) {
        PyErr_SetString(PyExc_ValueError, "solved: at least one joint");
        return -1;
    }
    self->nfree = get_indices(free, n, MAX_JOINTS, self->free_index, "free");
    if (self->nfree < 0)
        return -1;
    double flags[MAX_JOINTS], bounds[2 * MAX_JOINTS], check_bounds[2 * MAX_JOINTS];
    if (!get_sequence(signs, n, self->sign, "signs")
        || !get_sequence(continuous, n, flags, "continuous")
        || !get_sequence(limits, 2 * n, bounds, "limits (lower, upper per joint, flat)")
        || !get_sequence(check_limits, 2 * n, check_bounds, "check_limits"))
        return -1;
    for (int i = 0; i < n; i++) {
        self->continuous[i] = flags[i] != 0.0;
        self->lower[i] = bounds[2 * i];
        self->upper[i] = bounds[2 * i + 1];
        self->lower_check[i] = check_bounds[2 * i];
        self->upper_check[i] = check_bounds[2 * i + 1];
    }
    double steps, stall;
    if (!get_constant(constants, "POSITION_TOLERANCE", &self->position_tolerance)
        || !get_constant(constants, "ORIENTATION_TOLERANCE", &self->orientation_tolerance)
        || !get_constant(constants, "NEWTON_STEPS", &steps)
        || !get_constant(constants, "DAMPING", &self->damping)
        || !get_constant(constants, "MIN_DAMPING", &self->min_damping)
        || !get_constant(constants, "MAX_DAMPING", &self->max_damping)
        || !get_constant(constants, "UNDAMPED", &self->undamped)
        || !get_constant(constants, "MAX_STEP", &self->max_step)
        || !get_constant(constants, "STALL_STEPS", &stall)
        || !get_constant(constants, "LSTSQ_RCOND", &self->rcond)
        || !get_constant(constants, "SINGULAR_TOLERANCE", &self->singular_tolerance)
        || !get_constant(constants, "refine_radius", &self->refine_radius)
        || !get_constant(constants, "perturb_radius", &self->perturb_radius)
        || !get_constant(constants, "idealised_radius", &self->idealised_radius)
        || !get_constant(constants, "SEARCH_DUPLICATE_TOLERANCE",
                         &self->search_duplicate_tolerance)
        || !get_constant(constants, "DUPLICATE_TOLERANCE", &self->duplicate_tolerance)
        || !get_constant(constants, "MERGING_TOLERANCE", &self->merging_tolerance)
        || !get_constant(constants, "LIMIT_SNAP", &self->limit_snap)
        || !get_constant(constants, "NEAR", &self->near)
        || !get_constant(constants, "QUATERNION_TOLERANCE", &self->quaternion_tolerance))
        return -1;
    if (!(steps >= 0.0 && steps <= 1e6 && stall >= 0.0 && stall <= 1e6)) {
        PyErr_SetString(PyExc_ValueError, "NEWTON_STEPS and STALL_STEPS: 0 to 10^6");
        return -1;
    }
    self->newton_steps = (int)steps;
    self->stall_steps = (int)stall;
    /* (the data after the object's header) */
    size_t header = offsetof(Chain, ready);
    memcpy((char *)chain + header, (char *)self + header, sizeof(Chain) - header);
    chain->ready = 1;
    return 0;
}

static int get_q(const Chain *self, PyObject *obj, double *q, Py_buffer *view)
{
    Py_ssize_t shape[1] = {self->n};
    if (!get_shaped(obj, view, 0, 1, shape, "q (n joint angles)"))
        return 0;
    memcpy(q, view->buf, sizeof(double) * self->n);
    PyBuffer_Release(view);
    return 1;
}

static int ready(const Chain *self)
{
    if (!self->ready)
        PyErr_SetString(PyExc_ValueError, "the Chain was not made (its __init__ failed or did "
                                          "not run)");
    return self->ready;
}

static PyObject *Chain_check(Chain *self, PyObject *args)
{
    if (!ready(self))
        return NULL;
    PyObject *branches, *target_obj;
    Placement target, joints[MAX_JOINTS], tip;
    Py_buffer view;
    if (!PyArg_ParseTuple(args, "OO", &branches, &target_obj) || !get_target(target_obj, &target))
        return NULL;
    if (!get_rows_buffer(branches, &view, self->n, "branches (B, n)"))
        return NULL;
    Py_ssize_t count = view.len / (Py_ssize_t)sizeof(double) / self->n;
    PyObject *out = PyList_New(count);
    for (Py_ssize_t b = 0; out != NULL && b < count; b++) {
        double e[2];
        forward(self, (const double *)view.buf + b * self->n, joints, &tip);
        errors(&tip, &target, e);
        PyObject *item = errors_tuple(e);
        if (item == NULL) {
            Py_CLEAR(out);
            break;
        }
        PyList_SET_ITEM(out, b, item);
    }
    PyBuffer_Release(&view);
    return out;
}

/* Newton on the chain from q0 (chain_ik._refine's documentation); 1 and (q, e) once it passes. */
static int refine(const Chain *self, const double *q0, const Placement *target, double *q_out,
                  double e_out[2])
{
    Placement joints[MAX_JOINTS], tip, rest, trial_joints[MAX_JOINTS], trial_tip;
    double q[MAX_JOINTS], trial[MAX_JOINTS], error[6], trial_error[6], J[36], step[MAX_SOLVED];
    int n = self->n, k = self->k;
    memcpy(q, q0, sizeof(double) * n);
    forward(self, q, joints, &tip);
    inverse_times(&tip, target, &rest);
    log6(&rest, error);
    double size = 0.0;
    for (int r = 0; r < 6; r++) size += error[r] * error[r];
    size = sqrt(size);
    double damping = self->damping, best = size;
    int stalled = 0;
    for (int iteration = 0; iteration < self->newton_steps; iteration++) {
        if (!isfinite(size) || damping > self->max_damping || stalled >= self->stall_steps)
            return 0;                           /* not converging: no solution near */
        jacobian(self, joints, &tip, J);
        int newton = size <= self->undamped;
        if (newton) {
            /* Gauss-Newton, the minimal step (a singular branch keeps its neighbours) */
            lstsq(J, k, error, self->rcond, step);
        } else {
            /* Levenberg-Marquardt: the damping keeps a far branch's steps short */
            if (!damped_step(J, k, error, damping, step))
                return 0;
            double length = 0.0;
            for (int i = 0; i < k; i++) length += step[i] * step[i];
            length = sqrt(length);
            if (length > self->max_step)
                for (int i = 0; i < k; i++) step[i] *= self->max_step / length;
        }
        memcpy(trial, q, sizeof(double) * n);
        for (int i = 0; i < k; i++) trial[self->solved[i]] += step[i];
        forward(self, trial, trial_joints, &trial_tip);
        errors(&trial_tip, target, e_out);
        if (e_out[0] <= self->position_tolerance && e_out[1] <= self->orientation_tolerance) {
            memcpy(q_out, trial, sizeof(double) * n);
            return 1;
        }
        inverse_times(&trial_tip, target, &rest);
        log6(&rest, trial_error);
        double trial_size = 0.0;
        for (int r = 0; r < 6; r++) trial_size += trial_error[r] * trial_error[r];
        trial_size = sqrt(trial_size);
        if (newton || trial_size < size) {      /* taken: less damping */
            memcpy(q, trial, sizeof(double) * n);
            memcpy(joints, trial_joints, sizeof(Placement) * n);
            tip = trial_tip;
            memcpy(error, trial_error, sizeof(error));
            size = trial_size;
            damping = fmax(damping * 0.1, self->min_damping);
        } else {                                /* refused: more damping */
            damping *= 10.0;
        }
        if (size < 0.5 * best) {
            best = size;
            stalled = 0;
        } else {
            stalled++;
        }
    }
    return 0;
}

static PyObject *float_list(const double *values, int n)
{
    PyObject *out = PyList_New(n);
    for (int i = 0; out != NULL && i < n; i++) {
        PyObject *value = PyFloat_FromDouble(values[i]);
        if (value == NULL) {
            Py_CLEAR(out);
            break;
        }
        PyList_SET_ITEM(out, i, value);
    }
    return out;
}

static PyObject *Chain_refine(Chain *self, PyObject *args)
{
    if (!ready(self))
        return NULL;
    PyObject *q_obj, *target_obj;
    Placement target;
    Py_buffer view;
    double q[MAX_JOINTS], found[MAX_JOINTS], e[2];
    if (!PyArg_ParseTuple(args, "OO", &q_obj, &target_obj) || !get_target(target_obj, &target)
        || !get_q(self, q_obj, q, &view))
        return NULL;
    if (!refine(self, q, &target, found, e))
        Py_RETURN_NONE;
    return Py_BuildValue("(N(dd))", float_list(found, self->n), e[0], e[1]);
}

/* ------------------------------------------------------------------------------------------
 * Angles: as kinodyn.core.rrp.angle_within and chain_ik's helpers, operation for operation
 * ------------------------------------------------------------------------------------------ */

#define PI 3.141592653589793
#define TWO_PI (2.0 * PI)

/* Python's float %: the result has the sign of b. */
static double py_mod(double a, double b)
{
    double mod = fmod(a, b);
    if (mod != 0.0) {
        if ((b < 0.0) != (mod < 0.0))
            mod += b;
    } else {
        mod = copysign(0.0, b);
    }
    return mod;
}

/* chain_ik._same: within tolerance in every joint, modulo 2 pi. */
static int same(const double *a, const double *b, int n, double tolerance)
{
    for (int i = 0; i < n; i++) {
        double d = fabs(a[i] - b[i]);
        if (d <= tolerance)
            continue;
        if (d < TWO_PI - tolerance)
            return 0;                   /* (no multiple of 2 pi within tolerance of d) */
        if (!(fabs(py_mod(a[i] - b[i] + PI, TWO_PI) - PI) <= tolerance))
            return 0;                   /* (also a NaN: no value's duplicate) */
    }
    return 1;
}

/* rrp.angle_within: 1 and *out, the equivalent in [lower, upper] closest to target; else 0. */
static int angle_within(double angle, double lower, double upper, double target, double *out)
{
    if (!isfinite(angle))
        return 0;
    double k_lower = ceil((lower - angle) / TWO_PI), k_upper = floor((upper - angle) / TWO_PI);
    if (k_lower > k_upper)
        return 0;
    double k_near = floor((target - angle) / TWO_PI);
    double below = angle + fmin(fmax(k_near, k_lower), k_upper) * TWO_PI;
    double above = angle + fmin(fmax(k_near + 1.0, k_lower), k_upper) * TWO_PI;
    double best = fabs(above - target) <= fabs(below - target) ? above : below;
    *out = fmin(fmax(best, lower), upper);
    return 1;
}

/* chain_ik._closest_equivalent: of two equally close, the larger. */
static double closest_equivalent(double angle, double target)
{
    double k = floor((target - angle) / TWO_PI);
    double below = angle + k * TWO_PI, above = angle + (k + 1.0) * TWO_PI;
    return fabs(above - target) <= fabs(below - target) ? above : below;
}

static int passes(const Chain *self, const double e[2])
{
    return e[0] <= self->position_tolerance && e[1] <= self->orientation_tolerance;
}

/* The tip's Jacobian of the solved joints in the root frame (6 x k): the LOCAL one's rows
 * turned by the tip's rotation, which changes no singular value. */
static void root_jacobian(const Chain *chain, const Placement *joints, const Placement *tip,
                          double *J)
{
    for (int c = 0; c < chain->k; c++) {
        int i = chain->solved[c];
        const double *R = joints[i].R, *a = chain->axis[i];
        double w[3], d[3];
        for (int r = 0; r < 3; r++) {
            w[r] = R[3 * r] * a[0] + R[3 * r + 1] * a[1] + R[3 * r + 2] * a[2];
            d[r] = tip->p[r] - joints[i].p[r];
        }
        J[c] = w[1] * d[2] - w[2] * d[1];
        J[chain->k + c] = w[2] * d[0] - w[0] * d[2];
        J[2 * chain->k + c] = w[0] * d[1] - w[1] * d[0];
        for (int r = 0; r < 3; r++) J[(3 + r) * chain->k + c] = w[r];
    }
}

/* Whether the Jacobian of the solved joints is rank deficient at the placements. */
static int singular_at(const Chain *self, const Placement *joints, const Placement *tip)
{
    double J[36], U[36], s[6], V[36], low = INFINITY, high = 0.0;
    if (self->k < 6)                    /* fewer joints than a pose has: no rank-6 question */
        return 0;
    root_jacobian(self, joints, tip, J);
    /* proven well conditioned without the SVD: sigma_max^2 <= trace(J^T J), so when
     * J^T J - 2 tolerance^2 trace I is positive definite (its LDL^T pivots are positive; the 2
     * covers the rounding of J^T J, ~1e-15 trace) sigma_min > tolerance sigma_max */
    if (well_conditioned(J, self->singular_tolerance))
        return 0;
    svd(J, 6, U, s, V);
    for (int j = 0; j < 6; j++) {
        low = fmin(low, s[j]);
        high = fmax(high, s[j]);
    }
    return low <= self->singular_tolerance * high;
}

/* Whether the Jacobian of the solved joints is rank deficient at one of the rows. */
static int singular_rows(const Chain *self, const double *rows, Py_ssize_t count)
{
    Placement joints[MAX_JOINTS], tip;
    for (Py_ssize_t b = 0; b < count && self->k == 6; b++) {
        forward(self, rows + b * self->n, joints, &tip);
        if (singular_at(self, joints, &tip))
            return 1;
    }
    return 0;
}

/* Rows of n doubles from a sequence of sequences (Python lists); NULL with an error set. */
static double *get_rows(const Chain *self, PyObject *obj, Py_ssize_t *count)
{
    PyObject *seq = PySequence_Tuple(obj);      /* (its own: see get_sequence) */
    if (seq == NULL)
        return NULL;
    *count = PyTuple_GET_SIZE(seq);
    double *rows = PyMem_Malloc(sizeof(double) * self->n * (*count > 0 ? *count : 1));
    if (rows == NULL) {
        Py_DECREF(seq);
        PyErr_NoMemory();
        return NULL;
    }
    for (Py_ssize_t b = 0; b < *count; b++) {
        if (!get_sequence(PyTuple_GET_ITEM(seq, b), self->n, rows + b * self->n,
                          "a row of joint values")) {
            PyMem_Free(rows);
            Py_DECREF(seq);
            return NULL;
        }
    }
    Py_DECREF(seq);
    return rows;
}

static void put_homogeneous(const Placement *m, double *h)
{
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) h[4 * i + j] = m->R[3 * i + j];
        h[4 * i + 3] = m->p[i];
    }
    h[12] = h[13] = h[14] = 0.0;
    h[15] = 1.0;
}

/*
 * A pose (x y z, qx qy qz qw) checked as ChainIK.invalid_pose does (finite; the quaternion's
 * norm within quaternion_tolerance of 1) and, when valid, written as EAIK's pose (the tip's
 * pose in base_link times the tool frame) and the goal (the tip's pose in the root frame),
 * each 4x4 at eaik and goal. Returns whether it is valid.
 */
static int pose_of(const Chain *self, const double *v, double *eaik, double *goal)
{
    double sum = 0.0;
    for (int i = 0; i < 7; i++)
        if (!isfinite(v[i]))
            return 0;
    for (int i = 3; i < 7; i++) sum += v[i] * v[i];
    double norm = sqrt(sum);
    if (fabs(norm - 1.0) > self->quaternion_tolerance)
        return 0;
    /* Eigen's Quaternion::normalized().toRotationMatrix() */
    double x = v[3] / norm, y = v[4] / norm, z = v[5] / norm, w = v[6] / norm;
    double tx = 2 * x, ty = 2 * y, tz = 2 * z;
    double twx = tx * w, twy = ty * w, twz = tz * w, txx = tx * x, txy = ty * x, txz = tz * x;
    double tyy = ty * y, tyz = tz * y, tzz = tz * z;
    Placement in_base = {{1 - (tyy + tzz), txy - twz, txz + twy,
                          txy + twz, 1 - (txx + tzz), tyz - twx,
                          txz - twy, tyz + twx, 1 - (txx + tyy)},
                         {v[0], v[1], v[2]}};
    Placement out;
    compose(&in_base, &self->tool, &out);
    put_homogeneous(&out, eaik);
    compose(&self->base, &in_base, &out);
    put_homogeneous(&out, goal);
    return 1;
}

/* Writable float64 placements: (4, 4) when count < 0, else (count, 4, 4). */
static int get_writable(PyObject *obj, Py_buffer *view, Py_ssize_t count, const char *what)
{
    Py_ssize_t one[2] = {4, 4}, many[3] = {count, 4, 4};
    return count < 0 ? get_shaped(obj, view, 1, 2, one, what)
                     : get_shaped(obj, view, 1, 3, many, what);
}

/* pose(position, quaternion, eaik (4x4 out), goal (4x4 out)) -> valid (see pose_of). */
static PyObject *Chain_pose(Chain *self, PyObject *args)
{
    if (!ready(self))
        return NULL;
    PyObject *position, *quaternion, *eaik_obj, *goal_obj;
    double v[7];
    Py_buffer eaik, goal;
    if (!PyArg_ParseTuple(args, "OOOO", &position, &quaternion, &eaik_obj, &goal_obj)
        || !get_sequence(position, 3, v, "position (x, y, z)")
        || !get_sequence(quaternion, 4, v + 3, "quaternion (x, y, z, w)"))
        return NULL;
    if (!get_writable(eaik_obj, &eaik, -1, "eaik (4, 4)"))
        return NULL;
    if (!get_writable(goal_obj, &goal, -1, "goal (4, 4)")) {
        PyBuffer_Release(&eaik);
        return NULL;
    }
    int valid = pose_of(self, v, eaik.buf, goal.buf);
    PyBuffer_Release(&eaik);
    PyBuffer_Release(&goal);
    return PyBool_FromLong(valid);
}

/* poses(rows (N, 7), eaik (N, 4, 4) out, goal (N, 4, 4) out, valid (N,) bool out). */
static PyObject *Chain_poses(Chain *self, PyObject *args)
{
    if (!ready(self))
        return NULL;
    PyObject *rows_obj, *eaik_obj, *goal_obj, *valid_obj;
    Py_buffer rows, eaik, goal, valid;
    if (!PyArg_ParseTuple(args, "OOOO", &rows_obj, &eaik_obj, &goal_obj, &valid_obj)
        || !get_rows_buffer(rows_obj, &rows, 7, "poses (N, 7)"))
        return NULL;
    Py_ssize_t count = rows.len / (Py_ssize_t)sizeof(double) / 7;
    if (!get_writable(eaik_obj, &eaik, count, "eaik (N, 4, 4)")) {
        PyBuffer_Release(&rows);
        return NULL;
    }
    if (!get_writable(goal_obj, &goal, count, "goal (N, 4, 4)")) {
        PyBuffer_Release(&rows);
        PyBuffer_Release(&eaik);
        return NULL;
    }
    if (PyObject_GetBuffer(valid_obj, &valid, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | PyBUF_WRITABLE) < 0
        || valid.format == NULL || strcmp(valid.format, "?") != 0 || valid.ndim != 1
        || valid.len != count) {
        if (!PyErr_Occurred())
            PyErr_Format(PyExc_ValueError, "valid: a writable bool array of %zd", count);
        else
            valid.buf = NULL;
        if (valid.buf != NULL)
            PyBuffer_Release(&valid);
        PyBuffer_Release(&rows);
        PyBuffer_Release(&eaik);
        PyBuffer_Release(&goal);
        return NULL;
    }
    for (Py_ssize_t i = 0; i < count; i++)
        ((char *)valid.buf)[i] = (char)pose_of(self, (const double *)rows.buf + 7 * i,
                                               (double *)eaik.buf + 16 * i,
                                               (double *)goal.buf + 16 * i);
    PyBuffer_Release(&rows);
    PyBuffer_Release(&eaik);
    PyBuffer_Release(&goal);
    PyBuffer_Release(&valid);
    Py_RETURN_NONE;
}

/* chain_ik._answer's first stage, on C arrays (see Chain_first). */
typedef struct {
    Py_ssize_t count;           /* exact rows (passed, or refined onto a solution) */
    double *rows, *errs;        /* count x n, count x 2 */
    Py_ssize_t lost;            /* rows that did not pass: flagged, or refined in vain */
    double *lost_rows;          /* lost x n */
    double *lost_miss;          /* lost: each one's position error [m] */
    int has_closest;
    double closest[2];          /* the closest miss (position, orientation) */
    int singular;
} Stage;

static int nearby_needed(const Chain *self, const Stage *stage, long pairs);

/* EAIK's Q (B x n, any strides) and flags (B bools) into a Stage of capacity B; 0: error set.
 * The branches that pass first, then the refined ones, each compared with all that passed: a
 * branch refined onto a solution EAIK also gives exactly agrees with it only to about the
 * check, so it would not be dropped as a duplicate later (and would make the pose singular). */
static int first_stage(const Chain *self, PyObject *q_obj, PyObject *flag_obj,
                       const Placement *goal, Stage *out, double **memory)
{
    Py_buffer qv, fv;
    Placement joints[MAX_JOINTS], tip;
    int n = self->n;
    if (PyObject_GetBuffer(q_obj, &qv, PyBUF_RECORDS_RO) < 0)
        return 0;
    if (qv.ndim != 2 || strcmp(qv.format, "d") != 0 || qv.shape[1] != n) {
        PyBuffer_Release(&qv);
        PyErr_Format(PyExc_ValueError, "Q: a float64 array of B x %d", n);
        return 0;
    }
    Py_ssize_t count = qv.shape[0];
    if (PyObject_GetBuffer(flag_obj, &fv, PyBUF_RECORDS_RO) < 0) {
        PyBuffer_Release(&qv);
        return 0;
    }
    if (fv.ndim != 1 || strcmp(fv.format, "?") != 0 || fv.shape[0] != count
        || count > MAX_BRANCHES) {
        PyBuffer_Release(&qv);
        PyBuffer_Release(&fv);
        PyErr_Format(PyExc_ValueError, "flagged: %zd bools, Q: at most %d branches", count,
                     MAX_BRANCHES);
        return 0;
    }
    /* rows, lost rows (n each), errors (2), misses (2 and a flag), lost misses per branch */
    double *all = PyMem_Malloc(sizeof(double) * ((2 * n + 6) * count + 1));
    if (all == NULL) {
        PyBuffer_Release(&qv);
        PyBuffer_Release(&fv);
        PyErr_NoMemory();
        return 0;
    }
    *memory = all;
    out->rows = all;
    out->lost_rows = all + n * count;
    out->errs = all + 2 * n * count;
    out->lost_miss = all + (2 * n + 5) * count;
    /* the branches that missed: their rows, position errors and flags */
    double *missed = all + (2 * n + 2) * count;
    Py_ssize_t misses = 0;
    out->count = out->lost = 0;
    out->has_closest = out->singular = 0;
    for (Py_ssize_t b = 0; b < count; b++) {
        double e[2], *row = out->rows + out->count * n;
        for (int j = 0; j < n; j++) {
            double value;               /* (memcpy: any strides, aligned or not) */
            memcpy(&value, (const char *)qv.buf + b * qv.strides[0] + j * qv.strides[1],
                   sizeof(value));
            row[j] = value * self->sign[j];
        }
        forward(self, row, joints, &tip);
        errors(&tip, goal, e);
        if (passes(self, e)) {
            out->errs[2 * out->count] = e[0];
            out->errs[2 * out->count + 1] = e[1];
            out->count++;
            out->singular = out->singular || singular_at(self, joints, &tip);  /* (its FK) */
        } else if (isfinite(e[0])) {
            /* (a miss kept in lost_rows' space until the second pass; lost rows go there in
             * order, never past the misses read so far) */
            double *kept = out->lost_rows + misses * n;
            memcpy(kept, row, sizeof(double) * n);
            missed[2 * misses] = e[0];
            missed[2 * misses + 1] = e[1];
            missed[2 * count + misses] =
                *(const char *)((const char *)fv.buf + b * fv.strides[0]) != 0;
            misses++;
        }
    }
    for (Py_ssize_t b = 0; b < misses; b++) {
        double refined[MAX_JOINTS], add_e[2], row[MAX_JOINTS];
        const double *e = missed + 2 * b;
        memcpy(row, out->lost_rows + b * n, sizeof(double) * n);
        int near = e[0] <= self->refine_radius;
        if (near && refine(self, row, goal, refined, add_e)) {
            int known = 0;
            for (Py_ssize_t i = 0; i < out->count && !known; i++)
                known = same(refined, out->rows + i * n, n, self->search_duplicate_tolerance);
            if (!known) {
                memcpy(out->rows + out->count * n, refined, sizeof(double) * n);
                out->errs[2 * out->count] = add_e[0];
                out->errs[2 * out->count + 1] = add_e[1];
                out->count++;
                out->singular = out->singular || singular_rows(self, refined, 1);
            }
            continue;
        }
        if (!out->has_closest || e[0] < out->closest[0]
            || (e[0] == out->closest[0] && e[1] < out->closest[1])) {
            out->closest[0] = e[0];
            out->closest[1] = e[1];
            out->has_closest = 1;
        }
        /* (a flagged branch can miss by far: a placeholder at a degenerate subproblem) */
        if (missed[2 * count + b] != 0.0 || near) {
            out->lost_miss[out->lost] = e[0];
            memcpy(out->lost_rows + n * out->lost++, row, sizeof(double) * n);
        }
    }
    PyBuffer_Release(&qv);
    PyBuffer_Release(&fv);
    return 1;
}

static PyObject *rows_list(const double *rows, Py_ssize_t count, int n)
{
    PyObject *out = PyList_New(count);
    for (Py_ssize_t b = 0; out != NULL && b < count; b++) {
        PyObject *row = float_list(rows + b * n, n);
        if (row == NULL)
            Py_CLEAR(out);
        else
            PyList_SET_ITEM(out, b, row);
    }
    return out;
}

/*
 * first(Q, flagged, goal, parallel_pairs): chain_ik._answer's first stage for EAIK's branches Q
 * (B x n, any strides; EAIK's angles, turned by the signs here) and its least-squares flags
 * (B bools) at the goal (4x4, root frame): each branch checked; one that misses refined when
 * its tip is within refine_radius. Returns (exact rows, their errors, the closest miss (errors)
 * or None, whether nearby poses are needed (nearby_needed), singular).
 */
static PyObject *Chain_first(Chain *self, PyObject *args)
{
    if (!ready(self))
        return NULL;
    PyObject *q_obj, *flag_obj, *goal_obj;
    Placement goal;
    Stage stage;
    long pairs;
    double *memory = NULL;
    if (!PyArg_ParseTuple(args, "OOOl", &q_obj, &flag_obj, &goal_obj, &pairs)
        || !get_target(goal_obj, &goal)
        || !first_stage(self, q_obj, flag_obj, &goal, &stage, &memory))
        return NULL;
    PyObject *exact = rows_list(stage.rows, stage.count, self->n);
    PyObject *errors_out = PyList_New(stage.count);
    for (Py_ssize_t i = 0; errors_out != NULL && i < stage.count; i++) {
        PyObject *pair = errors_tuple(stage.errs + 2 * i);
        if (pair == NULL)
            Py_CLEAR(errors_out);
        else
            PyList_SET_ITEM(errors_out, i, pair);
    }
    PyObject *closest = stage.has_closest ? errors_tuple(stage.closest) : (Py_INCREF(Py_None), Py_None);
    int nearby = nearby_needed(self, &stage, pairs);
    PyMem_Free(memory);
    if (exact == NULL || errors_out == NULL || closest == NULL) {
        Py_XDECREF(exact);
        Py_XDECREF(errors_out);
        Py_XDECREF(closest);
        return NULL;
    }
    return Py_BuildValue("(NNNOO)", exact, errors_out, closest, nearby ? Py_True : Py_False,
                         stage.singular ? Py_True : Py_False);
}

/* chain_ik._answer's last stage on m rows and their errors (both changed in place). */
static PyObject *finish_stage(const Chain *self, double *rows, double *errs, Py_ssize_t m,
                              const Placement *goal, const double *seed, int singular)
{
    Placement joints[MAX_JOINTS], tip;
    int n = self->n;
    PyObject *out = NULL, *broken = NULL;
    double *placed = PyMem_Malloc(sizeof(double) * (n + 1) * (m > 0 ? m : 1));
    Py_ssize_t *order = PyMem_Malloc(sizeof(Py_ssize_t) * (m > 0 ? m : 1));
    Py_ssize_t *branch_of = PyMem_Malloc(sizeof(Py_ssize_t) * (m > 0 ? m : 1));
    if (placed == NULL || order == NULL || branch_of == NULL) {
        PyErr_NoMemory();
        goto done;
    }
    /* values beyond a limit by at most limit_snap (EAIK's rounding): onto the limit */
    for (Py_ssize_t i = 0; i < m; i++) {
        double *row = rows + i * n, moved[MAX_JOINTS];
        int any = 0;
        memcpy(moved, row, sizeof(double) * n);
        for (int c = 0; c < self->k; c++) {
            int j = self->solved[c];
            double value = row[j], lower = self->lower[j], upper = self->upper[j], unused;
            if (self->continuous[j] || (lower <= value && value <= upper)
                || angle_within(value, self->lower_check[j], self->upper_check[j], 0.0, &unused))
                continue;
            double limits[2] = {lower, upper};
            for (int l = 0; l < 2; l++) {
                double equivalent = value + TWO_PI * rint((limits[l] - value) / TWO_PI);
                if (fabs(equivalent - limits[l]) <= self->limit_snap) {
                    moved[j] = limits[l];
                    any = 1;
                    break;
                }
            }
        }
        if (any) {
            double e[2];
            forward(self, moved, joints, &tip);
            errors(&tip, goal, e);
            if (passes(self, e)) {
                memcpy(row, moved, sizeof(double) * n);
                errs[2 * i] = e[0];
                errs[2 * i + 1] = e[1];
            }
        }
    }
    for (int f = 0; f < self->nfree; f++)      /* exactly the seed's values */
        for (Py_ssize_t i = 0; i < m; i++)
            rows[i * n + self->free_index[f]] = seed[self->free_index[f]];
    /* two within duplicate_tolerance are one (the first kept; each compared with all before) */
    Py_ssize_t unique = 0;
    for (Py_ssize_t i = 0; i < m; i++) {
        int keep = 1;
        for (Py_ssize_t j = 0; j < i && keep; j++)
            keep = !same(rows + i * n, rows + j * n, n, self->duplicate_tolerance);
        branch_of[i] = keep;
    }
    for (Py_ssize_t i = 0; i < m; i++) {
        if (!branch_of[i])
            continue;
        if (unique != i) {
            memcpy(rows + unique * n, rows + i * n, sizeof(double) * n);
            errs[2 * unique] = errs[2 * i];
            errs[2 * unique + 1] = errs[2 * i + 1];
        }
        unique++;
    }
    m = unique;
    /* two branches merging (the arm stretched out) make the pose singular too */
    for (Py_ssize_t i = 0; i < m && !singular; i++)
        for (Py_ssize_t j = 0; j < i && !singular; j++)
            singular = same(rows + i * n, rows + j * n, n, self->merging_tolerance);
    broken = PyList_New(0);
    if (broken == NULL)
        goto done;
    Py_ssize_t count = 0;
    for (Py_ssize_t i = 0; i < m; i++) {
        double *values = placed + count * (n + 1), distance = 0.0;
        int bad = -1;
        for (int j = 0; j < n && bad < 0; j++) {
            double angle = rows[i * n + j], target = seed[j];
            double lower = self->lower_check[j], upper = self->upper_check[j];
            if (!(lower <= angle && angle <= upper && -self->near < angle - target
                  && angle - target < self->near)) {
                if (self->continuous[j])
                    angle = closest_equivalent(angle, target);
                else if (!angle_within(angle, lower, upper, target, &angle))
                    bad = j;
            }
            values[j] = angle;
            distance += fabs(angle - target);
        }
        if (bad >= 0) {
            PyObject *item = Py_BuildValue("(nid)", i, bad, rows[i * n + bad]);
            if (item == NULL || PyList_Append(broken, item) < 0) {
                Py_XDECREF(item);
                goto done;
            }
            Py_DECREF(item);
            continue;
        }
        values[n] = distance;
        /* a stable insertion by distance: ties keep EAIK's order */
        Py_ssize_t at = count;
        while (at > 0 && placed[order[at - 1] * (n + 1) + n] > distance) {
            order[at] = order[at - 1];
            at--;
        }
        order[at] = count;
        branch_of[count] = i;
        count++;
    }
    PyObject *solutions = PyTuple_New(count), *position = PyTuple_New(count);
    PyObject *orientation = PyTuple_New(count);
    int ok = solutions != NULL && position != NULL && orientation != NULL;
    for (Py_ssize_t r = 0; ok && r < count; r++) {
        const double *values = placed + order[r] * (n + 1);
        const double *e = errs + 2 * branch_of[order[r]];
        PyObject *solution = PyTuple_New(n);
        ok = solution != NULL;
        for (int j = 0; ok && j < n; j++) {
            PyObject *value = PyFloat_FromDouble(values[j]);
            ok = value != NULL;
            if (ok)
                PyTuple_SET_ITEM(solution, j, value);
        }
        if (solution != NULL)
            PyTuple_SET_ITEM(solutions, r, solution);
        PyObject *p = PyFloat_FromDouble(e[0]), *o = PyFloat_FromDouble(e[1]);
        ok = ok && p != NULL && o != NULL;
        if (p != NULL)
            PyTuple_SET_ITEM(position, r, p);
        if (o != NULL)
            PyTuple_SET_ITEM(orientation, r, o);
    }
    if (ok) {
        out = Py_BuildValue("(NNNONn)", solutions, position, orientation,
                            singular ? Py_True : Py_False, broken, m);
        broken = NULL;          /* (given to out) */
    } else {
        Py_XDECREF(solutions);
        Py_XDECREF(position);
        Py_XDECREF(orientation);
    }
done:
    Py_XDECREF(broken);
    PyMem_Free(placed);
    PyMem_Free(order);
    PyMem_Free(branch_of);
    return out;
}

static int get_seed(const Chain *self, PyObject *seed_obj, double *seed)
{
    for (int j = 0; j < self->n; j++) seed[j] = 0.0;
    return seed_obj == Py_None || get_sequence(seed_obj, self->n, seed, "seed");
}

/*
 * finish(exact, errors, goal, seed or None, singular): chain_ik._answer's last stage. Values
 * beyond a limit by at most limit_snap put on it (kept if they pass), the free joints given
 * the seed's values, duplicates dropped, merging branches making the pose singular, each
 * value the equivalent within its limits closest to the seed's (else to 0), ordered by
 * distance (stable). Returns (solutions, position errors, orientation errors, singular,
 * [(index, joint, value) of each branch breaking a limit], branches after duplicates).
 */
static PyObject *Chain_finish(Chain *self, PyObject *args)
{
    if (!ready(self))
        return NULL;
    PyObject *exact_obj, *errors_obj, *goal_obj, *seed_obj;
    int singular;
    Placement goal;
    double seed[MAX_JOINTS];
    if (!PyArg_ParseTuple(args, "OOOOp", &exact_obj, &errors_obj, &goal_obj, &seed_obj,
                          &singular) || !get_target(goal_obj, &goal)
        || !get_seed(self, seed_obj, seed))
        return NULL;
    Py_ssize_t m;
    double *rows = get_rows(self, exact_obj, &m);
    if (rows == NULL)
        return NULL;
    double *errs = PyMem_Malloc(sizeof(double) * 2 * (m > 0 ? m : 1));
    PyObject *seq = PySequence_Tuple(errors_obj);   /* (its own: see get_sequence) */
    PyObject *out = NULL;
    if (errs == NULL)
        PyErr_NoMemory();
    if (errs == NULL || seq == NULL)
        goto done;
    if (PyTuple_GET_SIZE(seq) != m) {
        PyErr_SetString(PyExc_ValueError, "errors: one pair per row");
        goto done;
    }
    for (Py_ssize_t i = 0; i < m; i++)
        if (!get_sequence(PyTuple_GET_ITEM(seq, i), 2, errs + 2 * i, "errors"))
            goto done;
    out = finish_stage(self, rows, errs, m, &goal, seed, singular);
done:
    Py_XDECREF(seq);
    PyMem_Free(rows);
    PyMem_Free(errs);
    return out;
}

/* Pairs of the solved joints' axes parallel (within singular_tolerance) at q. */
static long parallel_pairs(const Chain *self, const double *q)
{
    Placement joints[MAX_JOINTS], tip;
    double w[MAX_SOLVED][3];
    forward(self, q, joints, &tip);
    for (int c = 0; c < self->k; c++) {
        const double *R = joints[self->solved[c]].R, *a = self->axis[self->solved[c]];
        for (int r = 0; r < 3; r++)
            w[c][r] = R[3 * r] * a[0] + R[3 * r + 1] * a[1] + R[3 * r + 2] * a[2];
    }
    long pairs = 0;
    for (int a = 0; a < self->k; a++) {
        for (int b = 0; b < a; b++) {
            double x = w[a][1] * w[b][2] - w[a][2] * w[b][1];
            double y = w[a][2] * w[b][0] - w[a][0] * w[b][2];
            double z = w[a][0] * w[b][1] - w[a][1] * w[b][0];
            double dot = w[a][0] * w[b][0] + w[a][1] * w[b][1] + w[a][2] * w[b][2];
            pairs += atan2(sqrt(x * x + y * y + z * z), fabs(dot)) <= self->singular_tolerance;
        }
    }
    return pairs;
}

/*
 * Whether chain_ik must look at nearby poses:
 * - no exact branch while EAIK's closest misses by at most idealised_radius (at a singular pose
 *   the idealised chain's branches can miss the real one's and their refinement fail; a pose
 *   just out of reach misses by more, unless the chain is solved as it is);
 * - a branch lost (flagged, or refined in vain) where the pose is singular;
 * - a lost branch with more parallel axes than the chain has (parallel_pairs) and than the
 *   pose's other branches have: EAIK met a degenerate subproblem there. (A pose can make two
 *   axes parallel in every branch, a UR's tool pointing down its axis 6 along axis 1: that is
 *   no degenerate subproblem.)
 * A lost branch counts however far it misses where some branch is exact (EAIK's placeholder at
 * a degenerate subproblem can miss by a metre); where none is, the pose may be out of reach,
 * its flagged branches approximations, and only those within perturb_radius count.
 */
static int nearby_needed(const Chain *self, const Stage *stage, long pairs)
{
    if (stage->count == 0 && stage->has_closest && stage->closest[0] <= self->idealised_radius)
        return 1;
    long most = 0, fewest = -1;         /* (-1: none counted yet) */
    for (Py_ssize_t i = 0; i < stage->lost; i++) {
        if (stage->count == 0 && !(stage->lost_miss[i] <= self->perturb_radius))
            continue;
        if (stage->singular)
            return 1;
        long lost_pairs = parallel_pairs(self, stage->lost_rows + i * self->n);
        most = lost_pairs > most ? lost_pairs : most;
        fewest = (fewest < 0 || lost_pairs < fewest) ? lost_pairs : fewest;
    }
    if (most <= pairs)
        return 0;
    for (Py_ssize_t i = 0; i < stage->count && fewest >= most; i++) {
        long exact_pairs = parallel_pairs(self, stage->rows + i * self->n);
        fewest = exact_pairs < fewest ? exact_pairs : fewest;
    }
    return most > fewest;
}

/*
 * answer(Q, flagged, goal, seed or None, parallel_pairs): first and finish in one call, for
 * a chain of six solved joints. Returns finish's tuple; (closest or None,) when no branch is
 * exact; None when ChainIK must look at nearby poses (nearby_needed).
 */
static PyObject *Chain_answer(Chain *self, PyObject *args)
{
    if (!ready(self))
        return NULL;
    PyObject *q_obj, *flag_obj, *goal_obj, *seed_obj, *out = NULL;
    long pairs;
    Placement goal;
    Stage stage;
    double seed[MAX_JOINTS], *memory = NULL;
    if (!PyArg_ParseTuple(args, "OOOOl", &q_obj, &flag_obj, &goal_obj, &seed_obj, &pairs)
        || !get_target(goal_obj, &goal) || !get_seed(self, seed_obj, seed)
        || !first_stage(self, q_obj, flag_obj, &goal, &stage, &memory))
        return NULL;
    if (nearby_needed(self, &stage, pairs)) {
        Py_INCREF(Py_None);
        out = Py_None;
    } else if (stage.count == 0) {
        out = stage.has_closest ? Py_BuildValue("((dd))", stage.closest[0], stage.closest[1])
                                : Py_BuildValue("(O)", Py_None);
    } else {
        out = finish_stage(self, stage.rows, stage.errs, stage.count, &goal, seed,
                           stage.singular);
    }
    PyMem_Free(memory);
    return out;
}

static PyObject *Chain_singular(Chain *self, PyObject *args)
{
    if (!ready(self))
        return NULL;
    PyObject *branches;
    Py_buffer view;
    if (!PyArg_ParseTuple(args, "O", &branches)
        || !get_rows_buffer(branches, &view, self->n, "branches (B, n)"))
        return NULL;
    int singular = singular_rows(self, view.buf, view.len / (Py_ssize_t)sizeof(double) / self->n);
    PyBuffer_Release(&view);
    return PyBool_FromLong(singular);
}

static PyObject *Chain_parallel_axes(Chain *self, PyObject *args)
{
    if (!ready(self))
        return NULL;
    PyObject *q_obj;
    Py_buffer view;
    double q[MAX_JOINTS];
    if (!PyArg_ParseTuple(args, "O", &q_obj) || !get_q(self, q_obj, q, &view))
        return NULL;
    return PyLong_FromLong(parallel_pairs(self, q));
}

static PyObject *Chain_tip(Chain *self, PyObject *args)
{
    if (!ready(self))
        return NULL;
    /* (the tests' handle on the FK: the tip's 4x4 homogeneous placement, nested lists) */
    PyObject *q_obj;
    Py_buffer view;
    double q[MAX_JOINTS];
    Placement joints[MAX_JOINTS], tip;
    if (!PyArg_ParseTuple(args, "O", &q_obj) || !get_q(self, q_obj, q, &view))
        return NULL;
    forward(self, q, joints, &tip);
    const double *R = tip.R, *p = tip.p;
    return Py_BuildValue("((dddd)(dddd)(dddd)(dddd))", R[0], R[1], R[2], p[0], R[3], R[4], R[5],
                         p[1], R[6], R[7], R[8], p[2], 0.0, 0.0, 0.0, 1.0);
}

static PyObject *Chain_jacobian(Chain *self, PyObject *args)
{
    if (!ready(self))
        return NULL;
    /* (the tests' handle: the LOCAL Jacobian of the solved joints, 6 rows of k) */
    PyObject *q_obj;
    Py_buffer view;
    double q[MAX_JOINTS], J[36];
    Placement joints[MAX_JOINTS], tip;
    if (!PyArg_ParseTuple(args, "O", &q_obj) || !get_q(self, q_obj, q, &view))
        return NULL;
    forward(self, q, joints, &tip);
    jacobian(self, joints, &tip, J);
    PyObject *rows = PyList_New(6);
    for (int r = 0; rows != NULL && r < 6; r++) {
        PyObject *row = PyList_New(self->k);
        if (row == NULL) {
            Py_CLEAR(rows);
            break;
        }
        PyList_SET_ITEM(rows, r, row);
        for (int c = 0; rows != NULL && c < self->k; c++) {
            PyObject *value = PyFloat_FromDouble(J[r * self->k + c]);
            if (value == NULL)
                Py_CLEAR(rows);
            else
                PyList_SET_ITEM(row, c, value);
        }
    }
    return rows;
}

static PyObject *module_log6(PyObject *module, PyObject *arg)
{
    /* (the tests' handle: Pinocchio's log6 of a 4x4 homogeneous placement, (v, w)) */
    Placement m;
    double out[6];
    if (!get_target(arg, &m))
        return NULL;
    log6(&m, out);
    return Py_BuildValue("(dddddd)", out[0], out[1], out[2], out[3], out[4], out[5]);
}

static PyMethodDef Chain_methods[] = {
    {"check", (PyCFunction)Chain_check, METH_VARARGS,
     "check(branches (B, n), target 4x4) -> [(position error [m], orientation error [rad])]"},
    {"refine", (PyCFunction)Chain_refine, METH_VARARGS,
     "refine(q (n,), target 4x4) -> (q list, (errors)) once it passes the check, else None"},
    {"pose", (PyCFunction)Chain_pose, METH_VARARGS,
     "pose(position, quaternion, eaik 4x4 out, goal 4x4 out) -> whether the pose is valid"},
    {"poses", (PyCFunction)Chain_poses, METH_VARARGS,
     "poses(rows (N, 7), eaik (N, 4, 4) out, goal (N, 4, 4) out, valid (N,) out)"},
    {"answer", (PyCFunction)Chain_answer, METH_VARARGS,
     "answer(Q, flagged, goal, seed, parallel_pairs) -> finish's tuple, (closest,) or None"},
    {"first", (PyCFunction)Chain_first, METH_VARARGS,
     "first(Q (B, n), flagged (B,), goal 4x4, parallel_pairs) -> (exact, errors, closest, nearby, "
     "singular)"},
    {"finish", (PyCFunction)Chain_finish, METH_VARARGS,
     "finish(exact, errors, goal, seed, singular) -> (solutions, position errors, "
     "orientation errors, singular, broken, branches)"},
    {"singular", (PyCFunction)Chain_singular, METH_VARARGS,
     "singular(branches (B, n)) -> whether the solved joints' Jacobian is rank deficient at one"},
    {"parallel_axes", (PyCFunction)Chain_parallel_axes, METH_VARARGS,
     "parallel_axes(q (n,)) -> pairs of solved joints' axes parallel at q"},
    {"tip", (PyCFunction)Chain_tip, METH_VARARGS,
     "tip(q (n,)) -> the tip's placement in the root frame, 4x4 nested tuples"},
    {"jacobian", (PyCFunction)Chain_jacobian, METH_VARARGS,
     "jacobian(q (n,)) -> the tip's LOCAL Jacobian of the solved joints, 6 lists of k"},
    {NULL, NULL, 0, NULL}};

static PyTypeObject ChainType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "kinodyn.core._chain.Chain",
    .tp_basicsize = sizeof(Chain),
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "A serial revolute chain as Pinocchio's model has it (see the module).",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Chain_init,
    .tp_methods = Chain_methods,
};

static PyMethodDef module_methods[] = {
    {"log6", (PyCFunction)module_log6, METH_O, "log6(placement 4x4) -> (vx, vy, vz, wx, wy, wz)"},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_chain",
                                    "chain_ik's FK check, Jacobian and refinement, compiled.",
                                    -1, module_methods};

PyMODINIT_FUNC PyInit__chain(void)
{
    if (PyType_Ready(&ChainType) < 0)
        return NULL;
    PyObject *m = PyModule_Create(&module);
    if (m == NULL)
        return NULL;
    Py_INCREF(&ChainType);
    if (PyModule_AddObject(m, "Chain", (PyObject *)&ChainType) < 0) {
        Py_DECREF(&ChainType);
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
