#pragma once
// Scalar type, fixed-size and bounded Eigen types, physical constants.
//
// Every type here has its storage inline: a bounded matrix (Dynamic rows with a
// compile-time maximum) never touches the heap, so the per-step functions that use
// them are allocation-free.
//
// UAVTRACK_MAX_FEATURES (CMake cache variable of the same name, default 16) fixes the row
// capacity of Points2, Points3 and Mask. It is a PUBLIC compile definition of the CMake
// target uavtrack::uavtrack, so the library and every program that links it agree on the
// layout: do not define it yourself. Resizing one of these types beyond kMaxFeatures rows is a
// programming error (an Eigen assertion in debug builds, undefined behaviour otherwise): check
// the count from your feature detector before filling them.
//
// UAVTRACK_SCALAR_FLOAT (not a build option yet) would switch Scalar to float.

#include <Eigen/Core>
#include <Eigen/Geometry>

#ifndef UAVTRACK_MAX_FEATURES
#define UAVTRACK_MAX_FEATURES 16
#endif

namespace uavtrack {

#ifdef UAVTRACK_SCALAR_FLOAT
using Scalar = float;
#else
using Scalar = double;
#endif

/// Compile-time maximum number of image features handled per step.
inline constexpr int kMaxFeatures = UAVTRACK_MAX_FEATURES;
static_assert(kMaxFeatures >= 3, "UAVTRACK_MAX_FEATURES must be at least 3");

/// Standard gravity, m/s^2 (docs/model.md §1).
inline constexpr Scalar kGravity = Scalar(9.81);

// Fixed-size vectors and matrices (column vectors; frames and units are given where used).
using Vec2 = Eigen::Matrix<Scalar, 2, 1>;
using Vec3 = Eigen::Matrix<Scalar, 3, 1>;
using Vec4 = Eigen::Matrix<Scalar, 4, 1>;
using Mat2 = Eigen::Matrix<Scalar, 2, 2>;
using Mat3 = Eigen::Matrix<Scalar, 3, 3>;
using Mat23 = Eigen::Matrix<Scalar, 2, 3>;

/// N x 2 image coordinates or image velocities (pixels, pixels/s), N <= kMaxFeatures.
using Points2 = Eigen::Matrix<Scalar, Eigen::Dynamic, 2, Eigen::RowMajor, kMaxFeatures, 2>;
/// N x 3 points (metres) or point velocities (m/s), N <= kMaxFeatures.
using Points3 = Eigen::Matrix<Scalar, Eigen::Dynamic, 3, Eigen::RowMajor, kMaxFeatures, 3>;
/// N flags, one per feature.
using Mask = Eigen::Matrix<bool, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxFeatures, 1>;

}  // namespace uavtrack
