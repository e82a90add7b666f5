#include "scene_settings.hpp"

#include <cmath>
#include <filesystem>
#include <sstream>

#include "obm/numbers.hpp"
#include "obm/pd/family.hpp"
#include "obm/pd/solver_path.hpp"
#include "growth_settings.hpp"

namespace obm::pd {
namespace {

Vec3 vec3(scene::Table& table, std::string_view key) {
  auto v = table.numbers(key, 3);
  return Vec3(v[0], v[1], v[2]);
}

Box readBox(scene::Table& table) {
  Box box{vec3(table, "min"), vec3(table, "max")};
  for (int k = 0; k < 3; ++k)
    if (!(box.min[k] < box.max[k])) table.fail("max", "must exceed min in every component");
  return box;
}

// h, δ, ω and the quadrature; then the quadrature rule and the constants they
// give, which the influence expression's check already uses.
void readLatticeKeys(scene::Table& pd, const std::string& file, Settings& s) {
  s.spacing = pd.positiveNumber("spacing");
  s.horizon = pd.positiveNumber("horizon");
  if (s.horizon < s.spacing)
    pd.fail("horizon", "must be at least the spacing h = " + std::to_string(s.spacing) +
                           " (found " + std::to_string(s.horizon) + "): families would be empty");
  const std::string influence = pd.choice(
      "influence", {"smooth", "constant", "inverse_distance", "parabolic_decay", "gaussian", "expression"},
      "smooth");
  s.influence = influence == "smooth"             ? InfluenceKind::kSmooth
                : influence == "constant"         ? InfluenceKind::kConstant
                : influence == "inverse_distance" ? InfluenceKind::kInverseDistance
                : influence == "parabolic_decay"  ? InfluenceKind::kParabolicDecay
                : influence == "gaussian"         ? InfluenceKind::kGaussian
                                                  : InfluenceKind::kExpression;
  s.quadrature =
      pd.choice("quadrature", {"full", "partial"}, "full") == "full" ? QuadratureKind::kFull
                                                                     : QuadratureKind::kPartial;
  s.deriveQuadratureAndConstants();
  readInfluenceExpression(pd, file, s);
  s.surface_correction = pd.choice("surface_correction", {"none", "position_aware"}, "none") == "none"
                             ? SurfaceCorrection::kNone
                             : SurfaceCorrection::kPositionAware;
}

// The solver path with its stopping rule and memory limit, the constraints
// file and how it acts, the reference solution.
void readRunKeys(scene::Table& pd, Settings& s) {
  s.solver = readSolver(pd);  // null for "auto": chosen once the body is measured
  s.cg_tolerance = pd.positiveNumber("cg_tolerance", 1e-12);
  s.cg_max_iterations = pd.positiveInteger("cg_max_iterations", 20000);
  s.memory_limit_gib = pd.positiveNumber("memory_limit_gib", 16.0);
  s.constraint_mode =
      pd.choice("constraint_mode", {"displacement", "force"}, "displacement") == "displacement"
          ? ConstraintMode::kDisplacement
          : ConstraintMode::kForce;
  s.constraints_file = pd.text("constraints_file", "");
  s.force_where = pd.text("force_where", "1");
  s.reference_file = pd.text("reference", "");
  s.reference_tolerance = pd.positiveNumber("reference_tolerance", s.spacing / 1000);
}

// Before the mesh is read for a named path; after the choice for "auto".
void refuseMeshFor(scene::Table& pd, const std::string& mesh_file, const SolverOptions& solver) {
  if (!mesh_file.empty() && solver.needsLattice())
    pd.fail("solver", solver.name() + " needs a regular lattice ([[pd.boxes]]), not a mesh; use \"matrix_free\"");
}

void readHoles(scene::Table& pd, Settings& s) {
  for (auto& t : pd.tables("holes")) {
    const std::string shape = t.choice("shape", {"box", "cylinder"});
    if (shape == "box") {
      s.box_holes.push_back(readBox(t));
    } else {
      Cylinder c{vec3(t, "base"), vec3(t, "axis"), t.positiveNumber("radius")};
      if (c.axis.norm() == 0) t.fail("axis", "must be a non-zero vector");
      s.cylinder_holes.push_back(c);
    }
    t.finish();
  }
}

// [[pd.boxes]] or pd.mesh (exactly one of them), then [[pd.holes]].
void readBody(SceneSettings& read) {
  scene::Table& pd = read.pd;
  Settings& s = read.settings;
  auto box_tables = pd.tables("boxes");
  read.mesh_file = pd.text("mesh", "");
  const bool mesh = !read.mesh_file.empty();
  if (box_tables.empty() != mesh)
    pd.fail(mesh ? "mesh" : "boxes",
            "give either [[pd.boxes]] (a lattice) or mesh = \"file.msh\" (element centroids)");
  if (mesh && s.quadrature == QuadratureKind::kPartial)
    pd.fail("quadrature", "partial volumes need a regular lattice ([[pd.boxes]]), not a mesh");
  if (s.solver) refuseMeshFor(pd, read.mesh_file, *s.solver);
  for (auto& t : box_tables) {
    s.boxes.push_back(readBox(t));
    t.finish();
  }
  readHoles(pd, s);
}

void readBondFilters(scene::Table& pd, const std::string& file, Settings& s) {
  for (auto& t : pd.tables("bond_filters")) {
    Rectangle r{vec3(t, "origin"), vec3(t, "edge_a"), vec3(t, "edge_b"), ""};
    if (r.edge_a.norm() == 0 || r.edge_b.norm() == 0)
      t.fail("edge_a", "edges of a bond filter must be non-zero");
    if (std::abs(r.edge_a.dot(r.edge_b)) > 1e-12 * r.edge_a.norm() * r.edge_b.norm())
      t.fail("edge_b", "edges of a bond filter rectangle must be orthogonal");
    std::ostringstream name;
    name << file << ":" << t.lineOf("origin") << ": " << t.path();
    r.name = name.str();
    s.bond_filters.push_back(r);
    t.finish();
  }
}

// The boxes' bounding box and its cells: the lattice is anchored at its
// corner, so a spacing that does not divide its extent would move the body's
// faces by up to h/2. N is bounded by the boxes' volumes.
void measureLattice(SceneSettings& read) {
  const Settings& s = read.settings;
  Box& bound = read.bound;
  bound = s.boxes.front();
  double volume_sum = 0;
  for (const Box& b : s.boxes) {
    bound.min = bound.min.cwiseMin(b.min);
    bound.max = bound.max.cwiseMax(b.max);
    volume_sum += (b.max - b.min).prod();
  }
  read.point_estimate = volume_sum / std::pow(s.spacing, 3);
  for (int k = 0; k < 3; ++k) {
    const double cells = (bound.max[k] - bound.min[k]) / s.spacing;
    if (std::abs(cells - std::round(cells)) > 1e-6 * std::max(1.0, cells)) {
      std::ostringstream msg;
      msg << "does not divide the extent of pd.boxes in " << "xyz"[k] << " (" << bound.max[k] - bound.min[k]
          << " = " << cells << " spacings); the lattice would not end on the body's faces";
      read.pd.fail("spacing", msg.str());
    }
    read.lattice_dims[size_t(k)] = std::max(1LL, (long long)std::llround(cells));
  }
}

// The mesh's cells (N is their count), or the lattice's extent.
void measureBody(SceneSettings& read) {
  if (read.mesh_file.empty()) {
    measureLattice(read);
    return;
  }
  std::filesystem::path path = read.mesh_file;
  if (path.is_relative()) path = std::filesystem::path(read.scene_file).parent_path() / path;
  read.cells = readMeshCells(path.string(),
                             read.scene_file + ":" + std::to_string(read.pd.lineOf("mesh")) + ": pd.mesh");
  read.point_estimate = double(read.cells.volume.size());
}

// solver = "auto" chosen from the body's shape; then the memory the path
// would take is refused before anything is allocated. The regions are not
// known yet: this bound counts the points and their families only (the
// direct path's matrix is checked once the free points are counted).
void choosePathAndCheckMemory(SceneSettings& read, RunMode mode) {
  scene::Table& pd = read.pd;
  Settings& s = read.settings;
  const bool lattice = read.mesh_file.empty();
  if (!s.solver) {
    SceneShape shape{lattice, read.point_estimate, read.lattice_dims, mode == RunMode::kCoupled};
    shape.bond_failure = s.growth != nullptr;
    SolverChoice choice = chooseSolver(pd, s, shape);
    s.solver = std::move(choice.solver);
    s.solver_choice = std::move(choice.reason);
    refuseMeshFor(pd, read.mesh_file, *s.solver);
  }
  if (s.surface_correction != SurfaceCorrection::kNone)
    if (const std::string why = s.solver->surfaceCorrectionRefusal(); !why.empty())
      pd.fail("surface_correction", "\"position_aware\" is not available with solver = \"" + s.solver->name() +
                                        "\": " + why + "; use \"direct\" or \"matrix_free\"");
  const double n_estimate = read.point_estimate;
  const double bytes = estimateMemoryBytes(n_estimate, s, 0, read.lattice_dims);
  if (lattice)
    if (const std::string refusal = s.solver->latticeRefusal(s, read.lattice_dims); !refusal.empty())
      pd.fail("spacing", refusal);
  if (bytes > s.memory_limit_gib * kBytesPerGiB || n_estimate > 2e9) {
    std::ostringstream msg;
    msg << "about " << n_estimate << " points with δ/h = " << s.horizon / s.spacing;
    msg << s.solver->memoryDetail(s, read.lattice_dims);
    msg << " would need about " << bytes / kBytesPerGiB << " GiB (limit memory_limit_gib = "
        << s.memory_limit_gib << "); use a larger spacing or a smaller body" << s.solver->lighterAdvice();
    pd.fail("spacing", msg.str());
  }
}

// Body force: [pd] body_force, else [exact] body_force, else zero; [exact] u.
void readFieldExpressions(SceneSettings& read, std::optional<scene::Table>& exact_table) {
  const auto& constants = read.settings.constants;
  if (exact_table && exact_table->has("body_force"))
    read.body_force.emplace(exact_table->vectorExpression("body_force", constants));
  if (read.pd.has("body_force")) read.body_force.emplace(read.pd.vectorExpression("body_force", constants));
  if (exact_table && exact_table->has("u")) read.exact.emplace(exact_table->vectorExpression("u", constants));
}

void readRegions(SceneSettings& read) {
  const auto& constants = read.settings.constants;
  for (auto& t : read.pd.tables("regions")) {
    const std::string kind = t.choice("kind", {"free", "dirichlet", "control"});
    Region region = kind == "free"        ? Region::kFree
                    : kind == "dirichlet" ? Region::kDirichlet
                                          : Region::kControl;
    support::Selector selector(t, "where", constants, support::Selector::Groups::kRefused);
    std::optional<VectorExpression> values;
    if (t.has("u")) {
      if (region != Region::kDirichlet) t.fail("u", "only a dirichlet region takes values u");
      values.emplace(t.vectorExpression("u", constants));
    } else if (region == Region::kDirichlet && !read.exact) {
      t.fail("u", "a dirichlet region needs values u = [..] or an [exact] u");
    }
    read.regions.push_back({region, std::move(selector), std::move(values)});
    t.finish();
  }
}

void readOverlaps(SceneSettings& read) {
  for (auto& t : read.pd.tables("overlap")) {
    read.overlap.emplace_back(t, "where", read.settings.constants, support::Selector::Groups::kRefused);
    t.finish();
  }
}

}  // namespace

SceneSettings readSceneSettings(scene::Scene& scene, RunMode mode) {
  Material material;
  {
    auto material_table = scene.requireSection("material");
    material = Material::read(material_table);
  }
  // [exact] is shared with the FE side: PD reads what it needs once its
  // constants (h, delta) are known; its keys are checked by Scene::checkTopLevel.
  std::optional<scene::Table> exact_table = scene.section("exact");

  SceneSettings read(scene.requireSection("pd"), scene.fileName());
  read.settings.material = std::move(material);
  readLatticeKeys(read.pd, read.scene_file, read.settings);
  readRunKeys(read.pd, read.settings);
  readGrowthTables(read.pd, read.settings, mode);
  read.reference_line = read.pd.lineOf("reference");
  // Evaluated only after the solve (output.cpp): checked here.
  read.pd.checkExpressions("force_where", read.settings.constants);
  readBody(read);
  readBondFilters(read.pd, read.scene_file, read.settings);
  measureBody(read);
  choosePathAndCheckMemory(read, mode);
  readFieldExpressions(read, exact_table);
  readRegions(read);
  readOverlaps(read);
  read.pd.finish();
  if (mode == RunMode::kCoupled && read.overlap.empty())
    read.pd.fail("overlap", "coupled mode needs an overlap ([[pd.overlap]] where = ...)");
  return read;
}

}  // namespace obm::pd
