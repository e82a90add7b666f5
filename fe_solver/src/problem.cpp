#include "obm/fe/problem.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdlib>
#include <numeric>
#include <sstream>

#include "obm/errors.hpp"
#include "obm/fe/element.hpp"
#include "obm/fe/region.hpp"
#include "obm/log.hpp"

namespace obm::fe {
namespace {

int componentIndex(scene::Table& table, const std::string& name) {
  if (name == "x") return 0;
  if (name == "y") return 1;
  if (name == "z") return 2;
  table.fail("components", "'" + name + "' is not one of x, y, z");
}

// Every expression of [fe] compiled before the mesh is built (gmsh may take
// minutes): a typo is refused at once, with its line. The readers compile
// them again where they read them, after the mesh.
void checkExpressionsBeforeMeshing(const scene::Table& fe, const ExpressionConstants& constants) {
  fe.checkExpressions("body_force", constants);
  // A selector is a condition string or a table with a condition (obm/support/selector.hpp).
  auto checkWhere = [&constants](const scene::Table& entry) {
    if (!entry.isTable("where")) entry.checkExpressions("where", constants);
    else if (auto where = entry.peekSubtable("where")) where->checkExpressions("condition", constants);
  };
  for (const scene::Table& t : fe.peekTables("dirichlet")) {
    t.checkExpressions("value", constants);
    checkWhere(t);
  }
  for (const scene::Table& t : fe.peekTables("traction")) {
    t.checkExpressions("value", constants);
    checkWhere(t);
  }
  if (auto control = fe.peekSubtable("control")) {
    control->checkExpressions("value", constants);
    checkWhere(*control);
  }
  if (auto overlap = fe.peekSubtable("overlap")) checkWhere(*overlap);
}

}  // namespace

ElasticProblem::ElasticProblem(scene::Scene& scene, const std::filesystem::path& scene_dir,
                               bool check_only, FeRole role, const LinearSolverRegistry& solvers)
    : role_(role), check_only_(check_only) {
  scene::Table material_table = scene.requireSection("material");
  material_ = Material::read(material_table);
  const auto constants = material_.constants();
  if (auto exact = scene.section("exact")) {
    // [exact] is shared with the other programs: read what FE needs; its keys
    // are checked by Scene::checkTopLevel.
    if (exact->has("u")) exact_u_.emplace(exact->vectorExpression("u", constants));
    if (exact->has("body_force")) body_force_.emplace(exact->vectorExpression("body_force", constants));
  }
  // The local side reads [fe]; the nonlocal side reads [participant], the
  // section of a program swapped in for pd_solver (the coordinator accepts it
  // in place of [pd]), with the same keys as [fe] plus overlap.
  scene::Table fe = scene.requireSection(role == FeRole::kNonlocal ? "participant" : "fe");
  checkExpressionsBeforeMeshing(fe, constants);
  // The solver before the mesh too: a scene it cannot run is refused at once.
  solver_ = readLinearSolver(fe, solvers);
  scene::Table mesh_table = fe.requireSubtable("mesh");
  mesh_ = readMesh(mesh_table, scene_dir);
  {
    std::ostringstream out;
    out << "mesh: " << mesh_.nodeCount() << " nodes, " << mesh_.elementCount() << " "
        << elementName(mesh_.type) << " elements, " << mesh_.boundary_faces.size()
        << " boundary faces, volume " << mesh_.totalVolume();
    obm::log::info() << out.str();
  }
  if (fe.has("body_force"))  // [fe] overrides [exact]
    body_force_.emplace(fe.texts("body_force", 3), constants, fe.location("body_force"));
  locate_tolerance_ = fe.positiveNumber("locate_tolerance", 1e-6);

  const size_t dofs = 3 * mesh_.nodeCount();
  kind_.assign(dofs, 0);
  data_values_ = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(dofs));
  std::vector<double> full_data(dofs, 0.0);
  for (scene::Table& t : fe.tables("dirichlet")) {
    Region region = readRegion(t, "where", mesh_, constants);
    std::vector<int> comps = {0, 1, 2};
    if (t.has("components")) {
      comps.clear();
      for (const std::string& c : t.texts("components")) comps.push_back(componentIndex(t, c));
    }
    const bool use_exact = t.flag("exact", false);
    std::vector<Expression> values;
    if (use_exact) {
      if (!exact_u_) t.fail("exact", "the scene has no [exact] u");
      if (t.has("value")) t.fail("value", "give either value or exact = true");
    } else {
      std::vector<std::string> texts = t.texts("value", comps.size());
      for (size_t j = 0; j < texts.size(); ++j)
        values.emplace_back(texts[j], constants, t.path() + ".value[" + std::to_string(j) + "]");
    }
    t.finish();
    for (int a : region.nodes) {
      const auto& p = mesh_.nodes[a];
      std::array<double, 3> exact{};
      if (use_exact) exact = (*exact_u_)(p[0], p[1], p[2]);
      for (size_t j = 0; j < comps.size(); ++j) {
        kind_[3 * a + comps[j]] = 1;
        full_data[3 * a + comps[j]] = use_exact ? exact[comps[j]] : values[j](p[0], p[1], p[2]);
      }
    }
    std::string comp_names;
    for (int c : comps) comp_names += "xyz"[c];
    obm::log::info() << t.path() + ": " + std::to_string(region.nodes.size()) + " nodes, components " + comp_names;
  }
  for (scene::Table& t : fe.tables("traction")) {
    Region region = readRegion(t, "where", mesh_, constants);
    if (region.faces.empty()) throw ConfigError(region.name + ": selects nodes but no boundary face for a traction");
    tractions_.push_back({region.faces, VectorExpression(t.texts("value", 3), constants, t.path() + ".value")});
    t.finish();
    obm::log::info() << t.path() + ": " + std::to_string(region.faces.size()) + " faces, " +
                        std::to_string(region.nodes.size()) + " nodes";
  }
  if (tractions_.empty()) obm::log::info() << "no traction assembled (free surfaces are traction-free)";
  if (!body_force_) obm::log::info() << "no body force";

