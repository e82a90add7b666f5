#include <gtest/gtest.h>

#include <functional>

#include "obm/errors.hpp"
#include "obm/expression.hpp"
#include "obm/material.hpp"
#include "obm/scene.hpp"

using obm::ConfigError;
using obm::scene::Scene;

namespace {

std::string messageOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace

TEST(Scene, ReadsValuesAndRecordsDefaults) {
  auto scene = Scene::parse("[pd]\nhorizon = 1.5\nspacing = 0.5\n");
  auto pd = scene.requireSection("pd");
  EXPECT_DOUBLE_EQ(pd.positiveNumber("horizon"), 1.5);
  EXPECT_DOUBLE_EQ(pd.number("spacing"), 0.5);
  EXPECT_EQ(pd.text("solver", "direct"), "direct");
  pd.finish();
  EXPECT_NE(scene.resolvedText().find("solver = 'direct'"), std::string::npos);
}

TEST(Scene, UnknownKeyNamesKeyAndLine) {
  auto scene = Scene::parse("[pd]\nhorizon = 1.5\nhorizn = 2\n");
  auto pd = scene.requireSection("pd");
  pd.number("horizon");
  EXPECT_EQ(messageOf([&] { pd.finish(); }), "scene.toml:3: pd.horizn: unknown key");
}

TEST(Scene, WrongTypeNamesKey) {
  auto scene = Scene::parse("[pd]\nhorizon = \"big\"\n");
  auto pd = scene.requireSection("pd");
  EXPECT_EQ(messageOf([&] { pd.number("horizon"); }),
            "scene.toml:2: pd.horizon: expected a number, found a string");
}

TEST(Scene, MissingAndNegativeValues) {
  auto scene = Scene::parse("[pd]\nhorizon = -1.0\n");
  auto pd = scene.requireSection("pd");
  EXPECT_NE(messageOf([&] { pd.positiveNumber("horizon"); }).find("pd.horizon: must be positive"),
            std::string::npos);
  EXPECT_NE(messageOf([&] { pd.number("spacing"); }).find("pd.spacing: required key is missing"),
            std::string::npos);
}

TEST(Scene, MissingKeyNamesTheMisspellingBesideIt) {
  auto scene = Scene::parse("[pd]\nspacng = 0.5\nhorizon = 1.5\n");
  auto pd = scene.requireSection("pd");
  pd.number("horizon");
  const std::string m = messageOf([&] { pd.number("spacing"); });
  EXPECT_NE(m.find("pd.spacing: required key is missing (the table has 'spacng': a misspelling of 'spacing'?)"),
            std::string::npos) << m;
  // A key read already, or far from the name, is no hint.
  const std::string far = messageOf([&] { pd.number("quadrature_weight"); });
  EXPECT_EQ(far.find("misspelling"), std::string::npos) << far;
}

TEST(Scene, UnknownSectionAndSyntaxError) {
  EXPECT_NE(messageOf([] { Scene::parse("[pdd]\nx = 1\n").checkTopLevel(); })
                .find("pdd: unknown section"),
            std::string::npos);
  EXPECT_NE(messageOf([] { Scene::parse("[pd\nx = 1\n"); }).find("scene.toml:1: syntax error"),
            std::string::npos);
}

TEST(Scene, SubtablesAndArraysOfTablesNameTheirPath) {
  auto scene = Scene::parse("[[pd.boxes]]\nmin = [0, 0, 0]\nmax = [1, 1]\n");
  auto pd = scene.requireSection("pd");
  auto boxes = pd.tables("boxes");
  ASSERT_EQ(boxes.size(), 1u);
  boxes[0].numbers("min", 3);
  EXPECT_NE(messageOf([&] { boxes[0].numbers("max", 3); })
                .find("pd.boxes[0].max: expected 3 numbers, found 2"),
            std::string::npos);
}

TEST(Material, DerivesLameFromBulkAndPoisson) {
  auto m = obm::Material::fromBulkAndPoisson(140e3, 0.3);
  EXPECT_NEAR(m.lambda + 2 * m.shear_modulus / 3, 140e3, 1e-9);
  EXPECT_NEAR(m.lambda / (2 * (m.lambda + m.shear_modulus)), 0.3, 1e-14);
  auto scene = Scene::parse("[material]\nbulk_modulus = 1.0\npoisson_ratio = 0.5\n");
  auto table = scene.requireSection("material");
  EXPECT_NE(messageOf([&] { obm::Material::read(table); }).find("material.poisson_ratio"),
            std::string::npos);
}

// Every accepted pair gives the same material as (K, ν).
TEST(Material, EveryAcceptedPairGivesTheSameMaterial) {
  const auto ref = obm::Material::fromBulkAndPoisson(140e3, 0.3);
  const std::vector<std::string> pairs = {
      "bulk_modulus = 140e3\npoisson_ratio = 0.3\n",
      "youngs_modulus = " + std::to_string(ref.youngs_modulus) + "\npoisson_ratio = 0.3\n",
      "bulk_modulus = 140e3\nshear_modulus = " + std::to_string(ref.shear_modulus) + "\n",
      "shear_modulus = " + std::to_string(ref.shear_modulus) + "\nyoungs_modulus = " +
          std::to_string(ref.youngs_modulus) + "\n",
      "lambda = " + std::to_string(ref.lambda) + "\nmu = " + std::to_string(ref.shear_modulus) + "\n"};
  for (const std::string& pair : pairs) {
    auto scene = Scene::parse("[material]\n" + pair);
    auto table = scene.requireSection("material");
    const auto m = obm::Material::read(table);
    // std::to_string keeps 6 decimals of moduli near 1e5: 1e-10 relative.
    EXPECT_NEAR(m.bulk_modulus, ref.bulk_modulus, 1e-9 * ref.bulk_modulus) << pair;
    EXPECT_NEAR(m.shear_modulus, ref.shear_modulus, 1e-9 * ref.shear_modulus) << pair;
    EXPECT_NEAR(m.youngs_modulus, ref.youngs_modulus, 1e-9 * ref.youngs_modulus) << pair;
    EXPECT_NEAR(m.lambda, ref.lambda, 1e-9 * ref.lambda) << pair;
    EXPECT_NEAR(m.poisson_ratio, 0.3, 1e-9) << pair;
  }
  // (K, G) = (5, 3): E = 9KG/(3K + G) = 7.5, ν = (3K − 2G)/(2(3K + G)) = 1/4, λ = K − 2G/3 = 3.
  const auto kg = obm::Material::fromBulkAndShear(5, 3);
  EXPECT_DOUBLE_EQ(kg.youngs_modulus, 7.5);
  EXPECT_DOUBLE_EQ(kg.poisson_ratio, 0.25);
  EXPECT_DOUBLE_EQ(kg.lambda, 3.0);
}

TEST(Material, OverOrUnderDeterminedInputNamesThePairsAndTheKeys) {
  auto message = [](const std::string& body) {
    auto scene = Scene::parse("[material]\n" + body);
    auto table = scene.requireSection("material");
    return messageOf([&] { obm::Material::read(table); });
  };
  const std::string pairs =
      "give exactly one of the pairs (bulk_modulus, poisson_ratio), (youngs_modulus, poisson_ratio), "
      "(bulk_modulus, shear_modulus), (youngs_modulus, shear_modulus) or (lambda, mu)";
  std::string m = message("bulk_modulus = 1.0\nshear_modulus = 0.5\npoisson_ratio = 0.3\n");
  EXPECT_NE(m.find(pairs), std::string::npos) << m;
  EXPECT_NE(m.find("found bulk_modulus, shear_modulus, poisson_ratio (over-determined"), std::string::npos) << m;
  m = message("shear_modulus = 0.5\n");
  EXPECT_NE(m.find(pairs + "; found shear_modulus (under-determined"), std::string::npos) << m;
  EXPECT_NE(m.find("scene.toml:2: material.shear_modulus"), std::string::npos) << m;
  m = message("shear_modulus = 0.5\nmu = 0.5\n");
  EXPECT_NE(m.find("found shear_modulus, mu (not one of the pairs)"), std::string::npos) << m;
  m = message("poisson_ratio = 0.3\nlambda = 1.0\n");
  EXPECT_NE(m.find("found poisson_ratio, lambda (not one of the pairs)"), std::string::npos) << m;
  m = message("density = 1.0\n");
  EXPECT_NE(m.find(pairs + "; found none of these keys"), std::string::npos) << m;
}

TEST(Material, UnstableShearPairsAreRefusedNamingTheKey) {
  auto message = [](const std::string& body) {
    auto scene = Scene::parse("[material]\n" + body);
    auto table = scene.requireSection("material");
    return messageOf([&] { obm::Material::read(table); });
  };
  std::string m = message("bulk_modulus = 1.0\nshear_modulus = -0.5\n");
  EXPECT_NE(m.find("material.shear_modulus: must be positive"), std::string::npos) << m;
  // E ≥ 3G would mean ν ≥ ½.
  m = message("youngs_modulus = 3.0\nshear_modulus = 1.0\n");
  EXPECT_NE(m.find("material.youngs_modulus: with shear_modulus = 1 gives a Poisson ratio E/(2G) - 1 = 0.5"),
            std::string::npos)
      << m;
}

TEST(Expression, EvaluatesWithConstantsAndRejectsUnknownNames) {
  obm::Expression e("-2*(lambda+2*mu) + x*y*z", {{"lambda", 1.0}, {"mu", 2.0}}, "exact.b[0]");
  EXPECT_DOUBLE_EQ(e(1, 2, 3), -10 + 6);
  EXPECT_NE(messageOf([] { obm::Expression("x + w", {}, "exact.u[0]"); }).find("exact.u[0]"),
            std::string::npos);
}

TEST(Expression, NamesTheUnknownNameAndTheKnownOnes) {
  const std::string message = messageOf([] { obm::Expression("x + w", {{"mu", 1.0}}, "exact.u[0]"); });
  EXPECT_NE(message.find("exact.u[0]: 'x + w' is not a valid expression: unknown name 'w' (names: x, y, z, mu"),
            std::string::npos)
      << message;
}

TEST(Scene, ExpressionErrorsNameFileLineColumnAndKey) {
  auto scene = Scene::parse("[fe]\nbody_force = [\"0\", \"x +\", \"0\"]\nwhere = \"abs(x) > w\"\n", "bar.toml");
  auto fe = scene.requireSection("fe");
  // Column 24 is the closing quote after "x +" (the text ended too soon); column 19 is the w.
  EXPECT_EQ(messageOf([&] { fe.vectorExpression("body_force", {}); }),
            "bar.toml:2:24: fe.body_force[1]: 'x +' is not a valid expression: Unexpected end of expression");
  EXPECT_EQ(messageOf([&] { fe.expression("where", {}); }),
            "bar.toml:3:19: fe.where: 'abs(x) > w' is not a valid expression: unknown name 'w' "
            "(names: x, y, z, and muParser's functions such as sin, exp, sqrt, abs)");
}

TEST(Scene, ExpressionsCompileWithTheirConstants) {
  auto scene = Scene::parse("[pd]\nu = [\"lambda * x\", \"0\", \"mu\"]\n");
  auto pd = scene.requireSection("pd");
  auto u = pd.vectorExpression("u", {{"lambda", 2.0}, {"mu", 3.0}});
  EXPECT_DOUBLE_EQ(u(1.5, 0, 0)[0], 3.0);
  EXPECT_DOUBLE_EQ(u(1.5, 0, 0)[2], 3.0);
  pd.finish();  // u was read
}

TEST(Scene, CheckExpressionsReadsNothing) {
  auto scene = Scene::parse("[[fe.dirichlet]]\nwhere = { condition = \"x >\" }\nvalue = [\"0\"]\n");
  auto fe = scene.requireSection("fe");
  auto dirichlet = fe.peekTables("dirichlet");
  ASSERT_EQ(dirichlet.size(), 1u);
  dirichlet[0].checkExpressions("value", {});
  EXPECT_NE(messageOf([&] { dirichlet[0].peekSubtable("where")->checkExpressions("condition", {}); })
                .find("scene.toml:2:"),
            std::string::npos);
  // Nothing was marked read: [fe] still refuses the unread dirichlet.
  EXPECT_NE(messageOf([&] { fe.finish(); }).find("fe.dirichlet: unknown key"), std::string::npos);
  EXPECT_EQ(scene.resolvedText().find("dirichlet"), std::string::npos);
}

TEST(Scene, ExactRefusesUnknownKeys) {
  EXPECT_EQ(messageOf([] { Scene::parse("[exact]\nu = [\"0\", \"0\", \"0\"]\nbodyforce = [\"0\", \"0\", \"0\"]\n")
                               .checkTopLevel(); }),
            "scene.toml:3: exact.bodyforce: unknown key (known: \"u\", \"body_force\")");
  EXPECT_EQ(messageOf([] { Scene::parse("[exact]\nu = [\"0\", \"0\", \"0\"]\nbody_force = [\"0\", \"0\", \"0\"]\n")
                               .checkTopLevel(); }),
            "no error");
}

TEST(Scene, UnitsMustBeAKnownSystem) {
  EXPECT_EQ(messageOf([] { Scene::parse("[scene]\nname = \"a\"\nunits = \"furlongs, fortnights\"\n").checkTopLevel(); }),
            "scene.toml:3: scene.units: 'furlongs, fortnights' is not a known system of units "
            "(known: \"m, Pa\", \"mm, MPa\", \"mm, GPa\")");
  EXPECT_NE(messageOf([] { Scene::parse("[scene]\nunits = 3\n").checkTopLevel(); }).find("expected a string"),
            std::string::npos);
  for (const std::string& units : Scene::knownUnitSystems())
    EXPECT_EQ(messageOf([&] { Scene::parse("[scene]\nunits = \"" + units + "\"\n").checkTopLevel(); }), "no error");
  EXPECT_EQ(messageOf([] { Scene::parse("[scene]\nname = \"a\"\n").checkTopLevel(); }), "no error");
}
