#include "coupling_problem.hpp"

#include <array>
#include <iomanip>
#include <numeric>
#include <random>

#include "obm/errors.hpp"
#include "obm/log.hpp"

namespace obm::coordinator {
namespace {

using sdk::Role;

}  // namespace

CouplingProblem::CouplingProblem(protocol::CoordinatorLink& link, const protocol::PeerInfo& nonlocal,
                                 const protocol::PeerInfo& local, GradientSource gradient_source)
    : link_(link),
      weights_(nonlocal.cloud.weights),
      n_nonlocal_(nonlocal.control_count),
      n_local_(local.control_count),
      nonlocal_adjoint_(nonlocal.has_adjoint),
      local_adjoint_(local.has_adjoint),
      gradient_source_(gradient_source),
      nonlocal_sites_(nonlocal.control_sites),
      local_sites_(local.control_sites),
      can_substitute_(nonlocal.can_evaluate && local.can_evaluate) {
  for (double w : weights_) value_weights_.insert(value_weights_.end(), {w, w, w});
}

std::map<Role, sdk::ForwardResult> CouplingProblem::forward(const protocol::PerRole& controls) {
  adaptSolveTolerance();
  for (const auto& [role, v] : controls) ++forward_solves_[role == Role::kNonlocal ? 0 : 1];
  return link_.forward(controls);
}

void CouplingProblem::noteIterate(const Evaluation& iterate) {
  if (!(iterate.displacement_scale > 0) || iterate.d_nonlocal.size() != iterate.d_local.size()) return;
  std::vector<double> difference(iterate.d_nonlocal.size());
  for (size_t k = 0; k < difference.size(); ++k) difference[k] = iterate.d_nonlocal[k] - iterate.d_local[k];
  best_mismatch_ = std::min(best_mismatch_, rms(difference) / iterate.displacement_scale);
}

void CouplingProblem::adaptSolveTolerance() {
  if (solve_tolerance_factor_ <= 0) return;
  double wanted = std::min(loosest_solve_tolerance_, solve_tolerance_factor_ * best_mismatch_);
  wanted = std::pow(10.0, std::floor(std::log10(wanted)));  // one request per decade, not per iterate
  if (wanted == requested_tolerance_) return;
  link_.setSolveTolerance({{Role::kNonlocal, wanted}, {Role::kLocal, wanted}});
  obm::log::info() << "inexact solves: the participants' iterative solves stop at relative residual " << wanted
                   << " (the models differ by " << best_mismatch_ << " of the displacement scale)";
  requested_tolerance_ = wanted;
}

protocol::PerRole CouplingProblem::adjoint(const protocol::PerRole& seeds) {
  adaptSolveTolerance();
  for (const auto& [role, v] : seeds) ++adjoint_solves_[role == Role::kNonlocal ? 0 : 1];
  return link_.adjoint(seeds);
}

protocol::CoordinatorLink::Batch CouplingProblem::overlapValuesBatch(const protocol::CoordinatorLink::Batch& controls) {
  adaptSolveTolerance();
  for (const auto& [role, vectors] : controls)
    forward_solves_[role == Role::kNonlocal ? 0 : 1] += static_cast<long>(vectors.size());  // a batch of k counts k
  return link_.forwardBatch(controls);
}

void CouplingProblem::countEarlierSolves(long forward, long adjoint) {
  for (long& count : forward_solves_) count += forward;
  for (long& count : adjoint_solves_) count += adjoint;
}

bool CouplingProblem::canSubstitute() const { return can_substitute_; }

std::vector<double> CouplingProblem::substitutionControls() {
  if (!can_substitute_) throw ConfigError("the substitution start needs both participants to evaluate their fields at points");
  protocol::PerRole fields;
  try {
    fields = link_.evaluate({{Role::kNonlocal, local_sites_.coordinates}, {Role::kLocal, nonlocal_sites_.coordinates}});
  } catch (const ConfigError& e) {
    throw ConfigError(std::string("substitution start: ") + e.what() +
                      "; each model's body must cover the other's control sites, or set coordinator.start = 'zero'");
  }
  std::vector<double> controls = fields[Role::kLocal];  // the FE field at the PD control sites
  const auto& at_local_sites = fields[Role::kNonlocal];
  controls.insert(controls.end(), at_local_sites.begin(), at_local_sites.end());
  return controls;
}

std::vector<std::vector<double>> CouplingProblem::rigidMotionControls() const {
  const std::array<std::pair<const sdk::OverlapCloud*, size_t>, 2> sides{
      std::pair{&nonlocal_sites_, n_nonlocal_}, std::pair{&local_sites_, n_local_}};
  std::array<double, 3> centroid{0, 0, 0};
  size_t sites = 0;
  for (auto [cloud, count] : sides) {
    if (3 * cloud->size() != count || count == 0) return {};
    for (size_t i = 0; i < cloud->size(); ++i)
      for (int a = 0; a < 3; ++a) centroid[a] += cloud->coordinates[3 * i + a];
    sites += cloud->size();
  }
  for (double& c : centroid) c /= static_cast<double>(sites);
  std::vector<std::vector<double>> motions(6);
  for (int k = 0; k < 6; ++k) {
    std::vector<double>& v = motions[k];
    for (auto [cloud, count] : sides)
      for (size_t i = 0; i < cloud->size(); ++i) {
        const double r[3] = {cloud->coordinates[3 * i] - centroid[0], cloud->coordinates[3 * i + 1] - centroid[1],
                             cloud->coordinates[3 * i + 2] - centroid[2]};
        double u[3] = {0, 0, 0};
        if (k < 3) {
          u[k] = 1;  // translation
        } else {     // rotation about axis a = k − 3: e_a × r
          const int a = k - 3, b = (a + 1) % 3, c = (a + 2) % 3;
          u[b] = -r[c];
          u[c] = r[b];
        }
        v.insert(v.end(), u, u + 3);
      }
    const double size = rms(v);
    if (!(size > 0)) return {};
    for (double& x : v) x /= size;
  }
  return motions;
}

std::vector<double> CouplingProblem::regularizationWeights(double alpha) const {
  double overlap_volume = 0;
  for (double w : weights_) overlap_volume += w;
  std::vector<double> lambda;
  for (auto [sites, count] : {std::pair{&nonlocal_sites_, n_nonlocal_}, std::pair{&local_sites_, n_local_}}) {
    double total = 0;
    for (double w : sites->weights) total += w;
    const bool measured = 3 * sites->size() == count && total > 0;
    for (size_t j = 0; j < count; ++j) {
      // Each site's three controls share its measure; without announced
      // sites (a participant need not have 3 controls per site) every control
      // weighs the same, with the same total.
      const double share = measured ? sites->weights[j / 3] / total : 3.0 / static_cast<double>(count);
      lambda.push_back(alpha * overlap_volume * share);
    }
  }
  return lambda;
}

protocol::PerRole CouplingProblem::split(const std::vector<double>& controls) const {
  return {{Role::kNonlocal, {controls.begin(), controls.begin() + static_cast<long>(n_nonlocal_)}},
          {Role::kLocal, {controls.begin() + static_cast<long>(n_nonlocal_), controls.end()}}};
}

protocol::PerRole CouplingProblem::overlapValues(const protocol::PerRole& controls) {
  auto results = forward(controls);
  protocol::PerRole values;
  for (auto& [role, result] : results) values[role] = std::move(result.overlap_values);
  return values;
}

Evaluation CouplingProblem::evaluate(const std::vector<double>& controls, bool with_gradient) {
  auto results = forward(split(controls));
  const auto& d_n = results[Role::kNonlocal].overlap_values;
  const auto& d_l = results[Role::kLocal].overlap_values;
  Evaluation e;
  e.displacement_scale = std::max(rms(d_n), rms(d_l));
  std::vector<double> r(d_n.size());  // r = W (d_n − d_l)
  for (size_t k = 0; k < d_n.size(); ++k) {
    double diff = d_n[k] - d_l[k];
    r[k] = weights_[k / 3] * diff;
    e.J += 0.5 * diff * r[k];
  }
  for (const auto& [role, result] : results)
    for (const auto& [name, value] : result.diagnostics)
      e.diagnostics.emplace_back(protocol::CoordinatorLink::roleName(role) + "." + name, value);
  e.d_nonlocal = d_n;
  e.d_local = d_l;
  if (!with_gradient) return e;
  e.gradient = gradientFor(controls, r);
  return e;
}

std::vector<double> CouplingProblem::gradientFor(const std::vector<double>& controls,
                                                 const std::vector<double>& r) {
  auto parts = split(controls);
  std::vector<double> g_n, g_l;
  if (gradient_source_ == GradientSource::kAdjoint) {
    auto g = adjoint({{Role::kNonlocal, r}, {Role::kLocal, r}});
    g_n = std::move(g[Role::kNonlocal]);
    g_l = std::move(g[Role::kLocal]);
  } else {
    // Whichever side has an adjoint still uses it; the other is differenced.
    protocol::PerRole seeds;
    if (nonlocal_adjoint_) seeds[Role::kNonlocal] = r;
    if (local_adjoint_) seeds[Role::kLocal] = r;
    auto g = seeds.empty() ? protocol::PerRole{} : adjoint(seeds);
    g_n = nonlocal_adjoint_ ? g[Role::kNonlocal]
                            : finiteDifferenceGradient(Role::kNonlocal, parts[Role::kNonlocal], r);
    if (local_adjoint_) {
      g_l = g[Role::kLocal];
    } else {
      // d J / d ν_l = −(∂d_l/∂ν_l)ᵀ r: difference d_l and flip the sign below.
      g_l = finiteDifferenceGradient(Role::kLocal, parts[Role::kLocal], r);
    }
  }
  std::vector<double> gradient = g_n;
  for (double v : g_l) gradient.push_back(-v);
  return gradient;
}

// (∂d/∂ν)ᵀ r by central differences of one side's forward map, column by
// column. The maps are affine, so central differences are exact up to round-off.
std::vector<double> CouplingProblem::finiteDifferenceGradient(Role role,
                                                              const std::vector<double>& controls,
                                                              const std::vector<double>& r) {
  double scale = 0;
  for (double c : controls) scale = std::max(scale, std::abs(c));
  const double step = 1e-3 * (scale > 0 ? scale : 1.0);
  std::vector<double> result(controls.size());
  for (size_t k = 0; k < controls.size(); ++k) {
    std::vector<double> plus = controls, minus = controls;
    plus[k] += step;
    minus[k] -= step;
    auto up = forward({{role, plus}})[role].overlap_values;
    auto down = forward({{role, minus}})[role].overlap_values;
    double dot = 0;
    for (size_t i = 0; i < r.size(); ++i) dot += r[i] * (up[i] - down[i]) / (2 * step);
    result[k] = dot;
  }
  return result;
}

double checkGradient(CouplingProblem& problem, const std::vector<double>& controls) {
  Evaluation base = problem.evaluate(controls, true);
  std::mt19937_64 random(12345);
  std::normal_distribution<double> normal;
  double scale = 0;
  for (double c : controls) scale = std::max(scale, std::abs(c));
  double worst = 0;
  for (int trial = 0; trial < 3; ++trial) {
    std::vector<double> v(controls.size());
    for (double& c : v) c = normal(random);
    double vn = norm(v);
    for (double& c : v) c /= vn;
    double directional = std::inner_product(base.gradient.begin(), base.gradient.end(), v.begin(), 0.0);
    // J is quadratic: a central difference is exact up to round-off for any step.
    double step = 1e-2 * (scale > 0 ? scale : 1.0);
    std::vector<double> plus = controls, minus = controls;
    for (size_t k = 0; k < v.size(); ++k) plus[k] += step * v[k], minus[k] -= step * v[k];
    double fd = (problem.evaluate(plus, false).J - problem.evaluate(minus, false).J) / (2 * step);
    double error = std::abs(fd - directional) / std::max(std::abs(fd), norm(base.gradient) * 1e-12);
    worst = std::max(worst, error);
    obm::log::info() << "gradient check " << trial << ": adjoint " << std::setprecision(12)
                     << directional << ", central difference " << fd << ", relative error "
                     << std::setprecision(3) << error;
  }
  if (worst > 1e-6)
    throw NumericalError("the assembled gradient disagrees with central finite differences (relative error " +
                         std::to_string(worst) + ")");
  return worst;
}

}  // namespace obm::coordinator
