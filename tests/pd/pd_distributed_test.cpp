// The distributed PD operator and solvers (docs/parallel.md) against the
// serial ones. Run under scripts/mpirun-private at 1 and 2 ranks (CTest);
// every rank builds the serial reference too and checks the same numbers.
#include <gtest/gtest.h>
#include <petscsys.h>

#include <cstdlib>
#include <numeric>
#include <set>

#include "obm/errors.hpp"
#include "obm/pd/distributed_operator.hpp"
#include "obm/pd/family.hpp"
#include "obm/pd/nonlocal_problem.hpp"
#include "obm/support/petsc.hpp"
#include "pd_test_scenes.hpp"

namespace {

using obm::pd::RunMode;

int worldSize() {
  int size = 1;
  MPI_Comm_size(PETSC_COMM_WORLD, &size);
  return size;
}

// The prenotched bar's PD side, small: a bond filter (the notch), Dirichlet
// ends, a field that is not polynomial.
std::string notchedBarScene(const std::string& solver) {
  return "[material]\nbulk_modulus = 140.0\npoisson_ratio = 0.3\n"
         "[pd]\nspacing = 1.0\nhorizon = 2.015\ncg_tolerance = 1e-13\nsolver = \"" + solver + "\"\n"
         "body_force = [\"0.1*y\", \"0\", \"0.05\"]\n"
         "[[pd.boxes]]\nmin = [-9, -4, -2]\nmax = [9, 4, 2]\n"
         "[[pd.regions]]\nkind = \"dirichlet\"\nwhere = \"abs(x) > 9 - delta\"\n"
         "u = [\"0.05*x/9\", \"-0.3*0.05/9*(y+4)\", \"-0.3*0.05/9*(z+2)\"]\n"
         "[[pd.bond_filters]]\norigin = [0.0, 1.0, -2.0]\nedge_a = [0.0, 3.0, 0.0]\nedge_b = [0.0, 0.0, 4.0]\n";
}

std::string coupledScene(const std::string& solver) {
  std::string text = pdtest::coupledScene(solver);
  return text.replace(text.find("[pd]\n"), 5, "[pd]\ncg_tolerance = 1e-13\n");
}

// The product K u agrees with the serial bond loop to round-off; so does θ.
TEST(PdDistributedOperator, ProductMatchesSerialOperator) {
  for (const std::string& scene : {notchedBarScene("petsc_matrix_free"), coupledScene("petsc_matrix_free")}) {
    const auto d = pdtest::read(scene, RunMode::kStandalone);
    const auto& p = d.points;
    const obm::pd::Family family = obm::pd::buildFamilies(p, d.settings);
    const obm::pd::LpsOperator serial(p, family, d.settings.material);
    std::vector<char> free_mask(p.size(), 1);
    obm::pd::DistributedLpsOperator distributed(p, d.settings, free_mask, PETSC_COMM_WORLD);
    if (worldSize() > 1) {
      EXPECT_GT(distributed.ghostCount(), 0u);
      EXPECT_LT(distributed.ownedCount(), p.size());
    }
    const Eigen::VectorXd u = pdtest::randomField(p.size(), 7);
    EXPECT_LT(pdtest::relative(distributed.apply(u), serial.apply(u)), 1e-13);
    EXPECT_LT(pdtest::relative(distributed.dilatation(u), serial.dilatation(u)), 1e-13);
    EXPECT_EQ(distributed.bondTotal(), family.bondCount());
    EXPECT_EQ(distributed.bondsCutByFilter(), family.cut_by_filter);
    const auto serial_blocks = serial.diagonalBlocks(), blocks = distributed.diagonalBlocks();
    double worst = 0;
    for (size_t i = 0; i < p.size(); ++i)
      worst = std::max(worst, (blocks[i] - serial_blocks[i]).norm() / serial_blocks[i].norm());
    EXPECT_LT(worst, 1e-13);
    for (size_t i = 0; i < p.size(); ++i) ASSERT_NEAR(distributed.weightedVolume(i), family.m[i], 1e-12 * family.m[i]);
  }
}

TEST(PdDistributedOperator, PartitionIsAPermutationCutInContiguousBlocks) {
  const auto d = pdtest::read(notchedBarScene("direct"), RunMode::kStandalone);
  const obm::pd::Partition partition = obm::pd::partitionPoints(d.points.x, 3);
  std::set<size_t> seen(partition.point_at.begin(), partition.point_at.end());
  EXPECT_EQ(seen.size(), d.points.size());
  for (size_t q = 0; q < d.points.size(); ++q) EXPECT_EQ(partition.position[partition.point_at[q]], (long long)q);
  ASSERT_EQ(partition.first.size(), 4u);
  EXPECT_EQ(partition.first.front(), 0);
  EXPECT_EQ(partition.first.back(), (long long)d.points.size());
  // Two Morton blocks of a bar along x are its halves: each spans half the
  // length (points on x = 0 go to either).
  const obm::pd::Partition halves = obm::pd::partitionPoints(d.points.x, 2);
  for (int r = 0; r < 2; ++r) {
    double low = 1e300, high = -1e300;
    for (long long q = halves.first[size_t(r)]; q < halves.first[size_t(r) + 1]; ++q) {
      low = std::min(low, d.points.x[halves.point_at[size_t(q)]][0]);
      high = std::max(high, d.points.x[halves.point_at[size_t(q)]][0]);
    }
    EXPECT_LE(high - low, 9.0 + 1e-9) << "block " << r;
  }
}

// Forward and adjoint solutions of the distributed solvers against the
// serial direct (CHOLMOD) path: 1e-10 relative.
void expectSameSolutions(const std::string& serial_scene, const std::string& distributed_scene, RunMode mode) {
  obm::pd::NonlocalProblem serial(pdtest::read(serial_scene, mode), nullptr);
  serial.run();
  obm::pd::NonlocalProblem distributed(pdtest::read(distributed_scene, mode), nullptr);
  distributed.run();
  ASSERT_EQ(serial.controlCount(), distributed.controlCount());
  const Eigen::VectorXd controls = pdtest::randomField(serial.controlCount() / 3, 3) * 1e-2;
  const std::vector<double> nu(controls.data(), controls.data() + controls.size());
  // Twice: the solver set up once serves every solve.
  for (int repeat = 0; repeat < 2; ++repeat) {
    const Eigen::VectorXd expected = serial.solve(nu), got = distributed.solve(nu);
    EXPECT_LT(pdtest::relative(got, expected), 1e-10);
  }
  if (serial.overlapPoints().empty()) return;
  const Eigen::VectorXd seed = pdtest::randomField(serial.overlapPoints().size(), 5);
  const std::vector<double> s(seed.data(), seed.data() + seed.size());
  const auto a = serial.adjoint(s), b = distributed.adjoint(s);
  EXPECT_LT(pdtest::relative(Eigen::Map<const Eigen::VectorXd>(b.data(), Eigen::Index(b.size())),
                             Eigen::Map<const Eigen::VectorXd>(a.data(), Eigen::Index(a.size()))),
            1e-10);
}

TEST(PdDistributedSolver, PetscMatrixFreeMatchesSerialOnCoupledBar) {
  expectSameSolutions(coupledScene("direct"), coupledScene("petsc_matrix_free"), RunMode::kCoupled);
}

TEST(PdDistributedSolver, MumpsMatchesSerialOnCoupledBar) {
  expectSameSolutions(coupledScene("direct"), coupledScene("mumps"), RunMode::kCoupled);
}

TEST(PdDistributedSolver, PetscMatrixFreeMatchesSerialOnPrenotchedBar) {
  expectSameSolutions(notchedBarScene("direct"), notchedBarScene("petsc_matrix_free"), RunMode::kStandalone);
}

TEST(PdDistributedSolver, MumpsMatchesSerialOnPrenotchedBar) {
  expectSameSolutions(notchedBarScene("direct"), notchedBarScene("mumps"), RunMode::kStandalone);
}

TEST(PdDistributedSolver, UnknownSolverIsRefusedNamingKeyAndValues) {
  try {
    pdtest::read(coupledScene("petsc_direct"), RunMode::kCoupled);
    FAIL() << "accepted an unknown solver";
  } catch (const std::exception& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("pd.solver"), std::string::npos) << what;
    EXPECT_NE(what.find("petsc_matrix_free"), std::string::npos) << what;
    EXPECT_NE(what.find("mumps"), std::string::npos) << what;
  }
}

