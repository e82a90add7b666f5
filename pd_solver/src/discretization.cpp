#include "obm/pd/discretization.hpp"

#include "obm/pd/output.hpp"

#include <cmath>
#include <memory>
#include <optional>
#include <sstream>

#include "obm/errors.hpp"
#include "obm/numbers.hpp"
#include "obm/expression.hpp"
#include "obm/pd/family.hpp"
#include "obm/pd/lattice.hpp"
#include "obm/pd/mesh_points.hpp"
#include "obm/pd/solver_path.hpp"
#include "obm/support/selector.hpp"
#include <filesystem>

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

}  // namespace

bool Box::contains(const Vec3& x) const {
  return (x.array() >= min.array()).all() && (x.array() <= max.array()).all();
}

bool Cylinder::contains(const Vec3& x) const {
  const double length2 = axis.squaredNorm();
  const double t = (x - base).dot(axis) / length2;
  if (t < 0 || t > 1) return false;
  return (x - base - t * axis).squaredNorm() <= radius * radius;
}

bool Rectangle::cuts(const Vec3& x_i, const Vec3& x_j) const {
  const Vec3 normal = edge_a.cross(edge_b);
  const double s_i = normal.dot(x_i - origin);
  const double s_j = normal.dot(x_j - origin);
  // Same side (or both in the plane): the segment does not cross the rectangle.
  if (s_i * s_j > 0 || (s_i == 0 && s_j == 0)) return false;
  const double t = s_i / (s_i - s_j);
  const Vec3 p = x_i + t * (x_j - x_i) - origin;
  const double a = p.dot(edge_a) / edge_a.squaredNorm();
  const double b = p.dot(edge_b) / edge_b.squaredNorm();
  // The edges belong to the rectangle, with a margin far above round-off and
  // far below a lattice spacing: a crossing exactly on an edge must not be
  // cut for a bond and kept for its mirror image (bar at h = 1/3).
  constexpr double kEdge = 1e-9;
  return a >= -kEdge && a <= 1 + kEdge && b >= -kEdge && b <= 1 + kEdge;
}

void Settings::deriveQuadratureAndConstants() {
  quadrature_rule = Quadrature{quadrature, horizon, spacing};
  constants = material.constants();
  constants["h"] = spacing;
  constants["delta"] = horizon;
}

size_t PointCloud::count(Region r) const {
  size_t n = 0;
  for (Region q : region) n += q == r;
  return n;
}

size_t PointCloud::overlapCount() const {
  size_t n = 0;
  for (char c : in_overlap) n += c != 0;
  return n;
}

double estimateMemoryBytes(double point_count, const Settings& settings, size_t free_count,
                           const std::array<long long, 3>& lattice_dims) {
  return settings.solver->memoryBytes(settings, {point_count, free_count, lattice_dims});
}

