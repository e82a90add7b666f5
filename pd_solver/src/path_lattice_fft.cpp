// solver = "lattice_fft" (lattices only): CG on K_FF with K applied by FFT
// convolution on the lattice (LatticeLpsOperator) and a transform
// preconditioner. Its own key: preconditioner ("reflected", "circulant").
#include <algorithm>
#include <cmath>
#include <sstream>

#include "builtin_solver_paths.hpp"
#include "conjugate_gradient.hpp"
#include "floating_piece.hpp"
#include "obm/numbers.hpp"
#include "obm/pd/lattice.hpp"
#include "obm/pd/lattice_operator.hpp"
#include "obm/timing.hpp"

namespace obm::pd {
namespace {

class LatticeFftPath : public SolverPath {
 public:
  LatticeFftPath(PathContext context, PreconditionerKind preconditioner)
      : SolverPath(std::move(context)), preconditioner_(preconditioner) {}

  // The operator checks its families itself (bond filters, load-carrying points).
  void build() override { lattice_ = std::make_unique<LatticeLpsOperator>(context().points, context().settings); }
  const StiffnessOperator& stiffness() const override { return *lattice_; }
  size_t bondCount(size_t i) const override { return lattice_->bondCount(i); }
  size_t bondTotal() const override {
    return lattice_->fullCount() * lattice_->stencil().size() + lattice_->boundaryFamily().bondCount();
  }
  const std::vector<size_t>& bondsCutByFilter() const override { return lattice_->boundaryFamily().cut_by_filter; }
  void checkConnected() const override {
    checkNoFloatingPiece(context().points, [this](size_t i, auto&& visit) { lattice_->forEachNeighbour(i, visit); });
  }
  void removeBonds(const BondList& broken) override { lattice_->removeBonds(broken); }
  std::string operatorSummary() const override;
  std::string prepare() override;
  double relaxTolerance(double relative_residual) override { return cg_->relax(relative_residual); }
  Eigen::VectorXd solve(const Eigen::VectorXd& rhs, Eigen::VectorXd* start, const char* purpose) override {
    const auto transform = [this](const Eigen::VectorXd& r, Eigen::VectorXd& z) {
      lattice_->precondition(r, context().free_points, z);
    };
    return cg_->solve(rhs, start, purpose, transform, stats_);
  }

 private:
  PreconditionerKind preconditioner_;
  std::unique_ptr<LatticeLpsOperator> lattice_;
  std::unique_ptr<FreeCg> cg_;
};

std::string LatticeFftPath::operatorSummary() const {
  const auto& grid = lattice_->gridSize();
  std::ostringstream out;
  out << "; lattice FFT operator: " << lattice_->fullCount() << " full-stencil points by convolution on a " << grid[0]
      << " x " << grid[1] << " x " << grid[2] << " grid, " << lattice_->boundaryFamily().bondCount()
      << " bonds stored for the other " << context().points.size() - lattice_->fullCount() << " points";
  return out.str();
}

std::string LatticeFftPath::prepare() {
  const Stopwatch time;
  lattice_->buildPreconditioner(preconditioner_, context().free_points);
  cg_ = std::make_unique<FreeCg>(context(), *lattice_);
  std::ostringstream out;
  out << "lattice FFT operator: no matrix assembled; "
      << (preconditioner_ == PreconditionerKind::kReflected
              ? "reflected preconditioner (per component, cosine/sine transforms with the faces' conditions)"
              : "circulant preconditioner (periodic bulk operator on a padded grid)")
      << " in " << time.seconds() << " s, peak memory " << peakMemoryBytes() / kBytesPerMiB << " MiB";
  return out.str();
}

double cellCount(const std::array<long long, 3>& g) { return double(g[0]) * double(g[1]) * double(g[2]); }

class LatticeFftOptions : public SolverOptions {
 public:
  explicit LatticeFftOptions(PreconditionerKind preconditioner)
      : SolverOptions("lattice_fft"), preconditioner_(preconditioner) {}
  bool needsLattice() const override { return true; }
  // A point with a broken bond leaves the convolution and takes its row from its stored bonds.
  std::string bondFailureRefusal() const override { return ""; }
  std::string surfaceCorrectionRefusal() const override {
    return "its convolution applies one kernel to every full point, and position-aware influence functions differ "
           "from point to point";
  }
  double memoryBytes(const Settings& settings, const MemoryShape& shape) const override;
  std::string latticeRefusal(const Settings& settings, const std::array<long long, 3>& dims) const override;
  std::string memoryDetail(const Settings& settings, const std::array<long long, 3>& dims) const override {
    std::ostringstream msg;
    msg << " on a lattice of " << dims[0] << " x " << dims[1] << " x " << dims[2] << " cells (FFT grids "
        << latticeFftGridBytes(dims, stencilRadius(settings), circulant()) / kBytesPerGiB << " GiB)";
    return msg.str();
  }
  std::unique_ptr<SolverPath> makePath(PathContext context) const override {
    return std::make_unique<LatticeFftPath>(std::move(context), preconditioner_);
  }

 private:
  bool circulant() const { return preconditioner_ == PreconditionerKind::kCirculant; }
  PreconditionerKind preconditioner_;
};

double LatticeFftOptions::memoryBytes(const Settings& settings, const MemoryShape& shape) const {
  // Grids and spectra; per point the cloud, m, grid indices, D_i and the
  // CG vectors (≈ 450 bytes); bonds only for the points within the
  // stencil's radius of the lattice's faces (holes and filters add a thin
  // shell more).
  const int radius = stencilRadius(settings);
  double interior = 1;
  for (long long d : shape.lattice_dims) interior *= std::max(0.0, 1.0 - 2.0 * radius / double(std::max(1LL, d)));
  // Bonds: neighbour and stencil entry kept, the weight (8 bytes) while the
  // families are checked.
  return latticeFftGridBytes(shape.lattice_dims, radius, circulant()) + shape.points * 450 +
         shape.points * (1 - interior) * bondsPerPoint(settings) * 14;
}

std::string LatticeFftOptions::latticeRefusal(const Settings& settings, const std::array<long long, 3>& dims) const {
  // FFTW's grids are indexed by 32 bits here (and FFTW plans take int sizes).
  double largest_grid = cellCount(fftGridSize(dims));
  if (circulant())
    largest_grid =
        std::max(largest_grid, cellCount(fftGridSize(preconditionerLattice(dims, stencilRadius(settings)), true)));
  if (largest_grid < 4294967296.0) return "";
  std::ostringstream msg;
  msg << "lattice_fft on " << dims[0] << " x " << dims[1] << " x " << dims[2] << " cells needs an FFT grid of "
      << largest_grid << " cells, more than 2³²; use a larger spacing or a smaller body";
  return msg.str();
}

}  // namespace

SolverPathEntry latticeFftSolverPath() {
  return {"lattice_fft",
          {{"preconditioner", "matrix_free uses block-Jacobi"}},
          [](scene::Table& pd) {
            const bool reflected = pd.choice("preconditioner", {"reflected", "circulant"}, "reflected") == "reflected";
            return std::make_shared<const LatticeFftOptions>(reflected ? PreconditionerKind::kReflected
                                                                       : PreconditionerKind::kCirculant);
          }};
}

}  // namespace obm::pd
