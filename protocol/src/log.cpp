#include "obm/log.hpp"

#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <mutex>
#include <streambuf>

#include "obm/errors.hpp"

namespace obm::log {
namespace {

std::mutex& outputMutex() {
  static std::mutex m;
  return m;
}

std::string& programName() {
  static std::string name = "obm";
  return name;
}

Level initialLevel() {
  const char* env = std::getenv("OBM_LOG_LEVEL");
  if (!env || !*env) return Level::kInfo;
  try {
    return parseLevel(env, "OBM_LOG_LEVEL");
  } catch (const ConfigError& e) {
    std::cerr << programName() << ": warning: " << e.what() << "; logging at info" << std::endl;
    return Level::kInfo;
  }
}

Level& currentLevel() {
  static Level level = initialLevel();
  return level;
}

// Collects characters up to a newline, then writes the line through write().
class LineBuffer : public std::streambuf {
 public:
  explicit LineBuffer(Level level) : level_(level) {}

 protected:
  int overflow(int c) override {
    if (c == traits_type::eof()) return 0;
    if (c == '\n') {
      write(level_, pending_);
      pending_.clear();
    } else {
      pending_.push_back(char(c));
    }
    return c;
  }
  int sync() override { return 0; }  // a line is written at its newline, not at a flush

 private:
  Level level_;
  std::string pending_;
};

}  // namespace

void setProgram(std::string name) { programName() = std::move(name); }
const std::string& program() { return programName(); }
void setLevel(Level level) { currentLevel() = level; }
Level level() { return currentLevel(); }
bool enabled(Level level) { return int(level) <= int(currentLevel()); }

Level parseLevel(const std::string& text, const std::string& what) {
  if (text == "error") return Level::kError;
  if (text == "warning") return Level::kWarning;
  if (text == "info") return Level::kInfo;
  if (text == "debug") return Level::kDebug;
  throw ConfigError(what + " must be error, warning, info or debug, not '" + text + "'");
}

void write(Level level, const std::string& text) {
  if (!enabled(level)) return;
  std::lock_guard<std::mutex> lock(outputMutex());
  if (level == Level::kError || level == Level::kWarning) {
    std::cout.flush();
    std::cerr << programName() << (level == Level::kError ? ": error: " : ": warning: ") << text << std::endl;
  } else {
    std::cout << programName() << ": " << text << std::endl;
  }
}

Line::~Line() {
  if (on_) write(level_, text_.str());
}

std::ostream& stream(Level level) {
  thread_local LineBuffer buffers[4] = {LineBuffer(Level::kError), LineBuffer(Level::kWarning),
                                        LineBuffer(Level::kInfo), LineBuffer(Level::kDebug)};
  thread_local std::ostream streams[4] = {std::ostream(&buffers[0]), std::ostream(&buffers[1]),
                                          std::ostream(&buffers[2]), std::ostream(&buffers[3])};
  return streams[int(level)];
}

}  // namespace obm::log
