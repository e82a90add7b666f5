// Influence functions beyond the original three: Peridigm's parabolic decay
// and Gaussian, and an expression ω(r) from the scene. Each passes the LPS
// patch test on every solver path, gives the bond loop's K on the lattice FFT
// path, and an expression equal to a built-in gives the built-in's operator;
// an expression that is negative, not finite or absent is refused.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>

#include "obm/errors.hpp"
#include "obm/pd/family.hpp"
#include "obm/pd/lattice.hpp"
#include "obm/pd/lattice_operator.hpp"
#include "obm/pd/lps_operator.hpp"
#include "obm/pd/nonlocal_problem.hpp"
#include "pd_test_scenes.hpp"

using namespace obm::pd;

namespace {

// A positive ω that equals no built-in (it grows as r → 0 like 1/r but decays).
const std::string kExpression = "exp(-r/delta) / r";

std::string withPdLines(std::string text, const std::string& lines) {
  text.replace(text.find("[pd]\n"), 5, "[pd]\n" + lines);
  return text;
}

std::string configMessage(const std::string& text) {
  try {
    NonlocalProblem problem(pdtest::read(text, RunMode::kStandalone), nullptr);
    problem.setup();
  } catch (const obm::ConfigError& e) {
    return e.what();
  }
  return "no ConfigError";
}

const std::vector<std::string> kNewInfluences = {"parabolic_decay", "gaussian", "expression:" + kExpression};

}  // namespace

TEST(PdInfluence, PeridigmDefinitions) {
  Settings s;
  s.horizon = 2.0;
  s.influence = InfluenceKind::kParabolicDecay;
  const InfluenceFunction parabolic(s);
  EXPECT_EQ(parabolic(0.3), 1.0);
  EXPECT_EQ(parabolic(0.999), 1.0);
  EXPECT_DOUBLE_EQ(parabolic(1.5), -4 * 0.75 * 0.75 + 4 * 0.75);
  EXPECT_EQ(parabolic(2.0), 0.0);
  EXPECT_EQ(parabolic(2.1), 0.0);
  s.influence = InfluenceKind::kGaussian;
  const InfluenceFunction gaussian(s);
  EXPECT_DOUBLE_EQ(gaussian(1.0), std::exp(-1.0 / (0.8 * 0.8)));
}

// The affine field is reproduced in the interior (zero force from a linear
// field), on the direct, bond-loop CG and lattice FFT paths.
TEST(PdInfluence, PatchTestOnEverySolverPath) {
  for (const std::string& influence : kNewInfluences)
    for (const char* quadrature : {"full", "partial"})
      for (const char* solver : {"direct", "matrix_free", "lattice_fft"}) {
        const bool partial = std::string(quadrature) == "partial";
        std::string text = pdtest::patchScene(partial ? 17 : 15, partial ? 7 : 6, partial ? 10 : 9, 0.2, quadrature);
        text = withPdLines(text, pdtest::influenceLines(influence) + "solver = \"" + solver + "\"\ncg_tolerance = 1e-13\n");
        NonlocalProblem problem(pdtest::read(text, RunMode::kStandalone), nullptr);
        problem.run();
        ASSERT_EQ(problem.points().count(Region::kFree), 27u);
        const Eigen::VectorXd u = problem.solve({});
        double e2 = 0, x2 = 0, f2 = 0, b2 = 0;
        const Eigen::VectorXd exact = [&] {
          Eigen::VectorXd v(u.size());
          for (size_t i = 0; i < problem.points().size(); ++i) v.segment<3>(3 * i) = problem.points().exact[i];
          return v;
        }();
        const Eigen::VectorXd force = problem.forceDensity(exact);
        for (size_t i = 0; i < problem.points().size(); ++i) {
          if (problem.points().region[i] != Region::kFree) continue;
          e2 += (u.segment<3>(3 * i) - problem.points().exact[i]).squaredNorm();
          x2 += problem.points().exact[i].squaredNorm();
          f2 += force.segment<3>(3 * i).squaredNorm();
        }
        // The scale of a force density of this field: a point's bonds alone.
        for (size_t i = 0; i < problem.points().size(); ++i) b2 = std::max(b2, force.segment<3>(3 * i).squaredNorm());
        const double error = std::sqrt(e2 / x2), force_ratio = std::sqrt(f2 / b2);
        std::cout << influence << " " << quadrature << " " << solver << ": patch error " << error
                  << ", interior |−L| / max |−L| " << force_ratio << "\n";
        EXPECT_LT(error, 1e-10) << influence << " " << quadrature << " " << solver;
        EXPECT_LT(force_ratio, 1e-12) << influence << " " << quadrature << " " << solver;
      }
}

