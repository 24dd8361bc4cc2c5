// Set-point adapters (setpoint.hpp): the attitude quaternion and normalised thrust of
// SET_ATTITUDE_TARGET, and the LANDING_TARGET fields for PX4 and ArduPilot, each checked
// against an independent construction (Eigen's AngleAxis, the camera projection).

#include <cmath>
#include <limits>

#include "test_util.hpp"
#include "uavtrack/setpoint.hpp"

namespace uavtrack {
namespace {

using test::kPi;
using test::matrices_near;
using AngleAxis = Eigen::AngleAxis<Scalar>;
using Quat = Eigen::Quaternion<Scalar>;

// q_z(yaw) q_y(pitch) q_x(roll) from Eigen's AngleAxis: independent of the closed form.
Quat reference_quaternion(const Vec3& rpy) {
  return Quat(AngleAxis(rpy.z(), Vec3::UnitZ()) * AngleAxis(rpy.y(), Vec3::UnitY()) *
              AngleAxis(rpy.x(), Vec3::UnitX()));
}

TEST(Setpoint, QuaternionMatchesAngleAxisOverRandomAttitudes) {
  std::mt19937 rng(test::kSeed);
  for (int i = 0; i < 500; ++i) {
    // Yaw over the whole circle, including values just either side of +-pi.
    const Scalar yaw = i % 5 == 0 ? (i % 10 == 0 ? kPi - Scalar(1e-9) : -kPi + Scalar(1e-9))
                                  : test::uniform(rng, -kPi, kPi);
    const Vec3 rpy(test::uniform(rng, -1, 1), test::uniform(rng, -1.4, 1.4), yaw);
    const Vec4 q = quaternion_from_euler(rpy);
    Quat ref = reference_quaternion(rpy);
    if (ref.w() < 0) ref.coeffs() = -ref.coeffs();
    EXPECT_GE(q(0), 0);
    EXPECT_NEAR(q.norm(), 1, 1e-14);
    EXPECT_TRUE(matrices_near(q, Vec4(ref.w(), ref.x(), ref.y(), ref.z()), 1e-14)) << "rpy " << rpy.transpose();
    // The quaternion rotates body vectors into NED as R_IB does.
    EXPECT_TRUE(matrices_near(Quat(q(0), q(1), q(2), q(3)).toRotationMatrix(), rotation_from_euler(rpy), 1e-14));
    // And back to the same angles (yaw wrapped).
    const Vec3 back = euler_from_quaternion(q);
    EXPECT_NEAR(back.x(), rpy.x(), 1e-12);
    EXPECT_NEAR(back.y(), rpy.y(), 1e-12);
    EXPECT_NEAR(wrap_angle(back.z() - rpy.z()), 0, 1e-12);
  }
}

TEST(Setpoint, EulerFromQuaternionNormalisesAndRejectsZero) {
  const Vec3 rpy(0.1, -0.2, 3.0);
  const Vec4 q = 2.5 * quaternion_from_euler(rpy);
  EXPECT_TRUE(matrices_near(euler_from_quaternion(q), rpy, 1e-13));
  EXPECT_TRUE(matrices_near(euler_from_quaternion(-q), rpy, 1e-13));  // q and -q: one rotation
  EXPECT_FALSE(euler_from_quaternion(Vec4::Zero()).allFinite());
  EXPECT_FALSE(euler_from_quaternion(Vec4(std::numeric_limits<Scalar>::quiet_NaN(), 0, 0, 1)).allFinite());
}

TEST(Setpoint, ThrustIsNormalisedByTheHoverThrottle) {
  const ThrustMapping mapping{2.1, 0.45};
  PositionCommand c;
  c.attitude_rad = Vec3(0.05, -0.1, 0.2);
  AttitudeSetpoint sp;
  c.thrust_N = 2.1 * kGravity;  // hover of the nominal mass -> the hover throttle
  ASSERT_EQ(attitude_setpoint(mapping, c, sp), Status::kOk);
  EXPECT_NEAR(sp.thrust, 0.45, 1e-15);
  EXPECT_FALSE(sp.thrust_clamped);
  c.thrust_N = 1.5 * 2.1 * kGravity;
  ASSERT_EQ(attitude_setpoint(mapping, c, sp), Status::kOk);
  EXPECT_NEAR(sp.thrust, 0.675, 1e-15);
  EXPECT_NEAR(thrust_from_normalized(mapping, sp.thrust), c.thrust_N, 1e-12);
  c.thrust_N = 3 * 2.1 * kGravity;  // 1.35 -> clamped to full throttle
  ASSERT_EQ(attitude_setpoint(mapping, c, sp), Status::kOk);
  EXPECT_EQ(sp.thrust, 1);
  EXPECT_TRUE(sp.thrust_clamped);
  c.thrust_N = 0;
  ASSERT_EQ(attitude_setpoint(mapping, c, sp), Status::kOk);
  EXPECT_EQ(sp.thrust, 0);
  EXPECT_FALSE(sp.thrust_clamped);
}

TEST(Setpoint, BadInputsGiveAStatusAndLeaveTheOutputAlone) {
  AttitudeSetpoint sp;
  sp.thrust = 0.3;
  PositionCommand c;
  c.thrust_N = 20;
  c.attitude_rad = Vec3(0, 0, std::numeric_limits<Scalar>::quiet_NaN());
  EXPECT_EQ(attitude_setpoint(ThrustMapping{}, c, sp), Status::kNonFinite);
  c.attitude_rad.setZero();
  c.thrust_N = std::numeric_limits<Scalar>::infinity();
  EXPECT_EQ(attitude_setpoint(ThrustMapping{}, c, sp), Status::kNonFinite);
  c.thrust_N = -1;
  EXPECT_EQ(attitude_setpoint(ThrustMapping{}, c, sp), Status::kInvalidArgument);
  c.thrust_N = 20;
  EXPECT_EQ(attitude_setpoint(ThrustMapping{2.1, 0}, c, sp), Status::kInvalidArgument);
  EXPECT_EQ(attitude_setpoint(ThrustMapping{-2.1, 0.5}, c, sp), Status::kInvalidArgument);
  EXPECT_EQ(sp.thrust, 0.3);
  const Check check = ThrustMapping{2.1, 1.5}.validate();
  EXPECT_FALSE(check.ok());
  EXPECT_STREQ(check.field, "hover_throttle");
}

// A vehicle at p_I with attitude rpy over a ground point P_I: rho_V is the point relative to
// the vehicle in V (R_psi^T (P - p)), the camera coordinates cP = R^T (P - p) (eq. 5).
struct Geometry {
  Vec3 p_I, rpy, P_I;
  Vec3 rho_V() const { return yaw_rotation(rpy.z()).transpose() * (P_I - p_I); }
  Vec3 camera_point() const { return rotation_from_euler(rpy).transpose() * (P_I - p_I); }
};

Geometry random_geometry(std::mt19937& rng) {
  Geometry g;
  g.p_I = Vec3(test::uniform(rng, -5, 5), test::uniform(rng, -5, 5), -test::uniform(rng, 1, 10));
  g.rpy = Vec3(test::uniform(rng, -0.4, 0.4), test::uniform(rng, -0.4, 0.4), test::uniform(rng, -kPi, kPi));
  g.P_I = Vec3(g.p_I.x() + test::uniform(rng, -1, 1), g.p_I.y() + test::uniform(rng, -1, 1), 0);
  return g;
}

TEST(Setpoint, Px4LandingTargetIsTheTargetPositionInLocalNed) {
  std::mt19937 rng(test::kSeed + 1);
  for (int i = 0; i < 200; ++i) {
    const Geometry g = random_geometry(rng);
    LandingTarget lt;
    ASSERT_EQ(landing_target_px4(g.rho_V(), g.rpy.z(), g.p_I, lt), Status::kOk);
    EXPECT_EQ(lt.frame, 1);  // MAV_FRAME_LOCAL_NED
    EXPECT_TRUE(lt.position_valid);
    EXPECT_TRUE(matrices_near(lt.position_m, g.P_I, 1e-12));
    EXPECT_NEAR(lt.distance_m, (g.P_I - g.p_I).norm(), 1e-12);
  }
  LandingTarget lt;
  lt.distance_m = 7;
  EXPECT_EQ(landing_target_px4(Vec3(0.1, 0.2, 0), 0, Vec3::Zero(), lt), Status::kInvalidArgument);
  EXPECT_EQ(landing_target_px4(Vec3(0.1, 0.2, 1), std::nan(""), Vec3::Zero(), lt), Status::kNonFinite);
  EXPECT_EQ(lt.distance_m, 7);
}

TEST(Setpoint, ArduPilotLandingTargetRebuildsTheLineOfSightInTheBodyFrame) {
  std::mt19937 rng(test::kSeed + 2);
  for (int i = 0; i < 200; ++i) {
    const Geometry g = random_geometry(rng);
    LandingTarget lt;
    ASSERT_EQ(landing_target_ardupilot(g.rho_V(), g.rpy, lt), Status::kOk);
    EXPECT_EQ(lt.frame, 12);  // MAV_FRAME_BODY_FRD
    EXPECT_FALSE(lt.position_valid);
    // What AC_PrecLand_MAVLink::handle_msg computes from the angles: (-tan ay, tan ax, 1) / norm.
    Vec3 los(-std::tan(lt.angle_y_rad), std::tan(lt.angle_x_rad), 1);
    los.normalize();
    const Vec3 cP = g.camera_point();
    EXPECT_TRUE(matrices_near(los, cP.normalized(), 1e-12));
    EXPECT_NEAR(lt.distance_m, cP.norm(), 1e-12);
  }
  // A target straight ahead and below (positive body x) has a negative angle_y.
  LandingTarget lt;
  ASSERT_EQ(landing_target_ardupilot(Vec3(1, 0, 2), Vec3::Zero(), lt), Status::kOk);
  EXPECT_NEAR(lt.angle_y_rad, -std::atan(0.5), 1e-15);
  EXPECT_NEAR(lt.angle_x_rad, 0, 1e-15);
  EXPECT_EQ(landing_target_ardupilot(Vec3(0, 0, -1), Vec3::Zero(), lt), Status::kInvalidArgument);
}

}  // namespace
}  // namespace uavtrack
