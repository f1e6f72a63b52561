#include "vvc/grid/replicate.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "vvc/core/error.h"

namespace vvc::grid {

void ReplicateOptions::Validate() const {
  if (copies < 1 || copies > 100000) {
    throw core::InputError("replicate: copies must be in [1, 100000], got " + std::to_string(copies));
  }
  if (!(tie_r_pu >= 0.0) || !(tie_x_pu >= 0.0) || !std::isfinite(tie_r_pu) || !std::isfinite(tie_x_pu) ||
      tie_r_pu + tie_x_pu <= 0.0) {
    throw core::InputError("replicate: the tie line needs finite R, X >= 0, not both 0");
  }
}

Network ReplicateFeeder(const Network& base, const ReplicateOptions& options) {
  options.Validate();
  ValidateNetwork(base, "replicate: base network '" + base.name + "'");
  const int n = base.BusCount();
  const int slack = base.SlackBus();
  int offset = 0;
  for (const Bus& b : base.buses) offset = std::max(offset, b.number);

  Network net;
  net.name = base.name + "x" + std::to_string(options.copies);
  net.base_mva = base.base_mva;
  for (int k = 0; k < options.copies; ++k) {
    for (const Bus& b : base.buses) {
      Bus copy = b;
      copy.number = b.number + k * offset;
      if (k > 0 && copy.type == BusType::kSlack) copy.type = BusType::kPQ;  // fed by the tie line
      net.buses.push_back(copy);
    }
    for (const Branch& br : base.branches) {
      Branch copy = br;
      copy.from += k * n;
      copy.to += k * n;
      net.branches.push_back(copy);
    }
    for (const Generator& g : base.generators) {
      if (k > 0 && g.bus == slack) continue;  // the copy's substation is fed by the tie line
      Generator copy = g;
      copy.bus += k * n;
      net.generators.push_back(copy);
    }
    if (k > 0) {
      Branch tie;
      tie.from = slack;
      tie.to = slack + k * n;
      tie.r_pu = options.tie_r_pu;
      tie.x_pu = options.tie_x_pu;
      net.branches.push_back(tie);
    }
  }
  for (DeviceKind kind : {DeviceKind::kIber, DeviceKind::kSvc}) {
    for (int k = 0; k < options.copies; ++k) {
      for (const Device& d : base.devices) {
        if (d.kind != kind) continue;
        Device copy = d;
        copy.bus += k * n;
        net.devices.push_back(copy);
      }
    }
  }
  ValidateNetwork(net, "replicate: '" + net.name + "'");
  return net;
}

}  // namespace vvc::grid
