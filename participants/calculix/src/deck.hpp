#pragma once
// CalculiX input decks from fe_core's mesh: *NODE, *ELEMENT (C3D4, C3D8,
// C3D10 in CalculiX's node order), *MATERIAL/*ELASTIC, *SOLID SECTION, and
// one linear *STATIC *STEP per right-hand side with its prescribed
// displacements (*BOUNDARY) and nodal loads (*CLOAD). CalculiX numbers nodes
// and elements from 1: mesh node a is CalculiX node a + 1, element e is e + 1.
#include <array>
#include <iosfwd>
#include <string>
#include <utility>
#include <vector>

#include "obm/fe/mesh.hpp"
#include "obm/material.hpp"

namespace obm::calculix {

// CalculiX's element for one of fe_core's, with its node order:
// ccx_to_mesh[k] is the fe_core local node that is CalculiX's node k + 1.
struct CcxElement {
  std::string type;  // "C3D8"
  std::vector<int> ccx_to_mesh;
};

// A ConfigError for an element CalculiX has not here (the 27-node hexahedron:
// CalculiX's C3D20 is the 20-node serendipity element, another mesh).
CcxElement ccxElementFor(fe::ElementType type);

// A dof is 3 × node + component (fe_core's layout).
struct DofValue {
  int dof;
  double value;
};

// One linear static step: every dof held in it, with its value, and the
// nodal loads. Nothing carries over from the step before (OP=NEW).
struct Step {
  std::vector<DofValue> held;
  std::vector<DofValue> loads;
};

// What each step prints to the .dat file (7 significant digits).
enum class Printed {
  kDisplacements,  // U of every node (node set NALL)
  kNodalForces,    // RF of every node: K u (reaction plus load at a held node)
  kControlForces,  // RF of the nodes of Γ_c (node set NCONTROL)
};

struct DeckModel {
  const fe::Mesh* mesh = nullptr;
  Material material;
  std::vector<int> control_nodes;  // mesh nodes of Γ_c
};

void writeDeck(std::ostream& out, const DeckModel& model, const std::vector<Step>& steps, Printed printed,
               const std::string& title);

// The names of the node sets the decks define.
inline constexpr const char* kAllNodes = "NALL";
inline constexpr const char* kControlNodes = "NCONTROL";

}  // namespace obm::calculix
