#pragma once
// What the coordinator and the launcher read from a scene: [scene],
// [coordinator], [bus] and [launcher]. The solvers read their own sections.
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "obm/scene.hpp"
#include "obm/transport.hpp"

namespace obm::coordinator {

enum class Mode { kCoupled, kNonlocalOnly, kLocalOnly };

// How the gradient of J is obtained.
enum class GradientSource { kAdjoint, kFiniteDifference, kNone /* derivative-free */ };

class MethodOptions;
class MethodRegistry;

struct Settings {
  std::string scene_name;
  Mode mode = Mode::kCoupled;
  // [coordinator]: the keys every method shares. Each method's own keys are
  // in [coordinator.<method>] (method.hpp); `method_options` holds them for
  // every registered method, defaults filled in.
  // auto: subspace, or lbfgs (NLopt's derivative-free BOBYQA) when there
  // are neither gradients nor participants that evaluate their fields.
  std::string method = "auto";
  std::map<std::string, std::shared_ptr<const MethodOptions>> method_options;
  // Where the methods start: "substitution" (the subspace method's first
  // sweeps; needs participants that evaluate their fields) or "zero" (the
  // controls of the start, zero unless resumed). "auto": substitution when
  // both sides can evaluate. For subspace it decides whether substitution
  // points are used at all.
  std::string start = "auto";
  // Tikhonov weight α: J + ½ α V_o Σ_sides Σ_j ŵ_j |ν_j|² with V_o the
  // overlap's volume and ŵ_j the control sites' measures normalized per
  // side, so α compares the mean square of the controls with the mean
  // square of the mismatch over the overlap (dimensionless, mesh- and
  // unit-independent). 0: the exact minimizer of J.
  double regularization = 0;
  // The stopping rule of every method (FieldChangeRule, recorder.hpp): the
  // overlap values of both sides (relative to their size) and J (relative
  // to J0) differ from those change_window accepted iterates before by at
  // most change_tolerance.
  double change_tolerance = 1e-3;
  long change_window = 5;
  std::string gradient = "auto";  // auto | adjoint | finite_difference | none
  std::string without_adjoint = "finite_difference";  // what "auto" falls back to
  double gradient_tolerance = 1e-10;  // |g| / |g0|
  // Inexact solves: before each request the participants' iterative solves
  // are loosened to the relative residual
  //   min(loosest_solve_tolerance, solve_tolerance_factor · m),
  // m = rms(d_n − d_l) / displacement scale of the best evaluation so far,
  // rounded down to a power of ten; 0 (the default): every solve to the
  // participant's own tolerance. The outputs are solved to it in any case.
  double solve_tolerance_factor = 0;
  double loosest_solve_tolerance = 1e-6;
  double objective_tolerance = 1e-18;  // J / J0
  // The budget: forward solves per side, those of the run a resumed run
  // continues included (the exact minimizer's columns are not limited by it).
  long max_evaluations = 2000;
  bool check_gradient = false;
  bool write_checkpoint = true;
  // [bus]
  protocol::TransportOptions transport;
  // [launcher]
  std::string nonlocal_program = "pd_solver";
  std::string local_program = "fe_solver";
  std::vector<std::string> nonlocal_args, local_args;  // extra command-line arguments
  // [launcher] np_nonlocal / np_local: the solver runs under mpirun on that
  // many ranks; 0 (the key absent): started directly, one process.
  long long nonlocal_ranks = 0, local_ranks = 0;

  // Reads and validates the sections; unknown keys are errors, and so is a
  // key of one method in another method's table. The methods are those of
  // `registry` (MethodRegistry::global() when not given).
  static Settings read(scene::Scene& scene);
  static Settings read(scene::Scene& scene, const MethodRegistry& registry);
};

const char* modeName(Mode mode);

}  // namespace obm::coordinator