TEST(PdInfluence, LatticeFftEqualsTheBondLoop) {
  for (const std::string& influence : kNewInfluences)
    for (const char* quadrature : {"full", "partial"}) {
      auto d = pdtest::read(pdtest::cutBody(influence, quadrature, "lattice_fft"), RunMode::kStandalone);
      const Family family = buildFamilies(d.points, d.settings);
      const LpsOperator loop(d.points, family, d.settings.material);
      const LatticeLpsOperator fft(d.points, d.settings);
      ASSERT_GT(fft.fullCount(), 0u);
      const auto [apply, theta, blocks] = pdtest::fftAgainstLoop(fft, loop, pdtest::randomField(d.points.size(), 21));
      std::cout << influence << "/" << quadrature << ": |K_fft u − K_loop u|/|K u| = " << apply << ", θ " << theta
                << ", diagonal blocks " << blocks << "\n";
      EXPECT_LT(apply, 1e-13) << influence << " " << quadrature;
      EXPECT_LT(theta, 1e-13) << influence << " " << quadrature;
      EXPECT_LT(blocks, 1e-13) << influence << " " << quadrature;
    }
}

// An expression that spells out a built-in gives the same weights and K.
TEST(PdInfluence, ExpressionEqualToABuiltInGivesItsOperator) {
  struct Case {
    const char* builtin;
    const char* expression;
    std::vector<const char*> quadratures;  // smooth and parabolic decay are cut at δ, the texts are not
  };
  const std::vector<Case> cases = {
      {"constant", "1", {"full", "partial"}},
      {"inverse_distance", "1/r", {"full", "partial"}},
      {"smooth", "(1 - r^2/delta^2)^2", {"full"}},
      {"parabolic_decay", "r < delta/2 ? 1 : -4*(r/delta)^2 + 4*(r/delta)", {"full"}},
      {"gaussian", "exp(-r^2/(0.4*delta)^2)", {"full", "partial"}},
  };
  for (const Case& c : cases)
    for (const char* quadrature : c.quadratures) {
      auto builtin = pdtest::read(pdtest::cutBody(c.builtin, quadrature, "matrix_free"), RunMode::kStandalone);
      auto spelled = pdtest::read(pdtest::cutBody(std::string("expression:") + c.expression, quadrature, "matrix_free"),
                                  RunMode::kStandalone);
      ASSERT_EQ(spelled.settings.influence, InfluenceKind::kExpression);
      const Family a = buildFamilies(builtin.points, builtin.settings);
      const Family b = buildFamilies(spelled.points, spelled.settings);
      ASSERT_EQ(a.neighbours, b.neighbours) << c.builtin << " " << quadrature;
      double weight = 0;
      for (size_t k = 0; k < a.bondCount(); ++k) weight = std::max(weight, std::abs(a.weight[k] - b.weight[k]) / a.weight[k]);
      const Eigen::VectorXd u = pdtest::randomField(builtin.points.size(), 31);
      const double apply = pdtest::relative(LpsOperator(spelled.points, b, spelled.settings.material).apply(u),
                                    LpsOperator(builtin.points, a, builtin.settings.material).apply(u));
      std::cout << c.builtin << " as '" << c.expression << "' (" << quadrature << "): weights " << weight << ", K u "
                << apply << "\n";
      EXPECT_LT(weight, 1e-14) << c.builtin << " " << quadrature;
      EXPECT_LT(apply, 1e-14) << c.builtin << " " << quadrature;
    }
}

