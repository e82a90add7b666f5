#include <gtest/gtest.h>

#include <Eigen/Sparse>

#include "obm/support/cholmod_condition.hpp"

// A diagonal SPD matrix with eigenvalues 1 ... 1e4 spread over the diagonal:
// κ = 1e4 exactly, and CHOLMOD's rcond is (min/max sqrt(λ))² = 1e-4.
TEST(ConditionEstimate, MatchesAKnownSpectrum) {
  const int n = 200;
  std::vector<Eigen::Triplet<double>> entries;
  for (int i = 0; i < n; ++i) entries.emplace_back(i, i, std::pow(1e4, double(i) / (n - 1)));
  Eigen::SparseMatrix<double> K(n, n);
  K.setFromTriplets(entries.begin(), entries.end());
  Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>, Eigen::Lower> llt(K);
  ASSERT_EQ(llt.info(), Eigen::Success);
  EXPECT_NEAR(obm::cholmodRcondEstimate(llt), 1e-4, 1e-10);
  const double kappa = obm::conditionEstimate(K, llt);
  std::cout << "kappa estimate " << kappa << " (exact 1e4)" << std::endl;
  EXPECT_LE(kappa, 1e4 * (1 + 1e-12));  // a lower estimate
  EXPECT_GE(kappa, 0.5e4);
}
