// The occupancy grid of the slam mode (algorithms/slam/occupancy_grid.h): free along a ray, occupied at
// its end, bounds, clamping, parameter checks and the map_server PGM/YAML output.

#include "slam/occupancy_grid.h"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <string>

using namespace ocellus::slam;

namespace {

OccupancyGrid small_grid()
{
    OccupancyGridParams p;
    p.resolution_m = 0.1;
    p.size_x_m = 2.0;
    p.size_y_m = 1.0;
    p.origin_x_m = -1.0;
    p.origin_y_m = -0.5;
    OccupancyGrid g;
    std::string why;
    REQUIRE_MESSAGE(g.configure(p, &why), why);
    return g;
}

} // namespace

TEST_CASE("a ray frees the cells it crosses and marks its end occupied")
{
    struct Case {
        const char* name;
        double x0, y0, x1, y1;
    };
    const Case cases[] = {
        {"along +x", -0.95, 0.05, 0.75, 0.05},
        {"along -y", 0.05, 0.45, 0.05, -0.35},
        {"diagonal", -0.55, -0.45, 0.35, 0.45},
        {"shallow", 0.85, -0.25, -0.85, 0.15},
    };
    for (const Case& c : cases) {
        SUBCASE(c.name)
        {
            OccupancyGrid g = small_grid();
            g.integrate_ray(c.x0, c.y0, c.x1, c.y1, true);
            int ex = 0;
            int ey = 0;
            REQUIRE(g.cell_of(c.x1, c.y1, &ex, &ey));
            CHECK(g.log_odds(ex, ey) == doctest::Approx(g.params().log_odds_hit));
            CHECK(g.probability(ex, ey) > g.params().occupied_thresh);
            // Bresenham's cells before the end: one per step of the major axis, each missed once, each
            // next to the ray, the start cell among them.
            int sx = 0;
            int sy = 0;
            REQUIRE(g.cell_of(c.x0, c.y0, &sx, &sy));
            CHECK(g.log_odds(sx, sy) == doctest::Approx(g.params().log_odds_miss));
            const double len = std::hypot(c.x1 - c.x0, c.y1 - c.y0);
            int missed = 0;
            for (int iy = 0; iy < g.height_cells(); ++iy) {
                for (int ix = 0; ix < g.width_cells(); ++ix) {
                    if (g.log_odds(ix, iy) == 0.0f || (ix == ex && iy == ey)) {
                        continue;
                    }
                    CHECK(g.log_odds(ix, iy) == doctest::Approx(g.params().log_odds_miss));
                    const double px = -1.0 + (ix + 0.5) * 0.1 - c.x0;
                    const double py = -0.5 + (iy + 0.5) * 0.1 - c.y0;
                    const double off_m = std::abs(px * (c.y1 - c.y0) - py * (c.x1 - c.x0)) / len;
                    CHECK(off_m <= 0.75 * 0.1);
                    ++missed;
                }
            }
            CHECK(missed == std::max(std::abs(ex - sx), std::abs(ey - sy)));
            // A cell well off the ray is untouched.
            int ox = 0;
            int oy = 0;
            REQUIRE(g.cell_of(c.x0 + 0.5 * (c.x1 - c.x0) - 0.3 * (c.y1 - c.y0) / len,
                c.y0 + 0.5 * (c.y1 - c.y0) + 0.3 * (c.x1 - c.x0) / len, &ox, &oy));
            CHECK(g.log_odds(ox, oy) == 0.0f);
            CHECK(g.occupied_cells() == 1);
        }
    }
}

TEST_CASE("a ray without a hit only frees; repeated evidence is clamped")
{
    OccupancyGrid g = small_grid();
    g.integrate_ray(-0.95, 0.05, 0.75, 0.05, false);
    CHECK(g.occupied_cells() == 0);
    CHECK(g.free_cells() == 0); // one miss (p = 0.40) is not yet free
    for (int i = 0; i < 50; ++i) {
        g.integrate_ray(-0.95, 0.05, 0.75, 0.05, true);
    }
    int ix = 0;
    int iy = 0;
    REQUIRE(g.cell_of(0.0, 0.05, &ix, &iy));
    CHECK(g.log_odds(ix, iy) == doctest::Approx(g.params().log_odds_min));
    REQUIRE(g.cell_of(0.75, 0.05, &ix, &iy));
    CHECK(g.log_odds(ix, iy) == doctest::Approx(g.params().log_odds_max));
    CHECK(g.free_cells() == 17);
    // A later ray through the occupied cell lowers it again (the map can change its mind).
    g.integrate_ray(0.5, 0.05, 0.95, 0.05, true);
    CHECK(g.log_odds(ix, iy) == doctest::Approx(g.params().log_odds_max + g.params().log_odds_miss));
}

