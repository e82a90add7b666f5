#include "coupling.hpp"

#include <nlopt.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <iomanip>
#include <iostream>
#include <numeric>
#include <random>
#include <sstream>

#include "obm/errors.hpp"
#include "obm/log.hpp"

namespace obm::coordinator {
namespace {

using sdk::Role;

// Thrown inside the NLopt callback to stop on our own (relative) criteria.
struct Converged {};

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
  for (const auto& [role, v] : controls) ++forward_solves_[role == Role::kNonlocal ? 0 : 1];
  return link_.forward(controls);
}

protocol::PerRole CouplingProblem::adjoint(const protocol::PerRole& seeds) {
  for (const auto& [role, v] : seeds) ++adjoint_solves_[role == Role::kNonlocal ? 0 : 1];
  return link_.adjoint(seeds);
}

protocol::CoordinatorLink::Batch CouplingProblem::overlapValuesBatch(const protocol::CoordinatorLink::Batch& controls) {
  for (const auto& [role, vectors] : controls)
    forward_solves_[role == Role::kNonlocal ? 0 : 1] += static_cast<long>(vectors.size());  // a batch of k counts k
  return link_.forwardBatch(controls);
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

Optimizer::Optimizer(CouplingProblem& problem, const Settings& settings, std::filesystem::path run_dir)
    : problem_(problem), settings_(settings), run_dir_(std::move(run_dir)) {}

void Optimizer::writeHistoryRow(const Evaluation& e, double grad_norm) {
  const double wall = run_time_.seconds();
  if (!history_.is_open()) {
    history_.open(run_dir_ / "history.csv");
    if (!history_) throw ConfigError((run_dir_ / "history.csv").string() + ": cannot write");
    history_ << "evaluation,wall_time_s,J,J_over_J0,grad_norm_over_initial";
    for (const auto& [name, value] : e.diagnostics) {
      diagnostic_names_.push_back(name);
      history_ << "," << name;
    }
    history_ << ",forward_solves,adjoint_solves,field_change\n";
  }
  // A row without a gradient (a substitution sweep) has grad_norm < 0: NaN.
  history_ << std::setprecision(12) << evaluations_ << "," << wall << "," << e.J << ","
           << e.J / J0_ << "," << (grad_norm < 0 ? std::nan("") : g0_ > 0 ? grad_norm / g0_ : 0.0);
  for (const auto& name : diagnostic_names_) {
    double value = std::nan("");
    for (const auto& [n, v] : e.diagnostics)
      if (n == name) value = v;
    history_ << "," << value;
  }
  history_ << "," << problem_.forwardSolves() << "," << problem_.adjointSolves() << "," << last_change_ << "\n";
  history_.flush();

  std::ostringstream line;
  line << "iter " << std::setw(4) << evaluations_ << "  t=" << std::fixed << std::setprecision(2)
       << wall << "s" << std::scientific << std::setprecision(3) << "  J/J0=" << e.J / J0_;
  if (g0_ > 0 && grad_norm >= 0) line << "  |g|/|g0|=" << grad_norm / g0_;
  line << "  solves=" << problem_.forwardSolves() << "+" << problem_.adjointSolves() << "  change=" << last_change_;
  for (const auto& [name, value] : e.diagnostics)
    if (name.find("error") != std::string::npos && name.find("relative") == std::string::npos)
      line << "  " << name << "=" << value;
  // A row of the iteration table, without the program's prefix: readers and
  // scripts look for lines that start with "iter".
  if (obm::log::enabled(obm::log::Level::kInfo)) std::cout << line.str() << std::endl;
}

bool Optimizer::settled(const Evaluation& e) {
  auto relativeChange = [](const std::vector<double>& now, const std::vector<double>& before) {
    if (before.size() != now.size()) return 1.0;
    double diff = 0, size = 0;
    for (size_t k = 0; k < now.size(); ++k) {
      diff += (now[k] - before[k]) * (now[k] - before[k]);
      size += now[k] * now[k];
    }
    return size > 0 ? std::sqrt(diff / size) : (diff > 0 ? 1.0 : 0.0);
  };
  recent_.push_back({e.d_nonlocal, e.d_local, e.J});
  if (recent_.size() > static_cast<size_t>(settings_.change_window) + 1) recent_.pop_front();
  // Against the iterate change_window iterations back, not the previous one:
  // a method that alternates large and tiny steps must not look settled
  // after a few tiny ones. J is measured against J0, the problem's own scale:
  // near the minimum J creeps down by fractions of itself while nothing
  // visible changes.
  const Snapshot& then = recent_.front();
  last_change_ = std::max({relativeChange(e.d_nonlocal, then.d_n), relativeChange(e.d_local, then.d_l),
                           std::abs(e.J - then.J) / J0_});
  if (recent_.size() <= static_cast<size_t>(settings_.change_window)) last_change_ = std::max(last_change_, 1.0);
  return last_change_ <= settings_.change_tolerance;
}

bool Optimizer::useSubstitution() const {
  if (settings_.start == "zero" || resume_scales_) return false;
  if (settings_.start == "substitution" && !problem_.canSubstitute())
    throw ConfigError("coordinator.start = 'substitution', but a participant cannot evaluate its field at the "
                      "other's control sites (it announced no control sites or can_evaluate = false); use start = 'zero'");
  return problem_.canSubstitute();
}

void Optimizer::writeCheckpoint(const std::vector<double>& controls) const {
  if (!settings_.write_checkpoint) return;
  // Written aside and renamed, so a crash never leaves half a checkpoint.
  auto tmp = run_dir_ / "checkpoint.txt.tmp";
  {
    std::ofstream out(tmp);
    out << "# controls after evaluation " << evaluations_ << " (best so far), physical units\n"
        << controls.size() << "\n"
        << std::setprecision(17);
    for (double c : controls) out << c << "\n";
    out << "# scales of this run (J0, displacement scale U, |g0| of the scaled problem), kept by --resume\n"
        << "scales " << J0_ << " " << scale_U_ << " " << g0_ << "\n";
  }
  std::filesystem::rename(tmp, run_dir_ / "checkpoint.txt");
}

std::vector<double> readCheckpoint(const std::filesystem::path& file, size_t expected,
                                   std::optional<Optimizer::Scales>* scales) {
  std::ifstream in(file);
  if (!in) throw ConfigError(file.string() + ": cannot open checkpoint");
  std::string line;
  while (in.peek() == '#') std::getline(in, line);
  size_t count = 0;
  if (!(in >> count) || count != expected)
    throw ConfigError(file.string() + ": checkpoint holds " + std::to_string(count) +
                      " controls, this run has " + std::to_string(expected));
  std::vector<double> controls(count);
  for (double& c : controls)
    if (!(in >> c) || !std::isfinite(c)) throw ConfigError(file.string() + ": truncated or non-finite checkpoint");
  // Optional trailer (older checkpoints have none): "scales J0 U g0".
  std::string word;
  while (in >> word) {
    if (word[0] == '#') { std::getline(in, line); continue; }
    Optimizer::Scales s;
    if (word != "scales" || !(in >> s.J0 >> s.U >> s.g0) || !(s.J0 > 0) || !(s.U > 0) ||
        !std::isfinite(s.J0) || !std::isfinite(s.U) || !std::isfinite(s.g0) || s.g0 < 0)
      throw ConfigError(file.string() + ": malformed scales line in checkpoint");
    if (scales) *scales = s;
    break;
  }
  return controls;
}

double Optimizer::objective(const std::vector<double>& x, std::vector<double>& grad) {
  // NLopt turns any exception from here into a generic "nlopt failure": keep
  // the real cause and stop NLopt with forced_stop instead (see run()).
  // NLopt's Luksan L-BFGS calls the objective again (about ten times, seen in
  // robust.hang) before it looks at the forced stop: once stopped, stay
  // stopped, or a hanging solver costs ten request timeouts instead of one.
  if (pending_error_ || converged_) throw nlopt::forced_stop();
  try {
    return evaluateScaled(x, grad);
  } catch (const Converged&) {
    converged_ = true;
  } catch (...) {
    pending_error_ = std::current_exception();
  }
  throw nlopt::forced_stop();
}

double Optimizer::evaluateScaled(const std::vector<double>& x, std::vector<double>& grad) {
  std::vector<double> controls(x.size());
  for (size_t k = 0; k < x.size(); ++k) controls[k] = scale_U_ * x[k];
  const bool want_gradient = !grad.empty();
  // NLopt's first call is at its start, and every restart's at the best
  // point: both were solved already. Solving them again would cost a solve
  // and repeat a history row.
  const bool repeat = sameControls(controls, last_controls_) && (!want_gradient || !last_evaluation_.gradient.empty());
  Evaluation e = repeat ? last_evaluation_ : problem_.evaluate(controls, want_gradient);
  if (!repeat) {
    ++evaluations_;
    last_controls_ = controls;
    last_evaluation_ = e;
  }
  // Tikhonov (coordinator.regularization): f = J + ½ Σ λ ν², ∇f = ∇J + λ ν.
  double f = e.J;
  for (size_t k = 0; k < lambda_.size(); ++k) {
    f += 0.5 * lambda_[k] * controls[k] * controls[k];
    if (want_gradient) e.gradient[k] += lambda_[k] * controls[k];
  }
  double grad_norm = 0;
  if (want_gradient) {
    for (size_t k = 0; k < x.size(); ++k) grad[k] = scale_U_ * e.gradient[k] / J0_;
    grad_norm = norm(grad);  // of the scaled problem, before the NLopt factor
  }
  if (!repeat) writeHistoryRow(e, grad_norm);
  if (f < best_f_) {
    best_f_ = f;
    best_J_ = e.J;
    best_controls_ = controls;
    writeCheckpoint(best_controls_);
  }
  if (e.J / J0_ <= settings_.objective_tolerance) {
    stop_reason_ = "J/J0 below objective_tolerance";
    throw Converged{};
  }
  if (want_gradient && g0_ > 0 && grad_norm / g0_ <= settings_.gradient_tolerance) {
    stop_reason_ = "|g|/|g0| below gradient_tolerance";
    throw Converged{};
  }
  for (double& g : grad) g *= nlopt_scale_;
  return nlopt_scale_ * f / J0_;
}

// Equal to round-off: controls scaled to NLopt's variables and back.
bool Optimizer::sameControls(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size() || a.empty()) return false;
  for (size_t k = 0; k < a.size(); ++k)
    if (std::abs(a[k] - b[k]) > 4 * std::numeric_limits<double>::epsilon() * std::max(std::abs(a[k]), std::abs(b[k])))
      return false;
  return true;
}

double Optimizer::scaledGradientNorm(const std::vector<double>& gradient) const {
  double sum = 0;
  for (double g : gradient) sum += (scale_U_ * g / J0_) * (scale_U_ * g / J0_);
  return std::sqrt(sum);
}

Evaluation Optimizer::begin(const std::vector<double>& initial_controls, bool with_gradient) {
  run_time_.restart();
  if (initial_controls.size() != problem_.controlCount()) throw ConfigError("initial controls have the wrong size");
  // Scales from the data: J0 and the displacement magnitude in the overlap.
  Evaluation first = problem_.evaluate(initial_controls, with_gradient);
  evaluations_ = 0;
  J0_ = first.J > 0 ? first.J : 1.0;
  auto values = problem_.split(initial_controls);
  scale_U_ = std::max({first.displacement_scale, rms(values[sdk::Role::kNonlocal]),
                       rms(values[sdk::Role::kLocal])});
  if (!(scale_U_ > 0)) scale_U_ = 1.0;
  if (resume_scales_) {
    J0_ = resume_scales_->J0;
    scale_U_ = resume_scales_->U;
    obm::log::info() << "keeping the scales of the resumed run (J0 = " << J0_ << ", U = " << scale_U_
                     << ")";
  }
  best_J_ = first.J;
  best_controls_ = initial_controls;
  lambda_ = problem_.regularizationWeights(settings_.regularization);
  best_f_ = first.J;
  for (size_t k = 0; k < lambda_.size(); ++k) best_f_ += 0.5 * lambda_[k] * initial_controls[k] * initial_controls[k];
  const double g_first = scaledGradientNorm(first.gradient);
  if (!first.gradient.empty()) g0_ = resume_scales_ && resume_scales_->g0 > 0 ? resume_scales_->g0 : g_first;
  writeHistoryRow(first, g_first);
  last_controls_ = initial_controls;
  last_evaluation_ = first;
  return first;
}

OptimizationResult Optimizer::nothingToOptimize(const std::vector<double>& initial_controls) const {
  OptimizationResult result;
  result.J0 = resume_scales_ ? J0_ : 0.0;
  result.controls = initial_controls;
  result.stop_reason = "J = 0 at the start: nothing to optimize";
  return result;
}

OptimizationResult Optimizer::run(std::vector<double> initial_controls) {
  const size_t n = problem_.controlCount();
  Evaluation first = begin(initial_controls, problem_.gradientSource() != GradientSource::kNone);
  if (first.J == 0) return nothingToOptimize(initial_controls);
  OptimizationResult result;
  result.J0 = resume_scales_ ? J0_ : first.J;
  // NLopt's L-BFGS (Luksan) stops on a fixed absolute test, max |g_k| <= 1e-6.
  // Scaling f so that this test means max |g_k| / max |g0_k| <= gradient_tolerance
  // puts the stop where the scene wants it.
  if (!first.gradient.empty()) {
    double g0_max = 0;
    for (double g : first.gradient) g0_max = std::max(g0_max, std::abs(scale_U_ * g / J0_));
    // Bounded, so that an unreachable tolerance cannot overflow f.
    if (g0_max > 0) nlopt_scale_ = std::clamp(1e-6 / (settings_.gradient_tolerance * g0_max), 1.0, 1e10);
  }

  const bool derivative_free = problem_.gradientSource() == GradientSource::kNone;
  // The substitution start, when the participants can evaluate: L-BFGS then
  // starts from its result (best_controls_).
  if (useSubstitution()) substitutionStart(initial_controls, first);
  nlopt::opt opt(derivative_free ? nlopt::LN_BOBYQA : nlopt::LD_LBFGS, static_cast<unsigned>(n));
  opt.set_min_objective(
      [](const std::vector<double>& x, std::vector<double>& grad, void* self) {
        return static_cast<Optimizer*>(self)->objective(x, grad);
      },
      this);
  opt.set_xtol_rel(settings_.step_tolerance);
  if (!derivative_free) opt.set_vector_storage(static_cast<unsigned>(settings_.lbfgs_memory));
  else opt.set_initial_step(1.0);
  obm::log::info() << "optimizing " << n << " controls with "
                   << (derivative_free ? "NLopt LN_BOBYQA (derivative-free)" : "NLopt LD_LBFGS")
                   << (problem_.gradientSource() == GradientSource::kFiniteDifference
                           ? ", gradient by central finite differences"
                           : problem_.gradientSource() == GradientSource::kAdjoint ? ", gradient by adjoints" : "")
                   << "; scales U=" << scale_U_ << ", J0=" << J0_;

  // NLopt's L-BFGS ends on internal tests of its own that know nothing of
  // our relative tolerances; restart it from its best point until ours hold,
  // the budget is spent, or a restart makes no progress.
  bool converged = false;
  for (int restart = 0; restart < 20 && !converged && evaluations_ < settings_.max_evaluations; ++restart) {
    std::vector<double> x(n);
    for (size_t k = 0; k < n; ++k) x[k] = best_controls_[k] / scale_U_;
    const double f_before = best_f_;
    opt.set_maxeval(static_cast<int>(settings_.max_evaluations - evaluations_));
    double f = 0;
    try {
      nlopt::result status = opt.optimize(x, f);
      switch (status) {
        case nlopt::XTOL_REACHED: stop_reason_ = "step below step_tolerance"; break;
        case nlopt::FTOL_REACHED: stop_reason_ = "objective change below tolerance"; break;
        case nlopt::MAXEVAL_REACHED: stop_reason_ = "max_evaluations reached"; break;
        default: stop_reason_ = "NLopt ended with status " + std::to_string(static_cast<int>(status)); break;
      }
    } catch (const nlopt::forced_stop&) {
      // handled below: NLopt reports a stop from the callback in more than one way
    } catch (const nlopt::roundoff_limited&) {
      if (!converged_) stop_reason_ = "NLopt stopped at round-off";
    } catch (const std::runtime_error&) {
      // NLOPT_FAILURE: the line search found no decrease, i.e. J is flat to round-off.
      // NLopt also ends this way after our forced stop: then the callback's reason holds
      // (robust.unit_invariance: "J/J0 below objective_tolerance" was reported as this).
      if (!converged_) stop_reason_ = "line search found no decrease (round-off)";
    }
    if (pending_error_) std::rethrow_exception(pending_error_);
    converged = converged_;  // stop_reason_ was set by the callback
    if (!converged && !(best_f_ < f_before)) break;  // no progress: round-off reached
    if (!converged && restart + 1 < 20) obm::log::info() << "restarting NLopt from the best point (" << stop_reason_ << ")";
    // A derivative-free restart explores a smaller trust region around the best point.
    if (derivative_free) opt.set_initial_step(1e-3 * std::pow(1e-2, restart));
  }
  result.controls = best_controls_;
  result.J = best_J_;
  result.evaluations = evaluations_;
  result.stop_reason = stop_reason_;
  result.budget_exhausted = !converged && evaluations_ >= settings_.max_evaluations;
  result.wall_time = run_time_.seconds();
  return result;
}

double Optimizer::checkGradient(const std::vector<double>& controls) {
  Evaluation base = problem_.evaluate(controls, true);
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
    double fd = (problem_.evaluate(plus, false).J - problem_.evaluate(minus, false).J) / (2 * step);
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
