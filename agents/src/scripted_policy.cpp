#include "vvc/agents/scripted_policy.h"

#include <ATen/ops/from_blob.h>
#include <c10/util/Exception.h>
#include <torch/csrc/jit/api/module.h>
#include <torch/csrc/jit/serialization/import.h>

#include <filesystem>
#include <vector>

#include "vvc/core/error.h"

namespace vvc::agents {

struct ScriptedPolicy::Impl {
  mutable torch::jit::Module module;
  int state_dim = 0, action_dim = 0;
  bool residual = false;
  std::string learner, action_map;
};

ScriptedPolicy ScriptedPolicy::Load(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) throw core::InputError(path + ": no such policy file");
  auto impl = std::make_shared<Impl>();
  try {
    impl->module = torch::jit::load(path);
    impl->module.eval();
  } catch (const c10::Error& e) {
    throw core::InputError(path + ": not a TorchScript file (" + e.what_without_backtrace() + ")");
  }
  const torch::jit::Module& m = impl->module;
  for (const char* name : {"state_dim", "action_dim", "action_map", "learner"}) {
    if (!m.hasattr(name)) throw core::InputError(path + ": not a vvc policy (no '" + name + "' attribute)");
  }
  impl->state_dim = static_cast<int>(m.attr("state_dim").toInt());
  impl->action_dim = static_cast<int>(m.attr("action_dim").toInt());
  impl->action_map = m.attr("action_map").toStringRef();
  impl->learner = m.attr("learner").toStringRef();
  impl->residual = impl->action_map != "linear";
  if (impl->state_dim < 1 || impl->action_dim < 1) {
    throw core::InputError(path + ": policy with state_dim " + std::to_string(impl->state_dim) +
                           " and action_dim " + std::to_string(impl->action_dim));
  }
  return ScriptedPolicy(std::move(impl));
}

int ScriptedPolicy::state_dim() const { return impl_->state_dim; }
int ScriptedPolicy::action_dim() const { return impl_->action_dim; }
bool ScriptedPolicy::residual() const { return impl_->residual; }
const std::string& ScriptedPolicy::learner() const { return impl_->learner; }
const std::string& ScriptedPolicy::action_map() const { return impl_->action_map; }

void ScriptedPolicy::Act(const double* state, const double* a_m, double* q_mvar) const {
  at::NoGradGuard no_grad;
  const auto f64 = at::TensorOptions().dtype(at::kDouble);
  std::vector<c10::IValue> inputs;
  inputs.emplace_back(at::from_blob(const_cast<double*>(state), {impl_->state_dim}, f64));
  if (impl_->residual) {
    inputs.emplace_back(at::from_blob(const_cast<double*>(a_m), {impl_->action_dim}, f64));
  }
  const at::Tensor out = impl_->module.forward(inputs).toTensor().to(at::kDouble).contiguous();
  const double* v = out.data_ptr<double>();
  std::copy(v, v + impl_->action_dim, q_mvar);
}

}  // namespace vvc::agents
