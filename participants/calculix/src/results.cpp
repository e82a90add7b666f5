#include "results.hpp"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <unordered_map>

#include "ccx_process.hpp"

namespace obm::calculix {

bool parseFortranNumber(const std::string& text, double& value) {
  if (text.empty()) return false;
  // "1.234567-100": Fortran drops the E when the exponent needs three digits.
  const size_t sign = text.find_last_of("+-");
  const bool bare_exponent = sign != std::string::npos && sign > 0 && std::isdigit(static_cast<unsigned char>(text[sign - 1]));
  const std::string normalized = bare_exponent ? text.substr(0, sign) + "E" + text.substr(sign) : text;
  char* end = nullptr;
  value = std::strtod(normalized.c_str(), &end);
  return end == normalized.c_str() + normalized.size() && std::isfinite(value);
}

std::vector<std::vector<double>> readNodeBlocks(const std::filesystem::path& dat_file, const std::string& what,
                                                const std::string& set, const std::vector<int>& nodes,
                                                size_t blocks) {
  std::ifstream in(dat_file);
  if (!in) throw CcxError("ccx wrote no results file " + dat_file.string());
  auto fail = [&](size_t line, const std::string& message) -> CcxError {
    return CcxError("cannot read ccx's results " + dat_file.string() + ":" + std::to_string(line) + ": " + message);
  };
  // Position of each CalculiX node number in `nodes`.
  std::unordered_map<long, size_t> position;
  for (size_t i = 0; i < nodes.size(); ++i) position[static_cast<long>(nodes[i]) + 1] = i;

  const std::string header = what + " ";
  const std::string set_words = "for set " + set + " ";
  std::vector<std::vector<double>> found;
  std::vector<char> seen;
  size_t filled = 0, line_number = 0, block_line = 0;
  bool inside = false;
  auto closeBlock = [&]() {
    if (inside && filled != nodes.size())
      throw fail(block_line, what + " of set " + set + ": " + std::to_string(filled) + " nodes, expected " +
                                 std::to_string(nodes.size()));
    inside = false;
  };
  std::string line;
  while (std::getline(in, line)) {
    ++line_number;
    const size_t start = line.find_first_not_of(' ');
    if (start == std::string::npos) continue;  // blank lines separate header and values
    const std::string text = line.substr(start);
    if (!std::isdigit(static_cast<unsigned char>(text[0]))) {
      // A header: ours opens a block, any other closes the one before.
      closeBlock();
      if (text.rfind(header, 0) == 0 && text.find(set_words) != std::string::npos) {
        found.emplace_back(3 * nodes.size(), 0.0);
        seen.assign(nodes.size(), 0);
        filled = 0;
        inside = true;
        block_line = line_number;
      }
      continue;
    }
    if (!inside) continue;  // another request's values
    std::istringstream fields(text);
    long node = 0;
    std::string number[3], extra;
    if (!(fields >> node >> number[0] >> number[1] >> number[2]) || (fields >> extra))
      throw fail(line_number, "expected a node number and 3 values, found '" + text + "'");
    auto it = position.find(node);
    if (it == position.end()) throw fail(line_number, "node " + std::to_string(node) + " is not in set " + set);
    if (seen[it->second]) throw fail(line_number, "node " + std::to_string(node) + " a second time");
    seen[it->second] = 1;
    ++filled;
    for (int k = 0; k < 3; ++k)
      if (!parseFortranNumber(number[k], found.back()[3 * it->second + k]))
        throw fail(line_number, "'" + number[k] + "' is not a finite number");
  }
  closeBlock();
  if (found.size() != blocks)
    throw CcxError("cannot read ccx's results " + dat_file.string() + ": " + std::to_string(found.size()) + " blocks of " +
                   what + " for set " + set + ", expected " + std::to_string(blocks) + " (one per step)");
  return found;
}

}  // namespace obm::calculix