// A 1-D Laplacian with long-range links, spread over the ranks: SPD, so
// MUMPS's Cholesky fails only when told to size its workspace too small.
Mat bandedSpdMatrix(double diagonal) {
  const PetscInt n = 3000;
  Mat a = nullptr;
  MatCreateAIJ(PETSC_COMM_WORLD, PETSC_DECIDE, PETSC_DECIDE, n, n, 5, nullptr, 5, nullptr, &a);
  PetscInt first = 0, last = 0;
  MatGetOwnershipRange(a, &first, &last);
  for (PetscInt i = first; i < last; ++i)
    for (PetscInt offset : {-30, -1, 0, 1, 30})
      if (i + offset >= 0 && i + offset < n) MatSetValue(a, i, i + offset, offset == 0 ? diagonal : -1.0, INSERT_VALUES);
  MatAssemblyBegin(a, MAT_FINAL_ASSEMBLY);
  MatAssemblyEnd(a, MAT_FINAL_ASSEMBLY);
  return a;
}

TEST(PetscSupport, MumpsFactorsAgainWhenItsWorkspaceIsTooSmall) {
  Mat a = bandedSpdMatrix(5.0);
  // A negative ICNTL(14) shrinks the workspace below MUMPS's own estimate:
  // the factorization fails (INFOG(1) = −9) and is repeated with the default margin.
  auto retried = obm::support::petsc::mumpsCholesky(PETSC_COMM_WORLD, a, "test", {}, -50);
  EXPECT_EQ(retried.attempts, 2);
  EXPECT_EQ(retried.workspace_margin, obm::support::petsc::kMumpsFirstWorkspaceMarginPercent);
  PC pc = nullptr;
  KSPGetPC(retried.ksp, &pc);
  Mat factor = nullptr;
  PCFactorGetMatrix(pc, &factor);
  PetscInt margin = 0;
  MatMumpsGetIcntl(factor, 14, &margin);
  EXPECT_EQ(margin, obm::support::petsc::kMumpsFirstWorkspaceMarginPercent);  // the setting reached MUMPS

  // The retried factor solves: A x = A 1 gives x = 1.
  Vec ones = nullptr, b = nullptr, x = nullptr;
  MatCreateVecs(a, &ones, &b);
  VecDuplicate(ones, &x);
  VecSet(ones, 1.0);
  MatMult(a, ones, b);
  KSPSolve(retried.ksp, b, x);
  VecAXPY(x, -1.0, ones);
  PetscReal error = 0;
  VecNorm(x, NORM_INFINITY, &error);
  EXPECT_LT(error, 1e-12);
  VecDestroy(&ones);
  VecDestroy(&b);
  VecDestroy(&x);
  KSPDestroy(&retried.ksp);
  MatDestroy(&a);
}

