/*
 * fismc_kernel: a CPython type that calls one CasADi-generated function on the caller's
 * own float64 buffers (fismc.native.binding).
 *
 * Kernel(address, slots, in_sizes, out_sizes, sz_arg, sz_res, sz_iw, sz_w, fixed) wraps
 *   int f(const double** arg, double** res, long long* iw, double* w, int mem)
 * at `address`. A call kernel(*inputs, *outputs) takes the free inputs (argument slots
 * `slots`, `in_sizes` values each) then the outputs (`out_sizes` values each): a Python
 * number for a one-value input, else any Fortran-contiguous float64 buffer of exactly
 * that many values (writable for an output). The pointers go straight to f, so nothing
 * is copied; `fixed` is a tuple of (slot, buffer) set once. The work arrays are the
 * kernel's own and the GIL is held throughout, so threads take turns on them.
 *
 * The module's `key` is FISMC_KERNEL_KEY, defined when it is compiled (its cache key).
 *
 * Errors: TypeError for a value that is not such a buffer (the caller may convert it
 * and call again), ValueError for a buffer of the wrong length, RuntimeError if f fails.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#define MAX_ARGS 64

typedef int (*casadi_fn)(const double** arg, double** res, long long* iw, double* w, int mem);

typedef struct {
  PyObject_HEAD
  vectorcallfunc vectorcall;
  casadi_fn fn;
  Py_ssize_t n_free, n_out;
  Py_ssize_t* slot;     /* per free input: its argument slot */
  Py_ssize_t* in_size;  /* per free input: its number of values */
  Py_ssize_t* out_size; /* per output: its number of values */
  double* scalar;       /* per free input: room for a value given as a Python number */
  double* fixed;        /* the fixed inputs' values */
  const double** arg;
  double** res;
  long long* iw;
  double* w;
  int busy;
} Kernel;

static int is_float64(const Py_buffer* view) {
  const char* f = view->format;
  if (f == NULL || view->itemsize != 8) return 0;
  if (f[0] == '@' || f[0] == '=' || (f[0] == '<' && PY_LITTLE_ENDIAN) ||
      (f[0] == '>' && !PY_LITTLE_ENDIAN))
    f++;
  return strcmp(f, "d") == 0;
}

/* Take the buffer of o into view: 1 on success, else 0 with an exception set. */
static int take(PyObject* o, Py_buffer* view, Py_ssize_t size, int output, Py_ssize_t index) {
  const char* what = output ? "output" : "input";
  int flags = PyBUF_F_CONTIGUOUS | PyBUF_FORMAT | (output ? PyBUF_WRITABLE : 0);
  if (PyObject_GetBuffer(o, view, flags) != 0) {
    PyErr_Clear();
    PyErr_Format(PyExc_TypeError,
                 "%s %zd must be a Fortran-contiguous%s float64 array of %zd values, not %.80s",
                 what, index, output ? " writable" : "", size, Py_TYPE(o)->tp_name);
    return 0;
  }
  if (!is_float64(view)) {
    PyErr_Format(PyExc_TypeError, "%s %zd must hold float64 values, not format '%s'", what,
                 index, view->format ? view->format : "B");
  } else if (view->len != size * 8) {
    PyErr_Format(PyExc_ValueError, "%s %zd must have %zd values, got %zd", what, index, size,
                 view->len / 8);
  } else {
    return 1;
  }
  PyBuffer_Release(view);
  return 0;
}

static PyObject* kernel_call(PyObject* self, PyObject* const* args, size_t nargsf,
                             PyObject* kwnames) {
  Kernel* k = (Kernel*)self;
  Py_ssize_t n = PyVectorcall_NARGS(nargsf), held = 0;
  Py_buffer views[MAX_ARGS];
  PyObject* result = NULL;
  if ((kwnames != NULL && PyTuple_GET_SIZE(kwnames) > 0) || n != k->n_free + k->n_out) {
    return PyErr_Format(PyExc_TypeError, "takes %zd inputs and %zd outputs, got %zd arguments",
                        k->n_free, k->n_out, n);
  }
  if (k->busy) {
    return PyErr_Format(PyExc_RuntimeError, "called again while it runs");
  }
  k->busy = 1;
  for (Py_ssize_t i = 0; i < k->n_free; i++) {
    PyObject* o = args[i];
    if (k->in_size[i] == 1 && (PyFloat_Check(o) || PyLong_Check(o))) {
      double v = PyFloat_AsDouble(o);
      if (v == -1.0 && PyErr_Occurred()) goto done;
      k->scalar[i] = v;
      k->arg[k->slot[i]] = &k->scalar[i];
      continue;
    }
    if (!take(o, &views[held], k->in_size[i], 0, i)) goto done;
    k->arg[k->slot[i]] = (const double*)views[held++].buf;
  }
  for (Py_ssize_t j = 0; j < k->n_out; j++) {
    if (!take(args[k->n_free + j], &views[held], k->out_size[j], 1, j)) goto done;
    k->res[j] = (double*)views[held++].buf;
  }
  if (k->fn(k->arg, k->res, k->iw, k->w, 0) != 0) {
    PyErr_SetString(PyExc_RuntimeError, "the compiled function failed");
    goto done;
  }
  result = Py_NewRef(Py_None);
done:
  while (held > 0) PyBuffer_Release(&views[--held]);
  k->busy = 0;
  return result;
}

