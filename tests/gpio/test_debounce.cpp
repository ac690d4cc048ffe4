#include "gpio/debounce.h"

#include <doctest/doctest.h>

#include <vector>

using namespace ocellus;

namespace {

constexpr int64_t kMs = 1'000'000;

struct Edge {
    int64_t t_ns;
    bool level;
};

struct Case {
    const char* name;
    DebounceMode mode;
    int64_t debounce_ns;
    std::vector<Edge> edges;
    int64_t end_ns; // settle up to here after the last edge
    std::vector<AcceptedChange> expected;
    uint64_t bounces;
    uint64_t lost;
};

std::vector<AcceptedChange> run(const Case& c, uint64_t& lost, Debouncer& d)
{
    std::vector<AcceptedChange> out;
    d.reset(false, c.debounce_ns, c.mode);
    for (const Edge& e : c.edges) {
        std::array<AcceptedChange, 2> changes;
        bool was_lost = false;
        const int n = d.edge(e.t_ns, e.level, changes, &was_lost);
        for (int i = 0; i < n; ++i) {
            out.push_back(changes[static_cast<size_t>(i)]);
        }
        lost += was_lost ? 1 : 0;
    }
    AcceptedChange change;
    while (d.deadline_ns() <= c.end_ns) {
        if (d.settle(c.end_ns, change)) {
            out.push_back(change);
        }
    }
    return out;
}

} // namespace

TEST_CASE("Debouncer: accepted changes, their timestamps and the bounces, table-driven")
{
    const std::vector<Case> cases = {
        {"no debounce: every edge is a change", DebounceMode::Stable, 0,
            {{1 * kMs, true}, {2 * kMs, false}, {3 * kMs, true}}, 10 * kMs,
            {{true, 1 * kMs}, {false, 2 * kMs}, {true, 3 * kMs}}, 0, 0},
        {"stable: a clean press is accepted debounce later, stamped with its edge", DebounceMode::Stable, 5 * kMs,
            {{1 * kMs, true}}, 10 * kMs, {{true, 1 * kMs}}, 0, 0},
        {"stable: a bouncing press ends at the last edge of the burst", DebounceMode::Stable, 5 * kMs,
            {{1 * kMs, true}, {1 * kMs + 200'000, false}, {1 * kMs + 500'000, true}, {2 * kMs, false},
                {2 * kMs + 100'000, true}},
            20 * kMs, {{true, 2 * kMs + 100'000}}, 4, 0},
        {"stable: a glitch shorter than the debounce is rejected", DebounceMode::Stable, 5 * kMs,
            {{1 * kMs, true}, {2 * kMs, false}}, 20 * kMs, {}, 2, 0},
        {"stable: not yet settled at the end gives nothing", DebounceMode::Stable, 5 * kMs, {{1 * kMs, true}}, 5 * kMs,
            {}, 0, 0},
        {"stable: press then release, both bouncing", DebounceMode::Stable, 2 * kMs,
            {{10 * kMs, true}, {10 * kMs + 1, false}, {10 * kMs + 2, true}, {30 * kMs, false}, {30 * kMs + 5, true},
                {30 * kMs + 9, false}},
            50 * kMs, {{true, 10 * kMs + 2}, {false, 30 * kMs + 9}}, 4, 0},
        {"leading: the first edge is accepted at once, the burst after it is bounce", DebounceMode::Leading, 5 * kMs,
            {{1 * kMs, true}, {1 * kMs + 200'000, false}, {1 * kMs + 500'000, true}}, 20 * kMs, {{true, 1 * kMs}}, 2,
            0},
        {"leading: a lockout ending at the other level accepts that level", DebounceMode::Leading, 5 * kMs,
            {{1 * kMs, true}, {3 * kMs, false}}, 20 * kMs, {{true, 1 * kMs}, {false, 3 * kMs}}, 0, 0},
        {"leading: a glitch is a press and a release", DebounceMode::Leading, 5 * kMs,
            {{1 * kMs, true}, {1 * kMs + 1000, false}}, 20 * kMs, {{true, 1 * kMs}, {false, 1 * kMs + 1000}}, 0, 0},
        {"leading: after the lockout the next edge is immediate again", DebounceMode::Leading, 5 * kMs,
            {{1 * kMs, true}, {10 * kMs, false}}, 20 * kMs, {{true, 1 * kMs}, {false, 10 * kMs}}, 0, 0},
        {"a repeated level is a lost edge and changes nothing", DebounceMode::Stable, 0,
            {{1 * kMs, true}, {2 * kMs, true}}, 10 * kMs, {{true, 1 * kMs}}, 0, 1},
    };
    for (const Case& c : cases) {
        SUBCASE(c.name)
        {
            Debouncer d;
            uint64_t lost = 0;
            const std::vector<AcceptedChange> got = run(c, lost, d);
            REQUIRE(got.size() == c.expected.size());
            for (size_t i = 0; i < got.size(); ++i) {
                CHECK(got[i].level == c.expected[i].level);
                CHECK(got[i].t_ns == c.expected[i].t_ns);
            }
            CHECK(d.bounces() == c.bounces);
            CHECK(lost == c.lost);
        }
    }
}

TEST_CASE("EventRing keeps the newest entries when full")
{
    EventRing<int, 4> ring;
    int dropped = 0;
    for (int i = 0; i < 6; ++i) {
        dropped += ring.push(i) ? 0 : 1;
    }
    CHECK(dropped == 2);
    CHECK(ring.size() == 4);
    for (int expected = 2; expected < 6; ++expected) {
        int v = -1;
        REQUIRE(ring.pop(v));
        CHECK(v == expected);
    }
    int v = 0;
    CHECK_FALSE(ring.pop(v));
}
