// Surfaces of a PD body. The thinnest part the surface-effect warning finds
// (an arm of an L, a ligament beside a hole). Position-aware LPS
// (pd.surface_correction): the corrected influence functions meet their
// constraints at every point, surfaces and corners included; the operator
// built from them is the energy's Hessian (against the energy's definition),
// symmetric, free of rigid-motion forces, and the paths that cannot carry it
// refuse it by name.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "obm/errors.hpp"
#include "obm/pd/lps_operator.hpp"
#include "obm/pd/nonlocal_problem.hpp"
#include "obm/pd/position_aware.hpp"
#include "obm/pd/surface_effect.hpp"
#include "pd_test_scenes.hpp"

using namespace obm::pd;

namespace {

// A plate 8 × 7 × 3 spacings with a prenotch: every point within δ of a face
// or an edge or a corner, and a cut family at the notch.
std::string plate(const std::string& extra_pd = "", const std::string& influence = "smooth",
                  const std::string& quadrature = "full") {
  return "[material]\nbulk_modulus = 140.0\npoisson_ratio = 0.2\n"
         "[pd]\nspacing = 1.0\nhorizon = 2.015\n" + pdtest::influenceLines(influence) + "quadrature = \"" +
         quadrature + "\"\n" + extra_pd +
         "[[pd.boxes]]\nmin = [0, 0, 0]\nmax = [8, 7, 3]\n"
         "[[pd.bond_filters]]\norigin = [4, 3, 0]\nedge_a = [0, 4, 0]\nedge_b = [0, 0, 3]\n"
         "[[pd.regions]]\nkind = \"dirichlet\"\nwhere = \"x < 1\"\nu = [\"0\", \"0\", \"0\"]\n";
}

struct Built {
  Discretization d;
  Family family;
};

Built build(const std::string& text) {
  Built b{pdtest::read(text, RunMode::kStandalone), {}};
  b.family = buildFamilies(b.d.points, b.d.settings);
  return b;
}

const Eigen::Matrix3d kUnitStrains[6] = {
    (Eigen::Matrix3d() << 1, 0, 0, 0, 0, 0, 0, 0, 0).finished(), (Eigen::Matrix3d() << 0, 0, 0, 0, 1, 0, 0, 0, 0).finished(),
    (Eigen::Matrix3d() << 0, 0, 0, 0, 0, 0, 0, 0, 1).finished(), (Eigen::Matrix3d() << 0, 1, 0, 1, 0, 0, 0, 0, 0).finished(),
    (Eigen::Matrix3d() << 0, 0, 1, 0, 0, 0, 1, 0, 0).finished(), (Eigen::Matrix3d() << 0, 0, 0, 0, 0, 1, 0, 1, 0).finished()};

}  // namespace

