// affine_optimum SCENE CONTROLS TOLERANCE: exits 0 when the controls a run
// found equal the closed-form optimum of the scene's affine participants to
// TOLERANCE (relative, in the 2-norm), and prints the error either way.
#include <fstream>
#include <iostream>

#include "affine_model.hpp"
#include "obm/scene.hpp"

int main(int argc, char** argv) {
  if (argc != 4) {
    std::cerr << "usage: affine_optimum SCENE CONTROLS TOLERANCE\n";
    return 2;
  }
  auto scene = obm::scene::Scene::load(argv[1]);
  auto table = scene.requireSection("participant");
  obm::testing::AffineModel model(unsigned(table.integer("seed", 1)),
                                  int(table.integer("overlap_points", 20)),
                                  int(table.integer("nonlocal_controls", 12)),
                                  int(table.integer("local_controls", 9)));
  Eigen::VectorXd exact = model.optimum();
  std::ifstream in(argv[2]);
  std::string line;
  while (in.peek() == '#') std::getline(in, line);
  long count = 0;
  in >> count;
  if (count != exact.size()) {
    std::cerr << "controls file holds " << count << " values, expected " << exact.size() << "\n";
    return 1;
  }
  Eigen::VectorXd found(count);
  for (long k = 0; k < count; ++k) in >> found(k);
  double error = (found - exact).norm() / exact.norm();
  std::cout << "relative error against the closed-form optimum: " << error << "\n";
  return error <= std::stod(argv[3]) ? 0 : 1;
}
