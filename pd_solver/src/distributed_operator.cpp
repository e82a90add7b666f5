#ifdef OBM_HAVE_PETSC
#include "obm/pd/distributed_operator.hpp"
#include "obm/support/morton.hpp"

#include <omp.h>

#include <Eigen/LU>
#include <cstdlib>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <string>
#include <tuple>
#include <unordered_set>

#include "obm/errors.hpp"
#include "obm/support/petsc.hpp"
#include "obm/timing.hpp"

namespace obm::pd {
namespace {

using support::petsc::check;

// Brings the ghost entries of `ghosted` up to date from their owners, then
// hands `read` its local form: the owned entries, then the ghosts. `name`
// ("u", "theta") tells the vector apart in errors.
template <class Read>
void readWithGhosts(Vec ghosted, const std::string& name, Read&& read) {
  check(VecGhostUpdateBegin(ghosted, INSERT_VALUES, SCATTER_FORWARD), ("VecGhostUpdateBegin(" + name + ")").c_str());
  check(VecGhostUpdateEnd(ghosted, INSERT_VALUES, SCATTER_FORWARD), ("VecGhostUpdateEnd(" + name + ")").c_str());
  Vec local;
  const PetscScalar* values;
  check(VecGhostGetLocalForm(ghosted, &local), ("VecGhostGetLocalForm(" + name + ")").c_str());
  check(VecGetArrayRead(local, &values), "VecGetArrayRead");
  read(values);
  check(VecRestoreArrayRead(local, &values), "VecRestoreArrayRead");
  check(VecGhostRestoreLocalForm(ghosted, &local), ("VecGhostRestoreLocalForm(" + name + ")").c_str());
}

// Runs `local` on every rank; if it throws on any rank, every rank throws:
// the rank's own error, or one saying that another rank failed (so that no
// rank waits in a collective the others never reach).
template <class F>
void collectively(MPI_Comm communicator, F&& local) {
  int failed = 0;
  std::string message;
  bool config = false;
  try {
    local();
  } catch (const ConfigError& e) {
    failed = 1, config = true, message = e.what();
  } catch (const std::exception& e) {
    failed = 1, message = e.what();
  }
  int any = 0;
  MPI_Allreduce(&failed, &any, 1, MPI_INT, MPI_MAX, communicator);
  if (!any) return;
  if (!failed) throw NumericalError("another MPI rank failed while setting up the distributed PD operator");
  if (config) throw ConfigError(message);
  throw NumericalError(message);
}

}  // namespace

void shareCoresAmongRanks(MPI_Comm communicator) {
  MPI_Comm node;
  MPI_Comm_split_type(communicator, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &node);
  int ranks_on_node = 1;
  MPI_Comm_size(node, &ranks_on_node);
  MPI_Comm_free(&node);
  if (std::getenv("OMP_NUM_THREADS")) return;
  omp_set_num_threads(std::max(1, omp_get_num_procs() / ranks_on_node));
}

std::vector<double> peakMemoryPerRank(MPI_Comm communicator) {
  int size = 1;
  MPI_Comm_size(communicator, &size);
  const double mine = double(peakMemoryBytes());
  std::vector<double> all(size_t(size), 0.0);
  MPI_Allgather(&mine, 1, MPI_DOUBLE, all.data(), 1, MPI_DOUBLE, communicator);
  return all;
}

Partition partitionPoints(const std::vector<Vec3>& x, int ranks) {
  const size_t n = x.size();
  Partition result;
  result.point_at = support::mortonOrder(x);
  result.position.resize(n);
  for (size_t q = 0; q < n; ++q) result.position[result.point_at[q]] = (long long)q;
  result.first.resize(size_t(ranks) + 1);
  for (int r = 0; r <= ranks; ++r) result.first[size_t(r)] = (long long)(n * size_t(r) / size_t(ranks));
  return result;
}

DistributedLpsOperator::DistributedLpsOperator(const PointCloud& points, const Settings& settings,
                                               const std::vector<char>& free_mask, MPI_Comm communicator)
    : communicator_(communicator), settings_(settings) {
  MPI_Comm_rank(communicator_, &rank_);
  MPI_Comm_size(communicator_, &size_);
  const size_t n = points.size();
  partition_ = partitionPoints(points.x, size_);
  const long long begin = partition_.first[size_t(rank_)], end = partition_.first[size_t(rank_) + 1];
  owned_ = size_t(end - begin);

  // The piece: owned points, then every point within 2·reach of one (cells
  // of that width: such a point lies in a neighbouring cell of an owned one).
  const double reach = settings.quadrature_rule.reach();
  const double cell = 2 * reach * (1 + 1e-9);
  auto cellOf = [&](const Vec3& p) {
    return std::make_tuple(std::llround(std::floor(p[0] / cell)), std::llround(std::floor(p[1] / cell)),
                           std::llround(std::floor(p[2] / cell)));
  };
  auto hash = [](long long a, long long b, long long c) {
    return uint64_t(a) * 73856093ULL ^ uint64_t(b) * 19349663ULL ^ uint64_t(c) * 83492791ULL;
  };
  std::unordered_set<uint64_t> near_cells;  // hashed: a collision only adds points to the layer
  for (long long q = begin; q < end; ++q) {
    const auto [a, b, c] = cellOf(points.x[partition_.point_at[size_t(q)]]);
    for (long long da = -1; da <= 1; ++da)
      for (long long db = -1; db <= 1; ++db)
        for (long long dc = -1; dc <= 1; ++dc) near_cells.insert(hash(a + da, b + db, c + dc));
  }
  for (long long q = begin; q < end; ++q) piece_.push_back(partition_.point_at[size_t(q)]);
  for (size_t q = 0; q < n; ++q) {
    if ((long long)q >= begin && (long long)q < end) continue;
    const size_t i = partition_.point_at[q];
    const auto [a, b, c] = cellOf(points.x[i]);
    if (near_cells.count(hash(a, b, c))) piece_.push_back(i);
  }
  piece_points_.x.reserve(piece_.size());
  for (size_t i : piece_) {
    piece_points_.x.push_back(points.x[i]);
    piece_points_.volume.push_back(points.volume[i]);
  }

  // Families of the piece, the bond filters' counts over the owned points
  // summed over the ranks, the load-carrying check of the owned points.
  collectively(communicator_, [&] {
    family_ = buildFamilies(piece_points_, settings, owned_);
  });
  cut_by_filter_.assign(family_.cut_by_filter.size(), 0);
  {
    std::vector<unsigned long long> local(family_.cut_by_filter.begin(), family_.cut_by_filter.end()),
        total(local.size());
    MPI_Allreduce(local.data(), total.data(), int(local.size()), MPI_UNSIGNED_LONG_LONG, MPI_SUM, communicator_);
    for (size_t f = 0; f < total.size(); ++f) {
      cut_by_filter_[f] = size_t(total[f]);
      if (total[f] == 0)
        throw ConfigError(settings.bond_filters[f].name +
                          ": the bond filter cuts no bond: it lies outside the body "
                          "(check origin, edge_a, edge_b against pd.boxes)");
    }
  }
  collectively(communicator_, [&] {
    std::vector<char> layer(piece_.size(), 1);
    std::fill(layer.begin(), layer.begin() + long(owned_), 0);
    checkLoadCarrying(piece_points_, family_, &layer);
    local_ = std::make_unique<LpsOperator>(piece_points_, family_, settings.material);
  });

  // The δ ghosts: neighbours of owned points owned by another rank.
  std::vector<char> is_ghost(piece_.size(), 0);
  for (size_t i = 0; i < owned_; ++i)
    for (int64_t b = family_.begin(i); b < family_.end(i); ++b)
      if (size_t(family_.neighbours[b]) >= owned_) is_ghost[size_t(family_.neighbours[b])] = 1;
  slot_.assign(piece_.size(), -1);
  for (size_t l = 0; l < owned_; ++l) slot_[l] = (long long)l;
  std::vector<PetscInt> ghost_points;
  for (size_t l = owned_; l < piece_.size(); ++l)
    if (is_ghost[l]) {
      slot_[l] = (long long)(owned_ + ghosts_.size());
      ghosts_.push_back(int(l));
      ghost_points.push_back(PetscInt(partition_.position[piece_[l]]));
    }
  check(VecCreateGhostBlock(communicator_, 3, PetscInt(3 * owned_), PETSC_DECIDE, PetscInt(ghost_points.size()),
                            ghost_points.data(), &u_ghosted_),
        "VecCreateGhostBlock");
  check(VecCreateGhost(communicator_, PetscInt(owned_), PETSC_DECIDE, PetscInt(ghost_points.size()),
                       ghost_points.data(), &theta_ghosted_),
        "VecCreateGhost");
  check(VecCreateMPI(communicator_, PetscInt(3 * owned_), PETSC_DECIDE, &rhs_), "VecCreateMPI");
  check(VecDuplicate(rhs_, &solution_), "VecDuplicate");
  u_piece_.setZero(Eigen::Index(3 * piece_.size()));
  theta_piece_.setZero(Eigen::Index(piece_.size()));
  y_piece_.setZero(Eigen::Index(3 * piece_.size()));

  piece_free_.resize(piece_.size());
  for (size_t l = 0; l < piece_.size(); ++l) piece_free_[l] = free_mask[piece_[l]];

  // Per point, gathered: bond counts and 1/m (the output's fields).
  Eigen::VectorXd owned_values(Eigen::Index(2 * owned_));
  for (size_t l = 0; l < owned_; ++l) {
    owned_values[Eigen::Index(2 * l)] = double(family_.end(l) - family_.begin(l));
    owned_values[Eigen::Index(2 * l + 1)] = family_.m[l] > 0 ? 1.0 / family_.m[l] : 0.0;
  }
  Vec gathered_input;
  check(VecCreateMPIWithArray(communicator_, 2, PetscInt(2 * owned_), PETSC_DECIDE, owned_values.data(), &gathered_input),
        "VecCreateMPIWithArray");
  const Eigen::VectorXd values = gatherOut(gathered_input, 2);
  VecDestroy(&gathered_input);
  bond_count_.resize(n);
  inverse_m_.resize(n);
  bond_total_ = 0;
  for (size_t i = 0; i < n; ++i) {
    bond_count_[i] = int(values[Eigen::Index(2 * i)]);
    inverse_m_[i] = values[Eigen::Index(2 * i + 1)];
    bond_total_ += size_t(bond_count_[i]);
  }
}

DistributedLpsOperator::~DistributedLpsOperator() {
  KSPDestroy(&ksp_);
  MatDestroy(&system_);
  VecDestroy(&u_ghosted_);
  VecDestroy(&theta_ghosted_);
  VecDestroy(&rhs_);
  VecDestroy(&solution_);
}

void DistributedLpsOperator::multiply(Vec x, Vec y, bool free_rows_only) const {
  // 1. u ghosts (width δ).
  check(VecCopy(x, u_ghosted_), "VecCopy");
  if (free_rows_only) {
    PetscScalar* owned;
    check(VecGetArray(u_ghosted_, &owned), "VecGetArray");
    for (size_t l = 0; l < owned_; ++l)
      if (!piece_free_[l]) owned[3 * l] = owned[3 * l + 1] = owned[3 * l + 2] = 0;
    check(VecRestoreArray(u_ghosted_, &owned), "VecRestoreArray");
  }
  readWithGhosts(u_ghosted_, "u", [&](const PetscScalar* values) {
    for (size_t l = 0; l < piece_.size(); ++l)
      if (slot_[l] >= 0)
        for (int c = 0; c < 3; ++c) u_piece_[Eigen::Index(3 * l + c)] = values[3 * slot_[l] + c];
  });
  // 2. θ of the owned points, then θ ghosts (width δ).
  local_->dilatationRows(u_piece_, owned_, theta_piece_);
  {
    PetscScalar* owned;
    check(VecGetArray(theta_ghosted_, &owned), "VecGetArray");
    for (size_t l = 0; l < owned_; ++l) owned[l] = theta_piece_[Eigen::Index(l)];
    check(VecRestoreArray(theta_ghosted_, &owned), "VecRestoreArray");
  }
  readWithGhosts(theta_ghosted_, "theta", [&](const PetscScalar* values) {
    for (size_t g = 0; g < ghosts_.size(); ++g) theta_piece_[ghosts_[g]] = values[owned_ + g];
  });
  // 3. The owned rows.
  local_->applyRows(u_piece_, theta_piece_, owned_, y_piece_);
  PetscScalar* out;
  check(VecGetArray(y, &out), "VecGetArray");
  if (free_rows_only) {
    const PetscScalar* in;
    check(VecGetArrayRead(x, &in), "VecGetArrayRead");
    for (size_t l = 0; l < owned_; ++l)
      for (int c = 0; c < 3; ++c)
        out[3 * l + c] = piece_free_[l] ? y_piece_[Eigen::Index(3 * l + c)] : in[3 * l + c];
    check(VecRestoreArrayRead(x, &in), "VecRestoreArrayRead");
  } else {
    for (size_t d = 0; d < 3 * owned_; ++d) out[d] = y_piece_[Eigen::Index(d)];
  }
  check(VecRestoreArray(y, &out), "VecRestoreArray");
}

void DistributedLpsOperator::scatterIn(const Eigen::VectorXd& full, Vec v, int components) const {
  PetscScalar* out;
  check(VecGetArray(v, &out), "VecGetArray");
  for (size_t l = 0; l < owned_; ++l)
    for (int c = 0; c < components; ++c)
      out[size_t(components) * l + size_t(c)] = full[Eigen::Index(size_t(components) * piece_[l] + size_t(c))];
  check(VecRestoreArray(v, &out), "VecRestoreArray");
}

Eigen::VectorXd DistributedLpsOperator::gatherOut(Vec v, int components) const {
  Vec all;
  VecScatter to_all;
  check(VecScatterCreateToAll(v, &to_all, &all), "VecScatterCreateToAll");
  check(VecScatterBegin(to_all, v, all, INSERT_VALUES, SCATTER_FORWARD), "VecScatterBegin");
  check(VecScatterEnd(to_all, v, all, INSERT_VALUES, SCATTER_FORWARD), "VecScatterEnd");
  const PetscScalar* values;
  check(VecGetArrayRead(all, &values), "VecGetArrayRead");
  const size_t n = partition_.point_at.size();
  Eigen::VectorXd full(Eigen::Index(size_t(components) * n));
  for (size_t q = 0; q < n; ++q)
    for (int c = 0; c < components; ++c)
      full[Eigen::Index(size_t(components) * partition_.point_at[q] + size_t(c))] = values[size_t(components) * q + size_t(c)];
  check(VecRestoreArrayRead(all, &values), "VecRestoreArrayRead");
  VecScatterDestroy(&to_all);
  VecDestroy(&all);
  return full;
}

void DistributedLpsOperator::applyInto(const Eigen::VectorXd& u, Eigen::VectorXd& y) const {
  scatterIn(u, rhs_, 3);
  multiply(rhs_, solution_, /*free_rows_only=*/false);
  y = gatherOut(solution_, 3);
}

Eigen::VectorXd DistributedLpsOperator::dilatation(const Eigen::VectorXd& u) const {
  scatterIn(u, rhs_, 3);
  multiply(rhs_, solution_, false);  // leaves θ of the owned points in theta_ghosted_
  return gatherOut(theta_ghosted_, 1);
}

std::vector<Eigen::Matrix3d> DistributedLpsOperator::diagonalBlocks() const {
  const std::vector<Eigen::Matrix3d> blocks = local_->diagonalBlocks();
  Eigen::VectorXd owned(Eigen::Index(9 * owned_));
  for (size_t l = 0; l < owned_; ++l) owned.segment<9>(Eigen::Index(9 * l)) = blocks[l].reshaped();
  Vec v;
  check(VecCreateMPIWithArray(communicator_, 9, PetscInt(9 * owned_), PETSC_DECIDE, owned.data(), &v),
        "VecCreateMPIWithArray");
  const Eigen::VectorXd all = gatherOut(v, 9);
  VecDestroy(&v);
  std::vector<Eigen::Matrix3d> result(partition_.point_at.size());
  for (size_t i = 0; i < result.size(); ++i) result[i] = all.segment<9>(Eigen::Index(9 * i)).reshaped(3, 3);
  return result;
}

void DistributedLpsOperator::precondition(Vec r, Vec z) const {
  const PetscScalar* in;
  PetscScalar* out;
  check(VecGetArrayRead(r, &in), "VecGetArrayRead");
  check(VecGetArray(z, &out), "VecGetArray");
  for (size_t l = 0; l < owned_; ++l) {
    const Vec3 zl = inverse_blocks_[l] * Vec3(in[3 * l], in[3 * l + 1], in[3 * l + 2]);
    for (int c = 0; c < 3; ++c) out[3 * l + c] = zl[c];
  }
  check(VecRestoreArray(z, &out), "VecRestoreArray");
  check(VecRestoreArrayRead(r, &in), "VecRestoreArrayRead");
}

void DistributedLpsOperator::assembleFreeMatrix() {
  // Rows of K for the owned free points (columns of the piece: the
  // dilatation part reaches 2δ, inside the piece), restricted to free
  // columns; identity rows for the owned constrained points.
  std::vector<char> rows(piece_.size(), 0);
  for (size_t l = 0; l < owned_; ++l) rows[l] = piece_free_[l];
  const long long begin = partition_.first[size_t(rank_)], end = partition_.first[size_t(rank_) + 1];
  const LpsOperator::RowMatrix k = local_->assemble(rows);
  std::vector<PetscInt> diagonal_count(3 * owned_, 0), off_count(3 * owned_, 0);
  auto globalColumn = [&](Eigen::Index column) {
    return PetscInt(3 * partition_.position[piece_[size_t(column / 3)]] + column % 3);
  };
  for (size_t d = 0; d < 3 * owned_; ++d) {
    if (!piece_free_[d / 3]) {
      diagonal_count[d] = 1;
      continue;
    }
    for (LpsOperator::RowMatrix::InnerIterator it(k, Eigen::Index(d)); it; ++it) {
      if (!piece_free_[size_t(it.col() / 3)]) continue;
      const PetscInt g = globalColumn(it.col());
      (g >= 3 * begin && g < 3 * end ? diagonal_count : off_count)[d]++;
    }
  }
  check(MatCreateAIJ(communicator_, PetscInt(3 * owned_), PetscInt(3 * owned_), PETSC_DETERMINE, PETSC_DETERMINE, 0,
                     diagonal_count.data(), 0, off_count.data(), &system_),
        "MatCreateAIJ");
  std::vector<PetscInt> columns;
  std::vector<PetscScalar> values;
  for (size_t d = 0; d < 3 * owned_; ++d) {
    const PetscInt row = PetscInt(3 * begin + (long long)d);
    columns.clear();
    values.clear();
    if (!piece_free_[d / 3]) {
      columns.push_back(row);
      values.push_back(1.0);
    } else {
      for (LpsOperator::RowMatrix::InnerIterator it(k, Eigen::Index(d)); it; ++it) {
        if (!piece_free_[size_t(it.col() / 3)]) continue;
        columns.push_back(globalColumn(it.col()));
        values.push_back(it.value());
      }
    }
    check(MatSetValues(system_, 1, &row, PetscInt(columns.size()), columns.data(), values.data(), INSERT_VALUES),
          "MatSetValues");
  }
  check(MatAssemblyBegin(system_, MAT_FINAL_ASSEMBLY), "MatAssemblyBegin");
  check(MatAssemblyEnd(system_, MAT_FINAL_ASSEMBLY), "MatAssemblyEnd");
  check(MatSetOption(system_, MAT_SYMMETRIC, PETSC_TRUE), "MatSetOption");
  check(MatSetOption(system_, MAT_SPD, PETSC_TRUE), "MatSetOption");
}

namespace {

PetscErrorCode multiplyShell(Mat a, Vec x, Vec y) {
  void* context;
  PetscCall(MatShellGetContext(a, &context));
  try {
    static_cast<const DistributedLpsOperator*>(context)->multiply(x, y, /*free_rows_only=*/true);
  } catch (const std::exception&) {
    return PETSC_ERR_LIB;
  }
  return 0;
}

PetscErrorCode preconditionShell(PC pc, Vec r, Vec z) {
  void* context;
  PetscCall(PCShellGetContext(pc, &context));
  static_cast<const DistributedLpsOperator*>(context)->applyPreconditioner(r, z);
  return 0;
}

}  // namespace

void DistributedLpsOperator::applyPreconditioner(Vec r, Vec z) const { precondition(r, z); }

void DistributedLpsOperator::setUpSolver(Method method) {
  method_ = method;
  if (method_ == Method::kMumpsCholesky) {
    assembleFreeMatrix();
    ksp_ = support::petsc::mumpsCholesky(communicator_, system_, "the MUMPS Cholesky factorization of K_FF").ksp;
    return;
  }
  // The serial matrix_free preconditioner: inverse 3×3 diagonal blocks of K
  // at free points (identity rows elsewhere).
  const std::vector<Eigen::Matrix3d> blocks = local_->diagonalBlocks();
  inverse_blocks_.resize(owned_);
  for (size_t l = 0; l < owned_; ++l)
    inverse_blocks_[l] = piece_free_[l] ? Eigen::Matrix3d(blocks[l].inverse()) : Eigen::Matrix3d::Identity();
  check(MatCreateShell(communicator_, PetscInt(3 * owned_), PetscInt(3 * owned_), PETSC_DETERMINE, PETSC_DETERMINE,
                       this, &system_),
        "MatCreateShell");
  check(MatShellSetOperation(system_, MATOP_MULT, (void (*)(void))multiplyShell), "MatShellSetOperation");
  check(KSPCreate(communicator_, &ksp_), "KSPCreate");
  check(KSPSetOperators(ksp_, system_, system_), "KSPSetOperators");
  check(KSPSetType(ksp_, KSPCG), "KSPSetType");
  check(KSPSetNormType(ksp_, KSP_NORM_UNPRECONDITIONED), "KSPSetNormType");
  check(KSPSetTolerances(ksp_, settings_.cg_tolerance, 0.0, PETSC_DEFAULT, PetscInt(settings_.cg_max_iterations)),
        "KSPSetTolerances");
  PC pc;
  check(KSPGetPC(ksp_, &pc), "KSPGetPC");
  check(PCSetType(pc, PCSHELL), "PCSetType");
  check(PCShellSetContext(pc, this), "PCShellSetContext");
  check(PCShellSetApply(pc, preconditionShell), "PCShellSetApply");
  check(KSPSetUp(ksp_), "KSPSetUp");
}

Eigen::VectorXd DistributedLpsOperator::solveFree(const Eigen::VectorXd& rhs) {
  if (!ksp_) throw NumericalError("DistributedLpsOperator: setUpSolver() has to be called before solveFree()");
  scatterIn(rhs, rhs_, 3);
  check(KSPSolve(ksp_, rhs_, solution_), "KSPSolve");
  KSPConvergedReason reason;
  check(KSPGetConvergedReason(ksp_, &reason), "KSPGetConvergedReason");
  PetscInt iterations = 0;
  check(KSPGetIterationNumber(ksp_, &iterations), "KSPGetIterationNumber");
  last_iterations_ = method_ == Method::kMumpsCholesky ? 0 : size_t(iterations);
  PetscReal residual = 0, rhs_norm = 0;
  check(KSPGetResidualNorm(ksp_, &residual), "KSPGetResidualNorm");
  check(VecNorm(rhs_, NORM_2, &rhs_norm), "VecNorm");
  last_relative_residual_ = rhs_norm > 0 ? double(residual / rhs_norm) : 0.0;
  if (reason < 0)
    throw NumericalError(std::string(method_ == Method::kMumpsCholesky ? "MUMPS solve" : "distributed CG") +
                         " of K_FF failed: " + KSPConvergedReasons[reason] + " after " + std::to_string(iterations) +
                         " iterations (relative residual " + std::to_string(last_relative_residual_) +
                         ", pd.cg_tolerance = " + std::to_string(settings_.cg_tolerance) + ")");
  return gatherOut(solution_, 3);
}

}  // namespace obm::pd
#endif  // OBM_HAVE_PETSC
