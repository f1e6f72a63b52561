// Counts the calls of the global operator new in this test binary (replaced
// in alloc_counter.cpp), to check that environment steps allocate nothing.
#pragma once

namespace vvc::test {
long AllocationCount();
}  // namespace vvc::test
