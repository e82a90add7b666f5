// spring_chain: a complete coupling participant built against the installed
// SDK alone (find_package(obm), target obm::protocol).
//
// The model: an elastic bar on [0, 1] along x, cut into `cells` linear
// springs of stiffness EA, displaced in x, y and z (each component a chain of
// its own under the distributed load b). A coupled run splits it into two
// overlapping pieces, one per role:
//   nonlocal: [0, overlap_end],   u(0) = 0,                controls u(overlap_end)
//   local:    [overlap_start, 1], u(1) = end_displacement, controls u(overlap_start)
// compared at the nonlocal piece's nodes in [overlap_start, overlap_end].
// Linear springs are exact at the nodes in 1D, so the coupled optimum is the
// whole bar's solution u(x) = U x + b x (1 − x) / (2 EA), with J = 0.
//
//   spring_chain check SCENE --role nonlocal|local
//   spring_chain serve SCENE --role nonlocal|local [the SDK's options]
//
// Scene section [participant]: stiffness (EA), load (b: 3 numbers), cells,
// end_displacement (U: 3 numbers), overlap ([start, end], on nodes).
#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <iostream>

#include "obm/errors.hpp"
#include "obm/participant.hpp"

namespace {

using obm::sdk::Role;
using Vector3 = std::array<double, 3>;

struct Bar {
  double stiffness;  // EA
  Vector3 load;      // b, force per length
  Vector3 end_displacement;
  int cells;
  int overlap_start_node, overlap_end_node;
  double h() const { return 1.0 / cells; }
};

class SpringChain : public obm::sdk::Participant {
 public:
  SpringChain(const Bar& bar, Role role, std::filesystem::path run_dir)
      : bar_(bar),
        role_(role),
        run_dir_(std::move(run_dir)),
        first_node_(role == Role::kNonlocal ? 0 : bar.overlap_start_node),
        last_node_(role == Role::kNonlocal ? bar.overlap_end_node : bar.cells) {
    for (int k = bar.overlap_start_node; k <= bar.overlap_end_node; ++k) {
      cloud_.coordinates.insert(cloud_.coordinates.end(), {k * bar.h(), 0.0, 0.0});
      cloud_.weights.push_back(bar.h());
    }
    if (role == Role::kNonlocal) sampleAt(cloud_);  // the local role samples the cloud it receives
  }

  obm::sdk::Description describe() override {
    obm::sdk::Description d{.role = role_,
                            .name = "spring_chain",
                            .version = "1",
                            .control_count = 3,  // the displacement of the controlled end
                            .has_adjoint = true,
                            .cloud = {},  // announced by the nonlocal role only
                            .control_sites = {},  // optional: not given, all controls weigh alike
                            .can_evaluate = false};  // no evaluate(): no substitution start
    if (role_ == Role::kNonlocal) d.cloud = cloud_;
    return d;
  }

  void receiveOverlapCloud(const obm::sdk::OverlapCloud& cloud) override { sampleAt(cloud); }

  obm::sdk::ForwardResult forward(const std::vector<double>& controls) override {
    const Vector3 control = {controls[0], controls[1], controls[2]};
    field_ = role_ == Role::kNonlocal ? solve({0, 0, 0}, control, bar_.load)
                                      : solve(control, bar_.end_displacement, bar_.load);
    obm::sdk::ForwardResult result;
    result.overlap_values = sample(field_);
    double error = 0;
    for (int k = first_node_; k <= last_node_; ++k)
      for (int c = 0; c < 3; ++c) error = std::max(error, std::abs(field_[3 * (k - first_node_) + c] - exact(k, c)));
    result.diagnostics.emplace_back("error_max", error);
    return result;
  }

  // The overlap values are affine in the controls, d = d0 + ψ ν per
  // component, ψ the unloaded piece's response to a unit end displacement.
  std::vector<double> adjoint(const std::vector<double>& seed) override {
    std::vector<double> gradient(3, 0.0);
    for (size_t i = 0; i < unit_response_.size(); ++i)
      for (int c = 0; c < 3; ++c) gradient[c] += unit_response_[i] * seed[3 * i + c];
    return gradient;
  }

  void finalize(const std::vector<double>& optimal_controls) override {
    forward(optimal_controls);
    std::ofstream out(run_dir_ / (std::string("spring_chain_") + (role_ == Role::kNonlocal ? "nonlocal" : "local") + ".csv"));
    out << "x,ux,uy,uz\n";
    for (int k = first_node_; k <= last_node_; ++k) {
      out << k * bar_.h();
      for (int c = 0; c < 3; ++c) out << "," << field_[3 * (k - first_node_) + c];
      out << "\n";
    }
    if (!out) throw obm::Error("cannot write " + (run_dir_ / "spring_chain_*.csv").string());
  }

