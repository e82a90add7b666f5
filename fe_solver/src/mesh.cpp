#include "obm/fe/mesh.hpp"

#include <gmsh.h>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <cstdlib>
#include <sstream>
#include <unordered_map>

#include "obm/errors.hpp"
#include "obm/fe/element.hpp"

namespace obm::fe {
namespace {

// gmsh keeps global state: one session per mesh build, always finalized,
// even when meshing throws.
class GmshSession {
 public:
  GmshSession() {
    gmsh::initialize(0, nullptr, false);
    gmsh::option::setNumber("General.Terminal", 0);
    gmsh::option::setNumber("General.NumThreads", 1);  // reproducible meshes
    gmsh::logger::start();
    gmsh::model::add("fe_solver");
  }
  ~GmshSession() { gmsh::finalize(); }
  GmshSession(const GmshSession&) = delete;
  GmshSession& operator=(const GmshSession&) = delete;
};

// gmsh reports errors through its logger; the exception text alone is often
// empty, so collect the logged errors while the session is alive.
std::string lastGmshError() {
  std::string message;
  try {
    std::vector<std::string> lines;
    gmsh::logger::get(lines);
    for (const std::string& line : lines)
      if (line.rfind("Error", 0) == 0) message += (message.empty() ? "" : "; ") + line;
    if (message.empty()) gmsh::logger::getLastError(message);
  } catch (...) {
  }
  return message.empty() ? "unknown gmsh error" : message;
}

struct BoxSpec {
  std::array<double, 3> lo{}, hi{};
  std::array<int, 3> divisions{0, 0, 0};  // 0: from the target size
};

std::array<int, 3> readDivisions(scene::Table& table, std::string_view key) {
  std::vector<double> d = table.numbers(key, 3);
  std::array<int, 3> out{};
  for (int k = 0; k < 3; ++k) {
    if (!(d[k] >= 1) || d[k] != std::floor(d[k]))
      table.fail(key, "divisions must be positive integers");
    out[k] = static_cast<int>(d[k]);
  }
  return out;
}

// Refuses, before gmsh allocates anything, a box mesh whose element count
// would exhaust memory (about 2 KiB per element through meshing, assembly and
// the factor, measured in docs/fe_benchmark.md at 100k elements).
void refuseHugeBoxMesh(const scene::Table& table, const std::vector<BoxSpec>& boxes,
                       const std::string& element, double size) {
  constexpr double kMaxElements = 5e6;
  double elements = 0;
  for (const BoxSpec& box : boxes) {
    double cells = 1;
    for (int k = 0; k < 3; ++k)
      cells *= box.divisions[k] > 0 ? box.divisions[k] : std::ceil((box.hi[k] - box.lo[k]) / size);
    elements += element == "tet" ? 6 * cells : cells;  // about 6 tetrahedra per cube of side size
  }
  if (elements > kMaxElements) {
    std::ostringstream out;
    out << "about " << std::scientific << std::setprecision(2) << elements << " " << element
        << " elements would be generated (limit " << kMaxElements
        << "): increase the size or reduce the divisions";
    table.fail(size > 0 ? "size" : "box", out.str());
  }
}

// Structured hexahedra: every curve transfinite, every surface recombined.
// Requires box-shaped volumes (boxes disjoint or meeting face to face).
void setStructuredHex(const std::vector<BoxSpec>& boxes, double size) {
  gmsh::vectorpair curves, surfaces, volumes;
  gmsh::model::getEntities(curves, 1);
  gmsh::model::getEntities(surfaces, 2);
  gmsh::model::getEntities(volumes, 3);
  for (auto [dim, tag] : curves) {
    double b[6];
    gmsh::model::getBoundingBox(dim, tag, b[0], b[1], b[2], b[3], b[4], b[5]);
    int axis = 0;
    for (int k = 1; k < 3; ++k)
      if (b[3 + k] - b[k] > b[3 + axis] - b[axis]) axis = k;
    // The length from the curve's end points: OCC pads bounding boxes by an
    // absolute ~1e-7, which would make the division count depend on the units.
    double length = b[3 + axis] - b[axis];
    gmsh::vectorpair ends;
    gmsh::model::getBoundary({{dim, tag}}, ends, false, false, false);
    if (ends.size() == 2) {
      std::vector<double> p0, p1;
      gmsh::model::getValue(0, std::abs(ends[0].second), {}, p0);
      gmsh::model::getValue(0, std::abs(ends[1].second), {}, p1);
      length = std::abs(p1[axis] - p0[axis]);
    }
    int n = 0;
    for (const BoxSpec& box : boxes) {
      bool inside = true;
      for (int k = 0; k < 3; ++k) {
        double mid = 0.5 * (b[k] + b[3 + k]);
        double tol = 1e-9 * (box.hi[k] - box.lo[k]);
        inside = inside && mid >= box.lo[k] - tol && mid <= box.hi[k] + tol;
      }
      if (inside && box.divisions[axis] > 0) n = std::max(n, box.divisions[axis]);
    }
    // A relative margin, so that L / size = 32 (up to round-off) gives 32.
    if (n == 0) n = std::max(1, static_cast<int>(std::ceil(length / size * (1 - 1e-9))));
    gmsh::model::mesh::setTransfiniteCurve(tag, n + 1);
  }
  for (auto [dim, tag] : surfaces) {
    gmsh::model::mesh::setTransfiniteSurface(tag);
    gmsh::model::mesh::setRecombine(dim, tag);
  }
  for (auto [dim, tag] : volumes) gmsh::model::mesh::setTransfiniteVolume(tag);
}

// Copies the gmsh mesh of all volumes into `mesh` (node tags → 0-based indices).
void extractMesh(Mesh& mesh, const std::string& source) {
  std::vector<int> types;
  gmsh::model::mesh::getElementTypes(types, 3);
  if (types.empty()) throw ConfigError(source + ": the mesh has no volume elements");
  if (types.size() > 1)
    throw ConfigError(source + ": mixed volume element types; use only tetrahedra or only hexahedra");
  if (types[0] == 4) {
    mesh.type = ElementType::kTet4;
  } else if (types[0] == 5) {
    mesh.type = ElementType::kHex8;
  } else {
    throw ConfigError(source + ": gmsh element type " + std::to_string(types[0]) +
                      " is not supported (only first-order tetrahedra and hexahedra)");
  }
  std::vector<size_t> node_tags;
  std::vector<double> coords, parametric;
  gmsh::model::mesh::getNodes(node_tags, coords, parametric, -1, -1, false, false);
  std::unordered_map<size_t, int> index;
  // Only nodes used by volume elements become FE nodes (geometry points and
  // isolated nodes would be rigid, unconstrained dofs).
  gmsh::vectorpair volumes;
  gmsh::model::getEntities(volumes, 3);
  std::unordered_map<size_t, std::array<double, 3>> position;
  for (size_t i = 0; i < node_tags.size(); ++i)
    position[node_tags[i]] = {coords[3 * i], coords[3 * i + 1], coords[3 * i + 2]};
  for (auto [dim, tag] : volumes) {
    std::vector<size_t> element_tags, element_nodes;
    gmsh::model::mesh::getElementsByType(types[0], element_tags, element_nodes, tag);
    for (size_t t : element_nodes) {
      auto [it, inserted] = index.emplace(t, static_cast<int>(mesh.nodes.size()));
      if (inserted) mesh.nodes.push_back(position.at(t));
      mesh.connectivity.push_back(it->second);
    }
    mesh.cell_region.insert(mesh.cell_region.end(), element_tags.size(), tag);
  }
  gmsh::vectorpair groups;
  gmsh::model::getPhysicalGroups(groups);
  for (auto [dim, tag] : groups) {
    std::string name;
    gmsh::model::getPhysicalName(dim, tag, name);
    if (name.empty()) name = std::to_string(dim) + ":" + std::to_string(tag);
    std::vector<size_t> group_nodes;
    std::vector<double> group_coords;
    gmsh::model::mesh::getNodesForPhysicalGroup(dim, tag, group_nodes, group_coords);
    std::vector<int>& list = mesh.groups[name];
    for (size_t t : group_nodes)
      if (auto it = index.find(t); it != index.end()) list.push_back(it->second);
    std::sort(list.begin(), list.end());
    list.erase(std::unique(list.begin(), list.end()), list.end());
  }
}

}  // namespace

double Mesh::totalVolume() const {
  double total = 0;
  for (size_t e = 0; e < elementCount(); ++e) total += elementVolume(*this, e);
  return total;
}

std::vector<double> Mesh::lumpedVolumes() const {
  std::vector<double> volume(nodeCount(), 0.0);
  const int n = nodesPerElement(type);
  for (size_t e = 0; e < elementCount(); ++e) {
    double share = elementVolume(*this, e) / n;
    for (int a = 0; a < n; ++a) volume[element(e)[a]] += share;
  }
  return volume;
}

void findBoundaryFaces(Mesh& mesh) {
  static const std::vector<std::vector<int>> tet_faces = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  static const std::vector<std::vector<int>> hex_faces = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4},
                                                          {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};
  const auto& faces = mesh.type == ElementType::kTet4 ? tet_faces : hex_faces;
  std::map<std::vector<int>, std::pair<int, BoundaryFace>> seen;
  for (size_t e = 0; e < mesh.elementCount(); ++e) {
    for (const auto& local : faces) {
      BoundaryFace face;
      face.element = static_cast<int>(e);
      for (int a : local) face.nodes.push_back(mesh.element(e)[a]);
      std::vector<int> key = face.nodes;
      std::sort(key.begin(), key.end());
      auto [it, inserted] = seen.emplace(key, std::make_pair(0, face));
      it->second.first++;
    }
  }
  mesh.boundary_faces.clear();
  for (auto& [key, entry] : seen)
    if (entry.first == 1) mesh.boundary_faces.push_back(entry.second);
}

