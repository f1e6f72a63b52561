#include "run_hooks.h"

#include <cmath>
#include <cstdio>

namespace vvc::apps {

RunHooks::RunHooks(bool quiet, std::string label, std::int64_t total_steps, std::int64_t plain_every)
    : quiet_(quiet), label_(std::move(label)), total_steps_(total_steps), plain_every_(plain_every) {}

RunHooks::~RunHooks() = default;

void RunHooks::OnCacheProgress(const std::string& label, int done, int total) {
  if (quiet_) return;
  if (!cache_bar_) cache_bar_ = std::make_unique<Progress>(total, label, total / 10 + 1);
  cache_bar_->Update(done, "");
}

void RunHooks::OnCacheDone(const std::string& /*label*/) {
  if (cache_bar_) cache_bar_->Finish("");
  cache_bar_.reset();
}

void RunHooks::OnWarning(const std::string& line) {
  if (!quiet_) std::fprintf(stderr, "note: %s\n", line.c_str());
}

std::vector<std::string> RunHooks::OnStart(experiment::RunDirectory& dir, bool resumed, std::int64_t days,
                                           std::int64_t updates) {
  std::vector<std::string> repairs;
  if (resumed) {
    // tb/: what a session that died wrote after its last checkpoint comes again.
    repairs = DropEvents(
        dir.dir(),
        [&](const std::string& tag, std::int64_t step) {
          return tag.rfind("day/", 0) == 0 ? step < days : step <= updates;
        },
        [&dir](const std::string& relative) { return dir.Owns(relative); });
  }
  dir.ClaimDir("tb");
  tb_ = std::make_unique<TensorBoardWriter>(
      dir.dir(), [&dir](const std::string& relative) { return dir.Claim(relative); });
  if (!quiet_) bar_ = std::make_unique<Progress>(total_steps_, label_, plain_every_);
  for (const std::string& r : repairs) OnNote("note: " + r);
  return repairs;
}

void RunHooks::OnRound(const agents::TrainingRound& round, const agents::TrainingCounters& counters,
                       const std::vector<experiment::Day>& days) {
  if (!round.updates.empty()) {  // the round's means (as the metrics.csv rows), step = updates so far
    double critic = 0, actor = 0, alpha = 0;
    int critic_n = 0, actor_n = 0, alpha_n = 0;
    for (const auto& u : round.updates) {
      if (std::isfinite(u.critic_loss)) critic += u.critic_loss, ++critic_n;
      if (u.actor_updated && std::isfinite(u.actor_loss)) actor += u.actor_loss, ++actor_n;
      if (std::isfinite(u.alpha)) alpha += u.alpha, ++alpha_n;
    }
    const double now = UnixSeconds();
    if (critic_n) tb_->Add("update/critic_loss", counters.updates, critic / critic_n, now);
    if (actor_n) tb_->Add("update/actor_loss", counters.updates, actor / actor_n, now);
    if (alpha_n) tb_->Add("update/alpha", counters.updates, alpha / alpha_n, now);
  }
  if (bar_ && round.failure.empty()) {
    char extra[96] = "";
    if (!days.empty())
      std::snprintf(extra, sizeof(extra), "day %d test reward %.3f", days.back().day,
                    days.back().test_reward);
    bar_->Update(counters.steps, extra);
  }
}

// tb/: each days.csv column but `day` (the step) as `day/<column>`; empty
// cells (non-finite values) are left out, as in the CSV.
void RunHooks::OnDay(const experiment::Day& d) {
  const double now = UnixSeconds();
  for (const auto& [name, field] : experiment::DayColumns()) {
    if (std::isfinite(d.*field)) tb_->Add(std::string("day/") + name, d.day, d.*field, now);
  }
  tb_->Add("day/pf_failures", d.day, d.pf_failures, now);
  for (const auto& [name, field] : experiment::LocalBaselineDayColumns()) {  // NaN without them
    if (std::isfinite(d.*field)) tb_->Add(std::string("day/") + name, d.day, d.*field, now);
  }
  for (const auto& [name, field] : experiment::SafetyDayColumns()) {  // NaN without the layer
    if (std::isfinite(d.*field)) tb_->Add(std::string("day/") + name, d.day, d.*field, now);
  }
  if (std::isfinite(d.safety_ms)) tb_->Add("day/safety_ms", d.day, d.safety_ms, now);
  tb_->Flush();
}

void RunHooks::OnFlush() {
  if (tb_) tb_->Flush();
}

void RunHooks::OnEnd(const experiment::ExperimentSummary& s, const std::string& results_table) {
  if (tb_) tb_->Flush();
  if (bar_) bar_->Finish(s.status == experiment::ExperimentStatus::kStopped ? "interrupted" : "");
  if (s.status == experiment::ExperimentStatus::kFailed)
    std::fprintf(stderr, "\nerror: %s\n", s.message.c_str());
  if (!quiet_ && !results_table.empty()) std::printf("%s", results_table.c_str());
}

void RunHooks::OnNote(const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); }

void CacheProgress::OnCacheProgress(const std::string& label, int done, int total) {
  if (quiet_) return;
  if (!bar_) bar_ = std::make_unique<Progress>(total, label, total / 10 + 1);
  bar_->Update(done, "");
}

void CacheProgress::OnCacheDone(const std::string& /*label*/) {
  if (bar_) bar_->Finish("");
  bar_.reset();
}

void CacheProgress::OnWarning(const std::string& line) {
  if (!quiet_) std::fprintf(stderr, "note: %s\n", line.c_str());
}

}  // namespace vvc::apps
