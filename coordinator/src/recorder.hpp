#pragma once
// What a coupled run leaves behind while it runs, whatever the method:
// history.csv (one row per iterate), the console's "iter" lines,
// checkpoint.txt (the best controls so far, the run's scales and what it
// spent), and the stopping rule every method shares (FieldChangeRule).
#include <deque>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include "coupling_problem.hpp"
#include "obm/timing.hpp"

namespace obm::coordinator {

// The scales that make the methods unit-free: J0 (J at the start), U (a
// displacement scale from the data) and |g0| (the first gradient of the
// scaled problem, 0 when none). A resumed run keeps those of the run it
// resumes, so that its relative tolerances mean the same thing.
struct Scales {
  double J0 = 1, U = 1, g0 = 0;
};

// What a run spent before it was stopped: a resumed run counts it in its
// budget (max_evaluations is per run, not per process) and in its history.
struct Spent {
  long evaluations = 0, forward_solves = 0, adjoint_solves = 0;
};

struct Checkpoint {
  std::vector<double> controls;  // physical units
  std::optional<Scales> scales;  // absent in the oldest checkpoints
  std::optional<Spent> spent;    // absent in checkpoints written before 0.2.0
};

// Reads checkpoint.txt; refuses one of another size, truncated or not finite.
Checkpoint readCheckpoint(const std::filesystem::path& file, size_t expected_controls);

// The rule a user reads: the coupled field has settled when the overlap
// values of both sides (relative to their size) and J (relative to J0)
// differ from those of the iterate `window` accepted iterates back by at
// most `tolerance`. Methods feed it their accepted iterates only, never
// line-search trial points.
class FieldChangeRule {
 public:
  FieldChangeRule(double tolerance, long window) : tolerance_(tolerance), window_(window) {}
  // Adds an accepted iterate; true when the field has settled.
  bool settled(const Evaluation& iterate, double J0);
  // The iterates so far are forgotten: a method that continues another
  // (from the substitution start) must settle by itself.
  void restart() { recent_.clear(); }
  // The change the last iterate measured (1 until `window` iterates are in).
  double lastChange() const { return last_change_; }
  std::string reason() const;

 private:
  struct Snapshot {
    std::vector<double> d_n, d_l;
    double J = 0;
  };
  double tolerance_;
  long window_;
  std::deque<Snapshot> recent_;
  double last_change_ = 1;
};

class Recorder {
 public:
  Recorder(CouplingProblem& problem, const Settings& settings, std::filesystem::path run_dir, Spent spent = {});

  const std::filesystem::path& runDir() const { return run_dir_; }
  void restartClock() { clock_.restart(); }
  double seconds() const { return clock_.seconds(); }
  const Scales& scales() const { return scales_; }
  void setScales(const Scales& scales) { scales_ = scales; }
  // |g| of the scaled problem (controls / U, J / J0) for a gradient in physical units.
  double scaledGradientNorm(const std::vector<double>& gradient) const;

  // The start's row: evaluation 0 of a fresh run, or the next number after
  // the ones a resumed run had spent.
  void recordStart(const Evaluation& start, double scaled_gradient_norm);
  // A new iterate's row; `scaled_gradient_norm` < 0 when it has no gradient.
  void record(const Evaluation& iterate, double scaled_gradient_norm);
  long evaluations() const { return evaluations_; }

  // The best controls so far, written aside and renamed (never half a file).
  void checkpoint(const std::vector<double>& controls) const;
  FieldChangeRule& changeRule() { return change_rule_; }

 private:
  void writeRow(const Evaluation& e, double scaled_gradient_norm);

  CouplingProblem& problem_;
  std::filesystem::path run_dir_;
  bool write_checkpoint_;
  Stopwatch clock_;
  Scales scales_;
  long evaluations_;
  std::ofstream history_;
  std::vector<std::string> diagnostic_names_;
  FieldChangeRule change_rule_;
};

}  // namespace obm::coordinator
