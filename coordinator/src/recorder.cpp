#include "recorder.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "obm/errors.hpp"
#include "obm/log.hpp"

namespace obm::coordinator {
namespace {

double relativeChange(const std::vector<double>& now, const std::vector<double>& before) {
  if (before.size() != now.size()) return 1.0;
  double diff = 0, size = 0;
  for (size_t k = 0; k < now.size(); ++k) {
    diff += (now[k] - before[k]) * (now[k] - before[k]);
    size += now[k] * now[k];
  }
  return size > 0 ? std::sqrt(diff / size) : (diff > 0 ? 1.0 : 0.0);
}

}  // namespace

bool FieldChangeRule::settled(const Evaluation& iterate, double J0) {
  recent_.push_back({iterate.d_nonlocal, iterate.d_local, iterate.J});
  if (recent_.size() > static_cast<size_t>(window_) + 1) recent_.pop_front();
  // Against the iterate `window` iterations back, not the previous one: a
  // method that alternates large and tiny steps must not look settled after
  // a few tiny ones. J is measured against J0, the problem's own scale: near
  // the minimum J creeps down by fractions of itself while nothing visible
  // changes.
  const Snapshot& then = recent_.front();
  last_change_ = std::max({relativeChange(iterate.d_nonlocal, then.d_n), relativeChange(iterate.d_local, then.d_l),
                           std::abs(iterate.J - then.J) / J0});
  if (recent_.size() <= static_cast<size_t>(window_)) last_change_ = std::max(last_change_, 1.0);
  return last_change_ <= tolerance_;
}

std::string FieldChangeRule::reason() const {
  return "the coupled field settled (overlap values and J within change_tolerance = " +
         (std::ostringstream() << tolerance_).str() + " of the iterate " + std::to_string(window_) + " back)";
}

Recorder::Recorder(CouplingProblem& problem, const Settings& settings, std::filesystem::path run_dir, Spent spent)
    : problem_(problem),
      run_dir_(std::move(run_dir)),
      write_checkpoint_(settings.write_checkpoint),
      evaluations_(spent.evaluations),
      change_rule_(settings.change_tolerance, settings.change_window) {}

double Recorder::scaledGradientNorm(const std::vector<double>& gradient) const {
  double sum = 0;
  for (double g : gradient) sum += (scales_.U * g / scales_.J0) * (scales_.U * g / scales_.J0);
  return std::sqrt(sum);
}

void Recorder::recordStart(const Evaluation& start, double scaled_gradient_norm) {
  if (evaluations_ > 0) ++evaluations_;  // a resumed run: the start is a new solve
  writeRow(start, scaled_gradient_norm);
}

void Recorder::record(const Evaluation& iterate, double scaled_gradient_norm) {
  ++evaluations_;
  writeRow(iterate, scaled_gradient_norm);
}

void Recorder::writeRow(const Evaluation& e, double grad_norm) {
  problem_.noteIterate(e);
  const double wall = clock_.seconds();
  const double J0 = scales_.J0, g0 = scales_.g0;
  const double change = change_rule_.lastChange();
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
  history_ << std::setprecision(12) << evaluations_ << "," << wall << "," << e.J << "," << e.J / J0 << ","
           << (grad_norm < 0 ? std::nan("") : g0 > 0 ? grad_norm / g0 : 0.0);
  for (const auto& name : diagnostic_names_) {
    double value = std::nan("");
    for (const auto& [n, v] : e.diagnostics)
      if (n == name) value = v;
    history_ << "," << value;
  }
  history_ << "," << problem_.forwardSolves() << "," << problem_.adjointSolves() << "," << change << "\n";
  history_.flush();

  std::ostringstream line;
  line << "iter " << std::setw(4) << evaluations_ << "  t=" << std::fixed << std::setprecision(2) << wall << "s"
       << std::scientific << std::setprecision(3) << "  J/J0=" << e.J / J0;
  if (g0 > 0 && grad_norm >= 0) line << "  |g|/|g0|=" << grad_norm / g0;
  line << "  solves=" << problem_.forwardSolves() << "+" << problem_.adjointSolves() << "  change=" << change;
  // The errors as the history plot shows them: relative where the solver
  // reports a relative one (error_l2_relative for error_l2), else absolute.
  auto reported = [&e](const std::string& name) {
    for (const auto& diagnostic : e.diagnostics)
      if (diagnostic.first == name) return true;
    return false;
  };
  for (const auto& [name, value] : e.diagnostics) {
    if (name.find("error") == std::string::npos) continue;
    const bool relative = name.size() > 9 && name.compare(name.size() - 9, 9, "_relative") == 0;
    if (!relative && reported(name + "_relative")) continue;
    line << "  " << name << "=" << value;
  }
  // A row of the iteration table, without the program's prefix: readers and
  // scripts look for lines that start with "iter".
  if (obm::log::enabled(obm::log::Level::kInfo)) std::cout << line.str() << std::endl;
}

void Recorder::checkpoint(const std::vector<double>& controls) const {
  if (!write_checkpoint_) return;
  auto tmp = run_dir_ / "checkpoint.txt.tmp";
  {
    std::ofstream out(tmp);
    out << "# controls after evaluation " << evaluations_ << " (best so far), physical units\n"
        << controls.size() << "\n"
        << std::setprecision(17);
    for (double c : controls) out << c << "\n";
    out << "# scales of this run (J0, displacement scale U, |g0| of the scaled problem), kept by --resume\n"
        << "scales " << scales_.J0 << " " << scales_.U << " " << scales_.g0 << "\n"
        << "# evaluations, forward and adjoint solves per side so far: a resumed run counts them in its budget\n"
        << "spent " << evaluations_ << " " << problem_.forwardSolves() << " " << problem_.adjointSolves() << "\n";
  }
  std::filesystem::rename(tmp, run_dir_ / "checkpoint.txt");
}

Checkpoint readCheckpoint(const std::filesystem::path& file, size_t expected) {
  std::ifstream in(file);
  if (!in) throw ConfigError(file.string() + ": cannot open checkpoint");
  std::string line;
  while (in.peek() == '#') std::getline(in, line);
  size_t count = 0;
  if (!(in >> count) || count != expected)
    throw ConfigError(file.string() + ": checkpoint holds " + std::to_string(count) + " controls, this run has " +
                      std::to_string(expected));
  Checkpoint checkpoint;
  checkpoint.controls.resize(count);
  for (double& c : checkpoint.controls)
    if (!(in >> c) || !std::isfinite(c)) throw ConfigError(file.string() + ": truncated or non-finite checkpoint");
  // Optional trailer lines (older checkpoints lack them): "scales J0 U g0", "spent E F A".
  std::string word;
  while (in >> word) {
    if (word[0] == '#') {
      std::getline(in, line);
      continue;
    }
    if (word == "scales") {
      Scales s;
      if (!(in >> s.J0 >> s.U >> s.g0) || !(s.J0 > 0) || !(s.U > 0) || !std::isfinite(s.J0) ||
          !std::isfinite(s.U) || !std::isfinite(s.g0) || s.g0 < 0)
        throw ConfigError(file.string() + ": malformed scales line in checkpoint");
      checkpoint.scales = s;
    } else if (word == "spent") {
      Spent s;
      if (!(in >> s.evaluations >> s.forward_solves >> s.adjoint_solves) || s.evaluations < 0 ||
          s.forward_solves < 0 || s.adjoint_solves < 0)
        throw ConfigError(file.string() + ": malformed spent line in checkpoint");
      checkpoint.spent = s;
    } else {
      throw ConfigError(file.string() + ": unexpected '" + word + "' after the controls in checkpoint");
    }
  }
  return checkpoint;
}

}  // namespace obm::coordinator
