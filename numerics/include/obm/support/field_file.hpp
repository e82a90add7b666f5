#pragma once
// Results for ParaView in one layout for every program: <stem>.h5 holds
//   /mesh/coordinates   N × 3
//   /mesh/topology      cells × nodes per cell (meshes; point clouds have none)
//   /fields/<name>      N × components (node fields) or cells × components
// and <stem>.xdmf describes them (Polyvertex for point clouds).
#include <filesystem>
#include <string>
#include <vector>

namespace obm::support {

enum class Center { kNode, kCell };

class FieldFile {
 public:
  // Creates dir/<stem>.h5 (and dir when needed).
  FieldFile(const std::filesystem::path& dir, std::string stem, std::string grid_name);
  ~FieldFile();
  FieldFile(const FieldFile&) = delete;
  FieldFile& operator=(const FieldFile&) = delete;

  // Exactly one of the two, before any field.
  void setPoints(const std::vector<double>& xyz);
  void setMesh(const std::vector<double>& xyz, const std::vector<long long>& topology,
               int nodes_per_cell, const std::string& xdmf_topology);

  // `components` 1 (Scalar), 3 (Vector), 6 (Tensor6: xx xy xz yy yz zz) or 9 (Tensor).
  void addField(const std::string& name, const double* values, int components, Center center = Center::kNode);
  void addField(const std::string& name, const int* values, int components, Center center = Center::kNode);
  void addField(const std::string& name, const std::vector<double>& values, int components,
                Center center = Center::kNode);
  void addField(const std::string& name, const std::vector<int>& values, int components,
                Center center = Center::kNode);

  // Closes the HDF5 file and writes the .xdmf beside it. Without close(), the
  // destructor closes the HDF5 file and writes no .xdmf (an error path).
  void close();

  std::filesystem::path h5Path() const { return dir_ / (stem_ + ".h5"); }
  std::filesystem::path xdmfPath() const { return dir_ / (stem_ + ".xdmf"); }

 private:
  void write(const std::string& dataset, long type, const void* data, size_t rows, int columns);
  void addAttribute(const std::string& name, long type, const char* number_type, int precision,
                    const void* values, int components, Center center);
  void checkSize(const std::string& name, size_t size, int components, Center center) const;
  size_t rowsOf(Center center) const { return center == Center::kNode ? nodes_ : cells_; }

  std::filesystem::path dir_;
  std::string stem_;
  std::string grid_name_;
  long file_ = -1;  // hid_t
  size_t nodes_ = 0, cells_ = 0;
  std::string topology_xml_, attributes_xml_;
};

// A dataset of a FieldFile's .h5 as rows × `columns` doubles; a missing
// file, dataset or a shape other than N × columns is a ConfigError naming it.
std::vector<double> readDataset(const std::filesystem::path& h5, const std::string& dataset, size_t columns);

}  // namespace obm::support