 private:
  // Nodal displacements of this piece (3 per node) for the given end values:
  // (EA/h) (2 u_k − u_{k−1} − u_{k+1}) = b h at the interior nodes, a
  // tridiagonal system solved by elimination (the Thomas algorithm).
  std::vector<double> solve(const Vector3& left, const Vector3& right, const Vector3& load) const {
    const int n = last_node_ - first_node_;
    std::vector<double> u(3 * (n + 1));
    std::vector<double> upper(n, 0.0);  // after elimination, row k reads u_k + upper_k u_{k+1} = u_k
    for (int c = 0; c < 3; ++c) {
      const double h2_load = load[c] * bar_.h() * bar_.h() / bar_.stiffness;
      u[c] = left[c];
      u[3 * n + c] = right[c];
      for (int k = 1; k < n; ++k) {
        const double pivot = 2.0 + upper[k - 1];
        upper[k] = -1.0 / pivot;
        u[3 * k + c] = (h2_load + u[3 * (k - 1) + c]) / pivot;
      }
      for (int k = n - 1; k >= 1; --k) u[3 * k + c] -= upper[k] * u[3 * (k + 1) + c];
    }
    return u;
  }

  double exact(int node, int c) const {
    const double x = node * bar_.h();
    return bar_.end_displacement[c] * x + bar_.load[c] * x * (1 - x) / (2 * bar_.stiffness);
  }

  // Where forward() reports values: linear interpolation between nodes.
  void sampleAt(const obm::sdk::OverlapCloud& cloud) {
    sample_node_.clear();
    sample_weight_.clear();
    for (size_t i = 0; i < cloud.size(); ++i) {
      const double x = cloud.coordinates[3 * i] / bar_.h();
      if (x < first_node_ - 1e-9 || x > last_node_ + 1e-9)
        throw obm::ConfigError("overlap point " + std::to_string(i) + " at x = " + std::to_string(cloud.coordinates[3 * i]) +
                               " lies outside this piece of the bar");
      const int k = std::clamp(int(std::floor(x)), first_node_, last_node_ - 1);
      sample_node_.push_back(k - first_node_);
      sample_weight_.push_back(x - k);
    }
    const Vector3 unit = {1, 0, 0};
    const std::vector<double> response =
        role_ == Role::kNonlocal ? solve({0, 0, 0}, unit, {0, 0, 0}) : solve(unit, {0, 0, 0}, {0, 0, 0});
    unit_response_.clear();
    for (size_t i = 0; i < sample_node_.size(); ++i) unit_response_.push_back(sample(response, i, 0));
  }

  double sample(const std::vector<double>& u, size_t i, int c) const {
    const int k = sample_node_[i];
    return (1 - sample_weight_[i]) * u[3 * k + c] + sample_weight_[i] * u[3 * (k + 1) + c];
  }

  std::vector<double> sample(const std::vector<double>& u) const {
    std::vector<double> values;
    for (size_t i = 0; i < sample_node_.size(); ++i)
      for (int c = 0; c < 3; ++c) values.push_back(sample(u, i, c));
    return values;
  }

  Bar bar_;
  Role role_;
  std::filesystem::path run_dir_;
  int first_node_, last_node_;
  obm::sdk::OverlapCloud cloud_;
  std::vector<int> sample_node_;
  std::vector<double> sample_weight_, unit_response_, field_;
};

// The node at `x` of a grid of `cells`, or an error naming the key.
int nodeAt(obm::scene::Table& table, const char* key, double x, int cells) {
  const double k = x * cells;
  if (std::abs(k - std::round(k)) > 1e-9 * cells) table.fail(key, "must lie on a node (a multiple of 1/cells)");
  return int(std::round(k));
}

}  // namespace

int main(int argc, char** argv) {
  // The SDK reads --role (required for serve) into context.role.
  auto factory = [](obm::scene::Scene& scene, const obm::sdk::RunContext& context)
      -> std::unique_ptr<obm::sdk::Participant> {
    auto table = scene.requireSection("participant");
    Bar bar;
    bar.stiffness = table.positiveNumber("stiffness");
    const auto load = table.numbers("load", 3), end = table.numbers("end_displacement", 3);
    std::copy(load.begin(), load.end(), bar.load.begin());
    std::copy(end.begin(), end.end(), bar.end_displacement.begin());
    const long long cells = table.positiveInteger("cells", 20);
    if (cells > 1'000'000) table.fail("cells", "must be at most 1000000");
    bar.cells = int(cells);
    const auto overlap = table.numbers("overlap", 2);
    table.finish();
    if (!(0 < overlap[0] && overlap[0] < overlap[1] && overlap[1] < 1))
      table.fail("overlap", "must be [start, end] with 0 < start < end < 1");
    bar.overlap_start_node = nodeAt(table, "overlap", overlap[0], bar.cells);
    bar.overlap_end_node = nodeAt(table, "overlap", overlap[1], bar.cells);
    if (context.check_only) return nullptr;
    return std::make_unique<SpringChain>(bar, *context.role, context.run_dir);
  };
  return obm::sdk::participantMain(argc, argv, "spring_chain", factory);
}
