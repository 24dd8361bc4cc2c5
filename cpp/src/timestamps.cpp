#include "uavtrack/timestamps.hpp"

#include <cmath>
#include <limits>

#include "uavtrack/setpoint.hpp"

namespace uavtrack {

const char* timing_status_name(TimingStatus status) noexcept {
  switch (status) {
    case TimingStatus::kOk: return "ok";
    case TimingStatus::kInterpolated: return "interpolated";
    case TimingStatus::kNearest: return "nearest";
    case TimingStatus::kNoSamples: return "no_samples";
    case TimingStatus::kTooNew: return "too_new";
    case TimingStatus::kTooOld: return "too_old";
    case TimingStatus::kGap: return "gap";
    case TimingStatus::kOutOfOrder: return "out_of_order";
    case TimingStatus::kInvalidArgument: return "invalid_argument";
  }
  return "unknown";
}

Check TimingParams::validate() const noexcept {
  detail::Checker c;
  c.require(std::isfinite(max_gap_s) && max_gap_s > 0, "max_gap_s", "finite and > 0", max_gap_s)
      .require(std::isfinite(max_offset_s) && max_offset_s >= 0, "max_offset_s", "finite and >= 0", max_offset_s)
      .require(std::isfinite(max_latency_s) && max_latency_s > 0, "max_latency_s", "finite and > 0",
               max_latency_s);
  return c.result;
}

ImuSample interpolate_imu(const ImuSample& a, const ImuSample& b, double t_s) noexcept {
  const double span = b.t_s - a.t_s;
  const double s = span > 0 ? (t_s - a.t_s) / span : 0.0;
  const Vec4 qa = quaternion_from_euler(a.rpy), qb = quaternion_from_euler(b.rpy);
  const Eigen::Quaternion<Scalar> q0(qa(0), qa(1), qa(2), qa(3)), q1(qb(0), qb(1), qb(2), qb(3));
  const Eigen::Quaternion<Scalar> q = q0.slerp(static_cast<Scalar>(s), q1);  // shortest arc
  ImuSample out;
  out.t_s = t_s;
  out.rpy = euler_from_quaternion(Vec4(q.w(), q.x(), q.y(), q.z()));
  out.omega_B = a.omega_B + static_cast<Scalar>(s) * (b.omega_B - a.omega_B);
  return out;
}

TimingStatus ImuBuffer::push(const ImuSample& sample) noexcept {
  if (!std::isfinite(sample.t_s) || !sample.rpy.allFinite() || !sample.omega_B.allFinite()) {
    return TimingStatus::kInvalidArgument;
  }
  if (size_ > 0 && !(sample.t_s > at(size_ - 1).t_s)) return TimingStatus::kOutOfOrder;
  if (size_ < kImuBufferCapacity) {
    ring_[static_cast<std::size_t>((start_ + size_) % kImuBufferCapacity)] = sample;
    ++size_;
  } else {
    ring_[static_cast<std::size_t>(start_)] = sample;
    start_ = (start_ + 1) % kImuBufferCapacity;
  }
  return TimingStatus::kOk;
}

void ImuBuffer::clear() noexcept {
  start_ = 0;
  size_ = 0;
  has_paired_ = false;
}

namespace {

/// kOk when a frame's times are usable, else why not; sets latency_s (s) when the arrival
/// time is known (arrival_s not NaN).
TimingStatus check_frame_times(double exposure_s, double arrival_s, double max_latency_s,
                               double& latency_s) noexcept {
  const bool has_arrival = !std::isnan(arrival_s);
  if (!std::isfinite(exposure_s) || (has_arrival && !std::isfinite(arrival_s))) {
    return TimingStatus::kInvalidArgument;
  }
  if (has_arrival) {
    latency_s = arrival_s - exposure_s;
    if (latency_s < 0) return TimingStatus::kInvalidArgument;
    if (latency_s > max_latency_s) return TimingStatus::kTooOld;
  }
  return TimingStatus::kOk;
}

/// Pairs the frame with sample s (offset s.t_s - exposure_s).
void use_sample(FramePairing& out, const ImuSample& s, double exposure_s, TimingStatus status) noexcept {
  out.sample = s;
  out.offset_s = s.t_s - exposure_s;
  out.status = status;
}

/// oldest.t <= exposure <= newest.t: interpolates between the samples around the exposure, or
/// takes the nearest within max_offset_s across a gap.
void pair_between_samples(const ImuBuffer& buffer, double exposure_s, FramePairing& out) noexcept {
  const TimingParams& params = buffer.params();
  // the last sample at or before the exposure (newest first: frames are usually recent)
  const int newest = buffer.size() - 1;
  int i = newest;
  while (i > 0 && buffer.at(i).t_s > exposure_s) --i;
  const ImuSample& a = buffer.at(i);
  if (a.t_s == exposure_s || i == newest) {
    use_sample(out, a, exposure_s, TimingStatus::kInterpolated);
    out.sample.t_s = exposure_s;
    out.offset_s = 0;
    return;
  }
  const ImuSample& b = buffer.at(i + 1);
  if (b.t_s - a.t_s <= params.max_gap_s) {
    use_sample(out, interpolate_imu(a, b, exposure_s), exposure_s, TimingStatus::kInterpolated);
    out.offset_s = 0;
    return;
  }
  const ImuSample& nearest = (exposure_s - a.t_s <= b.t_s - exposure_s) ? a : b;
  if (std::abs(nearest.t_s - exposure_s) <= params.max_offset_s) {
    use_sample(out, nearest, exposure_s, TimingStatus::kNearest);
    return;
  }
  out.status = TimingStatus::kGap;
}

/// Pairs an exposure with the samples of a non-empty buffer: the nearest end within
/// max_offset_s when outside their span, else between them.
void pair_with_samples(const ImuBuffer& buffer, double exposure_s, FramePairing& out) noexcept {
  const double max_offset_s = buffer.params().max_offset_s;
  const ImuSample& oldest = buffer.at(0);
  const ImuSample& newest = buffer.at(buffer.size() - 1);
  if (exposure_s > newest.t_s) {
    if (exposure_s - newest.t_s <= max_offset_s) {
      use_sample(out, newest, exposure_s, TimingStatus::kNearest);
    } else {
      out.status = TimingStatus::kTooNew;
    }
  } else if (exposure_s < oldest.t_s) {
    if (oldest.t_s - exposure_s <= max_offset_s) {
      use_sample(out, oldest, exposure_s, TimingStatus::kNearest);
    } else {
      out.status = TimingStatus::kTooOld;
    }
  } else {
    pair_between_samples(buffer, exposure_s, out);
  }
}

}  // namespace

FramePairing ImuBuffer::peek(double exposure_s, double arrival_s) const noexcept {
  FramePairing out;
  out.latency_s = std::numeric_limits<double>::quiet_NaN();
  out.status = check_frame_times(exposure_s, arrival_s, params_.max_latency_s, out.latency_s);
  if (out.status != TimingStatus::kOk) return out;
  if (has_paired_ && !(exposure_s > last_exposure_s_)) {
    out.status = TimingStatus::kOutOfOrder;
  } else if (size_ == 0) {
    out.status = TimingStatus::kNoSamples;
  } else {
    pair_with_samples(*this, exposure_s, out);
  }
  return out;
}

}  // namespace uavtrack

namespace uavtrack {

FramePairing ImuBuffer::pair(double exposure_s, double arrival_s) noexcept {
  const FramePairing out = peek(exposure_s, arrival_s);
  if (out.ok()) {
    has_paired_ = true;
    last_exposure_s_ = exposure_s;
  }
  return out;
}

}  // namespace uavtrack
