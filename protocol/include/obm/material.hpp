#pragma once
// Isotropic linear elastic material, from the scene's [material] section.
// Accepted pairs: (bulk_modulus, poisson_ratio), (youngs_modulus,
// poisson_ratio), (bulk_modulus, shear_modulus), (youngs_modulus,
// shear_modulus), (lambda, mu); exactly one of them. Everything else is
// derived here once.
#include <map>
#include <string>
#include <vector>

#include "obm/scene.hpp"

namespace obm {

struct Material {
  double bulk_modulus = 0;   // K
  double shear_modulus = 0;  // G = μ
  double lambda = 0;         // λ = K − 2G/3
  double youngs_modulus = 0;
  double poisson_ratio = 0;

  static Material fromBulkAndPoisson(double bulk_modulus, double poisson_ratio);
  static Material fromBulkAndShear(double bulk_modulus, double shear_modulus);
  static Material fromLame(double lambda, double mu);
  // Reads [material]; errors name the key (non-positive modulus, ν outside
  // (−1, 0.5)), or, when the keys given are not one accepted pair, the
  // accepted pairs and the keys found.
  static Material read(scene::Table& table);
  // Constants an expression may use: lambda, mu, K, G, E, nu.
  std::map<std::string, double> constants() const;
};

}  // namespace obm
