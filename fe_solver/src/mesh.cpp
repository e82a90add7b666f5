#include "obm/fe/mesh.hpp"

#include <gmsh.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <cmath>
#include <iomanip>
#include <cstdlib>
#include <optional>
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

// [fe.mesh.grading]: tetrahedra of size `fine` inside a box, growing
// linearly to `coarse` over `distance` outside it (gmsh's Box size field), so
// that the far field costs a few elements where the overlap needs many.
struct Grading {
  std::array<double, 3> lo{}, hi{};
  double fine = 0, coarse = 0, distance = 0;
};

std::optional<Grading> readGrading(scene::Table& mesh_table) {
  std::optional<scene::Table> table = mesh_table.subtable("grading");
  if (!table) return std::nullopt;
  Grading g;
  const std::vector<double> lo = table->numbers("min", 3), hi = table->numbers("max", 3);
  for (int k = 0; k < 3; ++k) {
    g.lo[k] = lo[k];
    g.hi[k] = hi[k];
    if (!(hi[k] > lo[k])) table->fail("max", "every component must exceed min");
  }
  g.fine = table->positiveNumber("fine");
  g.coarse = table->positiveNumber("coarse");
  if (g.coarse < g.fine) table->fail("coarse", "must be at least fine (" + std::to_string(g.fine) + ")");
  g.distance = table->positiveNumber("distance");
  table->finish();
  return g;
}

void applyGrading(const Grading& g) {
  const int field = gmsh::model::mesh::field::add("Box");
  gmsh::model::mesh::field::setNumber(field, "VIn", g.fine);
  gmsh::model::mesh::field::setNumber(field, "VOut", g.coarse);
  const char* lo_names[3] = {"XMin", "YMin", "ZMin"};
  const char* hi_names[3] = {"XMax", "YMax", "ZMax"};
  for (int k = 0; k < 3; ++k) {
    gmsh::model::mesh::field::setNumber(field, lo_names[k], g.lo[k]);
    gmsh::model::mesh::field::setNumber(field, hi_names[k], g.hi[k]);
  }
  gmsh::model::mesh::field::setNumber(field, "Thickness", g.distance);
  gmsh::model::mesh::field::setAsBackgroundMesh(field);
  // The field alone decides: sizes from points, curvature or the boundary
  // would otherwise win where they are smaller.
  gmsh::option::setNumber("Mesh.MeshSizeExtendFromBoundary", 0);
  gmsh::option::setNumber("Mesh.MeshSizeFromPoints", 0);
  gmsh::option::setNumber("Mesh.MeshSizeFromCurvature", 0);
  gmsh::option::setNumber("Mesh.MeshSizeMax", g.coarse);
  gmsh::option::setNumber("Mesh.MeshSizeMin", g.fine);
}