TEST_CASE("bounds: cells outside the grid are skipped, the inside part of the ray is kept")
{
    OccupancyGrid g = small_grid();
    int ix = 0;
    int iy = 0;
    CHECK_FALSE(g.cell_of(-1.01, 0.0, &ix, &iy));
    CHECK_FALSE(g.cell_of(1.0, 0.0, &ix, &iy));
    CHECK_FALSE(g.cell_of(0.0, 0.5, &ix, &iy));
    CHECK_FALSE(g.cell_of(0.0, -0.51, &ix, &iy));
    CHECK_FALSE(g.cell_of(NAN, 0.0, &ix, &iy));
    REQUIRE(g.cell_of(-1.0, -0.5, &ix, &iy));
    CHECK(ix == 0);
    CHECK(iy == 0);
    REQUIRE(g.cell_of(0.999, 0.499, &ix, &iy));
    CHECK(ix == 19);
    CHECK(iy == 9);
    // From outside on the left to outside on the right: the whole row inside is free, nothing occupied.
    g.integrate_ray(-5.0, 0.05, 5.0, 0.05, true);
    CHECK(g.occupied_cells() == 0);
    REQUIRE(g.cell_of(0.0, 0.05, &ix, &iy));
    for (int x = 0; x < g.width_cells(); ++x) {
        CHECK(g.log_odds(x, iy) == doctest::Approx(g.params().log_odds_miss));
    }
    // Entirely outside: nothing changes; non-finite ends are ignored.
    g.clear();
    g.integrate_ray(-5.0, 3.0, 5.0, 3.0, true);
    g.integrate_ray(0.0, 0.0, INFINITY, 0.0, true);
    for (int y = 0; y < g.height_cells(); ++y) {
        for (int x = 0; x < g.width_cells(); ++x) {
            CHECK(g.log_odds(x, y) == 0.0f);
        }
    }
}

TEST_CASE("parameters are checked")
{
    struct Case {
        const char* name;
        void (*edit)(OccupancyGridParams*);
        const char* why;
    };
    const Case cases[] = {
        {"resolution", [](OccupancyGridParams* p) { p->resolution_m = 0; }, "resolution"},
        {"size", [](OccupancyGridParams* p) { p->size_x_m = 0.01; }, "at least one cell"},
        {"too many cells", [](OccupancyGridParams* p) { p->size_y_m = 1000; }, "cells a side"},
        {"origin", [](OccupancyGridParams* p) { p->origin_x_m = NAN; }, "origin"},
        {"hit", [](OccupancyGridParams* p) { p->log_odds_hit = -1; }, "log-odds"},
        {"thresholds", [](OccupancyGridParams* p) { p->free_thresh = 0.7; }, "thresholds"},
    };
    for (const Case& c : cases) {
        SUBCASE(c.name)
        {
            OccupancyGridParams p;
            c.edit(&p);
            OccupancyGrid g;
            std::string why;
            CHECK_FALSE(g.configure(p, &why));
            CHECK(why.find(c.why) != std::string::npos);
        }
    }
}

TEST_CASE("map_server output: PGM top row is the largest y, YAML has the six keys")
{
    OccupancyGrid g = small_grid();
    // Occupied cell in the top-left corner (x = -1.0..-0.9, y = 0.4..0.5), free cells below it.
    for (int i = 0; i < 5; ++i) {
        g.integrate_ray(-0.95, -0.45, -0.95, 0.45, true);
    }
    const std::string pgm = g.pgm();
    const std::string header = "P5\n20 10\n255\n";
    REQUIRE(pgm.size() == header.size() + 200);
    CHECK(pgm.substr(0, header.size()) == header);
    const auto px = [&](int row, int col) {
        return static_cast<unsigned char>(pgm[header.size() + static_cast<std::size_t>(row * 20 + col)]);
    };
    CHECK(px(0, 0) == 0); // occupied
    for (int row = 1; row < 10; ++row) {
        CHECK(px(row, 0) == 254); // free
    }
    CHECK(px(0, 1) == 205); // unknown
    CHECK(px(9, 19) == 205);
    const std::string yaml = g.yaml("map.pgm");
    for (const char* key : {"image: map.pgm\n", "resolution: 0.100000\n", "origin: [-1.000000, -0.500000, 0.0]\n",
             "negate: 0\n", "occupied_thresh: 0.650\n", "free_thresh: 0.196\n"}) {
        CAPTURE(key);
        CHECK(yaml.find(key) != std::string::npos);
    }
}
