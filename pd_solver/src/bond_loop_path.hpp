#pragma once
// The families of every bond and the bond-loop operator, shared by the paths
// that hold them: direct (which assembles K from them) and matrix_free
// (private to pd_core).
#include <memory>

#include "obm/pd/family.hpp"
#include "obm/pd/solver_path.hpp"

namespace obm::pd {

class BondLoopPath : public SolverPath {
 public:
  using SolverPath::SolverPath;
  void build() override;
  const StiffnessOperator& stiffness() const override { return *operator_; }
  size_t bondCount(size_t i) const override { return size_t(family_.end(i) - family_.begin(i)); }
  size_t bondTotal() const override { return family_.bondCount(); }
  const std::vector<size_t>& bondsCutByFilter() const override { return family_.cut_by_filter; }
  void checkConnected() const override;
  // The families without the broken bonds (m kept) and the operator rebuilt on them.
  void removeBonds(const BondList& broken) override;

 protected:
  const LpsOperator& bondLoop() const { return *operator_; }

 private:
  Family family_;
  std::unique_ptr<LpsOperator> operator_;
};

}  // namespace obm::pd
