#include "uavtrack/switching.hpp"

#include <cmath>

namespace uavtrack {

Vec3 switching_function(SwitchingFunction kind, Scalar epsilon, const Vec3& s) noexcept {
  if (kind == SwitchingFunction::kAxis) {
    return (s / epsilon).cwiseMax(Scalar(-1)).cwiseMin(Scalar(1));
  }
  const Scalar norm = s.norm();
  return norm < epsilon ? Vec3(s / epsilon) : Vec3(s / norm);
}

bool inside_boundary_layer(SwitchingFunction kind, Scalar epsilon, const Vec3& s) noexcept {
  if (kind == SwitchingFunction::kAxis) return s.cwiseAbs().maxCoeff() < epsilon;
  return s.norm() < epsilon;
}

namespace detail {

Checker& require_pd_gains(Checker& c, Scalar k_P, Scalar k_D, Scalar epsilon, Scalar k_eps,
                          const Vec3& K_P, const Vec3& K_D) noexcept {
  return c.require(std::isfinite(k_P) && k_P > 0, "k_P", "finite and > 0", k_P)
      .require(std::isfinite(k_D) && k_D > 0, "k_D", "finite and > 0", k_D)
      .require(std::isfinite(epsilon) && epsilon > 0, "epsilon", "finite and > 0", epsilon)
      .require(std::isfinite(k_eps) && k_eps >= 0, "k_eps", "finite and >= 0", k_eps)
      .require(K_P.allFinite() && (K_P.array() > 0).all(), "K_P", "finite and > 0", K_P.minCoeff())
      .require(K_D.allFinite() && (K_D.array() > 0).all(), "K_D", "finite and > 0", K_D.minCoeff());
}

}  // namespace detail

}  // namespace uavtrack
