// The pieces every program shares: region selectors, the output file layout,
// error norms and the logger.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "obm/errors.hpp"
#include "obm/log.hpp"
#include "obm/scene.hpp"
#include "obm/support/field_file.hpp"
#include "obm/support/norms.hpp"
#include "obm/support/selector.hpp"

namespace {

using obm::support::Selector;

Selector selectorOf(obm::scene::Scene& scene, Selector::Groups groups = Selector::Groups::kAllowed) {
  auto table = scene.requireSection("region");
  return Selector(table, "where", {{"a", 2.0}}, groups);
}

TEST(Selector, ConditionStringWithConstants) {
  auto scene = obm::scene::Scene::parse("[region]\nwhere = \"x > a\"\n");
  Selector s = selectorOf(scene);
  EXPECT_TRUE(s.contains(2.5, 0, 0));
  EXPECT_FALSE(s.contains(1.5, 0, 0));
  EXPECT_FALSE(s.group());
}

TEST(Selector, TableSelectorsIntersectWithTolerance) {
  auto scene = obm::scene::Scene::parse(
      "[region]\nwhere = { x = [0.0, 1.0], box = [-1, -1, -1, 2, 0.5, 2], condition = \"z < 1\" }\n");
  Selector s = selectorOf(scene);
  s.setDefaultTolerance(1e-9);
  EXPECT_TRUE(s.contains(1.0 + 5e-10, 0.2, 0.5));
  EXPECT_FALSE(s.contains(1.0 + 5e-9, 0.2, 0.5));  // off the planes
  EXPECT_FALSE(s.contains(0.0, 0.7, 0.5));         // outside the box
  EXPECT_FALSE(s.contains(0.0, 0.2, 1.5));         // condition false
}

TEST(Selector, ExplicitToleranceWins) {
  auto scene = obm::scene::Scene::parse("[region]\nwhere = { y = 3, tolerance = 0.1 }\n");
  Selector s = selectorOf(scene);
  s.setDefaultTolerance(1e-12);
  EXPECT_TRUE(s.contains(0, 3.05, 0));
  EXPECT_FALSE(s.contains(0, 3.2, 0));
}

void expectConfigError(const std::string& text, const std::string& phrase,
                       Selector::Groups groups = Selector::Groups::kAllowed) {
  auto scene = obm::scene::Scene::parse(text, "s.toml");
  try {
    selectorOf(scene, groups);
    FAIL() << "accepted: " << text;
  } catch (const obm::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(phrase), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("s.toml:2"), std::string::npos) << e.what();
  }
}

TEST(Selector, BadInputNamesTheCauseAndLine) {
  expectConfigError("[region]\nwhere = { box = [0, 0, 0, 1, -1, 1] }\n", "upper corner must exceed");
  expectConfigError("[region]\nwhere = { boxx = [0, 0, 0, 1, 1, 1], x = 0 }\n", "boxx");
  expectConfigError("[region]\nwhere = { tolerance = 1 }\n", "at least one selector");
  expectConfigError("[region]\nwhere = \"x >\"\n", "where");
  expectConfigError("[region]\nwhere = { group = \"g\" }\n", "only on a mesh", Selector::Groups::kRefused);
}

TEST(Selector, GroupIsHandedToTheCaller) {
  auto scene = obm::scene::Scene::parse("[region]\nwhere = { group = \"left\", x = 0 }\n");
  Selector s = selectorOf(scene);
  ASSERT_TRUE(s.group());
  EXPECT_EQ(*s.group(), "left");
}

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

