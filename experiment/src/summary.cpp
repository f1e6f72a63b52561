#include "vvc/experiment/summary.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "vvc/grid/scenario.h"

namespace vvc::experiment {
namespace {

double Mean(const std::vector<Day>& days, std::size_t first, double Day::*field) {
  double sum = 0;
  int n = 0;
  for (std::size_t i = first; i < days.size(); ++i) {
    if (std::isfinite(days[i].*field)) sum += days[i].*field, ++n;
  }
  return n ? sum / n : NAN;
}

}  // namespace

const std::vector<std::pair<const char*, double Day::*>>& DayColumns() {
  static const std::vector<std::pair<const char*, double Day::*>> columns = {
      {"train_reward", &Day::train_reward},
      {"test_reward", &Day::test_reward},
      {"loss_mw", &Day::loss_mw},
      {"test_loss_mw", &Day::test_loss_mw},
      {"violation_rate", &Day::violation_rate},
      {"test_violation_rate", &Day::test_violation_rate},
      {"vmin", &Day::vmin},
      {"vmax", &Day::vmax},
      {"test_vmin", &Day::test_vmin},
      {"test_vmax", &Day::test_vmax},
      {"critic_loss", &Day::critic_loss},
      {"actor_loss", &Day::actor_loss},
      {"alpha", &Day::alpha},
      {"mbo_reward", &Day::mbo_reward},
      {"mbo_loss_mw", &Day::mbo_loss_mw},
      {"mbo_violation_rate", &Day::mbo_violation_rate},
      {"wmbo_reward", &Day::wmbo_reward},
      {"wmbo_loss_mw", &Day::wmbo_loss_mw},
      {"wmbo_violation_rate", &Day::wmbo_violation_rate}};
  return columns;
}

const std::vector<std::pair<const char*, double Day::*>>& SafetyDayColumns() {
  static const std::vector<std::pair<const char*, double Day::*>> columns = {
      {"cost", &Day::cost},
      {"test_cost", &Day::test_cost},
      {"corrected_rate", &Day::corrected_rate},
      {"test_corrected_rate", &Day::test_corrected_rate},
      {"correction_mvar", &Day::correction_mvar},
      {"test_correction_mvar", &Day::test_correction_mvar},
      {"unsafe_steps", &Day::unsafe_steps},
      {"test_unsafe_steps", &Day::test_unsafe_steps},
      {"multiplier", &Day::multiplier}};
  return columns;
}

const std::vector<std::pair<const char*, double Day::*>>& LocalBaselineDayColumns() {
  static const std::vector<std::pair<const char*, double Day::*>> columns = {
      {"volt_var_reward", &Day::volt_var_reward},
      {"volt_var_loss_mw", &Day::volt_var_loss_mw},
      {"volt_var_violation_rate", &Day::volt_var_violation_rate},
      {"droop_reward", &Day::droop_reward},
      {"droop_loss_mw", &Day::droop_loss_mw},
      {"droop_violation_rate", &Day::droop_violation_rate}};
  return columns;
}

double GapClosedPercent(double reward, double wmbo, double mbo) {
  if (!std::isfinite(reward) || !std::isfinite(wmbo) || !std::isfinite(mbo)) return NAN;
  if (!(mbo - wmbo > 1e-5 * std::max(std::fabs(mbo), std::fabs(wmbo)))) return NAN;
  return 100.0 * (reward - wmbo) / (mbo - wmbo);
}

FinalMetrics MeansFrom(const std::vector<Day>& days, std::size_t first) {
  FinalMetrics m;
  m.first_day = std::min(first, days.size());
  m.days = static_cast<int>(days.size() - m.first_day);
  m.train_reward = Mean(days, first, &Day::train_reward);
  m.test_reward = Mean(days, first, &Day::test_reward);
  m.critic_loss = Mean(days, first, &Day::critic_loss);
  m.loss_mw = Mean(days, first, &Day::loss_mw);
  m.test_loss_mw = Mean(days, first, &Day::test_loss_mw);
  m.violation_rate = Mean(days, first, &Day::violation_rate);
  m.test_violation_rate = Mean(days, first, &Day::test_violation_rate);
  m.mbo_test_reward = Mean(days, first, &Day::mbo_reward);
  m.mbo_test_loss_mw = Mean(days, first, &Day::mbo_loss_mw);
  m.mbo_test_violation_rate = Mean(days, first, &Day::mbo_violation_rate);
  m.wmbo_test_reward = Mean(days, first, &Day::wmbo_reward);
  m.wmbo_test_loss_mw = Mean(days, first, &Day::wmbo_loss_mw);
  m.wmbo_test_violation_rate = Mean(days, first, &Day::wmbo_violation_rate);
  m.gap_closed_percent = GapClosedPercent(m.test_reward, m.wmbo_test_reward, m.mbo_test_reward);
  m.local_baselines = false;
  for (std::size_t i = first; i < days.size(); ++i) {
    m.local_baselines =
        m.local_baselines || std::isfinite(days[i].volt_var_reward) || std::isfinite(days[i].droop_reward);
  }
  if (m.local_baselines) {
    m.volt_var_test_reward = Mean(days, first, &Day::volt_var_reward);
    m.volt_var_test_loss_mw = Mean(days, first, &Day::volt_var_loss_mw);
    m.volt_var_test_violation_rate = Mean(days, first, &Day::volt_var_violation_rate);
    m.droop_test_reward = Mean(days, first, &Day::droop_reward);
    m.droop_test_loss_mw = Mean(days, first, &Day::droop_loss_mw);
    m.droop_test_violation_rate = Mean(days, first, &Day::droop_violation_rate);
  }
  m.safety = false;
  for (std::size_t i = first; i < days.size(); ++i) m.safety = m.safety || std::isfinite(days[i].cost);
  if (m.safety) {
    m.cost = Mean(days, first, &Day::cost);
    m.test_cost = Mean(days, first, &Day::test_cost);
    m.corrected_rate = Mean(days, first, &Day::corrected_rate);
    m.test_corrected_rate = Mean(days, first, &Day::test_corrected_rate);
    m.correction_mvar = Mean(days, first, &Day::correction_mvar);
    m.safety_ms = Mean(days, first, &Day::safety_ms);
    m.multiplier = days.empty() ? NAN : days.back().multiplier;
    m.violating_steps = m.test_violating_steps = m.unsafe_steps = m.test_unsafe_steps = 0;
    for (std::size_t i = first; i < days.size(); ++i) {
      const Day& d = days[i];
      const int steps = d.steps > 0 ? d.steps : grid::kStepsPerDay;  // days.csv holds whole days only
      m.violating_steps += std::round(d.violation_rate * steps);
      m.test_violating_steps += std::round(d.test_violation_rate * steps);
      if (std::isfinite(d.unsafe_steps)) m.unsafe_steps += d.unsafe_steps;
      if (std::isfinite(d.test_unsafe_steps)) m.test_unsafe_steps += d.test_unsafe_steps;
    }
  }
  return m;
}

FinalMetrics FinalMeans(const std::vector<Day>& days) {
  const std::size_t n = days.size();
  return MeansFrom(days, n > static_cast<std::size_t>(kFinalDays) ? n - kFinalDays : 0);
}

std::vector<std::pair<std::string, double>> ResultKeys(const FinalMetrics& m) {
  std::vector<std::pair<std::string, double>> keys = {
      {"final_train_reward", m.train_reward},
      {"final_test_reward", m.test_reward},
      {"final_critic_loss", m.critic_loss},
      {"final_loss_mw", m.loss_mw},
      {"final_test_loss_mw", m.test_loss_mw},
      {"final_violation_rate", m.violation_rate},
      {"final_test_violation_rate", m.test_violation_rate},
      {"mbo_test_reward", m.mbo_test_reward},
      {"mbo_test_loss_mw", m.mbo_test_loss_mw},
      {"mbo_test_violation_rate", m.mbo_test_violation_rate},
      {"wmbo_test_reward", m.wmbo_test_reward},
      {"wmbo_test_loss_mw", m.wmbo_test_loss_mw},
      {"wmbo_test_violation_rate", m.wmbo_test_violation_rate},
      {"gap_closed_percent", m.gap_closed_percent}};
  if (m.local_baselines) {
    keys.insert(keys.end(), {{"volt_var_test_reward", m.volt_var_test_reward},
                             {"volt_var_test_loss_mw", m.volt_var_test_loss_mw},
                             {"volt_var_test_violation_rate", m.volt_var_test_violation_rate},
                             {"droop_test_reward", m.droop_test_reward},
                             {"droop_test_loss_mw", m.droop_test_loss_mw},
                             {"droop_test_violation_rate", m.droop_test_violation_rate}});
  }
  if (!m.safety) return keys;
  keys.insert(keys.end(), {{"final_cost", m.cost},
                           {"final_test_cost", m.test_cost},
                           {"final_corrected_rate", m.corrected_rate},
                           {"final_test_corrected_rate", m.test_corrected_rate},
                           {"final_correction_mvar", m.correction_mvar},
                           {"final_safety_ms", m.safety_ms},
                           {"final_violating_steps", m.violating_steps},
                           {"final_test_violating_steps", m.test_violating_steps},
                           {"final_unsafe_steps", m.unsafe_steps},
                           {"final_test_unsafe_steps", m.test_unsafe_steps},
                           {"final_multiplier", m.multiplier}});
  return keys;
}

const char* ToString(ExperimentStatus status) {
  switch (status) {
    case ExperimentStatus::kDone:
      return "done";
    case ExperimentStatus::kStopped:
      return "interrupted";
    case ExperimentStatus::kFailed:
      return "failed";
  }
  return "?";
}

std::string ResultTable(const std::string& label, const FinalMetrics& m, const std::string& over) {
  std::string out =
      "results over " + over + " (daily sums; violation: % of steps with a bus outside the band)\n";
  char line[200];
  std::snprintf(line, sizeof(line), "  %-22s %12s %12s %10s\n", "", "reward", "loss MW", "violation");
  out += line;
  auto row = [&](const std::string& name, double reward, double loss, double violation) {
    if (!std::isfinite(reward)) return;
    std::snprintf(line, sizeof(line), "  %-22s %12.4f %12.4f %9.2f%%\n", name.c_str(), reward, loss,
                  100.0 * violation);
    out += line;
  };
  row(label, m.test_reward, m.test_loss_mw, m.test_violation_rate);
  row("WMBO (reference model)", m.wmbo_test_reward, m.wmbo_test_loss_mw, m.wmbo_test_violation_rate);
  row("MBO (accurate model)", m.mbo_test_reward, m.mbo_test_loss_mw, m.mbo_test_violation_rate);
  if (m.local_baselines) {
    row("volt-var (IEEE 1547 B)", m.volt_var_test_reward, m.volt_var_test_loss_mw,
        m.volt_var_test_violation_rate);
    row("droop", m.droop_test_reward, m.droop_test_loss_mw, m.droop_test_violation_rate);
  }
  if (std::isfinite(m.gap_closed_percent)) {
    const double gap = m.gap_closed_percent;
    std::snprintf(line, sizeof(line), "  gap closed from WMBO to MBO: %.1f%% (%s)\n", gap,
                  gap >= 100.0 ? "at or beyond the accurate model's OPF"
                  : gap > 0.0  ? "better than the reference OPF alone"
                               : "not yet better than the reference OPF alone");
    out += line;
  }
  if (m.safety && std::isfinite(m.test_corrected_rate)) {
    std::snprintf(line, sizeof(line),
                  "  safety layer: moved %.1f%% of the testing and %.1f%% of the training actions; "
                  "%g testing and %g training steps not brought into the band\n",
                  100.0 * m.test_corrected_rate, 100.0 * m.corrected_rate, m.test_unsafe_steps,
                  m.unsafe_steps);
    out += line;
  }
  return out;
}

}  // namespace vvc::experiment
