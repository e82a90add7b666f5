#pragma once
// The forward maps of the two test participants: d = A ν + c, with A, c and
// the overlap cloud drawn from a seed. Both participants and the tests build
// the same model from the same seed, so the optimum of
// J = ½ (d_n − d_l)ᵀ W (d_n − d_l) is known in closed form (least squares).
#include <Eigen/Dense>

#include <random>

namespace obm::testing {

struct AffineModel {
  Eigen::MatrixXd A_nonlocal, A_local;  // (3 N) × p
  Eigen::VectorXd c_nonlocal, c_local;  // 3 N
  Eigen::VectorXd weights;              // N
  Eigen::VectorXd coordinates;          // 3 N

  AffineModel(unsigned seed, int overlap_points, int nonlocal_controls, int local_controls) {
    std::mt19937_64 random(seed);
    std::normal_distribution<double> normal;
    std::uniform_real_distribution<double> uniform(0.5, 1.5);
    const int m = 3 * overlap_points;
    auto draw = [&](int rows, int cols) {
      Eigen::MatrixXd M(rows, cols);
      for (int j = 0; j < cols; ++j)
        for (int i = 0; i < rows; ++i) M(i, j) = normal(random);
      return M;
    };
    A_nonlocal = draw(m, nonlocal_controls) / std::sqrt(double(m));
    A_local = draw(m, local_controls) / std::sqrt(double(m));
    c_nonlocal = draw(m, 1);
    c_local = draw(m, 1);
    weights.resize(overlap_points);
    for (int i = 0; i < overlap_points; ++i) weights(i) = uniform(random);
    coordinates = draw(m, 1);
  }

  // argmin over [ν_n; ν_l] of ½ |W^½ (A_n ν_n + c_n − A_l ν_l − c_l)|².
  Eigen::VectorXd optimum() const {
    const long m = A_nonlocal.rows();
    Eigen::MatrixXd M(m, A_nonlocal.cols() + A_local.cols());
    M << A_nonlocal, -A_local;
    Eigen::VectorXd sqrt_w(m);
    for (long k = 0; k < m; ++k) sqrt_w(k) = std::sqrt(weights(k / 3));
    Eigen::MatrixXd WM = sqrt_w.asDiagonal() * M;
    Eigen::VectorXd rhs = sqrt_w.asDiagonal() * (c_local - c_nonlocal);
    return WM.colPivHouseholderQr().solve(rhs);
  }
};

}  // namespace obm::testing