  if (auto control = fe.subtable("control")) {
    Region region = readRegion(*control, "where", mesh_, constants);
    if (control->has("value"))
      control_value_.emplace(control->texts("value", 3), constants, control->path() + ".value");
    control->finish();
    size_t skipped = 0;
    for (int a : region.nodes) {
      if (kind_[3 * a] || kind_[3 * a + 1] || kind_[3 * a + 2]) {
        ++skipped;  // Γ_c = Γ_l \ Γ_D (paper §3): Dirichlet data wins
        continue;
      }
      control_nodes_.push_back(a);
      for (int k = 0; k < 3; ++k) kind_[3 * a + k] = 2;
    }
    obm::log::info() << control->path() + ": " + std::to_string(control_nodes_.size()) + " control nodes (" +
                        std::to_string(controlCount()) + " controls); " + std::to_string(skipped) +
                        " nodes of Gamma_c also in Gamma_D keep their Dirichlet data and are not controls";
  } else {
    obm::log::info() << "no control boundary Gamma_c";
  }
  if (role == FeRole::kNonlocal) {
    scene::Table overlap = fe.requireSubtable("overlap");
    Region region = readRegion(overlap, "where", mesh_, constants);
    overlap.finish();
    overlap_nodes_ = region.nodes;
    obm::log::info() << fe.path() + ".overlap: " + std::to_string(overlap_nodes_.size()) +
                        " nodes (the overlap cloud, weights = lumped nodal volumes)";
  } else if (fe.has("overlap")) {
    fe.fail("overlap", "only the nonlocal role announces an overlap cloud: put it under [participant] "
                       "and run fe_solver with --role nonlocal");
  }
  fe.finish();

