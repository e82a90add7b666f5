#include "obm/cli.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <sstream>

#include "obm/errors.hpp"
#include "obm/log.hpp"

namespace obm::cli {
namespace {

bool contains(const std::vector<std::string>& items, const std::string& item) {
  return std::find(items.begin(), items.end(), item) != items.end();
}

std::string joined(const std::vector<std::string>& items, const std::string& separator) {
  std::string text;
  for (const auto& item : items) text += (text.empty() ? "" : separator) + item;
  return text;
}

std::string numberText(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

// An option that takes a value: required when it has no default.
Option valueOption(const std::string& name, ValueType type, const std::string& placeholder,
                   std::optional<std::string> default_value, const std::string& help) {
  Option o;
  o.name = name;
  o.type = type;
  o.placeholder = placeholder;
  o.required = !default_value;
  o.default_value = std::move(default_value);
  o.help = help;
  return o;
}

std::string rangeText(const Option& option) {
  std::ostringstream out;
  out << "[";
  if (option.minimum) out << *option.minimum;
  else out << "-inf";
  out << ", ";
  if (option.maximum) out << *option.maximum;
  else out << "inf";
  out << "]";
  return out.str();
}

}  // namespace

bool Parsed::given(const std::string& name) const {
  auto it = given_.find(name);
  return it != given_.end() && it->second;
}

bool Parsed::has(const std::string& name) const { return values_.count(name) > 0; }

std::string Parsed::text(const std::string& name) const {
  auto it = values_.find(name);
  if (it == values_.end()) throw ConfigError(program_ + ": option " + name + " was not given");
  return it->second;
}

double Parsed::number(const std::string& name) const { return std::strtod(text(name).c_str(), nullptr); }

long Parsed::integer(const std::string& name) const { return std::strtol(text(name).c_str(), nullptr, 10); }

bool Parsed::flag(const std::string& name) const {
  auto it = flags_.find(name);
  return it != flags_.end() && it->second;
}

Parser::Parser(std::string program, std::string usage) : program_(std::move(program)), usage_(std::move(usage)) {}

Parser& Parser::command(const std::string& name, std::vector<std::string> positionals) {
  commands_.emplace_back(name, std::move(positionals));
  return *this;
}

Parser& Parser::option(Option option) {
  if (option.name.rfind("--", 0) != 0) throw Error("cli: option '" + option.name + "' does not start with --");
  if (find(option.name)) throw Error("cli: option " + option.name + " declared twice");
  // A default must itself be a valid value: a typo there is the program's bug.
  if (option.default_value) checkedValue(option, *option.default_value);
  options_.push_back(std::move(option));
  return *this;
}

Parser& Parser::text(const std::string& name, const std::string& placeholder,
                     std::optional<std::string> default_value, const std::string& help) {
  return option(valueOption(name, ValueType::kString, placeholder, std::move(default_value), help));
}

Parser& Parser::number(const std::string& name, const std::string& placeholder, std::optional<double> default_value,
                       const std::string& help) {
  std::optional<std::string> default_text;
  if (default_value) default_text = numberText(*default_value);
  return option(valueOption(name, ValueType::kNumber, placeholder, std::move(default_text), help));
}

Parser& Parser::integer(const std::string& name, const std::string& placeholder, std::optional<long> default_value,
                        const std::string& help) {
  std::optional<std::string> default_text;
  if (default_value) default_text = std::to_string(*default_value);
  return option(valueOption(name, ValueType::kInteger, placeholder, std::move(default_text), help));
}

Parser& Parser::choice(const std::string& name, std::vector<std::string> choices,
                       std::optional<std::string> default_value, const std::string& help) {
  Option o = valueOption(name, ValueType::kString, joined(choices, "|"), std::move(default_value), help);
  o.choices = std::move(choices);
  return option(std::move(o));
}

Parser& Parser::flag(const std::string& name, const std::string& help) {
  Option o;
  o.name = name;
  o.is_flag = true;
  o.help = help;
  return option(std::move(o));
}

Parser& Parser::range(std::optional<double> minimum, std::optional<double> maximum) {
  Option& option = last();
  option.minimum = minimum;
  option.maximum = maximum;
  if (option.default_value) checkedValue(option, *option.default_value);
  return *this;
}

Option& Parser::last() {
  if (options_.empty()) throw Error("cli: onlyFor/requiredFor before any option");
  return options_.back();
}

Parser& Parser::onlyFor(std::vector<std::string> commands) {
  last().commands = std::move(commands);
  return *this;
}

Parser& Parser::requiredFor(std::vector<std::string> commands) {
  Option& option = last();
  option.required = false;
  option.required_for = std::move(commands);
  return *this;
}

const Option* Parser::find(const std::string& name) const {
  for (const auto& option : options_)
    if (option.name == name) return &option;
  return nullptr;
}

void Parser::fail(const std::string& problem) const { throw ConfigError(problem + "\n" + usage()); }

std::string Parser::checkedValue(const Option& option, const std::string& value) const {
  if (option.type == ValueType::kNumber) {
    char* end = nullptr;
    errno = 0;
    const double number = std::strtod(value.c_str(), &end);
    if (value.empty() || *end != 0 || errno == ERANGE || !std::isfinite(number))
      fail(option.name + " expects a number, got '" + value + "'");
    if ((option.minimum && number < *option.minimum) || (option.maximum && number > *option.maximum))
      fail(option.name + " must lie in " + rangeText(option) + ", got " + value);
  } else if (option.type == ValueType::kInteger) {
    char* end = nullptr;
    errno = 0;
    const long number = std::strtol(value.c_str(), &end, 10);
    if (value.empty() || *end != 0 || errno == ERANGE) fail(option.name + " expects an integer, got '" + value + "'");
    if ((option.minimum && number < *option.minimum) || (option.maximum && number > *option.maximum))
      fail(option.name + " must lie in " + rangeText(option) + ", got " + value);
  }
  if (!option.choices.empty() && !contains(option.choices, value))
    fail(option.name + " must be " + joined(option.choices, " or ") + ", got '" + value + "'");
  return value;
}

Parsed Parser::parse(int argc, const char* const* argv) const {
  std::vector<std::string> arguments;
  for (int i = 1; i < argc; ++i) arguments.emplace_back(argv[i]);
  return parse(arguments);
}

Parsed Parser::parse(const std::vector<std::string>& arguments) const {
  Parsed parsed;
  parsed.program_ = program_;
  for (const auto& argument : arguments)
    if (argument == "--help" || argument == "-h") {
      parsed.help_ = true;
      return parsed;
    }
  size_t next = 0;
  std::vector<std::string> positional_names;
  if (!commands_.empty()) {
    if (arguments.empty()) fail("missing command");
    parsed.command_ = arguments[next++];
    auto it = std::find_if(commands_.begin(), commands_.end(),
                           [&](const auto& c) { return c.first == parsed.command_; });
    if (it == commands_.end()) {
      std::vector<std::string> names;
      for (const auto& c : commands_) names.push_back(c.first);
      fail("unknown command '" + parsed.command_ + "' (commands: " + joined(names, ", ") + ")");
    }
    positional_names = it->second;
  }
  for (const auto& name : positional_names) {
    if (next >= arguments.size() || arguments[next].rfind("--", 0) == 0)
      fail("missing " + name + (parsed.command_.empty() ? "" : " after '" + parsed.command_ + "'"));
    parsed.positionals_.push_back(arguments[next++]);
  }
  while (next < arguments.size()) {
    const std::string& name = arguments[next++];
    const Option* option = find(name);
    if (!option) {
      if (name.rfind("-", 0) != 0) fail("unexpected argument '" + name + "'");
      fail("unknown option '" + name + "'");
    }
    if (!option->commands.empty() && !contains(option->commands, parsed.command_))
      fail(name + " is not an option of '" + parsed.command_ + "' (only of " + joined(option->commands, ", ") + ")");
    if (option->is_flag) {
      parsed.flags_[name] = true;
      parsed.given_[name] = true;
      continue;
    }
    if (next >= arguments.size()) fail(name + " needs a value" + (option->placeholder.empty() ? "" : " (" + option->placeholder + ")"));
    const std::string value = checkedValue(*option, arguments[next++]);
    // Repeating an option is harmless when it agrees (a launcher's own
    // --role and the scene's extra arguments); disagreeing, it is ambiguous.
    if (parsed.given(name) && parsed.values_[name] != value)
      fail(name + " given twice with different values ('" + parsed.values_[name] + "' and '" + value + "')");
    parsed.values_[name] = value;
    parsed.given_[name] = true;
  }
  for (const auto& option : options_) {
    if (option.is_flag || parsed.given(option.name)) continue;
    const bool applies = option.commands.empty() || contains(option.commands, parsed.command_);
    const bool required = option.required || contains(option.required_for, parsed.command_);
    if (applies && required) {
      std::string problem = "missing " + option.name + " " + option.placeholder;
      if (!option.choices.empty()) problem = "missing " + option.name + ": give " + joined(option.choices, " or ");
      if (!parsed.command_.empty()) problem += " ('" + parsed.command_ + "' needs it)";
      fail(problem);
    }
    if (option.default_value) parsed.values_[option.name] = *option.default_value;
  }
  for (const auto& option : options_) parsed.types_[option.name] = option.type;
  return parsed;
}

std::string Parser::usage() const {
  std::string text = "usage: " + usage_;
  bool any = false;
  for (const auto& option : options_) {
    if (option.help.empty()) continue;
    if (!any) text += "\noptions:";
    any = true;
    std::string left = "  " + option.name + (option.is_flag ? "" : " " + option.placeholder);
    if (left.size() < 28) left.resize(28, ' ');
    else left += "  ";
    text += "\n" + left + option.help;
    if (option.default_value && !option.default_value->empty()) text += " (default " + *option.default_value + ")";
    if (option.required) text += " (required)";
    if (!option.required_for.empty()) text += " (required for " + joined(option.required_for, ", ") + ")";
    else if (!option.commands.empty()) text += " (" + joined(option.commands, ", ") + " only)";
  }
  return text;
}

void addLogLevelOption(Parser& parser) {
  Option o;
  o.name = "--log-level";
  o.choices = {"error", "warning", "info", "debug"};
  o.placeholder = "LEVEL";
  o.help = "error, warning, info or debug: what to log (default: OBM_LOG_LEVEL, else info)";
  parser.option(std::move(o));
}

void applyLogLevel(const Parsed& parsed) {
  if (parsed.given("--log-level")) log::setLevel(log::parseLevel(parsed.text("--log-level"), "--log-level"));
}

bool printedUsage(const Parser& parser, const Parsed& parsed) {
  if (!parsed.helpRequested()) return false;
  std::cout << parser.usage() << std::endl;
  return true;
}

}  // namespace obm::cli
