#include "obm/support/selector.hpp"

#include <cmath>

#include "obm/errors.hpp"

namespace obm::support {
namespace {

// "x = c" or "x = [c1, c2]".
std::vector<double> readPlanes(scene::Table& where, std::string_view axis) {
  if (!where.has(axis)) return {};
  try {
    return where.numbers(axis);
  } catch (const ConfigError&) {
    return {where.number(axis)};
  }
}

}  // namespace

Selector::Selector(scene::Table& table, std::string_view key,
                   const std::map<std::string, double>& constants, Groups groups)
    : location_(table.location(key)) {
  if (!table.has(key)) table.fail(key, "required key is missing (a condition string or a selector table)");
  if (!table.isTable(key)) {
    condition_ = std::make_unique<Expression>(table.expression(key, constants));
    return;
  }
  scene::Table where = table.requireSubtable(key);
  bool any = false;
  const char* axes[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    planes_[k] = readPlanes(where, axes[k]);
    any = any || !planes_[k].empty();
  }
  if (where.has("box")) {
    const std::vector<double> b = where.numbers("box", 6);
    for (int k = 0; k < 3; ++k)
      if (!(b[k] < b[3 + k]))
        where.fail("box", "is [x0, y0, z0, x1, y1, z1]: the upper corner must exceed the lower one in every component");
    box_.emplace();
    std::copy(b.begin(), b.end(), box_->begin());
    any = true;
  }
  if (where.has("condition")) {
    condition_ = std::make_unique<Expression>(where.expression("condition", constants));
    any = true;
  }
  if (where.has("group")) {
    if (groups == Groups::kRefused)
      where.fail("group", "physical groups exist only on a mesh; select by planes, box or condition");
    group_ = where.text("group");
    any = true;
  }
  if (where.has("tolerance")) tolerance_ = where.nonNegativeNumber("tolerance", 0.0);
  where.finish();
  if (!any) where.fail("", "give at least one selector: x, y, z, box, condition" +
                               std::string(groups == Groups::kAllowed ? " or group" : ""));

}

Selector::Selector(Selector&&) noexcept = default;
Selector& Selector::operator=(Selector&&) noexcept = default;
Selector::~Selector() = default;

void Selector::setDefaultTolerance(double tolerance) { default_tolerance_ = tolerance; }

bool Selector::contains(double x, double y, double z) const {
  const double tol = tolerance_.value_or(default_tolerance_);
  const double p[3] = {x, y, z};
  for (int k = 0; k < 3; ++k) {
    if (planes_[k].empty()) continue;
    bool on = false;
    for (double c : planes_[k]) on = on || std::abs(p[k] - c) <= tol;
    if (!on) return false;
  }
  if (box_)
    for (int k = 0; k < 3; ++k)
      if (p[k] < (*box_)[k] - tol || p[k] > (*box_)[3 + k] + tol) return false;
  if (condition_ && (*condition_)(x, y, z) == 0.0) return false;
  return true;
}

void Selector::fail(const std::string& message) const { throw ConfigError(location_ + ": " + message); }

}  // namespace obm::support
