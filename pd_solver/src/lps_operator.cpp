#include "obm/pd/lps_operator.hpp"

#include "obm/errors.hpp"

#include <Eigen/SparseCore>
#include <algorithm>

namespace obm::pd {

LpsOperator::LpsOperator(const PointCloud& points, const Family& family, const Material& material,
                         const LpsBondWeights* weights)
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
  reverse_.resize(family.bondCount());
  for (size_t i = 0; i < n; ++i) {
    theta_weight_[i] = dilatation_modulus_ * points.volume[i] / 3.0;
    for (int64_t b = family.begin(i); b < family.end(i); ++b) {
      const size_t j = size_t(family.neighbours[b]);
      const Vec3 xi = points.x[j] - points.x[i];
      bond_unit_[b] = xi.normalized();
      // E_bond = Σ_i V_i (15G/(2 m_i)) Σ_j ω e² V_ij; pairing (i,j) with (j,i)
      // through V_i V_ij = V_j V_ji gives this pair stiffness (docs/design.md §2).
      bond_stiffness_[b] =
          15 * G * points.volume[i] * family.weight[b] * (inverse_m_[i] + inverse_m_[j]);
      theta_coefficient_[b] = 3.0 * inverse_m_[i] * family.weight[b] * xi;
      theta_self_[i] -= theta_coefficient_[b];
      auto first = family.neighbours.begin() + family.begin(j);
      auto last = family.neighbours.begin() + family.end(j);
      const auto found = std::lower_bound(first, last, int32_t(i));
      // The gather form reads ∂θ_j/∂u_i through this bond: families must be symmetric.
      if (found == last || *found != int32_t(i))
        throw NumericalError("families are not symmetric: point " + std::to_string(j) + " misses neighbour " +
                             std::to_string(i));
      reverse_[b] = int64_t(found - family.neighbours.begin());
    }
  }
  if (weights) buildCorrected(*weights, K);
}

// The general energy W_i = (K/2) θ² + G Σ σ (e − θ|ξ|/3)² V expands into
// G Σ σ e² V (the bonds) + V_i [(K/2 + G s_i/9) θ² − (2G/3) θ φ] (the point),
// s_i = Σ σ |ξ|² V, φ_i = Σ σ ξ·η V. Plain LPS has φ = 5θ/2, which folds
// the point part into (3K − 5G) V θ²/6; corrected weights keep φ apart.
void LpsOperator::buildCorrected(const LpsBondWeights& weights, double bulk_modulus) {
  const double G = shear_modulus_;
  const size_t n = family_.size();
  if (weights.dilatation.size() != family_.bondCount() || weights.deviatoric.size() != family_.bondCount())
    throw NumericalError("LpsOperator: the bond weights do not match the families' bonds");
  weights_ = weights;
  phi_coefficient_.resize(family_.bondCount());
  phi_self_.assign(n, Vec3::Zero());
  theta_phi_weight_.resize(n);
  for (size_t i = 0; i < n; ++i) {
    theta_self_[i].setZero();
    double s = 0;
    for (int64_t b = family_.begin(i); b < family_.end(i); ++b) {
      const size_t j = size_t(family_.neighbours[b]);
      const Vec3 xi = points_.x[j] - points_.x[i];
      theta_coefficient_[b] = weights.dilatation[b] * xi;
      theta_self_[i] -= theta_coefficient_[b];
      phi_coefficient_[b] = weights.deviatoric[b] * xi;
      phi_self_[i] -= phi_coefficient_[b];
      s += weights.deviatoric[b] * xi.squaredNorm();
      // G e² (V_i σ_ij V_ij + V_j σ_ji V_ji) per pair: its second derivative.
      bond_stiffness_[b] = 2 * G * (points_.volume[i] * weights.deviatoric[b] +
                                    points_.volume[j] * weights.deviatoric[size_t(reverse_[b])]);
    }
    theta_weight_[i] = points_.volume[i] * (bulk_modulus + 2 * G * s / 9);
    theta_phi_weight_[i] = -2 * G * points_.volume[i] / 3;
  }
}

Eigen::VectorXd LpsOperator::dilatation(const Eigen::VectorXd& u) const {
  Eigen::VectorXd theta(Eigen::Index(family_.size()));
  dilatationRows(u, family_.size(), theta);
  return theta;
}

void LpsOperator::dilatationRows(const Eigen::VectorXd& u, size_t rows, Eigen::VectorXd& theta) const {
  contractRows(theta_coefficient_, theta_self_, u, rows, theta);
}

void LpsOperator::contractRows(const std::vector<Vec3>& coefficient, const std::vector<Vec3>& self,
                               const Eigen::VectorXd& u, size_t rows, Eigen::VectorXd& out) const {
  const long long n = (long long)rows;
#pragma omp parallel for schedule(static)
  for (long long i = 0; i < n; ++i) {
    double t = self[size_t(i)].dot(u.segment<3>(3 * i));
    for (int64_t b = family_.begin(size_t(i)); b < family_.end(size_t(i)); ++b)
      t += coefficient[b].dot(u.segment<3>(3 * Eigen::Index(family_.neighbours[b])));
    out[i] = t;
  }
}

