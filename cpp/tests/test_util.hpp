#pragma once
// Shared helpers of the uavtrack unit tests: the paper's targets, seeded random poses, the
// true motion of a camera with constant velocity and body rates, finite differences and a
// matrix comparison that prints both sides.

#include <gtest/gtest.h>

#include <cmath>
#include <initializer_list>
#include <ostream>
#include <random>
#include <sstream>

#include "uavtrack/uavtrack.hpp"

namespace uavtrack {
/// Statuses print by name in gtest failure messages.
inline void PrintTo(Status status, std::ostream* os) { *os << status_name(status); }
}  // namespace uavtrack

namespace uavtrack::test {

inline constexpr Scalar kPi = Scalar(3.14159265358979323846);

/// Every random test uses this seed (STYLE: seeded tests, no global RNG state).
inline constexpr unsigned kSeed = 20200817u;

/// Rows of an N x 3 point set.
inline Points3 points3(std::initializer_list<Vec3> rows) {
  Points3 P(static_cast<Eigen::Index>(rows.size()), 3);
  Eigen::Index k = 0;
  for (const Vec3& r : rows) P.row(k++) = r.transpose();
  return P;
}

/// Rows of an N x 2 pixel set.
inline Points2 points2(std::initializer_list<Vec2> rows) {
  Points2 P(static_cast<Eigen::Index>(rows.size()), 2);
  Eigen::Index k = 0;
  for (const Vec2& r : rows) P.row(k++) = r.transpose();
  return P;
}

/// docs/model.md §7: the rectangle target, corners (+-0.2, +-0.25, 0) m.
inline Points3 rectangle_target() {
  return points3({Vec3(0.2, 0.25, 0), Vec3(-0.2, 0.25, 0), Vec3(-0.2, -0.25, 0),
                  Vec3(0.2, -0.25, 0)});
}

/// docs/model.md §7: the irregular target of the paper's Fig. 11.
inline Points3 irregular_target() {
  return points3({Vec3(0.25, -0.05, 0), Vec3(0.10, 0.20, 0), Vec3(-0.20, 0.15, 0),
                  Vec3(-0.25, -0.10, 0), Vec3(-0.10, -0.20, 0), Vec3(0.15, -0.15, 0)});
}

/// Every row of an N x 3 set equal to v (e.g. a rigidly translating target).
inline Points3 constant_rows(Eigen::Index n, const Vec3& v) {
  Points3 P(n, 3);
  for (Eigen::Index k = 0; k < n; ++k) P.row(k) = v.transpose();
  return P;
}

inline Scalar uniform(std::mt19937& rng, Scalar lo, Scalar hi) {
  return std::uniform_real_distribution<Scalar>(lo, hi)(rng);
}

inline Vec3 uniform_vec3(std::mt19937& rng, Scalar lo, Scalar hi) {
  return Vec3(uniform(rng, lo, hi), uniform(rng, lo, hi), uniform(rng, lo, hi));
}

/// Exponential map of so(3), built independently of the library (Eigen::AngleAxis).
inline Mat3 so3_exp(const Vec3& w) {
  const Scalar angle = w.norm();
  if (angle == 0) return Mat3::Identity();
  return Eigen::AngleAxis<Scalar>(angle, w / angle).toRotationMatrix();
}

/// A random UAV pose above a target near the origin: horizontal offset within 1 m, height in
/// [1.5, 5] m, roll and pitch within 0.35 rad, any yaw, velocities within 1 m/s and body rates
/// within 0.5 rad/s. All ground points of the paper's targets are in front of such a camera.
inline CameraPose random_pose(std::mt19937& rng) {
  CameraPose pose;
  pose.position_I = Vec3(uniform(rng, -1, 1), uniform(rng, -1, 1), -uniform(rng, 1.5, 5));
  pose.velocity_I = uniform_vec3(rng, -1, 1);
  pose.rpy = Vec3(uniform(rng, -0.35, 0.35), uniform(rng, -0.35, 0.35), uniform(rng, -kPi, kPi));
  pose.omega_B = uniform_vec3(rng, -0.5, 0.5);
  return pose;
}

/// The true motion through pose0 at t = 0: constant inertial velocity and constant body rates,
/// xi(t) = xi0 + v t, R(t) = R0 exp(skew(omega) t).
inline CameraPose pose_at(const CameraPose& pose0, Scalar t) {
  CameraPose pose = pose0;
  pose.position_I = pose0.position_I + t * pose0.velocity_I;
  pose.rpy = euler_from_rotation(rotation_from_euler(pose0.rpy) * so3_exp(t * pose0.omega_B));
  return pose;
}

/// Points moving with constant velocities: P(t) = P0 + t Pdot.
inline Points3 points_at(const Points3& P0, const Points3& Pdot, Scalar t) { return P0 + t * Pdot; }

/// Central difference (f(+dt) - f(-dt)) / (2 dt) of a function of time.
template <class F>
auto central_difference(F&& f, Scalar dt) {
  using Result = std::decay_t<decltype(f(dt))>;
  Result fp = f(dt);
  Result fm = f(-dt);
  return Result((fp - fm) / (2 * dt));
}

/// Largest absolute difference, with both matrices printed on failure. tol is absolute.
template <class A, class B>
::testing::AssertionResult matrices_near(const Eigen::MatrixBase<A>& a,
                                         const Eigen::MatrixBase<B>& b, double tol) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) {
    return ::testing::AssertionFailure() << "size mismatch: " << a.rows() << "x" << a.cols()
                                         << " vs " << b.rows() << "x" << b.cols();
  }
  const double err = (a.template cast<double>() - b.template cast<double>()).cwiseAbs().maxCoeff();
  if (err <= tol) return ::testing::AssertionSuccess();
  std::ostringstream os;
  os << "max |a - b| = " << err << " > tol = " << tol << "\na =\n" << a << "\nb =\n" << b;
  return ::testing::AssertionFailure() << os.str();
}

/// Absolute tolerance tol_abs plus tol_rel times the size of the reference.
template <class A, class B>
::testing::AssertionResult matrices_close(const Eigen::MatrixBase<A>& a,
                                          const Eigen::MatrixBase<B>& b, double tol_rel,
                                          double tol_abs) {
  const double scale = b.size() > 0 ? b.template cast<double>().cwiseAbs().maxCoeff() : 0.0;
  return matrices_near(a, b, tol_abs + tol_rel * scale);
}

}  // namespace uavtrack::test