TEST(PetscSupport, MumpsWorkspaceThatStaysTooSmallIsNamed) {
  Mat a = bandedSpdMatrix(5.0);
  // One attempt allowed, with a workspace too small: the error names the
  // factorization, MUMPS's code and the option that widens the workspace.
  try {
    obm::support::petsc::mumpsCholesky(PETSC_COMM_WORLD, a, "the test factorization", {}, -50,
                                       /*attempts=*/1);
    FAIL() << "a workspace 50 % below MUMPS's estimate did not fail";
  } catch (const obm::NumericalError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("the test factorization failed"), std::string::npos) << what;
    EXPECT_NE(what.find("INFOG(1) = -9"), std::string::npos) << what;
    EXPECT_NE(what.find("-mat_mumps_icntl_14"), std::string::npos) << what;
  }
  MatDestroy(&a);
}

}  // namespace

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  if (!std::getenv("OMPI_COMM_WORLD_SIZE")) {  // a singleton: keep MPI off the host's interfaces
    setenv("OMPI_MCA_btl", "self,vader", 1);
    setenv("OMPI_MCA_oob_tcp_if_include", "lo", 1);
  }
  if (PetscInitializeNoArguments() != 0) return 1;
  obm::pd::shareCoresAmongRanks(PETSC_COMM_WORLD);
  int rank = 0;
  MPI_Comm_rank(PETSC_COMM_WORLD, &rank);
  if (rank != 0) {  // rank 0 reports; a failure on another rank still fails the run (exit code)
    auto& listeners = ::testing::UnitTest::GetInstance()->listeners();
    delete listeners.Release(listeners.default_result_printer());
  }
  const int result = RUN_ALL_TESTS();
  int worst = 0;
  MPI_Allreduce(&result, &worst, 1, MPI_INT, MPI_MAX, PETSC_COMM_WORLD);
  PetscFinalize();
  return worst;
}