// Meshes the model's volumes, of order 1 or 2 (gmsh places the new nodes on
// the geometry, so curved boundaries are followed; order-2 hexahedra are the
// complete 27-node ones).
void generateVolumeMesh(int order) {
  gmsh::model::mesh::generate(3);
  if (order == 2) {
    gmsh::option::setNumber("Mesh.SecondOrderIncomplete", 0);
    gmsh::model::mesh::setOrder(2);
  }
}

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
// the factor, measured in docs/fe_benchmark.md at 100k elements). A graded
// mesh counts its fine box at the fine size and the transition layer at the
// mean of both sizes, the rest at the coarse size.
void refuseHugeBoxMesh(const scene::Table& table, const std::vector<BoxSpec>& boxes,
                       const std::string& element, double size, const std::optional<Grading>& grading) {
  constexpr double kMaxElements = 5e6;
  auto overlapVolume = [](const BoxSpec& box, std::array<double, 3> lo, std::array<double, 3> hi) {
    double volume = 1;
    for (int k = 0; k < 3; ++k) volume *= std::max(0.0, std::min(box.hi[k], hi[k]) - std::max(box.lo[k], lo[k]));
    return volume;
  };
  double elements = 0;
  for (const BoxSpec& box : boxes) {
    if (grading) {
      const Grading& g = *grading;
      std::array<double, 3> outer_lo = g.lo, outer_hi = g.hi;
      for (int k = 0; k < 3; ++k) outer_lo[k] -= g.distance, outer_hi[k] += g.distance;
      const double all = overlapVolume(box, box.lo, box.hi), fine = overlapVolume(box, g.lo, g.hi);
      const double layer = overlapVolume(box, outer_lo, outer_hi) - fine, middle = 0.5 * (g.fine + g.coarse);
      elements += 6 * (fine / std::pow(g.fine, 3) + layer / std::pow(middle, 3) +
                       (all - fine - layer) / std::pow(g.coarse, 3));
      continue;
    }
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
    table.fail(grading ? "grading" : size > 0 ? "size" : "box", out.str());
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

// gmsh sizes its arrays from the counts in the $Nodes and $Elements headers
// before it reads the records, so a short file that claims 10⁹ nodes costs
// seconds and gigabytes before gmsh finds it truncated. Every record takes at
// least a few bytes, so a count that cannot fit in the file is refused here,
// by one pass over the file in fixed-size chunks.
struct MshFormat {
  std::string version;  // "4.1", "2.2"
  int major = 0;        // 2 or 4: the layouts checked
  bool binary = false;
  int size_bytes = 8;   // bytes of a size_t in a binary MSH 4 file
  bool swap = false;    // binary file of the other byte order
};

// The fewest bytes one record can take in a section (see the MSH format):
// ASCII "1\n0 0 0\n" or "1 0 0 0\n" per node, "1 1\n" per element; binary
// three doubles per node and two 4-byte integers per element; an entity
// block header "0 1 0 1\n" (20 bytes in binary).
constexpr std::uintmax_t kMinBlockBytes = 8;
std::uintmax_t minRecordBytes(const MshFormat& format, bool nodes) {
  if (format.binary) return nodes ? 24 : 8;
  return nodes ? 8 : 4;
}

std::string_view lineOf(std::string_view text, size_t& pos) {
  size_t end = text.find('\n', pos);
  std::string_view line = text.substr(pos, end == std::string_view::npos ? std::string_view::npos : end - pos);
  pos = end == std::string_view::npos ? text.size() : end + 1;
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  return line;
}

std::string printable(std::string_view text) {
  std::string out;
  for (char c : text.substr(0, 40)) out += std::isprint(static_cast<unsigned char>(c)) ? c : '?';
  return out + (text.size() > 40 ? "..." : "");
}

// Why the file cannot be a mesh whose counts gmsh may trust, if it cannot;
// `element_count` gets the count its $Elements header claims.
std::optional<std::string> mshCountProblem(const std::filesystem::path& path, std::uintmax_t& element_count) {
  std::error_code error;
  const std::uintmax_t file_size = std::filesystem::file_size(path, error);
  if (error) return "cannot read its size: " + error.message();
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::string("cannot be opened for reading");

  constexpr size_t kChunk = 1 << 20;
  std::string buffer(kChunk, '\0');
  in.read(buffer.data(), static_cast<std::streamsize>(kChunk));
  std::string_view head(buffer.data(), static_cast<size_t>(in.gcount()));

  MshFormat format;
  size_t pos = 0;
  if (lineOf(head, pos) != "$MeshFormat")
    return std::string("does not begin with $MeshFormat (not a gmsh MSH file)");
  const std::string_view format_line = lineOf(head, pos);
  {
    std::istringstream fields{std::string(format_line)};
    int file_type = -1;
    fields >> format.version >> file_type >> format.size_bytes;
    if (!fields || (file_type != 0 && file_type != 1))
      return "$MeshFormat line '" + printable(format_line) + "' is not 'version file-type data-size'";
    format.binary = file_type == 1;
    format.major = std::atoi(format.version.c_str());
  }
  if (format.major != 2 && format.major != 4)
    return "MSH version " + format.version + " is not supported (gmsh writes 4.1, or 2.2 with -format msh22)";
  if (format.binary) {
    if (format.size_bytes != 4 && format.size_bytes != 8)
      return "binary $MeshFormat has data-size " + std::to_string(format.size_bytes) + " (expected 8)";
    std::uint32_t one = 0;
    if (head.size() < pos + 4) return std::string("binary $MeshFormat is cut before its byte-order check");
    std::memcpy(&one, head.data() + pos, 4);
    if (one != 1 && one != 0x01000000u)
      return std::string("binary $MeshFormat lacks its byte-order check (the integer 1)");
    format.swap = one != 1;
  }

  // The first "$Nodes" and "$Elements" lines, each at the start of a line.
  struct Section {
    const char* marker;
    bool nodes;
    std::optional<std::uintmax_t> offset;  // of the byte after its line
  };
  std::array<Section, 2> sections = {{{"$Nodes", true, {}}, {"$Elements", false, {}}}};
  constexpr size_t kOverlap = 16;  // longer than "\n$Elements\r\n"
  std::uintmax_t chunk_start = 0;
  std::string_view chunk = head;
  for (;;) {
    for (Section& section : sections) {
      if (section.offset) continue;
      const std::string marker = "\n" + std::string(section.marker);
      for (size_t at = chunk.find(marker); at != std::string_view::npos; at = chunk.find(marker, at + 1)) {
        size_t after = at + marker.size();
        if (after < chunk.size() && chunk[after] == '\r') ++after;
        if (after < chunk.size() && chunk[after] == '\n') {
          section.offset = chunk_start + after + 1;
          break;
        }
      }
    }
    if ((sections[0].offset && sections[1].offset) || !in) break;
    // Keep the chunk's tail so that a marker across the boundary is found.
    const size_t keep = std::min(kOverlap, chunk.size());
    std::memmove(buffer.data(), chunk.data() + chunk.size() - keep, keep);
    chunk_start += chunk.size() - keep;
    in.read(buffer.data() + keep, static_cast<std::streamsize>(kChunk - keep));
    if (in.gcount() == 0) break;
    chunk = std::string_view(buffer.data(), keep + static_cast<size_t>(in.gcount()));
  }

  for (const Section& section : sections) {
    if (!section.offset) continue;
    std::ifstream header(path, std::ios::binary);
    header.seekg(static_cast<std::streamoff>(*section.offset));
    char bytes[128] = {};
    header.read(bytes, sizeof bytes);
    const std::string_view text(bytes, static_cast<size_t>(header.gcount()));
    // MSH 4: numEntityBlocks numRecords [minTag maxTag]; MSH 2: numRecords.
    std::vector<std::uintmax_t> values;
    const size_t wanted = format.major == 4 ? 2 : 1;
    if (format.major == 4 && format.binary) {
      for (size_t i = 0; i < wanted && (i + 1) * format.size_bytes <= text.size(); ++i) {
        unsigned char raw[8] = {};
        std::memcpy(raw, text.data() + i * format.size_bytes, format.size_bytes);
        if (format.swap) std::reverse(raw, raw + format.size_bytes);
        std::uintmax_t value = 0;
        if (format.size_bytes == 8) {
          std::uint64_t v;
          std::memcpy(&v, raw, 8);
          value = v;
        } else {
          std::uint32_t v;
          std::memcpy(&v, raw, 4);
          value = v;
        }
        values.push_back(value);
      }
    } else {
      size_t line_pos = 0;
      const std::string_view line = lineOf(text, line_pos);
      const char* p = line.data();
      const char* end = line.data() + line.size();
      while (values.size() < wanted) {
        while (p < end && (*p == ' ' || *p == '\t')) ++p;
        std::uintmax_t value = 0;
        auto [next, status] = std::from_chars(p, end, value);
        if (status != std::errc() || next == p) break;
        values.push_back(value);
        p = next;
      }
      if (values.size() < wanted)
        return "the " + std::string(section.marker) + " header '" + printable(line) + "' is not " +
               (wanted == 2 ? "'numEntityBlocks count ...'" : "a count");
    }
    if (values.size() < wanted) return "the file ends inside the " + std::string(section.marker) + " header";
    const std::uintmax_t count = values.back();
    if (!section.nodes) element_count = count;
    const std::uintmax_t per_record = minRecordBytes(format, section.nodes);
    const char* what = section.nodes ? "nodes" : "elements";
    std::ostringstream out;
    if (count > file_size / per_record) {
      out << section.marker << " claims " << count << " " << what << " (at least " << per_record
          << " bytes each in " << (format.binary ? "binary" : "ASCII") << " MSH " << format.version
          << ") but the file has only " << file_size << " bytes: it is corrupt or truncated";
      return out.str();
    }
    if (format.major == 4 && values[0] > file_size / kMinBlockBytes) {
      out << section.marker << " claims " << values[0] << " entity blocks (at least " << kMinBlockBytes
          << " bytes each) but the file has only " << file_size << " bytes: it is corrupt or truncated";
      return out.str();
    }
  }
  return std::nullopt;
}

// gmsh 4.8 keeps one element type per entity: the elements of another type
// in the same entity of a .msh (hand-made or merged files) are silently left
// out of its lists, and getElementsByType writes past its arrays. Such a file
// has more elements than gmsh lists: refused, naming the types it mixes.
void refuseDroppedElements(const std::string& source, std::uintmax_t file_element_count) {
  std::vector<int> types;
  std::vector<std::vector<size_t>> tags, nodes;
  gmsh::model::mesh::getElements(types, tags, nodes);
  std::uintmax_t listed = 0;
  for (const auto& t : tags) listed += t.size();
  if (listed >= file_element_count) return;
  std::ostringstream out;
  out << source << ": gmsh lists " << listed << " of the file's " << file_element_count
      << " elements: an entity mixes element types or orders (for instance P1 tetrahedron and P2 tetrahedron "
         "elements in one volume); one element type (and order) per mesh: one of "
      << supportedElementList();
  throw ConfigError(out.str());
}

// Copies the gmsh mesh of all volumes into `mesh` (node tags → 0-based indices).
void extractMesh(Mesh& mesh, const std::string& source) {
  // Element lists by entity and type (getElements): getElementsByType writes
  // past its arrays when an entity mixes types (refuseDroppedElements).
  gmsh::vectorpair volumes;
  gmsh::model::getEntities(volumes, 3);
  std::vector<int> types;
  std::map<int, std::pair<std::vector<size_t>, std::vector<size_t>>> elements_of_volume;  // tags, nodes
  for (auto [dim, tag] : volumes) {
    std::vector<int> entity_types;
    std::vector<std::vector<size_t>> element_tags, element_nodes;
    gmsh::model::mesh::getElements(entity_types, element_tags, element_nodes, dim, tag);
    for (size_t i = 0; i < entity_types.size(); ++i) {
      if (std::find(types.begin(), types.end(), entity_types[i]) == types.end()) types.push_back(entity_types[i]);
      elements_of_volume[tag] = {std::move(element_tags[i]), std::move(element_nodes[i])};
    }
  }
  if (types.empty()) throw ConfigError(source + ": the mesh has no volume elements");
  if (types.size() > 1) {
    std::string found;
    for (int t : types) {
      std::optional<ElementType> known = elementTypeFromGmsh(t);
      found += (found.empty() ? "" : " and ") +
               (known ? std::string(elementInfo(*known).name) : "gmsh type " + std::to_string(t));
    }
    throw ConfigError(source + ": the mesh mixes " + found +
                      " elements; one element type (and order) per mesh: one of " + supportedElementList());
  }
  std::optional<ElementType> type = elementTypeFromGmsh(types[0]);
  if (!type)
    throw ConfigError(source + ": gmsh element type " + std::to_string(types[0]) +
                      " is not supported (supported: " + supportedElementList() + ")");
  mesh.type = *type;
  std::vector<size_t> node_tags;
  std::vector<double> coords, parametric;
  gmsh::model::mesh::getNodes(node_tags, coords, parametric, -1, -1, false, false);
  std::unordered_map<size_t, int> index;
  // Only nodes used by volume elements become FE nodes (geometry points and
  // isolated nodes would be rigid, unconstrained dofs).
  std::unordered_map<size_t, std::array<double, 3>> position;
  for (size_t i = 0; i < node_tags.size(); ++i)
    position[node_tags[i]] = {coords[3 * i], coords[3 * i + 1], coords[3 * i + 2]};
  for (auto [dim, tag] : volumes) {
    const auto found = elements_of_volume.find(tag);
    if (found == elements_of_volume.end()) continue;
    const auto& [element_tags, element_nodes] = found->second;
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

// Every element's Jacobian determinant must be positive at the points of its
// stiffness rule, or assembly would fail on it (gmsh orders nodes so; a
// hand-written or corrupt .msh may not). Checked with the mesh, so that
// `check` names the element before anything is assembled.
void refuseInvertedElements(const Mesh& mesh, const std::string& source) {
  withElement(mesh.type, [&](auto traits) {
    using E = decltype(traits);
    const ShapeRule<E> rule(E::kStiffnessOrder);
    for (size_t e = 0; e < mesh.elementCount(); ++e) {
      const Coordinates<E> X = mesh.coordinates<E>(e);
      for (size_t q = 0; q < rule.size(); ++q) {
        const double det = (X * rule.gradients[q]).determinant();
        if (det > 0) continue;
        const Eigen::Vector3d c = X * E::shapeValues(E::referenceCentroid());
        std::ostringstream out;
        out << source << ": " << E::kName << " " << e << " (centre (" << c(0) << ", " << c(1) << ", "
            << c(2) << ")) has Jacobian determinant " << det
            << " at a quadrature point: it is inverted (node order) or degenerate";
        throw ConfigError(out.str());
      }
    }
  });
}

}  // namespace

double Mesh::totalVolume() const {
  return withElement(type, [&](auto element) {
    using E = decltype(element);
    const ShapeRule<E> rule(E::kStiffnessOrder);
    double total = 0;
    for (size_t e = 0; e < elementCount(); ++e) total += elementVolume<E>(coordinates<E>(e), rule);
    return total;
  });
}

std::vector<double> Mesh::lumpedVolumes() const {
  return withElement(type, [&](auto traits) {
    using E = decltype(traits);
    const ShapeRule<E> rule(E::kStiffnessOrder);
    std::vector<double> volume(nodeCount(), 0.0);
    for (size_t e = 0; e < elementCount(); ++e) {
      const double share = elementVolume<E>(coordinates<E>(e), rule) / E::kNodes;
      for (int a = 0; a < E::kNodes; ++a) volume[element(e)[a]] += share;
    }
    return volume;
  });
}

void findBoundaryFaces(Mesh& mesh) {
  withElement(mesh.type, [&](auto element) {
    using E = decltype(element);
    constexpr int kFaceNodes = E::Face::kNodes;
    // Every element face once, keyed by its sorted global nodes: a face met
    // once bounds the mesh. Sorting by key gives a reproducible face order.
    struct Entry {
      std::array<int, kFaceNodes> key;
      int element, face;
    };
    std::vector<Entry> entries;
    entries.reserve(mesh.elementCount() * E::kFaces.size());
    for (size_t e = 0; e < mesh.elementCount(); ++e)
      for (size_t f = 0; f < E::kFaces.size(); ++f) {
        Entry entry{{}, static_cast<int>(e), static_cast<int>(f)};
        for (int a = 0; a < kFaceNodes; ++a) entry.key[a] = mesh.element(e)[E::kFaces[f][a]];
        std::sort(entry.key.begin(), entry.key.end());
        entries.push_back(entry);
      }
    std::sort(entries.begin(), entries.end(), [](const Entry& a, const Entry& b) {
      return a.key != b.key ? a.key < b.key : a.element != b.element ? a.element < b.element : a.face < b.face;
    });
    mesh.boundary_faces.clear();
    for (size_t i = 0; i < entries.size();) {
      size_t j = i + 1;
      while (j < entries.size() && entries[j].key == entries[i].key) ++j;
      if (j == i + 1) {
        BoundaryFace face;
        face.element = entries[i].element;
        for (int a : E::kFaces[entries[i].face]) face.nodes.push_back(mesh.element(face.element)[a]);
        mesh.boundary_faces.push_back(std::move(face));
      }
      i = j;
    }
  });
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
  const double order_value = table.number("order", 1);
  if (order_value != 1 && order_value != 2)
    table.fail("order", "the element order is 1 (P1 tetrahedra, Q1 hexahedra) or 2 (P2, Q2)");
  const int order = static_cast<int>(order_value);
  const std::optional<Grading> grading = readGrading(table);
  if (!box_tables.empty()) {
    element = table.choice("element", {"tet", "hex"}, "tet");
    if (grading && element == "hex")
      table.fail("grading", "grades tetrahedra only; the box hexahedra are structured (use divisions)");
    bool needs_size = element == "tet" && !grading;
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
      } else if (!grading) {
        needs_size = true;
      }
      t.finish();
      boxes.push_back(box);
    }
    if (grading && table.has("size"))
      table.fail("size", "give either size or [" + where + ".grading], whose fine and coarse sizes replace it");
    size = needs_size ? table.positiveNumber("size") : table.number("size", 0.0);
    refuseHugeBoxMesh(table, boxes, element, size, grading);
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
      std::uintmax_t file_element_count = 0;
      if (ext != ".geo" && ext != ".msh")
        table.fail("file", "expected a .geo or .msh file, found '" + path.string() + "'");
      if (ext == ".msh")
        if (std::optional<std::string> problem = mshCountProblem(path, file_element_count))
          table.fail("file", "'" + path.string() + "': " + *problem);
      for (const auto& [name, value] : parameters) gmsh::onelab::setNumber("Parameters/" + name, {value});
      gmsh::open(path.string());
      if (ext == ".msh") refuseDroppedElements(path.string(), file_element_count);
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
        if (grading) applyGrading(*grading);
        generateVolumeMesh(order);
      } else {
        const char* key = size > 0 ? "size" : grading ? "grading" : table.has("order") ? "order" : nullptr;
        if (key)
          table.fail(key, "'" + path.string() + "' already holds a mesh; " + key +
                              " applies only to geometry (.geo) files and boxes");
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
      } else if (grading) {
        applyGrading(*grading);
      } else {
        gmsh::option::setNumber("Mesh.MeshSizeMax", size);
        gmsh::option::setNumber("Mesh.MeshSizeMin", 0.5 * size);
      }
      generateVolumeMesh(order);
    }
    extractMesh(mesh, source);
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw ConfigError(table.location(table.has("file") ? "file" : "box") + ": gmsh failed on " + source + ": " + e.what());
  } catch (...) {
    throw ConfigError(table.location(table.has("file") ? "file" : "box") + ": gmsh failed on " + source + ": " +
                      lastGmshError());
  }
  if (mesh.elementCount() == 0) throw ConfigError(where + ": " + source + " produced no elements");
  refuseInvertedElements(mesh, source);
  findBoundaryFaces(mesh);
  return mesh;
}

Eigen::MatrixXd elementCoordinates(const Mesh& mesh, size_t e) {
  return withElement(mesh.type, [&](auto element) -> Eigen::MatrixXd {
    return mesh.coordinates<decltype(element)>(e);
  });
}

double elementVolume(const Mesh& mesh, size_t e) {
  return withElement(mesh.type, [&](auto element) {
    using E = decltype(element);
    static const ShapeRule<E> rule(E::kStiffnessOrder);
    return elementVolume<E>(mesh.coordinates<E>(e), rule);
  });
}

Vector6 centroidStrain(const Mesh& mesh, size_t e, const Eigen::VectorXd& u) {
  return withElement(mesh.type, [&](auto element) {
    using E = decltype(element);
    return elementStrain<E>(mesh.coordinates<E>(e), mesh.displacements<E>(e, u), E::referenceCentroid());
  });
}

}  // namespace obm::fe
