#pragma once
// Minimum-cost rectangular assignment (the Hungarian method in its shortest-augmenting-path form,
// O(n^2 m) for n <= m). Used by the CLEAR-MOT and IDF1 matching in metrics.cpp and by the optional
// one-to-one data association of the tracker. Entries at or above kForbidden are never assigned: a row
// whose only options are forbidden stays unassigned (-1). All work buffers are sized by reserve(), so
// solve() on problems up to the reserved size allocates nothing.
// Limits: costs are doubles; forbidden entries are modelled by a large finite cost, so real costs must
// stay well below kForbidden / (rows + cols).

#include <vector>

namespace ocellus::mot {

class Assignment {
public:
    static constexpr double kForbidden = 1e12;

    // Pre-sizes the buffers for problems of up to max_rows x max_cols.
    void reserve(int max_rows, int max_cols);

    // cost is row-major rows x cols. row_to_col[r] receives the column of row r or -1. Returns the
    // number of rows assigned. Grows the buffers (allocating) only beyond the reserved size.
    int solve(const double* cost, int rows, int cols, int* row_to_col);

private:
    std::vector<double> u_;
    std::vector<double> v_;
    std::vector<double> minv_;
    std::vector<double> transposed_;
    std::vector<int> p_;
    std::vector<int> way_;
    std::vector<int> col_to_row_;
    std::vector<char> used_;
    int capacity_rows_ = 0;
    int capacity_cols_ = 0;
};

} // namespace ocellus::mot