void LpsOperator::applyInto(const Eigen::VectorXd& u, Eigen::VectorXd& y) const {
  if (corrected()) {
    applyCorrected(u, y);
    return;
  }
  // s_k = W_θ,k θ_k; the dilatation part is Dᵀ s.
  const Eigen::VectorXd theta = dilatation(u);
  y.resize(Eigen::Index(3 * family_.size()));
  applyRows(u, theta, family_.size(), y);
}

void LpsOperator::applyRows(const Eigen::VectorXd& u, const Eigen::VectorXd& theta, size_t rows,
                            Eigen::VectorXd& y) const {
  if (corrected())
    throw NumericalError("LpsOperator::applyRows: corrected weights need φ as well as θ (use applyInto)");
  const long long n = (long long)rows;
#pragma omp parallel for schedule(static)
  for (long long i = 0; i < n; ++i) {
    const Vec3 ui = u.segment<3>(3 * i);
    // Bond part Bᵀ W_b B: each directed bond adds its pair stiffness to row i.
    Vec3 yi = theta_weight_[size_t(i)] * theta[i] * theta_self_[size_t(i)];
    for (int64_t b = family_.begin(size_t(i)); b < family_.end(size_t(i)); ++b) {
      const int32_t j = family_.neighbours[b];
      const Vec3& e = bond_unit_[b];
      const Vec3 eta = u.segment<3>(3 * Eigen::Index(j)) - ui;
      yi -= bond_stiffness_[b] * e.dot(eta) * e;
      // Dilatation part: row i of Dᵀ s gathers ∂θ_j/∂u_i s_j over i's bonds.
      yi += theta_weight_[size_t(j)] * theta[j] * theta_coefficient_[reverse_[b]];
    }
    y.segment<3>(3 * i) = yi;
  }
}

void LpsOperator::applyCorrected(const Eigen::VectorXd& u, Eigen::VectorXd& y) const {
  const size_t n = family_.size();
  Eigen::VectorXd theta(static_cast<Eigen::Index>(n)), phi(static_cast<Eigen::Index>(n));
  contractRows(theta_coefficient_, theta_self_, u, n, theta);
  contractRows(phi_coefficient_, phi_self_, u, n, phi);
  // The point part is Dᵀ s_θ + Fᵀ s_φ with s_θ = W_θ θ + W_θφ φ, s_φ = W_θφ θ.
  Eigen::VectorXd s_theta = Eigen::Map<const Eigen::VectorXd>(theta_weight_.data(), Eigen::Index(n)).cwiseProduct(theta);
  const Eigen::VectorXd s_phi =
      Eigen::Map<const Eigen::VectorXd>(theta_phi_weight_.data(), Eigen::Index(n)).cwiseProduct(theta);
  s_theta += Eigen::Map<const Eigen::VectorXd>(theta_phi_weight_.data(), Eigen::Index(n)).cwiseProduct(phi);
  y.resize(Eigen::Index(3 * n));
  const long long rows = (long long)n;
#pragma omp parallel for schedule(static)
  for (long long i = 0; i < rows; ++i) {
    const Vec3 ui = u.segment<3>(3 * i);
    Vec3 yi = s_theta[i] * theta_self_[size_t(i)] + s_phi[i] * phi_self_[size_t(i)];
    for (int64_t b = family_.begin(size_t(i)); b < family_.end(size_t(i)); ++b) {
      const int32_t j = family_.neighbours[b];
      const Vec3& e = bond_unit_[b];
      yi -= bond_stiffness_[b] * e.dot(u.segment<3>(3 * Eigen::Index(j)) - ui) * e;
      yi += s_theta[j] * theta_coefficient_[reverse_[b]] + s_phi[j] * phi_coefficient_[reverse_[b]];
    }
    y.segment<3>(3 * i) = yi;
  }
}

