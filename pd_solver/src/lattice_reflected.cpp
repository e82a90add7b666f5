// lattice_fft's second preconditioner: per displacement component, the
// inverse of that component's diagonal part of the bulk operator on the
// lattice's own box, with each face reflected evenly (a free face: the
// component's normal derivative vanishes) or oddly (a face whose layer is
// constrained: the component vanishes beyond it). A scalar convolution whose
// kernel is even in every coordinate is diagonal in the matching cosine or
// sine transform (FFTW's REDFT/RODFT kinds), so the inverse is exact for that
// operator and costs six real transforms of the lattice's size. By Korn's
// inequality the component-wise operator with these boundary conditions is
// spectrally equivalent to the elastic one; the periodic operator is not (it
// ignores the clamp and the free faces).
#include <omp.h>

#include <Eigen/Dense>
#include <cmath>
#include <complex>

#include "lattice_reflected.hpp"
#include "obm/errors.hpp"

namespace obm::pd {


void LatticeLpsOperator::buildReflectedPreconditioner(const std::vector<size_t>& rows) {
  auto reflected = std::make_unique<Reflected>();
  Reflected& p = *reflected;
  const auto& dims = points_.lattice.dims;
  p.n = dims;
  // A face is constrained when most of the points in its outer layer are
  // not free (dirichlet or control).
  std::vector<char> free(points_.size(), 0);
  for (size_t i : rows) free[i] = 1;
  std::array<std::array<size_t, 2>, 3> total{}, fixed{};
  for (size_t i = 0; i < points_.size(); ++i) {
    const auto c = points_.lattice.cell(points_.lattice.site[i]);
    for (int d = 0; d < 3; ++d)
      for (int side = 0; side < 2; ++side)
        if (c[size_t(d)] == (side == 0 ? 0 : dims[size_t(d)] - 1)) {
          ++total[size_t(d)][size_t(side)];
          fixed[size_t(d)][size_t(side)] += !free[i];
        }
  }
  std::array<fftw_r2r_kind, 3> forward_kind{}, backward_kind{};
  std::array<double, 3> offset{};  // mode m ↦ k = π (m + offset) / n
  for (int d = 0; d < 3; ++d) {
    for (int side = 0; side < 2; ++side)
      p.constrained[size_t(d)][size_t(side)] = 2 * fixed[size_t(d)][size_t(side)] > total[size_t(d)][size_t(side)];
    const bool low = p.constrained[size_t(d)][0], high = p.constrained[size_t(d)][1];
    if (!low && !high) {
      forward_kind[size_t(d)] = FFTW_REDFT10, backward_kind[size_t(d)] = FFTW_REDFT01, offset[size_t(d)] = 0;
    } else if (low && high) {
      forward_kind[size_t(d)] = FFTW_RODFT10, backward_kind[size_t(d)] = FFTW_RODFT01, offset[size_t(d)] = 1;
    } else if (low) {
      forward_kind[size_t(d)] = FFTW_RODFT11, backward_kind[size_t(d)] = FFTW_RODFT11, offset[size_t(d)] = 0.5;
    } else {
      forward_kind[size_t(d)] = FFTW_REDFT11, backward_kind[size_t(d)] = FFTW_REDFT11, offset[size_t(d)] = 0.5;
    }
  }
  const size_t count = size_t(dims[0] * dims[1] * dims[2]);
  p.grid = fftw_alloc_real(count);
  if (!p.grid) throw NumericalError("lattice_fft: out of memory for the preconditioner's grid");
  fftw_plan_with_nthreads(omp_get_max_threads());
  fftw_set_timelimit(2.0);
  // FFTW's arrays are z, y, x (x fastest, as the lattice's sites).
  p.forward = fftw_plan_r2r_3d(int(dims[2]), int(dims[1]), int(dims[0]), p.grid, p.grid, forward_kind[2],
                               forward_kind[1], forward_kind[0], FFTW_MEASURE);
  p.backward = fftw_plan_r2r_3d(int(dims[2]), int(dims[1]), int(dims[0]), p.grid, p.grid, backward_kind[2],
                                backward_kind[1], backward_kind[0], FFTW_MEASURE);
  if (!p.forward || !p.backward) throw NumericalError("lattice_fft: FFTW could not plan the cosine/sine transforms");

  // Symbol of component a: (2/m₀) Σ_ξ β_aa(ξ)(1 − cos k·ξ) + 3(3K − 5G)V/m₀² (Σ_ξ g_a(ξ) sin k·ξ)²,
  // the diagonal of the bulk operator's symbol (non-negative: a diagonal
  // entry of a positive semi-definite matrix).
  const double m0 = stencil_.m;
  const double dilatation_scale = 3 * dilatation_modulus_ * volume_ / (m0 * m0);
  const double normalization = 8.0 * double(dims[0]) * double(dims[1]) * double(dims[2]);
  constexpr double kPi = 3.14159265358979323846;
  for (auto& s : p.inverse_symbol) s.resize(count);
  // e^{i k_d o} for every mode and offset o ∈ [−R, R] of each axis: the
  // phase of a stencil entry is their product (no sine or cosine per entry).
  const int radius = stencil_.radius;
  std::array<std::vector<std::complex<double>>, 3> phase;
  for (int d = 0; d < 3; ++d)
    for (long long m = 0; m < dims[size_t(d)]; ++m)
      for (int o = -radius; o <= radius; ++o)
        phase[size_t(d)].push_back(std::polar(1.0, kPi * (double(m) + offset[size_t(d)]) / double(dims[size_t(d)]) * o));
  std::vector<Vec3> bond_diagonal(stencil_.size());
  for (size_t q = 0; q < stencil_.size(); ++q)
    bond_diagonal[q] = bond_kernel_[q] / stencil_.xi[q].squaredNorm() * stencil_.xi[q].cwiseProduct(stencil_.xi[q]);
#pragma omp parallel for schedule(static)
  for (long long z = 0; z < (long long)count; ++z) {
    const auto m = points_.lattice.cell(z);  // modes are laid out as the sites
    Vec3 bond = Vec3::Zero(), sine = Vec3::Zero();
    for (size_t q = 0; q < stencil_.size(); ++q) {
      const auto& o = stencil_.offset[q];
      const std::complex<double> e = phase[0][size_t(m[0] * (2 * radius + 1) + o[0] + radius)] *
                                     phase[1][size_t(m[1] * (2 * radius + 1) + o[1] + radius)] *
                                     phase[2][size_t(m[2] * (2 * radius + 1) + o[2] + radius)];
      bond += (1 - e.real()) * bond_diagonal[q];
      sine += e.imag() * dilatation_kernel_[q];
    }
    const Vec3 symbol = (2 / m0) * bond + dilatation_scale * sine.cwiseProduct(sine);
    for (int a = 0; a < 3; ++a) p.inverse_symbol[size_t(a)][size_t(z)] = symbol[a];
  }
  // Without a constrained face in any direction the lowest mode is a
  // translation (symbol 0): give it the lowest non-zero mode's value.
  for (int a = 0; a < 3; ++a) {
    auto& s = p.inverse_symbol[size_t(a)];
    if (!(s[0] > 0)) {
      double lowest = 0;
      for (size_t z : {size_t(1), size_t(dims[0]), size_t(dims[0] * dims[1])})
        if (z < count && s[z] > 0) lowest = lowest > 0 ? std::min(lowest, s[z]) : s[z];
      s[0] = lowest > 0 ? lowest : 1.0;
    }
#pragma omp parallel for schedule(static)
    for (long long z = 0; z < (long long)count; ++z) s[size_t(z)] = 1.0 / (normalization * s[size_t(z)]);
  }
  reflected_ = std::move(reflected);
}

void LatticeLpsOperator::reflectedInverse(const Eigen::VectorXd& r, const std::vector<size_t>& rows,
                                          Eigen::VectorXd& z) const {
  const Reflected& p = *reflected_;
  const size_t count = size_t(p.n[0] * p.n[1] * p.n[2]);
  const long long n = (long long)rows.size();
  const auto& site = points_.lattice.site;
  z.resize(3 * n);
  for (int a = 0; a < 3; ++a) {
    std::fill(p.grid, p.grid + count, 0.0);
#pragma omp parallel for schedule(static)
    for (long long k = 0; k < n; ++k) p.grid[site[rows[size_t(k)]]] = r[3 * k + a];
    fftw_execute(p.forward);
    const auto& inverse = p.inverse_symbol[size_t(a)];
#pragma omp parallel for schedule(static)
    for (long long q = 0; q < (long long)count; ++q) p.grid[q] *= inverse[size_t(q)];
    fftw_execute(p.backward);
#pragma omp parallel for schedule(static)
    for (long long k = 0; k < n; ++k) z[3 * k + a] = p.grid[site[rows[size_t(k)]]];
  }
}

}  // namespace obm::pd
