#include "obm/pd/lps_operator.hpp"

#include <Eigen/SparseCore>

namespace obm::pd {

LpsOperator::LpsOperator(const PointCloud& points, const Family& family, const Material& material)
    : points_(points), family_(family) {
  const double K = material.bulk_modulus;
  const double G = material.shear_modulus;
  dilatation_modulus_ = 3 * K - 5 * G;
  shear_modulus_ = G;
  const size_t n = family.size();
  inverse_m_.resize(n);
  for (size_t i = 0; i < n; ++i) inverse_m_[i] = family.m[i] > 0 ? 1.0 / family.m[i] : 0.0;
  bond_stiffness_.resize(family.bondCount());
  bond_unit_.resize(family.bondCount());
  theta_coefficient_.resize(family.bondCount());
  theta_self_.assign(n, Vec3::Zero());
  theta_weight_.resize(n);
  for (size_t i = 0; i < n; ++i) {
    theta_weight_[i] = dilatation_modulus_ * points.volume[i] / 3.0;
    for (int64_t b = family.begin(i); b < family.end(i); ++b) {
      const size_t j = size_t(family.neighbours[b]);
      const Vec3 xi = points.x[j] - points.x[i];
      bond_unit_[b] = xi.normalized();
      // E_bond = Σ_i V_i (15G/(2 m_i)) Σ_j ω e² V_ij; pairing (i,j) with (j,i)
      // through V_i V_ij = V_j V_ji gives this pair stiffness (DESIGN §2).
      bond_stiffness_[b] =
          15 * G * points.volume[i] * family.weight[b] * (inverse_m_[i] + inverse_m_[j]);
      theta_coefficient_[b] = 3.0 * inverse_m_[i] * family.weight[b] * xi;
      theta_self_[i] -= theta_coefficient_[b];
    }
  }
}

Eigen::VectorXd LpsOperator::dilatation(const Eigen::VectorXd& u) const {
  const size_t n = family_.size();
  Eigen::VectorXd theta(n);
  for (size_t i = 0; i < n; ++i) {
    double t = theta_self_[i].dot(u.segment<3>(3 * i));
    for (int64_t b = family_.begin(i); b < family_.end(i); ++b)
      t += theta_coefficient_[b].dot(u.segment<3>(3 * family_.neighbours[b]));
    theta[i] = t;
  }
  return theta;
}

Eigen::VectorXd LpsOperator::apply(const Eigen::VectorXd& u) const {
  const size_t n = family_.size();
  Eigen::VectorXd y = Eigen::VectorXd::Zero(3 * n);
  // Bond part Bᵀ W_b B: each directed bond adds its pair stiffness to row i.
  for (size_t i = 0; i < n; ++i) {
    Vec3 yi = Vec3::Zero();
    const Vec3 ui = u.segment<3>(3 * i);
    for (int64_t b = family_.begin(i); b < family_.end(i); ++b) {
      const Vec3& e = bond_unit_[b];
      const Vec3 eta = u.segment<3>(3 * family_.neighbours[b]) - ui;
      yi -= bond_stiffness_[b] * e.dot(eta) * e;
    }
    y.segment<3>(3 * i) = yi;
  }
  // Dilatation part Dᵀ W_θ D.
  const Eigen::VectorXd theta = dilatation(u);
  for (size_t i = 0; i < n; ++i) {
    const double s = theta_weight_[i] * theta[i];
    y.segment<3>(3 * i) += s * theta_self_[i];
    for (int64_t b = family_.begin(i); b < family_.end(i); ++b)
      y.segment<3>(3 * family_.neighbours[b]) += s * theta_coefficient_[b];
  }
  return y;
}

Eigen::VectorXd LpsOperator::forceDensityByBondLoop(const Eigen::VectorXd& u) const {
  const size_t n = family_.size();
  // θ from its definition, not from the stored coefficients.
  std::vector<double> theta(n, 0.0);
  for (size_t i = 0; i < n; ++i) {
    for (int64_t b = family_.begin(i); b < family_.end(i); ++b) {
      const size_t j = size_t(family_.neighbours[b]);
      const Vec3 xi = points_.x[j] - points_.x[i];
      const Vec3 eta = u.segment<3>(3 * j) - u.segment<3>(3 * i);
      theta[i] += family_.weight[b] * xi.dot(eta);
    }
    theta[i] *= 3.0 * inverse_m_[i];
  }
  Eigen::VectorXd L = Eigen::VectorXd::Zero(3 * n);
  for (size_t i = 0; i < n; ++i) {
    Vec3 li = Vec3::Zero();
    for (int64_t b = family_.begin(i); b < family_.end(i); ++b) {
      const size_t j = size_t(family_.neighbours[b]);
      const Vec3 xi = points_.x[j] - points_.x[i];
      const Vec3 eta = u.segment<3>(3 * j) - u.segment<3>(3 * i);
      const double sum_inv_m = inverse_m_[i] + inverse_m_[j];
      // L_i = Σ ω V_ij [(3K−5G)(θ_i/m_i + θ_j/m_j) ξ + 15G (1/m_i+1/m_j) ξ⊗ξ/|ξ|² η]
      li += family_.weight[b] *
            (dilatation_modulus_ * (theta[i] * inverse_m_[i] + theta[j] * inverse_m_[j]) * xi +
             15 * shear_modulus_ * sum_inv_m * xi.dot(eta) / xi.squaredNorm() * xi);
    }
    L.segment<3>(3 * i) = li;
  }
  return L;
}

Eigen::SparseMatrix<double> LpsOperator::assemble(const std::vector<char>& row_mask) const {
  const size_t n = family_.size();
  const Eigen::Index dofs = Eigen::Index(3 * n);
  using Triplet = Eigen::Triplet<double>;
  std::vector<Triplet> triplets;
  // Bond part: block k n⊗n at (i,i), −k n⊗n at (i,j).
  for (size_t i = 0; i < n; ++i) {
    if (!row_mask[i]) continue;
    for (int64_t b = family_.begin(i); b < family_.end(i); ++b) {
      const size_t j = size_t(family_.neighbours[b]);
      const Eigen::Matrix3d block = bond_stiffness_[b] * bond_unit_[b] * bond_unit_[b].transpose();
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) {
          triplets.emplace_back(3 * i + r, 3 * i + c, block(r, c));
          triplets.emplace_back(3 * i + r, 3 * j + c, -block(r, c));
        }
    }
  }
  Eigen::SparseMatrix<double> bond(dofs, dofs);
  bond.setFromTriplets(triplets.begin(), triplets.end());
  triplets.clear();
  triplets.shrink_to_fit();

