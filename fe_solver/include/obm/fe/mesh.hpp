#pragma once
// The FE mesh of the local domain Ω_l, built once through the gmsh API from
// the scene's [fe.mesh] table: a union of boxes meshed at run time, or a
// .geo/.msh file. One element type per mesh, one of ElementTypes (element.hpp).
#include <array>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "obm/fe/element.hpp"
#include "obm/scene.hpp"

namespace obm::fe {

inline int nodesPerElement(ElementType type) {
  return withElement(type, [](auto element) { return decltype(element)::kNodes; });
}
inline const char* elementName(ElementType type) {
  return withElement(type, [](auto element) { return decltype(element)::kName; });
}

// A boundary face (triangle or quadrangle), with its nodes in the order that
// gives the outward normal of the element it bounds.
struct BoundaryFace {
  std::vector<int> nodes;
  int element = -1;
};

struct Mesh {
  ElementType type = ElementType::kTet4;
  std::vector<std::array<double, 3>> nodes;
  std::vector<int> connectivity;  // nodesPerElement(type) per element
  std::vector<int> cell_region;   // gmsh volume entity tag of each element
  // Physical groups by name: the mesh nodes of every entity in the group.
  std::map<std::string, std::vector<int>> groups;
  std::vector<BoundaryFace> boundary_faces;

  size_t nodeCount() const { return nodes.size(); }
  size_t elementCount() const { return connectivity.size() / nodesPerElement(type); }
  const int* element(size_t e) const { return connectivity.data() + e * nodesPerElement(type); }
  // Lumped nodal volumes V_a = Σ_e |e| / n_e (for the weighted error, docs/design.md §2).
  std::vector<double> lumpedVolumes() const;
  double totalVolume() const;

  // Node coordinates (columns) and nodal values (3 per node) of element e
  // for element traits E == type.
  template <class E>
  Coordinates<E> coordinates(size_t e) const {
    Coordinates<E> X;
    const int* local = element(e);
    for (int a = 0; a < E::kNodes; ++a)
      for (int k = 0; k < 3; ++k) X(k, a) = nodes[local[a]][k];
    return X;
  }
  template <class E>
  NodalVector<E> displacements(size_t e, const Eigen::VectorXd& u) const {
    NodalVector<E> u_e;
    const int* local = element(e);
    for (int a = 0; a < E::kNodes; ++a)
      for (int k = 0; k < 3; ++k) u_e(3 * a + k) = u(3 * local[a] + k);
    return u_e;
  }
};

// Reads [fe.mesh] (relative file names resolve against `scene_dir`) and meshes.
Mesh readMesh(scene::Table& table, const std::filesystem::path& scene_dir);

// Computes faces that belong to exactly one element.
void findBoundaryFaces(Mesh& mesh);

// Node coordinates of element e as columns (3 × n).
Eigen::MatrixXd elementCoordinates(const Mesh& mesh, size_t e);
double elementVolume(const Mesh& mesh, size_t e);
// Strain (Voigt) at the element's reference centroid for nodal displacements
// u (3 per node, node-major).
Vector6 centroidStrain(const Mesh& mesh, size_t e, const Eigen::VectorXd& u);

}  // namespace obm::fe
