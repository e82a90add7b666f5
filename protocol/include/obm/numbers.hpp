#pragma once
// Numbers every program spells the same way, written once.
#include <algorithm>
#include <limits>

namespace obm {

constexpr double kBytesPerMiB = 1024.0 * 1024.0;
constexpr double kBytesPerGiB = 1024.0 * kBytesPerMiB;

// x, or the smallest positive normal double when x is below it: a divisor
// that cannot be zero (the norm of a vector that is exactly zero).
inline double positiveFloor(double x) { return std::max(x, std::numeric_limits<double>::min()); }

}  // namespace obm
