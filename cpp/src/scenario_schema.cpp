#include "uavtrack/scenario_schema.hpp"

#include <cstring>
#include <string_view>

namespace uavtrack {
namespace {

// One row per parameter. M(...) gives the member accessor.
#define UAVTRACK_M(MEMBER) [](SimulationParams& p) -> void* { return &p.MEMBER; }
#define UAVTRACK_FIELD(KEY, TYPE, UNIT, GROUP, SCOPE, NAME, MEMBER, DOC) \
  ScenarioField { KEY, FieldType::TYPE, UNIT, GROUP, DOC, SCOPE, NAME, UAVTRACK_M(MEMBER), nullptr, nullptr, {} }
#define UAVTRACK_CHOICE(KEY, GROUP, SCOPE, NAME, GET, SET, DOC, ...)                                   \
  ScenarioField {                                                                                       \
    KEY, FieldType::kChoice, "", GROUP, DOC, SCOPE, NAME, nullptr,                                      \
        [](const SimulationParams& p) { return static_cast<int>(p.GET); },                              \
        [](SimulationParams& p, int i) { SET; }, { __VA_ARGS__, nullptr }                              \
  }

const ScenarioField kFields[] = {
    // timing
    UAVTRACK_FIELD("duration_s", kScalar, "s", "timing", "", "duration_s", duration_s, "simulated time"),
    UAVTRACK_FIELD("plant_rate_hz", kScalar, "Hz", "timing", "", "plant_rate_hz", plant_rate_hz, "RK4 step rate"),
    UAVTRACK_FIELD("attitude_rate_hz", kScalar, "Hz", "timing", "", "attitude_rate_hz", attitude_rate_hz,
                   "attitude-loop rate; divides the plant rate"),
    UAVTRACK_FIELD("camera_rate_hz", kScalar, "Hz", "timing", "", "camera_rate_hz", camera_rate_hz,
                   "camera, estimator and position-loop rate; divides the plant rate"),
    UAVTRACK_FIELD("record_rate_hz", kScalar, "Hz", "timing", "", "record_rate_hz", record_rate_hz,
                   "output sampling rate; divides the plant rate"),
    UAVTRACK_FIELD("record_memory_limit_mb", kScalar, "MB", "timing", "", "record_memory_limit_mb",
                   record_memory_limit_mb, "a run whose recording would take more memory is refused before it starts"),
    // initial state
    UAVTRACK_FIELD("initial_position", kVec3, "m", "initial state", "", "initial.position_I", initial.position_I,
                   "initial UAV position, NED (z < 0: above the target plane)"),
    UAVTRACK_FIELD("initial_velocity", kVec3, "m/s", "initial state", "", "initial.velocity_I", initial.velocity_I,
                   "initial UAV velocity, NED"),
    UAVTRACK_FIELD("initial_attitude", kVec3, "rad", "initial state", "", "initial.rpy", initial.rpy,
                   "initial (roll, pitch, yaw), ZYX Euler"),
    UAVTRACK_FIELD("initial_body_rates", kVec3, "rad/s", "initial state", "", "initial.omega_B", initial.omega_B,
                   "initial body rates, FRD"),
    // vehicle (truth)
    UAVTRACK_FIELD("mass_kg", kScalar, "kg", "vehicle", "vehicle", "mass_kg", vehicle.mass_kg,
                   "true mass (docs/model.md §9 item 5: 2.245 kg reproduces Table 2's PD offset)"),
    UAVTRACK_FIELD("inertia_kgm2", kVec3, "kg m^2", "vehicle", "vehicle", "inertia_kgm2", vehicle.inertia_kgm2,
                   "true inertia, diagonal"),
    // disturbance
    UAVTRACK_CHOICE("disturbance", "disturbance", "disturbance", "kind", disturbance.kind,
                    p.disturbance.kind = static_cast<DisturbanceKind>(i),
                    "'none', 'paper' (the sinusoids of the paper's section 5) or 'constant'", "none", "paper",
                    "constant"),
    UAVTRACK_FIELD("disturbance_force_scale", kScalar, "", "disturbance", "disturbance", "force_scale",
                   disturbance.force_scale, "multiplies the paper's force amplitude (0.5 N)"),
    UAVTRACK_FIELD("disturbance_torque_scale", kScalar, "", "disturbance", "disturbance", "torque_scale",
                   disturbance.torque_scale, "multiplies the paper's torque amplitude (0.01 N m)"),
    UAVTRACK_FIELD("disturbance_force_N", kVec3, "N", "disturbance", "disturbance", "constant_force_N",
                   disturbance.constant_force_N, "constant force, NED ('constant' disturbance)"),
    UAVTRACK_FIELD("disturbance_torque_Nm", kVec3, "N m", "disturbance", "disturbance", "constant_torque_Nm",
                   disturbance.constant_torque_Nm, "constant torque, body FRD ('constant' disturbance)"),
    // actuator
    UAVTRACK_CHOICE("actuator", "actuator", "actuator", "model", actuator.model,
                    p.actuator.model = static_cast<ActuatorModel>(i),
                    "'ideal' (commands act directly, the paper) or 'rotors' (eq. 4 with mixer, saturation, lag)",
                    "ideal", "rotors"),
    UAVTRACK_FIELD("rotor_thrust_coeff", kScalar, "N s^2", "actuator", "actuator", "thrust_coeff",
                   actuator.rotors.thrust_coeff, "rotor thrust coefficient b"),
    UAVTRACK_FIELD("rotor_drag_coeff", kScalar, "N m s^2", "actuator", "actuator", "drag_coeff",
                   actuator.rotors.drag_coeff, "rotor drag coefficient d"),
    UAVTRACK_FIELD("rotor_arm_length_m", kScalar, "m", "actuator", "actuator", "arm_length_m",
                   actuator.rotors.arm_length_m, "arm length l"),
    UAVTRACK_FIELD("rotor_max_speed_rad_s", kScalar, "rad/s", "actuator", "actuator", "max_speed_rad_s",
                   actuator.rotors.max_speed_rad_s, "rotor-speed saturation"),
    UAVTRACK_FIELD("rotor_time_constant_s", kScalar, "s", "actuator", "actuator", "time_constant_s",
                   actuator.rotors.time_constant_s, "first-order motor lag (0: none)"),
    // camera
    UAVTRACK_FIELD("focal_px", kScalar, "px", "camera", "camera", "focal_px", controller.camera.focal_px,
                   "focal length over pixel size"),
    UAVTRACK_FIELD("width_px", kScalar, "px", "camera", "camera", "width_px", controller.camera.width_px, "image width"),
    UAVTRACK_FIELD("height_px", kScalar, "px", "camera", "camera", "height_px", controller.camera.height_px,
                   "image height"),
    UAVTRACK_FIELD("u0_px", kScalar, "px", "camera", "camera", "u0_px", controller.camera.u0_px,
                   "principal point u (pixel origin: the image's top-left corner)"),
    UAVTRACK_FIELD("n0_px", kScalar, "px", "camera", "camera", "n0_px", controller.camera.n0_px, "principal point n"),
    UAVTRACK_FIELD("ground_features", kCount, "per frame", "camera", "ground", "features_per_image",
                   ground.features_per_image,
                   "static ground points imaged per frame beside the target (0: none), for the velocity over ground"),
    UAVTRACK_FIELD("enforce_fov", kBool, "", "camera", "camera", "enforce_fov", controller.camera.enforce_fov,
                   "features outside the image are not seen (off in the paper presets)"),
    // metrology and estimator
    UAVTRACK_FIELD("r_opt_px", kScalar, "px", "metrology", "metrology", "r_opt_px", controller.metrology.r_opt_px,
                   "optimal observation radius"),
    UAVTRACK_FIELD("sigma", kScalar, "", "metrology", "metrology", "sigma", controller.metrology.sigma,
                   "radius scaling, desired radius sigma r_opt"),
    UAVTRACK_CHOICE("height_mode", "metrology", "metrology", "height_mode", controller.metrology.height_mode,
                    p.controller.metrology.height_mode = static_cast<HeightMode>(i),
                    "'circle' (observation circle, eqs. 10-13) or 'constant' (height_setpoint_m)", "circle",
                    "constant"),
    UAVTRACK_FIELD("height_setpoint_m", kScalar, "m", "metrology", "metrology", "height_setpoint_m",
                   controller.metrology.height_setpoint_m, "height reference in 'constant' mode"),
    UAVTRACK_FIELD("collinearity_tol", kScalar, "", "metrology", "metrology", "collinearity_tol",
                   controller.metrology.collinearity_tol, "features whose scatter is flatter than this are collinear"),
    UAVTRACK_FIELD("rank_tol", kScalar, "", "metrology", "estimator", "rank_tol", controller.estimator.rank_tol,
                   "relative singular-value tolerance of the velocity least squares"),
    // visibility-aware outer loop
    UAVTRACK_FIELD("keep_in_view", kBool, "", "view", "view", "keep_in_view", controller.view.keep_in_view,
                   "keep every target feature view_margin_px inside the image (docs/model.md §10; off: the paper's law)"),
    UAVTRACK_FIELD("view_margin_px", kScalar, "px", "view", "view", "margin_px", controller.view.margin_px,
                   "margin the predicted features keep from the image edges"),
    UAVTRACK_FIELD("view_approach_rate_per_s", kScalar, "1/s", "view", "view", "approach_rate_per_s",
                   controller.view.approach_rate_per_s, "horizontal approach speed limit per metre of height"),
    UAVTRACK_FIELD("view_max_height_m", kScalar, "m", "view", "view", "max_height_m", controller.view.max_height_m,
                   "the raised height reference stays below this"),
    // position loop
    UAVTRACK_FIELD("k_P", kScalar, "", "position loop", "position", "k_P", controller.position.k_P,
                   "weight of dxi in s = k_P dxi + k_D dv (eq. 23)"),
    UAVTRACK_FIELD("k_D", kScalar, "", "position loop", "position", "k_D", controller.position.k_D,
                   "weight of dv in s (eq. 23)"),
    UAVTRACK_FIELD("epsilon", kScalar, "", "position loop", "position", "epsilon", controller.position.epsilon,
                   "boundary-layer width of n(eps, s)"),
    UAVTRACK_FIELD("k_eps", kScalar, "", "position loop", "position", "k_eps", controller.position.k_eps,
                   "bounding scalar of condition (26); used by the gain check only"),
    UAVTRACK_FIELD("K_P", kVec3, "1/s^2", "position loop", "position", "K_P", controller.position.K_P,
                   "proportional gains, diagonal"),
    UAVTRACK_FIELD("K_D", kVec3, "1/s", "position loop", "position", "K_D", controller.position.K_D,
                   "derivative gains, diagonal"),
    UAVTRACK_FIELD("K_eps_N", kVec3, "N", "position loop", "position", "K_eps_N", controller.position.K_eps_N,
                   "robust-term gains, diagonal (m-bar counted once: docs/model.md §9 item 4)"),
    UAVTRACK_FIELD("nominal_mass_kg", kScalar, "kg", "position loop", "position", "nominal_mass_kg",
                   controller.position.nominal_mass_kg, "nominal mass m-bar the controller knows"),
    UAVTRACK_FIELD("yaw_setpoint_rad", kScalar, "rad", "position loop", "position", "yaw_setpoint_rad",
                   controller.position.yaw_setpoint_rad, "yaw set-point psi_d"),
    UAVTRACK_FIELD("yaw_setpoint_from_initial", kBool, "", "position loop", "", "yaw_setpoint_from_initial",
                   yaw_setpoint_from_initial, "the yaw set-point is the initial yaw (overrides yaw_setpoint_rad)"),
    UAVTRACK_FIELD("max_thrust_N", kScalar, "N", "position loop", "position", "max_thrust_N",
                   controller.position.max_thrust_N, "thrust limit"),
    UAVTRACK_FIELD("max_tilt_rad", kScalar, "rad", "position loop", "position", "max_tilt_rad",
                   controller.position.max_tilt_rad, "limit on the angle between the thrust and the vertical"),
    UAVTRACK_FIELD("min_vertical_N", kScalar, "N", "position loop", "position", "min_vertical_N",
                   controller.position.min_vertical_N, "u_z is kept above this before eq. (43)"),
    UAVTRACK_FIELD("robust_position", kBool, "", "position loop", "position", "robust", controller.position.robust,
                   "the position loop carries the robust term (false: traditional PD)"),
    UAVTRACK_CHOICE("switching", "position loop", "position", "switching", controller.position.switching,
                    (p.controller.position.switching = static_cast<SwitchingFunction>(i),
                     p.controller.attitude.switching = static_cast<SwitchingFunction>(i)),
                    "switching function of both loops: 'vector' (the paper's eq. 22) or 'axis' (per axis)", "vector",
                    "axis"),
    // attitude loop
    UAVTRACK_FIELD("k_P_att", kScalar, "", "attitude loop", "attitude", "k_P", controller.attitude.k_P,
                   "k'_P: weight of dPhi in s' (eq. 45)"),
    UAVTRACK_FIELD("k_D_att", kScalar, "", "attitude loop", "attitude", "k_D", controller.attitude.k_D,
                   "k'_D: weight of d(omega) in s' (eq. 45)"),
    UAVTRACK_FIELD("epsilon_att", kScalar, "", "attitude loop", "attitude", "epsilon", controller.attitude.epsilon,
                   "eps': boundary-layer width of n(eps', s')"),
    UAVTRACK_FIELD("k_eps_att", kScalar, "", "attitude loop", "attitude", "k_eps", controller.attitude.k_eps,
                   "bounding scalar of condition (49); used by the gain check only"),
    UAVTRACK_FIELD("K_P_att", kVec3, "1/s^2", "attitude loop", "attitude", "K_P", controller.attitude.K_P,
                   "proportional gains, diagonal"),
    UAVTRACK_FIELD("K_D_att", kVec3, "1/s", "attitude loop", "attitude", "K_D", controller.attitude.K_D,
                   "derivative gains, diagonal"),
    UAVTRACK_FIELD("K_eps_att_Nm", kVec3, "N m", "attitude loop", "attitude", "K_eps_Nm",
                   controller.attitude.K_eps_Nm, "robust-term gains, diagonal (J-bar counted once)"),
    UAVTRACK_FIELD("nominal_inertia_kgm2", kVec3, "kg m^2", "attitude loop", "attitude", "nominal_inertia_kgm2",
                   controller.attitude.nominal_inertia_kgm2, "nominal inertia J-bar the controller knows"),
    UAVTRACK_FIELD("max_torque_Nm", kScalar, "N m", "attitude loop", "attitude", "max_torque_Nm",
                   controller.attitude.max_torque_Nm, "per-axis torque limit"),
    UAVTRACK_FIELD("robust_attitude", kBool, "", "attitude loop", "attitude", "robust", controller.attitude.robust,
                   "the attitude loop carries the robust term (false: traditional PD)"),
    // target
    UAVTRACK_FIELD("target_points", kPoints, "m", "target", "target", "points_m", target.points_m,
                   "N x 3 feature points at t = 0, NED on z = 0 (3 <= N <= kMaxFeatures)"),
    UAVTRACK_CHOICE("target_path", "target", "target", "path", target.path, p.target.path = static_cast<TargetPath>(i),
                    "'static', 'circle', 's', 'line' (turns at target_turn_time_s), 'constant' or 'escape'",
                    "static", "circle", "s", "line", "constant", "escape"),
    UAVTRACK_FIELD("target_speed_mps", kScalar, "m/s", "target", "target", "speed_mps", target.speed_mps,
                   "speed on the circle, S path and line"),
    UAVTRACK_FIELD("target_radius_m", kScalar, "m", "target", "target", "radius_m", target.radius_m, "circle radius"),
    UAVTRACK_FIELD("target_amplitude_m", kScalar, "m", "target", "target", "amplitude_m", target.amplitude_m,
                   "S path lateral amplitude"),
    UAVTRACK_FIELD("target_angular_rate_rad_s", kScalar, "rad/s", "target", "target", "angular_rate_rad_s",
                   target.angular_rate_rad_s, "S path angular rate"),
    UAVTRACK_FIELD("target_turn_time_s", kScalar, "s", "target", "target", "turn_time_s", target.turn_time_s,
                   "when the line turns from +x to +y"),
    UAVTRACK_FIELD("target_velocity_mps", kVec3, "m/s", "target", "target", "velocity_mps", target.velocity_mps,
                   "velocity of the 'constant' path (z ignored)"),
    UAVTRACK_FIELD("escape_start_s", kScalar, "s", "target", "target", "escape_start_s", target.escape_start_s,
                   "escape: when the target starts to move"),
    UAVTRACK_FIELD("escape_accel_mps2", kScalar, "m/s^2", "target", "target", "escape_accel_mps2",
                   target.escape_accel_mps2, "escape: acceleration, then braking"),
    UAVTRACK_FIELD("escape_time_s", kScalar, "s", "target", "target", "escape_time_s", target.escape_time_s,
                   "escape: total time of the dash"),
    UAVTRACK_FIELD("escape_heading_rad", kScalar, "rad", "target", "target", "escape_heading_rad",
                   target.escape_heading_rad, "escape: direction in the NED plane (0 = north)"),
    // supervisor
    UAVTRACK_FIELD("loss_hold_time_s", kScalar, "s", "supervisor", "supervisor", "hold_time_s", supervisor.hold_time_s,
                   "after a loss, steer back on the last estimate this long (mode hold)"),
    UAVTRACK_FIELD("loss_climb_rate_mps", kScalar, "m/s", "supervisor", "supervisor", "climb_rate_mps",
                   supervisor.climb_rate_mps, "climb rate of the search"),
    UAVTRACK_FIELD("loss_max_height_m", kScalar, "m", "supervisor", "supervisor", "max_height_m",
                   supervisor.max_height_m, "the search climbs no higher"),
    UAVTRACK_FIELD("loss_climb_gain", kScalar, "1/s", "supervisor", "supervisor", "climb_gain", supervisor.climb_gain,
                   "climb-rate loop: thrust per (m/s) of error, over m-bar"),
    UAVTRACK_FIELD("loss_climb_gain_i", kScalar, "1/s^2", "supervisor", "supervisor", "climb_gain_i",
                   supervisor.climb_gain_i, "climb-rate loop: integral gain, over m-bar"),
    UAVTRACK_FIELD("gate_margin_px", kScalar, "px", "supervisor", "supervisor", "gate_margin_px",
                   supervisor.gate_margin_px, "features further outside the image are rejected (field of view on)"),
    UAVTRACK_FIELD("gate_max_flow_px_s", kScalar, "px/s", "supervisor", "supervisor", "max_flow_px_s",
                   supervisor.max_flow_px_s, "optic flow above this is rejected"),
    UAVTRACK_FIELD("gate_max_feature_jump_px", kScalar, "px", "supervisor", "supervisor", "max_feature_jump_px",
                   supervisor.max_feature_jump_px, "features further from their prediction are rejected"),
    UAVTRACK_FIELD("gate_max_height_rate_mps", kScalar, "m/s", "supervisor", "supervisor", "max_height_rate_mps",
                   supervisor.max_height_rate_mps, "altimeter innovations faster than this are rejected"),
    UAVTRACK_FIELD("gate_height_reset_frames", kCount, "frames", "supervisor", "supervisor", "height_reset_frames",
                   supervisor.height_reset_frames,
                   "after this many consecutive rejected readings the height resets to the altimeter"),
    UAVTRACK_FIELD("climb_rate_filter_s", kScalar, "s", "supervisor", "supervisor", "rate_filter_s",
                   supervisor.rate_filter_s, "time constant of the climb-rate filter"),
    UAVTRACK_FIELD("reacquire_all_features", kBool, "", "supervisor", "supervisor", "reacquire_all_features",
                   supervisor.reacquire_all_features, "take a lost target back only when all its features are usable"),
    UAVTRACK_FIELD("reacquire_margin_px", kScalar, "px", "supervisor", "supervisor", "reacquire_margin_px",
                   supervisor.reacquire_margin_px, "... and this far inside the image (field of view on)"),
    // faults
    UAVTRACK_FIELD("frame_drop_probability", kScalar, "", "faults", "faults", "frame_drop_probability",
                   faults.frame_drop_probability, "a camera frame is lost (per frame)"),
    UAVTRACK_FIELD("camera_latency_s", kScalar, "s", "faults", "faults", "camera_latency_s", faults.camera_latency_s,
                   "image, altimeter and paired IMU sample arrive this late (rounded to plant steps)"),
    UAVTRACK_FIELD("feature_nan_probability", kScalar, "", "faults", "faults", "feature_nan_probability",
                   faults.feature_nan_probability, "a feature reads NaN (per feature and frame)"),
    UAVTRACK_FIELD("feature_outlier_probability", kScalar, "", "faults", "faults", "feature_outlier_probability",
                   faults.feature_outlier_probability, "a feature jumps by feature_outlier_px (per feature and frame)"),
    UAVTRACK_FIELD("feature_outlier_px", kScalar, "px", "faults", "faults", "feature_outlier_px",
                   faults.feature_outlier_px, "size of an outlier jump"),
    UAVTRACK_FIELD("altimeter_spike_probability", kScalar, "", "faults", "faults", "altimeter_spike_probability",
                   faults.altimeter_spike_probability, "the altimeter reads altimeter_spike_m too much (per frame)"),
    UAVTRACK_FIELD("altimeter_spike_m", kScalar, "m", "faults", "faults", "altimeter_spike_m", faults.altimeter_spike_m,
                   "size of an altimeter spike"),
    UAVTRACK_FIELD("altimeter_dropout_probability", kScalar, "", "faults", "faults", "altimeter_dropout_probability",
                   faults.altimeter_dropout_probability, "the altimeter reads NaN (per frame)"),
    UAVTRACK_FIELD("occlusion_start_s", kScalar, "s", "faults", "faults", "occlusion_start_s",
                   faults.occlusion_start_s, "the target (not the ground) is hidden from this time"),
    UAVTRACK_FIELD("occlusion_duration_s", kScalar, "s", "faults", "faults", "occlusion_duration_s",
                   faults.occlusion_duration_s, "... for this long (0: no occlusion)"),
    UAVTRACK_FIELD("gyro_bias_rad_s", kVec3, "rad/s", "faults", "faults", "gyro_bias_rad_s", faults.gyro_bias_rad_s,
                   "constant gyro bias"),
    // noise
    UAVTRACK_FIELD("pixel_std_px", kScalar, "px", "noise", "noise", "pixel_std_px", noise.pixel_std_px,
                   "feature pixel noise, standard deviation (paper: sqrt(0.5))"),
    UAVTRACK_FIELD("flow_std_px_s", kScalar, "px/s", "noise", "noise", "flow_std_px_s", noise.flow_std_px_s,
                   "optic-flow noise, standard deviation (paper: sqrt(0.5))"),
    UAVTRACK_FIELD("gyro_std_rad_s", kScalar, "rad/s", "noise", "noise", "gyro_std_rad_s", noise.gyro_std_rad_s,
                   "gyro noise per plant step, standard deviation (paper: 0.01)"),
    UAVTRACK_FIELD("attitude_std_rad", kScalar, "rad", "noise", "noise", "attitude_std_rad", noise.attitude_std_rad,
                   "attitude-reference noise per plant step, standard deviation"),
    UAVTRACK_FIELD("altimeter_std_m", kScalar, "m", "noise", "noise", "altimeter_std_m", noise.altimeter_std_m,
                   "altimeter noise per frame, standard deviation"),
    UAVTRACK_FIELD("seed", kSeed, "", "noise", "noise", "seed", noise.seed,
                   "seed of every random draw (run i of a batch draws from stream i)"),
};

#undef UAVTRACK_M
#undef UAVTRACK_FIELD
#undef UAVTRACK_CHOICE

}  // namespace

const ScenarioField* scenario_fields_begin() noexcept { return std::begin(kFields); }
const ScenarioField* scenario_fields_end() noexcept { return std::end(kFields); }
std::size_t scenario_field_count() noexcept { return std::size(kFields); }

const ScenarioField* find_scenario_field(const char* key) noexcept {
  for (const ScenarioField& f : kFields) {
    if (std::strcmp(f.key, key) == 0) return &f;
  }
  return nullptr;
}

const ScenarioField* scenario_field_for_check(const Check& check) noexcept {
  const std::string_view field(check.field);
  const std::string_view base = field.substr(0, field.find('['));
  for (const ScenarioField& f : kFields) {
    if (std::string_view(f.scope) == check.scope && std::string_view(f.name) == base) return &f;
  }
  return nullptr;
}

}  // namespace uavtrack
