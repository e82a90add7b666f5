#include "obm/fe/distributed_problem.hpp"
#include "obm/support/morton.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include "obm/errors.hpp"
#include "obm/fe/parallel.hpp"
#include "obm/fe/problem.hpp"
#include "obm/log.hpp"
#include "obm/timing.hpp"

#ifdef OBM_HAVE_PETSC
#include <petscksp.h>

#include "obm/support/petsc.hpp"
#endif

namespace obm::fe {

DofPartition partitionDofs(const Mesh& mesh, const std::vector<char>& dof_kinds,
                           const std::vector<int>& block_index, int ranks) {
  const size_t nn = mesh.nodeCount();
  const std::vector<std::size_t> walk = support::mortonOrder(mesh.nodes);

  long long free_count = 0;
  for (char kind : dof_kinds) free_count += kind == ElasticProblem::kFree;
  DofPartition p;
  p.offsets.assign(ranks + 1, free_count);
  p.offsets[0] = 0;
  p.free_to_global.assign(free_count, -1);
  p.node_owner.assign(nn, 0);
  long long next = 0;
  int owner = 0;
  for (const std::size_t a : walk) {
    // The owner changes where the dofs walked so far reach the next share.
    while (owner + 1 < ranks && next * ranks >= (owner + 1) * free_count) p.offsets[++owner] = next;
    p.node_owner[a] = owner;
    for (int k = 0; k < 3; ++k)
      if (dof_kinds[3 * a + k] == ElasticProblem::kFree) p.free_to_global[block_index[3 * a + k]] = next++;
  }
  while (owner + 1 < ranks) p.offsets[++owner] = next;
  p.element_owner.resize(mesh.elementCount());
  for (size_t e = 0; e < mesh.elementCount(); ++e) p.element_owner[e] = p.node_owner[mesh.element(e)[0]];
  return p;
}

#ifdef OBM_HAVE_PETSC

namespace {

using support::petsc::check;

// CG stops at the relative residual ‖b − K x‖ / ‖b‖ (unpreconditioned) of
// [fe] cg_tolerance (default 1e-12: the solution agrees with CHOLMOD's to
// 1e-10 on the test scenes, docs/parallel.md), or fails after this many.
constexpr PetscInt kMaxIterations = 20000;

}  // namespace

struct DistributedSystem::State {
  const ElasticProblem& problem;
  PetscSolve solve_kind;
  double cg_tolerance;
  DofPartition partition;
  int rank = 0, size = 1;
  PetscInt first = 0, last = 0;  // owned distributed free dofs [first, last)
  Mat k_ff = nullptr, k_fc = nullptr;
  Vec load = nullptr;             // f_F − K_FD g
  Vec rhs = nullptr, x = nullptr;  // work vectors in the K_FF layout
  Vec controls = nullptr, control_work = nullptr;  // K_FC's column layout
  Vec x_all = nullptr, control_all = nullptr;      // everything, on every rank
  VecScatter gather_free = nullptr, gather_controls = nullptr;
  KSP ksp = nullptr;
  bool set_up = false;
  mutable int last_iterations = 0;

  State(const ElasticProblem& p, PetscSolve kind, double tolerance)
      : problem(p), solve_kind(kind), cg_tolerance(tolerance) {}
  ~State() {
    VecScatterDestroy(&gather_free);
    VecScatterDestroy(&gather_controls);
    VecDestroy(&x_all);
    VecDestroy(&control_all);
    VecDestroy(&controls);
    VecDestroy(&control_work);
    VecDestroy(&rhs);
    VecDestroy(&x);
    VecDestroy(&load);
    KSPDestroy(&ksp);
    MatDestroy(&k_fc);
    MatDestroy(&k_ff);
  }

  // Distributed index of each dof: the free ones in K_FF's numbering, the
  // controls by their block index, −1 otherwise (skipped by MatSetValues and,
  // with VEC_IGNORE_NEGATIVE_INDICES, by VecSetValues).
  PetscInt freeIndex(int dof) const {
    return problem.dofKinds()[dof] == ElasticProblem::kFree ? partition.free_to_global[problem.blockIndex()[dof]] : -1;
  }
  PetscInt controlIndex(int dof) const {
    return problem.dofKinds()[dof] == ElasticProblem::kControl ? problem.blockIndex()[dof] : -1;
  }