Mesh readMesh(scene::Table& table, const std::filesystem::path& scene_dir) {
  const std::string where = table.path();
  std::string file = table.text("file", "");
  std::vector<scene::Table> box_tables = table.tables("box");
  if (file.empty() == box_tables.empty())
    table.fail("", "give either file = \"...\" (.geo or .msh) or one or more [[" + where +
                       ".box]] tables");
  std::string element = "tet";
  double size = 0;
  std::vector<BoxSpec> boxes;
  if (!box_tables.empty()) {
    element = table.choice("element", {"tet", "hex"}, "tet");
    bool needs_size = element == "tet";
    for (scene::Table& t : box_tables) {
      BoxSpec box;
      std::vector<double> lo = t.numbers("min", 3), hi = t.numbers("max", 3);
      for (int k = 0; k < 3; ++k) {
        box.lo[k] = lo[k];
        box.hi[k] = hi[k];
        if (!(hi[k] > lo[k])) t.fail("max", "every component must exceed min");
      }
      if (t.has("divisions")) {
        if (element == "tet") t.fail("divisions", "only for element = \"hex\"; use " + where + ".size");
        box.divisions = readDivisions(t, "divisions");
      } else {
        needs_size = true;
      }
      t.finish();
      boxes.push_back(box);
    }
    size = needs_size ? table.positiveNumber("size") : table.number("size", 0.0);
    refuseHugeBoxMesh(table, boxes, element, size);
  } else {
    size = table.number("size", 0.0);  // optional: Mesh.MeshSizeMax for a .geo
  }
  // "name = value" pairs for the DefineConstant[] of a .geo (ONELAB
  // parameters "Parameters/name"), like gmsh -setnumber.
  std::vector<std::pair<std::string, double>> parameters;
  if (table.has("parameters")) {
    if (file.empty()) table.fail("parameters", "only for a .geo file");
    for (const std::string& item : table.texts("parameters")) {
      size_t eq = item.find('=');
      std::string name = item.substr(0, eq);
      name.erase(0, name.find_first_not_of(" \t"));
      name.erase(name.find_last_not_of(" \t") + 1);
      char* end = nullptr;
      double value = eq == std::string::npos ? 0 : std::strtod(item.c_str() + eq + 1, &end);
      if (eq == std::string::npos || name.empty() || end == item.c_str() + eq + 1 ||
          item.find_first_not_of(" \t", end - item.c_str()) != std::string::npos)
        table.fail("parameters", "'" + item + "' is not of the form \"name = number\"");
      parameters.emplace_back(name, value);
    }
  }
  table.finish();

  Mesh mesh;
  std::string source;
  GmshSession session;
  try {
    if (!file.empty()) {
      std::filesystem::path path = file;
      if (path.is_relative()) path = scene_dir / path;
      source = path.string();
      if (!std::filesystem::exists(path))
        table.fail("file", "mesh file '" + path.string() + "' does not exist");
      std::string ext = path.extension().string();
      if (ext != ".geo" && ext != ".msh")
        table.fail("file", "expected a .geo or .msh file, found '" + path.string() + "'");
      for (const auto& [name, value] : parameters) gmsh::onelab::setNumber("Parameters/" + name, {value});
      gmsh::open(path.string());
      if (!parameters.empty() && ext != ".geo")
        table.fail("parameters", "only for a .geo file, not '" + path.string() + "'");
      std::vector<int> types;
      gmsh::model::mesh::getElementTypes(types, 3);
      if (types.empty()) {
        // After open(): a .geo sets its own sizes, the scene's size wins.
        if (size > 0) {
          gmsh::option::setNumber("Mesh.MeshSizeMax", size);
          gmsh::option::setNumber("Mesh.MeshSizeMin", 0.25 * size);
        }
        gmsh::model::mesh::generate(3);
      } else if (size > 0) {
        table.fail("size", "'" + path.string() + "' already holds a mesh; size applies only to geometry (.geo) files");
      }
    } else {
      source = where + ".box";
      gmsh::vectorpair volumes;
      for (const BoxSpec& b : boxes)
        volumes.push_back({3, gmsh::model::occ::addBox(b.lo[0], b.lo[1], b.lo[2], b.hi[0] - b.lo[0],
                                                       b.hi[1] - b.lo[1], b.hi[2] - b.lo[2])});
      if (volumes.size() > 1) {
        gmsh::vectorpair out;
        std::vector<gmsh::vectorpair> out_map;
        gmsh::vectorpair tools(volumes.begin() + 1, volumes.end());
        gmsh::model::occ::fragment({volumes[0]}, tools, out, out_map);
      }
      gmsh::model::occ::synchronize();
      if (element == "hex") {
        setStructuredHex(boxes, size);
      } else {
        gmsh::option::setNumber("Mesh.MeshSizeMax", size);
        gmsh::option::setNumber("Mesh.MeshSizeMin", 0.5 * size);
      }
      gmsh::model::mesh::generate(3);
    }
    extractMesh(mesh, source);
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw ConfigError(where + ": gmsh failed on " + source + ": " + e.what());
  } catch (...) {
    throw ConfigError(where + ": gmsh failed on " + source + ": " + lastGmshError());
  }
  if (mesh.elementCount() == 0) throw ConfigError(where + ": " + source + " produced no elements");
  findBoundaryFaces(mesh);
  return mesh;
}

}  // namespace obm::fe