TEST(FieldFile, PointCloudRoundTripAndXdmf) {
  const auto dir = std::filesystem::temp_directory_path() / "obm_field_file_test";
  std::filesystem::remove_all(dir);
  const std::vector<double> x = {0, 0, 0, 1, 0, 0};
  const std::vector<double> u = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6};
  const std::vector<int> tag = {3, 7};
  {
    obm::support::FieldFile file(dir, "cloud", "pd_points");
    file.setPoints(x);
    file.addField("displacement", u, 3);
    file.addField("tag", tag, 1);
    EXPECT_THROW(file.addField("short", std::vector<double>{1.0}, 3), obm::Error);
    file.close();
  }
  EXPECT_EQ(obm::support::readDataset(dir / "cloud.h5", "/mesh/coordinates", 3), x);
  EXPECT_EQ(obm::support::readDataset(dir / "cloud.h5", "/fields/displacement", 3), u);
  EXPECT_THROW(obm::support::readDataset(dir / "cloud.h5", "/fields/displacement", 1), obm::ConfigError);
  EXPECT_THROW(obm::support::readDataset(dir / "cloud.h5", "/fields/missing", 3), obm::ConfigError);
  EXPECT_THROW(obm::support::readDataset(dir / "none.h5", "/fields/displacement", 3), obm::ConfigError);
  const std::string xdmf = slurp(dir / "cloud.xdmf");
  EXPECT_NE(xdmf.find("TopologyType=\"Polyvertex\" NumberOfElements=\"2\""), std::string::npos) << xdmf;
  EXPECT_NE(xdmf.find("<Attribute Name=\"displacement\" AttributeType=\"Vector\" Center=\"Node\">"
                      "<DataItem Dimensions=\"2 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">"
                      "cloud.h5:/fields/displacement</DataItem>"),
            std::string::npos)
      << xdmf;
  EXPECT_NE(xdmf.find("cloud.h5:/fields/tag"), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(FieldFile, MeshCellFields) {
  const auto dir = std::filesystem::temp_directory_path() / "obm_field_file_mesh_test";
  std::filesystem::remove_all(dir);
  {
    obm::support::FieldFile file(dir, "mesh", "fe_mesh");
    file.setMesh({0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1}, {0, 1, 2, 3}, 4, "Tetrahedron");
    file.addField("stress", std::vector<double>(6, 1.0), 6, obm::support::Center::kCell);
    EXPECT_THROW(file.addField("bad", std::vector<double>(5, 1.0), 5, obm::support::Center::kCell), obm::Error);
    file.close();
  }
  const std::string xdmf = slurp(dir / "mesh.xdmf");
  EXPECT_NE(xdmf.find("TopologyType=\"Tetrahedron\" NumberOfElements=\"1\""), std::string::npos) << xdmf;
  EXPECT_NE(xdmf.find("AttributeType=\"Tensor6\" Center=\"Cell\""), std::string::npos) << xdmf;
  std::filesystem::remove_all(dir);
}

TEST(ErrorNorms, NamesAndValues) {
  const double u[6] = {1, 0, 0, 0, 2, 0};
  const double r[6] = {1, 0, 0, 0, 0, 0};
  const double w[2] = {1, 4};
  const auto norms = obm::support::errorNorms(u, r, w, 2);
  ASSERT_EQ(norms.size(), 4u);
  EXPECT_EQ(norms[0].first, "error_l2");
  EXPECT_DOUBLE_EQ(norms[0].second, 2.0);
  EXPECT_EQ(norms[1].first, "error_weighted");
  EXPECT_DOUBLE_EQ(norms[1].second, 4.0);  // sqrt(4 · 2²)
  EXPECT_EQ(norms[2].first, "error_l2_relative");
  EXPECT_DOUBLE_EQ(norms[2].second, 2.0);
  EXPECT_EQ(norms[3].first, "error_weighted_relative");
  EXPECT_DOUBLE_EQ(norms[3].second, 4.0);
  const auto against = obm::support::errorNorms(u, r, w, 2, "reference");
  EXPECT_EQ(against[2].first, "error_reference_l2_relative");
  const double zero[6] = {0, 0, 0, 0, 0, 0};
  EXPECT_EQ(obm::support::errorNorms(u, zero, w, 2).size(), 2u);  // no relative error against zero
}

TEST(Log, LevelsAndLines) {
  EXPECT_EQ(obm::log::parseLevel("debug"), obm::log::Level::kDebug);
  EXPECT_THROW(obm::log::parseLevel("verbose"), obm::ConfigError);
  obm::log::setProgram("tester");
  obm::log::setLevel(obm::log::Level::kInfo);
  testing::internal::CaptureStdout();
  obm::log::info() << "one " << 1;
  obm::log::debug() << "hidden";
  obm::log::stream(obm::log::Level::kInfo) << "two\nthree\n";
  const std::string out = testing::internal::GetCapturedStdout();
  EXPECT_EQ(out, "tester: one 1\ntester: two\ntester: three\n");
  testing::internal::CaptureStderr();
  obm::log::warning() << "careful";
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "tester: warning: careful\n");
}

}  // namespace
