#pragma once
// PD points from a gmsh mesh: element centroids with element volumes.
#include <string>
#include <vector>

#include "obm/pd/discretization.hpp"

namespace obm::pd {

struct MeshCells {
  std::vector<Vec3> centroid;
  std::vector<double> volume;
};

// Reads the 3D elements of `file` (tetrahedra, hexahedra, prisms); errors are
// ConfigErrors prefixed with `where` (the scene key).
MeshCells readMeshCells(const std::string& file, const std::string& where);

}  // namespace obm::pd
