#include "obm/pd/nonlocal_problem.hpp"

#include <iostream>
#include <sstream>

#include "obm/errors.hpp"
#include "obm/pd/control_width.hpp"
#include "obm/pd/surface_effect.hpp"
#include "obm/log.hpp"
#include "obm/timing.hpp"
#include "obm/support/norms.hpp"

namespace obm::pd {

NonlocalProblem::NonlocalProblem(Discretization discretization, std::ostream* log)
    : discretization_(std::move(discretization)), log_(log) {
  if (!discretization_.settings.solver)
    throw Error("NonlocalProblem: the settings name no solver path (readDiscretization sets it)");
  // The path refers to the vectors of F, which setup() fills.
  path_ = discretization_.settings.solver->makePath(
      {discretization_.points, discretization_.settings, free_points_, free_index_, free_mask_,
       [this](const std::string& line) { this->log(line); }});
}

NonlocalProblem::~NonlocalProblem() = default;

void NonlocalProblem::log(const std::string& line) const {
  // The programs pass the logger's stream (obm::log::stream), tests their own;
  // under MPI rank 0 speaks for all.
  if (log_ && path_->rank() == 0) *log_ << line << '\n';
}

void NonlocalProblem::run() {
  setup();
  assemble();
  factorize();
}

void NonlocalProblem::sortPoints() {
  const PointCloud& p = points();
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
  free_mask_.assign(p.size(), 0);
  for (size_t i : free_points_) free_mask_[i] = 1;
}

void NonlocalProblem::setup() {
  const PointCloud& p = points();
  const Settings& s = discretization_.settings;
  log(s.solver_choice.empty() ? "solver \"" + s.solver->name() + "\" (pd.solver)"
                              : "solver \"" + s.solver->name() + "\" (pd.solver = \"auto\"): " + s.solver_choice);
  sortPoints();
  {
    std::ostringstream out;
    out << "points " << p.size() << " (free " << free_points_.size() << ", dirichlet "
        << dirichlet_points_.size() << ", control " << control_points_.size() << ", overlap "
        << overlap_points_.size() << "), h = " << s.spacing << ", delta = " << s.horizon;
    log(out.str());
  }
  // Before the families: a refusal here costs nothing to build. Every rank
  // measures (and refuses) alike; rank 0 warns for all.
  if (const std::string warning = checkControlWidth(p, s); !warning.empty() && path_->rank() == 0)
    obm::log::warning() << warning;
  if (const std::string warning = surfaceEffectWarning(p, s); !warning.empty() && path_->rank() == 0)
    obm::log::warning() << warning;
  const Stopwatch family_time;
  path_->build();
  logFamilies(family_time.seconds());
  if (control_points_.empty() && dirichlet_points_.empty())
    throw NumericalError(
        "K_FF would be singular: no dirichlet or control point removes the rigid-body modes "
        "(add [[pd.regions]] kind = \"dirichlet\" or \"control\" of width 2δ)");
  path_->checkConnected();
  f_free_.resize(Eigen::Index(3 * free_points_.size()));
  for (size_t k = 0; k < free_points_.size(); ++k) {
    const size_t i = free_points_[k];
    f_free_.segment<3>(3 * k) = p.volume[i] * p.body_force[i];  // f_i = V_i b_i
  }
  set_up_ = true;
}

void NonlocalProblem::logFamilies(double seconds) const {
  const PointCloud& p = points();
  const Settings& s = discretization_.settings;
  std::ostringstream out;
  out << "families: " << bondTotal() << " directed bonds (" << double(bondTotal()) / double(p.size())
      << " per point) in " << seconds << " s" << path_->operatorSummary();
  log(out.str());
  if (s.bond_filters.empty()) {
    log("no bond filter built");
  } else {
    for (size_t f = 0; f < s.bond_filters.size(); ++f)
      log("bond filter " + s.bond_filters[f].name + ": " + std::to_string(bondsCutByFilter()[f]) +
          " directed bonds cut");
  }
}

size_t NonlocalProblem::bondCount(size_t i) const { return path_->bondCount(i); }
size_t NonlocalProblem::bondTotal() const { return path_->bondTotal(); }
const std::vector<size_t>& NonlocalProblem::bondsCutByFilter() const { return path_->bondsCutByFilter(); }

const Eigen::SparseMatrix<double>& NonlocalProblem::stiffnessFF() const {
  static const Eigen::SparseMatrix<double> none;
  const Eigen::SparseMatrix<double>* k_ff = path_->matrix();
  return k_ff ? *k_ff : none;
}

void NonlocalProblem::assemble() {
  if (!set_up_) throw NumericalError("NonlocalProblem: setup() has to be called before assemble()");
  log(path_->prepare());
  assembled_ = true;
}

void NonlocalProblem::factorize() {
  if (!assembled_) throw NumericalError("NonlocalProblem: assemble() has to be called before factorize()");
  if (const std::string line = path_->factorize(); !line.empty()) log(line);
}

void NonlocalProblem::removeBonds(const BondList& broken) {
  if (!assembled_) throw NumericalError("NonlocalProblem: assemble() has to be called before removeBonds()");
  if (broken.empty()) return;
  path_->removeBonds(broken);
  path_->checkConnected();
  log(path_->prepare());
  if (const std::string line = path_->factorize(); !line.empty()) log(line);
}

Eigen::VectorXd NonlocalProblem::extendFree(const Eigen::VectorXd& u_free) const {
  Eigen::VectorXd u = Eigen::VectorXd::Zero(Eigen::Index(3 * points().size()));
  for (size_t k = 0; k < free_points_.size(); ++k)
    u.segment<3>(3 * free_points_[k]) = u_free.segment<3>(3 * k);
  return u;
}

Eigen::VectorXd NonlocalProblem::applyRowsF(const Eigen::VectorXd& v) const {
  const Eigen::VectorXd y = path_->applyRows(v);
  Eigen::VectorXd out(Eigen::Index(3 * free_points_.size()));
  for (size_t k = 0; k < free_points_.size(); ++k)
    out.segment<3>(3 * k) = y.segment<3>(3 * free_points_[k]);
  return out;
}

Eigen::VectorXd NonlocalProblem::solveFree(const Eigen::VectorXd& rhs, Eigen::VectorXd* start, const char* purpose) {
  if (!assembled_) throw NumericalError("NonlocalProblem: assemble() has to be called before solve()");
  return path_->solve(rhs, start, purpose);
}


Eigen::VectorXd NonlocalProblem::knownValues(const std::vector<double>& controls) const {
  if (controls.size() != controlCount())
    throw NumericalError("solve: expected " + std::to_string(controlCount()) +
                         " control values, got " + std::to_string(controls.size()));
  const PointCloud& p = points();
  Eigen::VectorXd known = Eigen::VectorXd::Zero(Eigen::Index(3 * p.size()));
  for (size_t i : dirichlet_points_) known.segment<3>(3 * i) = load_factor_ * p.prescribed[i];
  for (size_t k = 0; k < control_points_.size(); ++k)
    for (int c = 0; c < 3; ++c) known[Eigen::Index(3 * control_points_[k] + c)] = load_factor_ * controls[3 * k + c];
  return known;
}

std::vector<Eigen::VectorXd> NonlocalProblem::solveMany(const std::vector<std::vector<double>>& controls) {
  if (!path_->solvesBlocks() || controls.size() < 2) {
    std::vector<Eigen::VectorXd> u;
    for (const auto& c : controls) u.push_back(solve(c));
    return u;
  }
  if (!assembled_) throw NumericalError("NonlocalProblem: assemble() has to be called before solve()");
  std::vector<Eigen::VectorXd> known;
  Eigen::MatrixXd rhs(f_free_.size(), static_cast<Eigen::Index>(controls.size()));
  for (size_t v = 0; v < controls.size(); ++v) {
    known.push_back(knownValues(controls[v]));
    rhs.col(static_cast<Eigen::Index>(v)) = f_free_ - applyRowsF(known.back());
  }
  const Eigen::MatrixXd u_free = path_->solveBlock(rhs);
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
  const Eigen::VectorXd k_lambda = path_->applyColumns(lambda_full);
  for (size_t k = 0; k < control_points_.size(); ++k)
    for (int c = 0; c < 3; ++c) result[3 * k + c] -= k_lambda[Eigen::Index(3 * control_points_[k] + c)];
  return result;
}

Eigen::VectorXd NonlocalProblem::forceDensity(const Eigen::VectorXd& u) const {
  Eigen::VectorXd b = path_->stiffness().apply(u);
  for (size_t i = 0; i < points().size(); ++i) b.segment<3>(3 * i) /= points().volume[i];
  return b;
}

Eigen::VectorXd NonlocalProblem::dilatation(const Eigen::VectorXd& u) const {
  return path_->stiffness().dilatation(u);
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
