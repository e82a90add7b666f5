#pragma once
// The command line of every program, parsed one way:
//
//   <program> COMMAND [POSITIONAL ...] [--option VALUE | --flag] ...
//
// A program declares its commands, the positional arguments that follow the
// command, its options (with a value: string, number or integer; required, or
// with a default; optionally restricted to a set of choices) and its flags
// (no value). parse() refuses an unknown command or option, a missing value
// or positional, a value that is not a number, outside the choices, or given
// twice with different values, with a ConfigError that names the option and
// ends with the usage text. --help (or -h) anywhere is not an error: the
// result says so, and the program prints usage() and exits 0.
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace obm::cli {

enum class ValueType { kString, kNumber, kInteger };

struct Option {
  std::string name;         // with the dashes: "--run-dir"
  ValueType type = ValueType::kString;
  std::string placeholder;  // in messages: "DIR", "S"
  std::optional<std::string> default_value;  // none and required: must be given
  bool required = false;
  std::vector<std::string> choices;  // empty: any value
  std::vector<std::string> commands;  // empty: every command takes it
  std::vector<std::string> required_for;  // required for these commands only
  std::optional<double> minimum, maximum;  // numbers and integers only
  bool is_flag = false;  // takes no value
  std::string help;
};

class Parsed {
 public:
  bool helpRequested() const { return help_; }
  const std::string& command() const { return command_; }
  // The i-th positional after the command.
  const std::string& positional(size_t i) const { return positionals_.at(i); }
  size_t positionalCount() const { return positionals_.size(); }
  // Whether the option was on the command line (not merely defaulted).
  bool given(const std::string& name) const;
  bool has(const std::string& name) const;  // given, or has a default
  std::string text(const std::string& name) const;  // throws ConfigError when absent
  double number(const std::string& name) const;
  long integer(const std::string& name) const;
  bool flag(const std::string& name) const;

 private:
  friend class Parser;
  bool help_ = false;
  std::string command_;
  std::vector<std::string> positionals_;
  std::map<std::string, std::string> values_;  // given or defaulted, checked
  std::map<std::string, bool> given_;
  std::map<std::string, ValueType> types_;
  std::map<std::string, bool> flags_;
  std::string program_;
};

class Parser {
 public:
  Parser(std::string program, std::string usage);

  // A command and the names of its positional arguments ("SCENE"). A parser
  // without commands takes no command word (a benchmark: options only).
  Parser& command(const std::string& name, std::vector<std::string> positionals);
  Parser& option(Option option);
  // Shorthands for the common cases.
  Parser& text(const std::string& name, const std::string& placeholder, std::optional<std::string> default_value,
               const std::string& help = "");
  Parser& number(const std::string& name, const std::string& placeholder, std::optional<double> default_value,
                 const std::string& help = "");
  Parser& integer(const std::string& name, const std::string& placeholder, std::optional<long> default_value,
                  const std::string& help = "");
  Parser& choice(const std::string& name, std::vector<std::string> choices, std::optional<std::string> default_value,
                 const std::string& help = "");
  Parser& flag(const std::string& name, const std::string& help = "");
  // Bounds of the last declared number or integer (inclusive).
  Parser& range(std::optional<double> minimum, std::optional<double> maximum);
  // Restricts the last declared option or flag to these commands.
  Parser& onlyFor(std::vector<std::string> commands);
  // Makes the last declared option required for these commands only.
  Parser& requiredFor(std::vector<std::string> commands);

  Parsed parse(int argc, const char* const* argv) const;
  Parsed parse(const std::vector<std::string>& arguments) const;  // without the program name
  // The usage text, then one line per option.
  std::string usage() const;
  const std::string& program() const { return program_; }

 private:
  [[noreturn]] void fail(const std::string& problem) const;
  const Option* find(const std::string& name) const;
  Option& last();
  std::string checkedValue(const Option& option, const std::string& value) const;

  std::string program_;
  std::string usage_;
  std::vector<std::pair<std::string, std::vector<std::string>>> commands_;
  std::vector<Option> options_;
};

// --log-level error|warning|info|debug, which the coordinator and the solvers
// take on every command (the benchmarks log warnings only); without it the
// level stays OBM_LOG_LEVEL's, else info. applyLogLevel() sets it.
void addLogLevelOption(Parser& parser);
void applyLogLevel(const Parsed& parsed);

// Prints the usage on stdout when the command line asked for --help; true
// then, and the program has nothing more to do.
bool printedUsage(const Parser& parser, const Parsed& parsed);

}  // namespace obm::cli
