// parallel_affine_participant: the affine test participant (d = A ν + c,
// tests/participants/affine_model.hpp) spread over the ranks of an MPI job,
// the test double of the launcher's mpirun runs. Rank r owns the controls
// j with j mod size == r: forward() sums every rank's A[:, own] ν[own] with
// MPI_Allreduce, adjoint() every rank's A[:, own]ᵀ seed, so both are
// collective and a rank that does not take part stops the whole job. The
// optimum is the closed form of the serial affine participant's scene.
//
//   mpirun -n N parallel_affine_participant serve SCENE --role nonlocal|local [SDK options]
//   parallel_affine_participant check SCENE       (serial: no MPI)
//
// Scene section [participant]: seed, overlap_points, nonlocal_controls,
// local_controls as for affine_participant, and for the failure tests
// fault_rank (-1: none), fault_at_forward (N) and fault = "sigkill" |
// "error": that rank of the local participant raises SIGKILL, or throws a
// NumericalError, in its Nth forward() (the other ranks then wait for it in
// MPI_Allreduce).
#include <mpi.h>

#include <csignal>
#include <cstdlib>

#include "affine_model.hpp"
#include "obm/errors.hpp"
#include "obm/mpi_ranks.hpp"
#include "obm/participant.hpp"

namespace {

using obm::sdk::Role;
const std::string kName = "parallel_affine_participant";
const std::string kVersion = "1";

// Sums `values` over the ranks in place (nothing to do on one process).
void sumOverRanks(Eigen::VectorXd& values, int ranks) {
  if (ranks > 1) MPI_Allreduce(MPI_IN_PLACE, values.data(), int(values.size()), MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
}

class ParallelAffineParticipant : public obm::sdk::Participant {
 public:
  ParallelAffineParticipant(Role role, const obm::testing::AffineModel& model, int rank, int ranks, int fault_rank,
                            long fault_at_forward, std::string fault)
      : role_(role),
        A_(role == Role::kNonlocal ? model.A_nonlocal : model.A_local),
        c_(role == Role::kNonlocal ? model.c_nonlocal : model.c_local),
        model_(model),
        rank_(rank),
        ranks_(ranks),
        faulty_(role == Role::kLocal && rank == fault_rank),
        fault_at_forward_(fault_at_forward),
        fault_(std::move(fault)) {}

  obm::sdk::Description describe() override {
    obm::sdk::Description d;
    d.role = role_;
    d.name = kName;
    d.version = kVersion;
    d.control_count = static_cast<size_t>(A_.cols());
    if (role_ == Role::kNonlocal) {
      d.cloud.coordinates.assign(model_.coordinates.data(), model_.coordinates.data() + model_.coordinates.size());
      d.cloud.weights.assign(model_.weights.data(), model_.weights.data() + model_.weights.size());
    }
    return d;
  }

  obm::sdk::ForwardResult forward(const std::vector<double>& controls) override {
    if (faulty_ && ++forwards_ == fault_at_forward_) {
      if (fault_ == "sigkill") std::raise(SIGKILL);
      throw obm::NumericalError("injected fault: forward " + std::to_string(forwards_) + " diverged on rank " +
                                std::to_string(rank_));
    }
    Eigen::VectorXd d = Eigen::VectorXd::Zero(A_.rows());
    for (long j = rank_; j < A_.cols(); j += ranks_) d += A_.col(j) * controls[size_t(j)];
    sumOverRanks(d, ranks_);
    d += c_;
    obm::sdk::ForwardResult result;
    result.overlap_values.assign(d.data(), d.data() + d.size());
    return result;
  }

  std::vector<double> adjoint(const std::vector<double>& seed) override {
    const auto s = Eigen::Map<const Eigen::VectorXd>(seed.data(), long(seed.size()));
    Eigen::VectorXd g = Eigen::VectorXd::Zero(A_.cols());
    for (long j = rank_; j < A_.cols(); j += ranks_) g(j) = A_.col(j).dot(s);
    sumOverRanks(g, ranks_);
    return {g.data(), g.data() + g.size()};
  }

  void finalize(const std::vector<double>&) override {}

 private:
  Role role_;
  Eigen::MatrixXd A_;
  Eigen::VectorXd c_;
  const obm::testing::AffineModel& model_;
  int rank_, ranks_;
  bool faulty_;
  long fault_at_forward_;
  std::string fault_;
  long forwards_ = 0;
};

// Started by mpirun (Open MPI sets this for each rank), or alone.
bool underMpirun() { return std::getenv("OMPI_COMM_WORLD_SIZE") != nullptr; }

}  // namespace

int main(int argc, char** argv) {
  const bool parallel = underMpirun();
  if (parallel) MPI_Init(&argc, &argv);
  int rank = 0, ranks = 1;
  if (parallel) {
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  }
  static std::unique_ptr<obm::testing::AffineModel> model;
  auto factory = [&](obm::scene::Scene& scene, const obm::sdk::RunContext& context)
      -> std::unique_ptr<obm::sdk::Participant> {
    const Role role = context.role.value_or(Role::kNonlocal);
    auto table = scene.requireSection("participant");
    auto seed = table.integer("seed", 1);
    auto points = table.positiveInteger("overlap_points", 20);
    auto n_nonlocal = table.positiveInteger("nonlocal_controls", 12);
    auto n_local = table.positiveInteger("local_controls", 9);
    auto fault_rank = table.integer("fault_rank", -1);
    auto fault_at_forward = table.positiveInteger("fault_at_forward", 3);
    auto fault = table.choice("fault", {"sigkill", "error"}, "sigkill");
    table.finish();
    if (3 * points < n_nonlocal + n_local)
      table.fail("overlap_points", "too few overlap values for a unique optimum");
    if (context.check_only) return nullptr;
    model = std::make_unique<obm::testing::AffineModel>(unsigned(seed), int(points), int(n_nonlocal), int(n_local));
    return std::make_unique<ParallelAffineParticipant>(role, *model, rank, ranks, int(fault_rank), long(fault_at_forward),
                                                       fault);
  };
  int code;
  if (parallel) {
    obm::sdk::MpiRanks mpi_ranks;
    code = obm::sdk::participantMain(argc, argv, kName, factory, mpi_ranks);
    MPI_Finalize();
  } else {
    code = obm::sdk::participantMain(argc, argv, kName, factory);
  }
  return code;
}