  block_index_.assign(dofs, -1);
  for (size_t d = 0; d < dofs; ++d) {
    auto& list = kind_[d] == 0 ? free_dofs_ : kind_[d] == 1 ? data_dofs_ : control_dofs_;
    block_index_[d] = static_cast<int>(list.size());
    list.push_back(static_cast<int>(d));
  }
  data_values_.resize(static_cast<Eigen::Index>(data_dofs_.size()));
  for (size_t j = 0; j < data_dofs_.size(); ++j) data_values_(j) = full_data[data_dofs_[j]];
  obm::log::info() << "dofs: " + std::to_string(free_dofs_.size()) + " free, " + std::to_string(data_dofs_.size()) +
                      " Dirichlet, " + std::to_string(control_dofs_.size()) + " control";
  checkRigidModes();
}

ElasticProblem::~ElasticProblem() = default;

void ElasticProblem::checkRigidModes() const {
  // Each connected part of the mesh needs constraints that remove its six
  // rigid motions, or K_FF is singular; name the motion instead of letting
  // CHOLMOD fail (or, worse, succeed on round-off pivots).
  const size_t n = mesh_.nodeCount();
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  };
  const int per = nodesPerElement(mesh_.type);
  for (size_t e = 0; e < mesh_.elementCount(); ++e)
    for (int a = 1; a < per; ++a) parent[find(mesh_.element(e)[a])] = find(mesh_.element(e)[0]);
  std::map<int, std::vector<int>> parts;
  for (size_t a = 0; a < n; ++a) parts[find(static_cast<int>(a))].push_back(static_cast<int>(a));
  for (const auto& [root, nodes] : parts) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int a : nodes) c += Eigen::Vector3d(mesh_.nodes[a][0], mesh_.nodes[a][1], mesh_.nodes[a][2]);
    c /= static_cast<double>(nodes.size());
    double length = 0;
    for (int a : nodes)
      length = std::max(length, (Eigen::Vector3d(mesh_.nodes[a][0], mesh_.nodes[a][1], mesh_.nodes[a][2]) - c).norm());
    Eigen::Matrix<double, 6, 6> M = Eigen::Matrix<double, 6, 6>::Zero();
    for (int a : nodes) {
      Eigen::Vector3d r = (Eigen::Vector3d(mesh_.nodes[a][0], mesh_.nodes[a][1], mesh_.nodes[a][2]) - c) / length;
      for (int k = 0; k < 3; ++k) {
        if (kind_[3 * a + k] == 0) continue;
        // Row of the rigid-motion basis for dof (a, k): translations e_k and
        // rotations ω × r (scaled by the part size).
        Eigen::Matrix<double, 6, 1> row = Eigen::Matrix<double, 6, 1>::Zero();
        row(k) = 1;
        Eigen::Vector3d e = Eigen::Vector3d::Unit(k);
        for (int w = 0; w < 3; ++w) row(3 + w) = Eigen::Vector3d::Unit(w).cross(r).dot(e);
        M += row * row.transpose();
      }
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(M);
    const double threshold = 1e-10 * std::max(1.0, eig.eigenvalues()(5));
    if (eig.eigenvalues()(0) <= threshold) {
      static const char* names[6] = {"translation x", "translation y", "translation z",
                                     "rotation about x", "rotation about y", "rotation about z"};
      std::string motions;
      int free_count = 0;
      for (int m = 0; m < 6 && eig.eigenvalues()(m) <= threshold; ++m, ++free_count) {
        Eigen::Matrix<double, 6, 1> mode = eig.eigenvectors().col(m);
        std::string motion;
        for (int j = 0; j < 6; ++j)
          if (std::abs(mode(j)) > 0.3) motion += (motion.empty() ? "" : " + ") + std::string(names[j]);
        motions += (motions.empty() ? "" : "; ") + motion;
      }
      const auto& p = mesh_.nodes[nodes[0]];
      std::ostringstream out;
      out << "stiffness matrix K_FF is singular: the mesh part with " << nodes.size()
          << " nodes (containing node at (" << p[0] << ", " << p[1] << ", " << p[2] << ")) has "
          << free_count << " unconstrained rigid motion(s) (" << motions
          << "); add Dirichlet data or controls that remove rigid motion";
      throw NumericalError(out.str());
    }
  }
}

