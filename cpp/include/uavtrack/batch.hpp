#pragma once
// Independent simulations run in parallel on a pool of threads.
//
// Each run is a SimulationParams with its own noise stream (SimulationParams::stream, e.g. the
// run index), so results do not depend on the number of threads or on how the runs are split.

#include <atomic>
#include <cstddef>
#include <vector>

#include "uavtrack/simulation.hpp"

namespace uavtrack {

/// Number of hardware threads (at least 1).
int hardware_threads() noexcept;

/// Runs every simulation of `runs` (validated beforehand by the caller) on `threads` worker
/// threads (<= 0: hardware_threads()), writing out[i] for runs[i]. Threads take runs one at a
/// time from a shared counter; the calling thread is one of the workers, and if the system
/// refuses to start more threads the ones that started do all the work. Rethrows the first
/// exception of a run (only std::bad_alloc is possible). `outputs` selects what every run
/// records; when `cancel` is set, the runs in progress end with kCancelled and the rest are
/// not started (their status is kCancelled too).
void simulate_batch(const std::vector<SimulationParams>& runs, std::vector<Trajectory>& out,
                    int threads, const OutputSet& outputs = all_outputs(),
                    const std::atomic<bool>* cancel = nullptr);

}  // namespace uavtrack
