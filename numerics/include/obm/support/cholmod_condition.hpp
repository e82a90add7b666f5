#pragma once
// Condition estimates of a factorized SPD matrix K, reported by both solvers
// after their factorization (they cost a few solves, against one
// factorization):
//  - CHOLMOD's own rcond, (min diag L / max diag L)² for K = L Lᵀ: cheap and
//    crude (it sees only the diagonal of the factor);
//  - κ(K) ≈ λ_max / λ_min from a few power iterations with K and with the
//    factor (inverse iteration). Both converge from inside the spectrum, so
//    this is a lower estimate of the true 2-norm condition number.
#include <Eigen/CholmodSupport>
#include <Eigen/Core>

#include <random>

namespace obm {

template <class CholmodFactorization>
double cholmodRcondEstimate(CholmodFactorization& factorization) {
  // Eigen keeps the factor protected; reach it through a derived class's
  // pointer to the member, which the language allows.
  struct Access : CholmodFactorization {
    static cholmod_factor* factorOf(CholmodFactorization& f) {
      return f.*(&Access::m_cholmodFactor);
    }
  };
  cholmod_factor* factor = Access::factorOf(factorization);
  return factor ? cholmod_rcond(factor, &factorization.cholmod()) : 0.0;
}

template <class Matrix, class Factorization>
double conditionEstimate(const Matrix& K, const Factorization& factorization, int iterations = 20) {
  const Eigen::Index n = K.rows();
  if (n == 0) return 0.0;
  std::mt19937_64 random(7);
  std::normal_distribution<double> normal;
  Eigen::VectorXd start(n);
  for (Eigen::Index i = 0; i < n; ++i) start(i) = normal(random);
  start.normalize();
  Eigen::VectorXd v = start;
  double lambda_max = 0;
  for (int k = 0; k < iterations; ++k) {
    Eigen::VectorXd w = K.template selfadjointView<Eigen::Lower>() * v;
    lambda_max = v.dot(w);
    v = w.normalized();
  }
  v = start;
  double inverse_lambda_min = 0;
  for (int k = 0; k < iterations; ++k) {
    Eigen::VectorXd w = factorization.solve(v);
    inverse_lambda_min = v.dot(w);
    v = w.normalized();
  }
  return lambda_max * inverse_lambda_min;
}

}  // namespace obm
