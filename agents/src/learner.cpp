// Torch-free parts of learner.h: option checks, status names, checkpoint files.
#include "vvc/agents/learner.h"

#include <cmath>
#include <string>

#include "vvc/core/atomic_file.h"
#include "vvc/core/error.h"

namespace vvc::agents {

const char* ToString(UpdateStatus status) {
  switch (status) {
    case UpdateStatus::kOk:
      return "ok";
    case UpdateStatus::kNonFiniteInput:
      return "non-finite input";
    case UpdateStatus::kNonFiniteLoss:
      return "non-finite loss";
    case UpdateStatus::kNonFiniteGradient:
      return "non-finite gradient";
    case UpdateStatus::kNonFiniteParameter:
      return "non-finite parameter";
  }
  return "?";
}

void Learner::SaveCheckpoint(const std::string& path) const { core::WriteFileAtomically(path, SaveState()); }

void Learner::LoadCheckpoint(const std::string& path) {
  const std::string bytes = core::ReadFile(path);
  try {
    LoadState(bytes);
  } catch (const core::InputError& e) {
    throw core::InputError(path + ": " + e.what());
  }
}

}  // namespace vvc::agents