  void solve(Vec b, Vec solution) const;
  void nearNullSpace();
};

DistributedSystem::DistributedSystem(const ElasticProblem& problem, PetscSolve solve, double cg_tolerance)
    : state_(std::make_unique<State>(problem, solve, cg_tolerance)) {
  parallel::initialize();
  State& s = *state_;
  s.rank = parallel::rank();
  s.size = parallel::size();
  s.partition = partitionDofs(problem.mesh(), problem.dofKinds(), problem.blockIndex(), s.size);
  s.first = static_cast<PetscInt>(s.partition.offsets[s.rank]);
  s.last = static_cast<PetscInt>(s.partition.offsets[s.rank + 1]);
  // What the replicated part (mesh, dof split, partition) has cost so far.
  std::ostringstream out;
  out << "dofs partitioned over " << s.size << " rank(s) along a Morton curve; peak memory per rank before "
      << "assembly (MB):";
  for (double peak : parallel::gatherToRoot(peakMemoryBytes())) out << " " << static_cast<long long>(peak / 1e6);
  if (s.rank == 0) obm::log::info() << out.str();
}

DistributedSystem::~DistributedSystem() = default;

const DofPartition& DistributedSystem::partition() const { return state_->partition; }
bool DistributedSystem::isSetUp() const { return state_->set_up; }
bool DistributedSystem::ownsElement(size_t element) const {
  return state_->partition.element_owner[element] == state_->rank;
}

SolverDiagnostics DistributedSystem::diagnostics() const {
  if (state_->last_iterations > 0) return {{"cg_iterations", double(state_->last_iterations)}};
  return {};
}

void DistributedSystem::assemble() {
  State& s = *state_;
  const Stopwatch assembly_time;
  const ElasticProblem& problem = s.problem;
  const Mesh& mesh = problem.mesh();
  const auto& kinds = problem.dofKinds();
  const PetscInt nf = static_cast<PetscInt>(problem.freeDofCount());
  const PetscInt nc = static_cast<PetscInt>(problem.controlCount());
  const PetscInt owned = s.last - s.first;
  // K_FC's columns (the controls) are split evenly over the ranks.
  const PetscInt control_first = nc * s.rank / s.size, control_last = nc * (s.rank + 1) / s.size;

  // Exact preallocation from the node graph of the owned nodes: every free
  // or control dof of a node that shares an element with an owned node.
  std::vector<int> owned_nodes, local_of(mesh.nodeCount(), -1);
  for (size_t a = 0; a < mesh.nodeCount(); ++a)
    if (s.partition.node_owner[a] == s.rank) {
      local_of[a] = static_cast<int>(owned_nodes.size());
      owned_nodes.push_back(static_cast<int>(a));
    }
  std::vector<PetscInt> ff_diagonal(owned, 0), ff_off(owned, 0), fc_diagonal(owned, 0), fc_off(owned, 0);
  {
    std::vector<std::vector<int>> neighbours(owned_nodes.size());
    const int per = nodesPerElement(mesh.type);
    for (size_t e = 0; e < mesh.elementCount(); ++e) {
      const int* nodes = mesh.element(e);
      for (int i = 0; i < per; ++i)
        if (local_of[nodes[i]] >= 0) {
          auto& list = neighbours[local_of[nodes[i]]];
          list.insert(list.end(), nodes, nodes + per);
        }
    }
    for (size_t i = 0; i < owned_nodes.size(); ++i) {
      auto& list = neighbours[i];
      std::sort(list.begin(), list.end());
      list.erase(std::unique(list.begin(), list.end()), list.end());
      PetscInt ffd = 0, ffo = 0, fcd = 0, fco = 0;
      for (int b : list)
        for (int l = 0; l < 3; ++l) {
          const PetscInt column = s.freeIndex(3 * b + l), control = s.controlIndex(3 * b + l);
          if (column >= 0) ++(column >= s.first && column < s.last ? ffd : ffo);
          if (control >= 0) ++(control >= control_first && control < control_last ? fcd : fco);
        }
      for (int k = 0; k < 3; ++k) {
        const PetscInt row = s.freeIndex(3 * owned_nodes[i] + k);
        if (row < 0) continue;
        ff_diagonal[row - s.first] = ffd, ff_off[row - s.first] = ffo;
        fc_diagonal[row - s.first] = fcd, fc_off[row - s.first] = fco;
      }
      std::vector<int>().swap(list);
    }
  }
  check(MatCreate(PETSC_COMM_WORLD, &s.k_ff), "MatCreate");
  check(MatSetSizes(s.k_ff, owned, owned, nf, nf), "MatSetSizes");
  check(MatSetType(s.k_ff, MATAIJ), "MatSetType");
  check(MatSeqAIJSetPreallocation(s.k_ff, 0, ff_diagonal.data()), "MatSeqAIJSetPreallocation");
  check(MatMPIAIJSetPreallocation(s.k_ff, 0, ff_diagonal.data(), 0, ff_off.data()), "MatMPIAIJSetPreallocation");
  check(MatCreate(PETSC_COMM_WORLD, &s.k_fc), "MatCreate");
  check(MatSetSizes(s.k_fc, owned, control_last - control_first, nf, nc), "MatSetSizes");
  check(MatSetType(s.k_fc, MATAIJ), "MatSetType");
  check(MatSeqAIJSetPreallocation(s.k_fc, 0, fc_diagonal.data()), "MatSeqAIJSetPreallocation");
  check(MatMPIAIJSetPreallocation(s.k_fc, 0, fc_diagonal.data(), 0, fc_off.data()), "MatMPIAIJSetPreallocation");
  check(MatCreateVecs(s.k_ff, &s.x, &s.load), "MatCreateVecs");
  check(VecDuplicate(s.load, &s.rhs), "VecDuplicate");
  // Matrices skip negative indices anyway; a vector only when told to.
  check(VecSetOption(s.load, VEC_IGNORE_NEGATIVE_INDICES, PETSC_TRUE), "VecSetOption");
  check(MatCreateVecs(s.k_fc, &s.controls, nullptr), "MatCreateVecs");
  check(VecDuplicate(s.controls, &s.control_work), "VecDuplicate");

  // This rank's elements: K_FF and K_FC rows by ADD_VALUES (rows owned by
  // other ranks travel at assembly end); the load f − K_FD g likewise.
  const Eigen::VectorXd& data = problem.dataValues();
  std::vector<PetscInt> rows, control_columns;
  std::vector<PetscScalar> element_load;
  auto addLoad = [&](const int* dofs, int n, const double* load) {
    rows.resize(n);
    for (int i = 0; i < n; ++i) rows[i] = s.freeIndex(dofs[i]);
    check(VecSetValues(s.load, n, rows.data(), load, ADD_VALUES), "VecSetValues");
  };
  problem.forEachElementSystem(
      [&s](size_t e) { return s.partition.element_owner[e] == s.rank; },
      [&](const int* dofs, int n, const double* Ke, const double* load) {
        rows.resize(n);
        control_columns.resize(n);
        element_load.assign(n, 0.0);
        bool touches_control = false;
        for (int i = 0; i < n; ++i) {
          rows[i] = s.freeIndex(dofs[i]);
          control_columns[i] = s.controlIndex(dofs[i]);
          touches_control = touches_control || control_columns[i] >= 0;
        }
        // Ke is symmetric, so its column-major storage reads as row-major.
        check(MatSetValues(s.k_ff, n, rows.data(), n, rows.data(), Ke, ADD_VALUES), "MatSetValues");
        if (touches_control)
          check(MatSetValues(s.k_fc, n, rows.data(), n, control_columns.data(), Ke, ADD_VALUES), "MatSetValues");
        for (int i = 0; i < n; ++i) {
          if (rows[i] < 0) continue;
          double value = load ? load[i] : 0.0;
          for (int j = 0; j < n; ++j)
            if (kinds[dofs[j]] == ElasticProblem::kData) value -= Ke[i + j * n] * data(problem.blockIndex()[dofs[j]]);
          element_load[i] = value;
        }
        check(VecSetValues(s.load, n, rows.data(), element_load.data(), ADD_VALUES), "VecSetValues");
      },
      addLoad);
  check(MatAssemblyBegin(s.k_ff, MAT_FINAL_ASSEMBLY), "MatAssemblyBegin");
  check(MatAssemblyEnd(s.k_ff, MAT_FINAL_ASSEMBLY), "MatAssemblyEnd");
  check(MatAssemblyBegin(s.k_fc, MAT_FINAL_ASSEMBLY), "MatAssemblyBegin");
  check(MatAssemblyEnd(s.k_fc, MAT_FINAL_ASSEMBLY), "MatAssemblyEnd");
  check(VecAssemblyBegin(s.load), "VecAssemblyBegin");
  check(VecAssemblyEnd(s.load), "VecAssemblyEnd");
  check(MatSetOption(s.k_ff, MAT_SPD, PETSC_TRUE), "MatSetOption");
  check(VecScatterCreateToAll(s.x, &s.gather_free, &s.x_all), "VecScatterCreateToAll");
  check(VecScatterCreateToAll(s.controls, &s.gather_controls, &s.control_all), "VecScatterCreateToAll");

  MatInfo info;
  check(MatGetInfo(s.k_ff, MAT_GLOBAL_SUM, &info), "MatGetInfo");
  std::ostringstream out;
  out << "assembled distributed K_FF (" << nf << " x " << nf << ", " << static_cast<long long>(info.nz_used)
      << " entries) on " << s.size << " rank(s), " << owned << " rows on rank 0 in " << assembly_time.seconds()
      << " s";
  if (s.rank == 0) obm::log::info() << out.str();
}

void DistributedSystem::State::nearNullSpace() {
  // The six rigid motions restricted to the free dofs (translations e_k and
  // rotations ω × (x − c)), orthonormalized. MatNullSpaceCreateRigidBody
  // needs all three components of every node in the matrix, and a node with
  // one Dirichlet component has only two here.
  const Mesh& mesh = problem.mesh();
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& p : mesh.nodes) centre += Eigen::Vector3d(p[0], p[1], p[2]);
  centre /= std::max<double>(1.0, static_cast<double>(mesh.nodeCount()));
  Vec modes[6];
  for (auto& mode : modes) check(VecDuplicate(x, &mode), "VecDuplicate");
  for (size_t a = 0; a < mesh.nodeCount(); ++a) {
    if (partition.node_owner[a] != rank) continue;
    const Eigen::Vector3d r = Eigen::Vector3d(mesh.nodes[a][0], mesh.nodes[a][1], mesh.nodes[a][2]) - centre;
    for (int k = 0; k < 3; ++k) {
      const PetscInt row = freeIndex(static_cast<int>(3 * a + k));
      if (row < 0) continue;
      for (int m = 0; m < 6; ++m) {
        const double value = m < 3 ? (m == k ? 1.0 : 0.0)
                                   : Eigen::Vector3d::Unit(m - 3).cross(r).dot(Eigen::Vector3d::Unit(k));
        check(VecSetValue(modes[m], row, value, INSERT_VALUES), "VecSetValue");
      }
    }
  }
  for (auto& mode : modes) {
    check(VecAssemblyBegin(mode), "VecAssemblyBegin");
    check(VecAssemblyEnd(mode), "VecAssemblyEnd");
  }
  for (int m = 0; m < 6; ++m) {  // modified Gram–Schmidt
    for (int j = 0; j < m; ++j) {
      PetscScalar dot = 0;
      check(VecDot(modes[m], modes[j], &dot), "VecDot");
      check(VecAXPY(modes[m], -dot, modes[j]), "VecAXPY");
    }
    PetscReal norm = 0;
    check(VecNormalize(modes[m], &norm), "VecNormalize");
  }
  MatNullSpace space = nullptr;
  check(MatNullSpaceCreate(PETSC_COMM_WORLD, PETSC_FALSE, 6, modes, &space), "MatNullSpaceCreate");
  check(MatSetNearNullSpace(k_ff, space), "MatSetNearNullSpace");
  check(MatNullSpaceDestroy(&space), "MatNullSpaceDestroy");
  for (auto& mode : modes) VecDestroy(&mode);
}

