// Fuzzes the trainer's configuration loader: any YAML text loads or throws
// InputError (never another exception, a crash or a hang).
#include <cstddef>
#include <cstdint>
#include <string>

#include "config.h"
#include "vvc/core/error.h"
#include "yaml_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    vvc::apps::YamlReader reader = vvc::apps::YamlReader::FromString(text, "fuzz.yaml");
    const vvc::apps::TrainerConfig config = vvc::apps::LoadTrainerConfig(reader);
    (void)vvc::apps::ToYaml(config);
  } catch (const vvc::core::InputError&) {
  }
  return 0;
}
