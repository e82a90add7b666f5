#pragma once
// The PD discretization read from a scene's [pd] section: material points at
// the cell centres of a regular lattice (paper §4, meshfree approach of
// Silling and Askari), each with its volume, region and data.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "obm/material.hpp"
#include "obm/scene.hpp"

namespace obm::pd {

using Vec3 = Eigen::Vector3d;

// ω (free), η_D (Dirichlet data g), η_c (controls ν_n), paper eq. (8).
enum class Region : int { kFree = 0, kDirichlet = 1, kControl = 2 };
// ω(r) of pd.influence (family.hpp); kExpression: pd.influence_expression.
enum class InfluenceKind { kConstant, kInverseDistance, kSmooth, kParabolicDecay, kGaussian, kExpression };
enum class QuadratureKind { kFull, kPartial };
// pd.surface_correction: plain LPS, or its position-aware influence functions
// (obm/pd/position_aware.hpp, docs/surface_effects.md).
enum class SurfaceCorrection { kNone, kPositionAware };
// The solver path of [pd] solver with its own options (solver_path.hpp).
class SolverOptions;
// [pd.failure] and [pd.load_path] (bond_failure.hpp).
struct GrowthSettings;
// lattice_fft's CG preconditioner: per-component cosine/sine transforms with
// the body's face conditions (reflected), or the periodic bulk operator on a
// padded grid (circulant). docs/pd_benchmark.md measures both.
enum class PreconditionerKind { kReflected, kCirculant };
// How a loaded constraints file acts in η_c: as displacement data, or as body
// force densities with η_c points becoming unknowns.
enum class ConstraintMode { kDisplacement, kForce };

struct Box {
  Vec3 min = Vec3::Zero();
  Vec3 max = Vec3::Zero();
  bool contains(const Vec3& x) const;
};

struct Cylinder {
  Vec3 base = Vec3::Zero();
  Vec3 axis = Vec3::UnitZ();  // from base to top; its length is the height
  double radius = 0;
  bool contains(const Vec3& x) const;
};

// A finite rectangle origin + s a + t b, (s, t) ∈ [0,1]²; bonds whose segment
// crosses it are omitted (prenotch, docs/design.md §5).
struct Rectangle {
  Vec3 origin = Vec3::Zero();
  Vec3 edge_a = Vec3::Zero();
  Vec3 edge_b = Vec3::Zero();
  std::string name;  // the scene key, for messages
  bool cuts(const Vec3& x_i, const Vec3& x_j) const;
};

// Quadrature weight V_ij = V_j · fraction(|ξ|). Depending on |ξ| only keeps
// V_i·V_ij = V_j·V_ji on a uniform lattice (symmetry of K, docs/design.md §2).
struct Quadrature {
  QuadratureKind kind = QuadratureKind::kFull;
  double horizon = 1;
  double spacing = 1;
  // Search radius: δ, or δ + h/2 when cells cut by the horizon sphere count.
  double reach() const;
  // Full: 1 inside δ. Partial: the fraction of a cell of width h centred at
  // |ξ| that lies inside δ, linear across [δ − h/2, δ + h/2].
  double fraction(double r) const;
};

struct Settings {
  double spacing = 0;  // h
  double horizon = 0;  // δ
  InfluenceKind influence = InfluenceKind::kSmooth;
  // influence = "expression": ω as a muParser expression in r, delta and h,
  // checked non-negative and finite on (0, reach] when the scene is read;
  // `influence_source` ("file:line: pd.influence_expression") names it in
  // errors found later, at a bond length the check did not sample.
  std::string influence_expression;
  std::string influence_source = "pd.influence_expression";
  QuadratureKind quadrature = QuadratureKind::kFull;
  SurfaceCorrection surface_correction = SurfaceCorrection::kNone;
  std::shared_ptr<const SolverOptions> solver;  // set by readDiscretization
  std::string solver_choice;  // why solver = "auto" chose that path; empty when the scene named it
  // The CG paths' stopping rule. Every path accepts these keys (scenes switch
  // paths by the solver key alone), the paths without CG do not read them.
  double cg_tolerance = 1e-12;
  long long cg_max_iterations = 20000;
  double memory_limit_gib = 16;
  ConstraintMode constraint_mode = ConstraintMode::kDisplacement;
  std::string constraints_file;  // empty: none
  // Force mode only: the control points where this muParser condition holds
  // take the force densities; the others keep the file's displacements (so a
  // traction end can be loaded by forces while the other end stays fixed).
  std::string force_where = "1";
  // [pd] reference: pd_solution.h5 of a standalone pure-PD run of the whole
  // domain on the same lattice; each point is matched by coordinates within
  // reference_tolerance (default h/1000) and forward() reports error_reference_*.
  std::string reference_file;  // empty: none
  double reference_tolerance = 0;
  std::vector<Box> boxes;
  std::vector<Box> box_holes;
  std::vector<Cylinder> cylinder_holes;
  std::vector<Rectangle> bond_filters;
  Material material;
  // Built once from the values above (deriveQuadratureAndConstants) and
  // passed down: the quadrature rule of every family and lattice stencil, and
  // the constants the scene's expressions see (the material's, h and delta).
  Quadrature quadrature_rule;
  std::map<std::string, double> constants;
  // Crack growth ([pd.failure], [pd.load_path]): null without [pd.failure].
  std::shared_ptr<const GrowthSettings> growth;
  // Sets quadrature_rule and constants from spacing, horizon, quadrature and
  // material: readDiscretization does once they are read; settings filled in
  // by hand call it before they are used.
  void deriveQuadratureAndConstants();
};

// The regular lattice the points were taken from ([[pd.boxes]]): cell
// (ix, iy, iz) has its centre at origin + spacing (ix + ½, iy + ½, iz + ½).
// Empty for points read from a mesh.
struct LatticeGrid {
  std::array<long long, 3> dims{0, 0, 0};
  Vec3 origin = Vec3::Zero();
  double spacing = 0;
  std::vector<int64_t> site;  // per point: ix + dims[0] (iy + dims[1] iz), increasing with the point index
  bool empty() const { return site.empty(); }
  long long siteCount() const { return dims[0] * dims[1] * dims[2]; }
  // (ix, iy, iz) of a site index.
  std::array<long long, 3> cell(long long s) const {
    return {s % dims[0], (s / dims[0]) % dims[1], s / (dims[0] * dims[1])};
  }
};

struct PointCloud {
  LatticeGrid lattice;
  std::vector<Vec3> x;
  std::vector<double> volume;
  std::vector<Region> region;
  std::vector<char> in_overlap;
  std::vector<Vec3> prescribed;  // g on η_D (zero elsewhere)
  std::vector<Vec3> body_force;  // b
  std::vector<Vec3> exact;       // exact solution when the scene has [exact] u
  bool has_exact = false;
  std::vector<Vec3> reference;   // [pd] reference displacement at each point, when given
  bool has_reference = false;
  size_t size() const { return x.size(); }
  size_t count(Region r) const;
  size_t overlapCount() const;
};

struct Discretization {
  Settings settings;
  PointCloud points;
};

enum class RunMode { kCoupled, kStandalone };

// Reads [pd], [material] and [exact]. In coupled mode η_c and the overlap must
// not be empty. With `build_points` false only the settings are validated
// (the memory estimate included) and no lattice is generated.
Discretization readDiscretization(scene::Scene& scene, RunMode mode, bool build_points = true);

// Upper estimate of the memory (bytes) the families and the operator of the
// scene's solver path will take, from N and (δ/h)³ (and for lattice_fft the
// lattice's cells, which set the FFT grids), before anything is allocated.
double estimateMemoryBytes(double point_count, const Settings& settings, size_t free_count,
                           const std::array<long long, 3>& lattice_dims = {1, 1, 1});

}  // namespace obm::pd
