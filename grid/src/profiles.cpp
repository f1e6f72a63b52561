#include "vvc/grid/profiles.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "vvc/core/atomic_file.h"
#include "vvc/core/error.h"
#include "vvc/core/rng.h"

namespace vvc::grid {
namespace {

using core::InputError;

struct Harmonic {
  double cos_coef, sin_coef;
};

// Five-harmonic Fourier fits (mean, then (a_k, b_k) of cos/sin(2 pi k n / 96)).
constexpr double kLoadMean = 0.5646;
constexpr Harmonic kLoadHarmonics[] = {
    {-0.2125, -0.0801}, {-0.0099, -0.0719}, {0.0384, 0.0691}, {0.0504, -0.0996}, {-0.0061, 0.0134}};
constexpr double kGenMean = 0.4415;
constexpr Harmonic kGenHarmonics[] = {
    {-0.3507, -0.1274}, {0.0493, 0.0855}, {0.0175, -0.0689}, {0.0163, -0.0430}, {0.0162, 0.0130}};

std::vector<double> FourierDay(double mean, const Harmonic (&h)[5]) {
  std::vector<double> day(kStepsPerDay);
  for (int n = 0; n < kStepsPerDay; ++n) {
    double v = mean;
    for (int k = 0; k < 5; ++k) {
      const double w = 2.0 * M_PI * (k + 1) * n / kStepsPerDay;
      v += h[k].cos_coef * std::cos(w) + h[k].sin_coef * std::sin(w);
    }
    day[n] = std::max(v, 0.0);
  }
  return day;
}

int CountIbers(const Network& network) {
  int k = 0;
  for (const Device& d : network.devices) k += d.kind == DeviceKind::kIber ? 1 : 0;
  return k;
}

// Column count of an array used as a profile: (T,) and (T, 1) are one column.
int ProfileColumns(const NpyArray& a, const std::string& source, int wide, const std::string& wide_what) {
  const std::int64_t c = a.cols();
  if (c != 1 && c != wide) {
    throw InputError(source + ": profile has " + std::to_string(c) + " columns; expected 1 or " +
                     std::to_string(wide) + " (" + wide_what + ")");
  }
  return static_cast<int>(c);
}

void CheckSteps(std::int64_t rows, const std::string& source) {
  if (rows <= 0 || rows % kStepsPerDay != 0) {
    throw InputError(source + ": profile has " + std::to_string(rows) +
                     " steps, not a positive whole number of " + std::to_string(kStepsPerDay) + "-step days");
  }
  if (rows > (std::int64_t{1} << 26)) throw InputError(source + ": profile is too long");
}

void CheckProfiles(const Profiles& p, const Network& network, const std::string& source) {
  const int ibers = CountIbers(network);
  CheckSteps(p.num_steps, source);
  if (p.load_columns != 1 && p.load_columns != network.BusCount()) {
    throw InputError(source + ": load profile needs 1 or " + std::to_string(network.BusCount()) +
                     " columns, has " + std::to_string(p.load_columns));
  }
  if (p.gen_columns != 1 && p.gen_columns != ibers) {
    throw InputError(source + ": generation profile needs 1 or " + std::to_string(ibers) + " columns, has " +
                     std::to_string(p.gen_columns));
  }
  if (p.load.size() != static_cast<size_t>(p.num_steps) * p.load_columns ||
      p.gen.size() != static_cast<size_t>(p.num_steps) * p.gen_columns) {
    throw InputError(source + ": profile arrays do not match num_steps x columns");
  }
  for (size_t i = 0; i < p.load.size(); ++i) {
    if (!std::isfinite(p.load[i]) || p.load[i] < 0.0) {
      throw InputError(source + ": load multiplier at step " + std::to_string(i / p.load_columns) +
                       ", column " + std::to_string(i % p.load_columns) + " is " + std::to_string(p.load[i]) +
                       " (must be finite and >= 0)");
    }
  }
  for (size_t i = 0; i < p.gen.size(); ++i) {
    if (!std::isfinite(p.gen[i])) {
      throw InputError(source + ": generation at step " + std::to_string(i / p.gen_columns) +
                       " is not finite");
    }
  }
}

std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  std::stringstream ss(line);
  while (std::getline(ss, cell, ',')) {
    const size_t b = cell.find_first_not_of(" \t\r");
    const size_t e = cell.find_last_not_of(" \t\r");
    cells.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
  }
  if (!line.empty() && line.back() == ',') cells.push_back("");
  return cells;
}

}  // namespace

