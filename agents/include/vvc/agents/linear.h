// The learners' linear layers, y = x W^T + b (optionally followed by ReLU),
// with their matrix products on one of two GEMM libraries:
//   kBlas:   at::addmm, i.e. LibTorch's BLAS (OpenBLAS on Debian); any dtype.
//   kOneDnn: oneDNN's dnnl_sgemm (float32 only) inside a custom autograd
//            function: the forward, the input gradient g W and the weight
//            gradient g^T x are each one dnnl_sgemm call, the bias gradient a
//            column sum, and ReLU is fused into the forward (its mask into the
//            backward), so a hidden layer is one autograd node, not two.
// On this project's CPUs oneDNN's sgemm runs about twice OpenBLAS's rate on
// the update's shapes (docs/BENCHMARKS.md), which is why it exists.
//
// Both paths give the same values to float rounding (tests/agents); each is
// deterministic for a fixed thread count. Threads: dnnl_sgemm and LibTorch
// share the calling thread's OpenMP setting (at::set_num_threads).
#pragma once

#include <ATen/ATen.h>

#include <string>

namespace vvc::agents::nets {

enum class Gemm { kBlas, kOneDnn };
const char* ToString(Gemm gemm);

// The once-per-process check of the oneDNN path: a few products of each
// operand layout the layers use, dnnl_sgemm against at::mm. `onednn_ok` is
// false (and `message` says why) when oneDNN reports an error or disagrees
// beyond float rounding; the learners then use kBlas. Thread-safe; the first
// call does the work (well under a millisecond).
struct GemmCheck {
  bool onednn_ok = false;
  std::string message;  // one line, for the log
};
const GemmCheck& CheckOneDnn();

// y = x W^T + b, then ReLU when `relu`. x: [batch, in] (float32 and
// contiguous for kOneDnn; other inputs are made contiguous), W: [out, in],
// b: [out]. Differentiable in x, W and b through autograd on both paths.
// kOneDnn with a non-float32 tensor throws core::InputError.
at::Tensor Linear(const at::Tensor& x, const at::Tensor& w, const at::Tensor& b, bool relu, Gemm gemm);

// C = op(A) op(B) for row-major float32 matrices through dnnl_sgemm, where
// op transposes when the flag is set: C[m, n], op(A)[m, k], op(B)[k, n].
// Exposed for the bench's GEMM-rate measurement; throws core::InputError
// when oneDNN fails.
void OneDnnGemm(bool trans_a, bool trans_b, int64_t m, int64_t n, int64_t k, const float* a, const float* b,
                float* c);

}  // namespace vvc::agents::nets
