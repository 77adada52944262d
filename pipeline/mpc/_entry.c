/* The C entry of PLDP's general solver (pipeline.mpc.dense): one call from Python to the compiled kernel with no
 * numba dispatcher in between.
 *
 * numba's dispatcher costs ~70 ns an array argument (its type, then a reference-counted wrapper made and freed),
 * ~1.2 us for the kernel's 17 arguments, and a Solution built from Python costs ~1 us more: on a 16-variable MPC
 * QP the kernel itself takes 1.5-2.5 us. This entry checks its arguments' types itself (exact ndarrays, C order,
 * aligned, native float64 / int64), fills a descriptor of raw addresses and sizes (DESCRIPTOR_FIELDS below, the
 * same list as pipeline.mpc.dense_kernel.DESCRIPTOR_FIELDS), calls the kernel's C function
 * (pipeline.mpc.dense_kernel._solve_c, a numba cfunc whose address it is given) and builds the Solution's arrays
 * and the Solution itself (its slots set directly, as its __init__ would).
 *
 * Entry(consts, index, max_iter, tol, kernel_address, solution_type)
 *     consts, index: the solver's buffers (kept alive by the entry: the kernel writes its kept factor and scratch
 *     there; index[0], index[1] are n and m, which size the outputs); max_iter: the solve's iteration limit;
 *     tol: the kernel's multiplier tolerance; kernel_address: _solve_c.address (a module global of
 *     pipeline.mpc.dense_kernel: it lives as long as the process); solution_type: pipeline.mpc.pldp.Solution (a
 *     dataclass with slots u, active, sides, iterations, status, multipliers). Initialised once.
 * Entry.solve(check, Q, A, p, lb, ub, warm_start, exact) -> Solution | int
 *     The plain case: check True or False (then Q and A are not read), arrays as above (read-only ones too: the
 *     kernel does not write them), warm_start None or a Solution (exactly that type) whose active and sides are
 *     None or int64 arrays, exact True or False, no iteration limit. Returns the Solution of an optimal solve or
 *     of one that stopped at the iteration limit; otherwise an int: -1 when the call is not the plain case, or
 *     the kernel's status (another Q and A, an input error, an infeasible QP, no feasible start): the caller
 *     then takes numba's entry, which reports each of them.
 *
 * The call holds the GIL throughout (as numba's entry does): one solver answers one call at a time, so the
 * kernel's scratch is the solver's own. Its outputs go to a buffer of the call itself (on the stack when small),
 * from which the answer's arrays are made: nothing of a call stays in the entry.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <structmember.h>
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>
#include <stdint.h>
#include <string.h>

#define DESCRIPTOR_FIELDS \
    X(consts) X(consts_size) X(index) X(index_size) X(check) X(Q) X(Q_rows) X(Q_cols) X(A) X(A_rows) X(A_cols) \
    X(p) X(p_size) X(lb) X(lb_size) X(ub) X(ub_size) X(rows) X(rows_size) X(sides) X(sides_size) X(max_iter) \
    X(exact) X(dual) X(out_f) X(out_f_size) X(out_i) X(out_i_size) X(iterations) X(k) X(bad)

enum {
#define X(name) D_##name,
    DESCRIPTOR_FIELDS
#undef X
    D_SIZE
};

static const char *descriptor_names[] = {
#define X(name) #name,
    DESCRIPTOR_FIELDS
#undef X
};

#define ENTRY_VERSION 2  /* pipeline.mpc.dense.ENTRY_VERSION: raised with any change of this module's API */
#define STATUS_OPTIMAL 0
#define STATUS_ITERATION_LIMIT 1
#define NOT_PLAIN -1

typedef int64_t (*kernel_fn)(int64_t *descriptor, double tol);

static const char *solution_fields[] = {"u", "active", "sides", "iterations", "status", "multipliers"};
#define N_FIELDS 6

typedef struct {
    PyObject_HEAD
    PyObject *consts, *index, *solution_type;
    PyMemberDef *members[N_FIELDS];
    kernel_fn kernel;
    double tol;
    Py_ssize_t n, cap;
    int64_t max_iter;
} Entry;

static PyObject *str_active, *str_sides;
static double no_matrix[1];  /* the valid memory of arguments the kernel does not read (sizes 0) */
static int64_t no_rows[1];

