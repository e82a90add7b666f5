// method = "least_squares": J is a quadratic of the controls when both
// participants are linear, so its minimizer is one dense linear
// least-squares solve. Builds ∂d/∂ν column by column from forward solves
// only (no adjoint needed), checks that the maps are affine, solves with a
// blocked QR (LAPACK) and evaluates J at the result.
//
// With linear participants d_n = d_n0 + B_n δν_n and d_l = d_l0 + B_l δν_l, so
//   J(ν0 + δν) = ½ ‖A δν − b‖²,  A = W^½ [B_n  −B_l],  b = −W^½ (d_n0 − d_l0).
// L-BFGS needs thousands of evaluations on this problem because AᵀA has a
// cluster of tiny eigenvalues (smooth modes both models reproduce alike);
// a QR factorization of A does not care. The price is one forward solve per
// control on each side (the two sides in parallel) and a dense m × n matrix.
#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <random>
#include <tuple>

#include "obm/numbers.hpp"
#include "method.hpp"
#include "obm/errors.hpp"
#include "obm/log.hpp"
#include "obm/timing.hpp"

// LAPACK (OpenBLAS's when installed). Character arguments carry gfortran's
// hidden length arguments at the end.
extern "C" {
void dgeqrf_(const int* m, const int* n, double* a, const int* lda, double* tau, double* work, const int* lwork,
             int* info);
void dormqr_(const char* side, const char* trans, const int* m, const int* n, const int* k, const double* a,
             const int* lda, const double* tau, double* c, const int* ldc, double* work, const int* lwork,
             int* info, size_t, size_t);
void dtrcon_(const char* norm, const char* uplo, const char* diag, const int* n, const double* a, const int* lda,
             double* rcond, double* work, int* iwork, int* info, size_t, size_t, size_t);
void dtrtrs_(const char* uplo, const char* trans, const char* diag, const int* n, const int* nrhs, const double* a,
             const int* lda, double* b, const int* ldb, int* info, size_t, size_t, size_t);
void dgelsy_(const int* m, const int* n, const int* nrhs, double* a, const int* lda, double* b, const int* ldb,
             int* jpvt, const double* rcond, int* rank, double* work, const int* lwork, int* info);
}