  // Dilatation part: only rows k of D whose support touches a masked point
  // contribute to masked rows of Dᵀ W_θ D.
  std::vector<Triplet> d_all, d_masked;
  Eigen::Index rows = 0;
  std::vector<double> weights;
  for (size_t k = 0; k < n; ++k) {
    bool touches = row_mask[k] != 0;
    for (int64_t b = family_.begin(k); b < family_.end(k) && !touches; ++b)
      touches = row_mask[family_.neighbours[b]] != 0;
    if (!touches) continue;
    auto add = [&](size_t point, const Vec3& coefficient) {
      for (int c = 0; c < 3; ++c) {
        d_all.emplace_back(rows, 3 * point + c, coefficient[c]);
        if (row_mask[point]) d_masked.emplace_back(rows, 3 * point + c, coefficient[c]);
      }
    };
    add(k, theta_self_[k]);
    for (int64_t b = family_.begin(k); b < family_.end(k); ++b)
      add(size_t(family_.neighbours[b]), theta_coefficient_[b]);
    weights.push_back(theta_weight_[k]);
    ++rows;
  }
  Eigen::SparseMatrix<double> d(rows, dofs), dm(rows, dofs);
  d.setFromTriplets(d_all.begin(), d_all.end());
  dm.setFromTriplets(d_masked.begin(), d_masked.end());
  d_all = {};
  d_masked = {};
  const Eigen::Map<const Eigen::VectorXd> w(weights.data(), Eigen::Index(weights.size()));
  Eigen::SparseMatrix<double> dmt = dm.transpose();
  Eigen::SparseMatrix<double> wd = w.asDiagonal() * d;
  Eigen::SparseMatrix<double> k = dmt * wd;
  k += bond;
  k.makeCompressed();
  return k;
}

std::vector<Eigen::Matrix3d> LpsOperator::diagonalBlocks() const {
  const size_t n = family_.size();
  std::vector<Eigen::Matrix3d> blocks(n, Eigen::Matrix3d::Zero());
  for (size_t i = 0; i < n; ++i) {
    blocks[i] += theta_weight_[i] * theta_self_[i] * theta_self_[i].transpose();
    for (int64_t b = family_.begin(i); b < family_.end(i); ++b) {
      const size_t j = size_t(family_.neighbours[b]);
      blocks[i] += bond_stiffness_[b] * bond_unit_[b] * bond_unit_[b].transpose();
      blocks[j] += theta_weight_[i] * theta_coefficient_[b] * theta_coefficient_[b].transpose();
    }
  }
  return blocks;
}

}  // namespace obm::pd
