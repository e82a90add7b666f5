#include "obm/pd/output.hpp"

#include <hdf5.h>

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <tuple>

#include "obm/errors.hpp"
#include "obm/expression.hpp"

namespace obm::pd {
namespace {

// HDF5 reports failures by negative ids/codes: turn them into exceptions here.
hid_t checked(hid_t id, const std::string& what) {
  if (id < 0) throw Error("HDF5: " + what + " failed");
  return id;
}

void writeDataset(hid_t file, const std::string& name, hid_t type, const void* data, hsize_t rows,
                  hsize_t columns) {
  hsize_t dims[2] = {rows, columns};
  const hid_t space = checked(H5Screate_simple(columns == 1 ? 1 : 2, dims, nullptr), "dataspace " + name);
  const hid_t set = checked(H5Dcreate2(file, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT,
                                       H5P_DEFAULT), "create " + name);
  const herr_t status = H5Dwrite(set, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
  H5Dclose(set);
  H5Sclose(space);
  if (status < 0) throw Error("HDF5: write " + name + " failed");
}

std::string xdmfAttribute(const std::string& h5, const std::string& name, size_t n, int columns,
                          const char* number_type, int precision) {
  std::ostringstream out;
  out << "      <Attribute Name=\"" << name << "\" AttributeType=\""
      << (columns == 3 ? "Vector" : "Scalar") << "\" Center=\"Node\">\n"
      << "        <DataItem Dimensions=\"" << n << (columns == 3 ? " 3" : "") << "\" NumberType=\""
      << number_type << "\" Precision=\"" << precision << "\" Format=\"HDF\">" << h5 << ":/"
      << name << "</DataItem>\n      </Attribute>\n";
  return out.str();
}

std::vector<double> readDataset(hid_t file, const std::string& name, size_t columns, const std::string& path) {
  if (H5Lexists(file, name.c_str(), H5P_DEFAULT) <= 0)
    throw ConfigError(path + ": no dataset '" + name + "' (not a pd_solution.h5?)");
  const hid_t set = checked(H5Dopen2(file, name.c_str(), H5P_DEFAULT), "open " + name);
  const hid_t space = H5Dget_space(set);
  hsize_t dims[2] = {0, 0};
  const int rank = H5Sget_simple_extent_dims(space, dims, nullptr);
  H5Sclose(space);
  if (rank != 2 || dims[1] != columns) {
    H5Dclose(set);
    throw ConfigError(path + ": dataset '" + name + "' is not N x " + std::to_string(columns));
  }
  std::vector<double> data(dims[0] * dims[1]);
  const herr_t status = H5Dread(set, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data());
  H5Dclose(set);
  if (status < 0) throw Error("HDF5: read " + name + " of " + path + " failed");
  return data;
}

}  // namespace

StoredSolution readSolution(const std::filesystem::path& h5) {
  if (!std::filesystem::exists(h5)) throw ConfigError(h5.string() + ": no such file");
  const hid_t file = H5Fopen(h5.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file < 0) throw ConfigError(h5.string() + ": not an HDF5 file");
  StoredSolution s;
  try {
    const auto x = readDataset(file, "points", 3, h5.string());
    const auto u = readDataset(file, "displacement", 3, h5.string());
    if (x.size() != u.size()) throw ConfigError(h5.string() + ": points and displacement differ in size");
    for (size_t i = 0; i < x.size() / 3; ++i) {
      s.x.emplace_back(x[3 * i], x[3 * i + 1], x[3 * i + 2]);
      s.displacement.emplace_back(u[3 * i], u[3 * i + 1], u[3 * i + 2]);
    }
  } catch (...) {
    H5Fclose(file);
    throw;
  }
  H5Fclose(file);
  return s;
}

std::vector<Vec3> matchSolution(const std::vector<Vec3>& points, const StoredSolution& stored,
                                double tolerance, const std::string& source) {
  // Grid of cells of size 2·tolerance: a match lies in one of the 27 cells around.
  const double cell = 2 * tolerance;
  using Key = std::tuple<long long, long long, long long>;
  auto key = [&](const Vec3& x, int dx, int dy, int dz) {
    return Key{(long long)std::floor(x[0] / cell) + dx, (long long)std::floor(x[1] / cell) + dy,
               (long long)std::floor(x[2] / cell) + dz};
  };
  std::multimap<Key, size_t> grid;
  for (size_t j = 0; j < stored.x.size(); ++j) grid.emplace(key(stored.x[j], 0, 0, 0), j);
  std::vector<Vec3> result(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    double best = tolerance;
    long long found = -1;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          auto range = grid.equal_range(key(points[i], dx, dy, dz));
          for (auto it = range.first; it != range.second; ++it) {
            const double d = (stored.x[it->second] - points[i]).norm();
            if (d <= best) best = d, found = (long long)it->second;
          }
        }
    if (found < 0) {
      std::ostringstream msg;
      msg << source << ": point " << i << " at (" << points[i][0] << ", " << points[i][1] << ", "
          << points[i][2] << ") has no point of the reference within " << tolerance
          << " (the reference must be a run of the whole domain on the same lattice)";
      throw ConfigError(msg.str());
    }
    result[i] = stored.displacement[found];
  }
  return result;
}

void writeSolution(const std::filesystem::path& dir, const std::string& stem,
                   const NonlocalProblem& problem, const Eigen::VectorXd& u) {
  const PointCloud& p = problem.points();
  const size_t n = p.size();
  std::vector<double> x(3 * n), b(3 * n), exact(3 * n), error(3 * n);
  std::vector<int> region(n), overlap(n), bonds(n);
  const Eigen::VectorXd force = problem.forceDensity(u);
  const Eigen::VectorXd theta = problem.dilatation(u);
  for (size_t i = 0; i < n; ++i) {
    for (int c = 0; c < 3; ++c) {
      x[3 * i + c] = p.x[i][c];
      exact[3 * i + c] = p.exact[i][c];
      error[3 * i + c] = u[Eigen::Index(3 * i + c)] - p.exact[i][c];
    }
    region[i] = int(p.region[i]);
    overlap[i] = p.in_overlap[i];
    bonds[i] = int(problem.bondCount(i));
  }
  std::filesystem::create_directories(dir);
  const std::string h5_name = stem + ".h5";
  const std::filesystem::path h5 = dir / h5_name;
  const hid_t file = checked(H5Fcreate(h5.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT),
                             "create " + h5.string());
  try {
    writeDataset(file, "points", H5T_NATIVE_DOUBLE, x.data(), n, 3);
    writeDataset(file, "volume", H5T_NATIVE_DOUBLE, p.volume.data(), n, 1);
    writeDataset(file, "region", H5T_NATIVE_INT, region.data(), n, 1);
    writeDataset(file, "in_overlap", H5T_NATIVE_INT, overlap.data(), n, 1);
    writeDataset(file, "displacement", H5T_NATIVE_DOUBLE, u.data(), n, 3);
    writeDataset(file, "force_density", H5T_NATIVE_DOUBLE, force.data(), n, 3);
    writeDataset(file, "dilatation", H5T_NATIVE_DOUBLE, theta.data(), n, 1);
    writeDataset(file, "bond_count", H5T_NATIVE_INT, bonds.data(), n, 1);
    if (p.has_exact) {
      writeDataset(file, "exact_displacement", H5T_NATIVE_DOUBLE, exact.data(), n, 3);
      writeDataset(file, "error", H5T_NATIVE_DOUBLE, error.data(), n, 3);
    }
  } catch (...) {
    H5Fclose(file);
    throw;
  }
  H5Fclose(file);

  std::ofstream xmf(dir / (stem + ".xmf"));
  if (!xmf) throw ConfigError((dir / (stem + ".xmf")).string() + ": cannot write");
  xmf << "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n  <Domain>\n"
      << "    <Grid Name=\"pd_points\" GridType=\"Uniform\">\n"
      << "      <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << n
      << "\" NodesPerElement=\"1\"/>\n"
      << "      <Geometry GeometryType=\"XYZ\">\n        <DataItem Dimensions=\"" << n
      << " 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << h5_name
      << ":/points</DataItem>\n      </Geometry>\n"
      << xdmfAttribute(h5_name, "volume", n, 1, "Float", 8)
      << xdmfAttribute(h5_name, "region", n, 1, "Int", 4)
      << xdmfAttribute(h5_name, "in_overlap", n, 1, "Int", 4)
      << xdmfAttribute(h5_name, "displacement", n, 3, "Float", 8)
      << xdmfAttribute(h5_name, "force_density", n, 3, "Float", 8)
      << xdmfAttribute(h5_name, "dilatation", n, 1, "Float", 8)
      << xdmfAttribute(h5_name, "bond_count", n, 1, "Int", 4);
  if (p.has_exact)
    xmf << xdmfAttribute(h5_name, "exact_displacement", n, 3, "Float", 8)
        << xdmfAttribute(h5_name, "error", n, 3, "Float", 8);
  xmf << "    </Grid>\n  </Domain>\n</Xdmf>\n";
}

void writeConstraints(const std::filesystem::path& file, const NonlocalProblem& problem,
                      const Eigen::VectorXd& u) {
  std::ofstream out(file);
  if (!out) throw ConfigError(file.string() + ": cannot write the volume constraints");
  const Eigen::VectorXd force = problem.forceDensity(u);
  out.precision(17);
  out << "# PD volume constraints in eta_c: coordinates, volume, displacement nu_n, force "
         "density -L_i = (K u)_i / V_i\nx,y,z,volume,u_x,u_y,u_z,b_x,b_y,b_z\n";
  for (size_t i : problem.controlPoints()) {
    const Vec3& x = problem.points().x[i];
    out << x[0] << "," << x[1] << "," << x[2] << "," << problem.points().volume[i];
    for (int c = 0; c < 3; ++c) out << "," << u[Eigen::Index(3 * i + c)];
    for (int c = 0; c < 3; ++c) out << "," << force[Eigen::Index(3 * i + c)];
    out << "\n";
  }
}

VolumeConstraints readConstraints(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw ConfigError(file.string() + ": cannot read the volume constraints file");
  VolumeConstraints result;
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.empty() || line[0] == '#' || line[0] == 'x') continue;
    std::stringstream row(line);
    std::vector<double> v;
    std::string cell;
    while (std::getline(row, cell, ',')) {
      try {
        v.push_back(std::stod(cell));
      } catch (const std::exception&) {
        throw ConfigError(file.string() + ":" + std::to_string(line_number) + ": not a number: " + cell);
      }
    }
    if (v.size() != 10 || !std::all_of(v.begin(), v.end(), [](double d) { return std::isfinite(d); }))
      throw ConfigError(file.string() + ":" + std::to_string(line_number) +
                        ": expected 10 finite values x,y,z,volume,u_x,u_y,u_z,b_x,b_y,b_z");
    result.x.emplace_back(v[0], v[1], v[2]);
    result.volume.push_back(v[3]);
    result.displacement.emplace_back(v[4], v[5], v[6]);
    result.force_density.emplace_back(v[7], v[8], v[9]);
  }
  return result;
}

