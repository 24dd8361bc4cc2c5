// Timestamps (timestamps.hpp): a frame paired with the IMU sample of its exposure time, checked
// against analytic motion (constant body rate: the attitude at any time is known exactly), and
// every refusal (too new, too old, late, out of order, gap) as its own status.

#include <cmath>
#include <limits>

#include "test_util.hpp"
#include "uavtrack/timestamps.hpp"

namespace uavtrack {
namespace {

using test::kPi;
using test::matrices_near;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Rotation at constant body rate omega from R0: R(t) = R0 exp(skew(omega) t), with the body
// rates of a linear ramp omega(t) = omega + t * ramp reported by the gyro (the attitude uses
// the constant part only, so that it stays analytic).
struct Motion {
  Vec3 rpy0, omega, ramp;
  Mat3 R(double t) const { return rotation_from_euler(rpy0) * test::so3_exp(Scalar(t) * omega); }
  ImuSample sample(double t) const {
    return ImuSample{t, euler_from_rotation(R(t)), omega + Scalar(t) * ramp};
  }
};

TEST(Timestamps, InterpolationIsExactForConstantBodyRatesAcrossYawWrap) {
  // Yaw starts near +pi and turns through it at 2 rad/s (about Z_b, plus some roll and pitch rate).
  const Motion m{Vec3(0.1, -0.2, kPi - 0.05), Vec3(0.3, -0.2, 2.0), Vec3(0.5, -1.0, 0.25)};
  ImuBuffer buf;
  for (int k = 0; k <= 20; ++k) ASSERT_EQ(buf.push(m.sample(0.01 * k)), TimingStatus::kOk);
  std::mt19937 rng(test::kSeed);
  double t = 0.0005;
  bool crossed = false;
  while (t < 0.2) {
    const FramePairing p = buf.pair(t, t + 0.03);
    ASSERT_EQ(p.status, TimingStatus::kInterpolated) << t;
    EXPECT_EQ(p.sample.t_s, t);
    EXPECT_EQ(p.offset_s, 0);
    EXPECT_NEAR(p.latency_s, 0.03, 1e-15);
    EXPECT_TRUE(matrices_near(rotation_from_euler(p.sample.rpy), m.R(t), 1e-12)) << t;
    EXPECT_TRUE(matrices_near(p.sample.omega_B, m.omega + Scalar(t) * m.ramp, 1e-12)) << t;
    crossed = crossed || p.sample.rpy.z() < 0;
    t += test::uniform(rng, 0.002, 0.012);
  }
  EXPECT_TRUE(crossed);  // the yaw wrapped from +pi to -pi inside the run
}

TEST(Timestamps, SlerpCrossesTheYawWrapTheShortWay) {
  // The reason for slerp: halfway between yaw = pi - 0.01 and -pi + 0.01 lies yaw = pi, not 0.
  const ImuSample a{0.0, Vec3(0, 0, kPi - 0.01), Vec3::Zero()};
  const ImuSample b{0.01, Vec3(0, 0, -kPi + 0.01), Vec3::Zero()};
  const ImuSample mid = interpolate_imu(a, b, 0.005);
  EXPECT_NEAR(std::abs(mid.rpy.z()), kPi, 1e-12);
}

TEST(Timestamps, FramesOutsideTheSamplesUseTheNearestOrWait) {
  const Motion m{Vec3(0, 0, 0.3), Vec3(0, 0, 1), Vec3::Zero()};
  TimingParams params;
  params.max_offset_s = 0.004;
  ImuBuffer buf(params);
  EXPECT_EQ(buf.pair(0.0, kNaN).status, TimingStatus::kNoSamples);
  for (int k = 0; k < 5; ++k) ASSERT_EQ(buf.push(m.sample(1.0 + 0.01 * k)), TimingStatus::kOk);
  // Just after the newest (1.04 s): nearest, with the offset reported.
  FramePairing p = buf.pair(1.043, kNaN);
  EXPECT_EQ(p.status, TimingStatus::kNearest);
  EXPECT_NEAR(p.offset_s, -0.003, 1e-12);
  EXPECT_EQ(p.sample.t_s, 1.04);
  EXPECT_TRUE(std::isnan(p.latency_s));
  // Further ahead: too new (the IMU sample has not arrived yet).
  EXPECT_EQ(buf.pair(1.06, kNaN).status, TimingStatus::kTooNew);
  // A later IMU sample lets the same frame through.
  ASSERT_EQ(buf.push(m.sample(1.07)), TimingStatus::kOk);
  p = buf.pair(1.06, 1.08);
  EXPECT_EQ(p.status, TimingStatus::kInterpolated);  // 1.04 -> 1.07: 30 ms <= max_gap_s (50 ms)
  EXPECT_TRUE(matrices_near(rotation_from_euler(p.sample.rpy), m.R(1.06), 1e-12));
}

TEST(Timestamps, GapsLongerThanMaxGapAreNotInterpolated) {
  const Motion m{Vec3(0, 0, 0.3), Vec3(0, 0, 1), Vec3::Zero()};
  TimingParams params;
  params.max_gap_s = 0.02;
  params.max_offset_s = 0.004;
  ImuBuffer buf(params);
  ASSERT_EQ(buf.push(m.sample(1.00)), TimingStatus::kOk);
  ASSERT_EQ(buf.push(m.sample(1.01)), TimingStatus::kOk);
  ASSERT_EQ(buf.push(m.sample(1.05)), TimingStatus::kOk);  // 40 ms dropout
  EXPECT_EQ(buf.pair(1.005, kNaN).status, TimingStatus::kInterpolated);
  FramePairing p = buf.pair(1.012, kNaN);  // 2 ms after a sample: nearest
  EXPECT_EQ(p.status, TimingStatus::kNearest);
  EXPECT_EQ(p.sample.t_s, 1.01);
  EXPECT_EQ(buf.pair(1.03, kNaN).status, TimingStatus::kGap);  // 20 ms from either side
  EXPECT_EQ(buf.pair(1.048, kNaN).status, TimingStatus::kNearest);
}

TEST(Timestamps, LateOldAndOutOfOrderFramesAreRefused) {
  const Motion m{Vec3::Zero(), Vec3(0, 0, 1), Vec3::Zero()};
  ImuBuffer buf;  // max_latency 0.5 s, max_offset 10 ms
  for (int k = 0; k < 100; ++k) ASSERT_EQ(buf.push(m.sample(0.01 * k)), TimingStatus::kOk);
  EXPECT_EQ(buf.pair(0.5, 1.2).status, TimingStatus::kTooOld);  // arrived 0.7 s after exposure
  EXPECT_EQ(buf.pair(0.5, 0.4).status, TimingStatus::kInvalidArgument);  // arrived before
  EXPECT_EQ(buf.pair(kNaN, 0.4).status, TimingStatus::kInvalidArgument);
  EXPECT_EQ(buf.pair(std::numeric_limits<double>::infinity(), kNaN).status, TimingStatus::kInvalidArgument);
  EXPECT_EQ(buf.pair(0.5, 0.52).status, TimingStatus::kInterpolated);
  EXPECT_EQ(buf.pair(0.45, 0.53).status, TimingStatus::kOutOfOrder);  // older than the last frame
  EXPECT_EQ(buf.pair(0.5, 0.53).status, TimingStatus::kOutOfOrder);   // the same frame again
  EXPECT_EQ(buf.pair(0.51, 0.53).status, TimingStatus::kInterpolated);
  // IMU samples out of order or not finite are ignored.
  EXPECT_EQ(buf.push(m.sample(0.5)), TimingStatus::kOutOfOrder);
  EXPECT_EQ(buf.push(m.sample(0.99)), TimingStatus::kOutOfOrder);
  ImuSample bad = m.sample(1.5);
  bad.omega_B.x() = std::numeric_limits<Scalar>::quiet_NaN();
  EXPECT_EQ(buf.push(bad), TimingStatus::kInvalidArgument);
  EXPECT_EQ(buf.size(), 100);
}

TEST(Timestamps, TheRingKeepsTheNewestSamples) {
  const Motion m{Vec3::Zero(), Vec3(0, 0, 0.1), Vec3::Zero()};
  ImuBuffer buf;
  for (int k = 0; k < kImuBufferCapacity + 44; ++k) ASSERT_EQ(buf.push(m.sample(0.01 * k)), TimingStatus::kOk);
  ASSERT_EQ(buf.size(), kImuBufferCapacity);
  EXPECT_NEAR(buf.at(0).t_s, 0.44, 1e-12);
  EXPECT_NEAR(buf.at(kImuBufferCapacity - 1).t_s, 0.01 * (kImuBufferCapacity + 43), 1e-12);
  EXPECT_EQ(buf.pair(0.3, kNaN).status, TimingStatus::kTooOld);  // dropped from the ring
  EXPECT_EQ(buf.pair(0.445, kNaN).status, TimingStatus::kInterpolated);
  buf.clear();
  EXPECT_EQ(buf.size(), 0);
  EXPECT_EQ(buf.pair(0.3, kNaN).status, TimingStatus::kNoSamples);  // clear() also forgets the last frame
}

TEST(Timestamps, PeekDoesNotRememberTheFrame) {
  const Motion m{Vec3::Zero(), Vec3(0, 0, 1), Vec3::Zero()};
  ImuBuffer buf;
  for (int k = 0; k < 3; ++k) ASSERT_EQ(buf.push(m.sample(0.01 * k)), TimingStatus::kOk);
  EXPECT_EQ(buf.peek(0.015, kNaN).status, TimingStatus::kInterpolated);
  EXPECT_EQ(buf.peek(0.015, kNaN).status, TimingStatus::kInterpolated);  // still not paired
  EXPECT_EQ(buf.pair(0.015, kNaN).status, TimingStatus::kInterpolated);
  EXPECT_EQ(buf.peek(0.015, kNaN).status, TimingStatus::kOutOfOrder);  // now it is
  EXPECT_EQ(buf.peek(0.0151, kNaN).status, TimingStatus::kInterpolated);
}

TEST(Timestamps, ParamsValidateNamesTheField) {
  TimingParams p;
  EXPECT_TRUE(p.validate().ok());
  p.max_offset_s = -1;
  EXPECT_STREQ(p.validate().field, "max_offset_s");
  EXPECT_STREQ(timing_status_name(TimingStatus::kTooNew), "too_new");
}

}  // namespace
}  // namespace uavtrack
