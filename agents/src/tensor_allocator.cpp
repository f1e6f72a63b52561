// The caching CPU allocator of LibTorch's tensors (learner.h,
// UseCachingTensorAllocator): an update allocates the same sizes in the same
// order every time, so blocks freed by one update are handed to the next one
// instead of going back to glibc (whose malloc, free and consolidation cost
// about 2 % of a training run) and come back warm in the caches and the TLB.
#include <c10/core/Allocator.h>
#include <c10/core/CPUAllocator.h>

#include <cstdlib>
#include <mutex>
#include <new>
#include <unordered_map>
#include <vector>

#include "vvc/agents/learner.h"

namespace vvc::agents {
namespace {

// 64-byte alignment, as LibTorch's own CPU allocator (c10::alloc_cpu).
constexpr std::size_t kAlignment = 64;
// Freed bytes kept for reuse at most; a block freed beyond it goes back to
// the system (an update of the paper's sizes keeps a few MB in flight).
constexpr std::size_t kMaxCachedBytes = std::size_t{512} << 20;

// A block: kAlignment bytes of header (its size) and then the tensor's
// bytes, so that the deleter, given the data pointer (data == context, as
// LibTorch's raw interface wants), finds the size in front of it.
class CachingCpuAllocator final : public c10::Allocator {
 public:
  c10::DataPtr allocate(std::size_t n) const override {
    if (n == 0) return {nullptr, nullptr, &Delete, c10::Device(c10::DeviceType::CPU)};
    const std::size_t size = (n + kAlignment - 1) / kAlignment * kAlignment;
    char* base = nullptr;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++stats_.allocations;
      auto it = free_.find(size);
      if (it != free_.end() && !it->second.empty()) {
        base = it->second.back();
        it->second.pop_back();
        stats_.cached_bytes -= size;
      } else {
        ++stats_.system_allocations;
      }
    }
    if (base == nullptr) {
      void* p = nullptr;
      if (posix_memalign(&p, kAlignment, kAlignment + size) != 0) throw std::bad_alloc();
      base = static_cast<char*>(p);
      *reinterpret_cast<std::size_t*>(base) = size;
    }
    char* data = base + kAlignment;
    return {data, data, &Delete, c10::Device(c10::DeviceType::CPU)};
  }

  c10::DeleterFnPtr raw_deleter() const override { return &Delete; }

  static CachingCpuAllocator& Instance() {
    // Never destroyed: tensors may outlive every other static object.
    static CachingCpuAllocator* instance = new CachingCpuAllocator();
    return *instance;
  }

  TensorAllocatorStats Stats() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return stats_;
  }

 private:
  static void Delete(void* data) {
    if (data != nullptr) Instance().Release(static_cast<char*>(data) - kAlignment);
  }

  void Release(char* base) const {
    const std::size_t size = *reinterpret_cast<const std::size_t*>(base);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (stats_.cached_bytes + size <= kMaxCachedBytes) {
        free_[size].push_back(base);  // allocates only while the lists grow
        stats_.cached_bytes += size;
        return;
      }
    }
    std::free(base);
  }

  mutable std::mutex mutex_;
  mutable std::unordered_map<std::size_t, std::vector<char*>> free_;  // kept blocks, by size
  mutable TensorAllocatorStats stats_;
};

}  // namespace

void UseCachingTensorAllocator() { c10::SetCPUAllocator(&CachingCpuAllocator::Instance(), /*priority=*/1); }

void UseTorchTensorAllocator() { c10::SetCPUAllocator(c10::GetDefaultCPUAllocator(), /*priority=*/1); }

bool CachingTensorAllocatorInUse() { return c10::GetCPUAllocator() == &CachingCpuAllocator::Instance(); }

TensorAllocatorStats TensorAllocator() { return CachingCpuAllocator::Instance().Stats(); }

}  // namespace vvc::agents
