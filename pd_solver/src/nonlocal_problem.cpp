#include "obm/pd/nonlocal_problem.hpp"

#include <Eigen/LU>
#include <cmath>
#include <fstream>
#include <iostream>
#include <iomanip>
#include <sstream>

#include "obm/errors.hpp"
#include "obm/log.hpp"
#include "obm/timing.hpp"
#include "obm/support/cholmod_condition.hpp"
#include "obm/support/norms.hpp"
#ifdef OBM_HAVE_PETSC
#include "obm/pd/distributed_operator.hpp"
#endif

namespace obm::pd {
NonlocalProblem::NonlocalProblem(Discretization discretization, std::ostream* log)
    : discretization_(std::move(discretization)), log_(log) {
#ifdef OBM_HAVE_PETSC
  if (isDistributed(discretization_.settings.solver)) {
    PetscBool initialized = PETSC_FALSE;
    PetscInitialized(&initialized);
    if (!initialized)
      throw ConfigError(
          "pd.solver: the distributed solvers (\"petsc_matrix_free\", \"mumps\") need PETSc initialized "
          "before the problem is built: pd_solver standalone does that, and serve under mpirun (start the run "
          "with the launcher's --np-nonlocal N, or [launcher] np_nonlocal = N)");
    MPI_Comm_rank(PETSC_COMM_WORLD, &rank_);
  }
#endif
}

NonlocalProblem::~NonlocalProblem() = default;

namespace {
#ifdef OBM_HAVE_PETSC
DistributedLpsOperator& distributedOf(const std::unique_ptr<StiffnessOperator>& op) {
  return static_cast<DistributedLpsOperator&>(*op);
}
#endif
}  // namespace

void NonlocalProblem::log(const std::string& line) const {
  // The programs pass the logger's stream (obm::log::stream), tests their own;
  // under MPI rank 0 speaks for all.
  if (log_ && rank_ == 0) *log_ << line << '\n';
}

void NonlocalProblem::run() {
  setup();
  assemble();
  factorize();
}

void NonlocalProblem::setup() {
  const PointCloud& p = points();
  const Settings& s = discretization_.settings;
  free_index_.assign(p.size(), -1);
  free_points_.clear();
  control_points_.clear();
  dirichlet_points_.clear();
  overlap_points_.clear();
  for (size_t i = 0; i < p.size(); ++i) {
    switch (p.region[i]) {
      case Region::kFree:
        free_index_[i] = (long long)free_points_.size();
        free_points_.push_back(i);
        break;
      case Region::kControl:
        control_points_.push_back(i);
        break;
      case Region::kDirichlet:
        dirichlet_points_.push_back(i);
        break;
    }
    if (p.in_overlap[i]) overlap_points_.push_back(i);
  }
  {
    std::ostringstream out;
    out << "points " << p.size() << " (free " << free_points_.size() << ", dirichlet "
        << dirichlet_points_.size() << ", control " << control_points_.size() << ", overlap "
        << overlap_points_.size() << "), h = " << s.spacing << ", delta = " << s.horizon;
    log(out.str());
  }
  const Stopwatch family_time;
  free_mask_.assign(p.size(), 0);
  for (size_t i : free_points_) free_mask_[i] = 1;
  if (isDistributed(s.solver)) {
#ifdef OBM_HAVE_PETSC
    distributed_ = std::make_unique<DistributedLpsOperator>(p, s, free_mask_, PETSC_COMM_WORLD);
    operator_ = distributed_.get();
#endif
  } else if (s.solver == SolverKind::kLatticeFft) {
    lattice_ = std::make_unique<LatticeLpsOperator>(p, s);
    operator_ = lattice_.get();
  } else {
    // On a lattice the stencil is known: no kd-tree.
    family_ = p.lattice.empty() ? buildFamilies(p, s)
                                : buildLatticeFamilies(p, s, buildStencil(s), LatticeSites(p), /*compact=*/false).family;
  }
  {
    std::ostringstream out;
    out << "families: " << bondTotal() << " directed bonds ("
        << double(bondTotal()) / double(p.size()) << " per point) in " << family_time.seconds() << " s";
    if (lattice_) {
      const auto& grid = lattice_->gridSize();
      out << "; lattice FFT operator: " << lattice_->fullCount() << " full-stencil points by convolution on a "
          << grid[0] << " x " << grid[1] << " x " << grid[2] << " grid, "
          << lattice_->boundaryFamily().bondCount() << " bonds stored for the other "
          << p.size() - lattice_->fullCount() << " points";
    }
#ifdef OBM_HAVE_PETSC
    if (distributed_) {
      const auto& d = distributedOf(distributed_);
      out << "; distributed over " << d.ranks() << " MPI rank(s) in Morton order, rank 0 owns " << d.ownedCount()
          << " points (" << d.ownedBondCount() << " bonds) with " << d.ghostCount() << " ghosts of width delta, "
          << d.pieceCount() << " points in its piece (owned and the 2 delta layer)";
    }
#endif
    log(out.str());
    if (s.bond_filters.empty()) {
      log("no bond filter built");
    } else {
      for (size_t f = 0; f < s.bond_filters.size(); ++f)
        log("bond filter " + s.bond_filters[f].name + ": " + std::to_string(bondsCutByFilter()[f]) +
            " directed bonds cut");
    }
  }
  // The lattice and distributed operators check their own.
  if (!lattice_ && !distributed_) checkLoadCarrying(p, family_);
  if (control_points_.empty() && dirichlet_points_.empty())
    throw NumericalError(
        "K_FF would be singular: no dirichlet or control point removes the rigid-body modes "
        "(add [[pd.regions]] kind = \"dirichlet\" or \"control\" of width 2δ)");
  // The distributed path has no global families to walk: a floating piece
  // shows as CG breakdown or a failed MUMPS factorization.
  if (!distributed_) checkNoFloatingPiece();
  if (!lattice_ && !distributed_) {
    bond_loop_ = std::make_unique<LpsOperator>(p, family_, s.material);
    operator_ = bond_loop_.get();
  }
  f_free_.resize(Eigen::Index(3 * free_points_.size()));
  for (size_t k = 0; k < free_points_.size(); ++k) {
    const size_t i = free_points_[k];
    f_free_.segment<3>(3 * k) = p.volume[i] * p.body_force[i];  // f_i = V_i b_i
  }
  set_up_ = true;
}

size_t NonlocalProblem::bondCount(size_t i) const {
#ifdef OBM_HAVE_PETSC
  if (distributed_) return distributedOf(distributed_).bondCount(i);
#endif
  return lattice_ ? lattice_->bondCount(i) : size_t(family_.end(i) - family_.begin(i));
}

size_t NonlocalProblem::bondTotal() const {
#ifdef OBM_HAVE_PETSC
  if (distributed_) return distributedOf(distributed_).bondTotal();
#endif
  if (!lattice_) return family_.bondCount();
  return lattice_->fullCount() * lattice_->stencil().size() + lattice_->boundaryFamily().bondCount();
}

const std::vector<size_t>& NonlocalProblem::bondsCutByFilter() const {
#ifdef OBM_HAVE_PETSC
  if (distributed_) return distributedOf(distributed_).bondsCutByFilter();
#endif
  return lattice_ ? lattice_->boundaryFamily().cut_by_filter : family_.cut_by_filter;
}

void NonlocalProblem::checkNoFloatingPiece() const {
  // Free points not reached through bonds from any constrained point form a
  // floating piece with rigid-body modes: K_FF would be singular.
  const PointCloud& p = points();
  std::vector<char> reached(p.size(), 0);
  std::vector<size_t> stack;
  for (size_t i = 0; i < p.size(); ++i)
    if (p.region[i] != Region::kFree) {
      reached[i] = 1;
      stack.push_back(i);
    }
  auto visit = [&](size_t j) {
    if (!reached[j]) {
      reached[j] = 1;
      stack.push_back(j);
    }
  };
  while (!stack.empty()) {
    const size_t i = stack.back();
    stack.pop_back();
    if (lattice_) {
      lattice_->forEachNeighbour(i, visit);
    } else {
      for (int64_t b = family_.begin(i); b < family_.end(i); ++b) visit(size_t(family_.neighbours[b]));
    }
  }
  size_t floating = 0;
  Vec3 first = Vec3::Zero();
  for (size_t i = 0; i < p.size(); ++i)
    if (!reached[i] && floating++ == 0) first = p.x[i];
  if (floating > 0) {
    std::ostringstream msg;
    msg << "K_FF would be singular: " << floating
        << " free point(s) are not connected through bonds to any dirichlet or control point "
        << "(rigid-body modes of a floating piece), first at (" << first[0] << ", " << first[1]
        << ", " << first[2] << "); constrain that piece or check pd.bond_filters and pd.holes";
    throw NumericalError(msg.str());
  }
}

void NonlocalProblem::assemble() {
  if (!set_up_) throw NumericalError("NonlocalProblem: setup() has to be called before assemble()");
  const Stopwatch assembly_time;
  const size_t nf = free_points_.size();
  if (discretization_.settings.solver == SolverKind::kDirect) {
    std::vector<char> mask(points().size(), 0);
    for (size_t i : free_points_) mask[i] = 1;
    k_rows_ = bond_loop_->assemble(mask);
    using Triplet = Eigen::Triplet<double>;
    std::vector<Triplet> triplets;
    triplets.reserve(size_t(k_rows_.nonZeros()));
    for (Eigen::Index row = 0; row < k_rows_.outerSize(); ++row) {
      const long long rf = free_index_[size_t(row / 3)];
      if (rf < 0) continue;
      for (LpsOperator::RowMatrix::InnerIterator it(k_rows_, row); it; ++it) {
        const long long cf = free_index_[size_t(it.col() / 3)];
        // CHOLMOD (Lower) reads the lower triangle only: store just that half.
        const long long r = 3 * rf + row % 3, c = 3 * cf + it.col() % 3;
        if (cf >= 0 && r >= c) triplets.emplace_back(r, c, it.value());
      }
    }
    k_ff_.resize(Eigen::Index(3 * nf), Eigen::Index(3 * nf));
    k_ff_.setFromTriplets(triplets.begin(), triplets.end());
    std::ostringstream out;
    out << "assembled K rows of F: " << k_rows_.nonZeros() << " nonzeros, K_FF " << 3 * nf
        << " x " << 3 * nf << " with " << k_ff_.nonZeros() << " nonzeros in its lower triangle ("
        << double(k_ff_.nonZeros()) * 12.0 / 1048576.0 << " MiB) in " << assembly_time.seconds()
        << " s";
    log(out.str());
  } else if (distributed_) {
#ifdef OBM_HAVE_PETSC
    distributedOf(distributed_).setUpSolver();
    std::ostringstream out;
    out << (discretization_.settings.solver == SolverKind::kMumps
                ? "MUMPS Cholesky factorization of the distributed K_FF (MPIAIJ)"
                : "PETSc CG on the distributed shell operator, 3x3 block-Jacobi preconditioner")
        << " set up in " << assembly_time.seconds() << " s, peak memory of rank 0 "
        << peakMemoryBytes() / 1048576.0 << " MiB";
    log(out.str());
#endif
  } else if (lattice_) {
    const PreconditionerKind kind = discretization_.settings.preconditioner;
    lattice_->buildPreconditioner(kind, free_points_);
    std::ostringstream out;
    out << "lattice FFT operator: no matrix assembled; "
        << (kind == PreconditionerKind::kReflected
                ? "reflected preconditioner (per component, cosine/sine transforms with the faces' conditions)"
                : "circulant preconditioner (periodic bulk operator on a padded grid)")
        << " in " << assembly_time.seconds() << " s, peak memory "
        << peakMemoryBytes() / 1048576.0 << " MiB";
    log(out.str());
  } else {
    const auto blocks = operator_->diagonalBlocks();
    preconditioner_.resize(nf);
    for (size_t k = 0; k < nf; ++k) preconditioner_[k] = blocks[free_points_[k]].inverse();
    std::ostringstream out;
    out << "matrix-free operator: no matrix assembled, 3x3 block-Jacobi preconditioner, peak memory "
        << peakMemoryBytes() / 1048576.0 << " MiB";
    log(out.str());
  }
  assembled_ = true;
}

void NonlocalProblem::factorize() {
  if (!assembled_) throw NumericalError("NonlocalProblem: assemble() has to be called before factorize()");
  if (discretization_.settings.solver != SolverKind::kDirect) return;
  const Stopwatch factorization_time;
  cholesky_ = std::make_unique<Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>, Eigen::Lower>>();
  cholesky_->compute(k_ff_);
  factorization_seconds_ = factorization_time.seconds();
  if (cholesky_->info() != Eigen::Success)
    throw NumericalError(
        "CHOLMOD: K_FF is not positive definite, the factorization failed. Likely causes: "
        "rigid-body modes not removed (a free part of the body not reached by dirichlet or "
        "control points through bonds), points cut loose by bond filters, or constraint "
        "regions thinner than the horizon");
  rcond_estimate_ = cholmodRcondEstimate(*cholesky_);
  std::ostringstream out;
  out << "CHOLMOD supernodal LLT of K_FF in " << factorization_seconds_
      << " s, peak memory " << peakMemoryBytes() / 1048576.0 << " MiB; condition estimates: "
      << "CHOLMOD rcond " << rcond_estimate_;
  if (discretization_.settings.condition_estimate) {
    const Stopwatch estimate_time;
    condition_estimate_ = obm::conditionEstimate(k_ff_, *cholesky_);
    out << ", kappa(K_FF) >= " << condition_estimate_ << " (power iteration, " << estimate_time.seconds() << " s)";
  }
  log(out.str());
}

Eigen::VectorXd NonlocalProblem::extendFree(const Eigen::VectorXd& u_free) const {
  Eigen::VectorXd u = Eigen::VectorXd::Zero(Eigen::Index(3 * points().size()));
  for (size_t k = 0; k < free_points_.size(); ++k)
    u.segment<3>(3 * free_points_[k]) = u_free.segment<3>(3 * k);
  return u;
}

Eigen::VectorXd NonlocalProblem::applyRowsF(const Eigen::VectorXd& v) const {
  const Eigen::VectorXd y = discretization_.settings.solver == SolverKind::kDirect
                                ? Eigen::VectorXd(k_rows_ * v)
                                : operator_->apply(v);
  Eigen::VectorXd out(Eigen::Index(3 * free_points_.size()));
  for (size_t k = 0; k < free_points_.size(); ++k)
    out.segment<3>(3 * k) = y.segment<3>(3 * free_points_[k]);
  return out;
}

void NonlocalProblem::precondition(const Eigen::VectorXd& r, Eigen::VectorXd& z) const {
  if (lattice_) {
    lattice_->precondition(r, free_points_, z);
    return;
  }
  z.resize(r.size());
  for (size_t k = 0; k < free_points_.size(); ++k) z.segment<3>(3 * k) = preconditioner_[k] * r.segment<3>(3 * k);
}

void NonlocalProblem::applyFreeRows(const Eigen::VectorXd& v_free, Eigen::VectorXd& out) const {
  full_work_.setZero(Eigen::Index(3 * points().size()));
  for (size_t k = 0; k < free_points_.size(); ++k) full_work_.segment<3>(3 * free_points_[k]) = v_free.segment<3>(3 * k);
  operator_->applyInto(full_work_, product_work_);
  out.resize(v_free.size());
  for (size_t k = 0; k < free_points_.size(); ++k) out.segment<3>(3 * k) = product_work_.segment<3>(3 * free_points_[k]);
}

void NonlocalProblem::logCg(const char* purpose, double relative_residual, double true_relative_residual) const {
  // One line per solve (a coupled run makes hundreds): "forward CG: 46
  // iterations, relative residual 8.1e-13 (true 8.3e-13)", the true residual
  // only when it was computed (a warm start's answer is checked once).
  std::ostringstream out;
  out << purpose << " CG: " << last_iterations_ << " iterations, relative residual " << std::setprecision(2)
      << relative_residual;
  if (true_relative_residual >= 0) out << " (true " << true_relative_residual << ")";
  log(out.str());
}

Eigen::VectorXd NonlocalProblem::solveFree(const Eigen::VectorXd& rhs, Eigen::VectorXd* start, const char* purpose) {
  if (discretization_.settings.solver == SolverKind::kDirect) {
    if (!cholesky_) throw NumericalError("NonlocalProblem: factorize() has to be called before solve()");
    last_iterations_ = 0;
    return cholesky_->solve(rhs);
  }
  if (!assembled_) throw NumericalError("NonlocalProblem: assemble() has to be called before solve()");
#ifdef OBM_HAVE_PETSC
  if (distributed_) {
    // Zero start every time (no warm start): the answer does not depend on
    // the previous solve.
    auto& d = distributedOf(distributed_);
    const Eigen::VectorXd x = d.solveFree(extendFree(rhs));
    last_iterations_ = d.lastIterations();
    last_relative_residual_ = d.lastRelativeResidual();
    if (discretization_.settings.solver != SolverKind::kMumps) logCg(purpose, last_relative_residual_, -1);
    Eigen::VectorXd out(rhs.size());
    for (size_t k = 0; k < free_points_.size(); ++k) out.segment<3>(3 * k) = x.segment<3>(3 * free_points_[k]);
    return out;
  }
#endif
  // Preconditioned CG on K_FF, applied without a matrix; stopped at
  // |r| ≤ cg_tolerance |rhs| whatever the start.
  const double tolerance = discretization_.settings.cg_tolerance;
  const double rhs_norm = rhs.norm();
  last_iterations_ = 0;
  last_relative_residual_ = 0;
  if (rhs_norm == 0) {
    logCg(purpose, 0, -1);
    return Eigen::VectorXd::Zero(rhs.size());
  }
  const bool warm = start && start->size() == rhs.size();
  Eigen::VectorXd x = Eigen::VectorXd::Zero(rhs.size());
  Eigen::VectorXd r = rhs, z, q;
  if (warm) {
    // The previous answer, scaled to minimize the energy along it: a start
    // much larger than this answer (adjoint seeds shrink as a coupled run
    // converges) would leave a true residual at round-off of |K||x₀|.
    applyFreeRows(*start, q);
    const double xq = start->dot(q);
    const double scale = xq > 0 ? start->dot(rhs) / xq : 0.0;
    if (scale != 0 && (rhs - scale * q).norm() < rhs_norm) {
      x = scale * *start;
      r = rhs - scale * q;
    }
  }
  auto converged = [&] { return r.norm() <= tolerance * rhs_norm; };
  // The answer, logged; `true_residual`: |rhs − K x| / |rhs| when computed, else −1.
  auto done = [&](double true_residual) {
    last_relative_residual_ = r.norm() / rhs_norm;
    logCg(purpose, last_relative_residual_, true_residual);
    if (start) *start = x;
    return x;
  };
  if (converged()) return done(r.norm() / rhs_norm);  // r is the start's true residual
  precondition(r, z);
  Eigen::VectorXd p = z;
  double rz = r.dot(z);
  bool verified = !warm;  // a warm start's answer is checked against the true residual once
  double true_residual = -1;
  for (long long it = 1; it <= discretization_.settings.cg_max_iterations; ++it) {
    applyFreeRows(p, q);
    const double pq = p.dot(q);
    if (!(pq > 0))
      throw NumericalError("matrix-free CG: K_FF is not positive definite (pᵀKp = " +
                           std::to_string(pq) + "); rigid-body modes not removed?");
    const double alpha = rz / pq;
    x += alpha * p;
    r -= alpha * q;
    last_iterations_ = size_t(it);
    if (converged() && !verified) {
      verified = true;
      applyFreeRows(x, q);
      r = rhs - q;  // restart from the true residual if the updated one drifted
      true_residual = r.norm() / rhs_norm;
      if (!converged()) {
        precondition(r, z);
        p = z;
        rz = r.dot(z);
        continue;
      }
    }
    if (converged()) return done(true_residual);
    precondition(r, z);
    const double rz_new = r.dot(z);
    p = z + (rz_new / rz) * p;
    rz = rz_new;
  }
  throw NumericalError("matrix-free CG did not reach pd.cg_tolerance = " +
                       std::to_string(tolerance) + " in " +
                       std::to_string(discretization_.settings.cg_max_iterations) +
                       " iterations (relative residual " + std::to_string(r.norm() / rhs_norm) +
                       ")");
}

Eigen::VectorXd NonlocalProblem::knownValues(const std::vector<double>& controls) const {
  if (controls.size() != controlCount())
    throw NumericalError("solve: expected " + std::to_string(controlCount()) +
                         " control values, got " + std::to_string(controls.size()));
  const PointCloud& p = points();
  Eigen::VectorXd known = Eigen::VectorXd::Zero(Eigen::Index(3 * p.size()));
  for (size_t i : dirichlet_points_) known.segment<3>(3 * i) = p.prescribed[i];
  for (size_t k = 0; k < control_points_.size(); ++k)
    for (int c = 0; c < 3; ++c) known[Eigen::Index(3 * control_points_[k] + c)] = controls[3 * k + c];
  return known;
}

std::vector<Eigen::VectorXd> NonlocalProblem::solveMany(const std::vector<std::vector<double>>& controls) {
  if (discretization_.settings.solver != SolverKind::kDirect || controls.size() < 2) {
    std::vector<Eigen::VectorXd> u;
    for (const auto& c : controls) u.push_back(solve(c));
    return u;
  }
  if (!cholesky_) throw NumericalError("NonlocalProblem: factorize() has to be called before solve()");
  std::vector<Eigen::VectorXd> known;
  Eigen::MatrixXd rhs(f_free_.size(), static_cast<Eigen::Index>(controls.size()));
  for (size_t v = 0; v < controls.size(); ++v) {
    known.push_back(knownValues(controls[v]));
    rhs.col(static_cast<Eigen::Index>(v)) = f_free_ - applyRowsF(known.back());
  }
  const Eigen::MatrixXd u_free = cholesky_->solve(rhs);
  last_iterations_ = 0;
  std::vector<Eigen::VectorXd> u;
  for (size_t v = 0; v < controls.size(); ++v) {
    u.push_back(known[v] + extendFree(u_free.col(static_cast<Eigen::Index>(v))));
    if (!u.back().allFinite()) throw NumericalError("the PD solution contains NaN or Inf");
  }
  return u;
}

Eigen::VectorXd NonlocalProblem::solve(const std::vector<double>& controls) {
  const Eigen::VectorXd known = knownValues(controls);
  const Eigen::VectorXd rhs = f_free_ - applyRowsF(known);
  const Eigen::VectorXd u_free = solveFree(rhs, &forward_start_, "forward");
  Eigen::VectorXd u = known + extendFree(u_free);
  if (!u.allFinite()) throw NumericalError("the PD solution contains NaN or Inf");
  return u;
}

std::vector<double> NonlocalProblem::overlapValues(const Eigen::VectorXd& u) const {
  std::vector<double> d;
  d.reserve(3 * overlap_points_.size());
  for (size_t i : overlap_points_)
    for (int c = 0; c < 3; ++c) d.push_back(u[Eigen::Index(3 * i + c)]);
  return d;
}

std::vector<double> NonlocalProblem::adjoint(const std::vector<double>& seed) {
  if (seed.size() != 3 * overlap_points_.size())
    throw NumericalError("adjoint: expected a seed of " + std::to_string(3 * overlap_points_.size()) +
                         " values, got " + std::to_string(seed.size()));
  std::vector<long long> control_index(points().size(), -1);
  for (size_t k = 0; k < control_points_.size(); ++k) control_index[control_points_[k]] = (long long)k;
  Eigen::VectorXd s_free = Eigen::VectorXd::Zero(Eigen::Index(3 * free_points_.size()));
  std::vector<double> result(controlCount(), 0.0);
  // Overlap points in F feed S_Fᵀ s, those in C give S_Cᵀ s directly, those
  // in D carry fixed data and contribute nothing.
  for (size_t o = 0; o < overlap_points_.size(); ++o) {
    const size_t i = overlap_points_[o];
    for (int c = 0; c < 3; ++c) {
      if (free_index_[i] >= 0) s_free[3 * free_index_[i] + c] += seed[3 * o + c];
      if (control_index[i] >= 0) result[size_t(3 * control_index[i] + c)] += seed[3 * o + c];
    }
  }
  const Eigen::VectorXd lambda = solveFree(s_free, &adjoint_start_, "adjoint");
  const Eigen::VectorXd lambda_full = extendFree(lambda);
  // K_CF λ = (K_FC)ᵀ λ by symmetry: columns of the F rows, or the operator.
  const Eigen::VectorXd k_lambda = discretization_.settings.solver == SolverKind::kDirect
                                       ? Eigen::VectorXd(k_rows_.transpose() * lambda_full)
                                       : operator_->apply(lambda_full);
  for (size_t k = 0; k < control_points_.size(); ++k)
    for (int c = 0; c < 3; ++c) result[3 * k + c] -= k_lambda[Eigen::Index(3 * control_points_[k] + c)];
  return result;
}

Eigen::VectorXd NonlocalProblem::forceDensity(const Eigen::VectorXd& u) const {
  Eigen::VectorXd b = operator_->apply(u);
  for (size_t i = 0; i < points().size(); ++i) b.segment<3>(3 * i) /= points().volume[i];
  return b;
}

Eigen::VectorXd NonlocalProblem::dilatation(const Eigen::VectorXd& u) const {
  return operator_->dilatation(u);
}

NamedValues NonlocalProblem::errors(const Eigen::VectorXd& u) const {
  const PointCloud& p = points();
  NamedValues out = exactErrors(u);
  if (p.has_reference) {
    // Against a pure-PD run of the whole domain ([pd] reference).
    for (auto& named : support::errorNorms(u.data(), p.reference.front().data(), p.volume.data(), p.size(), "reference"))
      out.push_back(named);
  }
  return out;
}

NamedValues NonlocalProblem::exactErrors(const Eigen::VectorXd& u) const {
  const PointCloud& p = points();
  if (!p.has_exact) return {};
  return support::errorNorms(u.data(), p.exact.front().data(), p.volume.data(), p.size());
}

std::vector<double> NonlocalProblem::exactControls() const {
  if (!points().has_exact)
    throw ConfigError(
        "the control region η_c needs values: give --constraints FILE (pd.constraints_file) or "
        "an [exact] u");
  std::vector<double> nu;
  for (size_t i : control_points_)
    for (int c = 0; c < 3; ++c) nu.push_back(points().exact[i][c]);
  return nu;
}

}  // namespace obm::pd
