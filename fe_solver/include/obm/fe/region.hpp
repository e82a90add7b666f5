#pragma once
// Boundary regions (Γ_D, Γ_N, Γ_c) as node sets, chosen in the scene by the
// selector syntax every program shares (obm/support/selector.hpp): a
// condition string, or a table of planes, box, condition, gmsh physical
// group and tolerance, all of which must hold.
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "obm/fe/mesh.hpp"
#include "obm/scene.hpp"

namespace obm::fe {

struct Region {
  std::string name;        // for messages: "scene.toml:31: fe.dirichlet[0].where"
  std::vector<int> nodes;  // sorted mesh node indices
  // Boundary faces whose nodes all lie in the region (for tractions).
  std::vector<int> faces;
};

// Reads the selector `key` of `table` and evaluates it on the mesh; an empty
// selection is a ConfigError naming the selector.
Region readRegion(scene::Table& table, std::string_view key, const Mesh& mesh,
                  const std::map<std::string, double>& constants);

}  // namespace obm::fe