/* The sizes in a sequence of ints, into a new array of n (n set from the sequence). */
static Py_ssize_t* sizes(PyObject* seq, Py_ssize_t* n, const char* name) {
  PyObject* fast = PySequence_Fast(seq, name);
  if (fast == NULL) return NULL;
  *n = PySequence_Fast_GET_SIZE(fast);
  Py_ssize_t* out = PyMem_Calloc(*n > 0 ? *n : 1, sizeof(Py_ssize_t));
  for (Py_ssize_t i = 0; out != NULL && i < *n; i++) {
    out[i] = PyLong_AsSsize_t(PySequence_Fast_GET_ITEM(fast, i));
    if (out[i] < 0) {
      if (!PyErr_Occurred()) PyErr_Format(PyExc_ValueError, "%s must not be negative", name);
      PyMem_Free(out);
      out = NULL;
    }
  }
  Py_DECREF(fast);
  if (out == NULL && !PyErr_Occurred()) PyErr_NoMemory();
  return out;
}

static void kernel_dealloc(PyObject* self) {
  Kernel* k = (Kernel*)self;
  PyMem_Free(k->slot);
  PyMem_Free(k->in_size);
  PyMem_Free(k->out_size);
  PyMem_Free(k->scalar);
  PyMem_Free(k->fixed);
  PyMem_Free(k->arg);
  PyMem_Free(k->res);
  PyMem_Free(k->iw);
  PyMem_Free(k->w);
  Py_TYPE(self)->tp_free(self);
}

static int set_fixed(Kernel* k, PyObject* fixed, Py_ssize_t sz_arg) {
  PyObject* fast = PySequence_Fast(fixed, "fixed must be a sequence of (slot, buffer)");
  if (fast == NULL) return -1;
  Py_ssize_t n = PySequence_Fast_GET_SIZE(fast), total = 0, ok = 1;
  Py_buffer views[MAX_ARGS];
  Py_ssize_t slots[MAX_ARGS], taken = 0;
  if (n > MAX_ARGS) {
    PyErr_SetString(PyExc_ValueError, "too many fixed inputs");
    ok = 0;
  }
  for (Py_ssize_t i = 0; ok && i < n; i++) {
    PyObject* item = PySequence_Fast_GET_ITEM(fast, i);
    PyObject* value;
    if (!PyArg_ParseTuple(item, "nO", &slots[i], &value)) {
      ok = 0;
    } else if (slots[i] < 0 || slots[i] >= sz_arg) {
      PyErr_Format(PyExc_ValueError, "fixed slot %zd out of range", slots[i]);
      ok = 0;
    } else if (PyObject_GetBuffer(value, &views[i], PyBUF_F_CONTIGUOUS | PyBUF_FORMAT) != 0) {
      ok = 0;
    } else {
      taken++;
      if (!is_float64(&views[i])) {
        PyErr_SetString(PyExc_TypeError, "fixed inputs must be float64");
        ok = 0;
      }
      total += views[i].len / 8;
    }
  }
  if (ok) {
    k->fixed = PyMem_Calloc(total > 0 ? total : 1, sizeof(double));
    if (k->fixed == NULL) {
      PyErr_NoMemory();
      ok = 0;
    }
  }
  for (Py_ssize_t i = 0, at = 0; ok && i < n; i++) {
    memcpy(k->fixed + at, views[i].buf, views[i].len);
    k->arg[slots[i]] = k->fixed + at;
    at += views[i].len / 8;
  }
  while (taken > 0) PyBuffer_Release(&views[--taken]);
  Py_DECREF(fast);
  return ok ? 0 : -1;
}

