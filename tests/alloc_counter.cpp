#include "alloc_counter.h"

#include <atomic>
#include <cstdlib>
#include <new>

namespace {
std::atomic<bool> g_counting {false};
std::atomic<uint64_t> g_allocations {0};
thread_local bool t_counting = false;

void* counted_malloc(std::size_t size) noexcept
{
    if (t_counting || g_counting.load(std::memory_order_relaxed)) {
        g_allocations.fetch_add(1, std::memory_order_relaxed);
    }
    return std::malloc(size == 0 ? 1 : size);
}
} // namespace

namespace ocellus::test {
void set_allocation_counting(bool on)
{
    g_counting.store(on);
}
void set_thread_allocation_counting(bool on)
{
    t_counting = on;
}
void reset_allocation_count()
{
    g_allocations.store(0);
}
uint64_t allocation_count()
{
    return g_allocations.load();
}
} // namespace ocellus::test

void* operator new(std::size_t size)
{
    if (void* p = counted_malloc(size)) {
        return p;
    }
    throw std::bad_alloc();
}
void* operator new[](std::size_t size)
{
    return operator new(size);
}
void* operator new(std::size_t size, const std::nothrow_t&) noexcept
{
    return counted_malloc(size);
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept
{
    return counted_malloc(size);
}
void operator delete(void* p) noexcept
{
    std::free(p);
}
void operator delete[](void* p) noexcept
{
    std::free(p);
}
void operator delete(void* p, std::size_t) noexcept
{
    std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept
{
    std::free(p);
}
void operator delete(void* p, const std::nothrow_t&) noexcept
{
    std::free(p);
}
void operator delete[](void* p, const std::nothrow_t&) noexcept
{
    std::free(p);
}
