// The translation units of the extension module vvc._vvc (docs/PYTHON.md):
// each binds one part and shares the helpers below.
//
// Conventions of the whole module:
//  - the GIL is released around every C++ computation (power flows, OPFs,
//    environment steps, the reference-action cache, training) and held while
//    numpy arrays and Python objects are made;
//  - core::InputError is vvc.InputError (a ValueError), core::IoError is
//    vvc.IoError (an OSError); an object used by two Python threads at once
//    raises RuntimeError instead of racing (BusyGuard);
//  - arrays in are converted once to C-ordered float64 (no per-element Python
//    calls), arrays out are allocated by numpy and filled here.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "vvc/grid/network.h"
#include "yaml_reader.h"

namespace vvc::python {

namespace py = pybind11;

void BindGrid(py::module_& m);
void BindOpf(py::module_& m);
void BindEnv(py::module_& m);
void BindTrain(py::module_& m);

using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

// `value` as a C-ordered float64 array; vvc.InputError naming `what` when it
// is not numeric.
DoubleArray ToDoubleArray(const py::handle& value, const std::string& what);
// `value` as exactly `n` finite values (a 1-D array-like); vvc.InputError
// naming `what` for another shape or a NaN/inf (with its index).
std::vector<double> FiniteVector(const py::handle& value, int n, const std::string& what);
// A list of ints (0-based indices) from a Python sequence; vvc.InputError
// naming `what` otherwise.
std::vector<int> IntList(const py::handle& value, const std::string& what);

// A copy of `network` at an operating point: every load times load_scale
// (finite, >= 0), the IB-ERs' active power `pv_mw` (None: unchanged; a
// number for all or one per IB-ER) and the devices' set-points `q_mvar`
// (None: unchanged; one per device, clipped to the device bounds).
grid::Network OperatingPoint(const grid::Network& network, double load_scale, const py::handle& pv_mw,
                             const py::handle& q_mvar);

// A configuration (a YAML file's path, or a dict of the YAML's keys given
// to the trainer's loader as a document in memory, never as text); `source`
// names a dict in messages.
apps::YamlReader ReaderOf(const py::handle& config, const std::string& source = "<config dict>");
// Applies overrides onto it: a dict {"agent.batch_size": 64} (values as
// documents in memory) or a list of "key=value" strings; with
// run_keys_only, only run.* keys (a resumed run's).
void ApplyOverrides(apps::YamlReader& reader, const py::handle& overrides, bool run_keys_only = false);

// New numpy arrays holding a copy of `n` values.
// A DeprecationWarning that `old` is now `now` (an error when warnings are
// errors: throws py::error_already_set).
void Deprecated(const std::string& old, const std::string& now);

py::array_t<double> CopyToArray(const double* data, size_t n);
py::array_t<double> CopyToArray(const std::vector<double>& v);

// Marks an object busy for the duration of a call made with the GIL
// released; a second thread entering meanwhile gets RuntimeError.
class BusyGuard {
 public:
  BusyGuard(std::atomic<bool>& flag, const char* what);
  ~BusyGuard();
  BusyGuard(const BusyGuard&) = delete;
  BusyGuard& operator=(const BusyGuard&) = delete;

 private:
  std::atomic<bool>& flag_;
};

}  // namespace vvc::python