std::vector<double> BuiltinDailyLoadShape() { return FourierDay(kLoadMean, kLoadHarmonics); }
std::vector<double> BuiltinDailyGenerationShape() { return FourierDay(kGenMean, kGenHarmonics); }

Profiles BuiltinProfiles() {
  Profiles p;
  p.num_steps = kStepsPerDay;
  p.load = BuiltinDailyLoadShape();
  p.gen = BuiltinDailyGenerationShape();
  return p;
}

Profiles ProfilesFromArrays(const NpyArray& load, const std::string& load_source, const NpyArray& gen,
                            const std::string& gen_source, const Network& network) {
  CheckSteps(load.rows(), load_source);
  CheckSteps(gen.rows(), gen_source);
  if (load.rows() != gen.rows()) {
    throw InputError(load_source + " has " + std::to_string(load.rows()) + " steps but " + gen_source +
                     " has " + std::to_string(gen.rows()));
  }
  Profiles p;
  p.num_steps = static_cast<int>(load.rows());
  p.load_columns = ProfileColumns(load, load_source, network.BusCount(), "buses of '" + network.name + "'");
  p.gen_columns = ProfileColumns(gen, gen_source, CountIbers(network), "IB-ERs of '" + network.name + "'");
  p.load = load.data;
  p.gen = gen.data;
  for (size_t i = 0; i < p.load.size(); ++i) {
    if (p.load[i] < 0.0) {
      throw InputError(load_source + ": negative load multiplier " + std::to_string(p.load[i]) + " at step " +
                       std::to_string(i / p.load_columns) + ", column " + std::to_string(i % p.load_columns));
    }
  }
  CheckProfiles(p, network, load_source + " / " + gen_source);
  return p;
}

Profiles ReadProfilesNpy(const std::string& load_path, const std::string& gen_path, const Network& network) {
  return ProfilesFromArrays(ReadNpy(load_path), load_path, ReadNpy(gen_path), gen_path, network);
}

Profiles ReadProfilesCsv(const std::string& path, const std::vector<std::string>& load_columns,
                         const std::vector<std::string>& gen_columns, const Network& network) {
  std::string text = core::ReadInputFile(path, core::kMaxProfileBytes, "profile (CSV)");
  if (text.rfind("\xEF\xBB\xBF", 0) == 0) text.erase(0, 3);  // a UTF-8 byte order mark
  std::stringstream in(text);
  std::string line;
  int line_no = 0;
  std::vector<std::string> header;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") != std::string::npos) {
      header = SplitCsvLine(line);
      break;
    }
  }
  if (header.empty()) throw InputError(path + ": empty CSV file (a header row is required)");
  auto find_columns = [&](const std::vector<std::string>& names, const char* what) {
    if (names.empty()) throw InputError(path + ": no " + std::string(what) + " column named");
    std::vector<int> idx;
    for (const std::string& name : names) {
      const auto it = std::find(header.begin(), header.end(), name);
      if (it == header.end()) {
        throw InputError(core::Located(path, line_no, "no column '" + name + "' in the header"));
      }
      idx.push_back(static_cast<int>(it - header.begin()));
    }
    return idx;
  };
  const std::vector<int> load_idx = find_columns(load_columns, "load");
  const std::vector<int> gen_idx = find_columns(gen_columns, "generation");
  std::vector<double> load, gen;
  int rows = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::vector<std::string> cells = SplitCsvLine(line);
    auto cell_value = [&](int c) {
      if (c >= static_cast<int>(cells.size())) {
        throw InputError(core::Located(path, line_no, "missing column '" + header[c] + "'"));
      }
      const std::string& cell = cells[c];
      size_t used = 0;
      double v = 0.0;
      try {
        v = std::stod(cell, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used == 0 || used != cell.size()) {
        throw InputError(
            core::Located(path, line_no, "column '" + header[c] + "': '" + cell + "' is not a number"));
      }
      if (!std::isfinite(v)) {
        throw InputError(core::Located(path, line_no, "column '" + header[c] + "' is not finite"));
      }
      return v;
    };
    for (int c : load_idx) {
      const double v = cell_value(c);
      if (v < 0.0) {
        throw InputError(
            core::Located(path, line_no, "column '" + header[c] + "': negative load multiplier " + cells[c]));
      }
      load.push_back(v);
    }
    for (int c : gen_idx) gen.push_back(cell_value(c));
    ++rows;
  }
  NpyArray la, ga;
  la.shape = {rows, static_cast<std::int64_t>(load_idx.size())};
  la.data = std::move(load);
  ga.shape = {rows, static_cast<std::int64_t>(gen_idx.size())};
  ga.data = std::move(gen);
  return ProfilesFromArrays(la, path, ga, path, network);
}

