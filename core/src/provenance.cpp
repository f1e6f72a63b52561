#include "vvc/core/provenance.h"

#include <fstream>

#include "vvc/core/build_info.h"

namespace vvc::core {

std::string VectorIsa() {
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f")) return "avx512";
  if (__builtin_cpu_supports("avx2")) return "avx2";
  if (__builtin_cpu_supports("avx")) return "avx";
  if (__builtin_cpu_supports("sse4.2")) return "sse4.2";
  return "baseline";
}

Provenance BuildAndMachine() {
  std::string cpu = "unknown";
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("model name", 0) == 0) {
      const size_t colon = line.find(':');
      if (colon != std::string::npos) cpu = line.substr(line.find_first_not_of(" \t", colon + 1));
      break;
    }
  }
  return {{"vvc_version", VVC_BUILD_VERSION},
          {"vvc_commit", VVC_BUILD_COMMIT},
          {"build_type", VVC_BUILD_TYPE},
          {"compiler", VVC_BUILD_COMPILER},
          {"cpu", cpu},
          {"isa", VectorIsa()}};
}

}  // namespace vvc::core
