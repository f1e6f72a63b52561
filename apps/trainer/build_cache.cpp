#include "build_cache.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "progress.h"
#include "vvc/core/error.h"
#include "vvc/experiment/build.h"
#include "vvc/opf/reference_worker.h"

namespace vvc::apps {
namespace {

// The first byte of a rank's message to rank 0: its part, or its error.
const std::string kPart = "P", kError = "E";

}  // namespace

int BuildCaches(const TrainerConfig& config, Cluster& cluster, bool quiet) {
  const experiment::CachePlan plan = experiment::PlanCaches(config.experiment);
  const bool lead = cluster.rank() == 0;
  if (plan.caches.empty() && lead) std::printf("this configuration reads no reference-action cache\n");
  for (const experiment::PlannedCache& planned : plan.caches) {
    const std::string& label = planned.label;
    opf::ReferenceCacheOptions options = planned.options;
    const std::uint64_t key = planned.key;
    const std::string path = opf::ReferenceCachePath(options.cache_dir, key);
    const auto t0 = std::chrono::steady_clock::now();
    auto seconds = [&t0] {
      return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    };
    std::unique_ptr<Progress> bar;
    if (lead && !quiet) {
      bar = std::make_unique<Progress>(plan.scenario.num_steps, label, plan.scenario.num_steps / 10 + 1);
      options.progress = [&bar, &cluster](int done, int /*total*/) {
        bar->Update(done * cluster.size(), cluster.size() > 1 ? "(rank 0's share x ranks)" : "");
      };
    }
    if (!cluster.uses_mpi()) {
      const opf::ReferenceActions a =
          opf::LoadOrComputeReferenceActions(plan.network, plan.scenario, options);
      if (bar) bar->Finish("");
      std::printf("%s: %s (%.1f s)\n", label.c_str(), a.cache_note.c_str(), seconds());
      continue;
    }
    // Rank 0 holds the cache's lock through the build, as a local build does
    // (a run starting meanwhile waits for the file; the lock file is the same).
    std::optional<opf::ReferenceCacheLock> lock;
    if (lead) {
      std::error_code ec;
      std::filesystem::create_directories(options.cache_dir, ec);
      lock.emplace(options.cache_dir, key);
    }
    opf::ReferenceActions cached;
    std::string note;
    const bool have = cluster.Broadcast(
        lead && opf::LoadCachedReferenceActions(plan.network, plan.scenario, options, &cached, &note));
    if (have) {
      if (lead) std::printf("%s: already built, %s\n", label.c_str(), path.c_str());
      continue;
    }
    // Every rank makes the directory (its workers' job files go there): a
    // rank must not wait for rank 0 to have made it (rank 1 once failed,
    // "cannot write <dir>/vvc-ref-...-0.job", on every new directory).
    std::string error;
    std::optional<opf::SolvedSteps> mine;
    try {
      std::error_code ec;
      std::filesystem::create_directories(options.cache_dir, ec);
      if (ec) throw core::IoError("cannot create cache directory " + options.cache_dir + ": " + ec.message());
      mine = opf::ComputeReferencePart(plan.network, plan.scenario, options, cluster.rank(), cluster.size());
    } catch (const std::exception& e) {
      error = e.what();
    }
    // Each rank's part, or its error, goes to rank 0, which tells every rank
    // whether the build holds; a failure is reported by rank 0 with every
    // failed rank's message, and every rank exits non-zero.
    std::vector<std::string> errors;
    std::vector<opf::SolvedSteps> parts;
    if (!lead) {
      cluster.SendBytes(0, error.empty() ? kPart + opf::SerializeReferencePart(*mine, key) : kError + error);
    } else {
      if (!error.empty()) errors.push_back("rank 0: " + error);
      if (mine) parts.push_back(*mine);
      for (int r = 1; r < cluster.size(); ++r) {
        const std::string bytes = cluster.ReceiveBytes(r);
        const std::string who = "rank " + std::to_string(r);
        if (bytes.rfind(kError, 0) == 0) {
          errors.push_back(who + ": " + bytes.substr(kError.size()));
          continue;
        }
        try {
          std::uint64_t tag = 0;
          parts.push_back(opf::ParseReferencePart(bytes.substr(kPart.size()), "part of " + who, &tag));
          if (tag != key) throw core::IoError("the part of " + who + " is of another cache");
        } catch (const std::exception& e) {
          errors.push_back(who + ": " + e.what());
        }
      }
    }
    if (!cluster.Broadcast(lead && errors.empty())) {
      std::string what = label + ": the build failed";
      for (const std::string& e : errors) what += "\n  " + e;
      throw BuildFailed(lead ? what : label + ": the build failed (rank 0 reports why)");
    }
    if (!lead) continue;
    const opf::ReferenceActions a =
        opf::AssembleReferenceActions(plan.network, plan.scenario, options, parts);
    opf::WriteCachedReferenceActions(options, a);
    if (bar) bar->Finish("");
    std::printf("%s: %s (%d ranks, %.1f s, %d failed steps): wrote %s\n", label.c_str(), note.c_str(),
                cluster.size(), seconds(), a.failed_steps, path.c_str());
  }
  cluster.Barrier();
  return 0;
}

}  // namespace vvc::apps
