// Linked into every test binary that trains: sets the process-wide compute
// threads once, as the programs do (agents::SetComputeThreads, one LibTorch
// thread, OpenBLAS at one); the libraries never set them.
#include <gtest/gtest.h>

#include "vvc/agents/learner.h"

namespace {

class ComputeThreads : public ::testing::Environment {
 public:
  void SetUp() override { vvc::agents::SetComputeThreads(1); }
};

[[maybe_unused]] ::testing::Environment* const kComputeThreads =
    ::testing::AddGlobalTestEnvironment(new ComputeThreads);

}  // namespace
