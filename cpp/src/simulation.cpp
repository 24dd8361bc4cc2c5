#include "uavtrack/simulation.hpp"

#include <cmath>
#include <limits>

#include "uavtrack/frames.hpp"
#include "uavtrack/random.hpp"
#include "uavtrack/virtual_camera.hpp"

namespace uavtrack {

// plant_rate / rate as an integer >= 1, or 0 when it is not one.
long rate_divisor(Scalar plant_rate, Scalar rate) noexcept {
  if (!(rate > 0) || !std::isfinite(rate)) return 0;
  const double ratio = static_cast<double>(plant_rate) / static_cast<double>(rate);
  const double rounded = std::round(ratio);
  if (rounded < 1 || std::abs(ratio - rounded) > 1e-9 * rounded) return 0;
  return static_cast<long>(rounded);
}

SimulationParams::SimulationParams() noexcept {
  initial.position_I = Vec3(1, Scalar(0.8), -4);
  initial.rpy = Vec3(0, 0, Scalar(0.2));
}

Check SimulationParams::validate() const noexcept {
  detail::Checker c;
  c.require(std::isfinite(duration_s) && duration_s > 0, "duration_s", "finite and > 0", duration_s)
      .require(!(camera_rate_hz > 0) || duration_s * camera_rate_hz >= 1, "duration_s",
               "at least one camera period (1 / camera_rate_hz)", duration_s)
      .require(std::isfinite(plant_rate_hz) && plant_rate_hz > 0, "plant_rate_hz", "finite and > 0",
               plant_rate_hz)
      .require(rate_divisor(plant_rate_hz, attitude_rate_hz) > 0, "attitude_rate_hz",
               "> 0 and a divisor of plant_rate_hz", attitude_rate_hz)
      .require(rate_divisor(plant_rate_hz, camera_rate_hz) > 0, "camera_rate_hz",
               "> 0 and a divisor of plant_rate_hz", camera_rate_hz)
      .require(rate_divisor(plant_rate_hz, record_rate_hz) > 0, "record_rate_hz",
               "> 0 and a divisor of plant_rate_hz", record_rate_hz)
      .require(static_cast<double>(duration_s) * static_cast<double>(record_rate_hz) <= kMaxSamples,
               "duration_s", "such that duration_s * record_rate_hz <= 5e7 samples", duration_s)
      .require(static_cast<double>(duration_s) * static_cast<double>(plant_rate_hz) <= kMaxSteps,
               "duration_s", "such that duration_s * plant_rate_hz <= 1e10 plant steps", duration_s)
      .require(std::isfinite(record_memory_limit_mb) && record_memory_limit_mb > 0, "record_memory_limit_mb",
               "finite and > 0", record_memory_limit_mb)
      .require(estimated_record_bytes() <= static_cast<double>(record_memory_limit_mb) * 1e6, "duration_s",
               "such that the recording (duration_s * record_rate_hz samples) fits record_memory_limit_mb",
               duration_s)
      .require(initial.position_I.allFinite(), "initial.position_I", "finite", initial.position_I.sum())
      .require(initial.velocity_I.allFinite(), "initial.velocity_I", "finite", initial.velocity_I.sum())
      .require(initial.rpy.allFinite() && std::abs(std::cos(initial.rpy.y())) > kMinCosPitch,
               "initial.rpy", "finite with |pitch| < pi/2", initial.rpy.y())
      .require(initial.omega_B.allFinite(), "initial.omega_B", "finite", initial.omega_B.sum())
      .require(initial.position_I.z() < 0, "initial.position_I", "above the target plane (z < 0, NED)",
               initial.position_I.z());
  if (!c.result.ok()) return c.result;
  const Check groups[] = {detail::in_scope(vehicle.validate(), "vehicle"),
                          detail::in_scope(disturbance.validate(), "disturbance"),
                          detail::in_scope(actuator.validate(), "actuator"),
                          controller.validate(),
                          detail::in_scope(target.validate(), "target"),
                          detail::in_scope(noise.validate(), "noise"),
                          detail::in_scope(supervisor.validate(), "supervisor"),
                          detail::in_scope(faults.validate(), "faults"),
                          detail::in_scope(ground.validate(), "ground")};
  for (const Check& g : groups) {
    if (!g.ok()) return g;
  }
  // The true desired height must be a height (a denormal r_opt_px or sigma overflows it).
  const Scalar z_d = true_desired_height(controller, target);
  detail::Checker h;
  h.require(std::isfinite(z_d), "r_opt_px", "such that the desired height f R_max / (sigma r_opt) is finite",
            static_cast<double>(z_d));
  return detail::in_scope(h.result, "metrology");
}

Scalar true_desired_height(const ControllerParams& controller, const TargetParams& target) noexcept {
  const MetrologyParams& m = controller.metrology;
  if (m.height_mode == HeightMode::kConstantHeight) return m.height_setpoint_m;
  const Vec3 centroid = target.points_m.colwise().mean().transpose();
  const Scalar r_max = (target.points_m.rowwise() - centroid.transpose()).rowwise().norm().maxCoeff();
  return controller.camera.focal_px * r_max / (m.sigma * m.r_opt_px);
}

double SimulationParams::estimated_record_bytes() const noexcept {
  const double samples = std::floor(static_cast<double>(duration_s) * static_cast<double>(record_rate_hz)) + 1;
  const int n = static_cast<int>(target.points_m.rows());
  double per_sample = 0;
  for (const OutputSpec& spec : output_specs()) {
    const double bytes = spec.type == OutputType::kFloat64 ? 8.0 : 1.0;
    per_sample += bytes * output_width(spec, n);
  }
  return samples * per_sample;
}

UncertaintyBounds scenario_uncertainty_bounds(const SimulationParams& p) noexcept {
  UncertaintyBounds b;
  b.mass_error_kg = std::abs(p.vehicle.mass_kg - p.controller.position.nominal_mass_kg);
  b.true_inertia_kgm2 = p.vehicle.inertia_kgm2;
  disturbance_bounds(p.disturbance, b.max_force_N, b.max_torque_Nm);
  return b;
}

}  // namespace uavtrack
