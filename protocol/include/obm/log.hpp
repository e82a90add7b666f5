#pragma once
// One logger for every program. A line is "<program>: <text>" on stdout
// (info, debug) or "<program>: warning: <text>" / "<program>: error: <text>"
// on stderr, written whole and flushed, even from several threads, so that a
// run's logs interleave by lines and nothing is lost when a process dies.
// The level is OBM_LOG_LEVEL (error, warning, info, debug; default info) or
// what a program sets from its --log-level option.
//
//   obm::log::info() << "factorized in " << seconds << " s";
#include <ostream>
#include <sstream>
#include <string>

namespace obm::log {

enum class Level { kError = 0, kWarning = 1, kInfo = 2, kDebug = 3 };

void setProgram(std::string name);
const std::string& program();
void setLevel(Level level);
Level level();
bool enabled(Level level);
// "error", "warning", "info" or "debug"; anything else is a ConfigError naming `what`.
Level parseLevel(const std::string& text, const std::string& what = "log level");

// One line, written when it goes out of scope.
class Line {
 public:
  explicit Line(Level level) : level_(level), on_(enabled(level)) {}
  ~Line();
  Line(const Line&) = delete;
  Line& operator=(const Line&) = delete;
  template <class T>
  Line& operator<<(const T& value) {
    if (on_) text_ << value;
    return *this;
  }

 private:
  Level level_;
  bool on_;
  std::ostringstream text_;
};

inline Line error() { return Line(Level::kError); }
inline Line warning() { return Line(Level::kWarning); }
inline Line info() { return Line(Level::kInfo); }
inline Line debug() { return Line(Level::kDebug); }

// Writes one complete line at `level` (what Line does when it ends).
void write(Level level, const std::string& text);

// An ostream whose lines go to the logger at `level`, for code that reports
// through a std::ostream (and tests that pass their own).
std::ostream& stream(Level level);

}  // namespace obm::log