void ElasticProblem::forEachElementSystem(const std::function<bool(size_t)>& owns_element,
                                          const ElementVisitor& element, const LoadVisitor& traction) const {
  const Matrix6 D = elasticityMatrix(material_);
  withElement(mesh_.type, [&](auto element_traits) {
    using E = decltype(element_traits);
    constexpr int kDofs = 3 * E::kNodes;
    // Shape functions at the quadrature points and the element matrices:
    // evaluated and allocated once, reused by every element.
    const ShapeRule<E> stiffness_rule(E::kStiffnessOrder), load_rule(E::kLoadOrder);
    StiffnessMatrix<E> Ke;
    StrainDisplacement<E> B;
    Eigen::Matrix<double, kDofs, 1> load;
    int dofs[kDofs];
    for (size_t e = 0; e < mesh_.elementCount(); ++e) {
      if (!owns_element(e)) continue;
      const Coordinates<E> X = mesh_.coordinates<E>(e);
      elementStiffness<E>(X, stiffness_rule, D, Ke, B);
      const int* nodes = mesh_.element(e);
      for (int i = 0; i < kDofs; ++i) dofs[i] = 3 * nodes[i / 3] + i % 3;
      if (body_force_) {
        // f_a = ∫ N_a b dV (weak form of eq. 7)
        load.setZero();
        for (size_t q = 0; q < load_rule.size(); ++q) {
          const typename E::Values& N = load_rule.values[q];
          const double dv = load_rule.weights[q] * (X * load_rule.gradients[q]).determinant();
          const Eigen::Vector3d x = X * N;
          auto b = (*body_force_)(x(0), x(1), x(2));
          for (int a = 0; a < E::kNodes; ++a)
            for (int k = 0; k < 3; ++k) load(3 * a + k) += N(a) * b[k] * dv;
        }
      }
      element(dofs, kDofs, Ke.data(), body_force_ ? load.data() : nullptr);
    }
    // f_a += ∫ N_a t dA over the traction faces.
    using Face = typename E::Face;
    constexpr int kFaceDofs = 3 * Face::kNodes;
    Eigen::Matrix<double, 3, Face::kNodes> Xf;
    Eigen::Matrix<double, kFaceDofs, 1> face_load;
    int face_dofs[kFaceDofs];
    for (const Traction& t : tractions_)
      for (int fi : t.faces) {
        const BoundaryFace& face = mesh_.boundary_faces[fi];
        if (!owns_element(static_cast<size_t>(face.element))) continue;
        for (int a = 0; a < Face::kNodes; ++a)
          for (int k = 0; k < 3; ++k) {
            Xf(k, a) = mesh_.nodes[face.nodes[a]][k];
            face_dofs[3 * a + k] = 3 * face.nodes[a] + k;
          }
        face_load.setZero();
        forEachFacePoint<Face>(Xf, [&](const Eigen::Vector3d& x, const typename Face::Values& N, double w) {
          auto value = t.value(x(0), x(1), x(2));
          for (int a = 0; a < Face::kNodes; ++a)
            for (int k = 0; k < 3; ++k) face_load(3 * a + k) += N(a) * value[k] * w;
        });
        traction(face_dofs, kFaceDofs, face_load.data());
      }
  });
}

void ElasticProblem::assemble() {
  if (check_only_) throw std::logic_error("ElasticProblem::assemble() on a problem built to be checked only");
  system_ = solver_.kind->make(*this, *solver_.options);
  system_->assemble();
}

void ElasticProblem::factorize() {
  if (check_only_) throw std::logic_error("ElasticProblem::factorize() on a problem built to be checked only");
  if (!system_) throw std::logic_error("ElasticProblem::factorize() before assemble()");
  system_->setUp();
}

Eigen::MatrixXd ElasticProblem::freeSolution(const Eigen::MatrixXd& controls) const {
  if (!system_ || !system_->isSetUp()) throw NumericalError("ElasticProblem::solve called before factorize()");
  if (controls.rows() != static_cast<Eigen::Index>(control_dofs_.size()))
    throw ProtocolError("expected " + std::to_string(control_dofs_.size()) + " local controls, got " +
                        std::to_string(controls.rows()));
  const Eigen::MatrixXd u_free = system_->solveFree(controls);
  if (!u_free.allFinite()) throw NumericalError("FE solve produced non-finite displacements");
  return u_free;
}

