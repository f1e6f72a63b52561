#include "vvc/opf/options.h"

#include <cmath>
#include <sstream>

#include "vvc/core/error.h"

namespace vvc::opf {
namespace {

std::string Num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace

const char* ToString(VoltageMode mode) { return mode == VoltageMode::kHard ? "hard" : "soft"; }

VoltageMode ParseVoltageMode(const std::string& text, const std::string& what) {
  if (text == "hard") return VoltageMode::kHard;
  if (text == "soft") return VoltageMode::kSoft;
  throw core::InputError(what + ": voltage mode must be 'hard' or 'soft', got '" + text + "'");
}

const char* ToString(OpfStatus status) {
  switch (status) {
    case OpfStatus::kOptimal:
      return "optimal";
    case OpfStatus::kInfeasible:
      return "infeasible";
    case OpfStatus::kFailed:
      return "failed";
  }
  return "failed";
}

void OpfOptions::Validate() const {
  auto fail = [](const std::string& what) { throw core::InputError("OPF options: " + what); };
  if (!(cv >= 0.0) || !std::isfinite(cv)) fail("cv must be a finite number >= 0, got " + Num(cv));
  if (!(vmin_pu > 0.0) || !std::isfinite(vmin_pu)) fail("vmin_pu must be positive, got " + Num(vmin_pu));
  if (!(vmax_pu > vmin_pu) || !std::isfinite(vmax_pu)) {
    fail("vmax_pu must be finite and above vmin_pu (" + Num(vmin_pu) + "), got " + Num(vmax_pu));
  }
  if (mode == VoltageMode::kSoft && (vmin_pu <= 0.5 || vmax_pu >= 1.5)) {
    fail("soft mode needs 0.5 < vmin_pu and vmax_pu < 1.5, got [" + Num(vmin_pu) + ", " + Num(vmax_pu) + "]");
  }
  if (!(tolerance > 0.0) || !std::isfinite(tolerance)) {
    fail("tolerance must be a positive number, got " + Num(tolerance));
  }
  if (max_iterations < 1) fail("max_iterations must be >= 1, got " + std::to_string(max_iterations));
  if (print_level < 0 || print_level > 12) {
    fail("print_level must be in [0, 12], got " + std::to_string(print_level));
  }
}

}  // namespace vvc::opf