void ScenarioOptions::Validate() const {
  if (num_days < 0) throw InputError("scenario num_days must be >= 0, got " + std::to_string(num_days));
  if (!(noise_low > 0.0) || !(noise_high >= noise_low) || !std::isfinite(noise_high)) {
    throw InputError("scenario noise needs 0 < noise_low <= noise_high, got " + std::to_string(noise_low) +
                     ", " + std::to_string(noise_high));
  }
  if (noisy_days < -1)
    throw InputError("scenario noisy_days must be >= -1, got " + std::to_string(noisy_days));
  if (!(seasonal_load_amplitude >= 0.0 && seasonal_load_amplitude < 1.0)) {
    throw InputError("scenario seasonal_load_amplitude must be in [0, 1), got " +
                     std::to_string(seasonal_load_amplitude));
  }
  if (!(load_scale > 0.0 && load_scale <= 10.0)) {
    throw InputError("scenario load_scale must be in (0, 10], got " + std::to_string(load_scale));
  }
  if (!(pv_scale > 0.0 && pv_scale <= 10.0)) {
    throw InputError("scenario pv_scale must be in (0, 10], got " + std::to_string(pv_scale));
  }
  if (!(cloudiness >= 0.0 && cloudiness <= 1.0)) {
    throw InputError("scenario cloudiness must be in [0, 1], got " + std::to_string(cloudiness));
  }
}

Scenario BuildScenario(const Network& network, const Profiles& profiles, const ScenarioOptions& options) {
  options.Validate();
  CheckProfiles(profiles, network, "profiles");
  const int n = network.BusCount();
  std::vector<double> p_max;
  for (const Device& d : network.devices) {
    if (d.kind == DeviceKind::kIber) p_max.push_back(d.p_max_mw);
  }
  const int m = static_cast<int>(p_max.size());
  const int profile_days = profiles.num_steps / kStepsPerDay;
  const int days = options.num_days > 0 ? options.num_days : profile_days;
  Scenario s;
  s.num_steps = days * kStepsPerDay;
  s.num_buses = n;
  s.num_ibers = m;
  s.load_multiplier.resize(static_cast<size_t>(s.num_steps) * n);
  s.iber_p_mw.resize(static_cast<size_t>(s.num_steps) * m);
  core::Rng noise(options.seed);
  core::Rng weather(options.seed, /*stream=*/1);
  const bool has_noise = options.noise_high > options.noise_low || options.noise_low != 1.0;
  for (int day = 0; day < days; ++day) {
    const double load_level = 1.0 + options.seasonal_load_amplitude *
                                        std::cos(2.0 * M_PI * (day - options.seasonal_peak_day) / 365.0);
    const double sun_level = options.cloudiness > 0.0 ? 1.0 - options.cloudiness * weather.Uniform01() : 1.0;
    const bool noisy = has_noise && (options.noisy_days < 0 || day < options.noisy_days);
    for (int k = 0; k < kStepsPerDay; ++k) {
      const int t = day * kStepsPerDay + k;
      const int src = t % profiles.num_steps;
      for (int i = 0; i < n; ++i) {
        const double base = profiles.load[static_cast<size_t>(src) * profiles.load_columns +
                                          (profiles.load_columns == 1 ? 0 : i)];
        const double u = noisy ? noise.Uniform(options.noise_low, options.noise_high) : 1.0;
        s.load_multiplier[static_cast<size_t>(t) * n + i] = base * load_level * u * options.load_scale;
      }
      for (int j = 0; j < m; ++j) {
        const double base =
            profiles
                .gen[static_cast<size_t>(src) * profiles.gen_columns + (profiles.gen_columns == 1 ? 0 : j)];
        const double u = noisy ? noise.Uniform(options.noise_low, options.noise_high) : 1.0;
        s.iber_p_mw[static_cast<size_t>(t) * m + j] = p_max[j] * base * sun_level * u * options.pv_scale;
      }
    }
  }
  return s;
}

Scenario BuiltinScenario(const Network& network, const ScenarioOptions& options) {
  ScenarioOptions o = options;
  if (o.num_days == 0) o.num_days = 401;
  return BuildScenario(network, BuiltinProfiles(), o);
}