/* Whether o is an exact ndarray of ndim dimensions, native type_num entries, C order and aligned. */
static inline int plain(PyObject *o, int ndim, int type_num)
{
    if (!PyArray_CheckExact(o))
        return 0;
    PyArrayObject *a = (PyArrayObject *)o;
    return PyArray_NDIM(a) == ndim && PyArray_TYPE(a) == type_num && PyArray_ISCARRAY_RO(a)
           && PyArray_ISNOTSWAPPED(a);
}

static inline void put(int64_t *d, int field, PyObject *o)
{
    PyArrayObject *a = (PyArrayObject *)o;
    d[field] = (int64_t)(intptr_t)PyArray_DATA(a);
    d[field + 1] = (int64_t)PyArray_DIM(a, 0);
}

static PyObject *new_array(Py_ssize_t size, int type_num, const void *from, size_t bytes)
{
    npy_intp dims[1] = {size};
    PyObject *a = PyArray_SimpleNew(1, dims, type_num);
    if (a != NULL && bytes)
        memcpy(PyArray_DATA((PyArrayObject *)a), from, bytes);
    return a;
}

static PyObject *entry_solve(Entry *self, PyObject *check, PyObject *Q, PyObject *A, PyObject *p, PyObject *lb,
                             PyObject *ub, PyObject *warm, PyObject *exact)
{
    int64_t d[D_SIZE];
    if ((check != Py_True && check != Py_False) || (exact != Py_True && exact != Py_False))
        return PyLong_FromLong(NOT_PLAIN);
    if (!plain(p, 1, NPY_DOUBLE) || !plain(lb, 1, NPY_DOUBLE) || !plain(ub, 1, NPY_DOUBLE))
        return PyLong_FromLong(NOT_PLAIN);
    d[D_check] = check == Py_True;
    if (d[D_check]) {
        if (!plain(Q, 2, NPY_DOUBLE) || !plain(A, 2, NPY_DOUBLE))
            return PyLong_FromLong(NOT_PLAIN);
        d[D_Q] = (int64_t)(intptr_t)PyArray_DATA((PyArrayObject *)Q);
        d[D_Q_rows] = PyArray_DIM((PyArrayObject *)Q, 0);
        d[D_Q_cols] = PyArray_DIM((PyArrayObject *)Q, 1);
        d[D_A] = (int64_t)(intptr_t)PyArray_DATA((PyArrayObject *)A);
        d[D_A_rows] = PyArray_DIM((PyArrayObject *)A, 0);
        d[D_A_cols] = PyArray_DIM((PyArrayObject *)A, 1);
    } else {  /* not read: empty matrices over valid memory */
        d[D_Q] = d[D_A] = (int64_t)(intptr_t)no_matrix;
        d[D_Q_rows] = d[D_Q_cols] = d[D_A_rows] = d[D_A_cols] = 0;
    }
    put(d, D_p, p);
    put(d, D_lb, lb);
    put(d, D_ub, ub);
    d[D_rows] = d[D_sides] = (int64_t)(intptr_t)no_rows;
    d[D_rows_size] = d[D_sides_size] = 0;
    PyObject *active = NULL, *sides = NULL;
    if (warm != Py_None) {
        if ((PyObject *)Py_TYPE(warm) != self->solution_type)
            return PyLong_FromLong(NOT_PLAIN);  /* a point, or another type: numba's entry validates it */
        active = PyObject_GetAttr(warm, str_active);
        if (active == NULL)
            return NULL;
        sides = PyObject_GetAttr(warm, str_sides);
        if (sides == NULL) {
            Py_DECREF(active);
            return NULL;
        }
        if (active != Py_None && sides != Py_None) {
            if (!plain(active, 1, NPY_INT64) || !plain(sides, 1, NPY_INT64)) {
                Py_DECREF(active);
                Py_DECREF(sides);
                return PyLong_FromLong(NOT_PLAIN);
            }
            put(d, D_rows, active);
            put(d, D_sides, sides);
        }
    }
    d[D_consts] = (int64_t)(intptr_t)PyArray_DATA((PyArrayObject *)self->consts);
    d[D_consts_size] = PyArray_DIM((PyArrayObject *)self->consts, 0);
    d[D_index] = (int64_t)(intptr_t)PyArray_DATA((PyArrayObject *)self->index);
    d[D_index_size] = PyArray_DIM((PyArrayObject *)self->index, 0);
    d[D_max_iter] = self->max_iter;
    d[D_exact] = d[D_dual] = exact == Py_True;  /* no iteration limit: an exact solve takes the dual start */
    /* The kernel's outputs: n + cap doubles, then 2 cap int64 (both 8 bytes), in this call's own buffer, so that
     * an allocation below, which may start a garbage collection whose finaliser calls this solver again, cannot
     * overwrite them. On the stack when small (a 16-variable QP: 70 words). */
    Py_ssize_t n = self->n, cap = self->cap, words = n + 3 * cap;
    double small[512], *out_f = small;
    if (words > 512) {
        out_f = PyMem_Malloc(words * sizeof(double));
        if (out_f == NULL) {
            Py_XDECREF(active);
            Py_XDECREF(sides);
            return PyErr_NoMemory();
        }
    }
    int64_t *out_i = (int64_t *)(out_f + n + cap);
    d[D_out_f] = (int64_t)(intptr_t)out_f;
    d[D_out_f_size] = n + cap;
    d[D_out_i] = (int64_t)(intptr_t)out_i;
    d[D_out_i_size] = 2 * cap;
    d[D_iterations] = d[D_k] = 0;
    d[D_bad] = -1;
    int64_t status = self->kernel(d, self->tol);
    Py_XDECREF(active);  /* the warm start's arrays were read by the kernel only */
    Py_XDECREF(sides);
    PyObject *solution = NULL;
    Py_ssize_t k = (Py_ssize_t)d[D_k];
    if (status != STATUS_OPTIMAL && status != STATUS_ITERATION_LIMIT) {
        solution = PyLong_FromLongLong(status);
        goto free_buffer;
    }
    if (k < 0 || k > cap) {
        PyErr_SetString(PyExc_RuntimeError, "PLDP kernel returned a working set of impossible size");
        goto free_buffer;
    }
    PyObject *values[N_FIELDS];
    values[0] = new_array(n, NPY_DOUBLE, out_f, n * sizeof(double));
    values[1] = new_array(k, NPY_INT64, out_i, k * sizeof(int64_t));
    values[2] = new_array(k, NPY_INT64, out_i + k, k * sizeof(int64_t));
    values[3] = PyLong_FromLongLong(d[D_iterations]);
    values[4] = PyLong_FromLongLong(status);
    values[5] = new_array(k, NPY_DOUBLE, out_f + n, k * sizeof(double));
    PyTypeObject *type = (PyTypeObject *)self->solution_type;
    int i;
    for (i = 0; i < N_FIELDS; i++)
        if (values[i] == NULL)
            goto done;
    solution = type->tp_alloc(type, 0);
    if (solution == NULL)
        goto done;
    for (i = 0; i < N_FIELDS; i++)
        if (PyMember_SetOne((char *)solution, self->members[i], values[i]) < 0) {
            Py_CLEAR(solution);
            goto done;
        }
done:
    for (i = 0; i < N_FIELDS; i++)
        Py_XDECREF(values[i]);
free_buffer:
    if (out_f != small)
        PyMem_Free(out_f);
    return solution;
}

