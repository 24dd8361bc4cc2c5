// The per-step functions must never touch the heap (STYLE: Pinocchio-style workspaces; every
// bounded Eigen type in types.hpp has inline storage). This binary replaces the global
// operator new/delete with counting versions and runs the whole vision chain on realistic
// data many times; the counts must not change. It has its own main and returns non-zero on
// failure.
//
// Eigen does not allocate through operator new: its dynamic matrices call std::malloc /
// std::realloc directly. So a regression that turned Points2 into an unbounded MatrixX2d
// would slip past an operator-new counter. Where the linker supports it (GNU ld, gold, lld),
// CMake links this test with --wrap=malloc,... and defines UAVTRACK_TEST_COUNT_MALLOC: every
// malloc-family call from this test and from the statically linked uavtrack library then goes
// through the counting __wrap_* functions below (names imposed by the linker's --wrap).

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <new>

#include <Eigen/Core>

#include "uavtrack/uavtrack.hpp"

namespace {
std::atomic<long> g_new_calls{0};
std::atomic<long> g_malloc_calls{0};

void* counted_new(std::size_t size) {
  g_new_calls.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}

void* counted_new_aligned(std::size_t size, std::align_val_t align) {
  g_new_calls.fetch_add(1, std::memory_order_relaxed);
  const std::size_t a = static_cast<std::size_t>(align);
  const std::size_t rounded = ((size == 0 ? 1 : size) + a - 1) / a * a;
  if (void* p = std::aligned_alloc(a, rounded)) return p;
  throw std::bad_alloc();
}
}  // namespace

