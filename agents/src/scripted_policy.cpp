#include "vvc/agents/scripted_policy.h"

#include <ATen/Parallel.h>
#include <ATen/ops/from_blob.h>
#include <c10/util/Exception.h>
#include <pthread.h>
#include <sched.h>
#include <torch/csrc/jit/api/module.h>
#include <torch/csrc/jit/serialization/import.h>
#include <unistd.h>

#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <thread>
#include <unordered_map>
#include <vector>

#include "learner_common.h"
#include "vvc/core/atomic_file.h"
#include "vvc/core/error.h"

namespace vvc::agents {

struct ScriptedPolicy::Impl {
  mutable torch::jit::Module module;
  std::string path;
  int state_dim = 0, action_dim = 0;
  bool residual = false;
  std::string learner, action_map;
  std::string identity;  // what made it (exported since 2026-12-17; "" before)

  // One call: the module on copies of the inputs, its output checked.
  std::vector<double> Call(const std::vector<double>& state, const std::vector<double>& a_m) const {
    at::NoGradGuard no_grad;
    const auto f64 = at::TensorOptions().dtype(at::kDouble);
    std::vector<c10::IValue> inputs;
    inputs.emplace_back(at::from_blob(const_cast<double*>(state.data()), {state_dim}, f64));
    if (residual) inputs.emplace_back(at::from_blob(const_cast<double*>(a_m.data()), {action_dim}, f64));
    c10::IValue result;
    try {
      result = module.forward(inputs);
    } catch (const c10::Error& e) {
      throw core::InputError(path + ": the policy failed on a state (" + e.what_without_backtrace() + ")");
    }
    if (!result.isTensor())
      throw core::InputError(path + ": the policy returned something else than a tensor");
    const at::Tensor t = result.toTensor();
    if (!at::isFloatingType(t.scalar_type())) {
      throw core::InputError(path + ": the policy returned " + std::string(c10::toString(t.scalar_type())) +
                             " values, not floating-point set-points");
    }
    if (t.numel() != action_dim) {
      throw core::InputError(path + ": the policy returned " + std::to_string(t.numel()) + " values for " +
                             std::to_string(action_dim) + " devices");
    }
    const at::Tensor out = t.to(at::kDouble).contiguous().view({-1});
    const double* v = out.data_ptr<double>();
    std::vector<double> q(v, v + action_dim);
    for (int i = 0; i < action_dim; ++i) {
      if (!std::isfinite(q[i])) {
        throw core::InputError(path + ": the policy returned a non-finite set-point for device " +
                               std::to_string(i));
      }
    }
    return q;
  }
};

namespace {

// exit() after a call overran: the call's thread may still be inside libtorch,
// whose static objects exit() would destroy under it (a segfault after the
// process had finished). So the process ends here, before any of them: the
// status exit() was given, stdio flushed (vvc's own files are written out
// line by line and atomically, none waits for a destructor).
void EndBeforeStaticDestructors(int status, void*) {
  std::fflush(nullptr);
  _exit(status);
}

// The thread of a call that overran: it only gets otherwise idle CPU from now
// on, and the process ends without destroying what it may be using.
void Abandon(std::thread& worker) {
  sched_param idle{};
  pthread_setschedparam(worker.native_handle(), SCHED_IDLE, &idle);
  static std::once_flag registered;
  std::call_once(registered, [] { on_exit(EndBeforeStaticDestructors, nullptr); });
}

}  // namespace

// The call time limit: a worker thread of its own runs the calls; one that
// overruns is left to it (shared ownership keeps the module alive; see
// Abandon for the rest of its life).
struct ScriptedPolicy::Limit {
  std::chrono::milliseconds limit;
  struct Shared {
    std::mutex mu;
    std::condition_variable cv;
    bool has_job = false, done = false, quit = false;
    std::vector<double> state, a_m, q;
    std::string error;
  };
  std::shared_ptr<Shared> shared = std::make_shared<Shared>();
  bool lost = false;  // a call overran: the worker is busy for good
  std::thread worker;