// θ_i of u = H x is tr H for any H, and Σ σ (e − θ|ξ|/3)² V = |dev H|² for the
// six unit strains, at every point, for each built-in influence function and
// both quadratures; plain LPS misses both at the faces.
TEST(PositionAware, ConstraintsHoldAtEveryPoint) {
  for (const char* influence : {"smooth", "constant", "inverse_distance", "gaussian"})
    for (const char* quadrature : {"full", "partial"}) {
      SCOPED_TRACE(std::string(influence) + " " + quadrature);
      const Built b = build(plate("", influence, quadrature));
      const LpsBondWeights corrected = positionAwareWeights(b.d.points, b.family, b.d.settings.horizon);
      const LpsBondWeights plain = plainLpsWeights(b.family);
      double worst_theta = 0, worst_energy = 0, plain_worst_theta = 0;
      Eigen::Matrix3d general;
      general << 0.3, -0.7, 0.2, 0.1, 0.5, -0.4, 0.9, 0.6, -0.2;  // not symmetric: a rotation part too
      for (size_t i = 0; i < b.family.size(); ++i) {
        auto theta = [&](const LpsBondWeights& w, const Eigen::Matrix3d& h) {
          double t = 0;
          for (int64_t e = b.family.begin(i); e < b.family.end(i); ++e) {
            const Vec3 xi = b.d.points.x[size_t(b.family.neighbours[e])] - b.d.points.x[i];
            t += w.dilatation[size_t(e)] * xi.dot(h * xi);
          }
          return t;
        };
        worst_theta = std::max(worst_theta, std::abs(theta(corrected, general) - general.trace()));
        plain_worst_theta = std::max(plain_worst_theta, std::abs(theta(plain, general) - general.trace()));
        for (const Eigen::Matrix3d& h : kUnitStrains) {
          double energy = 0;
          for (int64_t e = b.family.begin(i); e < b.family.end(i); ++e) {
            const Vec3 xi = b.d.points.x[size_t(b.family.neighbours[e])] - b.d.points.x[i];
            const double d = xi.dot(h * xi) / xi.norm() - h.trace() * xi.norm() / 3;
            energy += corrected.deviatoric[size_t(e)] * d * d;
          }
          const Eigen::Matrix3d dev = h - h.trace() / 3 * Eigen::Matrix3d::Identity();
          worst_energy = std::max(worst_energy, std::abs(energy - dev.squaredNorm()) / dev.squaredNorm());
        }
      }
      std::cout << influence << " " << quadrature << ": |θ − tr H| plain " << plain_worst_theta << ", corrected "
                << worst_theta << "; deviatoric energy relative " << worst_energy << "\n";
      EXPECT_LT(worst_theta, 1e-12);
      EXPECT_LT(worst_energy, 1e-11);
      EXPECT_GT(plain_worst_theta, 0.05);  // what there was to correct
    }
}

// ½ uᵀ K u is the energy of its definition, for plain and corrected weights;
// K is symmetric, its assembled rows are its product, its diagonal blocks are
// the assembled ones, and rigid motions carry no force.
TEST(PositionAware, OperatorIsTheEnergysHessian) {
  const Built b = build(plate());
  const LpsBondWeights corrected = positionAwareWeights(b.d.points, b.family, b.d.settings.horizon);
  const LpsOperator plain_op(b.d.points, b.family, b.d.settings.material);
  const LpsOperator op(b.d.points, b.family, b.d.settings.material, &corrected);
  ASSERT_TRUE(op.corrected());
  ASSERT_FALSE(plain_op.corrected());
  const size_t n = b.d.points.size();
  const Eigen::VectorXd u = pdtest::randomField(n, 3), v = pdtest::randomField(n, 4);
  for (const LpsOperator* k : {&plain_op, &op}) {
    const double half_uku = 0.5 * u.dot(k->apply(u));
    EXPECT_NEAR(half_uku, k->energyByDefinition(u), 1e-12 * std::abs(half_uku));
  }
  const Eigen::VectorXd ku = op.apply(u);
  EXPECT_NEAR(v.dot(ku), u.dot(op.apply(v)), 1e-12 * std::abs(v.dot(ku)));
  const Eigen::SparseMatrix<double> assembled = op.assemble(std::vector<char>(n, 1));
  EXPECT_LT(pdtest::relative(assembled * u, ku), 1e-13);
  const auto blocks = op.diagonalBlocks();
  double block_error = 0;
  for (size_t i = 0; i < n; ++i)
    block_error = std::max(block_error, (Eigen::Matrix3d(assembled.block(Eigen::Index(3 * i), Eigen::Index(3 * i), 3, 3)) -
                                         blocks[i]).norm() / blocks[i].norm());
  EXPECT_LT(block_error, 1e-13);
  // The corrected energy differs from plain LPS's: the correction acts.
  EXPECT_GT(std::abs(op.energyByDefinition(u) / plain_op.energyByDefinition(u) - 1), 1e-3);
  Eigen::VectorXd rigid(Eigen::Index(3 * n));
  for (size_t i = 0; i < n; ++i) {
    const Vec3& x = b.d.points.x[i];
    rigid.segment<3>(3 * Eigen::Index(i)) = Vec3(0.3, -0.2, 0.1) + Vec3(0.2, -0.5, 0.7).cross(x);
  }
  EXPECT_LT(op.apply(rigid).norm(), 1e-11 * op.apply(u).norm() * rigid.norm() / u.norm());
}

