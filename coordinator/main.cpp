// coordinator: the optimizer of the optimization-based PD–FE coupling
// (paper §3–4, docs/design.md §2). It owns no geometry and no matrix: it sends
// controls to the two participants, gets their overlap displacements, forms
// J = ½ (d_n − d_l)ᵀ W (d_n − d_l), sends adjoint seeds, gets gradients, and
// lets the scene's method (method.hpp: subspace, cgls, NLopt L-BFGS, the exact
// least-squares minimizer) drive the controls to the optimum.
//
//   coordinator check SCENE                 validate [scene] [coordinator] [bus] [launcher]
//   coordinator plan SCENE                  what the launcher must start (shell lines)
//   coordinator run SCENE --run-dir DIR --run-id ID [--lcm-url URL] [--resume CHECKPOINT]
//
// Normally started by scripts/obm, which gives it a private bus.
#include <cmath>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "coupling_problem.hpp"
#include "method.hpp"
#include "recorder.hpp"
#include "obm/cli.hpp"
#include "obm/coordinator_link.hpp"
#include "obm/errors.hpp"
#include "obm/log.hpp"
#include "obm/timing.hpp"
#include "settings.hpp"

using namespace obm;
using namespace obm::coordinator;

namespace {

struct Options {
  std::string command;
  std::filesystem::path scene;
  std::filesystem::path run_dir = ".";
  std::string run_id = "run";
  std::string lcm_url;
  std::filesystem::path resume;
};

cli::Parser commandLine() {
  cli::Parser parser("coordinator",
                     "coordinator check|plan SCENE\n"
                     "       coordinator run SCENE --run-dir DIR --run-id ID [--lcm-url URL] [--resume FILE]\n"
                     "  check  validate [scene] [coordinator] [bus] [launcher] (the solvers check their sections)\n"
                     "  plan   what the launcher must start, as shell assignments\n"
                     "  run    drive a coupled run on the bus (scripts/obm run starts it on a private bus)\n"
                     "exit status: 0 done, 2 scene or command line refused, 3 protocol, 4 timeout, 5 numerical, "
                     "6 stopped by a failing peer, 7 not converged (outputs written), 1 other");
  parser.command("check", {"SCENE"}).command("plan", {"SCENE"}).command("run", {"SCENE"});
  parser.text("--run-dir", "DIR", ".", "where history, controls and the resolved scene go").onlyFor({"run"});
  parser.text("--run-id", "ID", "run", "the run's id (channels are namespaced by it)").onlyFor({"run"});
  parser.text("--lcm-url", "URL", "", "the bus (default: the private bus, ttl=0)").onlyFor({"run"});
  parser.text("--resume", "FILE", "", "continue from a checkpoint").onlyFor({"run"});
  cli::addLogLevelOption(parser);
  return parser;
}

Options options(const cli::Parsed& parsed) {
  Options o;
  o.command = parsed.command();
  o.scene = parsed.positional(0);
  if (o.command == "run") {
    o.run_dir = parsed.text("--run-dir");
    o.run_id = parsed.text("--run-id");
    o.lcm_url = parsed.text("--lcm-url");
    o.resume = parsed.text("--resume");
  }
  return o;
}

GradientSource chooseGradient(const Settings& s, const protocol::PeerInfo& n, const protocol::PeerInfo& l) {
  if (s.gradient == "none") return GradientSource::kNone;
  if (s.gradient == "finite_difference") return GradientSource::kFiniteDifference;
  const bool both = n.has_adjoint && l.has_adjoint;
  if (s.gradient == "adjoint" && !both)
    throw ConfigError("coordinator.gradient = 'adjoint', but the " +
                      std::string(n.has_adjoint ? "local" : "nonlocal") + " participant announced no adjoint");
  if (both) return GradientSource::kAdjoint;
  obm::log::info() << "a participant has no adjoint; using "
                   << (s.without_adjoint == "derivative_free" ? "a derivative-free algorithm"
                                                              : "finite differences for its part of the gradient")
                   << " (coordinator.without_adjoint)";
  return s.without_adjoint == "derivative_free" ? GradientSource::kNone : GradientSource::kFiniteDifference;
}

// What the run can see of the two models' disagreement: at the optimum J is
// not zero, because the models differ (surface effects, discretization),
// and "settled" means the optimizer has stopped, not that they agree.
// J = ½ Σ Ṽ_i |d_n − d_l|², so the weighted rms mismatch over the overlap
// is (2 J / V_o)^½, V_o = Σ Ṽ_i; against U, the overlap's displacement scale.
std::string disagreement(const CouplingProblem& problem, const OptimizationResult& result, double U) {
  double overlap_volume = 0;
  for (double w : problem.weights()) overlap_volume += w;
  if (!(overlap_volume > 0) || !(U > 0)) return "the models' overlap mismatch: not measured";
  const double mismatch = std::sqrt(2 * result.J / overlap_volume);
  std::ostringstream out;
  out << std::scientific << std::setprecision(2) << "the models still differ by " << mismatch
      << " rms over the overlap (" << std::fixed << std::setprecision(2) << 100 * mismatch / U
      << " % of its displacement scale)";
  return out.str();
}

int run(const Options& o, Settings& settings, scene::Scene& scene) {
  if (settings.mode != Mode::kCoupled)
    throw ConfigError("scene mode is '" + std::string(modeName(settings.mode)) +
                      "': a single model runs without the coordinator");
  std::filesystem::create_directories(o.run_dir);
  scene.writeResolved(o.run_dir / "resolved_coordinator.toml");
  settings.transport.run_id = o.run_id;
  settings.transport.lcm_url = o.lcm_url;
  const Stopwatch run_time;
  protocol::CoordinatorLink link(settings.transport);
  try {
    const std::vector<sdk::Role> roles = {sdk::Role::kNonlocal, sdk::Role::kLocal};
    auto peers = link.awaitParticipants(roles);
    const auto& nonlocal = peers.at(sdk::Role::kNonlocal);
    const auto& local = peers.at(sdk::Role::kLocal);
    // Known from the hellos, so refused before the local side sets up.
    // Fewer overlap values than controls: the minimizer of J is not unique,
    // J can reach zero with controls far from the physical ones, and the
    // coupled answer depends on where the optimizer happens to stop.
    const size_t values = 3 * nonlocal.cloud.size(), controls = nonlocal.control_count + local.control_count;
    if (values < controls)
      throw ConfigError("the overlap gives " + std::to_string(values) + " values to match (3 x " +
                        std::to_string(nonlocal.cloud.size()) + " points) but there are " +
                        std::to_string(controls) + " controls (" + std::to_string(nonlocal.control_count) +
                        " nonlocal, " + std::to_string(local.control_count) +
                        " local): the optimum is not unique and a small J would not mean the models agree; "
                        "widen the overlap (at least a horizon of free points beyond η_c)");
    link.setup(roles, nonlocal.cloud);
    obm::log::info() << "overlap cloud of " << nonlocal.cloud.size() << " points handed to the local participant";

    CouplingProblem problem(link, nonlocal, local, chooseGradient(settings, nonlocal, local));
    problem.setInexactSolves(settings.solve_tolerance_factor, settings.loosest_solve_tolerance);
    std::vector<double> initial(problem.controlCount(), 0.0);
    std::optional<Scales> resumed_scales;
    Spent spent;
    if (!o.resume.empty()) {
      Checkpoint checkpoint = readCheckpoint(o.resume, problem.controlCount());
      initial = checkpoint.controls;
      resumed_scales = checkpoint.scales;
      if (checkpoint.spent) {
        spent = *checkpoint.spent;
        problem.countEarlierSolves(spent.forward_solves, spent.adjoint_solves);
      }
      obm::log::info() << "resuming from " << o.resume << "; "
                       << (checkpoint.spent ? "the run it continues spent " + std::to_string(spent.forward_solves) +
                                                  " of max_evaluations = " + std::to_string(settings.max_evaluations) +
                                                  " forward solves"
                                            : "the checkpoint does not say what its run spent: the budget starts afresh");
    }
    Recorder recorder(problem, settings, o.run_dir, spent);
    CoupledRun coupled_run(problem, recorder, settings, !o.resume.empty(), resumed_scales);
    if (settings.check_gradient) checkGradient(problem, initial);
    OptimizationResult result = runMethod(MethodRegistry::global(), coupled_run, initial);
    auto stats = link.stats();
    obm::log::info() << result.stop_reason << " after " << result.evaluations << " evaluations ("
                     << problem.forwardSolves() << " forward and " << problem.adjointSolves()
                     << " adjoint solves per side), J/J0 = " << std::scientific << std::setprecision(3)
                     << (result.J0 > 0 ? result.J / result.J0 : 0.0) << ", J = " << result.J << ", " << std::fixed
                     << std::setprecision(2) << result.wall_time << " s; " << stats.requests << " requests, "
                     << stats.retries << " retries, " << stats.rejected << " rejected messages, " << stats.dropped
                     << " dropped by fault injection";
    {
      std::ofstream out(o.run_dir / "controls.txt");
      out << "# optimal controls: " << problem.nonlocalControlCount() << " nonlocal, then "
          << problem.controlCount() - problem.nonlocalControlCount() << " local\n"
          << result.controls.size() << "\n" << std::setprecision(17);
      for (double c : result.controls) out << c << "\n";
    }
    link.finalize(problem.split(result.controls));
    link.announceDone();
    // The last line: how it ended, and what messaging cost.
    stats = link.stats();
    const double wall = run_time.seconds();
    std::ostringstream messaging;
    messaging << std::fixed << std::setprecision(2) << "messaging " << stats.messaging_seconds << " s ("
              << std::setprecision(1) << 100 * stats.messaging_seconds / std::max(wall, 1e-9) << " % of "
              << std::setprecision(2) << wall << " s), " << stats.retries << " retries, "
              << stats.retry_wait_seconds << " s in exchanges that needed one; compute: nonlocal "
              << stats.nonlocal_compute_seconds << " s, local " << stats.local_compute_seconds
              << " s; dropped by the bus: "
              << stats.unauthenticated << " unauthenticated, " << stats.replayed << " replayed";
    if (result.budget_exhausted) {
      obm::log::info() << "NOT CONVERGED: the budget ran out before the coupled field settled (" << result.stop_reason
                       << "); outputs are of the last iterate; " << disagreement(problem, result, coupled_run.U())
                       << "; " << messaging.str();
      return static_cast<int>(ExitCode::kNotConverged);
    }
    obm::log::info() << "finished (" << result.stop_reason << "); " << disagreement(problem, result, coupled_run.U())
                     << "; " << messaging.str();
    return 0;
  } catch (const std::exception& e) {
    link.abort(e.what());
    throw;
  }
}

}  // namespace

