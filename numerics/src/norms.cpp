#include "obm/support/norms.hpp"

#include <cmath>

namespace obm::support {

NamedValues errorNorms(const double* u, const double* reference, const double* weights, size_t points,
                       const std::string& against) {
  double e2 = 0, r2 = 0, ew2 = 0, rw2 = 0;
  for (size_t i = 0; i < points; ++i) {
    double ei = 0, ri = 0;
    for (int c = 0; c < 3; ++c) {
      const double e = u[3 * i + c] - reference[3 * i + c];
      ei += e * e;
      ri += reference[3 * i + c] * reference[3 * i + c];
    }
    e2 += ei, r2 += ri;
    ew2 += weights[i] * ei, rw2 += weights[i] * ri;
  }
  const std::string name = against.empty() ? "error_" : "error_" + against + "_";
  NamedValues out = {{name + "l2", std::sqrt(e2)}, {name + "weighted", std::sqrt(ew2)}};
  if (r2 > 0) {
    out.emplace_back(name + "l2_relative", std::sqrt(e2 / r2));
    out.emplace_back(name + "weighted_relative", std::sqrt(ew2 / rw2));
  }
  return out;
}

}  // namespace obm::support
