#include "conjugate_gradient.hpp"

#include <iomanip>
#include <sstream>

#include "obm/errors.hpp"

namespace obm::pd {

std::string cgLine(const char* purpose, size_t iterations, double relative_residual, double true_relative_residual) {
  // One line per solve (a coupled run makes hundreds): "forward CG: 46
  // iterations, relative residual 8.1e-13 (true 8.3e-13)", the true residual
  // only when it was computed (a warm start's answer is checked once).
  std::ostringstream out;
  out << purpose << " CG: " << iterations << " iterations, relative residual " << std::setprecision(2)
      << relative_residual;
  if (true_relative_residual >= 0) out << " (true " << true_relative_residual << ")";
  return out.str();
}

void FreeCg::applyFreeRows(const Eigen::VectorXd& v_free, Eigen::VectorXd& out) const {
  const std::vector<size_t>& free_points = context_.free_points;
  full_work_.setZero(Eigen::Index(3 * context_.points.size()));
  for (size_t k = 0; k < free_points.size(); ++k) full_work_.segment<3>(3 * free_points[k]) = v_free.segment<3>(3 * k);
  stiffness_.applyInto(full_work_, product_work_);
  out.resize(v_free.size());
  for (size_t k = 0; k < free_points.size(); ++k) out.segment<3>(3 * k) = product_work_.segment<3>(3 * free_points[k]);
}

Eigen::VectorXd FreeCg::solve(const Eigen::VectorXd& rhs, Eigen::VectorXd* start, const char* purpose,
                              const Preconditioner& precondition, SolveStats& stats) const {
  const double tolerance = this->tolerance();
  const long long max_iterations = context_.settings.cg_max_iterations;
  const double rhs_norm = rhs.norm();
  stats.iterations = 0;
  stats.relative_residual = 0;
  if (rhs_norm == 0) {
    log(cgLine(purpose, 0, 0, -1));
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
    stats.relative_residual = r.norm() / rhs_norm;
    log(cgLine(purpose, stats.iterations, stats.relative_residual, true_residual));
    if (start) *start = x;
    return x;
  };
  if (converged()) return done(r.norm() / rhs_norm);  // r is the start's true residual
  precondition(r, z);
  Eigen::VectorXd p = z;
  double rz = r.dot(z);
  bool verified = !warm;  // a warm start's answer is checked against the true residual once
  double true_residual = -1;
  for (long long it = 1; it <= max_iterations; ++it) {
    applyFreeRows(p, q);
    const double pq = p.dot(q);
    if (!(pq > 0))
      throw NumericalError("matrix-free CG: K_FF is not positive definite (pᵀKp = " + std::to_string(pq) +
                           "); rigid-body modes not removed?");
    const double alpha = rz / pq;
    x += alpha * p;
    r -= alpha * q;
    stats.iterations = size_t(it);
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
  throw NumericalError("matrix-free CG did not reach " +
                       std::string(relaxed_ > 0 ? "the requested tolerance " : "pd.cg_tolerance = ") +
                       std::to_string(tolerance) + " in " +
                       std::to_string(max_iterations) + " iterations (relative residual " +
                       std::to_string(r.norm() / rhs_norm) + ")");
}

}  // namespace obm::pd
