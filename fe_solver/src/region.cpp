#include "obm/fe/region.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include "obm/errors.hpp"
#include "obm/expression.hpp"

namespace obm::fe {
namespace {

// A number or an array of numbers: the selector "x = c" or "x = [c1, c2]".
std::optional<std::vector<double>> readPlanes(scene::Table& where, std::string_view key) {
  if (!where.has(key)) return std::nullopt;
  try {
    return where.numbers(key);
  } catch (const ConfigError&) {
    return std::vector<double>{where.number(key)};
  }
}

double meshDiameter(const Mesh& mesh) {
  std::array<double, 3> lo = mesh.nodes[0], hi = mesh.nodes[0];
  for (const auto& p : mesh.nodes)
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], p[k]);
      hi[k] = std::max(hi[k], p[k]);
    }
  return std::sqrt(std::pow(hi[0] - lo[0], 2) + std::pow(hi[1] - lo[1], 2) + std::pow(hi[2] - lo[2], 2));
}

}  // namespace

Region readRegion(scene::Table& where, const Mesh& mesh) {
  Region region;
  region.name = where.path();
  const double tol = where.positiveNumber("tolerance", 1e-8 * meshDiameter(mesh));
  std::vector<char> selected(mesh.nodeCount(), 1);
  bool any_selector = false;

  if (where.has("group")) {
    any_selector = true;
    std::string name = where.text("group");
    auto it = mesh.groups.find(name);
    if (it == mesh.groups.end() || it->second.empty()) {
      std::string known;
      for (const auto& [g, nodes] : mesh.groups)
        known += (known.empty() ? "" : ", ") + ("'" + g + "'");
      where.fail("group", "physical group '" + name + "' " +
                              (it == mesh.groups.end() ? "does not exist" : "is empty") +
                              " in the mesh (groups: " + (known.empty() ? "none" : known) + ")");
    }
    std::vector<char> in_group(mesh.nodeCount(), 0);
    for (int a : it->second) in_group[a] = 1;
    for (size_t a = 0; a < mesh.nodeCount(); ++a) selected[a] &= in_group[a];
  }
  const char* axes[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    auto planes = readPlanes(where, axes[k]);
    if (!planes) continue;
    any_selector = true;
    for (size_t a = 0; a < mesh.nodeCount(); ++a) {
      bool on = false;
      for (double c : *planes) on = on || std::abs(mesh.nodes[a][k] - c) <= tol;
      selected[a] &= on;
    }
  }
  if (where.has("box")) {
    any_selector = true;
    std::vector<double> b = where.numbers("box", 6);
    for (size_t a = 0; a < mesh.nodeCount(); ++a) {
      bool in = true;
      for (int k = 0; k < 3; ++k)
        in = in && mesh.nodes[a][k] >= b[k] - tol && mesh.nodes[a][k] <= b[3 + k] + tol;
      selected[a] &= in;
    }
  }
  if (where.has("condition")) {
    any_selector = true;
    Expression condition(where.text("condition"), {}, region.name + ".condition");
    for (size_t a = 0; a < mesh.nodeCount(); ++a)
      selected[a] &= condition(mesh.nodes[a][0], mesh.nodes[a][1], mesh.nodes[a][2]) != 0.0;
  }
  where.finish();
  if (!any_selector) where.fail("", "give at least one selector: group, x, y, z, box or condition");

  for (size_t a = 0; a < mesh.nodeCount(); ++a)
    if (selected[a]) region.nodes.push_back(static_cast<int>(a));
  if (region.nodes.empty()) where.fail("", "selects no mesh nodes (check coordinates and tolerance)");
  for (size_t f = 0; f < mesh.boundary_faces.size(); ++f) {
    bool all = true;
    for (int a : mesh.boundary_faces[f].nodes) all = all && selected[a];
    if (all) region.faces.push_back(static_cast<int>(f));
  }
  return region;
}

}  // namespace obm::fe