void DistributedSystem::setUp() {
  State& s = *state_;
  const Stopwatch setup_time;
  const bool cg = s.solve_kind == PetscSolve::kCgAmg;
  // PETSC_OPTIONS may refine the choice (e.g. -pc_gamg_threshold), never replace the scene's.
  const auto petsc_options = [](KSP ksp) { check(KSPSetFromOptions(ksp), "KSPSetFromOptions"); };
  if (cg) {
    check(KSPCreate(PETSC_COMM_WORLD, &s.ksp), "KSPCreate");
    check(KSPSetOperators(s.ksp, s.k_ff, s.k_ff), "KSPSetOperators");
    PC pc = nullptr;
    check(KSPGetPC(s.ksp, &pc), "KSPGetPC");
    s.nearNullSpace();
    check(KSPSetType(s.ksp, KSPCG), "KSPSetType");
    check(KSPSetNormType(s.ksp, KSP_NORM_UNPRECONDITIONED), "KSPSetNormType");
    check(KSPSetTolerances(s.ksp, s.cg_tolerance, 0.0, PETSC_DEFAULT, kMaxIterations), "KSPSetTolerances");
    check(PCSetType(pc, PCGAMG), "PCSetType");
    petsc_options(s.ksp);
    check(KSPSetUp(s.ksp), "KSPSetUp");
  }
  std::ostringstream out;
  if (cg) {
    out << "CG + GAMG (rigid-body near-null space, relative tolerance " << s.cg_tolerance << ")";
  } else {
    const support::petsc::MumpsFactorization factorization = support::petsc::mumpsCholesky(
        PETSC_COMM_WORLD, s.k_ff, "the MUMPS Cholesky factorization of K_FF", petsc_options);
    s.ksp = factorization.ksp;
    out << "MUMPS Cholesky (workspace margin " << factorization.workspace_margin << " %, " << factorization.attempts
        << (factorization.attempts == 1 ? " attempt)" : " attempts)");
  }
  s.set_up = true;
  out << " set up in " << setup_time.seconds() << " s; peak memory per rank (MB):";
  const std::vector<double> peaks = parallel::gatherToRoot(peakMemoryBytes());
  for (double peak : peaks) out << " " << static_cast<long long>(peak / 1e6);
  if (s.rank == 0) obm::log::info() << out.str();
}

