#pragma once
// Results for ParaView: <prefix>.h5 (HDF5) with an XDMF side file <prefix>.xdmf.
#include <Eigen/Dense>
#include <filesystem>
#include <string>

#include "obm/fe/problem.hpp"

namespace obm::fe {

// Writes mesh, nodal displacement, node tags (Dirichlet bits 1,2,4; control 8),
// cell strain and stress (at the element centre; XDMF Tensor6 order
// xx, xy, xz, yy, yz, zz) and cell region (gmsh volume tag).
void writeSolution(const ElasticProblem& problem, const Eigen::VectorXd& u,
                   const std::filesystem::path& run_dir, const std::string& prefix = "fe_solution");

}  // namespace obm::fe
