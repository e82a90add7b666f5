#pragma once
// Boundary regions (Γ_D, Γ_N, Γ_c) as node sets, chosen in the scene by an
// inline table of selectors, all of which must hold (intersection):
//   group = "name"          nodes of a gmsh physical group
//   x = c | [c1, c2, ...]   plane(s) x = c (likewise y, z); two axes give an edge
//   box = [x0,y0,z0,x1,y1,z1]
//   condition = "abs(x) > 17"  muParser condition in x, y, z (non-zero = inside)
//   tolerance = 1e-8        for planes and boxes, in length units (default 1e-8 × mesh size)
#include <string>
#include <vector>

#include "obm/fe/mesh.hpp"
#include "obm/scene.hpp"

namespace obm::fe {

struct Region {
  std::string name;        // for messages: "fe.dirichlet[0].where"
  std::vector<int> nodes;  // sorted mesh node indices
  // Boundary faces whose nodes all lie in the region (for tractions).
  std::vector<int> faces;
};

// Reads the selector table and evaluates it; an empty selection is a ConfigError.
Region readRegion(scene::Table& where, const Mesh& mesh);

}  // namespace obm::fe
