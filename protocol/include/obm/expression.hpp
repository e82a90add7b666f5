#pragma once
// Scalar and vector fields given in scene files as expressions in x, y, z
// (muParser syntax: + - * / ^, sin, cos, exp, sqrt, ...), with named
// constants such as lambda, mu, K, G.
#include <array>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace obm {

using ExpressionConstants = std::map<std::string, double>;

// Why a text does not compile, and where: `position` is the 0-based character
// of the text at which the parser stopped (-1 when it names none).
struct ExpressionProblem {
  std::string reason;
  int position = -1;
};

class Expression {
 public:
  // Throws ConfigError naming `what` (e.g. "exact.u[0]") when the text does not parse
  // or uses an unknown variable.
  Expression(const std::string& text, const ExpressionConstants& constants, const std::string& what);
  // The same with other names for the (at most three) variables that
  // operator() sets, in order: {"r"} for a function of a distance r alone.
  Expression(const std::string& text, const ExpressionConstants& constants, const std::string& what,
             const std::vector<std::string>& variables);
  ~Expression();
  Expression(Expression&&) noexcept;
  Expression& operator=(Expression&&) noexcept;

  // Compiles `text` with the variables (x, y, z) and `constants`; nothing when it compiles.
  static std::optional<ExpressionProblem> problemWith(const std::string& text,
                                                      const ExpressionConstants& constants,
                                                      const std::vector<std::string>& variables = {"x", "y", "z"});

  double operator()(double x, double y, double z) const;
  const std::string& text() const { return text_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string text_;
};

class VectorExpression {
 public:
  VectorExpression(const std::vector<std::string>& texts, const ExpressionConstants& constants,
                   const std::string& what);
  // Three components compiled already (scene::Table::vectorExpression).
  explicit VectorExpression(std::vector<Expression> components);
  std::array<double, 3> operator()(double x, double y, double z) const;

 private:
  std::vector<Expression> components_;
};

}  // namespace obm
