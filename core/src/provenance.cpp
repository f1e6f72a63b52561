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
  // The first processor's model name, family and model (a VM may name only
  // the vendor: "AMD EPYC (family 26 model 2)" is Zen 5).
  std::string name = "unknown", family, model;
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line) && !line.empty();) {
    const size_t colon = line.find(':');
    if (colon == std::string::npos) continue;
    const size_t start = line.find_first_not_of(" \t", colon + 1);
    const std::string value = start == std::string::npos ? "" : line.substr(start);
    const std::string key = line.substr(0, line.find_last_not_of(" \t", colon - 1) + 1);
    if (key == "model name") name = value;
    if (key == "cpu family") family = value;
    if (key == "model") model = value;
  }
  std::string cpu = name;
  if (!family.empty()) cpu += " (family " + family + " model " + model + ")";
  return {{"vvc_version", VVC_BUILD_VERSION},
          {"vvc_commit", VVC_BUILD_COMMIT},
          {"build_type", VVC_BUILD_TYPE},
          {"compiler", VVC_BUILD_COMPILER},
          {"cpu", cpu},
          {"isa", VectorIsa()}};
}

}  // namespace vvc::core
