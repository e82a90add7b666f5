#include "obm/pd/output.hpp"

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <tuple>

#include "obm/errors.hpp"
#include "obm/expression.hpp"
#include "obm/support/field_file.hpp"

namespace obm::pd {

StoredSolution readSolution(const std::filesystem::path& h5) {
  const auto x = support::readDataset(h5, "/mesh/coordinates", 3);
  const auto u = support::readDataset(h5, "/fields/displacement", 3);
  if (x.size() != u.size()) throw ConfigError(h5.string() + ": points and displacement differ in size");
  StoredSolution s;
  for (size_t i = 0; i < x.size() / 3; ++i) {
    s.x.emplace_back(x[3 * i], x[3 * i + 1], x[3 * i + 2]);
    s.displacement.emplace_back(u[3 * i], u[3 * i + 1], u[3 * i + 2]);
  }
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
  // The force density and dilatation are collective under MPI: every rank
  // computes them, rank 0 writes.
  const Eigen::VectorXd force_density = problem.forceDensity(u);
  const Eigen::VectorXd dilatation = problem.dilatation(u);
  if (!problem.writesFiles()) return;
  const PointCloud& p = problem.points();
  const size_t n = p.size();
  std::vector<double> x(3 * n), exact(3 * n), error(3 * n), weighted_volume(n);
  std::vector<int> region(n), overlap(n), bonds(n);
  for (size_t i = 0; i < n; ++i) {
    for (int c = 0; c < 3; ++c) {
      x[3 * i + c] = p.x[i][c];
      exact[3 * i + c] = p.exact[i][c];
      error[3 * i + c] = u[Eigen::Index(3 * i + c)] - p.exact[i][c];
    }
    region[i] = int(p.region[i]);
    overlap[i] = p.in_overlap[i];
    bonds[i] = int(problem.bondCount(i));
    weighted_volume[i] = problem.stiffness().weightedVolume(i);
  }
  support::FieldFile file(dir, stem, "pd_points");
  file.setPoints(x);
  file.addField("volume", p.volume, 1);
  file.addField("weighted_volume", weighted_volume, 1);
  file.addField("region", region, 1);
  file.addField("in_overlap", overlap, 1);
  file.addField("displacement", u.data(), 3);
  file.addField("force_density", force_density.data(), 3);
  file.addField("dilatation", dilatation.data(), 1);
  file.addField("bond_count", bonds, 1);
  if (p.has_exact) {
    file.addField("exact_displacement", exact, 3);
    file.addField("error", error, 3);
  }
  file.close();
}

void writeConstraints(const std::filesystem::path& file, const NonlocalProblem& problem,
                      const Eigen::VectorXd& u) {
  const Eigen::VectorXd force = problem.forceDensity(u);  // collective under MPI
  if (!problem.writesFiles()) return;
  std::ofstream out(file);
  if (!out) throw ConfigError(file.string() + ": cannot write the volume constraints");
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
  const Expression force_where(discretization.settings.force_where, discretization.settings.constants,
                               "pd.force_where");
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
