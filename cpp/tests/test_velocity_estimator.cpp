// Relative velocity by partial velocity evaluation (paper eqs. (14)-(16), docs/model.md §4.5).
// Noise-free optic flow from observe() must give the true UAV-minus-target velocity to
// machine precision; the closed-form least squares must match a generic solver.

#include <Eigen/QR>
#include <Eigen/SVD>

#include <cmath>
#include <cstring>
#include <limits>

#include "test_util.hpp"

namespace uavtrack {
namespace {

using test::kPi;
using test::matrices_close;
using test::matrices_near;

constexpr Scalar kNaN = std::numeric_limits<Scalar>::quiet_NaN();

// 2N x 3 in use; fully dynamic because JacobiSVD's thin U/V need dynamic columns.
using MatX3 = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
using VecX = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;

// What a detector and the IMU would hand the estimator, noise free.
struct Scene {
  CameraPose pose;
  Points3 P;
  Vec3 target_velocity = Vec3::Zero();
  ImageMeasurement image;
  Vec3 true_delta_v_I() const { return pose.velocity_I - target_velocity; }
  Scalar height() const { return -pose.position_I.z(); }
};

Scene make_scene(const CameraPose& pose, const Points3& P, const Vec3& target_velocity) {
  Scene s;
  s.pose = pose;
  s.P = P;
  s.target_velocity = target_velocity;
  EXPECT_EQ(observe(Camera{}, pose, P, test::constant_rows(P.rows(), target_velocity), s.image),
            Status::kOk);
  EXPECT_EQ(s.image.visible_count, P.rows());
  return s;
}

// The velocity estimated from the scene's image through the whole chain.
VelocityEstimate estimate(const Scene& s, Status expected = Status::kOk) {
  VelocityEstimate out;
  EXPECT_EQ(estimate_relative_velocity_from_image(Camera{}, VelocityEstimatorParams{}, s.image.px,
                                                  s.image.px_rate, s.pose.rpy, s.pose.omega_B,
                                                  s.height(), out),
            expected);
  return out;
}

// Exact recovery: rounding of px ~1e-14 px, amplified by h/f and the conditioning of L_v
// (~10-100), gives ~1e-12 m/s; 1e-9 leaves a wide margin and still catches any model error.
constexpr double kExact = 1e-9;

TEST(VelocityEstimator, TranslationOnly) {
  std::mt19937 rng(test::kSeed);
  for (int i = 0; i < 20; ++i) {
    CameraPose pose;
    pose.position_I = Vec3(test::uniform(rng, -1, 1), test::uniform(rng, -1, 1),
                           -test::uniform(rng, 1.5, 5));
    pose.rpy = Vec3(0, 0, test::uniform(rng, -kPi, kPi));
    pose.velocity_I = test::uniform_vec3(rng, -2, 2);
    const Scene s = make_scene(pose, test::rectangle_target(), Vec3::Zero());
    const VelocityEstimate out = estimate(s);
    EXPECT_TRUE(matrices_near(out.delta_v_I, s.true_delta_v_I(), kExact)) << "case " << i;
    EXPECT_EQ(out.rank, 3);
    EXPECT_EQ(out.bad_index, -1);
  }
}

TEST(VelocityEstimator, YawRateOnlyGivesZeroVelocity) {
  // Hovering and turning about the vertical: the features circle the image centre, but the
  // relative velocity is zero. The L_psi term must absorb all of the flow.
  for (const Scalar yaw_rate : {0.3, -1.2}) {
    CameraPose pose;
    pose.position_I = Vec3(0.6, -0.4, -3);
    pose.rpy = Vec3(0, 0, 0.2);
    pose.omega_B = Vec3(0, 0, yaw_rate);
    const Scene s = make_scene(pose, test::irregular_target(), Vec3::Zero());
    EXPECT_GT(s.image.px_rate.cwiseAbs().maxCoeff(), 1.0);
    const VelocityEstimate out = estimate(s);
    EXPECT_TRUE(matrices_near(out.delta_v_I, Vec3::Zero(), kExact));
  }
}

TEST(VelocityEstimator, RollAndPitchRatesGiveZeroVelocity) {
  // Rocking in roll and pitch while hovering: large real-image flow, none of it is velocity.
  std::mt19937 rng(test::kSeed);
  for (int i = 0; i < 20; ++i) {
    CameraPose pose;
    pose.position_I = Vec3(test::uniform(rng, -1, 1), test::uniform(rng, -1, 1), -2.5);
    pose.rpy = Vec3(test::uniform(rng, -0.3, 0.3), test::uniform(rng, -0.3, 0.3),
                    test::uniform(rng, -kPi, kPi));
    pose.omega_B = Vec3(test::uniform(rng, -1, 1), test::uniform(rng, -1, 1), 0);
    const Scene s = make_scene(pose, test::rectangle_target(), Vec3::Zero());
    const VelocityEstimate out = estimate(s);
    EXPECT_TRUE(matrices_near(out.delta_v_I, Vec3::Zero(), kExact)) << "case " << i;
  }
}

TEST(VelocityEstimator, MovingTargetUnderHoveringUav) {
  CameraPose pose;
  pose.position_I = Vec3(1, 1.5, -3);
  pose.rpy = Vec3(0.05, -0.08, 0.2);
  const Vec3 target_velocity(0.4, -0.25, 0);
  const Scene s = make_scene(pose, test::rectangle_target(), target_velocity);
  const VelocityEstimate out = estimate(s);
  EXPECT_TRUE(matrices_near(out.delta_v_I, -target_velocity, kExact));
}

TEST(VelocityEstimator, AllMotionsCombined) {
  // Random tilted, turning, translating UAV (vertical velocity included) above a target that
  // translates on the ground: both paper targets and a 16-point (kMaxFeatures) random one.
  std::mt19937 rng(test::kSeed);
  Points3 big(kMaxFeatures, 3);
  for (int k = 0; k < kMaxFeatures; ++k) {
    big.row(k) << test::uniform(rng, -0.4, 0.4), test::uniform(rng, -0.4, 0.4), 0;
  }
  for (const Points3& P : {test::rectangle_target(), test::irregular_target(), big}) {
    for (int i = 0; i < 100; ++i) {
      const CameraPose pose = test::random_pose(rng);
      const Vec3 target_velocity(test::uniform(rng, -1, 1), test::uniform(rng, -1, 1), 0);
      const Scene s = make_scene(pose, P, target_velocity);
      const VelocityEstimate out = estimate(s);
      EXPECT_TRUE(matrices_near(out.delta_v_I, s.true_delta_v_I(), kExact))
          << "case " << i << ", N = " << P.rows();
      EXPECT_TRUE(matrices_near(
          out.delta_v_V, yaw_rotation(pose.rpy.z()).transpose() * s.true_delta_v_I(), kExact));
      EXPECT_EQ(out.rank, 3);
    }
  }
}

TEST(VelocityEstimator, TwoFeaturesAreEnough) {
  // Two distinct features give 4 equations for 3 unknowns (docs/model.md §4.5: N >= 2).
  std::mt19937 rng(test::kSeed);
  const Points3 P = test::points3({Vec3(0.2, 0.1, 0), Vec3(-0.1, -0.3, 0)});
  for (int i = 0; i < 20; ++i) {
    const CameraPose pose = test::random_pose(rng);
    const Scene s = make_scene(pose, P, Vec3(0.3, -0.2, 0));
    EXPECT_TRUE(matrices_near(estimate(s).delta_v_I, s.true_delta_v_I(), kExact)) << i;
  }
}

TEST(VelocityEstimator, InteractionMatrixPredictsVirtualFeatureVelocities) {
  // Eq. (14) for each feature: d(vp_k)/dt = L_vk dv_V + L_psik psi_dot, with the virtual flow
  // from the exact reprojection derivative and the true velocities.
  std::mt19937 rng(test::kSeed);
  const Camera camera;
  for (int i = 0; i < 50; ++i) {
    const CameraPose pose = test::random_pose(rng);
    const Vec3 target_velocity(test::uniform(rng, -1, 1), test::uniform(rng, -1, 1), 0);
    const Scene s = make_scene(pose, test::irregular_target(), target_velocity);
    Points2 v_px, v_px_rate;
    ASSERT_EQ(virtual_feature_velocities(camera, s.image.px, s.image.px_rate, pose.rpy,
                                         pose.omega_B, v_px, v_px_rate),
              Status::kOk);
    Vec3 rpy_rate;
    ASSERT_EQ(euler_rates(pose.rpy, pose.omega_B, rpy_rate), Status::kOk);
    const Vec3 dv_V = yaw_rotation(pose.rpy.z()).transpose() * s.true_delta_v_I();
    for (Eigen::Index k = 0; k < v_px.rows(); ++k) {
      Mat23 L_v;
      Vec2 L_psi;
      interaction_matrix(camera, v_px.row(k).transpose(), s.height(), L_v, L_psi);
      EXPECT_TRUE(matrices_close(Vec2(L_v * dv_V + L_psi * rpy_rate.z()),
                                 v_px_rate.row(k).transpose(), 1e-11, 1e-10))
          << "case " << i << ", feature " << k;
    }
  }
  // The matrices themselves.
  Mat23 L_v;
  Vec2 L_psi;
  interaction_matrix(camera, Vec2(12, -30), 2, L_v, L_psi);
  Mat23 expected;
  expected << -106.5, 0, 6, 0, -106.5, -15;
  EXPECT_TRUE(matrices_near(L_v, expected, 1e-13));
  EXPECT_TRUE(matrices_near(L_psi, Vec2(-30, -12), 0.0));
}

// The stacked 2N x 3 system of eq. (16): A = [L_v1; ...; L_vN], b_k = vp_k' - L_psik psi_dot.
void stack_system(const Camera& camera, const Points2& v_px, const Points2& v_px_rate, Scalar h,
                  Scalar yaw_rate, MatX3& A, VecX& b) {
  const Eigen::Index n = v_px.rows();
  A.resize(2 * n, 3);
  b.resize(2 * n);
  for (Eigen::Index k = 0; k < n; ++k) {
    Mat23 L_v;
    Vec2 L_psi;
    interaction_matrix(camera, v_px.row(k).transpose(), h, L_v, L_psi);
    A.middleRows<2>(2 * k) = L_v;
    b.segment<2>(2 * k) = v_px_rate.row(k).transpose() - L_psi * yaw_rate;
  }
}

TEST(VelocityEstimator, LeastSquaresMatchesGenericSolvers) {
  // With noisy flow the least-squares problem has a non-zero residual, so agreement with SVD
  // and pivoted-QR solvers tests the closed-form minimiser itself, not just consistency.
  std::mt19937 rng(test::kSeed);
  std::normal_distribution<Scalar> noise(0, 0.7);  // px/s, the paper's flow noise
  const Camera camera;
  const VelocityEstimatorParams params;
  for (int i = 0; i < 100; ++i) {
    const int n = 2 + i % (kMaxFeatures - 1);  // 2 .. 16 features
    const Scalar h = test::uniform(rng, 0.5, 6), yaw = test::uniform(rng, -kPi, kPi);
    const Scalar yaw_rate = test::uniform(rng, -1, 1);
    const Vec3 dv_V = test::uniform_vec3(rng, -1, 1);
    // Flow of the model (14) for a random velocity, plus noise.
    Points2 v_px(n, 2), v_px_rate(n, 2);
    for (int k = 0; k < n; ++k) {
      v_px.row(k) << test::uniform(rng, -60, 60), test::uniform(rng, -60, 60);
      Mat23 L_v;
      Vec2 L_psi;
      interaction_matrix(camera, v_px.row(k).transpose(), h, L_v, L_psi);
      const Vec2 flow = L_v * dv_V + L_psi * yaw_rate;
      v_px_rate.row(k) << flow.x() + noise(rng), flow.y() + noise(rng);
    }
    VelocityEstimate out;
    ASSERT_EQ(estimate_relative_velocity(camera, params, v_px, v_px_rate, h, yaw, yaw_rate, out),
              Status::kOk);

    MatX3 A;
    VecX b;
    stack_system(camera, v_px, v_px_rate, h, yaw_rate, A, b);
    const Eigen::JacobiSVD<MatX3> svd(A, Eigen::ComputeThinU | Eigen::ComputeThinV);
    const Vec3 x_svd = svd.solve(b);
    const Vec3 x_qr = A.colPivHouseholderQr().solve(b);
    // Backward-stable solvers of a problem with condition ~1e2: agreement ~1e-13 relative.
    EXPECT_TRUE(matrices_close(out.delta_v_V, x_svd, 1e-10, 1e-12)) << "case " << i;
    EXPECT_TRUE(matrices_close(out.delta_v_V, x_qr, 1e-10, 1e-12)) << "case " << i;
    EXPECT_TRUE(matrices_close(out.delta_v_I, Vec3(yaw_rotation(yaw) * x_svd), 1e-10, 1e-12));
    // What must hold at the minimiser: the residual is orthogonal to the columns of A.
    const VecX r = A * out.delta_v_V - b;
    EXPECT_LT((A.transpose() * r).norm(), 1e-10 * A.norm() * b.norm()) << "case " << i;

    // Closed-form singular values against Jacobi SVD, descending.
    const Vec3 sv = svd.singularValues();
    for (int j = 0; j < 3; ++j) {
      EXPECT_NEAR(out.singular_values(j), sv(j), 1e-10 * sv(j)) << "case " << i << ", j " << j;
    }
    EXPECT_EQ(out.rank, 3);
    EXPECT_NEAR(out.condition_number, sv(0) / sv(2), 1e-10 * sv(0) / sv(2));
  }
}

TEST(VelocityEstimator, CoincidentFeaturesAreRankDeficient) {
  const Camera camera;
  const VelocityEstimatorParams params;
  for (const int n : {2, 5}) {
    const Points2 v_px = Points2::Constant(n, 2, 0).rowwise() + Vec2(12, -7).transpose();
    const Points2 v_px_rate = Points2::Constant(n, 2, 3);
    VelocityEstimate out;
    EXPECT_EQ(estimate_relative_velocity(camera, params, v_px, v_px_rate, 2, 0.3, 0.1, out),
              Status::kRankDeficient);
    EXPECT_EQ(out.rank, 2);
    EXPECT_TRUE(std::isinf(out.condition_number));
    // The singular values are still reported, and they are those of L_v.
    MatX3 A;
    VecX b;
    stack_system(camera, v_px, v_px_rate, 2, 0.1, A, b);
    const Vec3 sv = Eigen::JacobiSVD<MatX3>(A).singularValues();
    EXPECT_NEAR(out.singular_values(0), sv(0), 1e-10 * sv(0));
    EXPECT_NEAR(out.singular_values(1), sv(1), 1e-10 * sv(0));
    EXPECT_NEAR(out.singular_values(2), 0.0, 1e-10 * sv(0));
  }
  // From the image: four pixels on top of each other.
  Points2 px(4, 2), px_rate(4, 2);
  px.rowwise() = Vec2(90, 55).transpose();
  px_rate.rowwise() = Vec2(1, -2).transpose();
  VelocityEstimate out;
  EXPECT_EQ(estimate_relative_velocity_from_image(camera, params, px, px_rate, Vec3(0.1, 0.1, 0),
                                                  Vec3::Zero(), 2, out),
            Status::kRankDeficient);
  EXPECT_EQ(out.rank, 2);
}

TEST(VelocityEstimator, RankToleranceIsRelative) {
  // Nearly coincident features: sigma_min / sigma_max ~ 1e-3, full rank at the default
  // tolerance, rank deficient when the tolerance is raised above that ratio.
  const Camera camera;
  const Points2 v_px = test::points2({Vec2(10, 10), Vec2(10.1, 10), Vec2(10, 10.1)});
  const Points2 v_px_rate = Points2::Zero(3, 2);
  VelocityEstimate out;
  ASSERT_EQ(estimate_relative_velocity(camera, VelocityEstimatorParams{}, v_px, v_px_rate, 2, 0,
                                       0, out),
            Status::kOk);
  const Scalar ratio = out.singular_values(2) / out.singular_values(0);
  EXPECT_GT(ratio, 1e-5);
  EXPECT_LT(ratio, 1e-2);
  VelocityEstimatorParams loose;
  loose.rank_tol = 2 * ratio;
  EXPECT_EQ(estimate_relative_velocity(camera, loose, v_px, v_px_rate, 2, 0, 0, out),
            Status::kRankDeficient);
  EXPECT_EQ(out.rank, 2);
}

TEST(VelocityEstimator, FromImageEqualsTheManualChain) {
  std::mt19937 rng(test::kSeed);
  const Camera camera;
  const VelocityEstimatorParams params;
  for (int i = 0; i < 50; ++i) {
    const CameraPose pose = test::random_pose(rng);
    const Scene s = make_scene(pose, test::irregular_target(), Vec3(0.2, 0.1, 0));
    // Perturb the flow so that the chain is exercised off the exact manifold too.
    Points2 px_rate = s.image.px_rate;
    px_rate(0, 0) += 3;
    px_rate(3, 1) -= 2;
    VelocityEstimate chain;
    ASSERT_EQ(estimate_relative_velocity_from_image(camera, params, s.image.px, px_rate, pose.rpy,
                                                    pose.omega_B, s.height(), chain),
              Status::kOk);
    Points2 v_px, v_px_rate;
    ASSERT_EQ(virtual_feature_velocities(camera, s.image.px, px_rate, pose.rpy, pose.omega_B,
                                         v_px, v_px_rate),
              Status::kOk);
    Vec3 rpy_rate;
    ASSERT_EQ(euler_rates(pose.rpy, pose.omega_B, rpy_rate), Status::kOk);
    VelocityEstimate manual;
    ASSERT_EQ(estimate_relative_velocity(camera, params, v_px, v_px_rate, s.height(), pose.rpy.z(),
                                         rpy_rate.z(), manual),
              Status::kOk);
    EXPECT_TRUE(matrices_close(chain.delta_v_I, manual.delta_v_I, 1e-12, 1e-13));
    EXPECT_TRUE(matrices_close(chain.delta_v_V, manual.delta_v_V, 1e-12, 1e-13));
    EXPECT_TRUE(matrices_close(chain.singular_values, manual.singular_values, 1e-14, 0.0));
    EXPECT_EQ(chain.rank, manual.rank);
  }
}

TEST(VelocityEstimator, ParamsValidate) {
  EXPECT_TRUE(VelocityEstimatorParams{}.validate().ok());
  for (const Scalar bad : {Scalar(-1e-3), Scalar(1), Scalar(2), kNaN}) {
    VelocityEstimatorParams params;
    params.rank_tol = bad;
    const Check check = params.validate();
    EXPECT_EQ(check.status, Status::kInvalidArgument);
    EXPECT_STREQ(check.field, "rank_tol");
    VelocityEstimate out;
    const Points2 v = test::points2({Vec2(1, 2), Vec2(-3, 4), Vec2(5, -6)});
    EXPECT_EQ(estimate_relative_velocity(Camera{}, params, v, v, 2, 0, 0, out),
              Status::kInvalidArgument);
  }
}

TEST(VelocityEstimator, Statuses) {
  const Camera camera;
  const VelocityEstimatorParams params;
  const Points2 v = test::points2({Vec2(1, 2), Vec2(-3, 4), Vec2(5, -6)});
  const Points2 rate = test::points2({Vec2(0.1, 0.2), Vec2(0.3, 0.4), Vec2(0.5, 0.6)});
  VelocityEstimate out;
  // N < 2.
  EXPECT_EQ(estimate_relative_velocity(camera, params, v.topRows(1), rate.topRows(1), 2, 0, 0, out),
            Status::kTooFewFeatures);
  EXPECT_EQ(estimate_relative_velocity(camera, params, Points2(0, 2), Points2(0, 2), 2, 0, 0, out),
            Status::kTooFewFeatures);
  const Points2 px = v.rowwise() + Vec2(80, 60).transpose();
  EXPECT_EQ(estimate_relative_velocity_from_image(camera, params, px.topRows(1), rate.topRows(1),
                                                  Vec3::Zero(), Vec3::Zero(), 2, out),
            Status::kTooFewFeatures);
  // Row counts differ.
  EXPECT_EQ(estimate_relative_velocity(camera, params, v, rate.topRows(2), 2, 0, 0, out),
            Status::kInvalidArgument);
  EXPECT_EQ(estimate_relative_velocity_from_image(camera, params, px, rate.topRows(2),
                                                  Vec3::Zero(), Vec3::Zero(), 2, out),
            Status::kInvalidArgument);
  // Height.
  EXPECT_EQ(estimate_relative_velocity(camera, params, v, rate, 0, 0, 0, out),
            Status::kInvalidArgument);
  EXPECT_EQ(estimate_relative_velocity(camera, params, v, rate, -1, 0, 0, out),
            Status::kInvalidArgument);
  EXPECT_EQ(estimate_relative_velocity(camera, params, v, rate, kNaN, 0, 0, out),
            Status::kNonFinite);
  EXPECT_EQ(estimate_relative_velocity_from_image(camera, params, px, rate, Vec3::Zero(),
                                                  Vec3::Zero(), -2, out),
            Status::kInvalidArgument);
  // Non-finite inputs name the row.
  Points2 bad = rate;
  bad(2, 0) = kNaN;
  EXPECT_EQ(estimate_relative_velocity(camera, params, v, bad, 2, 0, 0, out), Status::kNonFinite);
  EXPECT_EQ(out.bad_index, 2);
  EXPECT_EQ(estimate_relative_velocity_from_image(camera, params, px, bad, Vec3::Zero(),
                                                  Vec3::Zero(), 2, out),
            Status::kNonFinite);
  EXPECT_EQ(out.bad_index, 2);
  EXPECT_EQ(estimate_relative_velocity(camera, params, v, rate, 2, kNaN, 0, out),
            Status::kNonFinite);
  EXPECT_EQ(estimate_relative_velocity(camera, params, v, rate, 2, 0, kNaN, out),
            Status::kNonFinite);
  EXPECT_EQ(estimate_relative_velocity_from_image(camera, params, px, rate, Vec3::Zero(),
                                                  Vec3(0, kNaN, 0), 2, out),
            Status::kNonFinite);
  // Attitude at the Euler singularity; a ray above the horizon.
  EXPECT_EQ(estimate_relative_velocity_from_image(camera, params, px, rate, Vec3(0, kPi / 2, 0),
                                                  Vec3(0.1, 0, 0), 2, out),
            Status::kSingularAttitude);
  Points2 sky = px;
  sky.row(1) << 160, 60;
  EXPECT_EQ(estimate_relative_velocity_from_image(camera, params, sky, rate, Vec3(0, 1.3, 0),
                                                  Vec3::Zero(), 2, out),
            Status::kBehindCamera);
  EXPECT_EQ(out.bad_index, 1);
  // A bad camera.
  Camera bad_camera;
  bad_camera.focal_px = 0;
  EXPECT_EQ(estimate_relative_velocity(bad_camera, params, v, rate, 2, 0, 0, out),
            Status::kInvalidArgument);
  // Success resets bad_index.
  EXPECT_EQ(estimate_relative_velocity(camera, params, v, rate, 2, 0, 0, out), Status::kOk);
  EXPECT_EQ(out.bad_index, -1);
}

}  // namespace
}  // namespace uavtrack
