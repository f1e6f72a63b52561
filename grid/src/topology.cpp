#include "vvc/grid/topology.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "branch_list.h"
#include "vvc/core/error.h"
#include "vvc/core/rng.h"

namespace vvc::grid {
namespace {

using core::InputError;

// Day d of kRandom draws from stream kTopologyStream + d of the seed.
constexpr std::uint64_t kTopologyStream = 0x746f706f00000000ULL;  // "topo"

std::string List(const std::vector<int>& v) { return detail::BranchList(v); }

void CheckBranches(const std::vector<int>& list, const std::string& field, int branches) {
  detail::CheckBranchList(list, field, branches);
}

using Status = std::vector<std::uint8_t>;

Status StatusOf(const Network& net) {
  Status s(net.branches.size());
  for (size_t l = 0; l < s.size(); ++l) s[l] = net.branches[l].in_service ? 1 : 0;
  return s;
}

Network WithStatus(const Network& net, const Status& status) {
  Network out = net;
  for (size_t l = 0; l < status.size(); ++l) out.branches[l].in_service = status[l] != 0;
  return out;
}

// The branches of the path between buses a and b through the in-service
// branches of `status` (a tree), in no particular order; empty if none.
std::vector<int> TreePath(const Network& net, const Status& status, int a, int b) {
  const int n = net.BusCount();
  std::vector<std::vector<std::pair<int, int>>> adjacent(n);  // (bus, branch)
  for (size_t l = 0; l < status.size(); ++l) {
    if (!status[l]) continue;
    const Branch& br = net.branches[l];
    adjacent[br.from].push_back({br.to, static_cast<int>(l)});
    adjacent[br.to].push_back({br.from, static_cast<int>(l)});
  }
  std::vector<int> via(n, -2);  // branch that reached the bus; -1 at a
  std::vector<int> stack{a};
  via[a] = -1;
  while (!stack.empty()) {
    const int u = stack.back();
    stack.pop_back();
    for (const auto& [v, l] : adjacent[u]) {
      if (via[v] != -2) continue;
      via[v] = l;
      stack.push_back(v);
    }
  }
  std::vector<int> path;
  if (via[b] == -2) return path;
  for (int u = b; u != a;) {
    const int l = via[u];
    path.push_back(l);
    const Branch& br = net.branches[l];
    u = br.from == u ? br.to : br.from;
  }
  return path;
}

bool Switchable(const TopologyOptions& o, int l) {
  return o.switchable_lines.empty() ||
         std::find(o.switchable_lines.begin(), o.switchable_lines.end(), l) != o.switchable_lines.end();
}

// One day of kRandom: `exchanges` branch exchanges from `base`.
Status RandomDay(const Network& net, const TopologyOptions& o, const Status& base, core::Rng& rng) {
  Status s = base;
  for (int e = 0; e < o.exchanges; ++e) {
    std::vector<int> closable;
    for (size_t l = 0; l < s.size(); ++l) {
      if (!s[l] && Switchable(o, static_cast<int>(l))) closable.push_back(static_cast<int>(l));
    }
    // Each exchange picks a closable branch whose loop has an openable one
    // (on these feeders every tie's loop has many).
    std::vector<int> candidates = closable;
    while (!candidates.empty()) {
      const size_t pick = static_cast<size_t>(rng.Uniform01() * static_cast<double>(candidates.size()));
      const int close = candidates[std::min(pick, candidates.size() - 1)];
      const Branch& br = net.branches[close];
      std::vector<int> loop = TreePath(net, s, br.from, br.to);
      std::vector<int> openable;
      for (const int l : loop) {
        if (Switchable(o, l)) openable.push_back(l);
      }
      std::sort(openable.begin(), openable.end());
      if (openable.empty()) {
        candidates.erase(std::find(candidates.begin(), candidates.end(), close));
        continue;
      }
      const size_t which = static_cast<size_t>(rng.Uniform01() * static_cast<double>(openable.size()));
      s[close] = 1;
      s[openable[std::min(which, openable.size() - 1)]] = 0;
      break;
    }
    if (candidates.empty()) {
      throw InputError("topology.mode random: no open switchable branch closes a loop with a switchable one" +
                       std::string(o.switchable_lines.empty()
                                       ? ""
                                       : " (topology.switchable_lines " + List(o.switchable_lines) + ")"));
    }
  }
  return s;
}

void CheckTopology(const Network& net, const Status& status, bool allow_meshed, const std::string& where) {
  const Network topo = WithStatus(net, status);
  ValidateNetwork(topo, where);  // every bus fed (names the islanded buses)
  if (!allow_meshed && !IsRadial(topo)) {
    int closed = 0;
    for (const std::uint8_t b : status) closed += b;
    throw InputError(where + ": " + std::to_string(closed) + " branches in service on " +
                     std::to_string(net.BusCount()) + " buses make a loop (a radial feeder has " +
                     std::to_string(net.BusCount() - 1) + "); set topology.allow_meshed to allow it");
  }
}

}  // namespace

const char* ToString(TopologyMode mode) {
  switch (mode) {
    case TopologyMode::kFixed:
      return "fixed";
    case TopologyMode::kSchedule:
      return "schedule";
    case TopologyMode::kRandom:
      return "random";
  }
  return "?";
}

TopologyMode ParseTopologyMode(const std::string& name) {
  for (const TopologyMode m : {TopologyMode::kFixed, TopologyMode::kSchedule, TopologyMode::kRandom}) {
    if (name == ToString(m)) return m;
  }
  throw InputError("topology.mode must be fixed, schedule or random, got '" + name + "'");
}

std::string TopologyOptions::Label() const {
  char text[96];
  switch (mode) {
    case TopologyMode::kFixed:
      return "fixed";
    case TopologyMode::kRandom:
      std::snprintf(text, sizeof text, "random (%d exchange%s a day, p %g, seed %llu)", exchanges,
                    exchanges == 1 ? "" : "s", change_probability, static_cast<unsigned long long>(seed));
      return text + (switchable_lines.empty() ? std::string() : ", lines " + List(switchable_lines));
    case TopologyMode::kSchedule: {
      std::string s = "schedule (";
      for (size_t i = 0; i < schedule.size(); ++i) {
        s += (i ? "; day " : "day ") + std::to_string(schedule[i].first_day) + ": " +
             (schedule[i].switched.empty() ? std::string("none") : List(schedule[i].switched)) + " switched";
      }
      return s + ")";
    }
  }
  return "?";
}

void TopologyOptions::Validate() const {
  if (exchanges < 1 || exchanges > 1000)
    throw InputError("topology.exchanges must be in [1, 1000], got " + std::to_string(exchanges));
  if (!(change_probability >= 0.0 && change_probability <= 1.0)) {
    throw InputError("topology.change_probability must be in [0, 1], got " +
                     std::to_string(change_probability));
  }
  CheckBranches(switchable_lines, "topology.switchable_lines", -1);
  if (mode == TopologyMode::kSchedule && schedule.empty())
    throw InputError("topology.mode schedule needs topology.schedule: [[first_day, branch, ...], ...]");
  for (size_t i = 0; i < schedule.size(); ++i) {
    const TopologyChange& c = schedule[i];
    if (c.first_day < 0) throw InputError("topology.schedule: day " + std::to_string(c.first_day) + " < 0");
    if (i > 0 && c.first_day <= schedule[i - 1].first_day) {
      throw InputError("topology.schedule: days must increase (day " + std::to_string(c.first_day) +
                       " after day " + std::to_string(schedule[i - 1].first_day) + ")");
    }
    CheckBranches(c.switched, "topology.schedule (day " + std::to_string(c.first_day) + ")", -1);
  }
  if (mode != TopologyMode::kSchedule && !schedule.empty())
    throw InputError("topology.schedule is given but topology.mode is " + std::string(ToString(mode)));
}

void TopologyOptions::Validate(const Network& network) const {
  Validate();
  const int branches = static_cast<int>(network.branches.size());
  CheckBranches(switchable_lines, "topology.switchable_lines", branches);
  for (const TopologyChange& c : schedule)
    CheckBranches(c.switched, "topology.schedule (day " + std::to_string(c.first_day) + ")", branches);
}

bool TopologyOptions::operator==(const TopologyOptions& o) const {
  return mode == o.mode && schedule == o.schedule && exchanges == o.exchanges &&
         change_probability == o.change_probability && switchable_lines == o.switchable_lines &&
         seed == o.seed && allow_meshed == o.allow_meshed;
}

bool IsRadial(const Network& network) {
  int closed = 0;
  for (const Branch& br : network.branches) closed += br.in_service ? 1 : 0;
  if (closed != network.BusCount() - 1) return false;
  // n - 1 branches reaching every bus from the slack: a spanning tree.
  const Status status = StatusOf(network);
  const int slack = network.SlackBus();
  for (int i = 0; i < network.BusCount(); ++i) {
    if (i != slack && TreePath(network, status, slack, i).empty()) return false;
  }
  return true;
}

void AttachTopology(const Network& network, const TopologyOptions& options, Scenario& scenario) {
  options.Validate(network);
  scenario.num_branches = 0;
  scenario.branch_status.clear();
  scenario.step_topology.clear();
  if (!options.Changes()) return;
  const Status base = StatusOf(network);
  if (options.mode == TopologyMode::kRandom && !IsRadial(network)) {
    throw InputError("topology.mode random needs a radial network (every bus fed, no loop); network '" +
                     network.name + "' is not");
  }
  std::map<Status, int> index;
  std::vector<int> day_topology;
  const int days = (scenario.num_steps + kStepsPerDay - 1) / kStepsPerDay;
  size_t change = 0;
  for (int d = 0; d < days; ++d) {
    Status s = base;
    if (options.mode == TopologyMode::kRandom) {
      core::Rng rng(options.seed, kTopologyStream + static_cast<std::uint64_t>(d));
      if (rng.Uniform01() < options.change_probability) s = RandomDay(network, options, base, rng);
    } else {
      while (change + 1 < options.schedule.size() && options.schedule[change + 1].first_day <= d) ++change;
      if (options.schedule[change].first_day <= d) {
        for (const int l : options.schedule[change].switched) s[l] = s[l] ? 0 : 1;
      }
    }
    const auto [it, added] = index.emplace(s, static_cast<int>(index.size()));
    if (added && options.mode == TopologyMode::kSchedule) {
      CheckTopology(
          network, s, options.allow_meshed,
          "topology.schedule (from day " + std::to_string(options.schedule[change].first_day) + ")");
    }
    day_topology.push_back(it->second);
  }
  scenario.num_branches = static_cast<int>(base.size());
  scenario.branch_status.assign(index.size() * base.size(), 0);
  for (const auto& [s, k] : index)
    std::copy(s.begin(), s.end(), scenario.branch_status.begin() + static_cast<std::ptrdiff_t>(k) * s.size());
  scenario.step_topology.resize(scenario.num_steps);
  for (int t = 0; t < scenario.num_steps; ++t) scenario.step_topology[t] = day_topology[t / kStepsPerDay];
}

void SwitchInEveryTopology(const Network& network, const std::vector<int>& switched, Scenario& scenario) {
  if (switched.empty() || !scenario.HasTopology()) return;
  CheckBranches(switched, "switched_lines", scenario.num_branches);
  for (int k = 0; k < scenario.NumTopologies(); ++k) {
    for (const int l : switched) {
      std::uint8_t& b = scenario.branch_status[static_cast<size_t>(k) * scenario.num_branches + l];
      b = b ? 0 : 1;
    }
    ValidateNetwork(WithTopology(network, scenario, k), "reference model, topology " + std::to_string(k) +
                                                            " with lines " + List(switched) + " switched");
  }
}

}  // namespace vvc::grid
