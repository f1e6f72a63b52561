// Where a record came from: the build (version, commit, build type,
// compiler) and the machine (CPU model, the widest vector ISA it has), as
// key/value pairs for a run's summary.yaml and config.yaml (the experiment
// library adds the GEMM library and ISA a run used, and library versions).
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace vvc::core {

using Provenance = std::vector<std::pair<std::string, std::string>>;

// vvc_version, vvc_commit ("<12 hex>" with "-dirty" for a tree with local
// changes at configure time, "unknown" outside a git checkout), build_type,
// compiler, cpu (/proc/cpuinfo's model name), isa (avx512, avx2, avx, sse4.2
// or baseline: the widest the CPU runs).
Provenance BuildAndMachine();

// The widest vector ISA of the CPU this process runs on, as above.
std::string VectorIsa();

}  // namespace vvc::core
