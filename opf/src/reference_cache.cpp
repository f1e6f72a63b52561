#include "vvc/opf/reference_cache.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "reference_internal.h"
#include "vvc/core/atomic_file.h"
#include "vvc/core/binary_record.h"
#include "vvc/core/error.h"
#include "vvc/core/owned_files.h"
#include "vvc/opf/records.h"

namespace vvc::opf {
namespace {

void CheckScenario(const grid::Network& net, const grid::Scenario& s) {
  int ibers = 0;
  for (const grid::Device& d : net.devices) ibers += d.kind == grid::DeviceKind::kIber ? 1 : 0;
  auto fail = [&](const std::string& what) {
    throw core::InputError("reference actions for network '" + net.name + "': scenario " + what);
  };
  if (s.num_steps < 1) fail("has no steps");
  if (s.num_buses != net.BusCount()) {
    fail("has " + std::to_string(s.num_buses) + " load columns for " + std::to_string(net.BusCount()) +
         " buses");
  }
  if (s.num_ibers != ibers) {
    fail("has " + std::to_string(s.num_ibers) + " IB-ER columns for " + std::to_string(ibers) + " IB-ERs");
  }
  if (s.load_multiplier.size() != static_cast<size_t>(s.num_steps) * s.num_buses ||
      s.iber_p_mw.size() != static_cast<size_t>(s.num_steps) * s.num_ibers) {
    fail("arrays do not have num_steps x columns entries");
  }
}

// The solver's share of the options (one mapping, used to validate too).
ReferenceSolverOptions SolverOptions(const ReferenceCacheOptions& o, std::uint64_t key) {
  ReferenceSolverOptions s;
  s.opf = o.opf;
  s.block_steps = o.block_steps;
  s.jobs = o.jobs;
  s.worker_executable = o.worker_executable;
  s.scratch_dir = o.cache_dir;
  s.tag = key;
  s.progress = o.progress;
  return s;
}

}  // namespace

double DefaultRxScale(const std::string& name) {
  if (name == "ieee33" || name == "case33bw" || name == "ieee69" || name == "case69") return 1.5;
  if (name == "ieee118" || name == "case118zh") return 1.3;
  // The three-phase built-ins (vvc's choice: the paper's factor for its smaller feeders).
  if (name == "ieee13" || name == "ieee34" || name == "ieee37" || name == "ieee123") return 1.5;
  throw core::InputError("no default reference-model R/X factor for feeder '" + name +
                         "' (known: ieee33, ieee69, ieee118, ieee13, ieee34, ieee37, ieee123); give rx_scale "
                         "explicitly");
}

std::string DefaultReferenceCacheDir() {
  const char* xdg = std::getenv("XDG_CACHE_HOME");
  if (xdg != nullptr && *xdg != '\0') return std::string(xdg) + "/vvc/refcache";
  const char* home = std::getenv("HOME");
  if (home != nullptr && *home != '\0') return std::string(home) + "/.cache/vvc/refcache";
  return "/tmp/vvc-refcache";
}

void ReferenceCacheOptions::Validate() const {
  model.Validate();
  SolverOptions(*this, 0).Validate();
}

std::uint64_t ReferenceCacheKey(const grid::Network& net, const grid::Scenario& s,
                                const ReferenceCacheOptions& options) {
  core::RecordWriter w;
  w.Bytes("vvc reference actions");
  w.U32(internal::kFormatVersion);
  w.Bytes(internal::kAlgorithmTag);
  WriteNetwork(w, net);
  if (net.IsThreePhase()) {
    w.Bytes(internal::kThreePhaseAlgorithmTag);
    WriteThreePhaseFeeder(w, *net.three_phase);
  }
  w.F64(options.model.rx_scale);
  WriteOpfOptions(w, options.opf);
  w.I64(options.block_steps);
  WriteScenario(w, s);
  if (s.HasTopology()) {
    w.Bytes("topology");
    WriteScenarioTopology(w, s);
  }
  if (!options.model.IsUniformOnly()) {
    w.Bytes("model error");
    const grid::Network model = grid::ApplyModelError(net, options.model);
    WriteNetwork(w, model);
    if (model.IsThreePhase()) WriteThreePhaseFeeder(w, *model.three_phase);
  }
  return internal::Fnv1a(w.bytes());
}

std::string ReferenceCacheLockPath(const std::string& cache_dir, std::uint64_t key) {
  const std::string path = ReferenceCachePath(cache_dir, key);
  return path.substr(0, path.size() - std::string(".refcache").size()) + ".lock";
}

ReferenceCacheLock::ReferenceCacheLock(const std::string& cache_dir, std::uint64_t key) {
  const std::string path = ReferenceCacheLockPath(cache_dir, key);
  fd_ = core::OpenForWriting(path, O_RDWR | O_CREAT);
  while (::flock(fd_, LOCK_EX) != 0) {
    if (errno == EINTR) continue;
    const std::string reason = std::strerror(errno);
    ::close(fd_);
    throw core::IoError("cannot lock " + path + ": " + reason);
  }
}

ReferenceCacheLock::~ReferenceCacheLock() { ::close(fd_); }

std::string ReferenceCachePath(const std::string& cache_dir, std::uint64_t key) {
  char name[32];
  std::snprintf(name, sizeof name, "%016llx", static_cast<unsigned long long>(key));
  return cache_dir + "/" + name + ".refcache";
}

namespace {

// The cut of the steps into `parts` runs of whole blocks: part p's [first, end).
std::pair<int, int> PartSteps(int total, int block_steps, int part, int parts) {
  const long long blocks = (total + block_steps - 1) / block_steps;
  const long long first = blocks * part / parts * block_steps;
  const long long end = std::min<long long>(blocks * (part + 1) / parts * block_steps, total);
  return {static_cast<int>(first), static_cast<int>(std::max(first, end))};
}

}  // namespace

SolvedSteps ComputeReferencePart(const grid::Network& network, const grid::Scenario& scenario,
                                 const ReferenceCacheOptions& options, int part, int parts) {
  options.Validate();
  if (parts < 1 || part < 0 || part >= parts) {
    throw core::InputError("reference actions: part " + std::to_string(part) + " of " +
                           std::to_string(parts));
  }
  // (a three-phase view is checked by its formulation, opf/multiphase_opf.h)
  if (!network.IsThreePhase())
    grid::ValidateNetwork(network, "reference actions network '" + network.name + "'");
  CheckScenario(network, scenario);
  const auto [first, end] = PartSteps(scenario.num_steps, options.block_steps, part, parts);
  SolvedSteps solved;
  solved.num_devices = network.DeviceCount();
  solved.first_step = first;
  if (end > first) {
    const grid::Network model = grid::ApplyModelError(network, options.model);
    // `first` starts a block, so the slice's blocks are the scenario's.
    solved = SolveReferenceSteps(model, internal::SliceScenario(scenario, first, end - first),
                                 SolverOptions(options, ReferenceCacheKey(network, scenario, options)));
    solved.first_step = first;
  }
  return solved;
}

ReferenceActions AssembleReferenceActions(const grid::Network& network, const grid::Scenario& scenario,
                                          const ReferenceCacheOptions& options,
                                          const std::vector<SolvedSteps>& parts) {
  ReferenceActions a;
  a.num_steps = scenario.num_steps;
  a.num_devices = network.DeviceCount();
  a.key = ReferenceCacheKey(network, scenario, options);
  for (const SolvedSteps& p : parts) {
    if (p.first_step != static_cast<int>(a.status.size()) || p.num_devices != a.num_devices ||
        p.status.size() != static_cast<size_t>(p.num_steps) ||
        p.q_mvar.size() != static_cast<size_t>(p.num_steps) * a.num_devices) {
      throw core::InputError("reference actions: a part (steps from " + std::to_string(p.first_step) +
                             ") does not continue the parts before it");
    }
    a.q_mvar.insert(a.q_mvar.end(), p.q_mvar.begin(), p.q_mvar.end());
    a.status.insert(a.status.end(), p.status.begin(), p.status.end());
  }
  if (a.status.size() != static_cast<size_t>(a.num_steps)) {
    throw core::InputError("reference actions: the parts cover " + std::to_string(a.status.size()) +
                           " steps, the scenario has " + std::to_string(a.num_steps));
  }
  // Fallbacks, in step order.
  std::vector<double> last_good;
  for (int t = 0; t < a.num_steps; ++t) {
    double* q = a.q_mvar.data() + static_cast<size_t>(t) * a.num_devices;
    if (a.status[t] == OpfStatus::kOptimal) {
      last_good.assign(q, q + a.num_devices);
      continue;
    }
    ++a.failed_steps;
    for (int d = 0; d < a.num_devices; ++d) {
      const grid::Device& dev = network.devices[d];
      q[d] = last_good.empty() ? std::clamp(0.0, dev.q_min_mvar, dev.q_max_mvar) : last_good[d];
    }
  }
  a.cache_note = "computed";
  return a;
}

ReferenceActions ComputeReferenceActions(const grid::Network& network, const grid::Scenario& scenario,
                                         const ReferenceCacheOptions& options) {
  return AssembleReferenceActions(network, scenario, options,
                                  {ComputeReferencePart(network, scenario, options, 0, 1)});
}

bool LoadCachedReferenceActions(const grid::Network& network, const grid::Scenario& scenario,
                                const ReferenceCacheOptions& options, ReferenceActions* out,
                                std::string* note) {
  if (options.cache_dir.empty()) {
    throw core::InputError("reference cache options: cache_dir must be given to use the disk cache");
  }
  CheckScenario(network, scenario);
  const std::uint64_t key = ReferenceCacheKey(network, scenario, options);
  const std::string path = ReferenceCachePath(options.cache_dir, key);
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    *note = "no cache file";
    return false;
  }
  try {
    const std::string bytes = core::ReadFile(path);
    std::string reason;
    if (ParseReferenceActions(bytes, key, scenario.num_steps, network.DeviceCount(), out, &reason)) {
      out->loaded_from_disk = true;
      out->cache_note = "loaded " + path;
      return true;
    }
    *note = "invalid cache file (" + reason + ")";
  } catch (const core::IoError& e) {
    *note = std::string("unreadable cache file (") + e.what() + ")";
  }
  return false;
}