// In the bulk of a lattice the correction is the discrete moments' error
// only, at the faces it is the cut family's: several times larger (measured
// at δ = 3.015h, smooth ω: the largest change of a bond's deviatoric weight
// is 0.25 in the bulk, 2.2 near a face).
TEST(PositionAware, BulkCorrectionIsSmall) {
  const std::string cube =
      "[material]\nbulk_modulus = 140.0\npoisson_ratio = 0.25\n[pd]\nspacing = 1.0\nhorizon = 3.015\n"
      "[[pd.boxes]]\nmin = [0, 0, 0]\nmax = [13, 13, 13]\n"
      "[[pd.regions]]\nkind = \"dirichlet\"\nwhere = \"x < 1\"\nu = [\"0\", \"0\", \"0\"]\n";
  const Built b = build(cube);
  const LpsBondWeights corrected = positionAwareWeights(b.d.points, b.family, b.d.settings.horizon);
  const LpsBondWeights plain = plainLpsWeights(b.family);
  double bulk = 0, face = 0;
  for (size_t i = 0; i < b.family.size(); ++i) {
    const Vec3& x = b.d.points.x[i];
    const double depth = std::min((x.array()).minCoeff(), (13 - x.array()).minCoeff());
    double change = 0;
    for (int64_t e = b.family.begin(i); e < b.family.end(i); ++e)
      if (plain.deviatoric[size_t(e)] > 0)
        change = std::max(change, std::abs(corrected.deviatoric[size_t(e)] / plain.deviatoric[size_t(e)] - 1));
    (depth > 3.1 ? bulk : face) = std::max(depth > 3.1 ? bulk : face, change);
  }
  std::cout << "largest deviatoric change: bulk " << bulk << ", near a face " << face << "\n";
  EXPECT_GT(bulk, 0);  // the lattice's moments are not the continuum's
  EXPECT_GT(face, 4 * bulk);
}

// The affine patch test still holds in the interior (free points whose whole
// 2δ neighbourhood is bulk): the corrected model solves it exactly, on both
// bond-loop paths.
TEST(PositionAware, AffinePatchExactOnBondLoopPaths) {
  for (const char* solver : {"direct", "matrix_free"}) {
    std::string text = pdtest::patchScene(15, 6, 9, 0.3, "full");
    text.replace(text.find("[pd]\n"), 5,
                 "[pd]\nsolver = \"" + std::string(solver) + "\"\ncg_tolerance = 1e-13\nsurface_correction = \"position_aware\"\n");
    NonlocalProblem problem(pdtest::read(text, RunMode::kStandalone), nullptr);
    problem.run();
    const Eigen::VectorXd u = problem.solve({});
    double e2 = 0, x2 = 0;
    for (size_t i = 0; i < problem.points().size(); ++i)
      if (problem.points().region[i] == Region::kFree) {
        e2 += (u.segment<3>(3 * Eigen::Index(i)) - problem.points().exact[i]).squaredNorm();
        x2 += problem.points().exact[i].squaredNorm();
      }
    EXPECT_LT(std::sqrt(e2 / x2), 1e-10) << solver;
  }
}

