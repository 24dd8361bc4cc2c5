#pragma once
// Internal per-step kernels shared by the public functions (which validate their parameters
// first) and by outer_loop_step (whose parameters are validated once, at configuration).
// Not installed; not part of the API.

#include "uavtrack/metrology.hpp"
#include "uavtrack/velocity_estimator.hpp"

namespace uavtrack::detail {

/// measure_virtual() without parameter validation; yaw given by its cosine and sine.
Status metrology_kernel(const Camera& camera, const MetrologyParams& params, const Points2& v_px,
                        Scalar height_m, Scalar cos_yaw, Scalar sin_yaw, Metrology& out) noexcept;

/// estimate_relative_velocity() without parameter validation; yaw by its cosine and sine.
Status velocity_kernel(const Camera& camera, const VelocityEstimatorParams& params,
                       const Points2& v_px, const Points2& v_px_rate, Scalar height_m,
                       Scalar cos_yaw, Scalar sin_yaw, Scalar yaw_rate,
                       VelocityEstimate& out) noexcept;

}  // namespace uavtrack::detail
