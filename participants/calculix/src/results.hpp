#pragma once
// What ccx prints to <job>.dat for *NODE PRINT: per step and request a block
//
//    displacements (vx,vy,vz) for set NALL and time  0.1000000E+01
//
//          1  1.234567E-03 -2.345678E-04  0.000000E+00
//
// with 7 significant digits per value (E14.7-like; the .frd file has 6, so
// the .dat is the one read). A file that does not have the blocks expected,
// a node missing, twice, or not in the set, or a value that is no number is
// a CcxError naming the file and line.
#include <filesystem>
#include <string>
#include <vector>

namespace obm::calculix {

// The blocks `what` ("displacements" or "forces") of node set `set`, in the
// order of the file: per block, 3 values per node in the order of `nodes`
// (mesh node indices; the file has CalculiX's, index + 1). Exactly `blocks`
// blocks are expected.
std::vector<std::vector<double>> readNodeBlocks(const std::filesystem::path& dat_file, const std::string& what,
                                                const std::string& set, const std::vector<int>& nodes,
                                                size_t blocks);

// A number as Fortran prints it: "1.234567E-03", and "1.234567-100" when
// the exponent has three digits. False when `text` is not one.
bool parseFortranNumber(const std::string& text, double& value);

}  // namespace obm::calculix
