#include "obm/material.hpp"

#include <cmath>

#include "obm/errors.hpp"

namespace obm {
namespace {

void checkPoisson(double nu, const std::string& where) {
  if (!(nu > -1.0 && nu < 0.5))
    throw ConfigError(where + ": Poisson ratio " + std::to_string(nu) +
                      " is outside (-1, 0.5): the material would not be stable");
}

}  // namespace

Material Material::fromBulkAndPoisson(double K, double nu) {
  checkPoisson(nu, "material");
  if (!(K > 0)) throw ConfigError("material: bulk modulus must be positive");
  Material m;
  m.bulk_modulus = K;
  m.poisson_ratio = nu;
  m.youngs_modulus = 3 * K * (1 - 2 * nu);
  m.shear_modulus = m.youngs_modulus / (2 * (1 + nu));
  m.lambda = K - 2 * m.shear_modulus / 3;
  return m;
}

Material Material::fromLame(double lambda, double mu) {
  if (!(mu > 0)) throw ConfigError("material: shear modulus mu must be positive");
  Material m;
  m.lambda = lambda;
  m.shear_modulus = mu;
  m.bulk_modulus = lambda + 2 * mu / 3;
  if (!(m.bulk_modulus > 0)) throw ConfigError("material: bulk modulus lambda + 2 mu / 3 must be positive");
  m.poisson_ratio = lambda / (2 * (lambda + mu));
  checkPoisson(m.poisson_ratio, "material");
  m.youngs_modulus = mu * (3 * lambda + 2 * mu) / (lambda + mu);
  return m;
}

Material Material::read(scene::Table& table) {
  const bool has_lame = table.has("lambda") || table.has("mu");
  const bool has_k = table.has("bulk_modulus");
  const bool has_e = table.has("youngs_modulus");
  if (int(has_lame) + int(has_k) + int(has_e) != 1)
    table.fail("", "give exactly one of (bulk_modulus, poisson_ratio), "
                   "(youngs_modulus, poisson_ratio) or (lambda, mu)");
  Material m;
  if (has_lame) {
    double lambda = table.number("lambda");
    double mu = table.positiveNumber("mu");
    try {
      m = fromLame(lambda, mu);
    } catch (const ConfigError& e) {
      table.fail("mu", e.what());
    }
  } else {
    double nu = table.number("poisson_ratio");
    if (!(nu > -1.0 && nu < 0.5))
      table.fail("poisson_ratio", "must lie in (-1, 0.5), found " + std::to_string(nu));
    if (has_k) {
      m = fromBulkAndPoisson(table.positiveNumber("bulk_modulus"), nu);
    } else {
      double E = table.positiveNumber("youngs_modulus");
      m = fromBulkAndPoisson(E / (3 * (1 - 2 * nu)), nu);
    }
  }
  table.finish();
  return m;
}

std::map<std::string, double> Material::constants() const {
  return {{"lambda", lambda}, {"mu", shear_modulus}, {"K", bulk_modulus},
          {"G", shear_modulus}, {"E", youngs_modulus}, {"nu", poisson_ratio}};
}

}  // namespace obm
