// What the learner's arithmetic runs on (provenance for a run's records) and
// the portable-arithmetic switch (learner.h).
#include <oneapi/dnnl/dnnl.h>
#include <torch/version.h>

#include <cctype>
#include <cstdlib>
#include <cstring>
#include <string>

#include "learner_common.h"
#include "vvc/agents/learner.h"
#include "vvc/agents/linear.h"
#include "vvc/core/blas_threads.h"
#include "vvc/core/error.h"

namespace vvc::agents {
namespace {

std::string DnnlIsaName(dnnl_cpu_isa_t isa) {
  switch (isa) {
    case dnnl_cpu_isa_sse41:
      return "sse4.1";
    case dnnl_cpu_isa_avx:
      return "avx";
    case dnnl_cpu_isa_avx2:
      return "avx2";
    case dnnl_cpu_isa_avx2_vnni:
      return "avx2_vnni";
    case dnnl_cpu_isa_avx512_core:
      return "avx512_core";
    case dnnl_cpu_isa_avx512_core_vnni:
      return "avx512_core_vnni";
    case dnnl_cpu_isa_avx512_core_bf16:
      return "avx512_core_bf16";
    case dnnl_cpu_isa_avx512_core_amx:
      return "avx512_core_amx";
    default:
      return "isa " + std::to_string(static_cast<int>(isa));
  }
}

// The kernels ATen dispatches to. Its query is not exported by Debian's LibTorch,
// so this repeats its rule (ATen/native/DispatchStub.cpp, 1.13): the variable
// ATEN_CPU_CAPABILITY when set, else the best the CPU runs.
std::string AtenCapability() {
  const char* chosen = std::getenv("ATEN_CPU_CAPABILITY");
  if (chosen != nullptr && *chosen != '\0') return chosen;
  if (__builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512bw") &&
      __builtin_cpu_supports("fma")) {
    return "avx512";
  }
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return "avx2";
  return "default";
}

// OpenBLAS's kernel ("haswell", ...), lower case; "" without OpenBLAS.
std::string BlasCore() {
  const std::string d = core::BlasDescription();
  const size_t at = d.find("core=");
  std::string core = at == std::string::npos ? "" : d.substr(at + 5);
  for (char& c : core) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return core;
}

bool g_portable = false;

}  // namespace

core::Provenance ComputeProvenance(GemmBackend gemm, Precision precision) {
  const bool onednn = detail::ResolvedGemmIsOneDnn(gemm, precision);
  const dnnl_version_t* v = dnnl_version();
  return {
      {"gemm", onednn ? "onednn" : "blas"},
      {"gemm_isa", onednn ? DnnlIsaName(dnnl_get_effective_cpu_isa()) : BlasCore()},
      {"aten_isa", AtenCapability()},
      {"blas", core::BlasDescription()},
      {"torch", TORCH_VERSION},
      {"onednn", std::to_string(v->major) + "." + std::to_string(v->minor) + "." + std::to_string(v->patch)},
      {"portable", g_portable ? "true" : "false"}};
}

void SetPortableArithmetic() {
  if (g_portable) return;
  const char* blas_core = std::getenv("OPENBLAS_CORETYPE");
  if (BlasCore() != "haswell") {
    throw core::InputError(
        "run.portable: OpenBLAS runs its '" + BlasCore() +
        "' kernels (OPENBLAS_CORETYPE=" + (blas_core ? blas_core : "unset") +
        "); portable arithmetic needs its Haswell ones, chosen when the program starts: start it with "
        "OPENBLAS_CORETYPE=Haswell (the trainer restarts itself so)");
  }
  // ATen picks its kernels once, at its first use, from this variable: it must
  // be there from the program's start, not set here.
  const char* aten = std::getenv("ATEN_CPU_CAPABILITY");
  if (aten == nullptr || std::string(aten) != "avx2") {
    throw core::InputError(
        "run.portable: LibTorch chooses its kernels when first used; start the program with "
        "ATEN_CPU_CAPABILITY=avx2 (the trainer restarts itself so)");
  }
  if (dnnl_set_max_cpu_isa(dnnl_cpu_isa_avx2) != dnnl_success) {
    throw core::InputError(
        "run.portable: oneDNN was used before its instructions could be limited to AVX2; set "
        "portable arithmetic before any learner is built (or start the program with DNNL_MAX_CPU_ISA=AVX2)");
  }
  g_portable = true;
}

bool PortableArithmetic() { return g_portable; }

}  // namespace vvc::agents
