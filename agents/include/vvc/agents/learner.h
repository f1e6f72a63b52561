// Off-policy actor-critic learners (SAC, TD3) behind a LibTorch-free interface,
// so the trainer and the rollout code compile without LibTorch headers.
//
// A learner works in pre-action space: Act returns pre-actions in [-1, 1]
// (tanh outputs; open interval up to float rounding) and the replay buffer
// stores them. Turning a pre-action into a set-point in MVAr is the job of an
// ActionMap (action_map.h): the linear map for SAC/TD3, the dynamic residual
// mapping on top of the reference OPF's a_m for WM-SAC, the wide residual for
// WM-SAC-W. The learner itself never sees a_m (paper, section IV: Q(s, a_rp)).
//
// Determinism: given the options (seed included) and the same sequence of
// calls with the same inputs, results are bit-identical, also across a
// SaveState/LoadState in the middle (the state holds networks, Adam moments
// and step counts, log alpha, the learner's random generator and counters).
// This holds for a fixed thread setting (SetComputeThreads) and GEMM library
// and kernel (GemmBackend; OpenBLAS and oneDNN pick their kernels by CPU):
// resume on the same kind of machine.
//
// Thread-safety: a learner is used by one thread at a time (Act and Update
// share its random generator). Never throws from Update for numerical
// problems: NaN/Inf in inputs, losses, gradients or parameters come back as a
// status, and a step with a non-finite loss or gradient is not applied.
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "vvc/agents/action_map.h"
#include "vvc/core/provenance.h"

