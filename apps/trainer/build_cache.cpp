#include "build_cache.h"

#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "progress.h"
#include "vvc/core/error.h"
#include "vvc/experiment/build.h"
#include "vvc/opf/reference_worker.h"

namespace vvc::apps {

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
    opf::ReferenceActions cached;
    std::string note;
    const bool have = cluster.Broadcast(
        lead && opf::LoadCachedReferenceActions(plan.network, plan.scenario, options, &cached, &note));
    if (have) {
      if (lead) std::printf("%s: already built, %s\n", label.c_str(), path.c_str());
      continue;
    }
    const opf::SolvedSteps mine =
        opf::ComputeReferencePart(plan.network, plan.scenario, options, cluster.rank(), cluster.size());
    if (!lead) {
      cluster.SendBytes(0, opf::SerializeReferencePart(mine, key));
      continue;
    }
    std::vector<opf::SolvedSteps> parts = {mine};
    for (int r = 1; r < cluster.size(); ++r) {
      std::uint64_t tag = 0;
      parts.push_back(
          opf::ParseReferencePart(cluster.ReceiveBytes(r), "part of rank " + std::to_string(r), &tag));
      if (tag != key) throw core::IoError("the part of rank " + std::to_string(r) + " is of another cache");
    }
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
