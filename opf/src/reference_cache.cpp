#include "vvc/opf/reference_cache.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <sstream>

#include "vvc/core/atomic_file.h"
#include "vvc/core/error.h"
#include "vvc/opf/ipopt_solver.h"

namespace vvc::opf {
namespace {

constexpr char kMagic[8] = {'V', 'V', 'C', 'R', 'E', 'F', 'C', '1'};
constexpr char kPartMagic[8] = {'V', 'V', 'C', 'R', 'E', 'F', 'P', '1'};
constexpr std::uint32_t kFormatVersion = 1;
// Bump when the solver's algorithm changes the actions it returns, so that
// older caches are recomputed.
constexpr char kAlgorithmTag[] = "loss-min-opf polar ipopt-3.11 warm-v1";

std::uint64_t Fnv1a(std::string_view bytes) {
  std::uint64_t h = 14695981039346656037ull;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

// Little-endian byte writer/reader.
class Writer {
 public:
  void Bytes(const void* p, size_t n) { out_.append(static_cast<const char*>(p), n); }
  void U8(std::uint8_t v) { out_.push_back(static_cast<char>(v)); }
  void U32(std::uint32_t v) {
    for (int k = 0; k < 4; ++k) U8(static_cast<std::uint8_t>(v >> (8 * k)));
  }
  void U64(std::uint64_t v) {
    for (int k = 0; k < 8; ++k) U8(static_cast<std::uint8_t>(v >> (8 * k)));
  }
  void I64(std::int64_t v) { U64(static_cast<std::uint64_t>(v)); }
  void F64(double v) {
    std::uint64_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    U64(bits);
  }
  void Str(std::string_view s) {
    U64(s.size());
    out_.append(s.data(), s.size());
  }
  std::string& str() { return out_; }

 private:
  std::string out_;
};

class Reader {
 public:
  explicit Reader(std::string_view in) : in_(in) {}
  bool Bytes(void* p, size_t n) {
    if (in_.size() - pos_ < n) return false;
    std::memcpy(p, in_.data() + pos_, n);
    pos_ += n;
    return true;
  }
  bool U8(std::uint8_t& v) { return Bytes(&v, 1); }
  bool U32(std::uint32_t& v) {
    unsigned char b[4];
    if (!Bytes(b, 4)) return false;
    v = 0;
    for (int k = 3; k >= 0; --k) v = (v << 8) | b[k];
    return true;
  }
  bool U64(std::uint64_t& v) {
    unsigned char b[8];
    if (!Bytes(b, 8)) return false;
    v = 0;
    for (int k = 7; k >= 0; --k) v = (v << 8) | b[k];
    return true;
  }
  bool F64(double& v) {
    std::uint64_t bits;
    if (!U64(bits)) return false;
    std::memcpy(&v, &bits, sizeof v);
    return true;
  }
  size_t pos() const { return pos_; }

 private:
  std::string_view in_;
  size_t pos_ = 0;
};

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

// Raw solver output of steps [first, first + count).
struct Chunk {
  int first = 0;
  int count = 0;
  int num_devices = 0;
  std::vector<double> q_mvar;
  std::vector<OpfStatus> status;
};

Chunk SolveSteps(const grid::Network& model, const grid::Scenario& scenario, const OpfOptions& options,
                 int first, int count, const std::function<void(int)>& step_done) {
  Chunk c;
  c.first = first;
  c.count = count;
  c.num_devices = model.DeviceCount();
  c.q_mvar.assign(static_cast<size_t>(count) * c.num_devices, 0.0);
  c.status.assign(count, OpfStatus::kFailed);
  OpfSolver solver(options);
  grid::Network step = model;
  for (int j = 0; j < count; ++j) {
    grid::ApplyScenarioStep(model, scenario, first + j, step);
    const OpfSummary& s = solver.Solve(step);
    c.status[j] = s.status;
    for (int d = 0; d < c.num_devices; ++d)
      c.q_mvar[static_cast<size_t>(j) * c.num_devices + d] = s.q_mvar[d];
    if (step_done) step_done(j + 1);
  }
  return c;
}

std::string SerializeChunk(const Chunk& c, std::uint64_t key) {
  Writer w;
  w.Bytes(kPartMagic, sizeof kPartMagic);
  w.U32(kFormatVersion);
  w.U32(0);
  w.U64(key);
  w.U64(c.first);
  w.U64(c.count);
  w.U64(c.num_devices);
  for (double q : c.q_mvar) w.F64(q);
  for (OpfStatus s : c.status) w.U8(static_cast<std::uint8_t>(s));
  const std::uint64_t sum = Fnv1a(w.str());
  w.U64(sum);
  return std::move(w.str());
}

bool ParseChunk(std::string_view bytes, std::uint64_t key, const Chunk& expect, Chunk* out) {
  if (bytes.size() < 8 + 8) return false;
  const std::uint64_t body = bytes.size() - 8;
  Reader tail(bytes.substr(body));
  std::uint64_t sum;
  if (!tail.U64(sum) || sum != Fnv1a(bytes.substr(0, body))) return false;
  Reader r(bytes);
  char magic[8];
  std::uint32_t version, zero;
  std::uint64_t k, first, count, devices;
  if (!r.Bytes(magic, 8) || std::memcmp(magic, kPartMagic, 8) != 0 || !r.U32(version) || !r.U32(zero) ||
      !r.U64(k) || !r.U64(first) || !r.U64(count) || !r.U64(devices)) {
    return false;
  }
  if (version != kFormatVersion || k != key || first != static_cast<std::uint64_t>(expect.first) ||
      count != static_cast<std::uint64_t>(expect.count) ||
      devices != static_cast<std::uint64_t>(expect.num_devices)) {
    return false;
  }
  if (body != r.pos() + count * devices * 8 + count) return false;
  *out = expect;
  out->q_mvar.resize(count * devices);
  out->status.resize(count);
  for (double& q : out->q_mvar) r.F64(q);
  for (OpfStatus& s : out->status) {
    std::uint8_t v = 0;
    r.U8(v);
    if (v > static_cast<std::uint8_t>(OpfStatus::kFailed)) return false;
    s = static_cast<OpfStatus>(v);
  }
  return true;
}

std::string PartDirectory(const ReferenceCacheOptions& options) {
  if (!options.cache_dir.empty()) return options.cache_dir;
  return std::filesystem::temp_directory_path().string();
}

// Forks one worker per chunk; returns the chunks in step order.
std::vector<Chunk> SolveInWorkers(const grid::Network& model, const grid::Scenario& scenario,
                                  const ReferenceCacheOptions& options, std::uint64_t key, int jobs) {
  const int total = scenario.num_steps;
  const std::string dir = PartDirectory(options);
  struct Worker {
    Chunk expect;
    pid_t pid = -1;
    int fd = -1;  // read end of the progress pipe
    int done = 0;
    std::string part;
  };
  std::vector<Worker> workers(jobs);
  for (int j = 0; j < jobs; ++j) {
    const int first = static_cast<int>(static_cast<long long>(total) * j / jobs);
    const int last = static_cast<int>(static_cast<long long>(total) * (j + 1) / jobs);
    workers[j].expect.first = first;
    workers[j].expect.count = last - first;
    workers[j].expect.num_devices = model.DeviceCount();
    workers[j].part = dir + "/vvc-refpart-" + std::to_string(::getpid()) + "-" + std::to_string(key) + "-" +
                      std::to_string(j) + ".bin";
  }
  auto kill_all = [&]() {
    for (Worker& w : workers) {
      if (w.fd >= 0) ::close(w.fd);
      w.fd = -1;
      if (w.pid > 0) {
        ::kill(w.pid, SIGKILL);
        ::waitpid(w.pid, nullptr, 0);
        w.pid = -1;
      }
      std::error_code ec;
      std::filesystem::remove(w.part, ec);
    }
  };
  std::fflush(nullptr);  // so no buffered output is written twice
  for (int j = 0; j < jobs; ++j) {
    int fds[2];
    if (::pipe(fds) != 0) {
      kill_all();
      throw core::IoError(std::string("reference actions: cannot create a pipe: ") + std::strerror(errno));
    }
    const pid_t pid = ::fork();
    if (pid < 0) {
      ::close(fds[0]);
      ::close(fds[1]);
      kill_all();
      throw core::IoError(std::string("reference actions: cannot fork a worker: ") + std::strerror(errno));
    }
    if (pid == 0) {
      // Worker: solve the chunk, report each step, write the part, and leave
      // without running the parent's exit handlers.
      ::close(fds[0]);
      for (int i = 0; i < j; ++i) ::close(workers[i].fd);
      int code = 0;
      try {
        const int out = fds[1];
        const Chunk c = SolveSteps(model, scenario, options.opf, workers[j].expect.first,
                                   workers[j].expect.count, [out](int done) {
                                     const std::int32_t v = done;
                                     ssize_t n;
                                     do {
                                       n = ::write(out, &v, sizeof v);
                                     } while (n < 0 && errno == EINTR);
                                   });
        core::WriteFileAtomically(workers[j].part, SerializeChunk(c, key));
      } catch (const std::exception& e) {
        std::fprintf(stderr, "reference actions worker %d: %s\n", j, e.what());
        code = 1;
      } catch (...) {
        code = 1;
      }
      ::close(fds[1]);
      ::_exit(code);
    }
    ::close(fds[1]);
    workers[j].pid = pid;
    workers[j].fd = fds[0];
  }

  // Progress until every pipe is closed.
  try {
    int open = jobs;
    std::vector<pollfd> pfds(jobs);
    std::vector<std::string> pending(jobs);
    while (open > 0) {
      for (int j = 0; j < jobs; ++j) pfds[j] = {workers[j].fd, POLLIN, 0};
      if (::poll(pfds.data(), pfds.size(), -1) < 0) {
        if (errno == EINTR) continue;
        throw core::IoError(std::string("reference actions: poll failed: ") + std::strerror(errno));
      }
      bool advanced = false;
      for (int j = 0; j < jobs; ++j) {
        if (workers[j].fd < 0 || (pfds[j].revents & (POLLIN | POLLHUP | POLLERR)) == 0) continue;
        char buffer[4096];
        const ssize_t n = ::read(workers[j].fd, buffer, sizeof buffer);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) {
          ::close(workers[j].fd);
          workers[j].fd = -1;
          --open;
          continue;
        }
        pending[j].append(buffer, static_cast<size_t>(n));
        while (pending[j].size() >= sizeof(std::int32_t)) {
          std::int32_t v;
          std::memcpy(&v, pending[j].data(), sizeof v);
          pending[j].erase(0, sizeof v);
          workers[j].done = v;
          advanced = true;
        }
      }
      if (advanced && options.progress) {
        int done = 0;
        for (const Worker& w : workers) done += w.done;
        options.progress(done, total);
      }
    }
  } catch (...) {
    kill_all();
    throw;
  }

  std::vector<Chunk> chunks(jobs);
  std::string error;
  for (int j = 0; j < jobs; ++j) {
    Worker& w = workers[j];
    int status = 0;
    pid_t r;
    do {
      r = ::waitpid(w.pid, &status, 0);
    } while (r < 0 && errno == EINTR);
    w.pid = -1;
    const std::string range = "steps " + std::to_string(w.expect.first) + ".." +
                              std::to_string(w.expect.first + w.expect.count - 1);
    if (r < 0 || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
      if (error.empty()) {
        error = "reference actions: worker " + std::to_string(j) + " (" + range + ") " +
                (r >= 0 && WIFSIGNALED(status)
                     ? "was killed by signal " + std::to_string(WTERMSIG(status))
                     : "failed (exit status " + std::to_string(r >= 0 ? WEXITSTATUS(status) : -1) +
                           "; its message is on stderr)");
      }
      continue;
    }
    std::string bytes;
    try {
      bytes = core::ReadFile(w.part);
    } catch (const core::IoError& e) {
      if (error.empty())
        error = "reference actions: worker " + std::to_string(j) + " left no part: " + e.what();
      continue;
    }
    if (!ParseChunk(bytes, key, w.expect, &chunks[j]) && error.empty()) {
      error = "reference actions: part file of worker " + std::to_string(j) + " (" + range + ") is corrupt";
    }
  }
  kill_all();  // only removes the part files now
  if (!error.empty()) throw core::IoError(error);
  return chunks;
}

}  // namespace

double DefaultRxScale(const std::string& name) {
  if (name == "ieee33" || name == "case33bw" || name == "ieee69" || name == "case69") return 1.5;
  if (name == "ieee118" || name == "case118zh") return 1.3;
  throw core::InputError("no default reference-model R/X factor for feeder '" + name +
                         "' (known: ieee33, ieee69, ieee118); give rx_scale explicitly");
}

void ReferenceCacheOptions::Validate() const {
  if (!(rx_scale > 0.0) || !std::isfinite(rx_scale)) {
    throw core::InputError("reference cache options: rx_scale must be a positive number, got " +
                           std::to_string(rx_scale));
  }
  if (jobs < 1)
    throw core::InputError("reference cache options: jobs must be >= 1, got " + std::to_string(jobs));
  opf.Validate();
}

std::uint64_t ReferenceCacheKey(const grid::Network& net, const grid::Scenario& s,
                                const ReferenceCacheOptions& options) {
  Writer w;
  w.Str("vvc reference actions");
  w.U32(kFormatVersion);
  w.Str(kAlgorithmTag);
  w.F64(net.base_mva);
  w.U64(net.buses.size());
  for (const grid::Bus& b : net.buses) {
    w.I64(b.number);
    w.I64(static_cast<int>(b.type));
    for (double v :
         {b.pd_mw, b.qd_mvar, b.gs_mw, b.bs_mvar, b.vm_pu, b.va_deg, b.base_kv, b.vmax_pu, b.vmin_pu}) {
      w.F64(v);
    }
  }
  w.U64(net.branches.size());
  for (const grid::Branch& br : net.branches) {
    w.I64(br.from);
    w.I64(br.to);
    for (double v : {br.r_pu, br.x_pu, br.b_pu, br.tap, br.shift_deg}) w.F64(v);
    w.U8(br.in_service ? 1 : 0);
  }
  w.U64(net.generators.size());
  for (const grid::Generator& g : net.generators) {
    w.I64(g.bus);
    for (double v : {g.pg_mw, g.qg_mvar, g.vg_pu}) w.F64(v);
    w.U8(g.in_service ? 1 : 0);
  }
  w.U64(net.devices.size());
  for (const grid::Device& d : net.devices) {
    w.I64(static_cast<int>(d.kind));
    w.I64(d.bus);
    for (double v : {d.p_mw, d.p_max_mw, d.q_mvar, d.q_min_mvar, d.q_max_mvar}) w.F64(v);
  }
  w.F64(options.rx_scale);
  const OpfOptions& o = options.opf;
  w.I64(static_cast<int>(o.mode));
  for (double v : {o.cv, o.vmin_pu, o.vmax_pu, o.tolerance}) w.F64(v);
  w.I64(o.max_iterations);
  w.U8(o.warm_start ? 1 : 0);
  w.I64(s.num_steps);
  w.I64(s.num_buses);
  w.I64(s.num_ibers);
  w.U64(s.load_multiplier.size());
  w.Bytes(s.load_multiplier.data(), s.load_multiplier.size() * sizeof(double));
  w.U64(s.iber_p_mw.size());
  w.Bytes(s.iber_p_mw.data(), s.iber_p_mw.size() * sizeof(double));
  return Fnv1a(w.str());
}

std::string ReferenceCachePath(const std::string& cache_dir, std::uint64_t key) {
  char name[32];
  std::snprintf(name, sizeof name, "%016llx", static_cast<unsigned long long>(key));
  return cache_dir + "/" + name + ".refcache";
}

ReferenceActions ComputeReferenceActions(const grid::Network& network, const grid::Scenario& scenario,
                                         const ReferenceCacheOptions& options) {
  options.Validate();
  grid::ValidateNetwork(network, "reference actions network '" + network.name + "'");
  CheckScenario(network, scenario);
  const grid::Network model = grid::WithScaledImpedance(network, options.rx_scale);
  const std::uint64_t key = ReferenceCacheKey(network, scenario, options);
  const int total = scenario.num_steps;
  const int jobs = std::min(options.jobs, total);

  std::vector<Chunk> chunks;
  if (jobs <= 1) {
    chunks.push_back(SolveSteps(model, scenario, options.opf, 0, total, [&](int done) {
      if (options.progress) options.progress(done, total);
    }));
  } else {
    chunks = SolveInWorkers(model, scenario, options, key, jobs);
  }

  ReferenceActions a;
  a.num_steps = total;
  a.num_devices = network.DeviceCount();
  a.key = key;
  a.q_mvar.reserve(static_cast<size_t>(total) * a.num_devices);
  for (const Chunk& c : chunks) {
    a.q_mvar.insert(a.q_mvar.end(), c.q_mvar.begin(), c.q_mvar.end());
    a.status.insert(a.status.end(), c.status.begin(), c.status.end());
  }
  // Fallbacks, in step order (so they do not depend on the chunking).
  std::vector<double> last_good;
  for (int t = 0; t < total; ++t) {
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

std::string SerializeReferenceActions(const ReferenceActions& a) {
  Writer w;
  w.Bytes(kMagic, sizeof kMagic);
  w.U32(kFormatVersion);
  w.U32(0);
  w.U64(a.key);
  w.U64(a.num_steps);
  w.U64(a.num_devices);
  w.U64(a.failed_steps);
  for (double q : a.q_mvar) w.F64(q);
  for (OpfStatus s : a.status) w.U8(static_cast<std::uint8_t>(s));
  const std::uint64_t sum = Fnv1a(w.str());
  w.U64(sum);
  return std::move(w.str());
}

bool ParseReferenceActions(std::string_view bytes, std::uint64_t expected_key, int num_steps, int num_devices,
                           ReferenceActions* out, std::string* reason) {
  auto fail = [reason](const std::string& why) {
    if (reason != nullptr) *reason = why;
    return false;
  };
  constexpr size_t kHeader = 8 + 4 + 4 + 8 * 4;
  if (bytes.size() < kHeader + 8) return fail("file too short (" + std::to_string(bytes.size()) + " bytes)");
  Reader r(bytes);
  char magic[8];
  std::uint32_t version, zero;
  std::uint64_t key, steps, devices, failed;
  r.Bytes(magic, 8);
  r.U32(version);
  r.U32(zero);
  r.U64(key);
  r.U64(steps);
  r.U64(devices);
  r.U64(failed);
  if (std::memcmp(magic, kMagic, 8) != 0) return fail("not a reference-action cache (bad magic)");
  if (version != kFormatVersion)
    return fail("format version " + std::to_string(version) + " is not supported");
  if (key != expected_key) return fail("key mismatch");
  if (steps != static_cast<std::uint64_t>(num_steps) || devices != static_cast<std::uint64_t>(num_devices)) {
    return fail("dimensions " + std::to_string(steps) + "x" + std::to_string(devices) + " instead of " +
                std::to_string(num_steps) + "x" + std::to_string(num_devices));
  }
  const size_t expected_size = kHeader + steps * devices * 8 + steps + 8;
  if (bytes.size() != expected_size) {
    return fail("size " + std::to_string(bytes.size()) + " bytes instead of " +
                std::to_string(expected_size) + " (truncated or padded)");
  }
  Reader tail(bytes.substr(bytes.size() - 8));
  std::uint64_t sum;
  tail.U64(sum);
  if (sum != Fnv1a(bytes.substr(0, bytes.size() - 8))) return fail("checksum mismatch (corrupted)");
  ReferenceActions a;
  a.num_steps = num_steps;
  a.num_devices = num_devices;
  a.key = key;
  a.q_mvar.resize(steps * devices);
  a.status.resize(steps);
  for (double& q : a.q_mvar) r.F64(q);
  int counted = 0;
  for (OpfStatus& s : a.status) {
    std::uint8_t v = 0;
    r.U8(v);
    if (v > static_cast<std::uint8_t>(OpfStatus::kFailed)) return fail("invalid step status");
    s = static_cast<OpfStatus>(v);
    counted += s == OpfStatus::kOptimal ? 0 : 1;
  }
  if (static_cast<std::uint64_t>(counted) != failed)
    return fail("failed-step count does not match the statuses");
  a.failed_steps = counted;
  *out = std::move(a);
  return true;
}

// Exclusive advisory lock on <cache_dir>/<key>.lock for the life of the
// object (released by the kernel if the process dies).
class CacheLock {
 public:
  explicit CacheLock(const std::string& path) {
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw core::IoError("cannot open lock file " + path + ": " + std::strerror(errno));
    while (::flock(fd_, LOCK_EX) != 0) {
      if (errno == EINTR) continue;
      const std::string reason = std::strerror(errno);
      ::close(fd_);
      throw core::IoError("cannot lock " + path + ": " + reason);
    }
  }
  ~CacheLock() { ::close(fd_); }
  CacheLock(const CacheLock&) = delete;
  CacheLock& operator=(const CacheLock&) = delete;

 private:
  int fd_ = -1;
};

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
  const CacheLock lock(path.substr(0, path.size() - std::string(".refcache").size()) + ".lock");
  std::string note = "no cache file";
  if (std::filesystem::exists(path, ec)) {
    try {
      const std::string bytes = core::ReadFile(path);
      ReferenceActions cached;
      std::string reason;
      if (ParseReferenceActions(bytes, key, scenario.num_steps, network.DeviceCount(), &cached, &reason)) {
        cached.loaded_from_disk = true;
        cached.cache_note = "loaded " + path;
        if (options.progress) options.progress(cached.num_steps, cached.num_steps);
        return cached;
      }
      note = "invalid cache file (" + reason + ")";
    } catch (const core::IoError& e) {
      note = std::string("unreadable cache file (") + e.what() + ")";
    }
  }
  ReferenceActions a = ComputeReferenceActions(network, scenario, options);
  core::WriteFileAtomically(path, SerializeReferenceActions(a));
  a.cache_note = note + ": computed and wrote " + path;
  return a;
}

}  // namespace vvc::opf
