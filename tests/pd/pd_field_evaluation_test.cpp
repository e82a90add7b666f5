// The PD field at arbitrary points (FE control nodes on Γ_c): affine fields
// reproduced inside, on faces, edges and corners; points outside refused with
// their index; mirror symmetry; bond filters keep the faces of a notch apart.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <random>

#include "obm/errors.hpp"
#include "obm/pd/field_evaluation.hpp"

using namespace obm::pd;

namespace {

constexpr double kSpacing = 0.25;
const Vec3 kBoxMin(0, 0, 0);
const Vec3 kBoxMax(2, 1, 1);

// Cell centres of the lattice of spacing h filling [lo, hi] (as the scene's
// [[pd.boxes]] generate them), `jitter` × h random displacement per point.
PointCloud latticeCloud(const Vec3& lo, const Vec3& hi, double h, double jitter = 0) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> shift(-jitter * h, jitter * h);
  PointCloud cloud;
  const Eigen::Vector3i n = ((hi - lo) / h).array().round().cast<int>();
  for (int i = 0; i < n[0]; ++i)
    for (int j = 0; j < n[1]; ++j)
      for (int k = 0; k < n[2]; ++k) {
        Vec3 x = lo + h * Vec3(i + 0.5, j + 0.5, k + 0.5);
        if (jitter > 0) x += Vec3(shift(rng), shift(rng), shift(rng));
        cloud.x.push_back(x);
        cloud.volume.push_back(h * h * h);
        cloud.region.push_back(Region::kFree);
        cloud.in_overlap.push_back(0);
      }
  return cloud;
}

Eigen::VectorXd sample(const PointCloud& cloud, const std::function<Vec3(const Vec3&)>& field) {
  Eigen::VectorXd u(3 * cloud.size());
  for (size_t i = 0; i < cloud.size(); ++i) u.segment<3>(3 * i) = field(cloud.x[i]);
  return u;
}

void append(std::vector<double>& queries, const Vec3& q) {
  queries.insert(queries.end(), {q[0], q[1], q[2]});
}

Vec3 queryAt(const std::vector<double>& queries, size_t i) {
  return Vec3(queries[3 * i], queries[3 * i + 1], queries[3 * i + 2]);
}

// Where FE control nodes go: every vertex of the lattice cells (an FE mesh
// that matches the lattice) — interior nodes, face nodes, edge nodes and the
// eight corners — plus random points inside and on every face and edge.
std::vector<double> insideAndBoundaryQueries(const Vec3& lo, const Vec3& hi, double h) {
  std::vector<double> queries;
  const Eigen::Vector3i n = ((hi - lo) / h).array().round().cast<int>();
  for (int i = 0; i <= n[0]; ++i)
    for (int j = 0; j <= n[1]; ++j)
      for (int k = 0; k <= n[2]; ++k) append(queries, lo + h * Vec3(i, j, k));

  std::mt19937 rng(42);
  std::uniform_real_distribution<double> unit(0, 1);
  auto randomIn = [&] { return Vec3(unit(rng), unit(rng), unit(rng)); };
  auto point = [&](const Vec3& t) { return Vec3(lo.array() + t.array() * (hi - lo).array()); };
  for (int s = 0; s < 100; ++s) append(queries, point(randomIn()));
  for (int axis = 0; axis < 3; ++axis)
    for (double side : {0.0, 1.0})
      for (int s = 0; s < 10; ++s) {  // faces
        Vec3 t = randomIn();
        t[axis] = side;
        append(queries, point(t));
      }
  for (int axis = 0; axis < 3; ++axis)  // edges: along `axis`, the others at 0 or 1
    for (double a : {0.0, 1.0})
      for (double b : {0.0, 1.0})
        for (int s = 0; s < 5; ++s) {
          Vec3 t = randomIn();
          t[(axis + 1) % 3] = a;
          t[(axis + 2) % 3] = b;
          append(queries, point(t));
        }
  return queries;
}

Vec3 affine(const Vec3& x) {
  const Vec3 c(0.3, -0.7, 1.1);
  Eigen::Matrix3d H;
  H << 1.2, -0.4, 0.7,  //
      0.3, 2.1, -1.5,   //
      -0.8, 0.6, 0.9;
  return c + H * x;
}

// The largest |u| component over the queries, the scale of "relative".
double maxAbs(const std::vector<double>& queries) {
  double scale = 0;
  for (size_t i = 0; i < queries.size() / 3; ++i)
    scale = std::max(scale, affine(queryAt(queries, i)).cwiseAbs().maxCoeff());
  return scale;
}

