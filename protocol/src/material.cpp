#include "obm/material.hpp"

#include <array>
#include <cmath>
#include <sstream>

#include "obm/errors.hpp"

namespace obm {
namespace {

void checkPoisson(double nu, const std::string& where) {
  if (!(nu > -1.0 && nu < 0.5))
    throw ConfigError(where + ": Poisson ratio " + std::to_string(nu) +
                      " is outside (-1, 0.5): the material would not be stable");
}

// The keys [material] knows and the pairs of them that fix an isotropic
// material; any other combination is over- or under-determined.
constexpr std::array<const char*, 6> kModulusKeys = {"bulk_modulus",  "shear_modulus", "youngs_modulus",
                                                     "poisson_ratio", "lambda",        "mu"};
constexpr std::array<std::array<const char*, 2>, 5> kAcceptedPairs = {{{"bulk_modulus", "poisson_ratio"},
                                                                      {"youngs_modulus", "poisson_ratio"},
                                                                      {"bulk_modulus", "shear_modulus"},
                                                                      {"youngs_modulus", "shear_modulus"},
                                                                      {"lambda", "mu"}}};

std::string acceptedPairs() {
  std::string out;
  for (size_t p = 0; p < kAcceptedPairs.size(); ++p)
    out += std::string(p == 0 ? "" : p + 1 == kAcceptedPairs.size() ? " or " : ", ") + "(" +
           kAcceptedPairs[p][0] + ", " + kAcceptedPairs[p][1] + ")";
  return out;
}

// Poisson ratio from the scene, with the key named when it is out of range.
double readPoisson(scene::Table& table) {
  const double nu = table.number("poisson_ratio");
  if (!(nu > -1.0 && nu < 0.5))
    table.fail("poisson_ratio", "must lie in (-1, 0.5), found " + std::to_string(nu));
  return nu;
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

Material Material::fromBulkAndShear(double K, double G) {
  if (!(K > 0)) throw ConfigError("material: bulk modulus must be positive");
  if (!(G > 0)) throw ConfigError("material: shear modulus must be positive");
  // K > 0 and G > 0 are exactly the stable isotropic materials: ν ∈ (−1, ½).
  Material m;
  m.bulk_modulus = K;
  m.shear_modulus = G;
  m.lambda = K - 2 * G / 3;
  m.youngs_modulus = 9 * K * G / (3 * K + G);
  m.poisson_ratio = (3 * K - 2 * G) / (2 * (3 * K + G));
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
  std::vector<std::string> given;
  for (const char* key : kModulusKeys)
    if (table.has(key)) given.push_back(key);
  const std::array<const char*, 2>* pair = nullptr;
  if (given.size() == 2)
    for (const auto& p : kAcceptedPairs)
      if ((given[0] == p[0] && given[1] == p[1]) || (given[0] == p[1] && given[1] == p[0])) pair = &p;
  if (!pair) {
    std::ostringstream msg;
    msg << "give exactly one of the pairs " << acceptedPairs() << "; found ";
    if (given.empty()) {
      msg << "none of these keys";
    } else {
      for (size_t k = 0; k < given.size(); ++k) msg << (k ? ", " : "") << given[k];
      msg << (given.size() < 2  ? " (under-determined: two constants fix an isotropic material)"
              : given.size() > 2 ? " (over-determined: two constants fix an isotropic material)"
                                 : " (not one of the pairs)");
    }
    table.fail(given.empty() ? "" : given.front(), msg.str());
  }
  const std::string first = (*pair)[0], second = (*pair)[1];
  Material m;
  if (first == "lambda") {
    const double lambda = table.number("lambda");
    const double mu = table.positiveNumber("mu");
    try {
      m = fromLame(lambda, mu);
    } catch (const ConfigError& e) {
      table.fail("mu", e.what());
    }
  } else if (second == "poisson_ratio") {
    const double nu = readPoisson(table);
    if (first == "bulk_modulus") {
      m = fromBulkAndPoisson(table.positiveNumber("bulk_modulus"), nu);
    } else {
      const double E = table.positiveNumber("youngs_modulus");
      m = fromBulkAndPoisson(E / (3 * (1 - 2 * nu)), nu);
    }
  } else {
    const double G = table.positiveNumber("shear_modulus");
    if (first == "bulk_modulus") {
      m = fromBulkAndShear(table.positiveNumber("bulk_modulus"), G);
    } else {
      // ν = E/(2G) − 1 ∈ (−1, ½) ⇔ 0 < E < 3G; K = E G / (3 (3G − E)).
      const double E = table.positiveNumber("youngs_modulus");
      if (!(E < 3 * G)) {
        std::ostringstream msg;
        msg << "with shear_modulus = " << G << " gives a Poisson ratio E/(2G) - 1 = " << E / (2 * G) - 1
            << " outside (-1, 0.5): youngs_modulus must lie in (0, 3 shear_modulus), found " << E;
        table.fail("youngs_modulus", msg.str());
      }
      m = fromBulkAndShear(E * G / (3 * (3 * G - E)), G);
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