namespace obm::coordinator {
namespace {

using sdk::Role;

struct LeastSquaresSolution {
  Eigen::VectorXd x;
  int rank = 0;
  double rcond = 0;         // 1-norm reciprocal condition estimate of R (of the column-scaled A)
  double residual_sq = -1;  // ‖A x − b‖² as the QR predicts it; < 0 when not available
};

// min ‖A x − b‖ by a blocked Householder QR (dgeqrf, BLAS 3): x = R⁻¹ (Qᵀb)₁..ₙ.
// The columns are scaled to unit norm first, so that the condition estimate
// and the rank decision do not depend on how strongly each control reaches
// the overlap. When R is numerically singular (rcond below `singular`), the
// minimum-norm solution of the same problem on R, min ‖R x − (Qᵀb)₁..ₙ‖ (Q is
// orthogonal), by dgelsy (column pivoting) in place. A is overwritten; m ≥ n.
LeastSquaresSolution solveLeastSquares(Eigen::MatrixXd& A, const Eigen::VectorXd& b, double singular) {
  const int m = static_cast<int>(A.rows()), n = static_cast<int>(A.cols()), one = 1;
  if (m < n) throw NumericalError("least squares: fewer rows than unknowns");
  auto check = [](int info, const char* what) {
    if (info != 0) throw NumericalError(std::string("LAPACK ") + what + " failed (info = " + std::to_string(info) + ")");
  };
  auto workspace = [](double query) { return std::vector<double>(static_cast<size_t>(std::max(1.0, query))); };
  Eigen::VectorXd column_scale = A.colwise().norm().transpose();
  for (auto& c : column_scale) c = c > 0 ? c : 1.0;  // a zero column stays zero: rank-deficient
  A = A * column_scale.cwiseInverse().asDiagonal();

  Eigen::VectorXd tau(n), c = b;
  int info = 0, lwork = -1;
  double query = 0;
  dgeqrf_(&m, &n, A.data(), &m, tau.data(), &query, &lwork, &info);
  auto work = workspace(query);
  lwork = static_cast<int>(work.size());
  dgeqrf_(&m, &n, A.data(), &m, tau.data(), work.data(), &lwork, &info);
  check(info, "dgeqrf");
  lwork = -1;
  dormqr_("L", "T", &m, &one, &n, A.data(), &m, tau.data(), c.data(), &m, &query, &lwork, &info, 1, 1);
  work = workspace(query);
  lwork = static_cast<int>(work.size());
  dormqr_("L", "T", &m, &one, &n, A.data(), &m, tau.data(), c.data(), &m, work.data(), &lwork, &info, 1, 1);
  check(info, "dormqr");

  LeastSquaresSolution result;
  std::vector<double> trcon_work(3 * static_cast<size_t>(n));
  std::vector<int> iwork(static_cast<size_t>(n));
  dtrcon_("1", "U", "N", &n, A.data(), &m, &result.rcond, trcon_work.data(), iwork.data(), &info, 1, 1, 1);
  check(info, "dtrcon");
  Eigen::VectorXd rhs = c.head(n);
  if (result.rcond >= singular) {
    dtrtrs_("U", "N", "N", &n, &one, A.data(), &m, rhs.data(), &n, &info, 1, 1, 1);
    check(info, "dtrtrs");
    result.rank = n;
    result.residual_sq = c.tail(m - n).squaredNorm();
  } else {
    // R sits in the top n rows of A (leading dimension m); clear the
    // Householder vectors below it and solve there, without a copy.
    A.topRows(n).triangularView<Eigen::StrictlyLower>().setZero();
    std::vector<int> pivots(static_cast<size_t>(n), 0);
    lwork = -1;
    dgelsy_(&n, &n, &one, A.data(), &m, rhs.data(), &n, pivots.data(), &singular, &result.rank, &query, &lwork,
            &info);
    work = workspace(query);
    lwork = static_cast<int>(work.size());
    dgelsy_(&n, &n, &one, A.data(), &m, rhs.data(), &n, pivots.data(), &singular, &result.rank, work.data(),
            &lwork, &info);
    check(info, "dgelsy");
  }
  result.x = rhs.cwiseQuotient(column_scale);
  return result;
}

struct LeastSquaresOptions : MethodOptions {
  double memory_gib = 8;  // refuse a dense ∂d/∂ν larger than this
  double rcond = 1e-13;   // directions of the column-scaled A weaker than this · σ_max are dropped
  long batch_size = 32;   // control vectors per batched forward request
};

// Declared as every method is (cgls.cpp alike): the class, then its run() reading the run's parts.
class LeastSquaresMethod : public MethodWithOptions<LeastSquaresOptions> {
 public:
  using MethodWithOptions::MethodWithOptions;
  OptimizationResult run(CoupledRun& run, const std::vector<double>& initial) override;
};

OptimizationResult LeastSquaresMethod::run(CoupledRun& run, const std::vector<double>& initial) {
  CouplingProblem& problem = run.problem();
  const Settings& settings = run.settings();
  const size_t n = problem.controlCount(), n_n = problem.nonlocalControlCount(), n_l = n - n_n;
  const size_t m = 3 * problem.weights().size();
  // Refused before anything is allocated or requested.
  if (m < n)
    throw ConfigError("coordinator.method = 'least_squares': " + std::to_string(m) + " overlap values for " +
                      std::to_string(n) + " controls, the minimizer is not unique");
  const double gib = 8.0 * static_cast<double>(m) * static_cast<double>(n) / kBytesPerGiB;
  if (gib > options_.memory_gib)
    throw ConfigError("coordinator.method = 'least_squares' needs a dense " + std::to_string(m) + " x " +
                      std::to_string(n) + " matrix (" + std::to_string(gib) +
                      " GiB), above coordinator.least_squares.memory_gib = " + std::to_string(options_.memory_gib) +
                      "; use method = 'subspace'");
  if (m > static_cast<size_t>(std::numeric_limits<int>::max()))
    throw ConfigError("coordinator.method = 'least_squares': problem too large for LAPACK's 32-bit sizes");

  const bool with_gradient = problem.gradientSource() == GradientSource::kAdjoint;
  Evaluation first = run.begin(initial, with_gradient);
  if (first.J == 0) return run.nothingToOptimize(initial);
  Recorder& recorder = run.recorder();
  auto parts = problem.split(initial);

  Eigen::VectorXd sqrt_w(static_cast<Eigen::Index>(m));
  for (size_t k = 0; k < m; ++k) sqrt_w[static_cast<Eigen::Index>(k)] = std::sqrt(problem.valueWeights()[k]);
  auto view = [](const std::vector<double>& v) {
    return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
  };
  const Eigen::VectorXd d_n0 = view(first.d_nonlocal), d_l0 = view(first.d_local);
  const Eigen::VectorXd b = -sqrt_w.cwiseProduct(d_n0 - d_l0);
  // The map is affine, so the step only decides how far the differences
  // stand above round-off: one control moves a few of the m values, hence
  // the overlap's whole norm rather than its rms.
  const double s = std::sqrt(static_cast<double>(m)) * run.U();
  std::mt19937_64 random(2026);
  std::normal_distribution<double> normal;
  auto randomControls = [&] {
    std::vector<double> v(n);
    for (double& c : v) c = normal(random) * s;
    return v;
  };
  auto shifted = [&](const std::vector<double>& v, double sign) {
    std::vector<double> x = initial;
    for (size_t k = 0; k < n; ++k) x[k] += sign * v[k];
    return x;
  };

  // Before n rounds are spent: an affine map takes the midpoint of ν0 ± v to
  // the midpoint of the answers. Checked per side, so the message names it.
  {
    const std::vector<double> v = randomControls();
    Evaluation plus = problem.evaluate(shifted(v, +1), false), minus = problem.evaluate(shifted(v, -1), false);
    for (auto [name, up, down, base] : {std::tuple{"nonlocal", &plus.d_nonlocal, &minus.d_nonlocal, &d_n0},
                                        std::tuple{"local", &plus.d_local, &minus.d_local, &d_l0}}) {
      const double curvature = (view(*up) + view(*down) - 2 * *base).norm();
      const double slope = (view(*up) - view(*down)).norm();
      if (!(curvature <= 1e-8 * positiveFloor(slope)))
        throw NumericalError(std::string("coordinator.method = 'least_squares': the ") + name +
                             " participant's overlap values are not affine in its controls (midpoint test: " +
                             std::to_string(curvature / slope) + " relative); use method = 'lbfgs'");
    }
  }

  // Columns of A by forward solves at ν0 + s e_k, both sides at once.
  const size_t rounds = std::max(n_n, n_l);
  obm::log::info() << "least squares over " << n << " controls: " << rounds
                   << " forward rounds (both sides at once), then a QR of a " << m << " x " << n << " matrix ("
                   << std::fixed << std::setprecision(2) << gib << " GiB)" << std::defaultfloat
                   << "; max_evaluations and the tolerances do not apply";
  Eigen::MatrixXd A(static_cast<Eigen::Index>(m), static_cast<Eigen::Index>(n));
  const Stopwatch columns_time;
  const size_t report_every = std::max<size_t>(1, rounds / 10);
  // Batches of columns: one request per side carries `batch` unit steps,
  // solved by the participant as one block of right-hand sides. A batch is
  // also kept below 64 MiB per message.
  const size_t largest = std::max({m, n_n, n_l});
  const size_t batch = std::max<size_t>(
      1, std::min<size_t>(static_cast<size_t>(options_.batch_size), (64u << 20) / (8 * largest)));
  size_t done = 0, next_report = report_every;
  for (size_t k0 = 0; k0 < rounds; k0 += batch) {
    const size_t k1 = std::min(rounds, k0 + batch);
    protocol::CoordinatorLink::Batch request;
    for (size_t k = k0; k < k1; ++k) {
      if (k < n_n) (request[Role::kNonlocal].emplace_back(parts[Role::kNonlocal]))[k] += s;
      if (k < n_l) (request[Role::kLocal].emplace_back(parts[Role::kLocal]))[k] += s;
    }
    auto values = problem.overlapValuesBatch(request);
    for (size_t k = k0; k < k1; ++k) {
      const auto column = static_cast<Eigen::Index>(k);
      if (k < n_n) A.col(column) = sqrt_w.cwiseProduct(view(values[Role::kNonlocal][k - k0]) - d_n0) / s;
      if (k < n_l)
        A.col(static_cast<Eigen::Index>(n_n) + column) =
            -sqrt_w.cwiseProduct(view(values[Role::kLocal][k - k0]) - d_l0) / s;
    }
    done = k1;
    if (done >= next_report || done == rounds) {
      next_report += report_every;
      const double t = columns_time.seconds();
      obm::log::info() << "least squares: " << done << " / " << rounds << " forward rounds (batches of "
                       << batch << "), " << std::fixed << std::setprecision(1) << t << " s, about "
                       << t / static_cast<double>(done) * static_cast<double>(rounds - done) << " s to go"
                       << std::defaultfloat;
    }
  }

  // The columns themselves: a random combination of all controls against
  // what they predict. The misfit also measures the noise in A.
  const std::vector<double> v = randomControls();
  Evaluation measured = problem.evaluate(shifted(v, +1), false);
  const Eigen::VectorXd change = A * view(v);
  const Eigen::VectorXd actual = sqrt_w.cwiseProduct(view(measured.d_nonlocal) - view(measured.d_local)) + b;
  const double affine_error = (change - actual).norm() / positiveFloor(change.norm());
  obm::log::info() << "least squares: affine check, relative misfit " << std::scientific
                   << std::setprecision(2) << affine_error << std::defaultfloat;
  if (!(affine_error <= 1e-6))
    throw NumericalError("coordinator.method = 'least_squares': the participants' overlap values are not affine "
                         "in the controls (a random combination of controls misses the prediction by " +
                         std::to_string(affine_error) + " relative); use method = 'lbfgs'");

  const Stopwatch qr_time;
  // Directions weaker than the noise in A are not determined by it.
  const double threshold = std::max(options_.rcond, 10 * affine_error);
  // Tikhonov: ½ Σ λ_k (ν0 + δν)_k² as n more rows, √λ δν ≈ −√λ ν0. Every
  // control then costs something, so none can grow where the overlap does
  // not see it (the Γ_c checkerboard), and R is no longer near-singular.
  Eigen::VectorXd rhs = b;
  const std::vector<double>& lambda = run.tikhonovWeights();
  if (settings.regularization > 0) {
    const Eigen::VectorXd sqrt_lambda =
        Eigen::Map<const Eigen::VectorXd>(lambda.data(), static_cast<Eigen::Index>(n)).cwiseSqrt();
    Eigen::MatrixXd augmented(static_cast<Eigen::Index>(m + n), static_cast<Eigen::Index>(n));
    augmented.topRows(static_cast<Eigen::Index>(m)) = A;
    augmented.bottomRows(static_cast<Eigen::Index>(n)) = sqrt_lambda.asDiagonal();
    A = std::move(augmented);
    rhs.resize(static_cast<Eigen::Index>(m + n));
    rhs.head(static_cast<Eigen::Index>(m)) = b;
    rhs.tail(static_cast<Eigen::Index>(n)) = -sqrt_lambda.cwiseProduct(view(initial));
    obm::log::info() << "least squares with Tikhonov weight " << settings.regularization;
  }
  LeastSquaresSolution solution = solveLeastSquares(A, rhs, threshold);
  const double solve_time = qr_time.seconds();
  A.resize(0, 0);
  std::vector<double> optimum = initial;
  for (size_t k = 0; k < n; ++k) optimum[k] += solution.x[static_cast<Eigen::Index>(k)];
  obm::log::info() << "least squares: QR (LAPACK dgeqrf) in " << std::fixed << std::setprecision(2)
                   << solve_time << " s, numerical rank " << solution.rank << " of " << n << ", condition estimate "
                   << std::scientific << std::setprecision(2) << "kappa_1(R) ~ " << 1.0 / positiveFloor(solution.rcond)
                   << " (R of the column-scaled A)" << std::defaultfloat;
  if (solution.rank < static_cast<int>(n))
    obm::log::info() << n - static_cast<size_t>(solution.rank) << " of " << n
                     << " directions of the controls are weaker than " << threshold
                     << " x the strongest (coordinator.least_squares.rcond, or the noise in A) and were left out "
                        "(minimum-norm step from the start); if that is many, the overlap does not determine the "
                        "controls: widen it";
  else if (affine_error * 1.0 / solution.rcond > 1e-3)
    obm::log::warning() << "the noise in A (" << affine_error << ") times its condition ("
                        << 1.0 / solution.rcond << ") leaves fewer than three digits in the controls";
  Evaluation last = problem.evaluate(optimum, with_gradient);
  // With Tikhonov the optimality condition is ∇J + λ ν = 0: that is the gradient reported.
  if (!last.gradient.empty() && settings.regularization > 0) {
    for (size_t k = 0; k < n; ++k) last.gradient[k] += lambda[k] * optimum[k];
  }
  recorder.record(last, recorder.scaledGradientNorm(last.gradient));
  if (solution.residual_sq >= 0)
    obm::log::info() << "least squares: J at the result " << std::scientific << std::setprecision(6)
                     << last.J << (settings.regularization > 0 ? ", J + Tikhonov term" : "") << " predicted by the QR "
                     << 0.5 * solution.residual_sq << std::defaultfloat;
  // A minimizer can buy the last bit of J with controls the overlap barely
  // sees: measured on the bar, a checkerboard of ±3 mm on Γ_c (the FE values
  // are sampled at element centres, where Q1 cannot see it) against 1e-2 mm
  // displacements. J is right, the nodal fields near Γ_c are not.
  {
    const double field_scale = std::max(rms(last.d_nonlocal), rms(last.d_local));
    auto sides = problem.split(optimum);
    for (auto [role, name] : {std::pair{Role::kNonlocal, "nonlocal"}, std::pair{Role::kLocal, "local"}}) {
      const double size = rms(sides[role]);
      obm::log::info() << name << " controls: rms " << size << ", " << size / field_scale
                       << " x the overlap displacements";
      if (size > 10 * field_scale)
        obm::log::warning() << "the " << name << " controls (rms " << size
                            << ") are " << size / field_scale << " times the overlap displacements (rms " << field_scale
                            << "): the minimizer uses directions the overlap barely sees, and the " << name
                            << " fields next to its controls are not physical; set coordinator.regularization "
                               "(1e-7 on the prenotched bar) to give them a cost";
    }
  }
  if (!(last.J <= first.J))
    throw NumericalError("coordinator.method = 'least_squares': J at the computed minimizer (" +
                         std::to_string(last.J) + ") exceeds J at the start (" + std::to_string(first.J) +
                         "); the columns do not describe the participants");

  recorder.checkpoint(optimum);
  return run.result(optimum, last.J,
                    "least-squares minimizer (" + std::to_string(rounds) + " forward rounds, rank " +
                        std::to_string(solution.rank) + " of " + std::to_string(n) + ")",
                    true);
}

}  // namespace

MethodKind leastSquaresMethod() {
  // A table of this method's names and keys; lbfgs.cpp's is alike in shape only.
  return builtInMethod<LeastSquaresMethod, LeastSquaresOptions>(
      "least_squares", "the exact minimizer: dense ∂d/∂ν by forward solves, then one QR",
      {"memory_gib", "rcond", "batch_size"},
      {{"memory_gib", "least_squares_memory_gib"},
       {"rcond", "least_squares_rcond"},
       {"batch_size", "batch_size"}},
      [](MethodTable& source, LeastSquaresOptions& options) {
        options.memory_gib = source.positiveNumber("memory_gib", options.memory_gib);
        options.rcond = source.positiveNumber("rcond", options.rcond);
        if (options.rcond >= 1) source.fail("rcond", "must be below 1");
        options.batch_size = source.positiveInteger("batch_size", options.batch_size);
      });
}

}  // namespace obm::coordinator
