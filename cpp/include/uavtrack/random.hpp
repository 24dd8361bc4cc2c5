#pragma once
// A small, portable, seedable random number generator for sensor noise.
//
// xoshiro256** seeded through splitmix64 from (seed, stream): the same (seed, stream) gives
// the same sequence on every platform and compiler (unlike std::normal_distribution), and
// distinct streams (e.g. run indices of a batch) give independent sequences.

#include <cstdint>

namespace uavtrack {

/// One generator: not thread-safe; give each thread (or each simulated sensor) its own.
class Rng {
 public:
  explicit Rng(std::uint64_t seed = 0, std::uint64_t stream = 0) noexcept;

  /// Next raw 64-bit value.
  std::uint64_t next() noexcept;
  /// Uniform in [0, 1).
  double uniform() noexcept;
  /// Standard normal (Box-Muller, both values used).
  double normal() noexcept;

 private:
  std::uint64_t s_[4];
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace uavtrack
