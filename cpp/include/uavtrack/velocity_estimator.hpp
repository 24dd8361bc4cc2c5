#pragma once
// Relative velocity by "partial velocity evaluation" (paper eqs. (14)-(16), docs/model.md §4.5).
//
// For each virtual feature vp_k (centred, px) of a flat target at depth h:
//   d(vp_k)/dt = L_vk dv_V + L_psik psi_dot,
//   L_vk = [[-f/h, 0, vu_k/h], [0, -f/h, vn_k/h]],  L_psik = [vn_k, -vu_k]^T,
// with dv_V the UAV-minus-target velocity in V and psi_dot the yaw Euler rate. Stacking N
// features gives the 2N x 3 least-squares problem dv_V = L_v^+ (d(vp)/dt - L_psi psi_dot);
// the estimate returned is dv_I = R_psi dv_V (NED, UAV minus target).
//
// Method. With a = -(f/h) dv_xy and c = dv_z / h the model is the affine regression
// b_k = a + c vp_k of b_k = d(vp_k)/dt - L_psik psi_dot on vp_k, whose least-squares solution is
// the centred one: c = sum (vp_k - vp_g).(b_k - b_g) / S, a = b_g - c vp_g, S = sum |vp_k - vp_g|^2.
// This is the exact minimiser of |L_v x - b| without forming or inverting L_v^T L_v. The
// singular values of L_v are exact in closed form: a QR step gives R = (1/h)[[f sqrt(N) I2,
// -sqrt(N) vp_g], [0, sqrt(S)]], whose singular values are f sqrt(N)/h and those of the 2 x 2
// [[f sqrt(N), sqrt(N) |vp_g|], [0, sqrt(S)]] / h. L_v is rank deficient exactly when all
// features coincide (S = 0).

#include "uavtrack/camera.hpp"
#include "uavtrack/status.hpp"
#include "uavtrack/types.hpp"

namespace uavtrack {

/// Estimator parameters.
struct VelocityEstimatorParams {
  /// A singular value of L_v counts as zero when below rank_tol times the largest, in [0, 1).
  Scalar rank_tol = Scalar(1e-9);

  [[nodiscard]] Check validate() const noexcept;
};

/// Relative velocity estimate with its conditioning.
struct VelocityEstimate {
  Vec3 delta_v_I = Vec3::Zero();         ///< UAV minus target velocity, NED (m/s)
  Vec3 delta_v_V = Vec3::Zero();         ///< the same in V (m/s)
  Vec3 singular_values = Vec3::Zero();   ///< of L_v, descending (1/m... px/m)
  int rank = 0;                          ///< numerical rank of L_v (3 when well posed)
  Scalar condition_number = 0;           ///< sigma_max / sigma_min (inf when rank deficient)
  int bad_index = -1;                    ///< first offending feature row on failure, else -1
};

/// L_vk (2 x 3) and L_psik (2 x 1) of eq. (14) for one centred virtual feature at depth h.
void interaction_matrix(const Camera& camera, const Vec2& v_px, Scalar height_m, Mat23& L_v,
                        Vec2& L_psi) noexcept;

/// Least-squares relative velocity from N >= 2 virtual features v_px (N x 2, px), their
/// velocities v_px_rate (N x 2, px/s), the height h (m), yaw (rad) and yaw Euler rate (rad/s).
/// Status: kTooFewFeatures, kNonFinite, kInvalidArgument (h <= 0, row counts differ, bad
/// params), kRankDeficient (rank and singular values are still reported; no velocity).
Status estimate_relative_velocity(const Camera& camera, const VelocityEstimatorParams& params,
                                  const Points2& v_px, const Points2& v_px_rate, Scalar height_m,
                                  Scalar yaw, Scalar yaw_rate,
                                  VelocityEstimate& out) noexcept;

/// The whole chain from what a detector and the IMU give: real pixels px (N x 2, px), their
/// measured optic flow px_rate (N x 2, px/s), attitude rpy (rad), gyro body rates omega_B
/// (rad/s) and altimeter height h (m). Reprojects with eq. (7), converts the flow with the
/// exact derivative of (7), takes psi_dot from W(Phi) omega_B and solves (16).
/// Adds kBehindCamera and kSingularAttitude to the statuses above.
Status estimate_relative_velocity_from_image(const Camera& camera,
                                             const VelocityEstimatorParams& params,
                                             const Points2& px, const Points2& px_rate,
                                             const Vec3& rpy, const Vec3& omega_B,
                                             Scalar height_m, VelocityEstimate& out) noexcept;

}  // namespace uavtrack