void DistributedSystem::State::solve(Vec b, Vec solution) const {
  check(KSPSolve(ksp, b, solution), "KSPSolve");
  KSPConvergedReason reason;
  check(KSPGetConvergedReason(ksp, &reason), "KSPGetConvergedReason");
  PetscInt iterations = 0;
  check(KSPGetIterationNumber(ksp, &iterations), "KSPGetIterationNumber");
  last_iterations = static_cast<int>(iterations);
  if (reason < 0)
    throw NumericalError(std::string("the distributed solve of K_FF did not converge: ") +
                         KSPConvergedReasons[reason] + " after " + std::to_string(iterations) + " iterations");
}

Eigen::MatrixXd DistributedSystem::solveFree(const Eigen::MatrixXd& controls) const {
  State& s = *state_;
  const auto& free_to_global = s.partition.free_to_global;
  Eigen::MatrixXd u_free(static_cast<Eigen::Index>(free_to_global.size()), controls.cols());
  PetscInt control_first = 0, control_last = 0;
  check(VecGetOwnershipRange(s.controls, &control_first, &control_last), "VecGetOwnershipRange");
  const Stopwatch solve_time;
  for (Eigen::Index v = 0; v < controls.cols(); ++v) {
    // rhs = (f_F − K_FD g) − K_FC ν
    PetscScalar* nu = nullptr;
    check(VecGetArray(s.controls, &nu), "VecGetArray");
    for (PetscInt j = control_first; j < control_last; ++j) nu[j - control_first] = controls(j, v);
    check(VecRestoreArray(s.controls, &nu), "VecRestoreArray");
    check(MatMult(s.k_fc, s.controls, s.rhs), "MatMult");
    check(VecAYPX(s.rhs, -1.0, s.load), "VecAYPX");
    s.solve(s.rhs, s.x);
    check(VecScatterBegin(s.gather_free, s.x, s.x_all, INSERT_VALUES, SCATTER_FORWARD), "VecScatterBegin");
    check(VecScatterEnd(s.gather_free, s.x, s.x_all, INSERT_VALUES, SCATTER_FORWARD), "VecScatterEnd");
    const PetscScalar* all = nullptr;
    check(VecGetArrayRead(s.x_all, &all), "VecGetArrayRead");
    for (size_t j = 0; j < free_to_global.size(); ++j) u_free(static_cast<Eigen::Index>(j), v) = all[free_to_global[j]];
    check(VecRestoreArrayRead(s.x_all, &all), "VecRestoreArrayRead");
  }
  std::ostringstream out;
  out << "distributed solve of " << controls.cols() << " right-hand side(s) in " << solve_time.seconds() << " s";
  if (s.solve_kind == PetscSolve::kCgAmg) out << ", " << s.last_iterations << " CG iterations (last)";
  out << "; peak memory per rank (MB):";
  const std::vector<double> peaks = parallel::gatherToRoot(peakMemoryBytes());
  for (double peak : peaks) out << " " << static_cast<long long>(peak / 1e6);
  if (s.rank == 0) obm::log::info() << out.str();
  return u_free;
}