Discretization readDiscretization(scene::Scene& scene, RunMode mode, bool build_points) {
  Discretization result;
  Settings& s = result.settings;
  {
    auto material = scene.requireSection("material");
    s.material = Material::read(material);
  }
  // [exact] is shared with the FE side: PD reads what it needs once its
  // constants (h, delta) are known; its keys are checked by Scene::checkTopLevel.
  std::optional<scene::Table> exact_table = scene.section("exact");

  auto pd = scene.requireSection("pd");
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
  readInfluenceExpression(pd, scene.fileName(), s);
  s.solver = readSolver(pd);  // null for "auto": chosen below, from the scene's shape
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
  const int reference_line = pd.lineOf("reference");

  const std::map<std::string, double>& constants = s.constants;
  pd.checkExpressions("force_where", constants);  // evaluated only after the solve (output.cpp)

  auto box_tables = pd.tables("boxes");
  const std::string mesh_file = pd.text("mesh", "");
  if (box_tables.empty() == mesh_file.empty())
    pd.fail(mesh_file.empty() ? "boxes" : "mesh",
            "give either [[pd.boxes]] (a lattice) or mesh = \"file.msh\" (element centroids)");
  if (!mesh_file.empty() && s.quadrature == QuadratureKind::kPartial)
    pd.fail("quadrature", "partial volumes need a regular lattice ([[pd.boxes]]), not a mesh");
  // Before the mesh is read for a named path; after the choice for "auto".
  auto refuseMeshFor = [&](const SolverOptions& solver) {
    if (!mesh_file.empty() && solver.needsLattice())
      pd.fail("solver", solver.name() + " needs a regular lattice ([[pd.boxes]]), not a mesh; use \"matrix_free\"");
  };
  if (s.solver) refuseMeshFor(*s.solver);
  for (auto& t : box_tables) {
    s.boxes.push_back(readBox(t));
    t.finish();
  }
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
  for (auto& t : pd.tables("bond_filters")) {
    Rectangle r{vec3(t, "origin"), vec3(t, "edge_a"), vec3(t, "edge_b"), ""};
    if (r.edge_a.norm() == 0 || r.edge_b.norm() == 0)
      t.fail("edge_a", "edges of a bond filter must be non-zero");
    if (std::abs(r.edge_a.dot(r.edge_b)) > 1e-12 * r.edge_a.norm() * r.edge_b.norm())
      t.fail("edge_b", "edges of a bond filter rectangle must be orthogonal");
    std::ostringstream name;
    name << scene.fileName() << ":" << t.lineOf("origin") << ": " << t.path();
    r.name = name.str();
    s.bond_filters.push_back(r);
    t.finish();
  }

  // Memory: refuse before allocating (upper bound N from the box volumes, or
  // the element count of the mesh).
  MeshCells cells;
  Box bound;
  std::array<long long, 3> lattice_dims{1, 1, 1};
  double n_estimate = 0;
  if (!mesh_file.empty()) {
    std::filesystem::path path = mesh_file;
    if (path.is_relative()) path = std::filesystem::path(scene.fileName()).parent_path() / path;
    cells = readMeshCells(path.string(), scene.fileName() + ":" + std::to_string(pd.lineOf("mesh")) +
                                             ": pd.mesh");
    n_estimate = double(cells.volume.size());
  } else {
    bound = s.boxes.front();
    double volume_sum = 0;
    for (const Box& b : s.boxes) {
      bound.min = bound.min.cwiseMin(b.min);
      bound.max = bound.max.cwiseMax(b.max);
      volume_sum += (b.max - b.min).prod();
    }
    n_estimate = volume_sum / std::pow(s.spacing, 3);
    // The lattice is anchored at the bounding box's corner: a spacing that
    // does not divide its extent would move the body's faces by up to h/2.
    for (int k = 0; k < 3; ++k) {
      const double cells = (bound.max[k] - bound.min[k]) / s.spacing;
      if (std::abs(cells - std::round(cells)) > 1e-6 * std::max(1.0, cells)) {
        std::ostringstream msg;
        msg << "does not divide the extent of pd.boxes in " << "xyz"[k] << " ("
            << bound.max[k] - bound.min[k] << " = " << cells
            << " spacings); the lattice would not end on the body's faces";
        pd.fail("spacing", msg.str());
      }
      lattice_dims[size_t(k)] = std::max(1LL, (long long)std::llround(cells));
    }
  }
  if (!s.solver) {
    SolverChoice choice = chooseSolver(pd, s, {mesh_file.empty(), n_estimate, lattice_dims, mode == RunMode::kCoupled});
    s.solver = std::move(choice.solver);
    s.solver_choice = std::move(choice.reason);
    refuseMeshFor(*s.solver);
  }
  // The regions are not known yet: this bound counts the points and their
  // families only. The direct path's matrix is checked once the free points
  // are counted (below), before anything is assembled.
  const double bytes = estimateMemoryBytes(n_estimate, s, 0, lattice_dims);
  if (mesh_file.empty())
    if (const std::string refusal = s.solver->latticeRefusal(s, lattice_dims); !refusal.empty())
      pd.fail("spacing", refusal);
  if (bytes > s.memory_limit_gib * kBytesPerGiB || n_estimate > 2e9) {
    std::ostringstream msg;
    msg << "about " << n_estimate << " points with δ/h = " << s.horizon / s.spacing;
    msg << s.solver->memoryDetail(s, lattice_dims);
    msg << " would need about " << bytes / kBytesPerGiB << " GiB (limit memory_limit_gib = "
        << s.memory_limit_gib << "); use a larger spacing or a smaller body" << s.solver->lighterAdvice();
    pd.fail("spacing", msg.str());
  }

  // Body force: [pd] body_force, else [exact] body_force, else zero.
  std::optional<VectorExpression> body_force;
  if (exact_table && exact_table->has("body_force"))
    body_force.emplace(exact_table->vectorExpression("body_force", constants));
  if (pd.has("body_force")) body_force.emplace(pd.vectorExpression("body_force", constants));
  std::optional<VectorExpression> exact;
  if (exact_table && exact_table->has("u")) exact.emplace(exact_table->vectorExpression("u", constants));

  struct RegionEntry {
    Region region;
    support::Selector selector;
    std::optional<VectorExpression> values;
  };
  std::vector<RegionEntry> regions;
  for (auto& t : pd.tables("regions")) {
    const std::string kind = t.choice("kind", {"free", "dirichlet", "control"});
    Region region = kind == "free"        ? Region::kFree
                    : kind == "dirichlet" ? Region::kDirichlet
                                          : Region::kControl;
    support::Selector selector(t, "where", constants, support::Selector::Groups::kRefused);
    std::optional<VectorExpression> values;
    if (t.has("u")) {
      if (region != Region::kDirichlet) t.fail("u", "only a dirichlet region takes values u");
      values.emplace(t.vectorExpression("u", constants));
    } else if (region == Region::kDirichlet && !exact) {
      t.fail("u", "a dirichlet region needs values u = [..] or an [exact] u");
    }
    regions.push_back({region, std::move(selector), std::move(values)});
    t.finish();
  }
  std::vector<support::Selector> overlap;
  for (auto& t : pd.tables("overlap")) {
    overlap.emplace_back(t, "where", constants, support::Selector::Groups::kRefused);
    t.finish();
  }
  pd.finish();
  if (mode == RunMode::kCoupled && overlap.empty())
    pd.fail("overlap", "coupled mode needs an overlap ([[pd.overlap]] where = ...)");
  if (!build_points) return result;

  // Points at cell centres of the lattice anchored at the bounding box corner.
  PointCloud& p = result.points;
  const double h = s.spacing;
  auto outsideHoles = [&](const Vec3& x) {
    for (const Box& b : s.box_holes)
      if (b.contains(x)) return false;
    for (const Cylinder& c : s.cylinder_holes)
      if (c.contains(x)) return false;
    return true;
  };
  if (!mesh_file.empty()) {
    for (size_t e = 0; e < cells.volume.size(); ++e)
      if (outsideHoles(cells.centroid[e])) {
        p.x.push_back(cells.centroid[e]);
        p.volume.push_back(cells.volume[e]);
      }
  } else {
    const std::array<long long, 3>& n = lattice_dims;
    p.lattice.dims = n;
    p.lattice.origin = bound.min;
    p.lattice.spacing = h;
    for (long long iz = 0; iz < n[2]; ++iz)
      for (long long iy = 0; iy < n[1]; ++iy)
        for (long long ix = 0; ix < n[0]; ++ix) {
          const Vec3 x = bound.min + h * Vec3(ix + 0.5, iy + 0.5, iz + 0.5);
          bool inside = false;
          for (const Box& b : s.boxes) inside = inside || b.contains(x);
          if (inside && outsideHoles(x)) {
            p.x.push_back(x);
            p.lattice.site.push_back(ix + n[0] * (iy + n[1] * iz));
          }
        }
    p.volume.assign(p.x.size(), h * h * h);
  }
  const size_t count = p.x.size();
  if (count == 0)
    pd.fail(mesh_file.empty() ? "boxes" : "mesh", "the body minus the holes contains no point");
  p.region.assign(count, Region::kFree);
  p.in_overlap.assign(count, 0);
  p.prescribed.assign(count, Vec3::Zero());
  p.body_force.assign(count, Vec3::Zero());
  p.exact.assign(count, Vec3::Zero());
  p.has_exact = exact.has_value();
  // Planes and boxes of the selectors hold within 1e-8 of the body's size.
  Vec3 lo = p.x.front(), hi = p.x.front();
  for (const Vec3& x : p.x) lo = lo.cwiseMin(x), hi = hi.cwiseMax(x);
  for (RegionEntry& r : regions) r.selector.setDefaultTolerance(1e-8 * (hi - lo).norm());
  for (support::Selector& o : overlap) o.setDefaultTolerance(1e-8 * (hi - lo).norm());
  std::vector<size_t> selected_by_region(regions.size(), 0), selected_by_overlap(overlap.size(), 0);
  for (size_t i = 0; i < count; ++i) {
    const Vec3& x = p.x[i];
    const RegionEntry* chosen = nullptr;
    for (size_t r = 0; r < regions.size(); ++r)  // later entries override earlier ones
      if (regions[r].selector.contains(x[0], x[1], x[2])) chosen = &regions[r], ++selected_by_region[r];
    if (chosen) p.region[i] = chosen->region;
    if (exact) {
      auto e = (*exact)(x[0], x[1], x[2]);
      p.exact[i] = Vec3(e[0], e[1], e[2]);
    }
    if (p.region[i] == Region::kDirichlet) {
      auto g = chosen->values ? (*chosen->values)(x[0], x[1], x[2]) : (*exact)(x[0], x[1], x[2]);
      p.prescribed[i] = Vec3(g[0], g[1], g[2]);
    }
    if (body_force) {
      auto b = (*body_force)(x[0], x[1], x[2]);
      p.body_force[i] = Vec3(b[0], b[1], b[2]);
    }
    for (size_t o = 0; o < overlap.size(); ++o)
      if (overlap[o].contains(x[0], x[1], x[2])) p.in_overlap[i] = 1, ++selected_by_overlap[o];
  }
  // A selector that holds for no point is a mistake in the scene (a region
  // outside the body, a sign error), not an empty set to accept.
  for (size_t r = 0; r < regions.size(); ++r)
    if (selected_by_region[r] == 0) {
      const Region kind = regions[r].region;
      regions[r].selector.fail(std::string("this ") +
                               (kind == Region::kFree ? "free" : kind == Region::kDirichlet ? "dirichlet" : "control") +
                               " region selects no point of the body (check coordinates)");
    }
  for (size_t o = 0; o < overlap.size(); ++o)
    if (selected_by_overlap[o] == 0) overlap[o].fail("this overlap selects no point of the body (check coordinates)");
  if (mode == RunMode::kCoupled && p.count(Region::kControl) == 0)
    pd.fail("regions", "coupled mode needs a control region η_c ([[pd.regions]] kind = "
                       "\"control\"), but no point was selected");
  if (mode == RunMode::kCoupled && p.overlapCount() == 0)
    pd.fail("overlap", "the overlap selects no point");
  if (mode == RunMode::kCoupled) {
    size_t free_in_overlap = 0;
    for (size_t i = 0; i < count; ++i) free_in_overlap += p.in_overlap[i] && p.region[i] == Region::kFree;
    // Where the overlap holds only prescribed points, d_n = ν_n there: any
    // local solution is matched exactly, and J = 0 says nothing.
    if (free_in_overlap == 0)
      pd.fail("overlap", "every overlap point lies in η_c or a Dirichlet region, so the nonlocal values there "
                         "are the controls themselves and J vanishes for any local solution; extend the "
                         "overlap into the free points (at least a horizon beyond η_c)");
  }
  if (p.count(Region::kFree) == 0)
    pd.fail("regions", "no free point is left: every point is dirichlet or control");
  if (const double bytes = estimateMemoryBytes(double(count), s, p.count(Region::kFree), p.lattice.dims);
      bytes > s.memory_limit_gib * kBytesPerGiB) {
    std::ostringstream msg;
    msg << count << " points (" << p.count(Region::kFree) << " free) with δ/h = " << s.horizon / s.spacing
        << " would need about " << bytes / kBytesPerGiB << " GiB (limit memory_limit_gib = "
        << s.memory_limit_gib << "); use a larger spacing or a smaller body" << s.solver->lighterAdvice();
    pd.fail("spacing", msg.str());
  }
  if (!s.reference_file.empty()) {
    std::filesystem::path path = s.reference_file;
    if (path.is_relative()) path = std::filesystem::path(scene.fileName()).parent_path() / path;
    const std::string source = scene.fileName() + ":" + std::to_string(reference_line) + ": pd.reference " + path.string();
    StoredSolution stored;
    try {
      stored = readSolution(path);
    } catch (const std::exception& e) {
      throw ConfigError(source + ": " + e.what());
    }
    p.reference = matchSolution(p.x, stored, s.reference_tolerance, source);
    p.has_reference = true;
  }
  return result;
}

}  // namespace obm::pd