  Limit(std::chrono::milliseconds l, std::shared_ptr<Impl> impl) : limit(l) {
    const int threads = at::get_num_threads();
    worker = std::thread([s = shared, impl, threads] {
      at::set_num_threads(threads);  // the caller's setting (OpenMP's is per thread)
      std::unique_lock<std::mutex> lock(s->mu);
      while (true) {
        s->cv.wait(lock, [&] { return s->has_job || s->quit; });
        if (s->quit) return;
        s->has_job = false;
        const std::vector<double> state = s->state, a_m = s->a_m;
        lock.unlock();
        std::vector<double> q;
        std::string error;
        try {
          q = impl->Call(state, a_m);
        } catch (const std::exception& e) {
          error = e.what();
        }
        lock.lock();
        s->q = std::move(q);
        s->error = std::move(error);
        s->done = true;
        s->cv.notify_all();
      }
    });
  }
  ~Limit() {
    {
      std::lock_guard<std::mutex> lock(shared->mu);
      shared->quit = true;
    }
    shared->cv.notify_all();
    if (lost) {
      worker.detach();  // still in the overrunning call
    } else {
      worker.join();
    }
  }
};

ScriptedPolicy ScriptedPolicy::Load(const std::string& path, std::chrono::milliseconds call_limit) {
  core::CheckInputFile(path, core::kMaxPolicyBytes, "policy");
  auto impl = std::make_shared<Impl>();
  impl->path = path;
  std::unordered_map<std::string, std::string> extra = {{detail::kPolicyChecksumFile, ""},
                                                        {detail::kPolicyIdentityFile, ""}};
  try {
    impl->module = torch::jit::load(path, c10::nullopt, extra);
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
  if (impl->state_dim < 1 || impl->action_dim < 1 || impl->state_dim > (1 << 24) ||
      impl->action_dim > (1 << 20)) {
    throw core::InputError(path + ": policy with state_dim " + std::to_string(impl->state_dim) +
                           " and action_dim " + std::to_string(impl->action_dim));
  }
  impl->identity = extra[detail::kPolicyIdentityFile];
  const std::string& recorded = extra[detail::kPolicyChecksumFile];
  if (!recorded.empty()) {
    char hex[24];
    std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(detail::PolicyChecksum(m)));
    if (recorded.substr(0, 16) != hex) {
      throw core::InputError(path +
                             ": corrupt (the checksum of its parameters does not match the one recorded "
                             "at export)");
    }
  }
  ScriptedPolicy policy(impl);
  if (call_limit.count() > 0) policy.limit_ = std::make_shared<Limit>(call_limit, impl);
  // One call on a zero state (within the limit): a module whose output does
  // not fit fails here, before any day is evaluated.
  const std::vector<double> zero_state(impl->state_dim, 0.0), zero_action(impl->action_dim, 0.0);
  std::vector<double> q(impl->action_dim);
  policy.Act(zero_state.data(), zero_action.data(), q.data());
  return policy;
}

int ScriptedPolicy::state_dim() const { return impl_->state_dim; }
int ScriptedPolicy::action_dim() const { return impl_->action_dim; }
bool ScriptedPolicy::residual() const { return impl_->residual; }
const std::string& ScriptedPolicy::learner() const { return impl_->learner; }
const std::string& ScriptedPolicy::action_map() const { return impl_->action_map; }
const std::string& ScriptedPolicy::identity() const { return impl_->identity; }

void ScriptedPolicy::Act(const double* state, const double* a_m, double* q_mvar) const {
  std::vector<double> s(state, state + impl_->state_dim);
  std::vector<double> m;
  if (impl_->residual) m.assign(a_m, a_m + impl_->action_dim);
  if (!limit_) {
    const std::vector<double> q = impl_->Call(s, m);
    std::copy(q.begin(), q.end(), q_mvar);
    return;
  }
  Limit& l = *limit_;
  if (l.lost) throw core::InputError(impl_->path + ": a call of the policy overran its time limit before");
  std::unique_lock<std::mutex> lock(l.shared->mu);
  l.shared->state = std::move(s);
  l.shared->a_m = std::move(m);
  l.shared->done = false;
  l.shared->has_job = true;
  l.shared->cv.notify_all();
  if (!l.shared->cv.wait_for(lock, l.limit, [&] { return l.shared->done; })) {
    l.lost = true;
    Abandon(l.worker);
    throw core::InputError(impl_->path + ": one call of the policy took more than " +
                           std::to_string(l.limit.count()) + " ms (a policy that loops?)");
  }
  if (!l.shared->error.empty()) throw core::InputError(l.shared->error);
  std::copy(l.shared->q.begin(), l.shared->q.end(), q_mvar);
}

}  // namespace vvc::agents
