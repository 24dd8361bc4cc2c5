#include "uavtrack/switching.hpp"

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

}  // namespace uavtrack
