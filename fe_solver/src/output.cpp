#include "obm/fe/output.hpp"

#include "obm/errors.hpp"
#include "obm/fe/element.hpp"
#include "obm/fe/mesh.hpp"
#include "obm/support/field_file.hpp"

namespace obm::fe {

void writeSolution(const ElasticProblem& problem, const Eigen::VectorXd& u,
                   const std::filesystem::path& run_dir, const std::string& prefix) {
  const Mesh& mesh = problem.mesh();
  const size_t nn = mesh.nodeCount(), ne = mesh.elementCount();
  const int per = nodesPerElement(mesh.type);
  std::vector<double> xyz(3 * nn), disp(u.data(), u.data() + u.size());
  for (size_t a = 0; a < nn; ++a)
    for (int k = 0; k < 3; ++k) xyz[3 * a + k] = mesh.nodes[a][k];
  // XDMF lists a quadratic element's nodes in VTK's order, not gmsh's.
  std::vector<long long> topology(mesh.connectivity.size());
  withElement(mesh.type, [&](auto element) {
    using E = decltype(element);
    for (size_t e = 0; e < ne; ++e)
      for (int a = 0; a < E::kNodes; ++a) topology[e * E::kNodes + a] = mesh.element(e)[E::kXdmfNodeOrder[a]];
  });
  std::vector<int> node_tags = problem.nodeTags(), region(mesh.cell_region);
  std::vector<double> strain(6 * ne), stress(6 * ne);
  const Matrix6 D = elasticityMatrix(problem.material());
  for (size_t e = 0; e < ne; ++e) {
    Eigen::Matrix<double, 6, 1> eps = centroidStrain(mesh, e, u);
    Eigen::Matrix<double, 6, 1> sig = D * eps;  // eq. 7, Voigt
    // Voigt (xx yy zz yz xz xy, engineering shear) → Tensor6 (xx xy xz yy yz zz).
    const double e6[6] = {eps(0), 0.5 * eps(5), 0.5 * eps(4), eps(1), 0.5 * eps(3), eps(2)};
    const double s6[6] = {sig(0), sig(5), sig(4), sig(1), sig(3), sig(2)};
    for (int j = 0; j < 6; ++j) {
      strain[6 * e + j] = e6[j];
      stress[6 * e + j] = s6[j];
    }
  }
  support::FieldFile file(run_dir, prefix, "fe_mesh");
  file.setMesh(xyz, topology, per, elementInfo(mesh.type).xdmf_topology);
  file.addField("displacement", disp, 3);
  file.addField("node_tag", node_tags, 1);
  file.addField("strain", strain, 6, support::Center::kCell);
  file.addField("stress", stress, 6, support::Center::kCell);
  file.addField("cell_region", region, 1, support::Center::kCell);
  file.close();
}

}  // namespace obm::fe
