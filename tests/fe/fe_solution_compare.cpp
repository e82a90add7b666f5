// fe_solution_compare REFERENCE.h5 CANDIDATE.h5 RELATIVE_TOLERANCE
// Two fe_solver outputs of one scene: the same mesh and node tags, and
// displacement and stress equal to the tolerance relative to the reference's
// largest entry. Prints the measured differences; exit 1 when they are larger.
#include <algorithm>
#include <cmath>
#include <iostream>
#include <string>

#include "obm/support/field_file.hpp"

namespace {

double maxAbs(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m = std::max(m, std::abs(x));
  return m;
}

double relativeDifference(const std::vector<double>& reference, const std::vector<double>& candidate) {
  if (reference.size() != candidate.size()) return INFINITY;
  double d = 0;
  for (size_t i = 0; i < reference.size(); ++i) d = std::max(d, std::abs(reference[i] - candidate[i]));
  const double scale = maxAbs(reference);
  return scale > 0 ? d / scale : d;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::cerr << "usage: fe_solution_compare REFERENCE.h5 CANDIDATE.h5 RELATIVE_TOLERANCE\n";
    return 2;
  }
  try {
    const std::string reference = argv[1], candidate = argv[2];
    const double tolerance = std::stod(argv[3]);
    using obm::support::readDataset;
    bool ok = true;
    if (readDataset(reference, "/mesh/coordinates", 3) != readDataset(candidate, "/mesh/coordinates", 3)) {
      std::cout << "mesh coordinates differ\n";
      ok = false;
    }
    if (readDataset(reference, "/fields/node_tag", 1) != readDataset(candidate, "/fields/node_tag", 1)) {
      std::cout << "node tags differ\n";
      ok = false;
    }
    for (const auto& [field, columns] : {std::pair<std::string, size_t>{"displacement", 3}, {"stress", 6}}) {
      const auto r = readDataset(reference, "/fields/" + field, columns);
      const auto c = readDataset(candidate, "/fields/" + field, columns);
      const double difference = relativeDifference(r, c);
      std::cout << field << ": max |difference| / max |reference| = " << difference << " (tolerance "
                << tolerance << ", max |reference| = " << maxAbs(r) << ")\n";
      ok = ok && difference <= tolerance;
    }
    return ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::cerr << "fe_solution_compare: " << e.what() << "\n";
    return 2;
  }
}
