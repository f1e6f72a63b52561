// How a model of a network differs from the network: the reference model of
// WMBO and the residual methods (the paper's is every line's R and X times
// one factor). A ModelError is applied to the accurate network to make the
// model; the default one is exact (the model is the network).
//
// The errors, applied in this order:
//  1. impedance, by `kind`:
//     kUniform  every branch's R and X times rx_scale (the paper's error);
//     kPerLine  branch l's R and X times rx_scale * f_l, with independent
//               factors f_l drawn once from `per_line_seed`: log-normal
//               (ln f_l ~ N(0, spread^2), median 1) or uniform
//               (f_l ~ U(1 - spread, 1 + spread));
//     kLines    only the branches in `lines` times rx_scale.
//  2. status: every branch in `switched_lines` has the other status in the
//     model (a tie line closed in the field and open in the model, or the
//     other way round).
//  3. load level: every load's P and Q times load_scale in the model (a load
//     forecast or a load model that is off by that much).
// Branches are 0-based indices into Network::branches (the case file's
// branch order, tie lines included). On a three-phase view (grid/three_phase.h)
// they are its feeder's lines (MultiphaseNetwork::lines, the script's order):
// "R and X" is every entry of a line's series impedance matrix (its shunt
// capacitance, the transformers, regulators and the source are kept), and
// the load level scales the view's loads.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "vvc/grid/network.h"

namespace vvc::grid {

enum class ModelErrorKind { kUniform, kPerLine, kLines };
enum class PerLineDistribution { kLogNormal, kUniform };

// "uniform", "per_line", "lines"; "lognormal", "uniform".
const char* ToString(ModelErrorKind kind);
const char* ToString(PerLineDistribution distribution);
// Throws core::InputError naming the known values.
ModelErrorKind ParseModelErrorKind(const std::string& name);
PerLineDistribution ParsePerLineDistribution(const std::string& name);

struct ModelError {
  ModelErrorKind kind = ModelErrorKind::kUniform;
  double rx_scale = 1.0;  // the impedance factor (> 0)
  PerLineDistribution per_line_distribution = PerLineDistribution::kLogNormal;
  double per_line_spread = 0.2;  // log-normal sigma (>= 0, <= 3), or uniform half-width in [0, 1)
  std::uint64_t per_line_seed = 0;
  std::vector<int> lines;           // kLines: the branches whose R and X are scaled
  std::vector<int> switched_lines;  // branches whose status the model has wrong
  double load_scale = 1.0;          // the model's loads (> 0)

  // The accurate model's error: none.
  static ModelError Exact() { return ModelError{}; }
  // The paper's: every branch's R and X times `rx_scale`.
  static ModelError Uniform(double rx_scale);

  // Only a uniform impedance factor (the paper's error, or none): the cache
  // key of such a model is the one vvc has always used.
  bool IsUniformOnly() const;
  // No error at all: the model is the network.
  bool IsExact() const { return IsUniformOnly() && rx_scale == 1.0; }
  // "R, X x 1.5"; "per-line R, X (log-normal, sigma 0.2, seed 3); lines 34, 35 switched; loads x 0.9".
  std::string Label() const;

  // Throws core::InputError naming the bad field; with a network, also the
  // branch indices out of its range.
  void Validate() const;
  void Validate(const Network& network) const;

  bool operator==(const ModelError& other) const;
  bool operator!=(const ModelError& other) const { return !(*this == other); }
};

// The lines a ModelError indexes: the branches, or a three-phase view's lines.
int ModelErrorLineCount(const Network& network);

// The model: `network` with `error` applied, validated (grid::ValidateNetwork:
// a switched line that islands buses is an InputError naming it). Throws
// core::InputError for an invalid error.
Network ApplyModelError(const Network& network, const ModelError& error);

// The per-line factors f_l of a kPerLine error for `branches` branches (one
// per branch, in order; the same for every call with the same error).
std::vector<double> PerLineFactors(const ModelError& error, int branches);

}  // namespace vvc::grid
