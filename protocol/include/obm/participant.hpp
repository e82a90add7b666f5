#pragma once
// The participant SDK: what a solver author implements to take part in a
// coupled run. Implement Participant, then call participantMain() from main().
//
// Call order (the SDK guarantees it; a solver never sees messages):
//   1. the factory builds the participant from the scene (set-up: read the
//      scene, build the discretization, factorize). Heartbeats already flow
//      (serve starts them first), so a set-up of minutes does not look dead.
//   2. describe()                 once, announces role, sizes, capabilities.
//   3. receiveOverlapCloud(cloud) once, local role only: the points where
//      forward() must return values.
//   4. forward(controls) / adjoint(seed) / evaluate(points) /
//      setSolveTolerance(t), any number of times, any order; evaluate()
//      always follows a forward().
//   5. finalize(optimal_controls) once: write outputs. Then the program exits 0.
// Any obm::Error thrown from these is sent to the coordinator as an error
// message naming the cause, and the program exits non-zero.
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "obm/scene.hpp"

namespace obm::sdk {

enum class Role { kNonlocal, kLocal };

// Points of the overlap Ω_o where both models are compared, with the
// weights Ṽ_i of the objective (docs/design.md §2). Coordinates are interleaved
// x0 y0 z0 x1 y1 z1 ...; values sent over the bus use the same layout.
struct OverlapCloud {
  std::vector<double> coordinates;  // 3 N
  std::vector<double> weights;      // N
  size_t size() const { return weights.size(); }
};

struct Description {
  Role role = Role::kNonlocal;
  std::string name;     // e.g. "pd_solver"
  std::string version;  // of the solver itself
  size_t control_count = 0;
  bool has_adjoint = true;
  OverlapCloud cloud;  // the nonlocal role announces it; the local role leaves it empty
  // Where the controls act: one site per three controls (x, y, z in the
  // order of the control vector), with the site's measure (volume or area)
  // as its weight. Optional: left empty, the coordinator weighs all controls
  // alike and cannot start from substitution.
  OverlapCloud control_sites;
  bool can_evaluate = false;  // evaluate() is implemented
};

// Named numbers a solver reports with each forward reply (for instance its
// error against an exact solution); the coordinator writes them to the history.
using Diagnostics = std::vector<std::pair<std::string, double>>;

struct ForwardResult {
  std::vector<double> overlap_values;  // 3 N, interleaved like the cloud
  Diagnostics diagnostics;
};

class Participant {
 public:
  virtual ~Participant() = default;
  virtual Description describe() = 0;
  virtual void receiveOverlapCloud(const OverlapCloud& /*cloud*/) {}
  virtual ForwardResult forward(const std::vector<double>& controls) = 0;
  // (∂d/∂ν)ᵀ seed: seed has 3 N entries, the result control_count entries.
  virtual std::vector<double> adjoint(const std::vector<double>& seed);
  // Several control vectors (or seeds) at once, from one batched request.
  // The defaults call forward() / adjoint() for each; a solver with a
  // factorization overrides them to solve one block of right-hand sides.
  // After forwardBatch(), evaluate() samples the field of the last vector.
  virtual std::vector<ForwardResult> forwardBatch(const std::vector<std::vector<double>>& controls);
  virtual std::vector<std::vector<double>> adjointBatch(const std::vector<std::vector<double>>& seeds);
  // The displacement field of the last forward() at `points` (3 M
  // interleaved coordinates), 3 M values. Used for the substitution start
  // (each model's field at the other model's control sites). Throw
  // obm::ConfigError naming the point when one lies outside the body.
  virtual std::vector<double> evaluate(const std::vector<double>& points);
  virtual void finalize(const std::vector<double>& optimal_controls) = 0;
  // The coordinator's accuracy request (any time after the set-up): solve
  // the following forward() and adjoint() systems to `solve_tolerance`
  // relative residual where that is looser than your own tolerance; 0: your
  // own again. Returns the tolerance the solves now stop at. The default
  // keeps the participant's own (right for direct solves) and returns 0.
  virtual double setSolveTolerance(double /*solve_tolerance*/) { return 0; }
};

// What a participant's factory gets besides the scene.
struct RunContext {
  std::filesystem::path scene_file;
  std::filesystem::path run_dir;  // outputs go here; created by the SDK
  std::string run_id;
  // check: validate the scene, build nothing that costs a factorization or a
  // solve, and return either nullptr or a participant built that far whose
  // describe() and receiveOverlapCloud() work; check then makes serve's
  // checks on it (the role, the description, the overlap cloud).
  bool check_only = false;
  // --role: always set for serve (describe() must announce the same role);
  // for check only when given.
  std::optional<Role> role;
};

using ParticipantFactory =
    std::function<std::unique_ptr<Participant>(scene::Scene& scene, const RunContext& context)>;

// Command line shared by all participants (obm/cli.hpp; --help lists it):
//   <program> check SCENE [--role nonlocal|local] [--run-dir DIR]
//                   [--write-overlap-cloud FILE | --overlap-cloud FILE]
//   <program> serve SCENE --role nonlocal|local [--run-dir DIR] [--run-id ID]
//                   [--lcm-url URL] [--heartbeat-timeout S] [--retry-interval S]
//                   [--drop-probability P]
// --role is required for serve: it names the side this process plays, and
// the SDK refuses a participant whose describe() announces the other one.
// The resolved scene goes to RUN_DIR/resolved_<program>_<role>.toml.
// check of a coupled scene, when the factory returns a participant: its
// description is checked as serve checks it (a participant that describes
// itself as the other role than --role is refused with serve's words);
// --write-overlap-cloud FILE (nonlocal role) writes the cloud it announces,
// --overlap-cloud FILE (local role) hands such a file to
// receiveOverlapCloud(), so that the local side's check meets the points a
// run would send it (scripts/obm check passes one side's file to the other).
// Returns the process exit code; never throws.
int participantMain(int argc, char** argv, const std::string& program_name,
                    const ParticipantFactory& factory);

// participantMain()'s usage text (its commands and options), for a program
// that has commands of its own besides check and serve and lists them all.
std::string participantUsage(const std::string& program_name);

// The overlap cloud file of check: a line "x,y,z,weight", then one line per
// point. read throws ConfigError naming the file and line of a bad line.
void writeOverlapCloud(const std::filesystem::path& file, const OverlapCloud& cloud);
OverlapCloud readOverlapCloud(const std::filesystem::path& file);

}  // namespace obm::sdk
