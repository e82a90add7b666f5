#pragma once
// The order of points along a Morton (Z-order) curve: both solvers cut it
// into one contiguous block per MPI rank (docs/parallel.md).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <vector>

namespace obm::support {

namespace detail {
// Spreads the 21 low bits of v to every third bit (a 63-bit Morton key).
inline std::uint64_t spreadBits(std::uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffULL;
  v = (v | v << 16) & 0x1f0000ff0000ffULL;
  v = (v | v << 8) & 0x100f00f00f00f00fULL;
  v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
  v = (v | v << 2) & 0x1249249249249249ULL;
  return v;
}
}  // namespace detail

// The indices 0 … n−1 of `points` (each indexable by [0], [1], [2]) sorted
// along the curve, equal keys in index order. One scale for all axes keeps
// the curve's cells cubic, so a long bar is cut across its length.
template <class Points>
std::vector<std::size_t> mortonOrder(const Points& points) {
  const std::size_t n = points.size();
  double low[3], high[3];
  for (int k = 0; k < 3; ++k) low[k] = std::numeric_limits<double>::max(), high[k] = -low[k];
  for (const auto& p : points)
    for (int k = 0; k < 3; ++k) low[k] = std::min(low[k], double(p[k])), high[k] = std::max(high[k], double(p[k]));
  double extent = 1e-300;
  for (int k = 0; k < 3; ++k) extent = std::max(extent, high[k] - low[k]);
  std::vector<std::uint64_t> key(n);
  for (std::size_t i = 0; i < n; ++i) {
    std::uint64_t code = 0;
    for (int k = 0; k < 3; ++k) {
      const double t = (double(points[i][k]) - low[k]) / extent;
      code |= detail::spreadBits(std::uint64_t(std::llround(t * double((1 << 21) - 1)))) << k;
    }
    key[i] = code;
  }
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t(0));
  std::stable_sort(order.begin(), order.end(), [&key](std::size_t a, std::size_t b) { return key[a] < key[b]; });
  return order;
}

}  // namespace obm::support
