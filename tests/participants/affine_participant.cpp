// affine_participant: a complete coupling participant in ~100 lines, and the
// test double of the framework's integration tests. Its forward map is
// affine, d = A ν + c (tests/participants/affine_model.hpp), so the coupled
// optimum is known in closed form.
//
//   affine_participant serve SCENE --role nonlocal|local [SDK options]
//
// Scene section [participant]: seed, overlap_points, nonlocal_controls,
// local_controls, adjoint_nonlocal / adjoint_local (true), forward_delay
// (seconds, 0: a stand-in for a solve that takes time), and for failure tests fault_nonlocal /
// fault_local = "none" | "nan" | "nonlinear" | "wrong_gradient_size" | "hang" |
// "crash_mid_run" | "crash_at_setup".
#include <chrono>
#include <cstring>
#include <iostream>
#include <thread>

#include "affine_model.hpp"
#include "obm/errors.hpp"
#include "obm/participant.hpp"

namespace {

using obm::sdk::Role;

class AffineParticipant : public obm::sdk::Participant {
 public:
  AffineParticipant(Role role, const obm::testing::AffineModel& model, bool adjoint, std::string fault,
                    double delay)
      : role_(role),
        A_(role == Role::kNonlocal ? model.A_nonlocal : model.A_local),
        c_(role == Role::kNonlocal ? model.c_nonlocal : model.c_local),
        model_(model),
        adjoint_(adjoint),
        fault_(std::move(fault)),
        delay_(delay) {}

  obm::sdk::Description describe() override {
    obm::sdk::Description d;
    d.role = role_;
    d.name = "affine_participant";
    d.version = "1";
    d.control_count = static_cast<size_t>(A_.cols());
    d.has_adjoint = adjoint_;
    if (role_ == Role::kNonlocal) {
      d.cloud.coordinates.assign(model_.coordinates.data(), model_.coordinates.data() + model_.coordinates.size());
      d.cloud.weights.assign(model_.weights.data(), model_.weights.data() + model_.weights.size());
    }
    return d;
  }

  obm::sdk::ForwardResult forward(const std::vector<double>& controls) override {
    if (++forwards_ == 3) injectFault();
    std::this_thread::sleep_for(std::chrono::duration<double>(delay_));
    Eigen::VectorXd d = A_ * Eigen::Map<const Eigen::VectorXd>(controls.data(), long(controls.size())) + c_;
    obm::sdk::ForwardResult result;
    result.overlap_values.assign(d.data(), d.data() + d.size());
    if (fault_ == "nan" && forwards_ >= 3) result.overlap_values[1] = std::nan("");
    // Not affine: a quadratic term, small next to d (a nonlinear solver).
    if (fault_ == "nonlinear") {
      const double squared = Eigen::Map<const Eigen::VectorXd>(controls.data(), long(controls.size())).squaredNorm();
      for (double& v : result.overlap_values) v += 1e-3 * squared;
    }
    result.diagnostics.emplace_back("forward_count", double(forwards_));
    return result;
  }

  std::vector<double> adjoint(const std::vector<double>& seed) override {
    Eigen::VectorXd g = A_.transpose() * Eigen::Map<const Eigen::VectorXd>(seed.data(), long(seed.size()));
    std::vector<double> gradient(g.data(), g.data() + g.size());
    if (fault_ == "wrong_gradient_size") gradient.push_back(0.0);
    return gradient;
  }

  void finalize(const std::vector<double>&) override {}
  // Its answers are exact whatever is asked; it reports the request so that
  // a test sees the coordinator's accuracy requests arrive.
  double setSolveTolerance(double solve_tolerance) override {
    std::cerr << "affine_participant: solve tolerance requested: " << solve_tolerance << std::endl;
    return solve_tolerance;
  }

 private:
  void injectFault() {
    if (fault_ == "hang") std::this_thread::sleep_for(std::chrono::hours(1));
    if (fault_ == "crash_mid_run") std::_Exit(70);
  }

  Role role_;
  Eigen::MatrixXd A_;
  Eigen::VectorXd c_;
  const obm::testing::AffineModel& model_;
  bool adjoint_;
  std::string fault_;
  double delay_;
  int forwards_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  static std::unique_ptr<obm::testing::AffineModel> model;
  auto factory = [&](obm::scene::Scene& scene, const obm::sdk::RunContext& context)
      -> std::unique_ptr<obm::sdk::Participant> {
    // The SDK's --role (required for serve; check reads both sides' keys anyway).
    const Role role = context.role.value_or(Role::kNonlocal);
    auto table = scene.requireSection("participant");
    auto seed = table.integer("seed", 1);
    auto points = table.positiveInteger("overlap_points", 20);
    auto n_nonlocal = table.positiveInteger("nonlocal_controls", 12);
    auto n_local = table.positiveInteger("local_controls", 9);
    bool adjoint = table.flag(role == Role::kNonlocal ? "adjoint_nonlocal" : "adjoint_local", true);
    table.flag(role == Role::kNonlocal ? "adjoint_local" : "adjoint_nonlocal", true);
    const std::vector<std::string> faults = {"none", "nan", "nonlinear", "wrong_gradient_size", "hang",
                                             "crash_mid_run", "crash_at_setup"};
    std::string fault_nonlocal = table.choice("fault_nonlocal", faults, "none");
    std::string fault_local = table.choice("fault_local", faults, "none");
    double delay = table.nonNegativeNumber("forward_delay", 0.0);
    table.finish();
    if (3 * points < n_nonlocal + n_local)
      table.fail("overlap_points", "too few overlap values for a unique optimum");
    if (context.check_only) return nullptr;
    std::string fault = role == Role::kNonlocal ? fault_nonlocal : fault_local;
    if (fault == "crash_at_setup") std::abort();
    model = std::make_unique<obm::testing::AffineModel>(unsigned(seed), int(points), int(n_nonlocal), int(n_local));
    return std::make_unique<AffineParticipant>(role, *model, adjoint, fault, delay);
  };
  return obm::sdk::participantMain(argc, argv, "affine_participant", factory);
}
