// TorchScript export of a trained tanh policy (learner.h, ExportPolicy).
//
// The module holds the actor's tensors as parameters and the action map's
// constants as float64 buffers; `forward` is TorchScript source compiled by
// Module::define, so the file needs no Python and no class of this project.
#include <c10/util/Exception.h>
#include <torch/csrc/jit/api/module.h>

#include <cstdio>
#include <sstream>
#include <string>

#include "learner_common.h"
#include "vvc/core/atomic_file.h"
#include "vvc/core/binary_record.h"
#include "vvc/core/error.h"

namespace vvc::agents::detail {

namespace {

at::Tensor Doubles(const std::vector<double>& v) {
  return at::tensor(at::ArrayRef<double>(v), at::TensorOptions().dtype(at::kDouble));
}

}  // namespace

std::uint64_t PolicyChecksum(const torch::jit::Module& m) {
  std::uint64_t h = core::Fnv1a64("");
  auto add = [&h](const std::string& name, const at::Tensor& tensor) {
    const at::Tensor t = tensor.detach().contiguous();
    h = core::Fnv1a64(name, h);
    for (const int64_t d : t.sizes()) h = core::Fnv1a64(std::to_string(d) + ",", h);
    h = core::Fnv1a64(std::string_view(static_cast<const char*>(t.data_ptr()),
                                       static_cast<size_t>(t.numel() * t.element_size())),
                      h);
  };
  for (const auto& item : m.named_parameters(/*recurse=*/true)) add(item.name, item.value);
  for (const auto& item : m.named_buffers(/*recurse=*/true)) add(item.name, item.value);
  return h;
}

void ExportTanhPolicy(const std::string& path, const nets::Mlp& actor, int mean_rows, const ActionMap& map,
                      const StateTransform& transform, const std::string& learner_name,
                      const std::string& identity) {
  const int state_dim = actor.in_features();
  if (map.dim() != mean_rows) {
    throw core::InputError("export: action map has " + std::to_string(map.dim()) +
                           " components, the policy " + std::to_string(mean_rows));
  }
  const bool normalise = !transform.shift.empty() || !transform.scale.empty();
  if (normalise && (static_cast<int>(transform.shift.size()) != state_dim ||
                    static_cast<int>(transform.scale.size()) != state_dim)) {
    throw core::InputError("export: state transform needs " + std::to_string(state_dim) +
                           " shift and scale values, got " + std::to_string(transform.shift.size()) +
                           " and " + std::to_string(transform.scale.size()));
  }
  for (double s : transform.scale) {
    if (!(s != 0.0 && std::isfinite(s)))
      throw core::InputError("export: state transform scale must be finite, non-zero");
  }

  torch::jit::Module module("VvcPolicy");
  at::NoGradGuard no_grad;
  const size_t layers = actor.weights.size();
  for (size_t i = 0; i < layers; ++i) {
    at::Tensor w = actor.weights[i].detach().clone();
    at::Tensor b = actor.biases[i].detach().clone();
    if (i + 1 == layers) {  // the mean head
      w = w.narrow(0, 0, mean_rows).contiguous();
      b = b.narrow(0, 0, mean_rows).contiguous();
    }
    module.register_parameter("w" + std::to_string(i), w, /*is_buffer=*/false);
    module.register_parameter("b" + std::to_string(i), b, /*is_buffer=*/false);
  }
  const std::vector<double>& lo = map.a_min();
  const std::vector<double>& hi = map.a_max();
  std::vector<double> k(lo.size()), c(lo.size()), delta(lo.size());
  for (size_t i = 0; i < lo.size(); ++i) {
    k[i] = (hi[i] - lo[i]) / 2.0;
    c[i] = (hi[i] + lo[i]) / 2.0;
    delta[i] = map.options().lambda * (hi[i] - lo[i]) / 2.0;
  }
  module.register_buffer("a_min", Doubles(lo));
  module.register_buffer("a_max", Doubles(hi));
  module.register_buffer("k", Doubles(k));
  module.register_buffer("c", Doubles(c));
  module.register_buffer("delta", Doubles(delta));
  if (normalise) {
    module.register_buffer("state_shift", Doubles(transform.shift));
    module.register_buffer("state_scale", Doubles(transform.scale));
  }
  module.register_attribute("learner", c10::StringType::get(), c10::IValue(learner_name));
  module.register_attribute("action_map", c10::StringType::get(),
                            c10::IValue(std::string(ToString(map.options().kind))));
  module.register_attribute("lambda_", c10::FloatType::get(), c10::IValue(map.options().lambda));
  module.register_attribute("state_dim", c10::IntType::get(), c10::IValue(static_cast<int64_t>(state_dim)));
  module.register_attribute("action_dim", c10::IntType::get(), c10::IValue(static_cast<int64_t>(mean_rows)));

  // The same operations, in the same dtype, as the C++ policy: the network in
  // its own precision (addmm + relu, tanh of the mean), the map in float64
  // (ActionMap::Map: clamp a_p to [-1, 1], clamp a_m to the box, map, clamp).
  const bool residual = map.NeedsReference();
  std::ostringstream src;
  src << "def forward(self, state" << (residual ? ", a_m" : "") << "):\n";
  src << "    single = state.dim() == 1\n";
  if (normalise) {
    src << "    x = ((state.to(self.a_min.dtype) - self.state_shift) / self.state_scale).to(self.w0.dtype)\n";
  } else {
    src << "    x = state.to(self.w0.dtype)\n";
  }
  src << "    if single:\n        x = x.unsqueeze(0)\n";
  for (size_t i = 0; i < layers; ++i) {
    const std::string n = std::to_string(i);
    if (i + 1 < layers) {
      src << "    x = torch.relu(torch.addmm(self.b" << n << ", x, self.w" << n << ".t()))\n";
    } else {
      src << "    x = torch.addmm(self.b" << n << ", x, self.w" << n << ".t())\n";
    }
  }
  src << "    p = torch.clamp(torch.tanh(x).to(self.a_min.dtype), -1.0, 1.0)\n";
  src << "    if single:\n        p = p.squeeze(0)\n";
  switch (map.options().kind) {
    case ActionMapKind::kLinear:
      src << "    a = self.k * p + self.c\n";
      break;
    case ActionMapKind::kResidual:
      src << "    m = torch.minimum(torch.maximum(a_m.to(self.a_min.dtype), self.a_min), self.a_max)\n"
             "    lo = -self.delta - torch.clamp(m - self.delta - self.a_min, max=0.0)\n"
             "    hi = self.delta - torch.clamp(m + self.delta - self.a_max, min=0.0)\n"
             "    a = m + ((hi - lo) / 2.0 * p + (hi + lo) / 2.0)\n";
      break;
    case ActionMapKind::kResidualWide:
      src << "    m = torch.minimum(torch.maximum(a_m.to(self.a_min.dtype), self.a_min), self.a_max)\n"
             "    lo = self.a_min - m\n"
             "    hi = self.a_max - m\n"
             "    a = m + ((hi - lo) / 2.0 * p + (hi + lo) / 2.0)\n";
      break;
  }
  src << "    return torch.minimum(torch.maximum(a, self.a_min), self.a_max)\n";
  try {
    module.define(src.str());
    std::ostringstream bytes;
    char checksum[24];
    std::snprintf(checksum, sizeof checksum, "%016llx",
                  static_cast<unsigned long long>(PolicyChecksum(module)));
    module.save(bytes, {{kPolicyChecksumFile, checksum}, {kPolicyIdentityFile, identity}});
    core::WriteFileAtomically(path, bytes.str());
  } catch (const c10::Error& e) {
    throw core::IoError("export of policy to '" + path + "' failed: " + e.what_without_backtrace());
  }
}

}  // namespace vvc::agents::detail
