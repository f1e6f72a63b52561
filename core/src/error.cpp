#include "vvc/core/error.h"

namespace vvc::core {

std::string Located(const std::string& source, int line, const std::string& what) {
  if (line <= 0) return source + ": " + what;
  return source + ":" + std::to_string(line) + ": " + what;
}

}  // namespace vvc::core
