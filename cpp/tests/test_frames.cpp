// Frames and rotations (docs/model.md §1): ZYX Euler angles, R = Rz(yaw) Ry(pitch) Rx(roll),
// W(Phi) of paper eq. (3), angle wrapping.

#include <cmath>
#include <limits>

#include "test_util.hpp"

namespace uavtrack {
namespace {

using test::kPi;
using test::matrices_close;
using test::matrices_near;

using AngleAxis = Eigen::AngleAxis<Scalar>;

// An independent R_IB: Eigen's AngleAxis about the fixed axes, composed Rz * Ry * Rx.
Mat3 reference_rotation(const Vec3& rpy) {
  return (AngleAxis(rpy.z(), Vec3::UnitZ()) * AngleAxis(rpy.y(), Vec3::UnitY()) *
          AngleAxis(rpy.x(), Vec3::UnitX()))
      .toRotationMatrix();
}

Vec3 random_rpy(std::mt19937& rng, Scalar max_pitch = Scalar(1.5)) {
  return Vec3(test::uniform(rng, -kPi, kPi), test::uniform(rng, -max_pitch, max_pitch),
              test::uniform(rng, -kPi, kPi));
}

TEST(Frames, ElementaryRotationsMatchAngleAxis) {
  std::mt19937 rng(test::kSeed);
  for (int i = 0; i < 50; ++i) {
    const Scalar a = test::uniform(rng, -2 * kPi, 2 * kPi);
    EXPECT_TRUE(matrices_near(rot_x(a), AngleAxis(a, Vec3::UnitX()).toRotationMatrix(), 1e-14));
    EXPECT_TRUE(matrices_near(rot_y(a), AngleAxis(a, Vec3::UnitY()).toRotationMatrix(), 1e-14));
    EXPECT_TRUE(matrices_near(rot_z(a), AngleAxis(a, Vec3::UnitZ()).toRotationMatrix(), 1e-14));
  }
  // Active, right-handed: a positive yaw turns North (x) towards East (y).
  EXPECT_TRUE(matrices_near(rot_z(kPi / 2) * Vec3::UnitX(), Vec3::UnitY(), 1e-15));
}

TEST(Frames, RotationFromEulerIsOrthonormalAndMatchesReference) {
  std::mt19937 rng(test::kSeed);
  for (int i = 0; i < 200; ++i) {
    const Vec3 rpy = random_rpy(rng, kPi);  // any angles: R is defined everywhere
    const Mat3 R = rotation_from_euler(rpy);
    EXPECT_TRUE(matrices_near(R.transpose() * R, Mat3::Identity(), 1e-14));
    EXPECT_NEAR(R.determinant(), 1.0, 1e-14);
    EXPECT_TRUE(matrices_near(R, reference_rotation(rpy), 1e-14));
  }
}

TEST(Frames, RotationMapsBodyToInertial) {
  // Pitch up by 90 degrees: the body x axis (forward) points up, i.e. -z in NED.
  EXPECT_TRUE(matrices_near(rotation_from_euler(Vec3(0, kPi / 2, 0)) * Vec3::UnitX(),
                            -Vec3::UnitZ(), 1e-15));
  // Roll right by 90 degrees: the body y axis (right) points down (+z in NED).
  EXPECT_TRUE(matrices_near(rotation_from_euler(Vec3(kPi / 2, 0, 0)) * Vec3::UnitY(),
                            Vec3::UnitZ(), 1e-15));
}

TEST(Frames, YawTimesTiltEqualsRotationFromEuler) {
  std::mt19937 rng(test::kSeed);
  for (int i = 0; i < 100; ++i) {
    const Vec3 rpy = random_rpy(rng, kPi);
    EXPECT_TRUE(matrices_near(yaw_rotation(rpy.z()) * tilt_rotation(rpy.x(), rpy.y()),
                              rotation_from_euler(rpy), 1e-14));
    EXPECT_TRUE(matrices_near(yaw_rotation(rpy.z()), rot_z(rpy.z()), 1e-15));
    EXPECT_TRUE(matrices_near(tilt_rotation(rpy.x(), rpy.y()), rot_y(rpy.y()) * rot_x(rpy.x()),
                              1e-15));
  }
}

TEST(Frames, EulerRoundTripFromAngles) {
  std::mt19937 rng(test::kSeed);
  for (int i = 0; i < 500; ++i) {
    const Vec3 rpy = random_rpy(rng, Scalar(1.55));
    const Vec3 back = euler_from_rotation(rotation_from_euler(rpy));
    // Error of atan2 of entries accurate to ~1e-16, amplified by 1/cos(pitch) <= 50.
    EXPECT_TRUE(matrices_near(back, rpy, 1e-12)) << "rpy = " << rpy.transpose();
  }
}

TEST(Frames, EulerRoundTripFromRandomRotations) {
  std::mt19937 rng(test::kSeed);
  std::normal_distribution<Scalar> gauss(0, 1);
  for (int i = 0; i < 500; ++i) {
    Eigen::Quaternion<Scalar> q(gauss(rng), gauss(rng), gauss(rng), gauss(rng));
    q.normalize();
    const Mat3 R = q.toRotationMatrix();
    const Vec3 rpy = euler_from_rotation(R);
    EXPECT_GT(rpy.x(), -kPi);
    EXPECT_LE(rpy.x(), kPi);
    EXPECT_GE(rpy.y(), -kPi / 2);
    EXPECT_LE(rpy.y(), kPi / 2);
    EXPECT_GT(rpy.z(), -kPi);
    EXPECT_LE(rpy.z(), kPi);
    EXPECT_TRUE(matrices_near(rotation_from_euler(rpy), R, 1e-12));
  }
}

TEST(Frames, EulerRoundTripNearGimbalLock) {
  // Close to, but not at, the pole the angles are still well defined and recovered: the
  // entries R(2,1) = c(theta) s(phi), R(2,2) = c(theta) c(phi) carry absolute errors ~1e-16,
  // i.e. relative ~1e-16 / c(theta) <= 1e-10 here.
  for (const Scalar c : {1e-2, 1e-4, 1e-6}) {
    for (const Scalar sign : {1.0, -1.0}) {
      const Vec3 rpy(0.7, sign * std::acos(c), -2.1);
      const Vec3 back = euler_from_rotation(rotation_from_euler(rpy));
      EXPECT_TRUE(matrices_near(back, rpy, 1e-8)) << "cos(pitch) = " << c;
    }
  }
}

TEST(Frames, EulerFromRotationAtGimbalLock) {
  // |pitch| = pi/2: only yaw -/+ roll is defined; the library reports roll = 0 and a yaw
  // that reproduces the rotation.
  for (const Scalar pitch : {kPi / 2, -kPi / 2}) {
    const Vec3 rpy(0.3, pitch, -1.1);
    const Mat3 R = rotation_from_euler(rpy);
    const Vec3 back = euler_from_rotation(R);
    EXPECT_EQ(back.x(), 0.0);
    EXPECT_NEAR(back.y(), pitch, 1e-7);  // asin-like conditioning at the pole: sqrt(eps)
    EXPECT_TRUE(matrices_near(rotation_from_euler(back), R, 1e-12));
  }
}

// Euler angles are not a vector: differences of roll and yaw are wrapped.
Vec3 wrapped_difference(const Vec3& a, const Vec3& b) {
  return Vec3(wrap_angle(a.x() - b.x()), a.y() - b.y(), wrap_angle(a.z() - b.z()));
}

TEST(Frames, EulerRatesMatchFiniteDifferenceAlongBodyRotation) {
  // Along R(t) = R0 exp(skew(omega) t) the Euler angles change at W(Phi) omega (paper eq. (2)).
  std::mt19937 rng(test::kSeed);
  const Scalar dt = 1e-6;
  for (int i = 0; i < 200; ++i) {
    const Vec3 rpy0 = random_rpy(rng, Scalar(1.3));
    const Vec3 omega = test::uniform_vec3(rng, -2, 2);
    const Mat3 R0 = rotation_from_euler(rpy0);
    const Vec3 rpy_p = euler_from_rotation(R0 * test::so3_exp(dt * omega));
    const Vec3 rpy_m = euler_from_rotation(R0 * test::so3_exp(-dt * omega));
    const Vec3 fd = wrapped_difference(rpy_p, rpy_m) / (2 * dt);
    Vec3 rate;
    ASSERT_EQ(euler_rates(rpy0, omega, rate), Status::kOk);
    // Truncation dt^2 |d3Phi| ~ 1e-12 * 1e2; rounding eps |Phi| / (cos(theta) dt) ~ 1e-9.
    EXPECT_TRUE(matrices_near(rate, fd, 1e-7)) << "rpy = " << rpy0.transpose();
    EXPECT_TRUE(matrices_close(rate, Vec3(euler_rate_matrix(rpy0) * omega), 1e-14, 1e-14));
  }
}

TEST(Frames, BodyRatesFromEulerRatesInvertsEulerRates) {
  std::mt19937 rng(test::kSeed);
  for (int i = 0; i < 200; ++i) {
    const Vec3 rpy = random_rpy(rng, Scalar(1.4));
    const Vec3 omega = test::uniform_vec3(rng, -3, 3);
    Vec3 rate;
    ASSERT_EQ(euler_rates(rpy, omega, rate), Status::kOk);
    EXPECT_TRUE(matrices_near(body_rates_from_euler_rates(rpy, rate), omega, 1e-12));
    // And the other way round: W (W^-1 x) = x.
    const Vec3 rpy_rate = test::uniform_vec3(rng, -3, 3);
    Vec3 again;
    ASSERT_EQ(euler_rates(rpy, body_rates_from_euler_rates(rpy, rpy_rate), again), Status::kOk);
    EXPECT_TRUE(matrices_near(again, rpy_rate, 1e-11));
  }
  // W^-1 is defined at the singularity too: at pitch = pi/2 a roll rate and a yaw rate both
  // turn the body about the same inertial axis.
  const Vec3 rpy(0.2, kPi / 2, 0.4);
  EXPECT_TRUE(body_rates_from_euler_rates(rpy, Vec3(1, 2, 3)).allFinite());
}

TEST(Frames, EulerRateMatrixMatchesPaperEquation3) {
  const Vec3 rpy(0.3, -0.4, 1.2);
  const Scalar sp = std::sin(0.3), cp = std::cos(0.3), tt = std::tan(-0.4), ct = std::cos(-0.4);
  Mat3 W;
  W << 1, sp * tt, cp * tt, 0, cp, -sp, 0, sp / ct, cp / ct;
  EXPECT_TRUE(matrices_near(euler_rate_matrix(rpy), W, 1e-15));
}

TEST(Frames, EulerRatesStatuses) {
  Vec3 rate(7, 7, 7);
  EXPECT_EQ(euler_rates(Vec3(0.1, kPi / 2, 0.2), Vec3(0.1, 0.2, 0.3), rate),
            Status::kSingularAttitude);
  EXPECT_EQ(euler_rates(Vec3(0.1, -kPi / 2, 0.2), Vec3(0.1, 0.2, 0.3), rate),
            Status::kSingularAttitude);
  // cos(pitch) = 1e-3 >= kMinCosPitch: still well defined.
  EXPECT_EQ(euler_rates(Vec3(0.1, std::acos(1e-3), 0.2), Vec3(0.1, 0.2, 0.3), rate), Status::kOk);
  constexpr Scalar kNaN = std::numeric_limits<Scalar>::quiet_NaN();
  constexpr Scalar kInf = std::numeric_limits<Scalar>::infinity();
  EXPECT_EQ(euler_rates(Vec3(kNaN, 0, 0), Vec3::Zero(), rate), Status::kNonFinite);
  EXPECT_EQ(euler_rates(Vec3(0, 0, kInf), Vec3::Zero(), rate), Status::kNonFinite);
  EXPECT_EQ(euler_rates(Vec3::Zero(), Vec3(0, kNaN, 0), rate), Status::kNonFinite);
}

TEST(Frames, WrapAngleRange) {
  EXPECT_EQ(wrap_angle(0), 0.0);
  EXPECT_EQ(wrap_angle(kPi), kPi);
  EXPECT_EQ(wrap_angle(-kPi), kPi);  // the interval is half-open: (-pi, pi]
  EXPECT_NEAR(wrap_angle(3 * kPi), kPi, 1e-12);
  EXPECT_NEAR(wrap_angle(2 * kPi + 0.5), 0.5, 1e-12);
  EXPECT_NEAR(wrap_angle(-2 * kPi - 0.5), -0.5, 1e-12);
  std::mt19937 rng(test::kSeed);
  for (int i = 0; i < 1000; ++i) {
    const Scalar a = test::uniform(rng, -60, 60);
    const Scalar w = wrap_angle(a);
    EXPECT_GT(w, -kPi);
    EXPECT_LE(w, kPi);
    const Scalar turns = (a - w) / (2 * kPi);
    EXPECT_NEAR(turns, std::round(turns), 1e-12) << "a = " << a;
    // Already wrapped: unchanged up to the rounding of (a + pi) - pi.
    if (std::abs(a) < kPi) {
      EXPECT_NEAR(w, a, 1e-15);
    }
  }
}

TEST(Frames, SkewIsTheCrossProduct) {
  std::mt19937 rng(test::kSeed);
  for (int i = 0; i < 20; ++i) {
    const Vec3 a = test::uniform_vec3(rng, -2, 2), b = test::uniform_vec3(rng, -2, 2);
    EXPECT_TRUE(matrices_near(skew(a) * b, a.cross(b), 1e-15));
    EXPECT_TRUE(matrices_near(skew(a).transpose(), -skew(a), 0.0));
  }
}

}  // namespace
}  // namespace uavtrack