static PyObject *Entry_solve(Entry *self, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 8) {
        PyErr_SetString(PyExc_TypeError, "Entry.solve takes 8 arguments");
        return NULL;
    }
    if (self->kernel == NULL) {
        PyErr_SetString(PyExc_RuntimeError, "Entry: not initialised");
        return NULL;
    }
    return entry_solve(self, args[0], args[1], args[2], args[3], args[4], args[5], args[6], args[7]);
}

static int Entry_init(Entry *self, PyObject *args, PyObject *kwds)
{
    PyObject *consts, *index, *solution_type;
    long long max_iter, address;
    double tol;
    PyMemberDef *members[N_FIELDS];
    if (self->kernel != NULL) {
        PyErr_SetString(PyExc_TypeError, "Entry: already initialised");
        return -1;
    }
    if (kwds != NULL && PyDict_Size(kwds)) {
        PyErr_SetString(PyExc_TypeError, "Entry takes positional arguments only");
        return -1;
    }
    if (!PyArg_ParseTuple(args, "OOLdLO", &consts, &index, &max_iter, &tol, &address, &solution_type))
        return -1;
    if (!plain(consts, 1, NPY_DOUBLE) || !plain(index, 1, NPY_INT64)
        || !PyArray_ISWRITEABLE((PyArrayObject *)consts) || !PyArray_ISWRITEABLE((PyArrayObject *)index)
        || PyArray_DIM((PyArrayObject *)index, 0) < 2) {
        PyErr_SetString(PyExc_TypeError, "consts and index must be writeable C-ordered float64 and int64 arrays");
        return -1;
    }
    /* n and m from the solver's own buffers (pipeline.mpc.dense_kernel.pack): the output sizes follow them */
    const int64_t *sizes = (const int64_t *)PyArray_DATA((PyArrayObject *)index);
    int64_t n = sizes[0], m = sizes[1];
    if (n < 1 || m < 0 || n > (1 << 24) || m > (1 << 24) || address == 0 || !PyType_Check(solution_type)) {
        PyErr_SetString(PyExc_ValueError, "Entry: the solver's buffers, a kernel address and a type are needed");
        return -1;
    }
    for (int i = 0; i < N_FIELDS; i++) {  /* the Solution's slots, set as its __init__ would */
        PyObject *descr = PyObject_GetAttrString(solution_type, solution_fields[i]);
        if (descr == NULL)
            return -1;
        int is_slot = Py_IS_TYPE(descr, &PyMemberDescr_Type)
                      && ((PyMemberDescrObject *)descr)->d_member->type == T_OBJECT_EX;
        members[i] = is_slot ? ((PyMemberDescrObject *)descr)->d_member : NULL;
        Py_DECREF(descr);
        if (!is_slot) {
            PyErr_Format(PyExc_TypeError, "Entry: %R.%s must be a slot", solution_type, solution_fields[i]);
            return -1;
        }
    }
    memcpy(self->members, members, sizeof members);
    self->consts = Py_NewRef(consts);
    self->index = Py_NewRef(index);
    self->solution_type = Py_NewRef(solution_type);
    self->n = (Py_ssize_t)n;
    self->cap = (Py_ssize_t)(m < n ? m : n) + 2;  /* the kernel's: the largest working set, or rows at fault */
    self->max_iter = max_iter;
    self->tol = tol;
    self->kernel = (kernel_fn)(intptr_t)address;  /* last: a solve checks it */
    return 0;
}

