// Private helpers of the modules that take lists of branch indices
// (model_error.cpp, topology.cpp).
#pragma once

#include <string>
#include <vector>

namespace vvc::grid::detail {

// "3, 17, 35".
std::string BranchList(const std::vector<int>& branches);

// Throws core::InputError "<what> has branch k, the network has branches
// 0..n-1" (or "branches are 0-based indices" when `branches` < 0, no
// network to check against) and "<what> lists branch k twice".
void CheckBranchList(const std::vector<int>& list, const std::string& what, int branches);

}  // namespace vvc::grid::detail
