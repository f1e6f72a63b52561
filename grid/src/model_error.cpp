#include "vvc/grid/model_error.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "branch_list.h"
#include "vvc/core/error.h"
#include "vvc/core/rng.h"
#include "vvc/grid/multiphase.h"
#include "vvc/grid/three_phase.h"

namespace vvc::grid {
namespace {

using core::InputError;

// The per-line factors' own stream of the generator, apart from every other
// user of a seed.
constexpr std::uint64_t kPerLineStream = 0x6d6f64656c;  // "model"

std::string Number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

std::string List(const std::vector<int>& v) { return detail::BranchList(v); }

void CheckBranches(const std::vector<int>& list, const char* field, int branches) {
  detail::CheckBranchList(list, std::string("model error: ") + field, branches);
}

}  // namespace

const char* ToString(ModelErrorKind kind) {
  switch (kind) {
    case ModelErrorKind::kUniform:
      return "uniform";
    case ModelErrorKind::kPerLine:
      return "per_line";
    case ModelErrorKind::kLines:
      return "lines";
  }
  return "?";
}

const char* ToString(PerLineDistribution d) {
  return d == PerLineDistribution::kLogNormal ? "lognormal" : "uniform";
}

ModelErrorKind ParseModelErrorKind(const std::string& name) {
  for (const ModelErrorKind k :
       {ModelErrorKind::kUniform, ModelErrorKind::kPerLine, ModelErrorKind::kLines}) {
    if (name == ToString(k)) return k;
  }
  throw InputError("unknown reference-model error '" + name + "' (known: uniform, per_line, lines)");
}

PerLineDistribution ParsePerLineDistribution(const std::string& name) {
  if (name == "lognormal") return PerLineDistribution::kLogNormal;
  if (name == "uniform") return PerLineDistribution::kUniform;
  throw InputError("unknown per-line error distribution '" + name + "' (known: lognormal, uniform)");
}

ModelError ModelError::Uniform(double rx_scale) {
  ModelError e;
  e.rx_scale = rx_scale;
  return e;
}

bool ModelError::IsUniformOnly() const {
  return kind == ModelErrorKind::kUniform && switched_lines.empty() && load_scale == 1.0;
}

std::string ModelError::Label() const {
  std::string s;
  switch (kind) {
    case ModelErrorKind::kUniform:
      if (rx_scale != 1.0) s = "R, X x " + Number(rx_scale);
      break;
    case ModelErrorKind::kPerLine:
      s = "per-line R, X (" + std::string(ToString(per_line_distribution)) + ", " +
          (per_line_distribution == PerLineDistribution::kLogNormal ? "sigma " : "half-width ") +
          Number(per_line_spread) + ", seed " + std::to_string(per_line_seed) + ")";
      if (rx_scale != 1.0) s += " x " + Number(rx_scale);
      break;
    case ModelErrorKind::kLines:
      s = "R, X of line(s) " + List(lines) + " x " + Number(rx_scale);
      break;
  }
  auto add = [&s](const std::string& part) { s += (s.empty() ? "" : "; ") + part; };
  if (!switched_lines.empty()) add("line(s) " + List(switched_lines) + " switched");
  if (load_scale != 1.0) add("loads x " + Number(load_scale));
  return s.empty() ? "exact" : s;
}

void ModelError::Validate() const {
  if (!(rx_scale > 0.0) || !std::isfinite(rx_scale)) {
    throw InputError("model error: rx_scale must be a positive number, got " + Number(rx_scale));
  }
  if (!(load_scale > 0.0) || !std::isfinite(load_scale)) {
    throw InputError("model error: load_scale must be a positive number, got " + Number(load_scale));
  }
  if (per_line_distribution == PerLineDistribution::kLogNormal) {
    if (!(per_line_spread >= 0.0 && per_line_spread <= 3.0)) {
      throw InputError("model error: a log-normal per-line spread (sigma) must be in [0, 3], got " +
                       Number(per_line_spread));
    }
  } else if (!(per_line_spread >= 0.0 && per_line_spread < 1.0)) {
    throw InputError("model error: a uniform per-line spread (half-width) must be in [0, 1), got " +
                     Number(per_line_spread));
  }
  if (kind == ModelErrorKind::kLines && lines.empty()) {
    throw InputError("model error: kind 'lines' needs the lines whose R and X are wrong");
  }
  if (kind != ModelErrorKind::kLines && !lines.empty()) {
    throw InputError(std::string("model error: lines are given but the kind is '") + ToString(kind) +
                     "' (the lines are for kind 'lines')");
  }
  CheckBranches(lines, "lines", -1);
  CheckBranches(switched_lines, "switched_lines", -1);
}

int ModelErrorLineCount(const Network& network) {
  return network.IsThreePhase() ? static_cast<int>(network.three_phase->network.lines.size())
                                : static_cast<int>(network.branches.size());
}

void ModelError::Validate(const Network& network) const {
  Validate();
  CheckBranches(lines, "lines", ModelErrorLineCount(network));
  CheckBranches(switched_lines, "switched_lines", ModelErrorLineCount(network));
}

bool ModelError::operator==(const ModelError& o) const {
  if (kind != o.kind || rx_scale != o.rx_scale || switched_lines != o.switched_lines ||
      load_scale != o.load_scale) {
    return false;
  }
  if (kind == ModelErrorKind::kPerLine &&
      (per_line_distribution != o.per_line_distribution || per_line_spread != o.per_line_spread ||
       per_line_seed != o.per_line_seed)) {
    return false;
  }
  return kind != ModelErrorKind::kLines || lines == o.lines;
}

std::vector<double> PerLineFactors(const ModelError& e, int branches) {
  std::vector<double> f(static_cast<size_t>(std::max(branches, 0)), 1.0);
  core::Rng rng(e.per_line_seed, kPerLineStream);
  for (double& v : f) {
    // One draw per branch, in order, whatever its status: the factors of
    // branch l do not depend on which lines are switched.
    v = e.per_line_distribution == PerLineDistribution::kLogNormal
            ? std::exp(e.per_line_spread * rng.Normal())
            : rng.Uniform(1.0 - e.per_line_spread, 1.0 + e.per_line_spread);
  }
  return f;
}

namespace {

// A three-phase view's model: its feeder's lines' impedance matrices scaled
// (every entry), statuses switched; the view's loads scaled.
Network ApplyToThreePhase(const Network& network, const ModelError& e) {
  Network model = network;
  auto feeder = std::make_shared<ThreePhaseFeeder>(*network.three_phase);
  std::vector<MpLine>& lines = feeder->network.lines;
  const int count = static_cast<int>(lines.size());
  std::vector<double> factor(static_cast<size_t>(count), 1.0);
  switch (e.kind) {
    case ModelErrorKind::kUniform:
      std::fill(factor.begin(), factor.end(), e.rx_scale);
      break;
    case ModelErrorKind::kPerLine: {
      const std::vector<double> f = PerLineFactors(e, count);
      for (int l = 0; l < count; ++l) factor[l] = e.rx_scale * f[l];
      break;
    }
    case ModelErrorKind::kLines:
      for (const int l : e.lines) factor[l] = e.rx_scale;
      break;
  }
  for (int l = 0; l < count; ++l) {
    if (factor[l] != 1.0) lines[l].z_ohm *= factor[l];
  }
  for (const int l : e.switched_lines) lines[l].in_service = !lines[l].in_service;
  if (e.load_scale != 1.0) ScaleLoads(model, e.load_scale);
  const std::string what = "the reference model of '" + network.name + "' (" + e.Label() + ")";
  try {
    // Every node still reaches the source, and the nodes are the view's
    // (a line switched out that alone reached some would renumber them).
    MultiphasePowerFlow check(feeder->network, feeder->power_flow);
    const MultiphasePowerFlow original(network.three_phase->network, network.three_phase->power_flow);
    bool same = check.NodeCount() == original.NodeCount();
    for (size_t i = 0; i < feeder->position_node.size() && same; ++i) {
      const int node = feeder->position_node[i];
      same = node < check.NodeCount() && check.NodeName(node) == feeder->position_names[i];
    }
    if (!same) throw core::InputError("a switched line changes the feeder's nodes (one it alone reaches)");
  } catch (const core::InputError& error) {
    throw core::InputError(what + ": " + error.what());
  }
  model.three_phase = std::move(feeder);
  return model;
}

}  // namespace

Network ApplyModelError(const Network& network, const ModelError& e) {
  e.Validate(network);
  if (network.IsThreePhase()) return ApplyToThreePhase(network, e);
  Network model = network;
  const int branches = static_cast<int>(model.branches.size());
  switch (e.kind) {
    case ModelErrorKind::kUniform:
      for (Branch& br : model.branches) {
        br.r_pu *= e.rx_scale;
        br.x_pu *= e.rx_scale;
      }
      break;
    case ModelErrorKind::kPerLine: {
      const std::vector<double> f = PerLineFactors(e, branches);
      for (int l = 0; l < branches; ++l) {
        model.branches[l].r_pu *= e.rx_scale * f[l];
        model.branches[l].x_pu *= e.rx_scale * f[l];
      }
      break;
    }
    case ModelErrorKind::kLines:
      for (const int l : e.lines) {
        model.branches[l].r_pu *= e.rx_scale;
        model.branches[l].x_pu *= e.rx_scale;
      }
      break;
  }
  for (const int l : e.switched_lines) model.branches[l].in_service = !model.branches[l].in_service;
  if (e.load_scale != 1.0) ScaleLoads(model, e.load_scale);
  ValidateNetwork(model, "the reference model of '" + network.name + "' (" + e.Label() + ")");
  return model;
}

}  // namespace vvc::grid