static int Entry_traverse(Entry *self, visitproc visit, void *arg)
{
    Py_VISIT(self->consts);
    Py_VISIT(self->index);
    Py_VISIT(self->solution_type);
    return 0;
}

static int Entry_clear(Entry *self)
{
    self->kernel = NULL;  /* a call after a clear raises instead of reading the buffers it released */
    Py_CLEAR(self->consts);
    Py_CLEAR(self->index);
    Py_CLEAR(self->solution_type);
    return 0;
}

static void Entry_dealloc(Entry *self)
{
    PyObject_GC_UnTrack(self);
    Entry_clear(self);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static PyMethodDef Entry_methods[] = {
    {"solve", (PyCFunction)(void (*)(void))Entry_solve, METH_FASTCALL,
     "solve(check, Q, A, p, lb, ub, warm_start, exact) -> Solution | int (see the module)"},
    {NULL, NULL, 0, NULL},
};

static PyTypeObject EntryType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "pipeline.mpc._entry.Entry",
    .tp_basicsize = sizeof(Entry),
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_HAVE_GC,
    .tp_doc = "The C entry of one DenseSolver (see pipeline/mpc/_entry.c).",
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)Entry_init,
    .tp_dealloc = (destructor)Entry_dealloc,
    .tp_traverse = (traverseproc)Entry_traverse,
    .tp_clear = (inquiry)Entry_clear,
    .tp_methods = Entry_methods,
};

/* SolveQP(fallback, namespace): pipeline.mpc.dense.solve_qp's plain calls in C. fallback is the Python
 * solve_qp (every other call, and every call whose answer is not a Solution of the C entry, goes to it with the same
 * arguments); namespace is pipeline.mpc.dense's globals, whose _SOLVERS is read at each call as the Python code
 * reads it (the most recent solver first; a test may replace the list). A plain call: five positional arguments,
 * keywords among warm_start, max_iter (None), exact and return_solution (True or False), and the first solver's
 * _entry an Entry: its answer is the Entry's, checked against that solver's (Q, A) in the kernel. It saves the
 * ~0.2 us of a Python function call with keywords. __wrapped__, __doc__ and __name__ are the fallback's. */
typedef struct {
    PyObject_HEAD
    PyObject *fallback, *namespace;
    vectorcallfunc vectorcall;
} SolveQP;

static PyObject *str_solvers, *str_entry, *str_warm_start, *str_max_iter, *str_exact, *str_return_solution;