namespace vvc::agents {

enum class Precision { kFloat32, kFloat64 };

// The library of the learners' float32 matrix products (linear.h). kAuto:
// oneDNN's sgemm when its once-per-process check against the BLAS passes
// (about twice as fast here), else the BLAS; float64 always uses the BLAS.
// kOneDnn insists (core::InputError when the check failed or with float64).
// Both give the same values to float rounding, not bit for bit: a run
// resumes bit-exactly only on the library it started with.
enum class GemmBackend { kAuto, kBlas, kOneDnn };
// "auto", "blas", "onednn" (the configuration's spelling); InputError otherwise.
GemmBackend ParseGemmBackend(const std::string& name);
// What the oneDNN check found, one line for a log ("oneDNN sgemm in use: ...").
std::string GemmCheckMessage();

// What the learner's arithmetic runs on here, for a run's records: gemm (the
// library `gemm` resolves to, onednn or blas), gemm_isa (the instructions it
// uses: oneDNN's effective ISA, or OpenBLAS's kernel), aten_isa (LibTorch's
// element-wise kernels), blas, the torch and onednn versions, portable.
core::Provenance ComputeProvenance(GemmBackend gemm, Precision precision);

// Portable arithmetic (run.portable): oneDNN's kernels limited to AVX2
// (dnnl_set_max_cpu_isa), LibTorch's element-wise ones to AVX2
// (ATEN_CPU_CAPABILITY) and OpenBLAS on its Haswell kernels, so that a run
// gives the same bits on every x86-64 CPU with AVX2 (slower on a CPU with
// AVX-512). Process-wide, for good: a program calls it once, before any
// learner is built or tensor operation run (the trainer and vvc.train with
// run.portable). InputError when it is too late for one of them, or when
// OpenBLAS was not started on its Haswell kernels (OPENBLAS_CORETYPE=Haswell
// in the environment: OpenBLAS reads it when it loads).
void SetPortableArithmetic();
bool PortableArithmetic();

// Process-wide compute threads: at::set_num_threads(threads) for LibTorch's
// intra-op pool (oneDNN's sgemm follows the same OpenMP setting of the
// calling thread) and OpenBLAS forced to one thread (openblas_set_num_threads(1)
// when the BLAS in the process is OpenBLAS). Both at 2 threads on a 2-core
// machine made one SAC update ~10x slower, hence explicit. Also (once per
// process) keeps freed blocks up to 32 MiB in glibc's heap and the heap in the
// process (mallopt M_MMAP_THRESHOLD / M_TRIM_THRESHOLD): otherwise each of an
// update's 256 KiB temporaries is a fresh mmap that page-faults on first touch,
// which doubled the update's time. Nothing in the libraries calls it: a
// program calls it once, before training (the trainer and vvc.train with
// agent.threads).
void SetComputeThreads(int threads);

// Process-wide: LibTorch's CPU tensors get a caching allocator (freed
// blocks kept by size, up to 512 MiB, and handed to the next request of that
// size), so that a learner's updates, which allocate the same sizes every
// time, reach glibc's malloc only while warming up. The trainer and `bench
// sac` install it before any learner is built; without it tensors use
// LibTorch's own allocator. TensorAllocator() counts the caching allocator's
// requests and those that went to the system.
struct TensorAllocatorStats {
  std::int64_t allocations = 0;         // requests of a non-empty block
  std::int64_t system_allocations = 0;  // of those, the ones no kept block served
  std::size_t cached_bytes = 0;         // freed bytes kept for reuse
};
void UseCachingTensorAllocator();
// Back to LibTorch's own (blocks freed by the caching one are kept by it):
// for measurements that alternate the two (bench sac --allocator ab).
void UseTorchTensorAllocator();
bool CachingTensorAllocatorInUse();
TensorAllocatorStats TensorAllocator();

// What SAC and TD3 share: sizes, optimiser, discount, seed and compute
// settings. Defaults are the paper's Table (Adam, ReLU, 2 x 512 hidden, batch
// 128, learning rates) and its single-period form (gamma = 0: each critic
// regresses the immediate reward, no target networks). Checked by the
// learners' Validate (messages name the field as spelled here).
struct LearnerOptions {
  int state_dim = 0;   // required, > 0
  int action_dim = 0;  // required, > 0
  std::vector<int> actor_hidden = {512, 512};
  std::vector<int> critic_hidden = {512, 512};
  int batch_size = 128;  // Update accepts exactly this many transitions
  double actor_lr = 1e-4;
  double critic_lr = 3e-4;
  double adam_beta1 = 0.9;
  double adam_beta2 = 0.999;
  double adam_eps = 1e-8;
  // Discount. 0 = the single-period form (no next state, no targets); > 0
  // adds target networks updated by Polyak averaging with rate tau.
  double gamma = 0.0;
  double tau = 0.005;
  std::uint64_t seed = 0;
  Precision precision = Precision::kFloat32;
  GemmBackend gemm = GemmBackend::kAuto;
};

// Soft actor-critic: tanh-squashed Gaussian actor, twin critics with clipped
// double-Q, temperature learned through log alpha.
struct SacOptions : LearnerOptions {
  double alpha_lr = 3e-4;
  double initial_alpha = 1.0;
  bool learn_alpha = true;
  // Target entropy of the temperature loss; default -action_dim (the paper's).
  std::optional<double> target_entropy;
  // The actor's log standard deviation is clamped to [log_std_min, log_std_max]
  // (the usual SAC bounds; the clamp has zero gradient outside).
  double log_std_min = -20.0;
  double log_std_max = 2.0;

  // Throws core::InputError naming the bad field.
  void Validate() const;
};

// TD3: deterministic tanh actor, twin critics, target policy smoothing,
// delayed actor updates. With gamma = 0 it is the single-period form (the
// critics regress r; smoothing and targets then have nothing to do).
struct Td3Options : LearnerOptions {
  int policy_delay = 2;            // actor (and targets) updated every policy_delay updates
  double exploration_noise = 0.1;  // std of the Gaussian added in pre-action space by Act
  double target_noise = 0.2;       // target policy smoothing std (gamma > 0)
  double target_noise_clip = 0.5;

