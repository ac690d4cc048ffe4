#pragma once
// Counts heap allocations: linking tests/alloc_counter.cpp into a test replaces the global operator new
// (all forms), so every allocation on every thread is counted while counting is on.

#include <cstdint>

namespace ocellus::test {

void set_allocation_counting(bool on);
void reset_allocation_count();
uint64_t allocation_count();

} // namespace ocellus::test
