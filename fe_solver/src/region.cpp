#include "obm/fe/region.hpp"

#include <algorithm>
#include <cmath>

#include "obm/errors.hpp"
#include "obm/support/selector.hpp"

namespace obm::fe {
namespace {

double meshDiameter(const Mesh& mesh) {
  std::array<double, 3> lo = mesh.nodes[0], hi = mesh.nodes[0];
  for (const auto& p : mesh.nodes)
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], p[k]);
      hi[k] = std::max(hi[k], p[k]);
    }
  return std::sqrt(std::pow(hi[0] - lo[0], 2) + std::pow(hi[1] - lo[1], 2) + std::pow(hi[2] - lo[2], 2));
}

// The nodes of a physical group; an unknown or empty group names the known ones.
std::vector<char> groupNodes(const support::Selector& selector, const Mesh& mesh) {
  const std::string& name = *selector.group();
  auto it = mesh.groups.find(name);
  if (it == mesh.groups.end() || it->second.empty()) {
    std::string known;
    for (const auto& [g, nodes] : mesh.groups) known += (known.empty() ? "" : ", ") + ("'" + g + "'");
    selector.fail("physical group '" + name + "' " + (it == mesh.groups.end() ? "does not exist" : "is empty") +
                  " in the mesh (groups: " + (known.empty() ? "none" : known) + ")");
  }
  std::vector<char> in_group(mesh.nodeCount(), 0);
  for (int a : it->second) in_group[a] = 1;
  return in_group;
}

}  // namespace

Region readRegion(scene::Table& table, std::string_view key, const Mesh& mesh,
                  const std::map<std::string, double>& constants) {
  support::Selector selector(table, key, constants, support::Selector::Groups::kAllowed);
  selector.setDefaultTolerance(1e-8 * meshDiameter(mesh));
  Region region;
  region.name = selector.location();
  std::vector<char> selected(mesh.nodeCount(), 1);
  if (selector.group()) selected = groupNodes(selector, mesh);
  for (size_t a = 0; a < mesh.nodeCount(); ++a)
    if (selected[a] && selector.contains(mesh.nodes[a])) region.nodes.push_back(static_cast<int>(a));
  if (region.nodes.empty()) selector.fail("selects no mesh nodes (check coordinates and tolerance)");
  std::vector<char> in_region(mesh.nodeCount(), 0);
  for (int a : region.nodes) in_region[a] = 1;
  for (size_t f = 0; f < mesh.boundary_faces.size(); ++f) {
    bool all = true;
    for (int a : mesh.boundary_faces[f].nodes) all = all && in_region[a];
    if (all) region.faces.push_back(static_cast<int>(f));
  }
  return region;
}

}  // namespace obm::fe
