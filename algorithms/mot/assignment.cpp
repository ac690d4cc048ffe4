// Hungarian method, potentials form: rows are added one at a time and each is joined to the matching
// by a shortest augmenting path over reduced costs (Dijkstra-like scan of the columns), keeping the
// dual potentials u (rows) and v (columns) feasible. When there are more rows than columns the problem
// is solved transposed.

#include "mot/assignment.h"

#include <algorithm>
#include <limits>

namespace ocellus::mot {

void Assignment::reserve(int max_rows, int max_cols)
{
    const int n = std::max(max_rows, max_cols) + 1;
    u_.resize(n);
    v_.resize(n);
    minv_.resize(n);
    p_.resize(n);
    way_.resize(n);
    col_to_row_.resize(n);
    used_.resize(n);
    transposed_.resize(static_cast<std::size_t>(max_rows) * max_cols);
    capacity_rows_ = std::max(capacity_rows_, max_rows);
    capacity_cols_ = std::max(capacity_cols_, max_cols);
}

int Assignment::solve(const double* cost, int rows, int cols, int* row_to_col)
{
    for (int r = 0; r < rows; ++r) {
        row_to_col[r] = -1;
    }
    if (rows <= 0 || cols <= 0) {
        return 0;
    }
    if (rows > capacity_rows_ || cols > capacity_cols_ || transposed_.size() < static_cast<std::size_t>(rows) * cols) {
        reserve(std::max(rows, capacity_rows_), std::max(cols, capacity_cols_));
    }
    const bool transpose = rows > cols;
    const double* a = cost;
    int n = rows;
    int m = cols;
    if (transpose) {
        for (int r = 0; r < rows; ++r) {
            for (int c = 0; c < cols; ++c) {
                transposed_[static_cast<std::size_t>(c) * rows + r] = cost[static_cast<std::size_t>(r) * cols + c];
            }
        }
        a = transposed_.data();
        n = cols;
        m = rows;
    }
    constexpr double kInf = std::numeric_limits<double>::infinity();
    std::fill(u_.begin(), u_.begin() + n + 1, 0.0);
    std::fill(v_.begin(), v_.begin() + m + 1, 0.0);
    std::fill(p_.begin(), p_.begin() + m + 1, 0);
    std::fill(way_.begin(), way_.begin() + m + 1, 0);
    // 1-based: p_[j] is the row (1..n) matched to column j, p_[0] the row being inserted.
    for (int i = 1; i <= n; ++i) {
        p_[0] = i;
        int j0 = 0;
        std::fill(minv_.begin(), minv_.begin() + m + 1, kInf);
        std::fill(used_.begin(), used_.begin() + m + 1, 0);
        do {
            used_[j0] = 1;
            const int i0 = p_[j0];
            double delta = kInf;
            int j1 = 0;
            const double* row = a + static_cast<std::size_t>(i0 - 1) * m;
            for (int j = 1; j <= m; ++j) {
                if (used_[j]) {
                    continue;
                }
                const double cur = std::min(row[j - 1], kForbidden) - u_[i0] - v_[j];
                if (cur < minv_[j]) {
                    minv_[j] = cur;
                    way_[j] = j0;
                }
                if (minv_[j] < delta) {
                    delta = minv_[j];
                    j1 = j;
                }
            }
            for (int j = 0; j <= m; ++j) {
                if (used_[j]) {
                    u_[p_[j]] += delta;
                    v_[j] -= delta;
                } else {
                    minv_[j] -= delta;
                }
            }
            j0 = j1;
        } while (p_[j0] != 0);
        do {
            const int j1 = way_[j0];
            p_[j0] = p_[j1];
            j0 = j1;
        } while (j0 != 0);
    }
    int assigned = 0;
    for (int j = 1; j <= m; ++j) {
        if (p_[j] == 0) {
            continue;
        }
        const int i = p_[j] - 1;
        const int jj = j - 1;
        const int r = transpose ? jj : i;
        const int c = transpose ? i : jj;
        if (cost[static_cast<std::size_t>(r) * cols + c] >= kForbidden) {
            continue;
        }
        row_to_col[r] = c;
        ++assigned;
    }
    return assigned;
}

} // namespace ocellus::mot
