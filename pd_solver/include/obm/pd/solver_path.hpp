#pragma once
// A PD linear-solver path, named by [pd] solver: how K_FF u_F = rhs is built
// and solved. A path is two classes, in a file of its own:
//   SolverOptions  what the path reads from [pd] and checks before a point is
//                  built: its own keys, its memory estimate, what it needs of
//                  the scene. Immutable, held by Settings.
//   SolverPath     one problem's stiffness operator, its preparation
//                  (assembly, preconditioner, factorization) and its solves.
// The problem classes call the interface only; the registry (solverPaths())
// maps the scene's word to a path. The built-in paths are listed in
// src/builtin_solver_paths.hpp; another can be registered at run time.
#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <array>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "obm/pd/bond_failure.hpp"
#include "obm/pd/discretization.hpp"
#include "obm/pd/lps_operator.hpp"
#include "obm/scene.hpp"

namespace obm::pd {

class SolverPath;

// What a path sees of its problem. The vectors are the problem's own: F is
// filled by NonlocalProblem::setup() before SolverPath::build() is called.
struct PathContext {
  const PointCloud& points;
  const Settings& settings;
  const std::vector<size_t>& free_points;    // F, in order
  const std::vector<long long>& free_index;  // point → index in F, −1 if not free
  const std::vector<char>& free_mask;        // per point: in F
  std::function<void(const std::string&)> log;  // the problem's log (rank 0 only)
};

// The size of a scene as the memory estimate sees it, before points exist.
struct MemoryShape {
  double points = 0;
  size_t free_count = 0;  // 0 before the regions are known: families only
  std::array<long long, 3> lattice_dims{1, 1, 1};
};

class SolverOptions {
 public:
  explicit SolverOptions(std::string name) : name_(std::move(name)) {}
  virtual ~SolverOptions() = default;
  const std::string& name() const { return name_; }
  // Runs on MPI ranks over PETSc: pd_solver initializes PETSc for it.
  virtual bool distributed() const { return false; }
  // Points of [[pd.boxes]] only: refused with pd.mesh.
  virtual bool needsLattice() const { return false; }
  // Upper estimate (bytes) of what the families, the operator and the solver
  // take, before anything is allocated.
  virtual double memoryBytes(const Settings& settings, const MemoryShape& shape) const = 0;
  // Why this lattice cannot be taken (a limit of the path), empty if it can.
  virtual std::string latticeRefusal(const Settings&, const std::array<long long, 3>&) const { return ""; }
  // For a memory refusal: what the estimate is made of, and a lighter path.
  virtual std::string memoryDetail(const Settings&, const std::array<long long, 3>&) const { return ""; }
  virtual std::string lighterAdvice() const { return ""; }
  // Why this path cannot carry bond failure ([pd.failure]), empty if it
  // can: a path removes broken bonds only where it says so.
  virtual std::string bondFailureRefusal() const { return "it cannot remove broken bonds"; }
  // Why this path cannot carry pd.surface_correction's point-by-point
  // influence functions, empty if it can (the bond-loop paths).
  virtual std::string surfaceCorrectionRefusal() const { return "the path does not read pd.surface_correction"; }
  virtual std::unique_ptr<SolverPath> makePath(PathContext context) const = 0;

 private:
  std::string name_;
};

// What the last solve and the preparation report (diagnostics of a run).
struct SolveStats {
  size_t iterations = 0;         // CG of the last solve; 0 with a factor
  double relative_residual = 0;  // CG's final |r|/|rhs|
  double rcond = 0;              // a factor's reciprocal condition estimate
  double condition = 0;          // power-iteration κ(K_FF), on request
};

class SolverPath {
 public:
  explicit SolverPath(PathContext context) : context_(std::move(context)) {}
  virtual ~SolverPath() = default;
  SolverPath(const SolverPath&) = delete;
  SolverPath& operator=(const SolverPath&) = delete;

  // setup(): families and the stiffness operator, with the checks of the
  // families (bond filters, load-carrying points).
  virtual void build() = 0;
  virtual const StiffnessOperator& stiffness() const = 0;
  virtual size_t bondCount(size_t i) const = 0;
  virtual size_t bondTotal() const = 0;
  virtual const std::vector<size_t>& bondsCutByFilter() const = 0;
  // Appended to the families' log line: how the operator is held.
  virtual std::string operatorSummary() const { return ""; }
  // Throws NumericalError when free points are not reached through bonds
  // from a constrained point (a floating piece: K_FF singular).
  virtual void checkConnected() const = 0;
  // Bond failure (docs/design.md §2.13): the bonds of `broken` (i < j) stop
  // carrying force, every point's weighted volume m kept. prepare() and
  // factorize() follow before the next solve. Asked only of a path whose
  // options have no bondFailureRefusal().
  virtual void removeBonds(const BondList& broken);

