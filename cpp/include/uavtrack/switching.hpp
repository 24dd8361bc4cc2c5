#pragma once
// The switching function n(eps, s) of the gain-switching PD loops (paper eqs. (21)-(22),
// sign fixed per docs/model.md §9 item 1), and where the robust term is applied.

#include "uavtrack/status.hpp"
#include "uavtrack/types.hpp"

namespace uavtrack {

enum class SwitchingFunction : int {
  kVector = 0,  ///< n = s / eps inside the ball |s| < eps, s / |s| outside (paper (22))
  kAxis = 1,    ///< n_i = clamp(s_i / eps, -1, 1), each axis on its own
};

/// n(eps, s) for eps > 0.
Vec3 switching_function(SwitchingFunction kind, Scalar epsilon, const Vec3& s) noexcept;

/// Whether the loop runs inside the boundary layer: |s| < eps (vector) or all |s_i| < eps (axis).
bool inside_boundary_layer(SwitchingFunction kind, Scalar epsilon, const Vec3& s) noexcept;

namespace detail {
/// The checks both gain-switching PD loops share: s = k_P e + k_D de with k_P, k_D > 0, a
/// boundary layer epsilon > 0, the bounding scalar k_eps >= 0 and diagonal K_P, K_D > 0.
Checker& require_pd_gains(Checker& c, Scalar k_P, Scalar k_D, Scalar epsilon, Scalar k_eps,
                          const Vec3& K_P, const Vec3& K_D) noexcept;
}  // namespace detail

}  // namespace uavtrack
