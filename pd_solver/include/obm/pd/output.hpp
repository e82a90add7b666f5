#pragma once
// Outputs of a PD run: HDF5 point data with an XDMF side file (ParaView,
// Polyvertex topology), and the nonlocal volume constraints in η_c as CSV,
// which `pd_solver standalone --constraints FILE` loads back (docs/design.md §6).
#include <filesystem>
#include <vector>

#include "obm/pd/nonlocal_problem.hpp"

namespace obm::pd {

// Writes <stem>.h5 and <stem>.xdmf into `dir` (the layout of
// obm/support/field_file.hpp): the points, and the fields volume,
// weighted_volume (m_i), region, in_overlap, displacement, force_density
// (−L_i = (K u)_i / V_i: L_i is the force per unit volume the rest of the
// body exerts on point i, so −L_i is the external force density that holds
// it, equal to the body force b_i in ω and the reaction in η_D and η_c),
// dilatation and bond_count,
// plus exact_displacement and error when the scene has [exact] u.
void writeSolution(const std::filesystem::path& dir, const std::string& stem,
                   const NonlocalProblem& problem, const Eigen::VectorXd& u);

// points and displacement of a pd_solution.h5 (what writeSolution wrote).
struct StoredSolution {
  std::vector<Vec3> x;
  std::vector<Vec3> displacement;
};
StoredSolution readSolution(const std::filesystem::path& h5);

// For every point of `points`, the displacement of the stored point within
// `tolerance` of it; a point without a match is a ConfigError naming it and `source`.
std::vector<Vec3> matchSolution(const std::vector<Vec3>& points, const StoredSolution& stored,
                                double tolerance, const std::string& source);

struct VolumeConstraints {
  std::vector<Vec3> x;
  std::vector<double> volume;
  std::vector<Vec3> displacement;   // ν_n
  std::vector<Vec3> force_density;  // −L_i = (K u)_i / V_i in η_c
};

// Columns: x,y,z,volume,u_x,u_y,u_z,b_x,b_y,b_z; one row per point of η_c.
void writeConstraints(const std::filesystem::path& file, const NonlocalProblem& problem,
                      const Eigen::VectorXd& u);
VolumeConstraints readConstraints(const std::filesystem::path& file);

// Matches the file's rows to the control points of `discretization` by
// coordinates (tolerance h/1000) and either returns ν (displacement mode), or
// turns η_c into unknowns loaded by the force densities (force mode, returns
// an empty ν). Every control point must be found.
std::vector<double> applyConstraints(Discretization& discretization, const VolumeConstraints& constraints,
                                     ConstraintMode mode, const std::string& source);

}  // namespace obm::pd
