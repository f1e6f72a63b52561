// Linear layers on oneDNN or LibTorch's BLAS (linear.h).
#include "vvc/agents/linear.h"

#include <ATen/ATen.h>
#include <oneapi/dnnl/dnnl.h>
#include <torch/csrc/autograd/custom_function.h>

#include <cmath>
#include <cstring>
#include <string>

#include "vvc/core/error.h"

namespace vvc::agents::nets {

const char* ToString(Gemm gemm) { return gemm == Gemm::kOneDnn ? "onednn" : "blas"; }

namespace {

// C = op(A) op(B) + beta C for row-major matrices (beta 0 or 1): op(A) is
// [m, k], stored [m, k] or, transposed, [k, m]; the leading dimensions follow.
void Sgemm(bool trans_a, bool trans_b, int64_t m, int64_t n, int64_t k, const float* a, const float* b,
           float beta, float* c) {
  const dnnl_status_t status =
      dnnl_sgemm(trans_a ? 'T' : 'N', trans_b ? 'T' : 'N', m, n, k, /*alpha=*/1.0f, a,
                 /*lda=*/trans_a ? m : k, b, /*ldb=*/trans_b ? k : n, beta, c,
                 /*ldc=*/n);
  if (status != dnnl_success) {
    throw core::InputError("dnnl_sgemm failed with status " + std::to_string(static_cast<int>(status)));
  }
}

}  // namespace

void OneDnnGemm(bool trans_a, bool trans_b, int64_t m, int64_t n, int64_t k, const float* a, const float* b,
                float* c) {
  Sgemm(trans_a, trans_b, m, n, k, a, b, /*beta=*/0.0f, c);
}

namespace {

void CheckFloat32(const at::Tensor& t, const char* what) {
  if (t.scalar_type() != at::kFloat) {
    throw core::InputError(std::string("oneDNN linear layer: ") + what + " is " +
                           c10::toString(t.scalar_type()) + ", needs float32");
  }
}

// The element-wise loops around the GEMMs, branch-free and vectorised (one
// clone per ISA; each result is the same in every clone: selects and, for
// the column sum, the same order of additions per column).
__attribute__((target_clones("avx512f", "avx2", "default"))) void ReluInPlace(float* __restrict y,
                                                                              int64_t n) {
  // NaN stays NaN (as at::relu), so the learners' finiteness checks see it.
  for (int64_t i = 0; i < n; ++i) y[i] = y[i] < 0.0f ? 0.0f : y[i];
}

// out = g where the unit was on (y > 0), else 0: ReLU's backward.
__attribute__((target_clones("avx512f", "avx2", "default"))) void ReluMask(const float* __restrict g,
                                                                           const float* __restrict y,
                                                                           float* __restrict out, int64_t n) {
  for (int64_t i = 0; i < n; ++i) out[i] = y[i] > 0.0f ? g[i] : 0.0f;
}

// sum[j] = sum over rows r of g[r][j], rows in order.
__attribute__((target_clones("avx512f", "avx2", "default"))) void ColumnSum(const float* __restrict g,
                                                                            int64_t rows, int64_t cols,
                                                                            float* __restrict sum) {
  for (int64_t j = 0; j < cols; ++j) sum[j] = 0.0f;
  for (int64_t r = 0; r < rows; ++r) {
    const float* __restrict row = g + r * cols;
    for (int64_t j = 0; j < cols; ++j) sum[j] += row[j];
  }
}

// y = x W^T + b (+ ReLU) with no autograd: the bias broadcast into y, then
// one sgemm accumulating onto it.
at::Tensor ForwardKernel(const at::Tensor& x, const at::Tensor& w, const at::Tensor& b, bool relu) {
  const int64_t batch = x.size(0), in = x.size(1), out = w.size(0);
  if (w.size(1) != in || b.numel() != out) {
    throw core::InputError("oneDNN linear layer: x " + c10::str(x.sizes()) + ", W " + c10::str(w.sizes()) +
                           ", b " + c10::str(b.sizes()) + " do not fit");
  }
  at::Tensor y = at::empty({batch, out}, x.options());
  float* yp = y.data_ptr<float>();
  const float* bp = b.data_ptr<float>();
  for (int64_t r = 0; r < batch; ++r) std::memcpy(yp + r * out, bp, sizeof(float) * out);
  Sgemm(/*trans_a=*/false, /*trans_b=*/true, batch, out, in, x.data_ptr<float>(), w.data_ptr<float>(),
        /*beta=*/1.0f, yp);
  if (relu) ReluInPlace(yp, batch * out);
  return y;
}

struct OneDnnLinearFunction : public torch::autograd::Function<OneDnnLinearFunction> {
  static at::Tensor forward(torch::autograd::AutogradContext* ctx, const at::Tensor& x, const at::Tensor& w,
                            const at::Tensor& b, bool relu) {
    at::Tensor y = ForwardKernel(x, w, b, relu);
    // The output is saved only for the ReLU mask (y > 0 where the unit is on).
    ctx->save_for_backward({x, w, relu ? y : at::Tensor()});
    ctx->saved_data["relu"] = relu;
    return y;
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grad_outputs) {
    const torch::autograd::variable_list saved = ctx->get_saved_variables();
    const at::Tensor& x = saved[0];
    const at::Tensor& w = saved[1];
    const bool relu = ctx->saved_data["relu"].toBool();
    const int64_t batch = x.size(0), in = x.size(1), out = w.size(0);
    at::Tensor g = grad_outputs[0].contiguous();
    if (relu) {
      at::Tensor masked = at::empty_like(g);
      ReluMask(g.data_ptr<float>(), saved[2].data_ptr<float>(), masked.data_ptr<float>(), batch * out);
      g = masked;
    }
    const float* gp = g.data_ptr<float>();
    at::Tensor gx, gw, gb;
    if (ctx->needs_input_grad(0)) {
      gx = at::empty({batch, in}, g.options());
      Sgemm(false, false, batch, in, out, gp, w.data_ptr<float>(), 0.0f, gx.data_ptr<float>());
    }
    if (ctx->needs_input_grad(1)) {
      gw = at::empty({out, in}, g.options());
      Sgemm(true, false, out, in, batch, gp, x.data_ptr<float>(), 0.0f, gw.data_ptr<float>());
    }
    if (ctx->needs_input_grad(2)) {
      gb = at::empty({out}, g.options());
      ColumnSum(gp, batch, out, gb.data_ptr<float>());
    }
    return {gx, gw, gb, at::Tensor()};
  }
};

// Largest |a - b| over the largest |b|: the relative error of a product.
double RelativeError(const at::Tensor& a, const at::Tensor& b) {
  const double scale = b.abs().max().item<double>();
  return (a - b).abs().max().item<double>() / (scale > 0.0 ? scale : 1.0);
}

GemmCheck RunCheck() {
  GemmCheck check;
  try {
    at::Generator gen = at::detail::createCPUGenerator(/*seed_in=*/12345);
    // Each layout the layers use, with sizes that are not multiples of the
    // kernels' blocks (odd remainders exercise the edge code).
    struct Case {
      bool ta, tb;
      int64_t m, n, k;
    };
    const Case cases[] = {{false, true, 37, 131, 107},
                          {false, false, 37, 107, 131},
                          {true, false, 131, 107, 37},
                          {false, true, 128, 512, 512}};
    double worst = 0.0;
    for (const Case& c : cases) {
      const at::Tensor a = c.ta ? at::randn({c.k, c.m}, gen) : at::randn({c.m, c.k}, gen);
      const at::Tensor b = c.tb ? at::randn({c.n, c.k}, gen) : at::randn({c.k, c.n}, gen);
      at::Tensor got = at::empty({c.m, c.n});
      OneDnnGemm(c.ta, c.tb, c.m, c.n, c.k, a.data_ptr<float>(), b.data_ptr<float>(), got.data_ptr<float>());
      const at::Tensor want = at::mm(c.ta ? a.t() : a, c.tb ? b.t() : b);
      const double err = RelativeError(got, want);
      worst = std::isfinite(err) ? std::max(worst, err) : INFINITY;
    }
    // float32 products of length <= 512: rounding differences are ~1e-6.
    constexpr double kTolerance = 1e-4;
    check.onednn_ok = worst <= kTolerance;
    char buf[160];
    std::snprintf(buf, sizeof(buf), "oneDNN sgemm %s: largest relative difference to BLAS %.2g (limit %.0e)",
                  check.onednn_ok ? "in use" : "disagrees with BLAS, not used", worst, kTolerance);
    check.message = buf;
  } catch (const std::exception& e) {
    check.onednn_ok = false;
    check.message = std::string("oneDNN sgemm not used: ") + e.what();
  }
  return check;
}

}  // namespace

const GemmCheck& CheckOneDnn() {
  static const GemmCheck check = RunCheck();
  return check;
}

at::Tensor Linear(const at::Tensor& x, const at::Tensor& w, const at::Tensor& b, bool relu, Gemm gemm) {
  if (gemm == Gemm::kBlas) {
    at::Tensor y = at::addmm(b, x, w.t());
    return relu ? at::relu_(y) : y;
  }
  CheckFloat32(x, "the input");
  CheckFloat32(w, "the weight");
  CheckFloat32(b, "the bias");
  const at::Tensor xc = x.contiguous(), wc = w.contiguous(), bc = b.contiguous();
  const bool track =
      at::GradMode::is_enabled() && (xc.requires_grad() || wc.requires_grad() || bc.requires_grad());
  if (!track) return ForwardKernel(xc, wc, bc, relu);
  return OneDnnLinearFunction::apply(xc, wc, bc, relu);
}

}  // namespace vvc::agents::nets
