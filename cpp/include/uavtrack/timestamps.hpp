#pragma once
// Timestamps: a camera frame paired with the attitude and gyro sample of its exposure time
// (docs/model.md section 12, docs/flight.md "Timestamps").
//
// The vehicle streams attitude and body rates with their time (MAVLink ATTITUDE.time_boot_ms);
// the camera stamps each frame with its exposure time on the same clock. ImuBuffer keeps the
// last kImuBufferCapacity samples and, for a frame exposed at t:
//   - two samples a, b with a.t <= t <= b.t and b.t - a.t <= max_gap_s bracket it: the
//     attitude is the slerp of their quaternions at s = (t - a.t) / (b.t - a.t) (exact for a
//     rotation at constant body rate; yaw crosses +-pi without a jump), the rates are linear
//     in s (kInterpolated);
//   - otherwise the nearest sample within max_offset_s of t is used as it is (kNearest);
//   - a frame exposed after the newest sample (plus max_offset_s) is kTooNew: wait for the
//     IMU and try again; one that predates the buffer, arrives more than max_latency_s after
//     its exposure, or is not newer than the last paired frame is refused with its own status.
// The latency (arrival minus exposure) is reported with every pairing.
// Fixed capacity, no allocation, no exceptions; times are double seconds on the vehicle clock.

#include <array>

#include "uavtrack/status.hpp"
#include "uavtrack/types.hpp"

namespace uavtrack {

/// One attitude and gyro sample.
struct ImuSample {
  double t_s = 0;               ///< time of the sample (s, vehicle clock)
  Vec3 rpy = Vec3::Zero();      ///< ZYX Euler angles (roll, pitch, yaw) of B in I (rad)
  Vec3 omega_B = Vec3::Zero();  ///< body rates, FRD (rad/s)
};

/// Outcome of ImuBuffer::push() and ImuBuffer::pair(). Numeric values are stable.
enum class TimingStatus : int {
  kOk = 0,           ///< push: the sample is stored
  kInterpolated = 1, ///< pair: bracketing samples interpolated at the exposure time
  kNearest = 2,      ///< pair: the nearest sample (within max_offset_s) is used as it is
  kNoSamples = 3,    ///< pair: nothing buffered yet
  kTooNew = 4,       ///< pair: exposed after the newest sample: wait for the IMU, then retry
  kTooOld = 5,       ///< pair: exposed before the oldest buffered sample, or arrived more than max_latency_s late: drop it
  kGap = 6,          ///< pair: the samples around the exposure are further apart than max_gap_s and none is within max_offset_s
  kOutOfOrder = 7,   ///< push: not newer than the newest sample; pair: not newer than the last paired frame
  kInvalidArgument = 8,  ///< a non-finite time or value, or an arrival before the exposure
};

/// Short identifier ("interpolated", "too_new", ...): a static string, never null.
const char* timing_status_name(TimingStatus status) noexcept;

/// Tolerances of the pairing.
struct TimingParams {
  double max_gap_s = 0.05;     ///< interpolate only between samples at most this far apart (s), > 0
  double max_offset_s = 0.005;  ///< use a lone sample at most this far from the exposure (s), >= 0 (keep it below the IMU period)
  double max_latency_s = 0.5;  ///< refuse frames arriving later than this after their exposure (s), > 0

  [[nodiscard]] Check validate() const noexcept;
};

/// One frame's pairing.
struct FramePairing {
  TimingStatus status = TimingStatus::kNoSamples;
  /// Attitude and rates for the frame; t_s is the exposure time when interpolated, the
  /// sample's own time when kNearest. Valid only when ok().
  ImuSample sample{};
  double offset_s = 0;   ///< sample.t_s - exposure (s): 0 when interpolated
  double latency_s = 0;  ///< arrival - exposure (s); NaN when no arrival time was given

  [[nodiscard]] bool ok() const noexcept {
    return status == TimingStatus::kInterpolated || status == TimingStatus::kNearest;
  }
};

/// The sample between a and b at time t (a.t_s < b.t_s): attitude by slerp, rates linear.
ImuSample interpolate_imu(const ImuSample& a, const ImuSample& b, double t_s) noexcept;

inline constexpr int kImuBufferCapacity = 256;  ///< samples kept (2.56 s at 100 Hz)

/// A ring of the latest IMU samples, in time order.
class ImuBuffer {
 public:
  /// Parameters are assumed valid (TimingParams::validate()).
  explicit ImuBuffer(const TimingParams& params = TimingParams{}) noexcept : params_(params) {}

  /// Stores a sample; the oldest is dropped when full. kOk, kOutOfOrder (t_s not after the
  /// newest sample: ignored) or kInvalidArgument (a non-finite value: ignored).
  TimingStatus push(const ImuSample& sample) noexcept;

  /// The attitude and rates at a frame's exposure time (s). arrival_s (s, same clock) is the
  /// frame's arrival time, or NaN when unknown. A successful pairing makes exposure_s the
  /// time later frames must follow.
  FramePairing pair(double exposure_s, double arrival_s) noexcept;

  /// What pair() would return, without remembering the frame (to decide whether to wait for
  /// a newer IMU sample first).
  [[nodiscard]] FramePairing peek(double exposure_s, double arrival_s) const noexcept;

  void clear() noexcept;
  [[nodiscard]] int size() const noexcept { return size_; }
  /// The i-th buffered sample, 0 the oldest (0 <= i < size()).
  [[nodiscard]] const ImuSample& at(int i) const noexcept {
    return ring_[static_cast<std::size_t>((start_ + i) % kImuBufferCapacity)];
  }
  [[nodiscard]] const TimingParams& params() const noexcept { return params_; }

 private:
  TimingParams params_;
  std::array<ImuSample, kImuBufferCapacity> ring_{};
  int start_ = 0;
  int size_ = 0;
  bool has_paired_ = false;
  double last_exposure_s_ = 0;
};

}  // namespace uavtrack
