#include "deck.hpp"

#include <cstdio>
#include <cstring>
#include <ostream>

#include "obm/errors.hpp"

namespace obm::calculix {
namespace {

// CalculiX's C3D10 (Abaqus's order): the vertices, then the midpoints of the
// edges 1-2, 2-3, 3-1, 1-4, 2-4, 3-4 (0-based below). fe_core's Tet10 lists
// its edges in gmsh's order (Tet10::kEdges); the two are matched edge by edge.
constexpr int kC3D10Edges[6][2] = {{0, 1}, {1, 2}, {2, 0}, {0, 3}, {1, 3}, {2, 3}};

std::vector<int> tet10Order() {
  std::vector<int> order = {0, 1, 2, 3};
  for (const auto& edge : kC3D10Edges) {
    int found = -1;
    for (int k = 0; k < 6; ++k) {
      const int a = fe::Tet10::kEdges[k][0], b = fe::Tet10::kEdges[k][1];
      if ((a == edge[0] && b == edge[1]) || (a == edge[1] && b == edge[0])) found = 4 + k;
    }
    order.push_back(found);
  }
  return order;
}

// CalculiX reads a number from at most 20 characters: 14 significant digits
// fit ("-6.6754264805429E-05"), 13 when the exponent has three digits. ccx
// prints 7, so this loses nothing of what it returns.
struct Number {
  double value;
};
std::ostream& operator<<(std::ostream& out, Number n) {
  char text[32];
  for (int digits = 13; digits >= 6; --digits) {
    std::snprintf(text, sizeof text, "%.*E", digits, n.value);
    if (std::strlen(text) <= 20) break;
  }
  return out << text;
}

void writeIdList(std::ostream& out, const std::vector<int>& nodes) {
  // At most 16 entries per data line.
  for (size_t i = 0; i < nodes.size(); ++i)
    out << nodes[i] + 1 << ((i + 1) % 16 == 0 || i + 1 == nodes.size() ? "\n" : ", ");
}

}  // namespace

CcxElement ccxElementFor(fe::ElementType type) {
  switch (type) {
    case fe::ElementType::kTet4:
      return {"C3D4", {0, 1, 2, 3}};  // the same vertex order
    case fe::ElementType::kHex8:
      return {"C3D8", {0, 1, 2, 3, 4, 5, 6, 7}};  // the same corners, full 2×2×2 integration like Q1
    case fe::ElementType::kTet10:
      return {"C3D10", tet10Order()};
    case fe::ElementType::kHex27:
      break;
  }
  throw ConfigError(std::string("the mesh has ") + fe::elementName(type) +
                    " elements (27 nodes); CalculiX has no such element: its C3D20 is the 20-node serendipity "
                    "hexahedron, which needs a 20-node mesh of its own. Use [fe.mesh] order = 1 with hexahedra, "
                    "or tetrahedra of order 1 or 2");
}

void writeDeck(std::ostream& out, const DeckModel& model, const std::vector<Step>& steps, Printed printed,
               const std::string& title) {
  const fe::Mesh& mesh = *model.mesh;
  const CcxElement element = ccxElementFor(mesh.type);
  out << "** " << title << "\n** mesh node a is node a + 1, element e is element e + 1\n";
  out << "*NODE, NSET=" << kAllNodes << "\n";
  for (size_t a = 0; a < mesh.nodeCount(); ++a)
    out << a + 1 << ", " << Number{mesh.nodes[a][0]} << ", " << Number{mesh.nodes[a][1]} << ", "
        << Number{mesh.nodes[a][2]} << "\n";
  out << "*ELEMENT, TYPE=" << element.type << ", ELSET=EALL\n";
  for (size_t e = 0; e < mesh.elementCount(); ++e) {
    const int* nodes = mesh.element(e);
    out << e + 1;
    for (int mesh_local : element.ccx_to_mesh) out << ", " << nodes[mesh_local] + 1;
    out << "\n";
  }
  if (!model.control_nodes.empty()) {
    out << "*NSET, NSET=" << kControlNodes << "\n";
    writeIdList(out, model.control_nodes);
  }
  out << "*MATERIAL, NAME=MATERIAL\n*ELASTIC\n"
      << Number{model.material.youngs_modulus} << ", " << Number{model.material.poisson_ratio} << "\n";
  out << "*SOLID SECTION, ELSET=EALL, MATERIAL=MATERIAL\n";
  for (size_t s = 0; s < steps.size(); ++s) {
    out << "** right-hand side " << s + 1 << " of " << steps.size() << "\n*STEP\n*STATIC\n";
    out << "*BOUNDARY, OP=NEW\n";
    for (const DofValue& d : steps[s].held)
      out << d.dof / 3 + 1 << ", " << d.dof % 3 + 1 << ", " << d.dof % 3 + 1 << ", " << Number{d.value} << "\n";
    out << "*CLOAD, OP=NEW\n";
    for (const DofValue& d : steps[s].loads) out << d.dof / 3 + 1 << ", " << d.dof % 3 + 1 << ", " << Number{d.value} << "\n";
    if (printed == Printed::kDisplacements)
      out << "*NODE PRINT, NSET=" << kAllNodes << "\nU\n";
    else if (printed == Printed::kNodalForces)
      out << "*NODE PRINT, NSET=" << kAllNodes << "\nRF\n";
    else if (!model.control_nodes.empty())
      out << "*NODE PRINT, NSET=" << kControlNodes << "\nRF\n";
    out << "*END STEP\n";
  }
}

}  // namespace obm::calculix
