// vvc._vvc: the extension module of the Python package vvc (docs/PYTHON.md).
#include <pybind11/stl.h>

#include <cmath>

#include "bindings.h"
#include "vvc/agents/learner.h"
#include "vvc/core/blas_threads.h"
#include "vvc/core/error.h"

namespace vvc::python {

DoubleArray ToDoubleArray(const py::handle& value, const std::string& what) {
  if (value.is_none()) throw core::InputError(what + ": expected an array of numbers, got None");
  DoubleArray a = DoubleArray::ensure(value);
  if (!a) {
    PyErr_Clear();
    throw core::InputError(what + ": expected an array of numbers, got " +
                           std::string(py::str(py::type::handle_of(value).attr("__name__"))));
  }
  return a;
}

std::vector<double> FiniteVector(const py::handle& value, int n, const std::string& what) {
  const DoubleArray a = ToDoubleArray(value, what);
  if (a.ndim() != 1 || a.shape(0) != n) {
    std::string shape = "(";
    for (py::ssize_t i = 0; i < a.ndim(); ++i) shape += (i ? ", " : "") + std::to_string(a.shape(i));
    throw core::InputError(what + ": expected shape (" + std::to_string(n) + ",), got " + shape +
                           (a.ndim() == 1 ? ",)" : ")"));
  }
  std::vector<double> v(a.data(), a.data() + n);
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(v[i]))
      throw core::InputError(what + ": value " + std::to_string(i) + " is not finite");
  }
  return v;
}

std::vector<int> IntList(const py::handle& value, const std::string& what) {
  std::vector<int> out;
  if (value.is_none()) return out;
  if (!py::isinstance<py::sequence>(value) && !py::isinstance<py::array>(value)) {
    throw core::InputError(what + ": expected a list of bus indices");
  }
  for (const py::handle item : value) {
    if (py::isinstance<py::bool_>(item) ||
        !(py::isinstance<py::int_>(item) || py::hasattr(item, "__index__"))) {
      throw core::InputError(what + ": expected integers (0-based bus indices), got " +
                             std::string(py::repr(item)));
    }
    out.push_back(py::cast<int>(item));
  }
  return out;
}

void Deprecated(const std::string& old, const std::string& now) {
  const std::string text = old + " is deprecated: use " + now + " (the old name goes in the next release)";
  if (PyErr_WarnEx(PyExc_DeprecationWarning, text.c_str(), 1) != 0) throw py::error_already_set();
}

py::array_t<double> CopyToArray(const double* data, size_t n) {
  py::array_t<double> a(static_cast<py::ssize_t>(n));
  std::copy(data, data + n, a.mutable_data());
  return a;
}

py::array_t<double> CopyToArray(const std::vector<double>& v) { return CopyToArray(v.data(), v.size()); }

BusyGuard::BusyGuard(std::atomic<bool>& flag, const char* what) : flag_(flag) {
  if (flag_.exchange(true)) {
    throw std::runtime_error(std::string(what) +
                             " is in use by another thread; give each thread its own (or a lock)");
  }
}

BusyGuard::~BusyGuard() { flag_.store(false); }

}  // namespace vvc::python

PYBIND11_MODULE(_vvc, m) {
  namespace py = pybind11;
  using namespace vvc;
  using namespace vvc::python;
  m.doc() = "vvc's C++ core: networks, power flow, OPF, the Volt-Var environments, training";
  m.attr("__version__") = VVC_VERSION;
  py::register_exception<vvc::core::InputError>(m, "InputError", PyExc_ValueError);
  py::register_exception<vvc::core::IoError>(m, "IoError", PyExc_OSError);
  // Importing changes no process-wide setting: set_compute_threads (or
  // set_blas_threads) is the caller's explicit choice (docs/PYTHON.md).
  m.def("set_blas_threads", &core::SetBlasThreads, py::arg("threads"),
        "Sets OpenBLAS's thread count (process-wide; numpy shares it). Returns False when the process has no "
        "OpenBLAS.");
  m.def("blas_threads", &core::BlasThreads, "OpenBLAS's thread count (0: no OpenBLAS in the process).");
  m.def(
      "set_compute_threads", [](int threads) { agents::SetComputeThreads(threads); }, py::arg("threads"),
      "The process-wide compute setting the trainer makes (agents::SetComputeThreads): LibTorch's intra-op "
      "threads (torch.set_num_threads, shared with the torch module), OpenBLAS at one thread (its spinning "
      "pool made a 2-core machine several times slower beside the environments' threads), and glibc kept "
      "from returning an update's large temporaries to the kernel (which made each update page-fault, twice "
      "as slow). vvc.train makes it with the configuration's agent.threads; nothing else in vvc does.");
  BindGrid(m);
  BindOpf(m);
  BindEnv(m);
  BindTrain(m);
}