Eigen::VectorXd DistributedSystem::controlAdjoint(const Eigen::VectorXd& w_free) const {
  State& s = *state_;
  const auto& free_to_global = s.partition.free_to_global;
  PetscScalar* w = nullptr;
  check(VecGetArray(s.rhs, &w), "VecGetArray");
  for (size_t j = 0; j < free_to_global.size(); ++j) {
    const PetscInt row = static_cast<PetscInt>(free_to_global[j]);
    if (row >= s.first && row < s.last) w[row - s.first] = w_free(static_cast<Eigen::Index>(j));
  }
  check(VecRestoreArray(s.rhs, &w), "VecRestoreArray");
  s.solve(s.rhs, s.x);  // K_FF symmetric: K_FF⁻ᵀ = K_FF⁻¹, the same preconditioner or factor
  check(MatMultTranspose(s.k_fc, s.x, s.control_work), "MatMultTranspose");
  check(VecScatterBegin(s.gather_controls, s.control_work, s.control_all, INSERT_VALUES, SCATTER_FORWARD),
        "VecScatterBegin");
  check(VecScatterEnd(s.gather_controls, s.control_work, s.control_all, INSERT_VALUES, SCATTER_FORWARD),
        "VecScatterEnd");
  PetscInt nc = 0;
  check(VecGetSize(s.control_all, &nc), "VecGetSize");
  Eigen::VectorXd correction(nc);
  const PetscScalar* all = nullptr;
  check(VecGetArrayRead(s.control_all, &all), "VecGetArrayRead");
  for (PetscInt j = 0; j < nc; ++j) correction(j) = all[j];
  check(VecRestoreArrayRead(s.control_all, &all), "VecRestoreArrayRead");
  return correction;
}