static PyObject *SolveQP_vectorcall(SolveQP *self, PyObject *const *args, size_t nargsf, PyObject *kwnames)
{
    Py_ssize_t nargs = PyVectorcall_NARGS(nargsf), nkw = kwnames == NULL ? 0 : PyTuple_GET_SIZE(kwnames);
    PyObject *warm = Py_None, *max_iter = Py_None, *exact = Py_True, *whole = Py_False;
    if (self->fallback == NULL) {
        PyErr_SetString(PyExc_RuntimeError, "SolveQP: not initialised");
        return NULL;
    }
    if (nargs != 5)
        goto general;
    for (Py_ssize_t i = 0; i < nkw; i++) {
        PyObject *name = PyTuple_GET_ITEM(kwnames, i), *value = args[nargs + i];
        if (name == str_warm_start)
            warm = value;
        else if (name == str_max_iter)
            max_iter = value;
        else if (name == str_exact)
            exact = value;
        else if (name == str_return_solution)
            whole = value;
        else
            goto general;  /* not interned, or not a keyword of solve_qp: the Python function decides */
    }
    if (max_iter != Py_None || (whole != Py_True && whole != Py_False))
        goto general;
    PyObject *solvers = PyDict_GetItemWithError(self->namespace, str_solvers);  /* borrowed */
    if (solvers == NULL || !PyList_CheckExact(solvers) || PyList_GET_SIZE(solvers) == 0)
        goto general_or_error;
    PyObject *solver = Py_NewRef(PyList_GET_ITEM(solvers, 0));  /* held: the list may change meanwhile */
    PyObject *entry = PyObject_GetAttr(solver, str_entry);
    Py_DECREF(solver);
    if (entry == NULL)
        return NULL;
    PyObject *solution = NULL;
    if (Py_IS_TYPE(entry, &EntryType) && ((Entry *)entry)->kernel != NULL) {
        Entry *e = (Entry *)entry;
        solution = entry_solve(e, Py_True, args[0], args[2], args[1], args[3], args[4], warm, exact);
        if (solution != NULL && (PyObject *)Py_TYPE(solution) != e->solution_type) {
            Py_CLEAR(solution);  /* a status: the Python function reports it (or finds another solver) */
            Py_DECREF(entry);
            goto general;
        }
        if (solution != NULL && whole == Py_False) {
            PyObject *u = PyMember_GetOne((char *)solution, e->members[0]);
            Py_DECREF(solution);
            solution = u;
        }
        Py_DECREF(entry);
        return solution;  /* the answer, or NULL with the error set */
    }
    Py_DECREF(entry);
    goto general;
general_or_error:
    if (PyErr_Occurred())
        return NULL;
general:
    return PyObject_Vectorcall(self->fallback, args, nargsf, kwnames);
}

static PyObject *SolveQP_call(SolveQP *self, PyObject *args, PyObject *kwargs)
{
    if (self->fallback == NULL) {
        PyErr_SetString(PyExc_RuntimeError, "SolveQP: not initialised");
        return NULL;
    }
    return PyObject_Call(self->fallback, args, kwargs);  /* a call made without vectorcall: the Python function */
}

static int SolveQP_init(SolveQP *self, PyObject *args, PyObject *kwds)
{
    PyObject *fallback, *namespace;
    if (self->fallback != NULL) {
        PyErr_SetString(PyExc_TypeError, "SolveQP: already initialised");
        return -1;
    }
    if (kwds != NULL && PyDict_Size(kwds)) {
        PyErr_SetString(PyExc_TypeError, "SolveQP takes positional arguments only");
        return -1;
    }
    if (!PyArg_ParseTuple(args, "OO!", &fallback, &PyDict_Type, &namespace))
        return -1;
    if (!PyCallable_Check(fallback)) {
        PyErr_SetString(PyExc_TypeError, "SolveQP: the fallback must be callable");
        return -1;
    }
    self->namespace = Py_NewRef(namespace);
    self->vectorcall = (vectorcallfunc)SolveQP_vectorcall;
    self->fallback = Py_NewRef(fallback);  /* last: a call checks it */
    return 0;
}

static int SolveQP_traverse(SolveQP *self, visitproc visit, void *arg)
{
    Py_VISIT(self->fallback);
    Py_VISIT(self->namespace);
    return 0;
}

static int SolveQP_clear(SolveQP *self)
{
    Py_CLEAR(self->fallback);
    Py_CLEAR(self->namespace);
    return 0;
}

