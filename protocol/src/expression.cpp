#include "obm/expression.hpp"

#include <muParser.h>

#include <cmath>

#include "obm/errors.hpp"

namespace obm {

struct Expression::Impl {
  mutable double x = 0, y = 0, z = 0;
  std::map<std::string, double> constants;
  mu::Parser parser;
};

Expression::Expression(const std::string& text, const std::map<std::string, double>& constants,
                       const std::string& what)
    : Expression(text, constants, what, {"x", "y", "z"}) {}

Expression::Expression(const std::string& text, const std::map<std::string, double>& constants,
                       const std::string& what, const std::vector<std::string>& variables)
    : impl_(std::make_unique<Impl>()), text_(text) {
  if (variables.size() > 3) throw Error(what + ": an expression takes at most three variables");
  impl_->constants = constants;
  try {
    double* slots[] = {&impl_->x, &impl_->y, &impl_->z};
    for (size_t k = 0; k < variables.size(); ++k) impl_->parser.DefineVar(variables[k], slots[k]);
    for (auto& [name, value] : impl_->constants) impl_->parser.DefineVar(name, &value);
    impl_->parser.SetExpr(text);
    impl_->parser.Eval();  // parse now, so that errors surface at set-up
  } catch (const mu::Parser::exception_type& e) {
    throw ConfigError(what + ": cannot evaluate '" + text + "': " + e.GetMsg());
  }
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
                                   const std::map<std::string, double>& constants,
                                   const std::string& what) {
  if (texts.size() != 3)
    throw ConfigError(what + ": expected 3 expressions, found " + std::to_string(texts.size()));
  for (size_t k = 0; k < 3; ++k)
    components_.emplace_back(texts[k], constants, what + "[" + std::to_string(k) + "]");
}

std::array<double, 3> VectorExpression::operator()(double x, double y, double z) const {
  return {components_[0](x, y, z), components_[1](x, y, z), components_[2](x, y, z)};
}

}  // namespace obm