int main(int argc, char** argv) {
  obm::log::setProgram("coordinator");
  try {
    const cli::Parser parser = commandLine();
    const cli::Parsed parsed = parser.parse(argc, argv);
    if (cli::printedUsage(parser, parsed)) return 0;
    cli::applyLogLevel(parsed);
    const Options o = options(parsed);
    scene::Scene scene = scene::Scene::load(o.scene);
    Settings settings = Settings::read(scene);
    if (o.command == "check") {
      obm::log::info() << o.scene.string() << ": scene is valid (" << modeName(settings.mode) << ")";
      return 0;
    }
    if (o.command == "plan") {
      // Shell assignments for scripts/obm; values are single-quoted.
      auto quoted = [](const std::string& s) {
        std::string q = "'";
        for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
        return q + "'";
      };
      auto array = [&](const std::vector<std::string>& items) {
        std::string a = "(";
        for (const auto& item : items) a += quoted(item) + " ";
        return a + ")";
      };
      std::cout << "scene_name=" << quoted(settings.scene_name) << "\n"
                << "mode=" << modeName(settings.mode) << "\n"
                << "nonlocal_program=" << quoted(settings.nonlocal_program) << "\n"
                << "local_program=" << quoted(settings.local_program) << "\n"
                << "nonlocal_args=" << array(settings.nonlocal_args) << "\n"
                << "local_args=" << array(settings.local_args) << "\n"
                << "np_nonlocal=" << settings.nonlocal_ranks << "\n"
                << "np_local=" << settings.local_ranks << "\n"
                << "heartbeat_timeout=" << settings.transport.heartbeat_timeout << "\n"
                << "retry_interval=" << settings.transport.retry_interval << "\n"
                << "drop_probability=" << settings.transport.drop_probability << "\n";
      return 0;
    }
    return run(o, settings, scene);
  } catch (const std::exception& e) {
    obm::log::error() << e.what();
    return exitCodeFor(e);
  }
}