#else  // without PETSc: the PETSc paths refuse a scene before it gets here (their readers below)

struct DistributedSystem::State {};
DistributedSystem::DistributedSystem(const ElasticProblem&, PetscSolve, double) { parallel::initialize(); }
DistributedSystem::~DistributedSystem() = default;
void DistributedSystem::assemble() {}
void DistributedSystem::setUp() {}
bool DistributedSystem::isSetUp() const { return false; }
Eigen::MatrixXd DistributedSystem::solveFree(const Eigen::MatrixXd&) const { return {}; }
Eigen::VectorXd DistributedSystem::controlAdjoint(const Eigen::VectorXd&) const { return {}; }
bool DistributedSystem::ownsElement(size_t) const { return true; }
SolverDiagnostics DistributedSystem::diagnostics() const { return {}; }
const DofPartition& DistributedSystem::partition() const { throw std::logic_error("no PETSc in this build"); }

#endif

namespace {

struct PetscOptions : LinearSolverOptions {
  PetscSolve solve = PetscSolve::kCgAmg;
  double cg_tolerance = 1e-12;
};

void requirePetsc(scene::Table& fe, const std::string& name) {
  if (!parallel::available())
    fe.fail("solver", "\"" + name + "\" needs PETSc, and this fe_solver was built without it: use \"cholmod\"");
}

std::unique_ptr<LinearSystem> makeDistributed(const ElasticProblem& problem, const LinearSolverOptions& options,
                                              std::string_view name) {
  const auto& petsc = optionsOf<PetscOptions>(options, name);
  return std::make_unique<DistributedSystem>(problem, petsc.solve, petsc.cg_tolerance);
}

}  // namespace

LinearSolverKind cgAmgSolver() {
  LinearSolverKind kind;
  kind.name = "cg_amg";
  kind.summary = "CG with PETSc's algebraic multigrid (GAMG), distributed over the MPI ranks";
  kind.keys = {"cg_tolerance"};
  kind.read = [](scene::Table& fe) {
    requirePetsc(fe, "cg_amg");
    auto options = std::make_shared<PetscOptions>();
    // CG stops at |r| <= cg_tolerance |b| (unpreconditioned residual), as pd.cg_tolerance.
    options->cg_tolerance = fe.positiveNumber("cg_tolerance", options->cg_tolerance);
    return std::shared_ptr<const LinearSolverOptions>(options);
  };
  kind.make = [](const ElasticProblem& problem, const LinearSolverOptions& options) {
    return makeDistributed(problem, options, "cg_amg");
  };
  return kind;
}

LinearSolverKind mumpsSolver() {
  LinearSolverKind kind;
  kind.name = "mumps";
  kind.summary = "MUMPS sparse Cholesky through PETSc, distributed over the MPI ranks";
  kind.read = [](scene::Table& fe) {
    requirePetsc(fe, "mumps");
    auto options = std::make_shared<PetscOptions>();
    options->solve = PetscSolve::kMumps;
    return std::shared_ptr<const LinearSolverOptions>(options);
  };
  kind.make = [](const ElasticProblem& problem, const LinearSolverOptions& options) {
    return makeDistributed(problem, options, "mumps");
  };
  return kind;
}

}  // namespace obm::fe
