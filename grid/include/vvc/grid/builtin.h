// The three feeders of the paper, compiled into the library (no files needed):
//   ieee33  - Baran & Wu 33-bus (MATPOWER case33bw)
//   ieee69  - Das 69-bus (MATPOWER case69)
//   ieee118 - Zhang 118-bus (MATPOWER case118zh)
// with the paper's device placement (0-based bus indices):
//   ieee33:  IB-ERs at 17, 21, 24;                       SVC at 32
//   ieee69:  IB-ERs at 5, 22, 44, 63;                    SVC at 13
//   ieee118: IB-ERs at 33, 50, 53, 68, 74, 97, 107, 111;  SVCs at 44, 104
#pragma once

#include <string>
#include <vector>

#include "vvc/grid/network.h"

namespace vvc::grid {

// Names accepted by BuiltinFeeder: "ieee33", "ieee69", "ieee118".
std::vector<std::string> BuiltinFeederNames();

struct DevicePlacement {
  std::vector<int> iber_buses;
  std::vector<int> svc_buses;
};

// The paper's placement for a built-in feeder; throws InputError for an
// unknown name.
DevicePlacement PaperPlacement(const std::string& name);

// The network of a built-in feeder without devices.
Network BuiltinNetwork(const std::string& name);

// The network of a built-in feeder with the paper's devices placed using
// `options` (IB-ER capacity 1.5 MW by default; the authors' code uses 2.0 MW
// on ieee118).
Network BuiltinFeeder(const std::string& name, const DeviceOptions& options = {});

}  // namespace vvc::grid
