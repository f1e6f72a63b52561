// Fuzzes the MATPOWER case reader: any input parses or throws InputError.
#include <cstddef>
#include <cstdint>
#include <string>

#include "vvc/core/error.h"
#include "vvc/grid/matpower.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const vvc::grid::Network net = vvc::grid::ParseMatpowerCase(text, "fuzz.m");
    (void)net.BusCount();
  } catch (const vvc::core::InputError&) {
  }
  return 0;
}
