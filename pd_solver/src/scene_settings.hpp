#pragma once
// The first half of readDiscretization: what a scene's [material], [exact]
// and [pd] say, read and validated once, every key with its error, before any
// point exists. discretization.cpp builds the points from it.
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "obm/expression.hpp"
#include "obm/pd/discretization.hpp"
#include "obm/pd/mesh_points.hpp"
#include "obm/scene.hpp"
#include "obm/support/selector.hpp"

namespace obm::pd {

// A [[pd.regions]] entry: its kind, where it holds and its values u (a
// dirichlet region without u takes [exact] u).
struct RegionEntry {
  Region region;
  support::Selector selector;
  std::optional<VectorExpression> values;
};

struct SceneSettings {
  SceneSettings(scene::Table pd_table, std::string file) : pd(std::move(pd_table)), scene_file(std::move(file)) {}

  scene::Table pd;         // [pd], read to the end (finished); its fail() names a key
  std::string scene_file;  // relative files (mesh, reference) are found beside it
  Settings settings;
  // The body: a mesh's cells, or the lattice anchored at the boxes' bounding
  // box corner with lattice_dims cells.
  std::string mesh_file;  // empty: a lattice from [[pd.boxes]]
  MeshCells cells;
  Box bound;
  std::array<long long, 3> lattice_dims{1, 1, 1};
  double point_estimate = 0;  // an upper bound before the holes are cut
  // [pd] body_force, else [exact] body_force; [exact] u.
  std::optional<VectorExpression> body_force;
  std::optional<VectorExpression> exact;
  std::vector<RegionEntry> regions;          // in scene order: later entries override earlier ones
  std::vector<support::Selector> overlap;
  int reference_line = 0;  // of pd.reference, for its messages
};

// Reads and checks everything a build needs; the memory estimate and the
// choice of solver = "auto" included. In coupled mode the overlap must be given.
SceneSettings readSceneSettings(scene::Scene& scene, RunMode mode);

}  // namespace obm::pd
