// .msh files: headers whose counts cannot fit in the file are refused before
// gmsh allocates for them; real meshes written by gmsh in every MSH flavour load.
#include <gmsh.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <fstream>

#include "fe_test_util.hpp"
#include "obm/errors.hpp"

using namespace obm::fe;
using namespace obm::fe::testing;

namespace {

const char* kMaterial = "[material]\nbulk_modulus = 140e3\npoisson_ratio = 0.3\n";

std::string sceneFor(const std::string& file) {
  return std::string(kMaterial) + "[fe.mesh]\nfile = \"" + file + "\"\n" +
         "[[fe.dirichlet]]\nwhere = { x = 0.0 }\nvalue = [\"0\", \"0\", \"0\"]\n";
}

void writeFile(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

// The ConfigError of loading `file` (in `dir`) in check mode, and how long it took.
std::string refusalOf(const std::filesystem::path& dir, const std::string& file, double& seconds) {
  auto scene = sceneFrom(sceneFor(file));
  auto start = std::chrono::steady_clock::now();
  std::string message = "no error";
  try {
    ElasticProblem problem(scene, dir, true);
  } catch (const obm::ConfigError& e) {
    message = e.what();
  } catch (const std::exception& e) {
    message = std::string("wrong exception type: ") + e.what();
  }
  seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return message;
}

void expectContains(const std::string& message, const std::string& part) {
  EXPECT_NE(message.find(part), std::string::npos) << "'" << part << "' not in: " << message;
}

template <class T>
std::string binary(T value) {
  return std::string(reinterpret_cast<const char*>(&value), sizeof value);
}

}  // namespace

TEST(FeMshFile, HugeNodeCountInAsciiMsh41IsRefusedFast) {
  auto dir = tempDir("msh_counts");
  const std::string text =
      "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 1000000000 1 1000000000\n"
      "3 1 0 1000000000\n1\n0 0 0\n$EndNodes\n";
  writeFile(dir / "huge_nodes.msh", text);
  double seconds = 0;
  std::string message = refusalOf(dir, "huge_nodes.msh", seconds);
  expectContains(message, "fe.mesh.file");
  expectContains(message, "huge_nodes.msh");
  expectContains(message, "$Nodes claims 1000000000 nodes");
  expectContains(message, "the file has only " + std::to_string(text.size()) + " bytes");
  EXPECT_LT(seconds, 1.0);
}

TEST(FeMshFile, HugeElementCountInAsciiMsh22IsRefused) {
  auto dir = tempDir("msh_counts");
  const std::string text =
      "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n1\n1 0 0 0\n$EndNodes\n"
      "$Elements\n4000000000\n1 15 0 1\n$EndElements\n";
  writeFile(dir / "huge_elements.msh", text);
  double seconds = 0;
  std::string message = refusalOf(dir, "huge_elements.msh", seconds);
  expectContains(message, "huge_elements.msh");
  expectContains(message, "$Elements claims 4000000000 elements");
  expectContains(message, std::to_string(text.size()) + " bytes");
}

TEST(FeMshFile, HugeNodeCountInBinaryMsh41IsRefused) {
  auto dir = tempDir("msh_counts");
  std::string text = "$MeshFormat\n4.1 1 8\n" + binary<std::int32_t>(1) + "\n$EndMeshFormat\n$Nodes\n";
  for (std::uint64_t v : {std::uint64_t{1}, std::uint64_t{1000000000}, std::uint64_t{1}, std::uint64_t{1000000000}})
    text += binary(v);
  text += "\n$EndNodes\n";
  writeFile(dir / "huge_binary.msh", text);
  double seconds = 0;
  std::string message = refusalOf(dir, "huge_binary.msh", seconds);
  expectContains(message, "huge_binary.msh");
  expectContains(message, "$Nodes claims 1000000000 nodes");
  expectContains(message, "binary MSH 4.1");
  EXPECT_LT(seconds, 1.0);
}

TEST(FeMshFile, FileWithoutMeshFormatIsRefused) {
  auto dir = tempDir("msh_counts");
  writeFile(dir / "not_a_mesh.msh", "this is not a mesh\n$Nodes\n12 banana\n");
  double seconds = 0;
  std::string message = refusalOf(dir, "not_a_mesh.msh", seconds);
  expectContains(message, "not_a_mesh.msh");
  expectContains(message, "$MeshFormat");
}

TEST(FeMshFile, UnreadableCountIsRefused) {
  auto dir = tempDir("msh_counts");
  writeFile(dir / "banana.msh", "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\nbanana\n$EndNodes\n");
  double seconds = 0;
  std::string message = refusalOf(dir, "banana.msh", seconds);
  expectContains(message, "banana.msh");
  expectContains(message, "$Nodes header 'banana' is not a count");
}

// The same box meshed by gmsh and written in every format fe_solver accepts.
TEST(FeMshFile, MeshesWrittenByGmshLoadInEveryFormat) {
  auto dir = tempDir("msh_formats");
  struct Format {
    const char* file;
    double version;
    int binary;
  };
  const Format formats[] = {{"box41.msh", 4.1, 0}, {"box41b.msh", 4.1, 1}, {"box22.msh", 2.2, 0}, {"box22b.msh", 2.2, 1}};
  gmsh::initialize(0, nullptr, false);
  gmsh::option::setNumber("General.Terminal", 0);
  gmsh::model::add("box");
  gmsh::model::occ::addBox(0, 0, 0, 2, 1, 1);
  gmsh::model::occ::synchronize();
  gmsh::model::setPhysicalName(3, gmsh::model::addPhysicalGroup(3, {1}), "body");
  gmsh::option::setNumber("Mesh.MeshSizeMax", 0.4);
  gmsh::model::mesh::generate(3);
  for (const Format& f : formats) {
    gmsh::option::setNumber("Mesh.MshFileVersion", f.version);
    gmsh::option::setNumber("Mesh.Binary", f.binary);
    gmsh::write((dir / f.file).string());
  }
  gmsh::finalize();
  size_t nodes = 0, elements = 0;
  for (const Format& f : formats) {
    SCOPED_TRACE(f.file);
    auto scene = sceneFrom(sceneFor(f.file));
    ElasticProblem problem(scene, dir, true);
    EXPECT_EQ(problem.mesh().type, ElementType::kTet4);
    EXPECT_NEAR(problem.mesh().totalVolume(), 2.0, 1e-12);
    if (nodes == 0) {
      nodes = problem.mesh().nodeCount();
      elements = problem.mesh().elementCount();
    }
    EXPECT_EQ(problem.mesh().nodeCount(), nodes);
    EXPECT_EQ(problem.mesh().elementCount(), elements);
  }
  EXPECT_GT(elements, 20u);
}

TEST(FeMshFile, InvertedElementIsNamedWithoutAssembling) {
  // One hexahedron [0,1]³ with its bottom and top faces swapped: the node
  // order of a mirrored element, det J < 0 everywhere.
  auto dir = tempDir("msh_inverted");
  std::ofstream msh(dir / "inverted.msh");
  msh << "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n8\n"
      << "1 0 0 1\n2 1 0 1\n3 1 1 1\n4 0 1 1\n5 0 0 0\n6 1 0 0\n7 1 1 0\n8 0 1 0\n$EndNodes\n"
      << "$Elements\n1\n1 5 2 1 1 1 2 3 4 5 6 7 8\n$EndElements\n";
  msh.close();
  double seconds = 0;
  std::string message = refusalOf(dir, "inverted.msh", seconds);
  expectContains(message, "inverted.msh");
  expectContains(message, "Q1 hexahedron 0 (centre (0.5, 0.5, 0.5))");
  expectContains(message, "inverted");
}