TEST(PdInfluence, BadExpressionsAreRefusedNamingTheKey) {
  auto scene = [](const std::string& pd_lines, const std::string& quadrature = "full") {
    return withPdLines(pdtest::patchScene(15, 6, 9, 0.3, quadrature), pd_lines);
  };
  // Negative beyond δ/2.
  std::string m = configMessage(scene("influence = \"expression\"\ninfluence_expression = \"1 - 2*r/delta\"\n"));
  EXPECT_NE(m.find("scene.toml:8: pd.influence_expression: ω = '1 - 2*r/delta' is negative"), std::string::npos) << m;
  EXPECT_NE(m.find("non-negative and finite on (0, δ]"), std::string::npos) << m;
  // Infinite at r = δ/2.
  m = configMessage(scene("influence = \"expression\"\ninfluence_expression = \"1/(r - delta/2)^2\"\n"));
  EXPECT_NE(m.find("pd.influence_expression: ω = '1/(r - delta/2)^2' is not finite"), std::string::npos) << m;
  // Fine on (0, δ], negative on (δ, δ + h/2], which partial volumes reach.
  const std::string parabola = "influence = \"expression\"\ninfluence_expression = \"4*(r/delta)*(1 - r/delta)\"\n";
  EXPECT_EQ(configMessage(scene(parabola)), "no ConfigError");
  m = configMessage(scene(parabola, "partial"));
  EXPECT_NE(m.find("is negative"), std::string::npos) << m;
  EXPECT_NE(m.find("δ + h/2]"), std::string::npos) << m;
  // Zero everywhere, unknown names, a missing or a stray expression.
  m = configMessage(scene("influence = \"expression\"\ninfluence_expression = \"0*r\"\n"));
  EXPECT_NE(m.find("pd.influence_expression: ω = '0*r' vanishes"), std::string::npos) << m;
  m = configMessage(scene("influence = \"expression\"\ninfluence_expression = \"x + r\"\n"));
  EXPECT_NE(m.find("scene.toml:8: pd.influence_expression: 'x + r' is not a valid expression: unknown name 'x' (names: r, delta, h"), std::string::npos) << m;
  m = configMessage(scene("influence = \"expression\"\n"));
  EXPECT_NE(m.find("pd.influence: influence = \"expression\" needs influence_expression"), std::string::npos) << m;
  m = configMessage(scene("influence_expression = \"1\"\n"));
  EXPECT_NE(m.find("pd.influence_expression: applies to influence = \"expression\" only"), std::string::npos) << m;
  m = configMessage(scene("influence = \"bell\"\n"));
  EXPECT_NE(m.find("parabolic_decay"), std::string::npos) << m;
}

// A bond length the scene check did not sample is still guarded.
TEST(PdInfluence, NegativeExpressionAtABondIsAnError) {
  Settings s;
  s.horizon = 1.0;
  s.spacing = 0.5;
  s.influence = InfluenceKind::kExpression;
  s.influence_expression = "r > 0.7 && r < 0.7001 ? -1 : 1";
  s.influence_source = "bar.toml:9: pd.influence_expression";
  const InfluenceFunction omega(s);
  EXPECT_EQ(omega(0.5), 1.0);
  try {
    omega(0.70005);
    FAIL() << "no error";
  } catch (const obm::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("bar.toml:9: pd.influence_expression: ω = 'r > 0.7 && r < 0.7001 ? -1 : 1' "
                                         "is negative (-1) at the bond length r = 0.70005"),
              std::string::npos)
        << e.what();
  }
}
