#pragma once
// Families on a regular lattice without a kd-tree: every point sees the same
// stencil of lattice offsets, cut only by the body's surface, holes and bond
// filters. A point whose family is the whole stencil is "full": the lattice
// FFT operator treats it by convolution and stores no bond for it.
#include <array>
#include <cstdint>
#include <vector>

#include "obm/pd/bond_failure.hpp"
#include "obm/pd/family.hpp"

namespace obm::pd {

struct Stencil {
  std::vector<std::array<int, 3>> offset;  // lattice offsets, increasing flat order (z, y, x)
  std::vector<Vec3> xi;                     // h · offset
  std::vector<double> weight;               // ω(|ξ|) V fraction(|ξ|), V = h³
  double m = 0;                             // weighted volume of a full family, Σ weight |ξ|²
  int radius = 0;                           // largest |offset component|
  size_t size() const { return offset.size(); }
};

// The largest lattice offset a family can reach: ⌊reach · (1 + 1e-12) / h⌋.
int stencilRadius(const Settings& settings);

// The offsets with a non-zero bond weight, with the same membership rule as
// buildFamilies' radius search (reach · (1 + 1e-12)).
Stencil buildStencil(const Settings& settings);

// Site → point map of a lattice cloud (4 bytes per lattice cell), for
// finding a point's neighbour at a lattice offset.
class LatticeSites {
 public:
  // Throws Error when the cloud carries no lattice.
  explicit LatticeSites(const PointCloud& points);
  // The point at point i's cell + offset; −1 outside the lattice or the body.
  int32_t neighbour(size_t i, const std::array<int, 3>& offset) const;

 private:
  const LatticeGrid& lattice_;
  std::vector<int32_t> point_at_;
};

struct LatticeFamilies {
  // CSR over all points, sorted neighbours, weights and m as buildFamilies
  // gives them. With `compact`, full points have empty ranges (their family
  // is the stencil); m is filled for every point.
  Family family;
  std::vector<uint16_t> stencil_index;  // per stored bond: its entry in the stencil
  std::vector<char> full;  // family is the whole stencil, no bond cut
  size_t full_count = 0;
};

// Throws ConfigError for a bond filter that cuts no bond (as buildFamilies).
// Runs on all OpenMP threads. The bonds of `broken` (pairs i < j, sorted)
// are left out as a filter's are, so their points are not full; m is then
// the sum over the bonds kept (bond failure keeps the m from before).
LatticeFamilies buildLatticeFamilies(const PointCloud& points, const Settings& settings,
                                     const Stencil& stencil, const LatticeSites& sites, bool compact,
                                     const BondList* broken = nullptr);

// FFT grid size used for a lattice of `dims` cells: the next size ≥ dims[k]
// whose prime factors are 2, 3 and 5, or only 2 and 3 (measured: FFTW's
// two-thread plans for 125³ took 544 ms against 39 ms for 128³).
std::array<long long, 3> fftGridSize(const std::array<long long, 3>& dims, bool only_2_and_3 = false);

// The lattice the circulant preconditioner works on: `dims` padded by a
// quarter (at least two stencil radii) in every direction.
std::array<long long, 3> preconditionerLattice(const std::array<long long, 3>& dims, int radius);

// Bytes the lattice FFT operator allocates for its grids and spectra on a
// lattice of `dims` cells (without the per-point and per-bond data).
double latticeFftGridBytes(const std::array<long long, 3>& dims, int radius, bool circulant);

}  // namespace obm::pd
