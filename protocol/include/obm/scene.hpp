#pragma once
// Scene files: one TOML file per experiment, read by every program, each
// taking its own sections. Every key a program reads goes through Table, so
// that wrong types, missing keys and unknown keys are errors naming the key
// and its line, and so that the fully resolved scene (defaults included) can
// be written into the run folder.
#include <toml++/toml.h>

#include <filesystem>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "obm/expression.hpp"

namespace obm::scene {

class Table {
 public:
  // `path` is the dotted name of this table, e.g. "pd.lattice".
  Table(std::string file, std::string path, const toml::table* table, toml::table* resolved);

  const std::string& path() const { return path_; }
  bool has(std::string_view key) const;

  // Required values: a missing key or a wrong type is a ConfigError.
  double number(std::string_view key);
  long long integer(std::string_view key);
  std::string text(std::string_view key);
  bool flag(std::string_view key);
  // Optional values: the fallback is recorded in the resolved scene.
  double number(std::string_view key, double fallback);
  long long integer(std::string_view key, long long fallback);
  std::string text(std::string_view key, std::string fallback);
  bool flag(std::string_view key, bool fallback);

  // Checked numbers, the check named in the error.
  double positiveNumber(std::string_view key);
  double positiveNumber(std::string_view key, double fallback);
  double nonNegativeNumber(std::string_view key, double fallback);
  long long positiveInteger(std::string_view key, long long fallback);
  long long nonNegativeInteger(std::string_view key, long long fallback);

  // Arrays; `expected_size` 0 accepts any non-empty size.
  std::vector<double> numbers(std::string_view key, size_t expected_size = 0);
  std::vector<double> numbers(std::string_view key, std::vector<double> fallback,
                              size_t expected_size = 0);
  std::vector<std::string> texts(std::string_view key, size_t expected_size = 0);
  // A string that must be one of `choices`.
  std::string choice(std::string_view key, const std::vector<std::string>& choices,
                     std::string fallback);
  std::string choice(std::string_view key, const std::vector<std::string>& choices);

  // Expressions (obm::Expression) in x, y, z and `constants`, compiled when
  // read: a text that does not compile is an error naming the file, line,
  // column and key, before anything is built on it.
  Expression expression(std::string_view key, const ExpressionConstants& constants);
  std::vector<Expression> expressions(std::string_view key, const ExpressionConstants& constants,
                                      size_t expected_size = 0);
  VectorExpression vectorExpression(std::string_view key, const ExpressionConstants& constants);
  // Compiles the expression or expressions at `key` (a string or an array of
  // strings), when present, without reading the key: for a reader that must
  // build something expensive (a mesh) before it reads the key, and refuses
  // a typo before building it.
  void checkExpressions(std::string_view key, const ExpressionConstants& constants) const;

  // Sub-tables and arrays of tables.
  std::optional<Table> subtable(std::string_view key);
  Table requireSubtable(std::string_view key);
  // The sub-table, or an empty one of that name when the scene has none:
  // its readers' defaults still go into the resolved scene under its name.
  Table subtableOrEmpty(std::string_view key);
  std::vector<Table> tables(std::string_view key);
  // The same, read-only: nothing is marked read or resolved (for checkExpressions).
  std::optional<Table> peekSubtable(std::string_view key) const;
  std::vector<Table> peekTables(std::string_view key) const;

  // Throws ConfigError naming the first key that nobody read. Call it after a
  // program has read everything it understands in this table.
  void finish() const;

  // An error about `key` of this table: "scene.toml:12: pd.horizon: <message>".
  [[noreturn]] void fail(std::string_view key, const std::string& message) const;
  // Source line of `key` (0 when unknown or absent).
  int lineOf(std::string_view key) const;
  // "scene.toml:12: pd.horizon", the prefix of every error about `key`.
  std::string location(std::string_view key) const;
  // Whether `key` holds a table (false when absent or of another type).
  bool isTable(std::string_view key) const;
  // The keys this table holds (read or not).
  std::vector<std::string> keys() const;
  // For the key reference (docs/scene_keys.md): a key this table may hold
  // that its reader did not read this time (another solver path's, say).
  void declare(std::string_view key, const std::string& kind) const;

 private:
  const toml::node* lookup(std::string_view key, bool required);
  // The key reference's note of a key read: its kind, its default (absent:
  // required) and its choices.
  void note(std::string_view key, const std::string& kind, const std::optional<std::string>& fallback = std::nullopt,
            const std::string& choices = "") const;
  void noteChoices(std::string_view key, const std::vector<std::string>& choices) const;
  void record(std::string_view key, toml::node&& value);
  // A required key of TOML type T, read, noted and recorded; `expected` names
  // T in the error ("an integer").
  template <class T>
  T requiredValue(std::string_view key, const std::string& kind, const std::string& expected);
  // A required array of `expected_size` items (0: of any size but not empty),
  // noted and checked; `items` names them in messages ("numbers").
  const toml::array& requiredArray(std::string_view key, size_t expected_size, const std::string& items);
  // Notes an optional key with its fallback; when the table lacks the key,
  // records `fallback` in its place and says true.
  bool takesFallback(std::string_view key, const std::string& kind, const std::string& shown_fallback,
                     toml::node&& fallback);
  std::string where(std::string_view key) const;
  // "scene.toml:12:9: fe.dirichlet[0].value[1]", at the character `offset` of
  // the string `node` when it can be told, else where the string starts.
  std::string whereIn(const toml::node& node, const std::string& name, int offset) const;
  void requireCompiles(const toml::node& node, const std::string& name,
                       const ExpressionConstants& constants) const;

  std::string file_;
  std::string path_;
  const toml::table* table_;
  toml::table* resolved_;
  std::set<std::string, std::less<>> read_keys_;
};

class Scene {
 public:
  // Parses the file; a syntax error is a ConfigError with file and line.
  static Scene load(const std::filesystem::path& file);
  static Scene parse(std::string_view text, std::string file_name = "scene.toml");

  // All top-level sections a scene may have. Anything else is an error
  // (a typo in a section name must not silently drop a whole section).
  static const std::vector<std::string>& knownSections();
  // The keys of [exact], which both solvers read in part, so that neither
  // can refuse the keys it does not read: checked here, once for all.
  static const std::vector<std::string>& exactKeys();
  // The systems of units [scene] units may name. The programs are unit-free
  // (every tolerance is relative), so units only documents the scene, but
  // what it says must be a system the scenes are written in.
  static const std::vector<std::string>& knownUnitSystems();
  // Checks what belongs to no single program: the section names, the keys
  // of [exact] and [scene] units. Every program calls it after loading.
  void checkTopLevel() const;

  bool hasSection(std::string_view name) const;
  std::optional<Table> section(std::string_view name);
  Table requireSection(std::string_view name);
  // The section, or an empty one when the scene has none (every key then
  // takes its default, recorded in the resolved scene).
  Table sectionOrEmpty(std::string_view name);

  const std::string& fileName() const { return file_; }
  // The sections read so far with every default filled in.
  std::string resolvedText() const;
  void writeResolved(const std::filesystem::path& file) const;

 private:
  Scene(std::string file, toml::table root);
  std::string file_;
  std::shared_ptr<toml::table> root_;
  std::shared_ptr<toml::table> resolved_;
};

}  // namespace obm::scene
