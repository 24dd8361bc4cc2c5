#include "uavtrack/recorder.hpp"

#include <limits>

namespace uavtrack {

const std::array<OutputSpec, kOutputCount>& output_specs() noexcept {
  using T = OutputType;
  static const std::array<OutputSpec, kOutputCount> kSpecs = {{
      {Output::kT, "t", "s", 1, "", "", T::kFloat64, "time"},
      {Output::kPosition, "position", "m", 3, "x,y,z", "NED", T::kFloat64, "true UAV position"},
      {Output::kVelocity, "velocity", "m/s", 3, "x,y,z", "NED", T::kFloat64, "true UAV velocity"},
      {Output::kAttitude, "attitude", "rad", 3, "roll,pitch,yaw", "ZYX Euler of body in NED", T::kFloat64,
       "true attitude"},
      {Output::kBodyRates, "body_rates", "rad/s", 3, "p,q,r", "body FRD", T::kFloat64, "true body rates"},
      {Output::kTargetPosition, "target_position", "m", 3, "x,y,z", "NED", T::kFloat64,
       "centroid of the target points"},
      {Output::kTargetVelocity, "target_velocity", "m/s", 3, "x,y,z", "NED", T::kFloat64, "target velocity"},
      {Output::kFeaturesPx, "features_px", "px", 0, "u,n", "image (origin top-left corner)", T::kFloat64,
       "measured real-image features of the last camera frame, NaN where not visible"},
      {Output::kVirtualFeaturesPx, "virtual_features_px", "px", 0, "u,n", "virtual image (origin centre)",
       T::kFloat64, "virtual reprojection (7) of the features, NaN where not tracked"},
      {Output::kCentroidPx, "centroid_px", "px", 2, "u,n", "virtual image (origin centre)", T::kFloat64,
       "virtual centroid (8), NaN where not tracked"},
      {Output::kRadiusPx, "radius_px", "px", 1, "", "virtual image", T::kFloat64,
       "observation-circle radius (10), NaN where not tracked"},
      {Output::kRelPositionEst, "rel_position_est", "m", 3, "x,y,z", "NED", T::kFloat64,
       "estimated error state dxi, UAV minus desired point, NaN where not tracked"},
      {Output::kRelPositionTrue, "rel_position_true", "m", 3, "x,y,z", "NED", T::kFloat64,
       "true dxi: UAV minus (target centroid at the true desired height)"},
      {Output::kRelVelocityEst, "rel_velocity_est", "m/s", 3, "x,y,z", "NED", T::kFloat64,
       "estimated dv, UAV minus target velocity, NaN where not tracked"},
      {Output::kRelVelocityTrue, "rel_velocity_true", "m/s", 3, "x,y,z", "NED", T::kFloat64, "true dv"},
      {Output::kHeightError, "height_error", "m", 1, "", "", T::kFloat64,
       "true e_h = h - z_d, positive when too high"},
      {Output::kThrust, "thrust", "N", 1, "", "", T::kFloat64, "commanded thrust u1"},
      {Output::kTorque, "torque", "N m", 3, "x,y,z", "body FRD", T::kFloat64, "commanded torque tau"},
      {Output::kAttitudeCmd, "attitude_cmd", "rad", 3, "roll,pitch,yaw", "ZYX Euler", T::kFloat64,
       "commanded attitude (phi_d, theta_d, psi_d)"},
      {Output::kRotorSpeeds, "rotor_speeds", "rad/s", 4, "1,2,3,4", "", T::kFloat64,
       "rotor speeds (zeros with the ideal actuator)"},
      {Output::kSwitchingOuter, "switching_outer", "bool", 1, "", "", T::kBool,
       "|s| < epsilon in the position loop (inside the boundary layer)"},
      {Output::kSwitchingInner, "switching_inner", "bool", 1, "", "", T::kBool, "|s'| < epsilon' in the attitude loop"},
      {Output::kTrackingMode, "tracking_mode", "0=tracking 1=hold 2=search", 1, "", "", T::kUint8,
       "supervisor mode"},
      {Output::kFeaturesRejected, "features_rejected", "count", 1, "", "", T::kUint8,
       "feature rows dropped by the gates in the last frame"},
      {Output::kHeightRejected, "height_rejected", "bool", 1, "", "", T::kBool,
       "the last altimeter reading was rejected"},
      {Output::kFrameDropped, "frame_dropped", "bool", 1, "", "", T::kBool, "the last camera frame was lost"},
      {Output::kViewScale, "view_scale", "", 1, "", "", T::kFloat64,
       "factor on the horizontal force that kept the target in view (1: none; keep_in_view)"},
      {Output::kGroundVelocityEst, "ground_velocity_est", "m/s", 3, "x,y,z", "NED", T::kFloat64,
       "velocity over ground from the ground features, NaN where there are none"},
  }};
  return kSpecs;
}

OutputSet all_outputs() noexcept { return OutputSet().set(); }

int output_width(const OutputSpec& spec, int feature_count) noexcept {
  return spec.width == 0 ? 2 * feature_count : spec.width;
}

void Recorder::reserve(Trajectory& out, int feature_count, std::size_t samples, const OutputSet& outputs) {
  out.feature_count = feature_count;
  out.samples = 0;
  out.recorded = outputs;
  out.recorded.set(static_cast<std::size_t>(Output::kT));
  for (const OutputSpec& spec : output_specs()) {
    const auto i = static_cast<std::size_t>(spec.id);
    out.f64[i].clear();
    out.u8[i].clear();
    if (!out.recorded.test(i)) continue;
    const std::size_t n = samples * static_cast<std::size_t>(output_width(spec, feature_count));
    if (spec.type == OutputType::kFloat64) {
      out.f64[i].reserve(n);
    } else {
      out.u8[i].reserve(n);
    }
  }
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

class Writer {
 public:
  Writer(Trajectory& out) : out_(out) {}
  bool on(Output o) const { return out_.recorded.test(static_cast<std::size_t>(o)); }
  std::vector<double>& col(Output o) { return out_.f64[static_cast<std::size_t>(o)]; }
  void put(Output o, double x) {
    if (on(o)) col(o).push_back(x);
  }
  template <int Size>
  void put(Output o, const Eigen::Matrix<Scalar, Size, 1>& v) {
    if (!on(o)) return;
    auto& c = col(o);
    for (int i = 0; i < Size; ++i) c.push_back(static_cast<double>(v(i)));
  }
  template <int Size>
  void put_or_nan(Output o, const Eigen::Matrix<Scalar, Size, 1>* v) {
    if (!on(o)) return;
    auto& c = col(o);
    for (int i = 0; i < Size; ++i) c.push_back(v != nullptr ? static_cast<double>((*v)(i)) : kNaN);
  }
  void put_points(Output o, const Points2* p, int n) {
    if (!on(o)) return;
    auto& c = col(o);
    for (int i = 0; i < n; ++i) {
      for (int k = 0; k < 2; ++k) c.push_back(p != nullptr ? static_cast<double>((*p)(i, k)) : kNaN);
    }
  }
  void flag(Output o, int x) {
    if (on(o)) out_.u8[static_cast<std::size_t>(o)].push_back(static_cast<std::uint8_t>(x));
  }

 private:
  Trajectory& out_;
};

}  // namespace

void Recorder::record(const RecordSample& s, Trajectory& out) {
  Writer w(out);
  const RigidBodyState& x = *s.state;
  const int n = out.feature_count;
  const OuterLoopResult* est = s.outer;
  w.put(Output::kT, s.t_s);
  w.put(Output::kPosition, x.position_I);
  w.put(Output::kVelocity, x.velocity_I);
  w.put(Output::kAttitude, x.rpy);
  w.put(Output::kBodyRates, x.omega_B);
  w.put(Output::kTargetPosition, s.target_position_I);
  w.put(Output::kTargetVelocity, s.target_velocity_I);
  w.put_points(Output::kFeaturesPx, s.features_px, n);
  w.put_points(Output::kVirtualFeaturesPx, est != nullptr ? s.virtual_px : nullptr, n);
  w.put_or_nan<2>(Output::kCentroidPx, est != nullptr ? &est->metrology.centroid_px : nullptr);
  w.put(Output::kRadiusPx, est != nullptr ? static_cast<double>(est->metrology.radius_px) : kNaN);
  w.put_or_nan<3>(Output::kRelPositionEst, est != nullptr ? &est->metrology.delta_xi_I : nullptr);
  w.put(Output::kRelPositionTrue, s.rel_position_true);
  w.put_or_nan<3>(Output::kRelVelocityEst, est != nullptr ? &est->velocity.delta_v_I : nullptr);
  w.put(Output::kRelVelocityTrue, s.rel_velocity_true);
  w.put(Output::kHeightError, s.height_error_m);
  w.put(Output::kThrust, static_cast<double>(s.command->thrust_N));
  w.put(Output::kTorque, s.torque->torque_Nm);
  w.put(Output::kAttitudeCmd, s.command->attitude_rad);
  w.put(Output::kRotorSpeeds, s.rotor_speeds);
  w.flag(Output::kSwitchingOuter, est != nullptr && s.command->inside_boundary ? 1 : 0);
  w.flag(Output::kSwitchingInner, s.torque->inside_boundary ? 1 : 0);
  w.flag(Output::kTrackingMode, static_cast<int>(s.mode));
  w.flag(Output::kFeaturesRejected, s.features_rejected);
  w.flag(Output::kHeightRejected, s.height_rejected ? 1 : 0);
  w.flag(Output::kFrameDropped, s.frame_dropped ? 1 : 0);
  w.put(Output::kViewScale, static_cast<double>(s.command->view_scale));
  w.put_or_nan<3>(Output::kGroundVelocityEst, s.ground_velocity);
  ++out.samples;
}

}  // namespace uavtrack
