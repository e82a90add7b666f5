#pragma once
// Quasi-static crack growth in pure PD (docs/design.md §2.13): the load path
// of [pd.load_path] under displacement control, bonds broken by the rule of
// [pd.failure] and equilibrium found again at the same load until none
// breaks, then the next step. Each completed step is written at once:
//   growth.csv                 one row per step (growthCsvHeader())
//   growth_fields.h5 / .xdmf   the fields of every step, an XDMF temporal
//                              collection ParaView plays
//   growth_checkpoint.txt      the last completed step and every broken bond,
//                              from which --resume continues
#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "obm/pd/bond_failure.hpp"
#include "obm/pd/nonlocal_problem.hpp"

namespace obm::pd {

struct GrowthStep {
  size_t step = 0;         // 1, 2, …
  double load_factor = 0;  // λ of the step
  double reaction = 0;     // Σ (K u)_i over the loaded points, along the load direction
  double displacement = 0;  // their mean displacement along it
  double crack_length = 0;  // BondFailure::crackLength (NaN without crack_tip)
  size_t broken_bonds = 0;  // all broken so far
  size_t new_bonds = 0;     // broken in this step
  size_t resolves = 0;      // solves after breaking bonds, at this load
};

inline const char* growthCsvHeader() {
  return "step,load_factor,reaction,displacement,crack_length,broken_bonds,new_bonds,resolves";
}

// What a checkpoint holds: the last completed step and the bonds broken up
// to it, with what identifies the scene it belongs to.
struct GrowthCheckpoint {
  size_t step = 0;
  size_t points = 0;
  double critical_stretch = 0;
  BondList broken;
};
void writeGrowthCheckpoint(const std::filesystem::path& file, const GrowthCheckpoint& checkpoint);
// ConfigError naming the file and line for anything it cannot read.
GrowthCheckpoint readGrowthCheckpoint(const std::filesystem::path& file);

class GrowthRun {
 public:
  // `problem` has been run() (set up, assembled, factorized) on a scene with
  // [pd.failure]; `controls` are η_c's values at load factor 1. The loaded
  // points (pd.load_path.loaded_where) are found here: none is a ConfigError.
  GrowthRun(NonlocalProblem& problem, std::vector<double> controls, std::filesystem::path run_dir);
  ~GrowthRun();

  // Continues from run_dir's checkpoint: its broken bonds removed, its rows
  // of growth.csv kept, the next step next. ConfigError when the checkpoint
  // is missing or belongs to another scene.
  void resume();
  // The remaining steps. A step that cannot reach equilibrium within
  // max_resolves, or a body that comes apart, is a NumericalError naming the
  // step; the steps before it stay written.
  void run();

  const std::vector<GrowthStep>& steps() const { return steps_; }
  const BondFailure& failure() const { return failure_; }
  // The last completed step's displacement (empty before one).
  const Eigen::VectorXd& displacement() const { return u_; }

 private:
  GrowthStep solveStep(size_t step, double factor);
  // Of the last solve: the loaded points' reaction and mean displacement along the load direction.
  std::pair<double, double> loadAndDisplacement() const;
  void writeStep(const GrowthStep& step);
  void writeCsv() const;
  void writeXdmf() const;

  NonlocalProblem& problem_;
  const GrowthSettings& growth_;
  std::vector<double> controls_;
  std::filesystem::path run_dir_;
  BondFailure failure_;
  std::vector<size_t> loaded_;  // the loaded points
  Vec3 load_direction_ = Vec3::UnitX();
  std::vector<GrowthStep> steps_;
  Eigen::VectorXd u_;
};

}  // namespace obm::pd
