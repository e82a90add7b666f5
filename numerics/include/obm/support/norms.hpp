#pragma once
// Errors of a discrete displacement field against a reference, under the
// names every program reports (the coordinator prefixes the role):
//   error_l2                   ‖u − r‖ over all components (paper eq. 13)
//   error_weighted             (Σ_i w_i |u_i − r_i|²)^½, w_i the point's volume
//   error_l2_relative          error_l2 / ‖r‖          (only when ‖r‖ > 0)
//   error_weighted_relative    error_weighted / (Σ_i w_i |r_i|²)^½
// Against something other than the exact solution, `against` goes after
// "error_": error_reference_l2_relative, ...
#include <string>
#include <utility>
#include <vector>

namespace obm::support {

using NamedValues = std::vector<std::pair<std::string, double>>;

// u and reference hold 3 values per point, weights one.
NamedValues errorNorms(const double* u, const double* reference, const double* weights, size_t points,
                       const std::string& against = "");

}  // namespace obm::support
