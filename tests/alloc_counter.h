#pragma once
// Counts heap allocations: linking tests/alloc_counter.cpp into a test replaces the global operator new
// (all forms), so every allocation on every thread is counted while counting is on (or, with the
// thread's own switch, every allocation of that thread).

#include <cstdint>

namespace ocellus::test {

void set_allocation_counting(bool on);
// Counts the allocations of the calling thread only (others' are not counted meanwhile).
void set_thread_allocation_counting(bool on);
void reset_allocation_count();
uint64_t allocation_count();

} // namespace ocellus::test