DaySplit SplitDays(const Scenario& scenario, int train_days) {
  const int days = scenario.NumDays();
  if (train_days < 1 || train_days > days) {
    throw InputError("train_days must be in [1, " + std::to_string(days) + "] (the scenario's days), got " +
                     std::to_string(train_days));
  }
  return DaySplit{DayRange{0, train_days}, DayRange{train_days, days - train_days}};
}

void ValidateScenario(const Scenario& scenario, const Network& network, const std::string& source) {
  const int ibers = CountIbers(network);
  if (scenario.num_buses != network.BusCount() || scenario.num_ibers != ibers) {
    throw InputError(source + ": scenario has " + std::to_string(scenario.num_buses) + " load columns and " +
                     std::to_string(scenario.num_ibers) + " IB-ER columns; network '" + network.name +
                     "' has " + std::to_string(network.BusCount()) + " buses and " + std::to_string(ibers) +
                     " IB-ERs");
  }
  if (scenario.num_steps < 1 ||
      scenario.load_multiplier.size() != static_cast<size_t>(scenario.num_steps) * scenario.num_buses ||
      scenario.iber_p_mw.size() != static_cast<size_t>(scenario.num_steps) * scenario.num_ibers) {
    throw InputError(source + ": scenario arrays do not match num_steps x columns");
  }
  for (size_t i = 0; i < scenario.load_multiplier.size(); ++i) {
    const double v = scenario.load_multiplier[i];
    if (!std::isfinite(v) || v < 0.0) {
      throw InputError(source + ": load multiplier at step " + std::to_string(i / scenario.num_buses) +
                       ", bus " + std::to_string(i % scenario.num_buses) + " is " + std::to_string(v));
    }
  }
  // Loads up to kMaxProfileMultiplier x their nominal values; IB-ER power
  // within kMaxProfileMultiplier x its capacity either way (the noise takes
  // a sunny hour above the capacity, the paper's model, and a night's
  // measurement a little below zero, as in the paper authors' profiles).
  for (size_t i = 0; i < scenario.load_multiplier.size(); ++i) {
    if (scenario.load_multiplier[i] > kMaxProfileMultiplier) {
      throw InputError(source + ": load multiplier at step " + std::to_string(i / scenario.num_buses) +
                       ", bus " + std::to_string(i % scenario.num_buses) + " is " +
                       std::to_string(scenario.load_multiplier[i]) + ", above " +
                       std::to_string(kMaxProfileMultiplier) + " times the nominal load");
    }
  }
  std::vector<double> capacity;
  for (const Device& d : network.devices) {
    if (d.kind == DeviceKind::kIber) capacity.push_back(d.p_max_mw);
  }
  for (size_t i = 0; i < scenario.iber_p_mw.size(); ++i) {
    const double v = scenario.iber_p_mw[i];
    const size_t k = i % static_cast<size_t>(scenario.num_ibers);
    const double cap = k < capacity.size() ? capacity[k] : HUGE_VAL;
    if (!std::isfinite(v) || std::abs(v) > kMaxProfileMultiplier * cap) {
      throw InputError(source + ": IB-ER " + std::to_string(k) + "'s power at step " +
                       std::to_string(i / scenario.num_ibers) + " is " + std::to_string(v) +
                       " MW; it must lie in [-" + std::to_string(kMaxProfileMultiplier * cap) + ", " +
                       std::to_string(kMaxProfileMultiplier * cap) + "] (" +
                       std::to_string(kMaxProfileMultiplier) + " times its capacity)");
    }
  }
  if (!scenario.HasTopology()) return;
  const int topologies = scenario.NumTopologies();
  if (scenario.num_branches != static_cast<int>(network.branches.size()) || topologies < 1 ||
      scenario.branch_status.size() != static_cast<size_t>(topologies) * scenario.num_branches ||
      scenario.step_topology.size() != static_cast<size_t>(scenario.num_steps)) {
    throw InputError(source + ": scenario topology arrays do not match the network's " +
                     std::to_string(network.branches.size()) + " branches and the " +
                     std::to_string(scenario.num_steps) + " steps");
  }
  for (size_t t = 0; t < scenario.step_topology.size(); ++t) {
    if (scenario.step_topology[t] < 0 || scenario.step_topology[t] >= topologies) {
      throw InputError(source + ": step " + std::to_string(t) + " has topology " +
                       std::to_string(scenario.step_topology[t]) + " of " + std::to_string(topologies));
    }
  }
  // Every topology leaves every bus connected to the slack.
  for (int k = 0; k < topologies; ++k) {
    ValidateNetwork(WithTopology(network, scenario, k), source + ", topology " + std::to_string(k));
  }
}

}  // namespace vvc::grid
