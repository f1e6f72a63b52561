// What the one-shot command-line tools (powerflow, opf) share: exit codes, the
// --case/--builtin choice of network, number formatting and error reporting.
#pragma once

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "vvc/core/error.h"
#include "vvc/grid/builtin.h"
#include "vvc/grid/matpower.h"
#include "vvc/grid/network.h"

namespace vvc::apps {

constexpr int kExitBadInput = 2;  // also an unreadable or unwritable file
constexpr int kExitNotSolved = 3;

inline std::string FormatNumber(const char* fmt, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), fmt, value);
  return buffer;
}

// --case <file.m> or --builtin <name>, exactly one of them.
class NetworkSource {
 public:
  void AddOptions(CLI::App& app) {
    auto* case_opt = app.add_option("--case", case_path_, "MATPOWER case file (version 2)");
    auto* builtin_opt = app.add_option("--builtin", builtin_, "built-in feeder: ieee33, ieee69, ieee118");
    case_opt->excludes(builtin_opt);
  }
  void Check() const {
    if (case_path_.empty() == builtin_.empty()) {
      throw core::InputError("give exactly one of --case <file.m> or --builtin <name>");
    }
  }
  // --ibers / --svcs: device buses (0-based); without them a built-in feeder
  // gets the paper's placement and a case file none.
  void AddDeviceOptions(CLI::App& app) {
    ibers_opt_ =
        app.add_option("--ibers", ibers_, "0-based buses of the IB-ERs, comma-separated")->delimiter(',');
    svcs_opt_ = app.add_option("--svcs", svcs_, "0-based buses of the SVCs, comma-separated")->delimiter(',');
  }
  grid::Network Load() const {
    return builtin_.empty() ? grid::ReadMatpowerCase(case_path_) : grid::BuiltinNetwork(builtin_);
  }
  // Load() with the devices of AddDeviceOptions placed (default ratings).
  grid::Network LoadWithDevices() const {
    grid::Network net = Load();
    const bool given = (ibers_opt_ && ibers_opt_->count() > 0) || (svcs_opt_ && svcs_opt_->count() > 0);
    if (given || builtin_.empty()) {
      grid::PlaceDevices(net, ibers_, svcs_, grid::DeviceOptions{});
    } else {
      const grid::DevicePlacement paper = grid::PaperPlacement(builtin_);
      grid::PlaceDevices(net, paper.iber_buses, paper.svc_buses, grid::DeviceOptions{});
    }
    return net;
  }
  const std::string& builtin() const { return builtin_; }

 private:
  std::string case_path_, builtin_;
  std::vector<int> ibers_, svcs_;
  CLI::Option* ibers_opt_ = nullptr;
  CLI::Option* svcs_opt_ = nullptr;
};

// Throw InputError naming the option unless `value` is finite (and at least `min`).
inline void CheckFinite(double value, const char* option) {
  if (!std::isfinite(value)) throw core::InputError(std::string(option) + " must be a finite number");
}
inline void CheckFiniteAtLeast(double value, double min, const char* option) {
  if (!(value >= min) || !std::isfinite(value)) {
    throw core::InputError(std::string(option) + " must be a finite number >= " + FormatNumber("%g", min));
  }
}

// Parses the command line and runs `body`, which returns the exit code. Bad
// options, InputError and IoError print "error: ..." and give kExitBadInput.
template <typename Body>
int RunCommandLine(CLI::App& app, int argc, char** argv, Body&& body) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : kExitBadInput;
  }
  try {
    return body();
  } catch (const core::InputError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const core::IoError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitBadInput;
  }
}

}  // namespace vvc::apps
