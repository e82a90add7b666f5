#pragma once
// Scalar and vector fields given in scene files as expressions in x, y, z
// (muParser syntax: + - * / ^, sin, cos, exp, sqrt, ...), with named
// constants such as lambda, mu, K, G.
#include <array>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace obm {

class Expression {
 public:
  // Throws ConfigError naming `what` (e.g. "exact.u[0]") when the text does not parse
  // or uses an unknown variable.
  Expression(const std::string& text, const std::map<std::string, double>& constants,
             const std::string& what);
  // The same with other names for the (at most three) variables that
  // operator() sets, in order: {"r"} for a function of a distance r alone.
  Expression(const std::string& text, const std::map<std::string, double>& constants,
             const std::string& what, const std::vector<std::string>& variables);
  ~Expression();
  Expression(Expression&&) noexcept;
  Expression& operator=(Expression&&) noexcept;

  double operator()(double x, double y, double z) const;
  const std::string& text() const { return text_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::string text_;
};

class VectorExpression {
 public:
  VectorExpression(const std::vector<std::string>& texts,
                   const std::map<std::string, double>& constants, const std::string& what);
  std::array<double, 3> operator()(double x, double y, double z) const;

 private:
  std::vector<Expression> components_;
};

}  // namespace obm
