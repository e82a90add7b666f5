#include "obm/expression.hpp"

#include <muParser.h>

#include <algorithm>
#include <cmath>
#include <regex>

#include "obm/errors.hpp"

namespace obm {
namespace {

// muParser says "... found at position 4." with a 0-based position; the
// callers give the place themselves (a scene file's line and column).
std::string withoutPosition(const std::string& message) {
  static const std::regex position(R"(( found)? at position -?\d+\.?$)");
  return std::regex_replace(message, position, "");
}

std::string knownNames(const std::vector<std::string>& variables, const ExpressionConstants& constants) {
  std::string names;
  for (const std::string& v : variables) names += (names.empty() ? "" : ", ") + v;
  for (const auto& [name, value] : constants) names += ", " + name;
  return names;
}

}  // namespace

struct Expression::Impl {
  mutable double x = 0, y = 0, z = 0;
  ExpressionConstants constants;
  mu::Parser parser;
};

std::optional<ExpressionProblem> Expression::problemWith(const std::string& text,
                                                         const ExpressionConstants& constants,
                                                         const std::vector<std::string>& variables) {
  double slots[3] = {0, 0, 0};
  ExpressionConstants values = constants;
  mu::Parser parser;
  try {
    for (size_t k = 0; k < variables.size() && k < 3; ++k) parser.DefineVar(variables[k], &slots[k]);
    for (auto& [name, value] : values) parser.DefineVar(name, &value);
    parser.SetExpr(text);
    parser.Eval();  // muParser compiles on the first evaluation
  } catch (const mu::Parser::exception_type& e) {
    ExpressionProblem problem;
    problem.position = e.GetPos() < 0 ? -1 : std::min<int>(e.GetPos(), static_cast<int>(text.size()));
    if (e.GetCode() == mu::ecUNASSIGNABLE_TOKEN)
      problem.reason = "unknown name '" + e.GetToken() + "' (names: " + knownNames(variables, constants) +
                       ", and muParser's functions such as sin, exp, sqrt, abs)";
    else
      problem.reason = withoutPosition(e.GetMsg());
    return problem;
  }
  return std::nullopt;
}

Expression::Expression(const std::string& text, const ExpressionConstants& constants,
                       const std::string& what)
    : Expression(text, constants, what, {"x", "y", "z"}) {}

Expression::Expression(const std::string& text, const ExpressionConstants& constants,
                       const std::string& what, const std::vector<std::string>& variables)
    : impl_(std::make_unique<Impl>()), text_(text) {
  if (variables.size() > 3) throw Error(what + ": an expression takes at most three variables");
  if (auto problem = problemWith(text, constants, variables))
    throw ConfigError(what + ": '" + text + "' is not a valid expression: " + problem->reason);
  impl_->constants = constants;
  double* slots[] = {&impl_->x, &impl_->y, &impl_->z};
  for (size_t k = 0; k < variables.size(); ++k) impl_->parser.DefineVar(variables[k], slots[k]);
  for (auto& [name, value] : impl_->constants) impl_->parser.DefineVar(name, &value);
  impl_->parser.SetExpr(text);
}

Expression::~Expression() = default;
Expression::Expression(Expression&&) noexcept = default;
Expression& Expression::operator=(Expression&&) noexcept = default;

double Expression::operator()(double x, double y, double z) const {
  impl_->x = x;
  impl_->y = y;
  impl_->z = z;
  double value = impl_->parser.Eval();
  if (!std::isfinite(value))
    throw NumericalError("expression '" + text_ + "' is not finite at (" + std::to_string(x) +
                         ", " + std::to_string(y) + ", " + std::to_string(z) + ")");
  return value;
}

VectorExpression::VectorExpression(const std::vector<std::string>& texts,
                                   const ExpressionConstants& constants, const std::string& what) {
  if (texts.size() != 3)
    throw ConfigError(what + ": expected 3 expressions, found " + std::to_string(texts.size()));
  for (size_t k = 0; k < 3; ++k)
    components_.emplace_back(texts[k], constants, what + "[" + std::to_string(k) + "]");
}

VectorExpression::VectorExpression(std::vector<Expression> components)
    : components_(std::move(components)) {
  if (components_.size() != 3)
    throw ConfigError("a vector expression needs 3 components, found " +
                      std::to_string(components_.size()));
}

std::array<double, 3> VectorExpression::operator()(double x, double y, double z) const {
  return {components_[0](x, y, z), components_[1](x, y, z), components_[2](x, y, z)};
}

}  // namespace obm
