#pragma once
// Small scenes shared by the PD tests (units: any consistent set; moduli MPa-like).
#include <Eigen/Dense>
#include <algorithm>
#include <random>
#include <string>

#include "obm/pd/discretization.hpp"
#include "obm/pd/lattice_operator.hpp"
#include "obm/pd/lps_operator.hpp"
#include "obm/scene.hpp"

namespace pdtest {

// Cube [0, n]³ with h = 1, δ = 3.015; η = everything but the central box
// [lo, hi]³, values from [exact] u (an affine field with all 12 coefficients).
inline std::string patchScene(int n, double lo, double hi, double nu, const std::string& quadrature) {
  const std::string e = std::to_string(n);
  return "[material]\nbulk_modulus = 140.0\npoisson_ratio = " + std::to_string(nu) +
         "\n[exact]\nu = [\"1e-3 + 2e-3*x - 3e-3*y + 4e-3*z\", \"-5e-3 + 6e-3*x + 7e-3*y - 8e-3*z\","
         " \"9e-3 - 1e-2*x + 1.1e-2*y + 1.2e-2*z\"]\n"
         "[pd]\nspacing = 1.0\nhorizon = 3.015\nquadrature = \"" + quadrature + "\"\n"
         "[[pd.boxes]]\nmin = [0, 0, 0]\nmax = [" + e + ", " + e + ", " + e + "]\n"
         "[[pd.regions]]\nkind = \"dirichlet\"\nwhere = \"1\"\n"
         "[[pd.regions]]\nkind = \"free\"\nwhere = { box = [" + std::to_string(lo) + ", " + std::to_string(lo) +
         ", " + std::to_string(lo) + ", " + std::to_string(hi) + ", " + std::to_string(hi) +
         ", " + std::to_string(hi) + "] }\n";
}

// A coupled-style bar [0,12]×[0,6]×[0,6], h = 1, δ = 1.5: η_c at x < 3 and
// x > 9, overlap 2 < x < 10 (control and free points both in it).
inline std::string coupledScene(const std::string& solver, double nu = 0.3) {
  return "[material]\nbulk_modulus = 140.0\npoisson_ratio = " + std::to_string(nu) +
         "\n[pd]\nspacing = 1.0\nhorizon = 1.5\nsolver = \"" + solver + "\"\n"
         "body_force = [\"1\", \"-2*x\", \"0.5*y\"]\n"
         "[[pd.boxes]]\nmin = [0, 0, 0]\nmax = [12, 6, 6]\n"
         "[[pd.regions]]\nkind = \"control\"\nwhere = \"x < 3 || x > 9\"\n"
         "[[pd.overlap]]\nwhere = \"x > 2 && x < 10\"\n";
}

// A double cantilever beam: two grips pull the arms of a slab with a
// prenotch (a bond filter) apart, mirror-symmetric about y = 5 and z = 1.5.
inline std::string dcbScene(const std::string& solver, const std::string& growth_tables, int length = 24) {
  return "[material]\nyoungs_modulus = 200.0\npoisson_ratio = 0.3\n"
         "[pd]\nspacing = 1.0\nhorizon = 2.015\nsolver = \"" + solver + "\"\ncg_tolerance = 1e-13\n" + growth_tables +
         "[[pd.boxes]]\nmin = [0, 0, 0]\nmax = [" + std::to_string(length) + ", 10, 3]\n"
         "[[pd.bond_filters]]\norigin = [0, 5, 0]\nedge_a = [8, 0, 0]\nedge_b = [0, 0, 3]\n"
         "[[pd.regions]]\nkind = \"dirichlet\"\nwhere = \"x < 3 && y > 7\"\nu = [\"0\", \"0.02\", \"0\"]\n"
         "[[pd.regions]]\nkind = \"dirichlet\"\nwhere = \"x < 3 && y < 3\"\nu = [\"0\", \"-0.02\", \"0\"]\n";
}

inline obm::pd::Discretization read(const std::string& text, obm::pd::RunMode mode) {
  auto scene = obm::scene::Scene::parse(text);
  return obm::pd::readDiscretization(scene, mode);
}

// A reproducible field of values in [-1, 1], 3 per point.
inline Eigen::VectorXd randomField(size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uniform(-1, 1);
  Eigen::VectorXd u(Eigen::Index(3 * n));
  for (auto& v : u) v = uniform(rng);
  return u;
}

inline double relative(const Eigen::VectorXd& a, const Eigen::VectorXd& b) { return (a - b).norm() / b.norm(); }

// The [pd] lines selecting an influence: a built-in name, or "expression:TEXT".
inline std::string influenceLines(const std::string& influence) {
  if (influence.rfind("expression:", 0) == 0)
    return "influence = \"expression\"\ninfluence_expression = \"" + influence.substr(11) + "\"\n";
  return "influence = \"" + influence + "\"\n";
}

// An off-origin, non-cubic box with a box hole and a prenotch; δ = 2.015h
// (full) or the partial-volume reach; ν = 0.2 makes 3K − 5G negative.
inline std::string cutBody(const std::string& influence, const std::string& quadrature, const std::string& solver) {
  return "[material]\nbulk_modulus = 140.0\npoisson_ratio = 0.2\n"
         "[pd]\nspacing = 0.5\nhorizon = 1.0075\n" + influenceLines(influence) + "quadrature = \"" + quadrature +
         "\"\nsolver = \"" + solver + "\"\ncg_tolerance = 1e-13\n"
         "[[pd.boxes]]\nmin = [-1.5, 2.0, 0.5]\nmax = [5.5, 6.0, 3.5]\n"
         "[[pd.holes]]\nshape = \"box\"\nmin = [3.6, 2.9, 1.1]\nmax = [4.4, 3.6, 2.4]\n"
         "[[pd.bond_filters]]\norigin = [1.0, 3.0, 0.5]\nedge_a = [0, 3, 0]\nedge_b = [0, 0, 3]\n"
         "[[pd.regions]]\nkind = \"dirichlet\"\nwhere = \"x < -0.5\"\nu = [\"0\", \"0\", \"0\"]\n";
}

// The lattice FFT operator against the bond loop on one random field:
// relative differences of K u, of θ, and the largest of the diagonal blocks'.
struct FftAgainstLoop {
  double apply = 0, theta = 0, blocks = 0;
};
inline FftAgainstLoop fftAgainstLoop(const obm::pd::LatticeLpsOperator& fft, const obm::pd::LpsOperator& loop,
                                     const Eigen::VectorXd& u) {
  FftAgainstLoop d;
  d.apply = relative(fft.apply(u), loop.apply(u));
  d.theta = relative(fft.dilatation(u), loop.dilatation(u));
  const auto blocks_fft = fft.diagonalBlocks(), blocks_loop = loop.diagonalBlocks();
  for (size_t i = 0; i < blocks_loop.size(); ++i)
    d.blocks = std::max(d.blocks, (blocks_fft[i] - blocks_loop[i]).norm() / blocks_loop[i].norm());
  return d;
}

}  // namespace pdtest