void WriteCachedReferenceActions(const ReferenceCacheOptions& options, const ReferenceActions& actions) {
  std::error_code ec;
  std::filesystem::create_directories(options.cache_dir, ec);
  if (ec) throw core::IoError("cannot create cache directory " + options.cache_dir + ": " + ec.message());
  core::WriteFileAtomically(ReferenceCachePath(options.cache_dir, actions.key),
                            SerializeReferenceActions(actions));
}

ReferenceActions LoadOrComputeReferenceActions(const grid::Network& network, const grid::Scenario& scenario,
                                               const ReferenceCacheOptions& options) {
  if (options.cache_dir.empty()) {
    throw core::InputError("reference cache options: cache_dir must be given to use the disk cache");
  }
  options.Validate();
  CheckScenario(network, scenario);
  const std::uint64_t key = ReferenceCacheKey(network, scenario, options);
  const std::string path = ReferenceCachePath(options.cache_dir, key);
  std::error_code ec;
  std::filesystem::create_directories(options.cache_dir, ec);
  if (ec) throw core::IoError("cannot create cache directory " + options.cache_dir + ": " + ec.message());
  // Runs that start together (a sweep) wait here for the first one's build.
  const ReferenceCacheLock lock(options.cache_dir, key);
  ReferenceActions cached;
  std::string note;
  if (LoadCachedReferenceActions(network, scenario, options, &cached, &note)) {
    if (options.progress) options.progress(cached.num_steps, cached.num_steps);
    return cached;
  }
  ReferenceActions a = ComputeReferenceActions(network, scenario, options);
  WriteCachedReferenceActions(options, a);
  a.cache_note = note + ": computed and wrote " + path;
  return a;
}

}  // namespace vvc::opf
