#pragma once
// Small scenes shared by the PD tests (units: any consistent set; moduli MPa-like).
#include <Eigen/Dense>
#include <random>
#include <string>

#include "obm/pd/discretization.hpp"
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

}  // namespace pdtest
