#include "obm/pd/lattice.hpp"

#include <cmath>
#include <cstdlib>

#include "obm/errors.hpp"

namespace obm::pd {

int stencilRadius(const Settings& settings) {
  return int(std::floor(settings.quadrature_rule.reach() * (1 + 1e-12) / settings.spacing));
}

Stencil buildStencil(const Settings& settings) {
  if (std::pow(2.0 * stencilRadius(settings) + 1, 3) > 65536)
    throw ConfigError("pd.horizon: δ/h = " + std::to_string(settings.horizon / settings.spacing) +
                      " gives a lattice stencil of more than 65536 offsets (a cube of side 2·reach/h + 1 = " +
                      std::to_string(2 * stencilRadius(settings) + 1) + "); use a smaller horizon or a larger spacing");
  const InfluenceFunction influence(settings);
  const Quadrature& quadrature = settings.quadrature_rule;
  const double h = settings.spacing;
  const double radius = quadrature.reach() * (1 + 1e-12);
  const int reach = stencilRadius(settings);
  const double volume = h * h * h;
  Stencil stencil;
  for (int dz = -reach; dz <= reach; ++dz)
    for (int dy = -reach; dy <= reach; ++dy)
      for (int dx = -reach; dx <= reach; ++dx) {
        if (dx == 0 && dy == 0 && dz == 0) continue;
        const Vec3 xi = h * Vec3(dx, dy, dz);
        const double r = xi.norm();
        if (r > radius) continue;
        const double w = influence(r) * volume * quadrature.fraction(r);
        if (!(w > 0)) continue;  // the same zero-weight rule as buildFamilies
        stencil.offset.push_back({dx, dy, dz});
        stencil.xi.push_back(xi);
        stencil.weight.push_back(w);
        stencil.m += w * r * r;
        stencil.radius = std::max({stencil.radius, std::abs(dx), std::abs(dy), std::abs(dz)});
      }
  return stencil;
}

LatticeSites::LatticeSites(const PointCloud& points) : lattice_(points.lattice) {
  if (lattice_.empty() || lattice_.site.size() != points.size())
    throw Error("LatticeSites: the point cloud carries no lattice");
  point_at_.assign(size_t(lattice_.siteCount()), -1);
  for (size_t i = 0; i < points.size(); ++i) point_at_[size_t(lattice_.site[i])] = int32_t(i);
}

int32_t LatticeSites::neighbour(size_t i, const std::array<int, 3>& offset) const {
  const auto c = lattice_.cell(lattice_.site[i]);
  const auto& dims = lattice_.dims;
  std::array<long long, 3> j{};
  for (size_t k = 0; k < 3; ++k) {
    j[k] = c[k] + offset[k];
    if (j[k] < 0 || j[k] >= dims[k]) return -1;
  }
  return point_at_[size_t(j[0] + dims[0] * (j[1] + dims[1] * j[2]))];
}

LatticeFamilies buildLatticeFamilies(const PointCloud& points, const Settings& settings,
                                     const Stencil& stencil, const LatticeSites& sites, bool compact,
                                     const BondList* broken) {
  const size_t n = points.size();

  const size_t filters = settings.bond_filters.size();
  // One point's family as a thread builds it: the neighbours, the stencil
  // entry of each, and the bonds each filter cut (counted across points).
  struct FamilyRow {
    explicit FamilyRow(size_t filters) : cut_count(filters, 0) {}
    std::vector<int32_t> neighbours;
    std::vector<int> stencil_index;
    std::vector<size_t> cut_count;
  };
  // The neighbours of point i, in stencil order (increasing site, hence
  // increasing point index).
  auto familyOf = [&](size_t i, FamilyRow& row) {
    row.neighbours.clear();
    row.stencil_index.clear();
    for (size_t q = 0; q < stencil.size(); ++q) {
      const int32_t j = sites.neighbour(i, stencil.offset[q]);
      if (j < 0) continue;
      bool cut = false;
      for (size_t f = 0; f < filters; ++f)
        if (settings.bond_filters[f].cuts(points.x[i], points.x[size_t(j)])) {
          ++row.cut_count[f];
          cut = true;
        }
      if (cut || (broken && containsBond(*broken, int32_t(i), j))) continue;
      row.neighbours.push_back(j);
      row.stencil_index.push_back(int(q));
    }
  };

  LatticeFamilies result;
  Family& family = result.family;
  result.full.assign(n, 0);
  family.m.assign(n, 0.0);
  family.offsets.assign(n + 1, 0);
  family.cut_by_filter.assign(filters, 0);
  // Pass 1: sizes, m and fullness (each point writes only its own entries).
#pragma omp parallel
  {
    FamilyRow row(filters);
#pragma omp for schedule(static)
    for (size_t i = 0; i < n; ++i) {
      familyOf(i, row);
      double m = 0;
      for (int q : row.stencil_index) m += stencil.weight[size_t(q)] * stencil.xi[size_t(q)].squaredNorm();
      const bool full = row.neighbours.size() == stencil.size();
      family.m[i] = full ? stencil.m : m;
      result.full[i] = full;
      family.offsets[i + 1] = (compact && result.full[i]) ? 0 : int64_t(row.neighbours.size());
    }
#pragma omp critical
    for (size_t f = 0; f < filters; ++f) family.cut_by_filter[f] += row.cut_count[f];
  }
  for (size_t f = 0; f < filters; ++f)
    if (family.cut_by_filter[f] == 0)
      throw ConfigError(settings.bond_filters[f].name +
                        ": the bond filter cuts no bond: it lies outside the body "
                        "(check origin, edge_a, edge_b against pd.boxes)");
  for (size_t i = 0; i < n; ++i) {
    result.full_count += result.full[i] != 0;
    family.offsets[i + 1] += family.offsets[i];
  }
  family.neighbours.resize(size_t(family.offsets[n]));
  family.weight.resize(size_t(family.offsets[n]));
  result.stencil_index.resize(size_t(family.offsets[n]));
  // Pass 2: the bonds themselves.
#pragma omp parallel
  {
    FamilyRow row(filters);
#pragma omp for schedule(static)
    for (size_t i = 0; i < n; ++i) {
      if (family.offsets[i + 1] == family.offsets[i]) continue;
      familyOf(i, row);
      for (size_t b = 0; b < row.neighbours.size(); ++b) {
        family.neighbours[size_t(family.offsets[i]) + b] = row.neighbours[b];
        family.weight[size_t(family.offsets[i]) + b] = stencil.weight[size_t(row.stencil_index[b])];
        result.stencil_index[size_t(family.offsets[i]) + b] = uint16_t(row.stencil_index[b]);
      }
    }
  }
  return result;
}

std::array<long long, 3> fftGridSize(const std::array<long long, 3>& dims, bool only_2_and_3) {
  std::array<long long, 3> size{};
  for (int k = 0; k < 3; ++k) {
    long long m = std::max(1LL, dims[k]);
    for (;; ++m) {
      long long r = m;
      for (long long p : {2, 3, 5}) {
        if (p == 5 && only_2_and_3) break;
        while (r % p == 0) r /= p;
      }
      if (r == 1) break;
    }
    size[k] = m;
  }
  return size;
}

std::array<long long, 3> preconditionerLattice(const std::array<long long, 3>& dims, int radius) {
  auto padded = dims;
  for (auto& d : padded) d += std::max((d + 3) / 4, 2LL * radius);
  return padded;
}

double latticeFftGridBytes(const std::array<long long, 3>& dims, int radius, bool circulant) {
  auto bytes = [](const std::array<long long, 3>& lattice, bool only_2_and_3, int grids, int spectra) {
    const auto size = fftGridSize(lattice, only_2_and_3);
    const double real = double(size[0]) * double(size[1]) * double(size[2]);
    const double half = double(size[0] / 2 + 1) * double(size[1]) * double(size[2]);
    return grids * (8 * real + 16 * half) + spectra * 8 * half;
  };
  // The operator: 4 grids and spectra, 9 kernel half-spectra (6 bond, 3
  // dilatation); the circulant preconditioner: 3 grids, 9 half-spectra while
  // it is built, 6 kept; the reflected one: a grid and 3 symbols of the
  // lattice's size; the site → point map.
  const double cells = double(dims[0]) * double(dims[1]) * double(dims[2]);
  return bytes(dims, false, 4, 9) +
         (circulant ? bytes(preconditionerLattice(dims, radius), true, 3, 9) : 4 * 8 * cells) + 4 * cells;
}

}  // namespace obm::pd
