#include "branch_list.h"

#include "vvc/core/error.h"

namespace vvc::grid::detail {

std::string BranchList(const std::vector<int>& branches) {
  std::string s;
  for (size_t i = 0; i < branches.size(); ++i) s += (i ? ", " : "") + std::to_string(branches[i]);
  return s;
}

void CheckBranchList(const std::vector<int>& list, const std::string& what, int branches) {
  for (size_t i = 0; i < list.size(); ++i) {
    if (list[i] < 0 || (branches >= 0 && list[i] >= branches)) {
      throw core::InputError(what + " has branch " + std::to_string(list[i]) +
                             (branches >= 0 ? ", the network has branches 0.." + std::to_string(branches - 1)
                                            : ", branches are 0-based indices"));
    }
    for (size_t j = 0; j < i; ++j) {
      if (list[j] == list[i])
        throw core::InputError(what + " lists branch " + std::to_string(list[i]) + " twice");
    }
  }
}

}  // namespace vvc::grid::detail
