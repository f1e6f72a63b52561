// Fuzzes the sweep spec reader: any spec text parses and expands, or throws
// InputError (never another exception, a crash or a hang), and every trial
// name it expands to is one path component.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "sweep_spec.h"
#include "vvc/core/error.h"
#include "vvc/core/owned_files.h"

namespace {

// A directory holding the base config the specs name ("base: base.yaml").
const std::string& BaseDir() {
  static const std::string dir = [] {
    const std::string d = "/tmp/vvc_fuzz_sweep_spec_" + std::to_string(::getpid());
    std::filesystem::create_directories(d);
    std::ofstream(d + "/base.yaml") << "algorithm: {name: wm_sac}\nscenario: {train_days: 2}\n";
    return d;
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const vvc::apps::SweepSpec spec = vvc::apps::ParseSweepSpec(text, "fuzz.yaml", BaseDir());
    for (const vvc::apps::Trial& t : vvc::apps::ExpandTrials(spec)) {
      vvc::core::CheckPathComponent(t.name, "trial name");  // a name that leaves its directory is a bug
      if (t.index > 100000) break;
    }
  } catch (const vvc::core::InputError&) {
  }
  return 0;
}
