#include "obm/fe/output.hpp"

#include <hdf5.h>

#include <fstream>

#include "obm/errors.hpp"
#include "obm/fe/element.hpp"

namespace obm::fe {
namespace {

template <class T>
void writeDataset(hid_t file, const std::string& name, const std::vector<T>& data, hsize_t rows,
                  hsize_t cols, hid_t type) {
  hsize_t dims[2] = {rows, cols};
  hid_t space = H5Screate_simple(cols > 1 ? 2 : 1, dims, nullptr);
  hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
  H5Pset_create_intermediate_group(lcpl, 1);
  hid_t set = H5Dcreate2(file, name.c_str(), type, space, lcpl, H5P_DEFAULT, H5P_DEFAULT);
  herr_t status = set < 0 ? -1 : H5Dwrite(set, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data());
  if (set >= 0) H5Dclose(set);
  H5Pclose(lcpl);
  H5Sclose(space);
  if (status < 0) throw Error("HDF5: cannot write dataset " + name);
}

}  // namespace

void writeSolution(const ElasticProblem& problem, const Eigen::VectorXd& u,
                   const std::filesystem::path& run_dir, const std::string& prefix) {
  const Mesh& mesh = problem.mesh();
  const size_t nn = mesh.nodeCount(), ne = mesh.elementCount();
  const int per = nodesPerElement(mesh.type);
  std::vector<double> xyz(3 * nn), disp(u.data(), u.data() + u.size());
  for (size_t a = 0; a < nn; ++a)
    for (int k = 0; k < 3; ++k) xyz[3 * a + k] = mesh.nodes[a][k];
  std::vector<long long> topology(mesh.connectivity.begin(), mesh.connectivity.end());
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
  std::filesystem::create_directories(run_dir);
  const std::filesystem::path h5 = run_dir / (prefix + ".h5");
  hid_t file = H5Fcreate(h5.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (file < 0) throw Error("HDF5: cannot create " + h5.string());
  try {
    writeDataset(file, "/mesh/coordinates", xyz, nn, 3, H5T_NATIVE_DOUBLE);
    writeDataset(file, "/mesh/topology", topology, ne, per, H5T_NATIVE_LLONG);
    writeDataset(file, "/fields/displacement", disp, nn, 3, H5T_NATIVE_DOUBLE);
    writeDataset(file, "/fields/node_tag", node_tags, nn, 1, H5T_NATIVE_INT);
    writeDataset(file, "/fields/strain", strain, ne, 6, H5T_NATIVE_DOUBLE);
    writeDataset(file, "/fields/stress", stress, ne, 6, H5T_NATIVE_DOUBLE);
    writeDataset(file, "/fields/cell_region", region, ne, 1, H5T_NATIVE_INT);
  } catch (...) {
    H5Fclose(file);
    throw;
  }
  H5Fclose(file);

  const std::string name = prefix + ".h5";
  auto item = [&](const std::string& path, size_t rows, int cols, const char* type, int bytes) {
    std::string dims = std::to_string(rows) + (cols > 1 ? " " + std::to_string(cols) : "");
    return "<DataItem Dimensions=\"" + dims + "\" NumberType=\"" + type + "\" Precision=\"" +
           std::to_string(bytes) + "\" Format=\"HDF\">" + name + ":" + path + "</DataItem>";
  };
  std::ofstream x(run_dir / (prefix + ".xdmf"));
  if (!x) throw Error("cannot write " + (run_dir / (prefix + ".xdmf")).string());
  x << "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n<Domain>\n<Grid Name=\"fe_mesh\" GridType=\"Uniform\">\n"
    << "<Topology TopologyType=\"" << elementInfo(mesh.type).xdmf_topology
    << "\" NumberOfElements=\"" << ne << "\">" << item("/mesh/topology", ne, per, "Int", 8) << "</Topology>\n"
    << "<Geometry GeometryType=\"XYZ\">" << item("/mesh/coordinates", nn, 3, "Float", 8) << "</Geometry>\n"
    << "<Attribute Name=\"displacement\" AttributeType=\"Vector\" Center=\"Node\">"
    << item("/fields/displacement", nn, 3, "Float", 8) << "</Attribute>\n"
    << "<Attribute Name=\"node_tag\" AttributeType=\"Scalar\" Center=\"Node\">"
    << item("/fields/node_tag", nn, 1, "Int", 4) << "</Attribute>\n"
    << "<Attribute Name=\"strain\" AttributeType=\"Tensor6\" Center=\"Cell\">"
    << item("/fields/strain", ne, 6, "Float", 8) << "</Attribute>\n"
    << "<Attribute Name=\"stress\" AttributeType=\"Tensor6\" Center=\"Cell\">"
    << item("/fields/stress", ne, 6, "Float", 8) << "</Attribute>\n"
    << "<Attribute Name=\"cell_region\" AttributeType=\"Scalar\" Center=\"Cell\">"
    << item("/fields/cell_region", ne, 1, "Int", 4) << "</Attribute>\n"
    << "</Grid>\n</Domain>\n</Xdmf>\n";
}

}  // namespace obm::fe