Eigen::VectorXd ElasticProblem::fullField(const Eigen::MatrixXd& u_free, const Eigen::MatrixXd& controls,
                                          Eigen::Index column) const {
  Eigen::VectorXd u(3 * static_cast<Eigen::Index>(mesh_.nodeCount()));
  for (size_t j = 0; j < free_dofs_.size(); ++j) u(free_dofs_[j]) = u_free(static_cast<Eigen::Index>(j), column);
  for (size_t j = 0; j < data_dofs_.size(); ++j) u(data_dofs_[j]) = data_values_(j);
  for (size_t j = 0; j < control_dofs_.size(); ++j)
    u(control_dofs_[j]) = controls(static_cast<Eigen::Index>(j), column);
  return u;
}

Eigen::VectorXd ElasticProblem::solve(const Eigen::VectorXd& controls) const {
  return fullField(freeSolution(controls), controls, 0);
}

std::vector<Eigen::VectorXd> ElasticProblem::solveMany(const Eigen::MatrixXd& controls) const {
  const Eigen::MatrixXd u_free = freeSolution(controls);
  std::vector<Eigen::VectorXd> result;
  for (Eigen::Index v = 0; v < controls.cols(); ++v) result.push_back(fullField(u_free, controls, v));
  return result;
}

Eigen::VectorXd ElasticProblem::adjoint(const Eigen::VectorXd& w) const {
  if (!system_ || !system_->isSetUp()) throw NumericalError("ElasticProblem::adjoint called before factorize()");
  Eigen::VectorXd w_free(static_cast<Eigen::Index>(free_dofs_.size()));
  for (size_t j = 0; j < free_dofs_.size(); ++j) w_free(j) = w(free_dofs_[j]);
  Eigen::VectorXd g(static_cast<Eigen::Index>(control_dofs_.size()));
  for (size_t j = 0; j < control_dofs_.size(); ++j) g(j) = w(control_dofs_[j]);
  // ∂u_F/∂ν = −K_FF⁻¹ K_FC, K_FF symmetric: one solve with the same factor
  // (or preconditioner). Collective for a distributed path, even without controls.
  const Eigen::VectorXd correction = system_->controlAdjoint(w_free);
  if (g.size()) g -= correction;
  return g;
}

Eigen::VectorXd ElasticProblem::sceneControls() const {
  Eigen::VectorXd nu = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(controlCount()));
  const VectorExpression* source = control_value_ ? &*control_value_ : exact_u_ ? &*exact_u_ : nullptr;
  if (!source) return nu;
  for (size_t j = 0; j < control_nodes_.size(); ++j) {
    const auto& p = mesh_.nodes[control_nodes_[j]];
    auto v = (*source)(p[0], p[1], p[2]);
    for (int k = 0; k < 3; ++k) nu(3 * j + k) = v[k];
  }
  return nu;
}

Eigen::VectorXd ElasticProblem::exactNodal() const {
  Eigen::VectorXd u = Eigen::VectorXd::Zero(3 * static_cast<Eigen::Index>(mesh_.nodeCount()));
  if (!exact_u_) return u;
  for (size_t a = 0; a < mesh_.nodeCount(); ++a) {
    auto v = (*exact_u_)(mesh_.nodes[a][0], mesh_.nodes[a][1], mesh_.nodes[a][2]);
    for (int k = 0; k < 3; ++k) u(3 * a + k) = v[k];
  }
  return u;
}

std::vector<int> ElasticProblem::nodeTags() const {
  std::vector<int> tags(mesh_.nodeCount(), 0);
  for (size_t a = 0; a < mesh_.nodeCount(); ++a)
    for (int k = 0; k < 3; ++k) {
      if (kind_[3 * a + k] == 1) tags[a] |= 1 << k;
      if (kind_[3 * a + k] == 2) tags[a] |= 8;
    }
  return tags;
}

}  // namespace obm::fe
