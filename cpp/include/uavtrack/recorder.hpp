#pragma once
// The recorded outputs of a simulation: one registry (output_specs()) that defines every output
// once -- name, unit, shape, frame, components, description -- and the Trajectory that holds
// them as columns (structure of arrays, first axis time, row-major). The Python bindings, the
// result object, the CSV columns and the docs table are all derived from the registry; adding an
// output is one line here plus the line of Recorder::record() that fills it.

#include <array>
#include <bitset>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "uavtrack/quadrotor.hpp"
#include "uavtrack/status.hpp"
#include "uavtrack/supervisor.hpp"

namespace uavtrack {

/// Every recorded output, in registry order.
enum class Output : int {
  kT,
  kPosition,
  kVelocity,
  kAttitude,
  kBodyRates,
  kTargetPosition,
  kTargetVelocity,
  kFeaturesPx,
  kVirtualFeaturesPx,
  kCentroidPx,
  kRadiusPx,
  kRelPositionEst,
  kRelPositionTrue,
  kRelVelocityEst,
  kRelVelocityTrue,
  kHeightError,
  kThrust,
  kTorque,
  kAttitudeCmd,
  kRotorSpeeds,
  kSwitchingOuter,
  kSwitchingInner,
  kTrackingMode,
  kFeaturesRejected,
  kHeightRejected,
  kFrameDropped,
  kViewScale,
  kGroundVelocityEst,
  kCount
};

inline constexpr std::size_t kOutputCount = static_cast<std::size_t>(Output::kCount);

/// How an output is stored.
enum class OutputType : std::uint8_t {
  kFloat64,  ///< double
  kUint8,    ///< small count or enum
  kBool,     ///< flag (stored as uint8 0/1)
};

/// The definition of one output.
struct OutputSpec {
  Output id;
  const char* name;         ///< Python attribute and NPZ/CSV name
  const char* unit;         ///< SI unit, "px", "bool", "count" or an enum legend
  int width;                ///< components per sample; 0: per feature, (N, 2)
  const char* components;   ///< comma-separated component names ("x,y,z"); "" for a scalar
  const char* frame;        ///< coordinate frame ("NED", "body FRD", "image", "virtual image", "")
  OutputType type;
  const char* description;  ///< one line
};

/// The registry, indexed by Output.
const std::array<OutputSpec, kOutputCount>& output_specs() noexcept;

/// Which outputs a run records (all by default). Time is always recorded.
using OutputSet = std::bitset<kOutputCount>;
OutputSet all_outputs() noexcept;

/// A logged supervisor event.
struct Event {
  double t_s = 0;
  EventKind kind = EventKind::kTargetLost;
};

/// A recorded run, structure of arrays (row-major, first axis time), always in double.
struct Trajectory {
  int feature_count = 0;
  std::size_t samples = 0;
  OutputSet recorded = all_outputs();                          ///< outputs that hold data
  std::array<std::vector<double>, kOutputCount> f64{};         ///< kFloat64 outputs (else empty)
  std::array<std::vector<std::uint8_t>, kOutputCount> u8{};    ///< kUint8 / kBool outputs (else empty)
  std::vector<Event> events;                  ///< target lost / reacquired, in time order
  double desired_height_m = 0;                ///< true z_d from the target geometry
  Status status = Status::kOk;
  Status last_frame_status = Status::kOk;     ///< the outer loop's status on the last frame (why a target was lost)
  double end_time_s = 0;                      ///< time of the last simulated instant

  /// The column of a kFloat64 output (empty when not recorded).
  const std::vector<double>& operator[](Output o) const noexcept { return f64[static_cast<std::size_t>(o)]; }
  /// The column of a kUint8/kBool output (empty when not recorded).
  const std::vector<std::uint8_t>& flags(Output o) const noexcept { return u8[static_cast<std::size_t>(o)]; }
};

/// Components per sample of an output for N features.
int output_width(const OutputSpec& spec, int feature_count) noexcept;

/// Everything recorded at one sample instant (the scheduler fills it; NaN where not valid).
struct RecordSample {
  double t_s = 0;
  const RigidBodyState* state = nullptr;
  Vec3 target_position_I = Vec3::Zero();
  Vec3 target_velocity_I = Vec3::Zero();
  const Points2* features_px = nullptr;          ///< the last frame's measured pixels (nullptr: none yet)
  const Points2* virtual_px = nullptr;           ///< their virtual reprojection (nullptr: not tracking)
  const OuterLoopResult* outer = nullptr;        ///< the outer loop's estimates (nullptr: not tracking)
  Vec3 rel_position_true = Vec3::Zero();
  Vec3 rel_velocity_true = Vec3::Zero();
  double height_error_m = 0;
  const PositionCommand* command = nullptr;
  const TorqueCommand* torque = nullptr;
  Vec4 rotor_speeds = Vec4::Zero();
  TrackingMode mode = TrackingMode::kSearch;
  int features_rejected = 0;
  bool height_rejected = false;
  bool frame_dropped = false;
  const Vec3* ground_velocity = nullptr;         ///< velocity over ground this frame (nullptr: none)
};

/// Appends samples to a Trajectory. reserve() allocates every column once; record() then
/// never allocates until the reserved count is exceeded.
class Recorder {
 public:
  /// Prepares `out` for at most `samples` samples of N = feature_count features.
  static void reserve(Trajectory& out, int feature_count, std::size_t samples, const OutputSet& outputs);
  /// Appends one sample (the outputs in out.recorded).
  static void record(const RecordSample& sample, Trajectory& out);
};

}  // namespace uavtrack
