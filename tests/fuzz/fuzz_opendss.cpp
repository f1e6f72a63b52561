// Fuzzes the OpenDSS script reader and the network builder: any input reads
// or throws InputError; a network that reads is solved (small ones), which
// may fail only as a status or an InputError for a network it cannot build.
#include <cstddef>
#include <cstdint>
#include <string>

#include "vvc/core/error.h"
#include "vvc/grid/multiphase.h"
#include "vvc/grid/opendss.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    // Redirects look in a directory that does not exist: an InputError.
    const vvc::grid::OpenDssCircuit c = vvc::grid::ReadOpenDssText(text, "fuzz.dss", "/nonexistent-fuzz-dir");
    if (c.network.BusCount() <= 64) {
      vvc::grid::MultiphasePowerFlow pf(c.network, c.PowerFlowOptions());
      (void)pf.Solve().converged();
    }
  } catch (const vvc::core::InputError&) {
  }
  return 0;
}