double LpsOperator::energyByDefinition(const Eigen::VectorXd& u) const {
  const LpsBondWeights plain = corrected() ? LpsBondWeights{} : plainLpsWeights(family_);
  const LpsBondWeights& w = corrected() ? weights_ : plain;
  const double K = (dilatation_modulus_ + 5 * shear_modulus_) / 3;
  double energy = 0;
  for (size_t i = 0; i < family_.size(); ++i) {
    double theta = 0;
    for (int64_t b = family_.begin(i); b < family_.end(i); ++b) {
      const size_t j = size_t(family_.neighbours[b]);
      theta += w.dilatation[b] * (points_.x[j] - points_.x[i]).dot(u.segment<3>(3 * j) - u.segment<3>(3 * i));
    }
    double deviatoric = 0;
    for (int64_t b = family_.begin(i); b < family_.end(i); ++b) {
      const size_t j = size_t(family_.neighbours[b]);
      const Vec3 xi = points_.x[j] - points_.x[i];
      const double extension = xi.normalized().dot(u.segment<3>(3 * j) - u.segment<3>(3 * i));
      const double d = extension - theta * xi.norm() / 3;
      deviatoric += w.deviatoric[b] * d * d;
    }
    energy += points_.volume[i] * (0.5 * K * theta * theta + shear_modulus_ * deviatoric);
  }
  return energy;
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

LpsOperator::RowMatrix LpsOperator::assemble(const std::vector<char>& row_mask) const {
  const size_t n = family_.size();
  const Eigen::Index dofs = Eigen::Index(3 * n);
  // Block row a of K = bond part + Σ_k w_k d_ka d_kbᵀ over the rows k of D
  // that touch a (k = a or k ∈ F_a, by symmetry of the families), b ∈ {k} ∪ F_k.
  // Accumulated in a scatter array and written row by row in order.
  RowMatrix k(dofs, dofs);
  std::vector<long long> slot(n, -1);
  std::vector<int32_t> columns;
  std::vector<Eigen::Matrix3d> blocks;
  std::vector<size_t> order;
  auto block = [&](size_t b) -> Eigen::Matrix3d& {
    if (slot[b] < 0) {
      slot[b] = (long long)columns.size();
      columns.push_back(int32_t(b));
      blocks.push_back(Eigen::Matrix3d::Zero());
    }
    return blocks[size_t(slot[b])];
  };
  for (size_t a = 0; a < n; ++a) {
    if (row_mask[a]) {
      for (int64_t e = family_.begin(a); e < family_.end(a); ++e) {
        const Eigen::Matrix3d kb = bond_stiffness_[e] * bond_unit_[e] * bond_unit_[e].transpose();
        block(a) += kb;
        block(size_t(family_.neighbours[e])) -= kb;
      }
      if (corrected()) {
        // Σ_k over the point functionals of k: W_θ d dᵀ + W_θφ (d fᵀ + f dᵀ).
        auto addRow = [&](size_t row, const Vec3& d_ka, const Vec3& f_ka) {
          const Vec3 wd = theta_weight_[row] * d_ka + theta_phi_weight_[row] * f_ka;
          const Vec3 wf = theta_phi_weight_[row] * d_ka;
          block(row) += wd * theta_self_[row].transpose() + wf * phi_self_[row].transpose();
          for (int64_t e = family_.begin(row); e < family_.end(row); ++e)
            block(size_t(family_.neighbours[e])) +=
                wd * theta_coefficient_[e].transpose() + wf * phi_coefficient_[e].transpose();
        };
        addRow(a, theta_self_[a], phi_self_[a]);
        for (int64_t e = family_.begin(a); e < family_.end(a); ++e)
          addRow(size_t(family_.neighbours[e]), theta_coefficient_[reverse_[e]], phi_coefficient_[reverse_[e]]);
      } else {
        auto addRow = [&](size_t row, const Vec3& d_ka) {
          const Vec3 wd = theta_weight_[row] * d_ka;
          block(row) += wd * theta_self_[row].transpose();
          for (int64_t e = family_.begin(row); e < family_.end(row); ++e)
            block(size_t(family_.neighbours[e])) += wd * theta_coefficient_[e].transpose();
        };
        addRow(a, theta_self_[a]);
        for (int64_t e = family_.begin(a); e < family_.end(a); ++e)
          addRow(size_t(family_.neighbours[e]), theta_coefficient_[reverse_[e]]);
      }
    }
    order.resize(columns.size());
    for (size_t q = 0; q < order.size(); ++q) order[q] = q;
    std::sort(order.begin(), order.end(), [&](size_t x, size_t y) { return columns[x] < columns[y]; });
    for (int r = 0; r < 3; ++r) {
      k.startVec(Eigen::Index(3 * a + r));
      for (size_t q : order)
        for (int c = 0; c < 3; ++c)
          k.insertBack(Eigen::Index(3 * a + r), Eigen::Index(3 * columns[q] + c)) = blocks[q](r, c);
    }
    for (int32_t b : columns) slot[size_t(b)] = -1;
    columns.clear();
    blocks.clear();
  }
  k.finalize();
  return k;
}

std::vector<Eigen::Matrix3d> LpsOperator::diagonalBlocks() const {
  const size_t n = family_.size();
  std::vector<Eigen::Matrix3d> blocks(n, Eigen::Matrix3d::Zero());
  // A point functional's weight matrix [[W_θ, W_θφ], [W_θφ, 0]] on (d, f).
  auto pointPart = [&](size_t i, const Vec3& d, const Vec3* f) -> Eigen::Matrix3d {
    Eigen::Matrix3d part = theta_weight_[i] * d * d.transpose();
    if (f) part += theta_phi_weight_[i] * (d * f->transpose() + *f * d.transpose());
    return part;
  };
  const bool with_phi = corrected();
  for (size_t i = 0; i < n; ++i) {
    blocks[i] += pointPart(i, theta_self_[i], with_phi ? &phi_self_[i] : nullptr);
    for (int64_t b = family_.begin(i); b < family_.end(i); ++b) {
      const size_t j = size_t(family_.neighbours[b]);
      blocks[i] += bond_stiffness_[b] * bond_unit_[b] * bond_unit_[b].transpose();
      blocks[j] += pointPart(i, theta_coefficient_[b], with_phi ? &phi_coefficient_[b] : nullptr);
    }
  }
  return blocks;
}

}  // namespace obm::pd