  // assemble(): what the first solve needs (matrix, preconditioner). Returns
  // the log line.
  virtual std::string prepare() = 0;
  // factorize(): the factorization, if the path has one; its log line, or empty.
  virtual std::string factorize() { return ""; }
  // K v on all points as the path holds K (its assembled rows or the
  // operator); the problem reads the rows of F.
  virtual Eigen::VectorXd applyRows(const Eigen::VectorXd& v) const { return stiffness().apply(v); }
  // Σ_F K_·F λ for λ zero outside F (K_CF λ of the adjoint, by symmetry).
  virtual Eigen::VectorXd applyColumns(const Eigen::VectorXd& lambda) const { return stiffness().apply(lambda); }
  // K_FF x = rhs (3|F|). `start`: the warm start of an iterative path (may
  // be null), replaced by the answer. `purpose` ("forward", "adjoint") heads
  // the path's log line of the solve.
  virtual Eigen::VectorXd solve(const Eigen::VectorXd& rhs, Eigen::VectorXd* start, const char* purpose) = 0;
  // The coordinator's accuracy request: the following solves stop at this
  // relative residual where it is looser than pd.cg_tolerance (0: that
  // again). Returns the tolerance the solves now stop at; a path that solves
  // exactly (a factor) or cannot loosen its solves keeps 0.
  virtual double relaxTolerance(double /*relative_residual*/) { return 0; }
  // Several right-hand sides at once (columns), where that is cheaper than
  // one after another (a factor: BLAS 3).
  virtual bool solvesBlocks() const { return false; }
  virtual Eigen::MatrixXd solveBlock(const Eigen::MatrixXd& rhs);
  // The assembled K_FF (lower triangle), null for a path without one.
  virtual const Eigen::SparseMatrix<double>* matrix() const { return nullptr; }
  // This process's rank (0 on the serial paths): rank 0 logs and writes.
  virtual int rank() const { return 0; }

  const SolveStats& stats() const { return stats_; }

 protected:
  const PathContext& context() const { return context_; }
  void log(const std::string& line) const {
    if (context_.log) context_.log(line);
  }
  SolveStats stats_;

 private:
  PathContext context_;
};

// A key of [pd] read by one path or a few: given with another path it is
// refused (it would be ignored), with `why` in the message.
struct PathKey {
  std::string key;
  std::string why;
};

struct SolverPathEntry {
  std::string name;         // the scene's word
  std::vector<PathKey> keys;  // the keys of [pd] this path reads
  // Reads and checks those keys from [pd] (after the refusal of the others').
  std::function<std::shared_ptr<const SolverOptions>(scene::Table& pd)> read;
};

// Every path, built-in ones first, in the order pd.solver lists them.
const std::vector<SolverPathEntry>& solverPaths();
// Adds a path (a test's, a plug-in's); throws Error for a name already taken.
void registerSolverPath(SolverPathEntry entry);
// The entry of that name; throws Error when there is none.
const SolverPathEntry& solverPath(const std::string& name);
// [pd] solver: a path's name, or "auto" (the default). For a name, that
// path's options; a key that only other paths read is refused, naming them.
// For "auto", null: chooseSolver() picks once the scene's shape is known.
std::shared_ptr<const SolverOptions> readSolver(scene::Table& pd);

// What solver = "auto" looks at, all known before a point is built (the PD
// side does not know how many evaluations a coupled run will ask for).
struct SceneShape {
  bool lattice = true;  // [[pd.boxes]]; false: the points of pd.mesh
  double points = 0;    // estimated point count (box volumes / h³, or mesh elements)
  std::array<long long, 3> lattice_dims{1, 1, 1};
  bool coupled = false;  // pd_solver serve: a forward and an adjoint solve per evaluation
  bool bond_failure = false;  // [pd.failure]: only a path that removes broken bonds
};

// Coupled scenes whose direct-path estimate (families, K_FF and its factor,
// every point counted free) is at most this many GiB go to the direct path:
// below it the factorization costs less than the CG solves it saves over a
// coupled run (docs/pd_benchmark.md, "solver = auto").
inline constexpr double kAutoDirectFactorGiB = 2.5;

struct SolverChoice {
  std::shared_ptr<const SolverOptions> solver;
  std::string reason;  // for the log: why this path
};

// The rule of solver = "auto": direct for a coupled scene with a small
// factor, else lattice_fft on a lattice, else matrix_free; a path the scene's limits
// (memory_limit_gib, the FFT grid) would refuse is passed over, and a key
// of one path (preconditioner, condition_estimate) asks for that path.
SolverChoice chooseSolver(scene::Table& pd, const Settings& settings, const SceneShape& shape);

// Helpers of the paths' memory estimates: directed bonds per point from δ/h,
// the families of the bond loop, and an assembled, factorized K_FF.
double bondsPerPoint(const Settings& settings);
double bondFamilyBytes(double points, const Settings& settings);
double assembledFactorBytes(size_t free_count, const Settings& settings);

}  // namespace obm::pd
