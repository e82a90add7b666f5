#pragma once
// Where a region of a scene lies, in one syntax for every program:
//
//   where = "abs(x) > 17"          a condition in x, y, z (non-zero = inside)
//   where = { x = c | [c1, c2], y = ..., z = ...,      planes (two axes: an edge)
//             box = [x0, y0, z0, x1, y1, z1],
//             condition = "...",                       as the string form
//             group = "name",                          a gmsh physical group (meshes only)
//             tolerance = t }                          for planes and boxes
//
// Every selector given must hold (intersection). Planes and boxes accept
// points within `tolerance` (default: 1e-8 × the body's diameter, which the
// program sets once it knows the body). The condition is compiled when the
// scene is read, so a syntax error names its line before anything is built.
#include <array>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "obm/expression.hpp"
#include "obm/scene.hpp"

namespace obm::support {

class Selector {
 public:
  enum class Groups { kRefused, kAllowed };

  // Reads `key` of `table` (a condition string or a selector table).
  Selector(scene::Table& table, std::string_view key, const std::map<std::string, double>& constants,
           Groups groups);
  Selector(Selector&&) noexcept;
  Selector& operator=(Selector&&) noexcept;
  ~Selector();

  // The tolerance when the scene gave none.
  void setDefaultTolerance(double tolerance);

  // The geometric selectors (planes, box, condition); the group, when there
  // is one, is the caller's to intersect with.
  bool contains(double x, double y, double z) const;
  bool contains(const std::array<double, 3>& x) const { return contains(x[0], x[1], x[2]); }
  const std::optional<std::string>& group() const { return group_; }

  // "scene.toml:31: fe.dirichlet[0].where", for messages about the selection.
  const std::string& location() const { return location_; }
  // A ConfigError: "<location>: <message>".
  [[noreturn]] void fail(const std::string& message) const;

 private:
  std::string location_;
  std::array<std::vector<double>, 3> planes_;
  std::optional<std::array<double, 6>> box_;
  std::unique_ptr<Expression> condition_;
  std::optional<std::string> group_;
  std::optional<double> tolerance_;
  double default_tolerance_ = 0;
};

}  // namespace obm::support