TEST(PositionAware, SceneKeys) {
  auto message = [](const std::string& text) -> std::string {
    try {
      pdtest::read(text, RunMode::kStandalone);
    } catch (const obm::Error& e) {
      return e.what();
    }
    return "";
  };
  const std::string bad = message(plate("surface_correction = \"pals\"\n"));
  EXPECT_NE(bad.find("surface_correction"), std::string::npos) << bad;
  EXPECT_NE(bad.find("position_aware"), std::string::npos) << bad;
  const std::string fft = message(plate("surface_correction = \"position_aware\"\nsolver = \"lattice_fft\"\n"));
  EXPECT_NE(fft.find("surface_correction"), std::string::npos) << fft;
  EXPECT_NE(fft.find("lattice_fft"), std::string::npos) << fft;
  EXPECT_NE(fft.find("kernel"), std::string::npos) << fft;
  // With no solver key, a standalone lattice goes to matrix_free, not the FFT.
  const Discretization d = pdtest::read(plate("surface_correction = \"position_aware\"\n"), RunMode::kStandalone);
  EXPECT_EQ(d.settings.solver->name(), "matrix_free");
  EXPECT_NE(d.settings.solver_choice.find("surface_correction"), std::string::npos) << d.settings.solver_choice;
  const Discretization plain = pdtest::read(plate(), RunMode::kStandalone);
  EXPECT_EQ(plain.settings.solver->name(), "lattice_fft");
}

// A family with a single layer of points is too flat for the constraints:
// refused, naming the point and the cure.
TEST(PositionAware, FlatFamilyRefused) {
  const std::string sheet =
      "[material]\nbulk_modulus = 140.0\npoisson_ratio = 0.25\n[pd]\nspacing = 1.0\nhorizon = 2.015\n"
      "[[pd.boxes]]\nmin = [0, 0, 0]\nmax = [8, 8, 1]\n"
      "[[pd.regions]]\nkind = \"dirichlet\"\nwhere = \"x < 1\"\nu = [\"0\", \"0\", \"0\"]\n";
  const Built b = build(sheet);
  try {
    positionAwareWeights(b.d.points, b.family, b.d.settings.horizon);
    FAIL() << "a one-layer sheet was accepted";
  } catch (const obm::NumericalError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("too flat"), std::string::npos) << what;
    EXPECT_NE(what.find("point 0"), std::string::npos) << what;
  }
}

// The thinnest chord, not the bounding box: an L whose arm is 2 thick in a
// 10 × 10 × 6 box; a block whose hole leaves a ligament 1.5 wide.
TEST(SurfaceEffect, FindsTheThinnestPartOfALatticeBody) {
  const std::string head =
      "[material]\nbulk_modulus = 140.0\npoisson_ratio = 0.25\n[pd]\nspacing = 0.5\nhorizon = 1.0075\n";
  const std::string fixed = "[[pd.regions]]\nkind = \"dirichlet\"\nwhere = \"x < 0.6\"\nu = [\"0\", \"0\", \"0\"]\n";
  const Discretization l = pdtest::read(head +
                                            "[[pd.boxes]]\nmin = [0, 0, 0]\nmax = [10, 4, 6]\n"
                                            "[[pd.boxes]]\nmin = [0, 4, 0]\nmax = [2, 10, 6]\n" + fixed,
                                        RunMode::kStandalone);
  const SurfaceEffect arm = surfaceEffect(l.points, l.settings);
  EXPECT_DOUBLE_EQ(arm.thickness, 2.0);
  EXPECT_EQ(arm.axis, 0);
  EXPECT_GT(arm.where.y(), 4.0);  // in the arm, not the foot
  const std::string warning = surfaceEffectWarning(l.points, l.settings);
  EXPECT_NE(warning.find("2 thick along x"), std::string::npos) << warning;
  const Discretization holed = pdtest::read(head +
                                                "[[pd.boxes]]\nmin = [0, 0, 0]\nmax = [10, 10, 10]\n"
                                                "[[pd.holes]]\nshape = \"box\"\nmin = [3, 3, -1]\nmax = [8.5, 7, 11]\n" + fixed,
                                            RunMode::kStandalone);
  const SurfaceEffect ligament = surfaceEffect(holed.points, holed.settings);
  EXPECT_DOUBLE_EQ(ligament.thickness, 1.5);
  EXPECT_EQ(ligament.axis, 0);
  EXPECT_GT(ligament.where.x(), 8.5);
}
