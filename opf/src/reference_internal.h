// Private constants and helpers of the reference-action modules.
#pragma once

#include <cstdint>
#include <string_view>

#include "vvc/core/binary_record.h"
#include "vvc/grid/scenario.h"

namespace vvc::opf::internal {

// Version of the cache, job and part file layouts.
inline constexpr std::uint32_t kFormatVersion = 1;

// Names the solving algorithm in the cache key and in job files. Change it
// when the solver's algorithm changes the actions it returns, so that older
// caches are recomputed and a worker of another build is refused.
inline constexpr char kAlgorithmTag[] = "loss-min-opf polar ipopt-3.11 warm-blocks-v2";
// The same for the three-phase formulation (multiphase_opf.h), in the keys of
// three-phase feeders only (a balanced key stays what it always was).
inline constexpr char kThreePhaseAlgorithmTag[] = "multiphase-opf rectangular ties floating-v1";

// FNV-1a 64 (core/binary_record.h).
inline std::uint64_t Fnv1a(std::string_view bytes) { return core::Fnv1a64(bytes); }

// Rows [first, first + count) of `s` (reference_solver.cpp).
grid::Scenario SliceScenario(const grid::Scenario& s, int first, int count);

}  // namespace vvc::opf::internal
