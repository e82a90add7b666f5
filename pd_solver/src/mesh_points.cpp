#include "obm/pd/mesh_points.hpp"

#include <gmsh.h>

#include <array>
#include <filesystem>
#include <map>

#include "obm/errors.hpp"

namespace obm::pd {
namespace {

double tetVolume(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  return std::abs((b - a).dot((c - a).cross(d - a))) / 6.0;
}

// Splits of the supported cells into tetrahedra (gmsh node ordering); the
// point is the volume-weighted centroid, its volume the sum (paper §4: points
// with volumes V_i, Σ V_i = |Ω_n|).
const std::vector<std::array<int, 4>>& tetsOf(int type) {
  static const std::vector<std::array<int, 4>> tet = {{0, 1, 2, 3}};
  static const std::vector<std::array<int, 4>> hex = {{0, 1, 3, 4}, {1, 2, 3, 6}, {1, 4, 5, 6},
                                                      {3, 4, 6, 7}, {1, 3, 4, 6}};
  static const std::vector<std::array<int, 4>> prism = {{0, 1, 2, 3}, {1, 2, 3, 4}, {2, 3, 4, 5}};
  static const std::vector<std::array<int, 4>> none;
  switch (type) {
    case 4:   // 4-node tetrahedron
    case 11:  // 10-node tetrahedron (corners first)
      return tet;
    case 5:   // 8-node hexahedron
    case 12:  // 27-node hexahedron
    case 17:  // 20-node hexahedron
      return hex;
    case 6:   // 6-node prism
      return prism;
    default:
      return none;
  }
}

}  // namespace

MeshCells readMeshCells(const std::string& file, const std::string& where) {
  MeshCells cells;
  if (!std::filesystem::is_regular_file(file)) throw ConfigError(where + ": mesh file not found: " + file);
  try {
    gmsh::initialize(0, nullptr, false);
    gmsh::option::setNumber("General.Terminal", 0);
    gmsh::open(file);
    std::vector<std::size_t> node_tags;
    std::vector<double> coordinates, parametric;
    gmsh::model::mesh::getNodes(node_tags, coordinates, parametric, -1, -1, false, false);
    std::map<std::size_t, Vec3> nodes;
    for (size_t k = 0; k < node_tags.size(); ++k)
      nodes[node_tags[k]] = Vec3(coordinates[3 * k], coordinates[3 * k + 1], coordinates[3 * k + 2]);
    std::vector<int> types;
    std::vector<std::vector<std::size_t>> element_tags, element_nodes;
    gmsh::model::mesh::getElements(types, element_tags, element_nodes, 3, -1);
    for (size_t t = 0; t < types.size(); ++t) {
      const auto& split = tetsOf(types[t]);
      if (split.empty()) {
        gmsh::finalize();
        throw ConfigError(where + ": " + file + ": unsupported 3D element type " +
                          std::to_string(types[t]) + " (tetrahedra, hexahedra, prisms are)");
      }
      std::string name;
      int dim = 0, order = 0, per_element = 0, primary = 0;
      std::vector<double> local;
      gmsh::model::mesh::getElementProperties(types[t], name, dim, order, per_element, local, primary);
      const size_t count = element_tags[t].size();
      for (size_t e = 0; e < count; ++e) {
        const std::size_t* ids = &element_nodes[t][e * size_t(per_element)];
        double volume = 0;
        Vec3 centroid = Vec3::Zero();
        for (const auto& tet : split) {
          const Vec3& a = nodes.at(ids[tet[0]]);
          const Vec3& b = nodes.at(ids[tet[1]]);
          const Vec3& c = nodes.at(ids[tet[2]]);
          const Vec3& d = nodes.at(ids[tet[3]]);
          const double v = tetVolume(a, b, c, d);
          volume += v;
          centroid += v * (a + b + c + d) / 4.0;
        }
        if (!(volume > 0)) {
          gmsh::finalize();
          throw ConfigError(where + ": " + file + ": element " + std::to_string(element_tags[t][e]) +
                            " has zero volume");
        }
        cells.centroid.push_back(centroid / volume);
        cells.volume.push_back(volume);
      }
    }
    gmsh::finalize();
  } catch (const ConfigError&) {
    throw;
  } catch (...) {
    std::string last;
    try {
      gmsh::logger::getLastError(last);
      gmsh::finalize();
    } catch (...) {
    }
    throw ConfigError(where + ": gmsh could not read " + file + (last.empty() ? "" : ": " + last));
  }
  if (cells.volume.empty()) throw ConfigError(where + ": " + file + " holds no 3D element");
  return cells;
}

}  // namespace obm::pd