static void SolveQP_dealloc(SolveQP *self)
{
    PyObject_GC_UnTrack(self);
    SolveQP_clear(self);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static PyObject *SolveQP_forward(SolveQP *self, void *name)
{
    if (self->fallback == NULL) {
        PyErr_SetString(PyExc_AttributeError, (const char *)name);
        return NULL;
    }
    if (strcmp((const char *)name, "__wrapped__") == 0)
        return Py_NewRef(self->fallback);
    return PyObject_GetAttrString(self->fallback, (const char *)name);
}

static PyObject *SolveQP_reduce(SolveQP *self, PyObject *unused)
{
    return PyUnicode_FromString("solve_qp");  /* pickled and copied as the module's global (pickle checks it) */
}

static PyMethodDef SolveQP_methods[] = {
    {"__reduce__", (PyCFunction)SolveQP_reduce, METH_NOARGS, NULL},
    {NULL, NULL, 0, NULL},
};

static PyGetSetDef SolveQP_getset[] = {
    {"__module__", (getter)SolveQP_forward, NULL, NULL, "__module__"},
    {"__wrapped__", (getter)SolveQP_forward, NULL, NULL, "__wrapped__"},
    {"__doc__", (getter)SolveQP_forward, NULL, NULL, "__doc__"},
    {"__name__", (getter)SolveQP_forward, NULL, NULL, "__name__"},
    {"__qualname__", (getter)SolveQP_forward, NULL, NULL, "__qualname__"},
    {NULL, NULL, NULL, NULL, NULL},
};

static PyTypeObject SolveQPType = {
    PyVarObject_HEAD_INIT(NULL, 0)
    .tp_name = "pipeline.mpc._entry.SolveQP",
    .tp_basicsize = sizeof(SolveQP),
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_HAVE_GC | Py_TPFLAGS_HAVE_VECTORCALL,
    .tp_vectorcall_offset = offsetof(SolveQP, vectorcall),
    .tp_call = (ternaryfunc)SolveQP_call,
    .tp_new = PyType_GenericNew,
    .tp_init = (initproc)SolveQP_init,
    .tp_dealloc = (destructor)SolveQP_dealloc,
    .tp_traverse = (traverseproc)SolveQP_traverse,
    .tp_clear = (inquiry)SolveQP_clear,
    .tp_getset = SolveQP_getset,
    .tp_methods = SolveQP_methods,
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "pipeline.mpc._entry",
    "The C entry of PLDP's general solver (pipeline.mpc.dense); see pipeline/mpc/_entry.c.", -1, NULL,
};

PyMODINIT_FUNC PyInit__entry(void)
{
    import_array();
    if (PyType_Ready(&EntryType) < 0)
        return NULL;
    if (PyType_Ready(&SolveQPType) < 0)
        return NULL;
    str_active = PyUnicode_InternFromString("active");
    str_sides = PyUnicode_InternFromString("sides");
    str_solvers = PyUnicode_InternFromString("_SOLVERS");
    str_entry = PyUnicode_InternFromString("_entry");
    str_warm_start = PyUnicode_InternFromString("warm_start");
    str_max_iter = PyUnicode_InternFromString("max_iter");
    str_exact = PyUnicode_InternFromString("exact");
    str_return_solution = PyUnicode_InternFromString("return_solution");
    if (str_active == NULL || str_sides == NULL || str_solvers == NULL || str_entry == NULL
        || str_warm_start == NULL || str_max_iter == NULL || str_exact == NULL || str_return_solution == NULL)
        return NULL;
    PyObject *m = PyModule_Create(&module);
    if (m == NULL)
        return NULL;
    PyObject *names = PyTuple_New(D_SIZE);
    if (names == NULL) {
        Py_DECREF(m);
        return NULL;
    }
    for (int i = 0; i < D_SIZE; i++) {
        PyObject *name = PyUnicode_FromString(descriptor_names[i]);
        if (name == NULL) {
            Py_DECREF(names);
            Py_DECREF(m);
            return NULL;
        }
        PyTuple_SET_ITEM(names, i, name);
    }
    if (PyModule_AddObjectRef(m, "Entry", (PyObject *)&EntryType) < 0
        || PyModule_AddObjectRef(m, "SolveQP", (PyObject *)&SolveQPType) < 0
        || PyModule_AddObjectRef(m, "DESCRIPTOR_FIELDS", names) < 0
        || PyModule_AddIntConstant(m, "VERSION", ENTRY_VERSION) < 0) {
        Py_DECREF(names);
        Py_DECREF(m);
        return NULL;
    }
    Py_DECREF(names);
    return m;
}