void expectAffineReproduced(const PointCloud& cloud, double h, const std::vector<double>& queries) {
  const FieldEvaluator evaluator(cloud, h);
  const std::vector<double> values = evaluator.evaluate(sample(cloud, affine), queries);
  ASSERT_EQ(values.size(), queries.size());
  const double scale = maxAbs(queries);
  double worst = 0;
  for (size_t i = 0; i < queries.size() / 3; ++i) {
    const Vec3 q = queryAt(queries, i);
    const double error = (Vec3(values[3 * i], values[3 * i + 1], values[3 * i + 2]) - affine(q))
                             .cwiseAbs()
                             .maxCoeff() /
                         scale;
    worst = std::max(worst, error);
    EXPECT_LT(error, 1e-12) << "at (" << q.transpose() << ")";
  }
  std::cout << queries.size() / 3 << " queries, worst relative error " << worst << "\n";
}

std::string messageOf(const std::function<void()>& call) {
  try {
    call();
  } catch (const obm::Error& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace

TEST(PdFieldEvaluation, AffineFieldReproducedInsideOnFacesEdgesAndCorners) {
  const PointCloud cloud = latticeCloud(kBoxMin, kBoxMax, kSpacing);
  expectAffineReproduced(cloud, kSpacing, insideAndBoundaryQueries(kBoxMin, kBoxMax, kSpacing));
}

// Mesh points (element centroids) are not on a lattice; a linear basis does
// not care.
TEST(PdFieldEvaluation, AffineFieldReproducedOnAnIrregularCloud) {
  const PointCloud cloud = latticeCloud(kBoxMin, kBoxMax, kSpacing, 0.3);
  expectAffineReproduced(cloud, kSpacing, insideAndBoundaryQueries(kBoxMin, kBoxMax, kSpacing));
}

// One spacing beyond a face the nearest PD point is 1.5h away, exactly the
// reach: refused (the reach is exclusive). Half a spacing beyond it is within
// the tolerance the reach gives and extrapolates linearly.
TEST(PdFieldEvaluation, QueryOutsideTheBodyIsRefusedWithItsIndex) {
  const PointCloud cloud = latticeCloud(kBoxMin, kBoxMax, kSpacing);
  const FieldEvaluator evaluator(cloud, kSpacing);
  const Eigen::VectorXd u = sample(cloud, affine);

  std::vector<double> queries;
  append(queries, Vec3(1.0, 0.5, 0.5));
  append(queries, Vec3(2.0 + 0.5 * kSpacing, 0.5, 0.5));
  append(queries, Vec3(2.0 + kSpacing, 0.5, 0.5));
  append(queries, Vec3(-3.0, 0.5, 0.5));
  const std::string message = messageOf([&] { evaluator.evaluate(u, queries); });
  EXPECT_NE(message.find("query point 2 at (2.25, 0.5, 0.5)"), std::string::npos) << message;
  EXPECT_NE(message.find("outside"), std::string::npos) << message;
  EXPECT_THROW(evaluator.evaluate(u, queries), obm::ConfigError);

  queries.resize(6);
  const std::vector<double> values = evaluator.evaluate(u, queries);
  const Vec3 beyond = queryAt(queries, 1);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(values[3 + k], affine(beyond)[k], 1e-12 * maxAbs(queries));

  const std::string far = messageOf([&] { evaluator.evaluate(u, {0.5, 0.5, -3.0}); });
  EXPECT_NE(far.find("query point 0 at (0.5, 0.5, -3)"), std::string::npos) << far;
}

// A cloud symmetric about x = 1 and a mirror-symmetric field (u_x odd in
// x − 1, u_y and u_z even) give mirrored values at mirrored query points.
TEST(PdFieldEvaluation, MirrorSymmetricCloudAndFieldGiveMirroredValues) {
  const PointCloud cloud = latticeCloud(kBoxMin, kBoxMax, kSpacing);
  // Built from |x − 1| so that the data are symmetric exactly, not up to libm.
  auto field = [](const Vec3& x) {
    const double s = x[0] - 1, a = std::abs(s), sign = s < 0 ? -1.0 : 1.0;
    return Vec3(sign * (std::sin(M_PI * a) * (1 + x[1] * x[2]) + a * a * a),
                std::cos(a) * (x[1] * x[1] + x[2]), a * a * std::exp(x[2]) + x[1]);
  };
  const FieldEvaluator evaluator(cloud, kSpacing);
  const Eigen::VectorXd u = sample(cloud, field);

  // Queries in the half x ≥ 1 (faces, edges and corners included) and their
  // mirror images; 2 − x is exact there (Sterbenz), so the images are exact.
  std::vector<double> right;
  const std::vector<double> all = insideAndBoundaryQueries(kBoxMin, kBoxMax, kSpacing);
  for (size_t i = 0; i < all.size() / 3; ++i)
    if (all[3 * i] >= 1) append(right, queryAt(all, i));
  std::vector<double> left = right;
  for (size_t i = 0; i < left.size() / 3; ++i) left[3 * i] = 2 - left[3 * i];

  const std::vector<double> v_right = evaluator.evaluate(u, right);
  const std::vector<double> v_left = evaluator.evaluate(u, left);
  const double scale = u.cwiseAbs().maxCoeff();
  double worst = 0;
  for (size_t i = 0; i < right.size() / 3; ++i) {
    const double odd = std::abs(v_right[3 * i] + v_left[3 * i]) / scale;
    const double even = std::max(std::abs(v_right[3 * i + 1] - v_left[3 * i + 1]),
                                 std::abs(v_right[3 * i + 2] - v_left[3 * i + 2])) / scale;
    worst = std::max({worst, odd, even});
    EXPECT_LT(odd, 1e-13) << "at (" << queryAt(right, i).transpose() << ")";
    EXPECT_LT(even, 1e-13) << "at (" << queryAt(right, i).transpose() << ")";
  }
  std::cout << right.size() / 3 << " mirrored pairs, worst asymmetry " << worst << "\n";
}

// A notch at x = 1 through the whole section, a field that jumps across it:
// a query on either side sees only its own side.
TEST(PdFieldEvaluation, BondFilterKeepsTheSidesOfANotchApart) {
  const PointCloud cloud = latticeCloud(kBoxMin, kBoxMax, kSpacing);
  Rectangle notch;
  notch.origin = Vec3(1, -0.5, -0.5);
  notch.edge_a = Vec3(0, 2, 0);
  notch.edge_b = Vec3(0, 0, 2);
  notch.name = "notch";
  const Eigen::VectorXd u =
      sample(cloud, [](const Vec3& x) { return x[0] < 1 ? Vec3(0, 0, 0) : Vec3(1, 1, 1); });
  const std::vector<double> queries = {1 - 0.1, 0.5, 0.5,  1 - 0.1, 0.0, 1.0,
                                       1 + 0.1, 0.5, 0.5,  1 + 0.1, 1.0, 0.0};

  const std::vector<double> values = FieldEvaluator(cloud, kSpacing, {notch}).evaluate(u, queries);
  for (int k = 0; k < 6; ++k) EXPECT_EQ(values[k], 0.0) << k;  // only zeros used: exactly zero
  for (int k = 6; k < 12; ++k) EXPECT_NEAR(values[k], 1.0, 1e-14) << k;

  // Without the filter the fit mixes the sides: the test does test the filter.
  const std::vector<double> mixed = FieldEvaluator(cloud, kSpacing).evaluate(u, queries);
  EXPECT_GT(std::abs(mixed[0]), 1e-3);
}

TEST(PdFieldEvaluation, NonFiniteQueryIsRefusedWithItsIndex) {
  const PointCloud cloud = latticeCloud(kBoxMin, kBoxMax, kSpacing);
  const FieldEvaluator evaluator(cloud, kSpacing);
  const Eigen::VectorXd u = sample(cloud, affine);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();

  EXPECT_THROW(evaluator.evaluate(u, {0.5, 0.5, 0.5, 0.5, nan, 0.5}), obm::ProtocolError);
  const std::string message = messageOf([&] { evaluator.evaluate(u, {0.5, 0.5, 0.5, 0.5, nan, 0.5}); });
  EXPECT_NE(message.find("query point 1"), std::string::npos) << message;
  EXPECT_THROW(evaluator.evaluate(u, {inf, 0.5, 0.5}), obm::ProtocolError);
  EXPECT_THROW(evaluator.evaluate(u, {0.5, 0.5}), obm::ProtocolError);  // not a multiple of 3
}

TEST(PdFieldEvaluation, BadArgumentsAreRefused) {
  const PointCloud cloud = latticeCloud(kBoxMin, kBoxMax, kSpacing);
  EXPECT_THROW(FieldEvaluator(cloud, 0.0), obm::ConfigError);
  EXPECT_THROW(FieldEvaluator(PointCloud{}, kSpacing), obm::ConfigError);
  const FieldEvaluator evaluator(cloud, kSpacing);
  EXPECT_THROW(evaluator.evaluate(Eigen::VectorXd::Zero(5), {0.5, 0.5, 0.5}), obm::Error);
  Eigen::VectorXd u = sample(cloud, affine);
  u[0] = std::numeric_limits<double>::quiet_NaN();  // the point at (h/2, h/2, h/2)
  EXPECT_THROW(evaluator.evaluate(u, {0.0, 0.0, 0.0}), obm::NumericalError);
}