  // Throws core::InputError naming the bad field.
  void Validate() const;
};

// A batch of transitions as contiguous row-major arrays (structure of arrays):
// states[size][state_dim], pre_actions[size][action_dim], rewards[size],
// next_states[size][state_dim], dones[size] (1 = terminal, else 0).
// next_states and dones may be null when gamma == 0. The arrays are read
// during Update only.
template <typename T>
struct TransitionBatch {
  int size = 0;
  const T* states = nullptr;
  const T* pre_actions = nullptr;
  const T* rewards = nullptr;
  const T* next_states = nullptr;
  const T* dones = nullptr;
};

enum class UpdateStatus {
  kOk,
  kNonFiniteInput,      // NaN/Inf in the batch; nothing was changed
  kNonFiniteLoss,       // the step of that loss was not applied
  kNonFiniteGradient,   // the step of that gradient was not applied
  kNonFiniteParameter,  // a parameter became NaN/Inf after a step: the learner is unusable
};
const char* ToString(UpdateStatus status);

struct UpdateStats {
  UpdateStatus status = UpdateStatus::kOk;
  std::string message;  // names the non-finite quantity; empty when kOk
  double critic_loss = std::numeric_limits<double>::quiet_NaN();  // mean of the two critics' MSE
  double actor_loss = std::numeric_limits<double>::quiet_NaN();   // NaN when the actor was not updated
  double alpha = std::numeric_limits<double>::quiet_NaN();        // SAC temperature after the update
  double entropy = std::numeric_limits<double>::quiet_NaN();      // SAC: -mean log pi(a|s) on the batch
  double q_mean = std::numeric_limits<double>::quiet_NaN();       // mean of Q1(s, a) on the batch
  bool actor_updated = false;
  double seconds = 0.0;  // wall time of the update
  bool ok() const { return status == UpdateStatus::kOk; }
};

// Optional normalisation applied by an exported policy before its network:
// input = (state - shift) / scale, per state component. Empty = identity.
struct StateTransform {
  std::vector<double> shift;
  std::vector<double> scale;
};

class Learner {
 public:
  virtual ~Learner() = default;

  virtual const char* name() const = 0;  // "sac" or "td3"
  virtual int state_dim() const = 0;
  virtual int action_dim() const = 0;
  virtual int batch_size() const = 0;
  // The GEMM library its networks use: "onednn" or "blas" (GemmBackend resolved).
  virtual const char* gemm() const = 0;
  // Updates performed (successful or not) since construction, restored by LoadState.
  virtual std::int64_t update_count() const = 0;

  // Pre-actions for n states (row-major [n][state_dim] in, [n][action_dim]
  // out). deterministic: tanh of the mean (SAC) / of the actor (TD3), no
  // randomness; else a sample of the exploration policy (consumes the
  // learner's generator).
  virtual void Act(int n, const float* states, bool deterministic, float* pre_actions) = 0;
  virtual void Act(int n, const double* states, bool deterministic, double* pre_actions) = 0;

  // One gradient step of every network on the batch (batch.size must equal
  // batch_size(); throws core::InputError on a wrong size or missing arrays).
  virtual UpdateStats Update(const TransitionBatch<float>& batch) = 0;
  virtual UpdateStats Update(const TransitionBatch<double>& batch) = 0;

  // Complete learner state as bytes (a torch::serialize archive).
  virtual std::string SaveState() const = 0;
  // Restores a SaveState of a learner of the same kind and sizes; throws
  // core::InputError naming the mismatch (kind, dimensions, sizes, precision).
  virtual void LoadState(const std::string& bytes) = 0;
  // SaveState written atomically (core::WriteFileAtomically) / read back.
  void SaveCheckpoint(const std::string& path) const;
  void LoadCheckpoint(const std::string& path);

  // TorchScript policy usable without this project (torch::jit::load):
  // map kLinear: forward(state) -> action; residual kinds: forward(state, a_m)
  // -> action. state: [n, state_dim] or [state_dim], any float dtype; a_m
  // likewise with action_dim; the action (float64, units of map's bounds) is
  // map.Map(deterministic Act(transform(state)), a_m). Written atomically,
  // with the checksum of its tensors and `identity` (what made it: the
  // run's method, seed and configuration hash) as extra files of the archive
  // (ScriptedPolicy checks the one, shows the other).
  virtual void ExportPolicy(const std::string& path, const ActionMap& map,
                            const StateTransform& transform = {}, const std::string& identity = "") const = 0;
};

std::unique_ptr<Learner> MakeSac(const SacOptions& options);
std::unique_ptr<Learner> MakeTd3(const Td3Options& options);

}  // namespace vvc::agents
