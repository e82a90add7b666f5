#include "obm/support/field_file.hpp"

#include <hdf5.h>

#include <fstream>
#include <sstream>

#include "obm/errors.hpp"

namespace obm::support {
namespace {

// HDF5 reports failures by negative ids and codes: exceptions from here on.
hid_t checked(hid_t id, const std::string& what) {
  if (id < 0) throw Error("HDF5: " + what + " failed");
  return id;
}

std::string attributeType(int components) {
  switch (components) {
    case 1: return "Scalar";
    case 3: return "Vector";
    case 6: return "Tensor6";
    case 9: return "Tensor";
  }
  throw Error("output field with " + std::to_string(components) + " components: XDMF knows 1, 3, 6 or 9");
}

// Whether every link of `path` ("/fields/displacement") exists: H5Lexists
// refuses a path whose parent is missing.
bool exists(hid_t file, const std::string& path) {
  for (size_t end = path.find('/', 1); ; end = path.find('/', end + 1)) {
    const std::string prefix = path.substr(0, end);
    if (H5Lexists(file, prefix.c_str(), H5P_DEFAULT) <= 0) return false;
    if (end == std::string::npos) return true;
  }
}

}  // namespace

FieldFile::FieldFile(const std::filesystem::path& dir, std::string stem, std::string grid_name)
    : dir_(dir), stem_(std::move(stem)), grid_name_(std::move(grid_name)) {
  std::filesystem::create_directories(dir_);
  file_ = checked(H5Fcreate(h5Path().c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT),
                  "create " + h5Path().string());
}

FieldFile::~FieldFile() {
  if (file_ >= 0) H5Fclose(file_);
}

void FieldFile::write(const std::string& dataset, long type, const void* data, size_t rows, int columns) {
  if (file_ < 0) throw Error(h5Path().string() + ": " + dataset + " written after close()");
  hsize_t dims[2] = {rows, hsize_t(columns)};
  const hid_t space = checked(H5Screate_simple(columns == 1 ? 1 : 2, dims, nullptr), "dataspace " + dataset);
  const hid_t links = H5Pcreate(H5P_LINK_CREATE);
  H5Pset_create_intermediate_group(links, 1);
  const hid_t set = H5Dcreate2(file_, dataset.c_str(), hid_t(type), space, links, H5P_DEFAULT, H5P_DEFAULT);
  const herr_t status = set < 0 ? -1 : H5Dwrite(set, hid_t(type), H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
  if (set >= 0) H5Dclose(set);
  H5Pclose(links);
  H5Sclose(space);
  if (status < 0) throw Error("HDF5: cannot write " + dataset + " into " + h5Path().string());
}

namespace {
std::string dataItem(const std::string& h5, const std::string& dataset, size_t rows, int columns,
                     const char* number_type, int precision) {
  std::ostringstream out;
  out << "<DataItem Dimensions=\"" << rows << (columns > 1 ? " " + std::to_string(columns) : "")
      << "\" NumberType=\"" << number_type << "\" Precision=\"" << precision << "\" Format=\"HDF\">" << h5
      << ":" << dataset << "</DataItem>";
  return out.str();
}
}  // namespace

void FieldFile::setPoints(const std::vector<double>& xyz) {
  nodes_ = xyz.size() / 3;
  write("/mesh/coordinates", long(H5T_NATIVE_DOUBLE), xyz.data(), nodes_, 3);
  topology_xml_ = "    <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" + std::to_string(nodes_) +
                  "\" NodesPerElement=\"1\"/>\n";
}

void FieldFile::setMesh(const std::vector<double>& xyz, const std::vector<long long>& topology,
                        int nodes_per_cell, const std::string& xdmf_topology) {
  nodes_ = xyz.size() / 3;
  cells_ = topology.size() / size_t(nodes_per_cell);
  write("/mesh/coordinates", long(H5T_NATIVE_DOUBLE), xyz.data(), nodes_, 3);
  write("/mesh/topology", long(H5T_NATIVE_LLONG), topology.data(), cells_, nodes_per_cell);
  topology_xml_ = "    <Topology TopologyType=\"" + xdmf_topology + "\" NumberOfElements=\"" +
                  std::to_string(cells_) + "\">" +
                  dataItem(stem_ + ".h5", "/mesh/topology", cells_, nodes_per_cell, "Int", 8) + "</Topology>\n";
}

void FieldFile::addAttribute(const std::string& name, long type, const char* number_type, int precision,
                             const void* values, int components, Center center) {
  const std::string attribute_type = attributeType(components);
  write("/fields/" + name, type, values, rowsOf(center), components);
  attributes_xml_ += "    <Attribute Name=\"" + name + "\" AttributeType=\"" + attribute_type + "\" Center=\"" +
                     (center == Center::kNode ? "Node" : "Cell") + "\">" +
                     dataItem(stem_ + ".h5", "/fields/" + name, rowsOf(center), components, number_type, precision) +
                     "</Attribute>\n";
}

void FieldFile::addField(const std::string& name, const double* values, int components, Center center) {
  addAttribute(name, long(H5T_NATIVE_DOUBLE), "Float", 8, values, components, center);
}

void FieldFile::addField(const std::string& name, const int* values, int components, Center center) {
  addAttribute(name, long(H5T_NATIVE_INT), "Int", 4, values, components, center);
}

void FieldFile::checkSize(const std::string& name, size_t size, int components, Center center) const {
  if (size != rowsOf(center) * size_t(components))
    throw Error("output field " + name + ": " + std::to_string(size) + " values for " +
                std::to_string(rowsOf(center)) + " × " + std::to_string(components));
}

void FieldFile::addField(const std::string& name, const std::vector<double>& values, int components,
                         Center center) {
  checkSize(name, values.size(), components, center);
  addField(name, values.data(), components, center);
}

void FieldFile::addField(const std::string& name, const std::vector<int>& values, int components,
                         Center center) {
  checkSize(name, values.size(), components, center);
  addField(name, values.data(), components, center);
}

void FieldFile::close() {
  if (file_ < 0) return;
  const herr_t status = H5Fclose(file_);
  file_ = -1;
  if (status < 0) throw Error("HDF5: cannot close " + h5Path().string());
  std::ofstream x(xdmfPath());
  x << "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n<Domain>\n  <Grid Name=\"" << grid_name_
    << "\" GridType=\"Uniform\">\n"
    << topology_xml_ << "    <Geometry GeometryType=\"XYZ\">"
    << dataItem(stem_ + ".h5", "/mesh/coordinates", nodes_, 3, "Float", 8) << "</Geometry>\n"
    << attributes_xml_ << "  </Grid>\n</Domain>\n</Xdmf>\n";
  if (!x) throw Error("cannot write " + xdmfPath().string());
}

std::vector<double> readDataset(const std::filesystem::path& h5, const std::string& dataset, size_t columns) {
  if (!std::filesystem::exists(h5)) throw ConfigError(h5.string() + ": no such file");
  const hid_t file = H5Fopen(h5.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file < 0) throw ConfigError(h5.string() + ": not an HDF5 file");
  std::vector<double> data;
  try {
    if (!exists(file, dataset))
      throw ConfigError(h5.string() + ": no dataset " + dataset + " (not a solution file of this product?)");
    const hid_t set = checked(H5Dopen2(file, dataset.c_str(), H5P_DEFAULT), "open " + dataset);
    const hid_t space = H5Dget_space(set);
    hsize_t dims[2] = {0, 1};
    const int rank = H5Sget_simple_extent_dims(space, dims, nullptr);
    H5Sclose(space);
    if (rank < 1 || rank > 2 || (rank == 2 ? dims[1] : 1) != columns) {
      H5Dclose(set);
      throw ConfigError(h5.string() + ": dataset " + dataset + " is not N × " + std::to_string(columns));
    }
    data.resize(dims[0] * columns);
    const herr_t status = H5Dread(set, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data());
    H5Dclose(set);
    if (status < 0) throw Error("HDF5: cannot read " + dataset + " of " + h5.string());
  } catch (...) {
    H5Fclose(file);
    throw;
  }
  H5Fclose(file);
  return data;
}

}  // namespace obm::support