static int kernel_init(PyObject* self, PyObject* args, PyObject* kwds) {
  Kernel* k = (Kernel*)self;
  unsigned long long address;
  PyObject *slots, *in_sizes, *out_sizes, *fixed;
  Py_ssize_t sz_arg, sz_res, sz_iw, sz_w, n_sizes;
  static char* names[] = {"address", "slots", "in_sizes", "out_sizes", "sz_arg",
                          "sz_res",  "sz_iw", "sz_w",     "fixed",     NULL};
  if (k->slot != NULL) {
    PyErr_SetString(PyExc_RuntimeError, "a Kernel is initialised once");
    return -1;
  }
  if (!PyArg_ParseTupleAndKeywords(args, kwds, "KOOOnnnnO", names, &address, &slots, &in_sizes,
                                   &out_sizes, &sz_arg, &sz_res, &sz_iw, &sz_w, &fixed))
    return -1;
  if (address == 0) {
    PyErr_SetString(PyExc_ValueError, "address must not be 0");
    return -1;
  }
  k->slot = sizes(slots, &k->n_free, "slots");
  if (k->slot == NULL) return -1;
  k->in_size = sizes(in_sizes, &n_sizes, "in_sizes");
  if (k->in_size == NULL) return -1;
  if (n_sizes != k->n_free) {
    PyErr_SetString(PyExc_ValueError, "slots and in_sizes must have one length");
    return -1;
  }
  k->out_size = sizes(out_sizes, &k->n_out, "out_sizes");
  if (k->out_size == NULL) return -1;
  if (k->n_free + k->n_out > MAX_ARGS || sz_arg < k->n_free || sz_res < k->n_out) {
    PyErr_SetString(PyExc_ValueError, "too many arguments, or too few pointer slots");
    return -1;
  }
  for (Py_ssize_t i = 0; i < k->n_free; i++) {
    if (k->slot[i] >= sz_arg) {
      PyErr_Format(PyExc_ValueError, "slot %zd out of range", k->slot[i]);
      return -1;
    }
  }
  k->scalar = PyMem_Calloc(k->n_free > 0 ? k->n_free : 1, sizeof(double));
  k->arg = PyMem_Calloc(sz_arg > 0 ? sz_arg : 1, sizeof(double*));
  k->res = PyMem_Calloc(sz_res > 0 ? sz_res : 1, sizeof(double*));
  k->iw = PyMem_Calloc(sz_iw > 0 ? sz_iw : 1, sizeof(long long));
  k->w = PyMem_Calloc(sz_w > 0 ? sz_w : 1, sizeof(double));
  if (!k->scalar || !k->arg || !k->res || !k->iw || !k->w) {
    PyErr_NoMemory();
    return -1;
  }
  if (set_fixed(k, fixed, sz_arg) != 0) return -1;
  k->fn = (casadi_fn)(uintptr_t)address;
  k->vectorcall = kernel_call;
  return 0;
}

static PyObject* kernel_call_tuple(PyObject* self, PyObject* args, PyObject* kwds) {
  if (((Kernel*)self)->fn == NULL) {
    PyErr_SetString(PyExc_RuntimeError, "the Kernel is not initialised");
    return NULL;
  }
  return PyVectorcall_Call(self, args, kwds);
}

static PyTypeObject KernelType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "fismc_kernel.Kernel",
    .tp_doc = "One CasADi-generated function, called on the caller's float64 buffers.",
    .tp_basicsize = sizeof(Kernel),
    .tp_flags = Py_TPFLAGS_DEFAULT | Py_TPFLAGS_HAVE_VECTORCALL,
    .tp_new = PyType_GenericNew,
    .tp_init = kernel_init,
    .tp_dealloc = kernel_dealloc,
    .tp_call = kernel_call_tuple,
    .tp_vectorcall_offset = offsetof(Kernel, vectorcall),
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "fismc_kernel",
                                    "Calls into CasADi-generated functions.", -1, NULL};

PyMODINIT_FUNC PyInit_fismc_kernel(void) {
  if (PyType_Ready(&KernelType) < 0) return NULL;
  PyObject* m = PyModule_Create(&module);
  if (m == NULL) return NULL;
  if (PyModule_AddObjectRef(m, "Kernel", (PyObject*)&KernelType) < 0 ||
      PyModule_AddStringConstant(m, "key", FISMC_KERNEL_KEY) < 0) {
    Py_DECREF(m);
    return NULL;
  }
  return m;
}
