#include "uavtrack/batch.hpp"

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <system_error>
#include <thread>

namespace uavtrack {

int hardware_threads() noexcept {
  const unsigned n = std::thread::hardware_concurrency();
  return n == 0 ? 1 : static_cast<int>(n);
}

void simulate_batch(const std::vector<SimulationParams>& runs, std::vector<Trajectory>& out,
                    int threads, const OutputSet& outputs, const std::atomic<bool>* cancel) {
  out.clear();
  out.resize(runs.size());
  if (runs.empty()) return;
  const int workers = std::max(1, std::min<int>(threads <= 0 ? hardware_threads() : threads,
                                                static_cast<int>(runs.size())));
  std::atomic<std::size_t> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto work = [&] {
    for (std::size_t i = next.fetch_add(1); i < runs.size(); i = next.fetch_add(1)) {
      if (cancel != nullptr && cancel->load(std::memory_order_relaxed)) {
        out[i].status = Status::kCancelled;
        continue;
      }
      try {
        simulate(runs[i], out[i], outputs, cancel);
      } catch (...) {
        const std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        next.store(runs.size());  // stop handing out work
      }
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(static_cast<std::size_t>(workers - 1));
  try {
    for (int w = 1; w < workers; ++w) pool.emplace_back(work);
  } catch (const std::system_error&) {
    // Fewer threads than asked for: the ones started (and this one) do all the work.
  }
  work();  // the calling thread works too
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace uavtrack
