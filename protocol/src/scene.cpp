#include "obm/scene.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <vector>

#include "obm/errors.hpp"

namespace obm::scene {
namespace {

std::string typeName(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a number";
    case toml::node_type::boolean: return "a boolean";
    case toml::node_type::array: return "an array";
    case toml::node_type::table: return "a table";
    default: return "a date or time";
  }
}

// An empty key names the table itself (fail("", ...) about a whole table).
// Levenshtein distance, for "did you mean" hints on short keys.
size_t editDistance(std::string_view a, std::string_view b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

std::string joinKey(const std::string& path, std::string_view key) {
  if (key.empty()) return path;
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}

// The key reference (docs/scene_keys.md) is made from what the programs
// read: every key any Table of this process is asked for, with its kind, its
// default and its choices, written at exit to the file OBM_SCENE_KEYS_FILE
// names (scripts/scene_keys.py sets it for each check it runs).
struct KeyNote {
  std::string kind, fallback, choices;
  bool optional = false;
};

class KeyCatalog {
 public:
  static KeyCatalog& instance() {
    static KeyCatalog catalog;
    return catalog;
  }
  bool enabled() const { return enabled_; }
  // "fe.dirichlet[2]" is the table "fe.dirichlet[]" of the reference.
  // `weak`: the kind only when nothing better is known (a declared key).
  void note(const std::string& table, std::string_view key, const std::string& kind,
            const std::optional<std::string>& fallback, const std::string& choices, bool weak = false) {
    if (!enabled_) return;
    std::string name;
    for (size_t i = 0; i < table.size(); ++i) {
      name += table[i];
      if (table[i] == '[')
        while (i + 1 < table.size() && table[i + 1] != ']') ++i;
    }
    KeyNote& entry = notes_[{name, std::string(key)}];
    if (!kind.empty() && (!weak || entry.kind.empty())) entry.kind = kind;
    if (fallback) entry.fallback = *fallback, entry.optional = true;
    if (!choices.empty()) entry.choices = choices;
  }
  ~KeyCatalog() {
    if (!enabled_) return;
    std::ofstream out(file_);
    for (const auto& [where, entry] : notes_)
      out << where.first << "\t" << where.second << "\t" << entry.kind << "\t" << (entry.optional ? "optional" : "required")
          << "\t" << entry.fallback << "\t" << entry.choices << "\n";
  }

 private:
  KeyCatalog() {
    if (const char* file = std::getenv("OBM_SCENE_KEYS_FILE"); file && *file) file_ = file, enabled_ = true;
  }
  bool enabled_ = false;
  std::string file_;
  std::map<std::pair<std::string, std::string>, KeyNote> notes_;
};

// A default as the reference shows it; nothing is formatted unless notes are taken.
template <class T>
std::string shown(const T& value) {
  if (!KeyCatalog::instance().enabled()) return std::string();
  std::ostringstream out;
  out << toml::value<T>(value);
  return out.str();
}

}  // namespace

void Table::note(std::string_view key, const std::string& kind, const std::optional<std::string>& fallback,
                 const std::string& choices) const {
  KeyCatalog::instance().note(path_, key, kind, fallback, choices);
}

void Table::declare(std::string_view key, const std::string& kind) const {
  KeyCatalog::instance().note(path_, key, kind, std::string(), "", true);
}

void Table::noteChoices(std::string_view key, const std::vector<std::string>& choices) const {
  std::string list;
  for (const auto& c : choices) list += (list.empty() ? "" : ", ") + c;
  note(key, "", std::nullopt, list);
}

Table::Table(std::string file, std::string path, const toml::table* table, toml::table* resolved)
    : file_(std::move(file)), path_(std::move(path)), table_(table), resolved_(resolved) {}

bool Table::has(std::string_view key) const { return table_ && table_->contains(key); }

int Table::lineOf(std::string_view key) const {
  if (!table_) return 0;
  const toml::node* node = table_->get(key);
  if (node) return static_cast<int>(node->source().begin.line);
  return static_cast<int>(table_->source().begin.line);
}

std::string Table::where(std::string_view key) const {
  std::ostringstream out;
  out << file_;
  if (int line = lineOf(key); line > 0) out << ":" << line;
  out << ": " << joinKey(path_, key);
  return out.str();
}

std::string Table::location(std::string_view key) const { return where(key); }

bool Table::isTable(std::string_view key) const {
  const toml::node* node = table_ ? table_->get(key) : nullptr;
  return node && node->is_table();
}

void Table::fail(std::string_view key, const std::string& message) const {
  throw ConfigError(where(key) + ": " + message);
}

const toml::node* Table::lookup(std::string_view key, bool required) {
  read_keys_.insert(std::string(key));
  const toml::node* node = table_ ? table_->get(key) : nullptr;
  if (!node && required) {
    // A misspelt key is the usual cause: name the nearest key nobody asked for.
    std::string near;
    for (const auto& [other, value] : table_ ? *table_ : toml::table{})
      if (!read_keys_.count(other.str()) && editDistance(other.str(), key) <= 2) near = std::string(other.str());
    fail(key, "required key is missing" +
                  (near.empty() ? std::string() : " (the table has '" + near + "': a misspelling of '" + std::string(key) + "'?)"));
  }
  return node;
}

void Table::record(std::string_view key, toml::node&& value) {
  if (resolved_) resolved_->insert_or_assign(key, std::move(value));
}

template <class T>
T Table::requiredValue(std::string_view key, const std::string& kind, const std::string& expected) {
  note(key, kind);
  const toml::node* node = lookup(key, true);
  if (!node->is<T>()) fail(key, "expected " + expected + ", found " + typeName(*node));
  T value = node->value<T>().value();
  record(key, toml::value<T>(value));
  return value;
}

bool Table::takesFallback(std::string_view key, const std::string& kind, const std::string& shown_fallback,
                          toml::node&& fallback) {
  note(key, kind, shown_fallback);
  if (has(key)) return false;
  lookup(key, false);
  record(key, std::move(fallback));
  return true;
}

double Table::number(std::string_view key) {
  note(key, "number");
  const toml::node* node = lookup(key, true);
  std::optional<double> value = node->value<double>();
  if (!node->is_number() || !value) fail(key, "expected a number, found " + typeName(*node));
  if (!std::isfinite(*value)) fail(key, "must be finite");
  record(key, toml::value<double>(*value));
  return *value;
}

double Table::number(std::string_view key, double fallback) {
  if (takesFallback(key, "number", shown(fallback), toml::value<double>(fallback))) return fallback;
  return number(key);
}

long long Table::integer(std::string_view key) { return requiredValue<int64_t>(key, "integer", "an integer"); }

long long Table::integer(std::string_view key, long long fallback) {
  if (takesFallback(key, "integer", shown(int64_t(fallback)), toml::value<int64_t>(fallback))) return fallback;
  return integer(key);
}

std::string Table::text(std::string_view key) { return requiredValue<std::string>(key, "string", "a string"); }

std::string Table::text(std::string_view key, std::string fallback) {
  if (takesFallback(key, "string", shown(fallback), toml::value<std::string>(fallback))) return fallback;
  return text(key);
}

bool Table::flag(std::string_view key) { return requiredValue<bool>(key, "true/false", "true or false"); }

bool Table::flag(std::string_view key, bool fallback) {
  if (takesFallback(key, "true/false", shown(fallback), toml::value<bool>(fallback))) return fallback;
  return flag(key);
}

double Table::positiveNumber(std::string_view key) {
  double value = number(key);
  note(key, "number > 0");
  if (!(value > 0)) fail(key, "must be positive, found " + std::to_string(value));
  return value;
}

double Table::positiveNumber(std::string_view key, double fallback) {
  double value = number(key, fallback);
  note(key, "number > 0");
  if (!(value > 0)) fail(key, "must be positive, found " + std::to_string(value));
  return value;
}

double Table::nonNegativeNumber(std::string_view key, double fallback) {
  double value = number(key, fallback);
  note(key, "number ≥ 0");
  // Written so that NaN fails too (TOML has nan and inf).
  if (!(value >= 0) || !std::isfinite(value))
    fail(key, "must be a finite number, not negative, found " + (std::ostringstream() << value).str());
  return value;
}

long long Table::positiveInteger(std::string_view key, long long fallback) {
  long long value = integer(key, fallback);
  note(key, "integer > 0");
  if (value <= 0) fail(key, "must be a positive integer, found " + std::to_string(value));
  return value;
}

long long Table::nonNegativeInteger(std::string_view key, long long fallback) {
  long long value = integer(key, fallback);
  note(key, "integer ≥ 0");
  if (value < 0) fail(key, "must not be negative, found " + std::to_string(value));
  return value;
}

const toml::array& Table::requiredArray(std::string_view key, size_t expected_size, const std::string& items) {
  note(key, expected_size ? std::to_string(expected_size) + " " + items : "array of " + items);
  const toml::node* node = lookup(key, true);
  const toml::array* array = node->as_array();
  if (!array) fail(key, "expected an array of " + items + ", found " + typeName(*node));
  if (array->empty()) fail(key, "must not be empty");
  if (expected_size && array->size() != expected_size)
    fail(key, "expected " + std::to_string(expected_size) + " " + items + ", found " + std::to_string(array->size()));
  return *array;
}

std::vector<double> Table::numbers(std::string_view key, size_t expected_size) {
  const toml::array* array = &requiredArray(key, expected_size, "numbers");
  std::vector<double> values;
  toml::array resolved;
  for (size_t i = 0; i < array->size(); ++i) {
    const toml::node& item = *array->get(i);
    if (!item.is_number())
      fail(key, "element " + std::to_string(i) + ": expected a number, found " + typeName(item));
    double value = item.value<double>().value();
    if (!std::isfinite(value)) fail(key, "element " + std::to_string(i) + " must be finite");
    values.push_back(value);
    resolved.push_back(value);
  }
  record(key, std::move(resolved));
  return values;
}

std::vector<double> Table::numbers(std::string_view key, std::vector<double> fallback,
                                   size_t expected_size) {
  if (KeyCatalog::instance().enabled()) {
    toml::array shown_fallback;
    for (double v : fallback) shown_fallback.push_back(v);
    std::ostringstream out;
    out << shown_fallback;
    note(key, expected_size ? std::to_string(expected_size) + " numbers" : "array of numbers", out.str());
  }
  if (!has(key)) {
    lookup(key, false);
    toml::array resolved;
    for (double v : fallback) resolved.push_back(v);
    record(key, std::move(resolved));
    return fallback;
  }
  return numbers(key, expected_size);
}

std::vector<std::string> Table::texts(std::string_view key, size_t expected_size) {
  const toml::array* array = &requiredArray(key, expected_size, "strings");
  std::vector<std::string> values;
  toml::array resolved;
  for (size_t i = 0; i < array->size(); ++i) {
    const toml::node& item = *array->get(i);
    if (!item.is_string())
      fail(key, "element " + std::to_string(i) + ": expected a string, found " + typeName(item));
    values.push_back(item.value<std::string>().value());
    resolved.push_back(values.back());
  }
  record(key, std::move(resolved));
  return values;
}

std::string Table::choice(std::string_view key, const std::vector<std::string>& choices) {
  std::string value = text(key);
  noteChoices(key, choices);
  for (const auto& c : choices)
    if (c == value) return value;
  std::string list;
  for (const auto& c : choices) list += (list.empty() ? "" : ", ") + c;
  fail(key, "'" + value + "' is not one of: " + list);
}

std::string Table::choice(std::string_view key, const std::vector<std::string>& choices,
                          std::string fallback) {
  note(key, "string", shown(fallback));
  noteChoices(key, choices);
  if (!has(key)) {
    lookup(key, false);
    record(key, toml::value<std::string>(fallback));
    return fallback;
  }
  return choice(key, choices);
}

std::optional<Table> Table::subtable(std::string_view key) {
  note(key, "table", std::string());
  const toml::node* node = lookup(key, false);
  if (!node) return std::nullopt;
  if (!node->is_table()) fail(key, "expected a table, found " + typeName(*node));
  toml::table* resolved = nullptr;
  if (resolved_) {
    resolved_->insert_or_assign(key, toml::table{});
    resolved = resolved_->get(key)->as_table();
  }
  return Table(file_, joinKey(path_, key), node->as_table(), resolved);
}

Table Table::subtableOrEmpty(std::string_view key) {
  if (auto existing = subtable(key)) return *existing;
  toml::table* resolved = nullptr;
  if (resolved_) {
    resolved_->insert_or_assign(key, toml::table{});
    resolved = resolved_->get(key)->as_table();
  }
  return Table(file_, joinKey(path_, key), nullptr, resolved);
}

Table Table::requireSubtable(std::string_view key) {
  lookup(key, true);
  Table table = *subtable(key);
  note(key, "table (required)");
  return table;
}

std::vector<Table> Table::tables(std::string_view key) {
  note(key, "array of tables", std::string());
  const toml::node* node = lookup(key, false);
  std::vector<Table> result;
  if (!node) return result;
  const toml::array* array = node->as_array();
  if (!array || !array->is_array_of_tables())
    fail(key, "expected an array of tables ([[" + joinKey(path_, key) + "]]), found " +
                  typeName(*node));
  toml::array* resolved_array = nullptr;
  if (resolved_) {
    resolved_->insert_or_assign(key, toml::array{});
    resolved_array = resolved_->get(key)->as_array();
  }
  for (size_t i = 0; i < array->size(); ++i) {
    toml::table* resolved = nullptr;
    if (resolved_array) {
      resolved_array->push_back(toml::table{});
      resolved = resolved_array->back().as_table();
    }
    result.emplace_back(file_, joinKey(path_, key) + "[" + std::to_string(i) + "]",
                        array->get(i)->as_table(), resolved);
  }
  return result;
}

std::string Table::whereIn(const toml::node& node, const std::string& name, int offset) const {
  const toml::source_region& source = node.source();
  long column = static_cast<long>(source.begin.column);
  // The character itself when the string is a plain one-line literal, whose
  // source is the text between two quotes; else the string's opening quote.
  const std::optional<std::string> text = node.value<std::string>();
  if (offset >= 0 && text && source.begin.line == source.end.line &&
      static_cast<size_t>(source.end.column - source.begin.column) == text->size() + 2)
    column += 1 + offset;
  std::ostringstream out;
  out << file_ << ":" << source.begin.line << ":" << column << ": " << name;
  return out.str();
}

void Table::requireCompiles(const toml::node& node, const std::string& name,
                            const ExpressionConstants& constants) const {
  if (!node.is_string())
    throw ConfigError(whereIn(node, name, -1) + ": expected an expression (a string), found " + typeName(node));
  const std::string text = node.value<std::string>().value();
  if (auto problem = Expression::problemWith(text, constants))
    throw ConfigError(whereIn(node, name, problem->position) + ": '" + text +
                      "' is not a valid expression: " + problem->reason);
}

void Table::checkExpressions(std::string_view key, const ExpressionConstants& constants) const {
  const toml::node* node = table_ ? table_->get(key) : nullptr;
  if (!node) return;
  const std::string name = joinKey(path_, key);
  if (const toml::array* array = node->as_array()) {
    for (size_t i = 0; i < array->size(); ++i)
      requireCompiles(*array->get(i), name + "[" + std::to_string(i) + "]", constants);
  } else {
    requireCompiles(*node, name, constants);
  }
}

Expression Table::expression(std::string_view key, const ExpressionConstants& constants) {
  const std::string value = text(key);
  note(key, "expression");
  checkExpressions(key, constants);
  return Expression(value, constants, where(key));
}

std::vector<Expression> Table::expressions(std::string_view key, const ExpressionConstants& constants,
                                           size_t expected_size) {
  const std::vector<std::string> values = texts(key, expected_size);
  note(key, expected_size ? std::to_string(expected_size) + " expressions" : "array of expressions");
  checkExpressions(key, constants);
  std::vector<Expression> result;
  for (size_t i = 0; i < values.size(); ++i)
    result.emplace_back(values[i], constants, where(key) + "[" + std::to_string(i) + "]");
  return result;
}

VectorExpression Table::vectorExpression(std::string_view key, const ExpressionConstants& constants) {
  std::vector<Expression> components = expressions(key, constants, 3);
  return VectorExpression(std::move(components));
}

std::optional<Table> Table::peekSubtable(std::string_view key) const {
  const toml::node* node = table_ ? table_->get(key) : nullptr;
  if (!node || !node->is_table()) return std::nullopt;
  return Table(file_, joinKey(path_, key), node->as_table(), nullptr);
}

std::vector<Table> Table::peekTables(std::string_view key) const {
  const toml::node* node = table_ ? table_->get(key) : nullptr;
  std::vector<Table> result;
  const toml::array* array = node ? node->as_array() : nullptr;
  if (!array || !array->is_array_of_tables()) return result;
  for (size_t i = 0; i < array->size(); ++i)
    result.emplace_back(file_, joinKey(path_, key) + "[" + std::to_string(i) + "]",
                        array->get(i)->as_table(), nullptr);
  return result;
}

std::vector<std::string> Table::keys() const {
  std::vector<std::string> names;
  if (table_)
    for (const auto& [key, node] : *table_) names.emplace_back(key.str());
  return names;
}

void Table::finish() const {
  if (!table_) return;
  for (const auto& [key, node] : *table_) {
    if (!read_keys_.count(key.str())) {
      std::ostringstream out;
      out << file_ << ":" << node.source().begin.line << ": " << joinKey(path_, key.str())
          << ": unknown key";
      throw ConfigError(out.str());
    }
  }
}

Scene::Scene(std::string file, toml::table root)
    : file_(std::move(file)),
      root_(std::make_shared<toml::table>(std::move(root))),
      resolved_(std::make_shared<toml::table>()) {}

Scene Scene::parse(std::string_view text, std::string file_name) {
  try {
    return Scene(file_name, toml::parse(text, file_name));
  } catch (const toml::parse_error& e) {
    std::ostringstream out;
    out << file_name << ":" << e.source().begin.line << ": syntax error: " << e.description();
    throw ConfigError(out.str());
  }
}

Scene Scene::load(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw ConfigError(file.string() + ": cannot open scene file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return parse(buffer.str(), file.string());
}

const std::vector<std::string>& Scene::knownSections() {
  static const std::vector<std::string> sections = {
      "scene", "material", "exact", "coordinator", "pd", "fe", "launcher", "bus", "participant",
      "calculix"};  // ccx_participant's settings (participants/calculix)
  return sections;
}

const std::vector<std::string>& Scene::exactKeys() {
  static const std::vector<std::string> keys = {"u", "body_force"};
  return keys;
}

const std::vector<std::string>& Scene::knownUnitSystems() {
  // Length and stress in each (force = stress × length²), displacements in
  // the length unit: the systems the shipped scenes are written in.
  static const std::vector<std::string> systems = {"m, Pa", "mm, MPa", "mm, GPa"};
  return systems;
}

namespace {

std::string quotedList(const std::vector<std::string>& items) {
  std::string list;
  for (const auto& item : items) list += (list.empty() ? "\"" : ", \"") + item + "\"";
  return list;
}

std::string withoutSpaces(std::string text) {
  text.erase(std::remove_if(text.begin(), text.end(), [](unsigned char c) { return std::isspace(c); }),
             text.end());
  return text;
}

}  // namespace

void Scene::checkTopLevel() const {
  const auto& known = knownSections();
  for (const auto& [key, node] : *root_) {
    bool found = false;
    for (const auto& s : known) found = found || s == key.str();
    std::ostringstream out;
    out << file_ << ":" << node.source().begin.line << ": ";
    if (!found) {
      std::string list;
      for (const auto& s : known) list += (list.empty() ? "" : ", ") + s;
      throw ConfigError(out.str() + std::string(key.str()) + ": unknown section (known: " + list + ")");
    }
    if (!node.is_table() && !node.is_array_of_tables())
      throw ConfigError(out.str() + std::string(key.str()) + ": expected a section [" +
                        std::string(key.str()) + "]");
  }
  if (const toml::table* exact = (*root_)["exact"].as_table()) {
    for (const auto& [key, node] : *exact) {
      const auto& known = exactKeys();
      if (std::find(known.begin(), known.end(), key.str()) != known.end()) continue;
      std::ostringstream out;
      out << file_ << ":" << node.source().begin.line << ": exact." << key.str()
          << ": unknown key (known: " << quotedList(known) << ")";
      throw ConfigError(out.str());
    }
  }
  if (const toml::node* units = (*root_)["scene"]["units"].node()) {
    std::ostringstream out;
    out << file_ << ":" << units->source().begin.line << ": scene.units: ";
    if (!units->is_string()) throw ConfigError(out.str() + "expected a string, found " + typeName(*units));
    const std::string value = units->value<std::string>().value();
    bool known = false;
    for (const auto& system : knownUnitSystems()) known = known || withoutSpaces(system) == withoutSpaces(value);
    if (!known)
      throw ConfigError(out.str() + "'" + value + "' is not a known system of units (known: " +
                        quotedList(knownUnitSystems()) + ")");
  }
}

bool Scene::hasSection(std::string_view name) const { return root_->contains(name); }

std::optional<Table> Scene::section(std::string_view name) {
  const toml::node* node = root_->get(name);
  if (!node) return std::nullopt;
  if (!node->is_table()) {
    std::ostringstream out;
    out << file_ << ":" << node->source().begin.line << ": " << name
        << ": expected a section [" << name << "]";
    throw ConfigError(out.str());
  }
  resolved_->insert_or_assign(name, toml::table{});
  return Table(file_, std::string(name), node->as_table(), resolved_->get(name)->as_table());
}

Table Scene::sectionOrEmpty(std::string_view name) {
  if (auto existing = section(name)) return *existing;
  resolved_->insert_or_assign(name, toml::table{});
  return Table(file_, std::string(name), nullptr, resolved_->get(name)->as_table());
}

Table Scene::requireSection(std::string_view name) {
  auto table = section(name);
  if (!table) throw ConfigError(file_ + ": required section [" + std::string(name) + "] is missing");
  return *table;
}

std::string Scene::resolvedText() const {
  std::ostringstream out;
  out << "# Resolved from " << file_ << " (every default filled in)\n" << *resolved_ << "\n";
  return out.str();
}

void Scene::writeResolved(const std::filesystem::path& file) const {
  std::ofstream out(file);
  if (!out) throw ConfigError(file.string() + ": cannot write resolved scene");
  out << resolvedText();
}

}  // namespace obm::scene