std::vector<double> applyConstraints(Discretization& discretization, const VolumeConstraints& constraints,
                                     ConstraintMode mode, const std::string& source) {
  const double h = discretization.settings.spacing;
  auto key = [&](const Vec3& x) {
    // Lattice coordinates to 1/1000 of h identify a point.
    return std::make_tuple(std::llround(x[0] / h * 1000), std::llround(x[1] / h * 1000),
                           std::llround(x[2] / h * 1000));
  };
  std::map<std::tuple<long long, long long, long long>, size_t> rows;
  for (size_t r = 0; r < constraints.x.size(); ++r) rows[key(constraints.x[r])] = r;
  PointCloud& p = discretization.points;
  std::map<std::string, double> constants = discretization.settings.material.constants();
  constants["h"] = h;
  constants["delta"] = discretization.settings.horizon;
  const Expression force_where(discretization.settings.force_where, constants, "pd.force_where");
  std::vector<double> nu;
  size_t missing = 0;
  Vec3 first_missing = Vec3::Zero();
  for (size_t i = 0; i < p.size(); ++i) {
    if (p.region[i] != Region::kControl) continue;
    auto it = rows.find(key(p.x[i]));
    if (it == rows.end()) {
      if (missing++ == 0) first_missing = p.x[i];
      continue;
    }
    if (mode == ConstraintMode::kDisplacement || force_where(p.x[i][0], p.x[i][1], p.x[i][2]) == 0.0) {
      for (int c = 0; c < 3; ++c) nu.push_back(constraints.displacement[it->second][c]);
    } else {
      // Force mode: η_c becomes part of the unknowns, loaded by −L_i.
      p.region[i] = Region::kFree;
      p.body_force[i] = constraints.force_density[it->second];
    }
  }
  if (missing > 0) {
    std::ostringstream msg;
    msg << source << ": " << missing << " control point(s) of the scene have no row, first at ("
        << first_missing[0] << ", " << first_missing[1] << ", " << first_missing[2]
        << "); was the file written for this scene and spacing?";
    throw ConfigError(msg.str());
  }
  return nu;
}

}  // namespace obm::pd