// Replaceable global allocation functions ([new.delete]): all of them, so that nothing
// bypasses the counter.
void* operator new(std::size_t size) { return counted_new(size); }
void* operator new[](std::size_t size) { return counted_new(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  try { return counted_new(size); } catch (...) { return nullptr; }
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  try { return counted_new(size); } catch (...) { return nullptr; }
}
void* operator new(std::size_t size, std::align_val_t align) {
  return counted_new_aligned(size, align);
}
void* operator new[](std::size_t size, std::align_val_t align) {
  return counted_new_aligned(size, align);
}
void* operator new(std::size_t size, std::align_val_t align, const std::nothrow_t&) noexcept {
  try { return counted_new_aligned(size, align); } catch (...) { return nullptr; }
}
void* operator new[](std::size_t size, std::align_val_t align, const std::nothrow_t&) noexcept {
  try { return counted_new_aligned(size, align); } catch (...) { return nullptr; }
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }

#ifdef UAVTRACK_TEST_COUNT_MALLOC
extern "C" {
void* __real_malloc(std::size_t size);
void* __real_calloc(std::size_t n, std::size_t size);
void* __real_realloc(void* p, std::size_t size);
void* __real_aligned_alloc(std::size_t align, std::size_t size);
int __real_posix_memalign(void** p, std::size_t align, std::size_t size);

void* __wrap_malloc(std::size_t size) {
  g_malloc_calls.fetch_add(1, std::memory_order_relaxed);
  return __real_malloc(size);
}
void* __wrap_calloc(std::size_t n, std::size_t size) {
  g_malloc_calls.fetch_add(1, std::memory_order_relaxed);
  return __real_calloc(n, size);
}
void* __wrap_realloc(void* p, std::size_t size) {
  g_malloc_calls.fetch_add(1, std::memory_order_relaxed);
  return __real_realloc(p, size);
}
void* __wrap_aligned_alloc(std::size_t align, std::size_t size) {
  g_malloc_calls.fetch_add(1, std::memory_order_relaxed);
  return __real_aligned_alloc(align, size);
}
int __wrap_posix_memalign(void** p, std::size_t align, std::size_t size) {
  g_malloc_calls.fetch_add(1, std::memory_order_relaxed);
  return __real_posix_memalign(p, align, size);
}
}
#endif

namespace {

using namespace uavtrack;

int g_failures = 0;

void check(bool ok, const char* what) {
  if (!ok) {
    ++g_failures;
    std::printf("FAILED: %s\n", what);
  }
}

struct Counts {
  long news;
  long mallocs;
};
Counts counts() {
  return {g_new_calls.load(std::memory_order_relaxed),
          g_malloc_calls.load(std::memory_order_relaxed)};
}

// Where the result of an allocation escapes, so that the compiler cannot elide it.
void* volatile g_sink = nullptr;

// The counters must see an allocation when there is one: otherwise the main test could pass
// vacuously.
void positive_controls() {
  Counts before = counts();
  g_sink = ::operator new(64);
  ::operator delete(g_sink);
  int* array = new int[32];
  g_sink = array;
  delete[] array;
  check(counts().news >= before.news + 2, "operator new counter sees new and new[]");
#ifdef UAVTRACK_TEST_COUNT_MALLOC
  before = counts();
  {
    Eigen::MatrixXd heap(24, 24);  // Eigen's dynamic storage: std::malloc, not operator new
    heap.setConstant(1.0);
    g_sink = heap.data();
  }
  check(counts().mallocs > before.mallocs, "malloc counter sees Eigen's dynamic allocation");
#endif
}

// Realistic data: the paper's irregular target translating on the ground, seen by a UAV
// that hovers 2-3 m above it while it rocks, turns and drifts, with the field of view
// enforced. Everything is inline storage built before the counting starts.
struct Workspace {
  Camera camera;
  MetrologyParams metrology_params;
  VelocityEstimatorParams velocity_params;
  Points3 target0;
  Points3 target_velocity;
  Points3 target;
  CameraPose pose;
  ImageMeasurement image;
  Points2 px, px_rate, v_px, v_px_b, v_px_rate;
  Metrology metrology;
  VelocityEstimate velocity, velocity_from_image;
  // The flight-software step: outer loop (metrology + estimator + position loop) and the
  // attitude loop, then one RK4 plant step.
  ControllerParams controller;
  ControllerParams controller_in_view;  // the visibility-aware outer loop (keep_in_view)
  SupervisorParams supervisor_params;
  SupervisorState supervisor;
  SupervisorReport report;
  VelocityEstimate ground;
  VisionInput vision;
  OuterLoopResult outer, outer_in_view, outer_supervised;
  TorqueCommand torque;
  VehicleParams vehicle;
  DisturbanceParams disturbance;
  RigidBodyState plant;
};

constexpr Scalar kTargetVx = 0.4, kTargetVy = -0.15;

void set_instant(Workspace& w, int k) {
  const Scalar t = Scalar(0.01) * k;
  for (Eigen::Index i = 0; i < w.target0.rows(); ++i) {
    w.target(i, 0) = w.target0(i, 0) + kTargetVx * t;
    w.target(i, 1) = w.target0(i, 1) + kTargetVy * t;
    w.target(i, 2) = 0;
  }
  w.pose.position_I = Vec3(kTargetVx * t + 0.3 * std::sin(0.5 * t),
                           kTargetVy * t - 0.2 * std::cos(0.3 * t), -2.5 - 0.5 * std::sin(0.2 * t));
  w.pose.velocity_I = Vec3(kTargetVx + 0.15 * std::cos(0.5 * t), kTargetVy + 0.06 * std::sin(0.3 * t),
                           -0.1 * std::cos(0.2 * t));
  w.pose.rpy = Vec3(0.1 * std::sin(1.3 * t), -0.08 * std::cos(0.9 * t), 0.2 + 0.3 * std::sin(0.1 * t));
  w.pose.omega_B = Vec3(0.2 * std::cos(1.1 * t), 0.15 * std::sin(0.7 * t), 0.05);
}

// One camera step of the vision chain; returns whether everything succeeded and matched the
// truth (so the loop cannot pass vacuously on early error returns).
bool step(Workspace& w) {
  bool ok = observe(w.camera, w.pose, w.target, w.target_velocity, w.image) == Status::kOk;
  ok = ok && w.image.visible_count == w.target.rows();
  ok = ok && gather_visible(w.image, w.px, w.px_rate) == w.target.rows();
  ok = ok && reproject_features(w.camera, w.px, w.pose.rpy.x(), w.pose.rpy.y(), w.v_px) ==
                 Status::kOk;
  ok = ok && virtual_feature_velocities(w.camera, w.px, w.px_rate, w.pose.rpy, w.pose.omega_B,
                                        w.v_px_b, w.v_px_rate) == Status::kOk;
  const Scalar h = -w.pose.position_I.z();
  ok = ok && measure(w.camera, w.metrology_params, w.px, w.pose.rpy, h, w.metrology) ==
                 Status::kOk;
  Vec3 rpy_rate = Vec3::Zero();
  ok = ok && euler_rates(w.pose.rpy, w.pose.omega_B, rpy_rate) == Status::kOk;
  ok = ok && estimate_relative_velocity(w.camera, w.velocity_params, w.v_px_b, w.v_px_rate, h,
                                        w.pose.rpy.z(), rpy_rate.z(), w.velocity) == Status::kOk;
  ok = ok && estimate_relative_velocity_from_image(w.camera, w.velocity_params, w.px, w.px_rate,
                                                   w.pose.rpy, w.pose.omega_B, h,
                                                   w.velocity_from_image) == Status::kOk;
  w.vision.features_px = w.px;
  w.vision.flow_px = w.px_rate;
  w.vision.rpy = w.pose.rpy;
  w.vision.omega_B = w.pose.omega_B;
  w.vision.height_m = h;
  ok = ok && outer_loop_step(w.controller, w.vision, w.outer) == Status::kOk;
  ok = ok && outer_loop_step(w.controller_in_view, w.vision, w.outer_in_view) == Status::kOk;
  // Ground features: the target's corners stand in for static ground points here (they move
  // with the target, so the velocity is the relative one); what is counted is the allocation.
  w.vision.ground_px = w.px;
  w.vision.ground_flow_px = w.px_rate;
  ok = ok && ground_velocity(w.controller, w.vision, w.ground) == Status::kOk;
  ok = ok && supervised_outer_step(w.controller_in_view, w.supervisor_params, w.vision, Scalar(0.01), w.supervisor,
                                   w.outer_supervised, w.report) == Status::kOk;
  ok = ok && attitude_step(w.controller, w.pose.rpy, w.pose.omega_B, w.outer.command, w.torque) ==
                 Status::kOk;
  ok = ok && w.outer.command.thrust_N > 0 && w.torque.torque_Nm.allFinite();
  w.plant = RigidBodyState{w.pose.position_I, w.pose.velocity_I, w.pose.rpy, w.pose.omega_B};
  ok = ok && rk4_step(w.vehicle, w.disturbance, Scalar(0), Scalar(1e-3), w.outer.command.thrust_N,
                      w.torque.torque_Nm, w.plant) == Status::kOk;
  if (!ok) return false;
  // Physics: UAV minus target centroid, UAV minus target velocity (noise free: exact).
  const Vec3 centroid = w.target.colwise().mean().transpose();
  const Vec3 true_dv = w.pose.velocity_I - Vec3(kTargetVx, kTargetVy, 0);
  return (w.metrology.delta_xi_I.head<2>() - (w.pose.position_I - centroid).head<2>()).norm() <
             1e-9 &&
         (w.velocity.delta_v_I - true_dv).norm() < 1e-9 &&
         (w.velocity_from_image.delta_v_I - true_dv).norm() < 1e-9 &&
         (w.outer.velocity.delta_v_I - true_dv).norm() < 1e-9 &&
         (w.outer.metrology.delta_xi_I - w.metrology.delta_xi_I).norm() < 1e-12 &&
         (w.v_px - w.v_px_b).cwiseAbs().maxCoeff() < 1e-9;
}

}  // namespace

int main() {
  positive_controls();

  Workspace w;
  w.camera.enforce_fov = true;  // a realistic preset
  w.controller.camera = w.camera;
  w.controller_in_view = w.controller;
  w.controller_in_view.view.keep_in_view = true;
  w.controller_in_view.view.margin_px = 60;  // wide enough to make the bisection run
  w.target0.resize(6, 3);
  w.target0 << 0.25, -0.05, 0, 0.10, 0.20, 0, -0.20, 0.15, 0, -0.25, -0.10, 0, -0.10, -0.20, 0,
      0.15, -0.15, 0;
  w.target = w.target0;
  w.target_velocity.resize(6, 3);
  for (Eigen::Index i = 0; i < 6; ++i) w.target_velocity.row(i) << kTargetVx, kTargetVy, 0;

  set_instant(w, 0);
  check(step(w), "warm-up step succeeds");  // any one-time initialisation happens here

  constexpr int kSteps = 2000;  // 20 s of camera frames at 100 Hz
  int good = 0;
  const Counts before = counts();
  for (int k = 1; k <= kSteps; ++k) {
    set_instant(w, k);
    if (step(w)) ++good;
  }
  const Counts after = counts();

  check(good == kSteps, "every step returned kOk and matched the truth");
  check(after.news == before.news, "no operator new in the loop");
  check(after.mallocs == before.mallocs, "no malloc in the loop");
  std::printf("%d/%d steps ok; operator new calls in loop: %ld; malloc calls in loop: %ld%s\n",
              good, kSteps, after.news - before.news, after.mallocs - before.mallocs,
#ifdef UAVTRACK_TEST_COUNT_MALLOC
              ""
#else
              " (malloc not counted on this platform)"
#endif
  );
  if (g_failures != 0) {
    std::printf("%d check(s) failed\n", g_failures);
    return 1;
  }
  std::printf("no allocation: passed\n");
  return 0;
}
