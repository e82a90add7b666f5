#include "obm/pd/lattice_operator.hpp"

#include <fftw3.h>
#include <omp.h>

#include <Eigen/Dense>
#include <cmath>
#include <functional>
#include <mutex>

#include "lattice_reflected.hpp"
#include "obm/errors.hpp"

namespace obm::pd {
namespace {

// Symmetric 3×3 stored as xx yy zz xy xz yz.
using Sym = std::array<double, 6>;

Eigen::Matrix3d full(const Sym& s) {
  Eigen::Matrix3d m;
  m << s[0], s[3], s[4], s[3], s[1], s[5], s[4], s[5], s[2];
  return m;
}

Sym packed(const Eigen::Matrix3d& m) { return {m(0, 0), m(1, 1), m(2, 2), m(0, 1), m(0, 2), m(1, 2)}; }

// The 3×3 at frequency z of a symmetric field stored as six spectra (β̂, the
// preconditioner's (Ŝ + σI)⁻¹).
Eigen::Matrix3d fullAt(const std::array<std::vector<double>, 6>& parts, size_t z) {
  Sym s;
  for (int c = 0; c < 6; ++c) s[size_t(c)] = parts[size_t(c)][z];
  return full(s);
}

void initialiseFftwThreads() {
  static std::once_flag once;
  std::call_once(once, [] { fftw_init_threads(); });
}

}  // namespace

// FFTW's grids: real arrays of Lz × Ly × Lx (x fastest, as the lattice's
// sites), half spectra of Lz × Ly × (Lx/2 + 1).
struct LatticeLpsOperator::Fft {
  std::array<long long, 3> size{};  // Lx, Ly, Lz
  size_t real_count = 0, half_count = 0;
  std::vector<double*> real;
  std::vector<fftw_complex*> spectrum;
  std::array<std::vector<double>, 6> bond;           // β̂ (real: β is even)
  std::array<std::vector<double>, 3> dilatation;     // Im ĝ (g is odd)
  std::array<std::vector<double>, 6> preconditioner;  // (Ŝ + σI)⁻¹
  fftw_plan forward = nullptr, backward = nullptr;

