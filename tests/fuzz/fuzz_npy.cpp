// Fuzzes the .npy reader: any input parses or throws InputError.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "vvc/core/error.h"
#include "vvc/grid/npy.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const vvc::grid::NpyArray a =
        vvc::grid::ParseNpy(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.npy");
    (void)a.data.size();
  } catch (const vvc::core::InputError&) {
  }
  return 0;
}
