#pragma once
// The switching function n(eps, s) of the gain-switching PD loops (paper eqs. (21)-(22),
// sign fixed per SPEC section 9 item 1), and where the robust term is applied.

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

}  // namespace uavtrack