  // `arrays` real grids and as many half spectra.
  Fft(const std::array<long long, 3>& grid, int arrays) : size(grid) {
    real_count = size_t(size[0] * size[1] * size[2]);
    half_count = size_t((size[0] / 2 + 1) * size[1] * size[2]);
    for (int k = 0; k < arrays; ++k) {
      real.push_back(fftw_alloc_real(real_count));
      spectrum.push_back(fftw_alloc_complex(half_count));
    }
    for (size_t k = 0; k < real.size(); ++k)
      if (!real[k] || !spectrum[k]) {
        release();  // the destructor does not run for a constructor that throws
        throw NumericalError("lattice_fft: out of memory for the FFT grids");
      }
    initialiseFftwThreads();
    fftw_plan_with_nthreads(omp_get_max_threads());
    // Planning overwrites the arrays: done before anything is stored in them.
    const int n[3] = {int(size[2]), int(size[1]), int(size[0])};
    fftw_set_timelimit(2.0);
    forward = fftw_plan_dft_r2c(3, n, real[0], spectrum[0], FFTW_MEASURE);
    backward = fftw_plan_dft_c2r(3, n, spectrum[0], real[0], FFTW_MEASURE);
    if (!forward || !backward) {
      release();
      throw NumericalError("lattice_fft: FFTW could not plan the transforms");
    }
  }
  ~Fft() { release(); }
  void release() {
    if (forward) fftw_destroy_plan(forward);
    if (backward) fftw_destroy_plan(backward);
    forward = backward = nullptr;
    for (auto* r : real) fftw_free(r);
    for (auto* c : spectrum) fftw_free(c);
    real.clear();
    spectrum.clear();
  }
  void toSpectrum(int k) const { fftw_execute_dft_r2c(forward, real[size_t(k)], spectrum[size_t(k)]); }
  // Destroys spectrum[k].
  void toGrid(int k) const { fftw_execute_dft_c2r(backward, spectrum[size_t(k)], real[size_t(k)]); }
  void clear(int k) const { std::fill(real[size_t(k)], real[size_t(k)] + real_count, 0.0); }
  // The same on grids (spectra) 0 … count − 1.
  void clearGrids(int count) const {
    for (int k = 0; k < count; ++k) clear(k);
  }
  void toSpectra(int count) const {
    for (int k = 0; k < count; ++k) toSpectrum(k);
  }
  void toGrids(int count) const {
    for (int k = 0; k < count; ++k) toGrid(k);
  }
  // The real (part 0) or imaginary (part 1) parts of spectra 0, 1, 2 at
  // frequency z: one vector field's transform there; and their update.
  Vec3 vectorAt(long long z, int part) const {
    return Vec3(spectrum[0][z][part], spectrum[1][z][part], spectrum[2][z][part]);
  }
  void setVectorAt(long long z, const Vec3& re, const Vec3& im) const {
    for (int c = 0; c < 3; ++c) {
      spectrum[size_t(c)][z][0] = re[c];
      spectrum[size_t(c)][z][1] = im[c];
    }
  }
  size_t index(long long ix, long long iy, long long iz) const {
    return size_t(ix + size[0] * (iy + size[1] * iz));
  }
  // Lattice offset → periodic grid index of −ξ (correlation as a convolution).
  size_t mirrored(const std::array<int, 3>& o) const {
    auto wrap = [](long long v, long long n) { return ((v % n) + n) % n; };
    return index(wrap(-o[0], size[0]), wrap(-o[1], size[1]), wrap(-o[2], size[2]));
  }
};

LatticeLpsOperator::LatticeLpsOperator(const PointCloud& points, const Settings& settings)
    : points_(points), settings_(settings), stencil_(buildStencil(settings)), sites_(points) {
  const LatticeGrid& lattice = points.lattice;
  volume_ = std::pow(lattice.spacing, 3);
  for (double v : points.volume)
    if (std::abs(v - volume_) > 1e-12 * volume_)
      throw Error("lattice_fft: every point of a lattice must have the volume h³");
  shear_modulus_ = settings.material.shear_modulus;
  dilatation_modulus_ = 3 * settings.material.bulk_modulus - 5 * shear_modulus_;
  families_ = buildLatticeFamilies(points, settings, stencil_, sites_, /*compact=*/true);
  checkLoadCarrying(points, families_.family, &families_.full);
  // From here on a stored bond's weight is read from the stencil.
  std::vector<double>().swap(families_.family.weight);
  inverse_m_.resize(points.size());
  for (size_t i = 0; i < points.size(); ++i)
    inverse_m_[i] = families_.family.m[i] > 0 ? 1.0 / families_.family.m[i] : 0.0;
  for (size_t q = 0; q < stencil_.size(); ++q) {
    unit_.push_back(stencil_.xi[q].normalized());
    bond_kernel_.push_back(15 * shear_modulus_ * volume_ * stencil_.weight[q]);
    dilatation_kernel_.push_back(stencil_.weight[q] * stencil_.xi[q]);
  }
  grid_ = fftGridSize(lattice.dims);
  fft_ = std::make_unique<Fft>(grid_, 4);
  grid_index_ = gridIndices(*fft_);
  buildKernels();
}

LatticeLpsOperator::~LatticeLpsOperator() = default;

void LatticeLpsOperator::removeBonds(const BondList& broken) {
  mergeBonds(broken_, broken);
  std::vector<double> kept_m = std::move(families_.family.m);
  families_ = buildLatticeFamilies(points_, settings_, stencil_, sites_, /*compact=*/true, &broken_);
  families_.family.m = std::move(kept_m);
  std::vector<double>().swap(families_.family.weight);  // read from the stencil, as after construction
}

std::vector<uint32_t> LatticeLpsOperator::gridIndices(const Fft& f) const {
  if (double(f.real_count) >= 4294967296.0)
    throw ConfigError("pd.spacing: the lattice_fft grid would have " + std::to_string(f.real_count) +
                      " cells, more than 2³² (use a larger spacing or a smaller body)");
  std::vector<uint32_t> index(points_.size());
  for (size_t i = 0; i < points_.size(); ++i) {
    const auto c = points_.lattice.cell(points_.lattice.site[i]);
    index[i] = uint32_t(f.index(c[0], c[1], c[2]));
  }
  return index;
}

void LatticeLpsOperator::buildPreconditioner(PreconditionerKind kind, const std::vector<size_t>& rows) {
  // One kind at a time: precondition() applies whichever is built.
  preconditioner_fft_.reset();
  reflected_.reset();
  if (kind == PreconditionerKind::kCirculant)
    buildCirculantPreconditioner();
  else
    buildReflectedPreconditioner(rows);
}

void LatticeLpsOperator::precondition(const Eigen::VectorXd& r, const std::vector<size_t>& rows,
                                      Eigen::VectorXd& z) const {
  if (reflected_)
    reflectedInverse(r, rows, z);
  else if (preconditioner_fft_)
    circulantInverse(r, rows, z);
  else
    throw NumericalError("lattice_fft: buildPreconditioner() has to be called before precondition()");
}

size_t LatticeLpsOperator::bondCount(size_t i) const {
  if (families_.full[i]) return stencil_.size();
  return size_t(families_.family.end(i) - families_.family.begin(i));
}

void LatticeLpsOperator::computeKernelSpectra(Fft& f) const {
  // Each kernel component on the periodic grid at −ξ, transformed in rounds
  // of as many components as the grids allow.
  std::vector<std::function<double(size_t)>> parts;
  std::vector<std::function<void(const fftw_complex*)>> stores;
  const std::array<std::pair<int, int>, 6> pairs{{{0, 0}, {1, 1}, {2, 2}, {0, 1}, {0, 2}, {1, 2}}};
  for (size_t c = 0; c < 6; ++c) {
    const int a = pairs[c].first, b = pairs[c].second;
    parts.push_back([&, a, b](size_t q) { return bond_kernel_[q] * unit_[q][a] * unit_[q][b]; });
    stores.push_back([&f, c](const fftw_complex* s) {
      f.bond[c].resize(f.half_count);
      for (size_t z = 0; z < f.half_count; ++z) f.bond[c][z] = s[z][0];
    });
  }
  for (size_t a = 0; a < 3; ++a) {
    parts.push_back([&, a](size_t q) { return dilatation_kernel_[q][int(a)]; });
    stores.push_back([&f, a](const fftw_complex* s) {
      f.dilatation[a].resize(f.half_count);
      for (size_t z = 0; z < f.half_count; ++z) f.dilatation[a][z] = s[z][1];
    });
  }
  const size_t width = f.real.size();
  for (size_t first = 0; first < parts.size(); first += width) {
    const size_t last = std::min(parts.size(), first + width);
    for (size_t k = first; k < last; ++k) {
      const int slot = int(k - first);
      f.clear(slot);
      for (size_t q = 0; q < stencil_.size(); ++q) f.real[size_t(slot)][f.mirrored(stencil_.offset[q])] = parts[k](q);
      f.toSpectrum(slot);
      stores[k](f.spectrum[size_t(slot)]);
    }
  }
}

void LatticeLpsOperator::buildKernels() {
  computeKernelSpectra(*fft_);
  // D_i = Σ_ξ β(ξ)(1/m₀ + 1/m_{i+ξ}) for full points.
  const long long n = (long long)points_.size();
  const double inverse_m0 = 1.0 / stencil_.m;
  diagonal_.assign(points_.size(), Sym{});
#pragma omp parallel for schedule(static)
  for (long long i = 0; i < n; ++i) {
    if (!families_.full[size_t(i)]) continue;
    Eigen::Matrix3d d = Eigen::Matrix3d::Zero();
    for (size_t q = 0; q < stencil_.size(); ++q) {
      const size_t j = size_t(neighbourAt(size_t(i), q));
      d += bond_kernel_[q] * (inverse_m0 + inverse_m_[j]) * (unit_[q] * unit_[q].transpose());
    }
    diagonal_[size_t(i)] = packed(d);
  }
}

void LatticeLpsOperator::buildCirculantPreconditioner() {
  // The periodic operator on a grid padded by a quarter of the lattice (at
  // least two stencil radii) in every direction: without the gap the torus
  // would bond opposite free faces to each other (measured on the benchmark
  // block: 46/72 CG iterations at 20³/40³ padded, 60/116 unpadded).
  preconditioner_fft_ =
      std::make_unique<Fft>(fftGridSize(preconditionerLattice(points_.lattice.dims, stencil_.radius), true), 3);
  Fft& f = *preconditioner_fft_;
  preconditioner_index_ = gridIndices(f);
  computeKernelSpectra(f);
  // Symbol of the bulk operator (every point full, m = m₀) at each frequency:
  // S = (2/m₀)(Σβ − β̂) + 3 (3K − 5G) V / m₀² · Im ĝ Im ĝᵀ, positive
  // semi-definite and zero at k = 0 (translations).
  Eigen::Matrix3d beta_sum = Eigen::Matrix3d::Zero();
  for (size_t q = 0; q < stencil_.size(); ++q) beta_sum += bond_kernel_[q] * (unit_[q] * unit_[q].transpose());
  const double m0 = stencil_.m;
  const double dilatation_scale = 3 * dilatation_modulus_ * volume_ / (m0 * m0);
  auto symbol = [&](size_t z) {
    const Vec3 g(f.dilatation[0][z], f.dilatation[1][z], f.dilatation[2][z]);
    return Eigen::Matrix3d((2 / m0) * (beta_sum - fullAt(f.bond, z)) + dilatation_scale * g * g.transpose());
  };
  // The shift: the symbol's smallest eigenvalue at the lowest frequency
  // along the longest grid direction, about the smallest eigenvalue of K_FF
  // for a body clamped at one end (the periodic operator is singular at k = 0).
  int longest = 0;
  for (int k = 1; k < 3; ++k)
    if (f.size[size_t(k)] > f.size[size_t(longest)]) longest = k;
  const size_t lowest = longest == 0 ? f.index(1, 0, 0)
                        : longest == 1 ? size_t((f.size[0] / 2 + 1) * 1)
                                       : size_t((f.size[0] / 2 + 1) * f.size[1]);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> lowest_eig(symbol(lowest), Eigen::EigenvaluesOnly);
  const double shift = std::max(lowest_eig.eigenvalues()[0], 1e-12 * beta_sum.trace() / m0);
  // (S + σI)⁻¹ overwrites β̂ frequency by frequency (no second set of arrays).
#pragma omp parallel for schedule(static)
  for (long long z = 0; z < (long long)f.half_count; ++z) {
    const Eigen::Matrix3d inverse = (symbol(size_t(z)) + shift * Eigen::Matrix3d::Identity()).inverse();
    const Sym s = packed(inverse);
    for (int c = 0; c < 6; ++c) f.bond[size_t(c)][size_t(z)] = s[size_t(c)];
  }
  f.preconditioner = std::move(f.bond);
  for (auto& v : f.dilatation) std::vector<double>().swap(v);
}

void LatticeLpsOperator::dilatationInto(const Eigen::VectorXd& u, Eigen::VectorXd& theta) const {
  const Fft& f = *fft_;
  const long long n = (long long)points_.size();
  f.clearGrids(3);
#pragma omp parallel for schedule(static)
  for (long long i = 0; i < n; ++i) {
    const size_t g = grid_index_[size_t(i)];
    for (int c = 0; c < 3; ++c) f.real[size_t(c)][g] = u[3 * i + c];
  }
  f.toSpectra(3);
  // θ̂ = Σ_c i Im ĝ_c û_c
  fftw_complex* theta_hat = f.spectrum[3];
#pragma omp parallel for schedule(static)
  for (long long z = 0; z < (long long)f.half_count; ++z) {
    double re = 0, im = 0;
    for (int c = 0; c < 3; ++c) {
      const double g = f.dilatation[size_t(c)][size_t(z)];
      re -= g * f.spectrum[size_t(c)][z][1];
      im += g * f.spectrum[size_t(c)][z][0];
    }
    theta_hat[z][0] = re;
    theta_hat[z][1] = im;
  }
  f.toGrid(3);
  const double scale = 3.0 / stencil_.m / double(f.real_count);
  const Family& family = families_.family;
  theta.resize(n);
#pragma omp parallel for schedule(dynamic, 256)
  for (long long i = 0; i < n; ++i) {
    if (families_.full[size_t(i)]) {
      theta[i] = scale * f.real[3][grid_index_[size_t(i)]];
      continue;
    }
    const Vec3 ui = u.segment<3>(3 * i);
    double t = 0;
    for (int64_t b = family.begin(size_t(i)); b < family.end(size_t(i)); ++b) {
      const int32_t j = family.neighbours[b];
      t += dilatation_kernel_[families_.stencil_index[size_t(b)]].dot(u.segment<3>(3 * Eigen::Index(j)) - ui);
    }
    theta[i] = 3.0 * inverse_m_[size_t(i)] * t;
  }
}

Eigen::VectorXd LatticeLpsOperator::dilatation(const Eigen::VectorXd& u) const {
  Eigen::VectorXd theta;
  dilatationInto(u, theta);
  return theta;
}

void LatticeLpsOperator::applyInto(const Eigen::VectorXd& u, Eigen::VectorXd& y) const {
  const Fft& f = *fft_;
  const Family& family = families_.family;
  const long long n = (long long)points_.size();
  dilatationInto(u, theta_);
  const Eigen::VectorXd& theta = theta_;
  const double inverse_m0 = 1.0 / stencil_.m;
  // t_j = (3K − 5G) V θ_j / m_j and q_j = (1/m₀ + 1/m_j) u_j on the grids.
  Eigen::VectorXd& t = t_;
  t.resize(n);
  f.clearGrids(4);
#pragma omp parallel for schedule(static)
  for (long long i = 0; i < n; ++i) {
    const double inv_m = inverse_m_[size_t(i)];
    t[i] = dilatation_modulus_ * volume_ * theta[i] * inv_m;
    const size_t g = grid_index_[size_t(i)];
    for (int c = 0; c < 3; ++c) f.real[size_t(c)][g] = (inverse_m0 + inv_m) * u[3 * i + c];
    f.real[3][g] = t[i];
  }
  f.toSpectra(4);
  // ŷ = −β̂ q̂ − i Im ĝ t̂
#pragma omp parallel for schedule(static)
  for (long long z = 0; z < (long long)f.half_count; ++z) {
    const Eigen::Matrix3d beta = fullAt(f.bond, size_t(z));
    const Vec3 q_re = f.vectorAt(z, 0), q_im = f.vectorAt(z, 1);
    const double t_re = f.spectrum[3][z][0], t_im = f.spectrum[3][z][1];
    const Vec3 g(f.dilatation[0][size_t(z)], f.dilatation[1][size_t(z)], f.dilatation[2][size_t(z)]);
    f.setVectorAt(z, -beta * q_re + g * t_im, -beta * q_im - g * t_re);
  }
  f.toGrids(3);
  const double scale = 1.0 / double(f.real_count);
  y.resize(3 * n);
#pragma omp parallel for schedule(dynamic, 256)
  for (long long i = 0; i < n; ++i) {
    const Vec3 ui = u.segment<3>(3 * i);
    if (families_.full[size_t(i)]) {
      const size_t g = grid_index_[size_t(i)];
      const Vec3 conv(f.real[0][g], f.real[1][g], f.real[2][g]);
      y.segment<3>(3 * i) = scale * conv + full(diagonal_[size_t(i)]) * ui;
      continue;
    }
    // Row i from its own bonds: −Σ c_ij E_ij (u_j − u_i) − Σ w ξ_ij (t_j + t_i).
    const double inv_mi = inverse_m_[size_t(i)];
    Vec3 yi = Vec3::Zero();
    for (int64_t b = family.begin(size_t(i)); b < family.end(size_t(i)); ++b) {
      const size_t j = size_t(family.neighbours[b]);
      const size_t q = families_.stencil_index[size_t(b)];
      const Vec3& e = unit_[q];
      const double c = bond_kernel_[q] * (inv_mi + inverse_m_[j]);
      yi -= c * e.dot(u.segment<3>(3 * Eigen::Index(j)) - ui) * e;
      yi -= (t[Eigen::Index(j)] + t[i]) * dilatation_kernel_[q];
    }
    y.segment<3>(3 * i) = yi;
  }
}

std::vector<Eigen::Matrix3d> LatticeLpsOperator::diagonalBlocks() const {
  const long long n = (long long)points_.size();
  const Family& family = families_.family;
  const double theta_weight = dilatation_modulus_ * volume_ / 3.0;
  std::vector<Eigen::Matrix3d> blocks(points_.size());
  // K_ii = Σ_j c_ij E_ij + W_i θ'_ii θ'_iiᵀ + Σ_k W_k θ'_ki θ'_kiᵀ, where
  // θ'_ki = ∂θ_k/∂u_i = (3/m_k) w ξ_ki and θ'_ii = −(3/m_i) Σ_j w ξ_ij.
#pragma omp parallel for schedule(dynamic, 256)
  for (long long i = 0; i < n; ++i) {
    Eigen::Matrix3d k = Eigen::Matrix3d::Zero();
    Vec3 self = Vec3::Zero();
    const double inv_mi = inverse_m_[size_t(i)];
    auto bond = [&](size_t j, size_t q) {
      k += bond_kernel_[q] * (inv_mi + inverse_m_[j]) * (unit_[q] * unit_[q].transpose());
      self -= 3 * inv_mi * dilatation_kernel_[q];
      const Vec3 d = -3 * inverse_m_[j] * dilatation_kernel_[q];  // ξ_ji = −ξ_ij
      k += theta_weight * d * d.transpose();
    };
    if (families_.full[size_t(i)]) {
      for (size_t q = 0; q < stencil_.size(); ++q) bond(size_t(neighbourAt(size_t(i), q)), q);
    } else {
      for (int64_t b = family.begin(size_t(i)); b < family.end(size_t(i)); ++b)
        bond(size_t(family.neighbours[b]), families_.stencil_index[size_t(b)]);
    }
    blocks[size_t(i)] = k + theta_weight * self * self.transpose();
  }
  return blocks;
}

void LatticeLpsOperator::circulantInverse(const Eigen::VectorXd& r, const std::vector<size_t>& rows,
                                          Eigen::VectorXd& z) const {
  const Fft& f = *preconditioner_fft_;
  const long long n = (long long)rows.size();
  f.clearGrids(3);
#pragma omp parallel for schedule(static)
  for (long long k = 0; k < n; ++k) {
    const size_t g = preconditioner_index_[rows[size_t(k)]];
    for (int c = 0; c < 3; ++c) f.real[size_t(c)][g] = r[3 * k + c];
  }
  f.toSpectra(3);
#pragma omp parallel for schedule(static)
  for (long long q = 0; q < (long long)f.half_count; ++q) {
    const Eigen::Matrix3d inverse = fullAt(f.preconditioner, size_t(q));
    f.setVectorAt(q, inverse * f.vectorAt(q, 0), inverse * f.vectorAt(q, 1));
  }
  f.toGrids(3);
  const double scale = 1.0 / double(f.real_count);
  z.resize(3 * n);
#pragma omp parallel for schedule(static)
  for (long long k = 0; k < n; ++k) {
    const size_t g = preconditioner_index_[rows[size_t(k)]];
    for (int c = 0; c < 3; ++c) z[3 * k + c] = scale * f.real[size_t(c)][g];
  }
}

}  // namespace obm::pd
