#include "vvc/grid/scenario.h"

#include <string>

#include "vvc/core/error.h"

namespace vvc::grid {

void ApplyScenarioStep(const Network& base, const Scenario& scenario, int t, Network& out) {
  if (scenario.num_buses != base.BusCount() || out.BusCount() != base.BusCount() ||
      out.DeviceCount() != base.DeviceCount()) {
    throw core::InputError("scenario has " + std::to_string(scenario.num_buses) + " load columns, network '" +
                           base.name + "' has " + std::to_string(base.BusCount()) + " buses");
  }
  if (t < 0 || t >= scenario.num_steps) {
    throw core::InputError("scenario step " + std::to_string(t) + " out of range [0, " +
                           std::to_string(scenario.num_steps) + ")");
  }
  for (int i = 0; i < base.BusCount(); ++i) {
    const double m = scenario.LoadMultiplier(t, i);
    out.buses[i].pd_mw = base.buses[i].pd_mw * m;
    out.buses[i].qd_mvar = base.buses[i].qd_mvar * m;
  }
  int k = 0;
  for (int d = 0; d < base.DeviceCount(); ++d) {
    if (base.devices[d].kind != DeviceKind::kIber) continue;
    if (k >= scenario.num_ibers) {
      throw core::InputError("scenario has " + std::to_string(scenario.num_ibers) +
                             " IB-ER columns, network '" + base.name + "' has more IB-ERs");
    }
    out.devices[d].p_mw = scenario.IberP(t, k++);
  }
  if (k != scenario.num_ibers) {
    throw core::InputError("scenario has " + std::to_string(scenario.num_ibers) +
                           " IB-ER columns, network '" + base.name + "' has " + std::to_string(k));
  }
}

}  // namespace vvc::grid
