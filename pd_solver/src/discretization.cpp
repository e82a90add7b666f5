#include "obm/pd/discretization.hpp"

#include <filesystem>
#include <sstream>

#include "obm/errors.hpp"
#include "obm/numbers.hpp"
#include "obm/pd/output.hpp"
#include "obm/pd/solver_path.hpp"
#include "scene_settings.hpp"

namespace obm::pd {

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

namespace {

bool outsideHoles(const Settings& s, const Vec3& x) {
  for (const Box& b : s.box_holes)
    if (b.contains(x)) return false;
  for (const Cylinder& c : s.cylinder_holes)
    if (c.contains(x)) return false;
  return true;
}

// The mesh's element centroids outside the holes, with their volumes.
void placeMeshPoints(const SceneSettings& read, PointCloud& p) {
  const MeshCells& cells = read.cells;
  for (size_t e = 0; e < cells.volume.size(); ++e)
    if (outsideHoles(read.settings, cells.centroid[e])) {
      p.x.push_back(cells.centroid[e]);
      p.volume.push_back(cells.volume[e]);
    }
}

// Points at the cell centres of the lattice anchored at the bounding box
// corner that lie in a box and outside the holes, each of volume h³.
void placeLatticePoints(const SceneSettings& read, PointCloud& p) {
  const Settings& s = read.settings;
  const double h = s.spacing;
  const Vec3& origin = read.bound.min;
  const std::array<long long, 3>& n = read.lattice_dims;
  p.lattice.dims = n;
  p.lattice.origin = origin;
  p.lattice.spacing = h;
  for (long long iz = 0; iz < n[2]; ++iz)
    for (long long iy = 0; iy < n[1]; ++iy)
      for (long long ix = 0; ix < n[0]; ++ix) {
        const Vec3 x = origin + h * Vec3(ix + 0.5, iy + 0.5, iz + 0.5);
        bool inside = false;
        for (const Box& b : s.boxes) inside = inside || b.contains(x);
        if (inside && outsideHoles(s, x)) {
          p.x.push_back(x);
          p.lattice.site.push_back(ix + n[0] * (iy + n[1] * iz));
        }
      }
  p.volume.assign(p.x.size(), h * h * h);
}

// Every point's region (free unless a region selects it), overlap flag, g on
// η_D, b and exact solution. A selector that holds for no point is a mistake
// in the scene (a region outside the body, a sign error), not an empty set
// to accept.
void assignRegions(SceneSettings& read, PointCloud& p) {
  const size_t count = p.x.size();
  const std::optional<VectorExpression>& exact = read.exact;
  const std::optional<VectorExpression>& body_force = read.body_force;
  std::vector<RegionEntry>& regions = read.regions;
  std::vector<support::Selector>& overlap = read.overlap;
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
  for (size_t r = 0; r < regions.size(); ++r)
    if (selected_by_region[r] == 0) {
      const Region kind = regions[r].region;
      regions[r].selector.fail(std::string("this ") +
                               (kind == Region::kFree ? "free" : kind == Region::kDirichlet ? "dirichlet" : "control") +
                               " region selects no point of the body (check coordinates)");
    }
  for (size_t o = 0; o < overlap.size(); ++o)
    if (selected_by_overlap[o] == 0) overlap[o].fail("this overlap selects no point of the body (check coordinates)");
}

// Coupled mode needs η_c and free points in the overlap; every mode needs a
// free point.
void checkRegions(scene::Table& pd, RunMode mode, const PointCloud& p) {
  if (mode == RunMode::kCoupled && p.count(Region::kControl) == 0)
    pd.fail("regions", "coupled mode needs a control region η_c ([[pd.regions]] kind = "
                       "\"control\"), but no point was selected");
  if (mode == RunMode::kCoupled && p.overlapCount() == 0)
    pd.fail("overlap", "the overlap selects no point");
  if (mode == RunMode::kCoupled) {
    size_t free_in_overlap = 0;
    for (size_t i = 0; i < p.size(); ++i) free_in_overlap += p.in_overlap[i] && p.region[i] == Region::kFree;
    // Where the overlap holds only prescribed points, d_n = ν_n there: any
    // local solution is matched exactly, and J = 0 says nothing.
    if (free_in_overlap == 0)
      pd.fail("overlap", "every overlap point lies in η_c or a Dirichlet region, so the nonlocal values there "
                         "are the controls themselves and J vanishes for any local solution; extend the "
                         "overlap into the free points (at least a horizon beyond η_c)");
  }
  if (p.count(Region::kFree) == 0)
    pd.fail("regions", "no free point is left: every point is dirichlet or control");
}

// The memory estimate again, now that the points and the free ones are counted.
void checkMemory(scene::Table& pd, const Settings& s, const PointCloud& p) {
  const size_t count = p.size();
  if (const double bytes = estimateMemoryBytes(double(count), s, p.count(Region::kFree), p.lattice.dims);
      bytes > s.memory_limit_gib * kBytesPerGiB) {
    std::ostringstream msg;
    msg << count << " points (" << p.count(Region::kFree) << " free) with δ/h = " << s.horizon / s.spacing
        << " would need about " << bytes / kBytesPerGiB << " GiB (limit memory_limit_gib = "
        << s.memory_limit_gib << "); use a larger spacing or a smaller body" << s.solver->lighterAdvice();
    pd.fail("spacing", msg.str());
  }
}

// [pd] reference: the stored solution's displacement at each point.
void loadReference(const SceneSettings& read, PointCloud& p) {
  const Settings& s = read.settings;
  std::filesystem::path path = s.reference_file;
  if (path.is_relative()) path = std::filesystem::path(read.scene_file).parent_path() / path;
  const std::string source =
      read.scene_file + ":" + std::to_string(read.reference_line) + ": pd.reference " + path.string();
  StoredSolution stored;
  try {
    stored = readSolution(path);
  } catch (const std::exception& e) {
    throw ConfigError(source + ": " + e.what());
  }
  p.reference = matchSolution(p.x, stored, s.reference_tolerance, source);
  p.has_reference = true;
}

PointCloud buildPoints(SceneSettings& read, RunMode mode) {
  PointCloud p;
  if (read.mesh_file.empty())
    placeLatticePoints(read, p);
  else
    placeMeshPoints(read, p);
  if (p.x.empty())
    read.pd.fail(read.mesh_file.empty() ? "boxes" : "mesh", "the body minus the holes contains no point");
  assignRegions(read, p);
  checkRegions(read.pd, mode, p);
  checkMemory(read.pd, read.settings, p);
  if (!read.settings.reference_file.empty()) loadReference(read, p);
  return p;
}

}  // namespace

Discretization readDiscretization(scene::Scene& scene, RunMode mode, bool build_points) {
  SceneSettings read = readSceneSettings(scene, mode);
  Discretization result;
  if (build_points) result.points = buildPoints(read, mode);
  result.settings = std::move(read.settings);
  return result;
}

}  // namespace obm::pd
