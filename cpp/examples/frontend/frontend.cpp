// frontend.cpp: a marker-free camera front end for flight software, feeding outer_loop_step().
//
// The C++ counterpart of the Python front end (uavtrack.vision.FrontEnd, docs/vision.md):
//   detect   threshold the frame at a few levels (Otsu's and levels between the median and the
//            brightest grey), take the outer contours (cv::findContours), keep convex blobs
//            whose polygon (cv::approxPolyDP) has the expected corner count and whose edges all
//            have contrast; the rows start at the first corner counter-clockwise from +u;
//   refine   locate each edge to sub-pixel accuracy from the grey levels across it (gradient
//            centroid of profiles sampled every 0.5 px), fit a line per edge, and take the
//            corners as intersections of adjacent lines;
//   track    pyramidal Lucas-Kanade (cv::calcOpticalFlowPyrLK) carries the corners to the next
//            frame, its status is checked (points that fail or leave the image), and the corners
//            are refined again there; their optic flow is the displacement over the frame interval.
// The measured corners and flow become a uavtrack::VisionInput for uavtrack::outer_loop_step().
//
// Pixels are uavtrack's (u, n): pixel (row, col) is centred on (u, n) = (col + 0.5, row + 0.5);
// OpenCV puts pixel centres on integers, so u = x_cv + 0.5, n = y_cv + 0.5.
//
// Usage
//   uavtrack_frontend [--write-frames PREFIX]
//       synthesises two frames of the paper's rectangle at a known pose (textured ground, the
//       target drawn through uavtrack's own projection, anti-aliased, sensor noise), runs the
//       front end and the outer loop, and checks the corner error against the projection
//       (exit 0 when the RMS is below 0.5 px and the outer loop's error state is within 2 cm of
//       the truth). With --write-frames, also writes PREFIX0.pgm and PREFIX1.pgm.
//   uavtrack_frontend FRAME0.pgm [FRAME1.pgm [--dt S]]
//       runs the front end on grey frames from files (any camera), prints the corners (and, with
//       two frames, their flow); exit 0 when a target is found in every frame, 1 when not,
//       2 when a file cannot be read.
// Frames here are allocated by OpenCV; the controller step itself stays allocation-free.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "uavtrack/uavtrack.hpp"

namespace {

namespace ut = uavtrack;
using Corners = std::vector<cv::Point2d>;  // OpenCV pixels (centres on integers)

// ---------------------------------------------------------------------------
// The front end.
// ---------------------------------------------------------------------------
struct FrontEndOptions {
  int expected_corners = 4;       ///< corners of the target polygon
  double min_detect_step = 40;    ///< least grey-level step across every edge of a detection
  double min_track_step = 15;     ///< least step for an edge profile to count while tracking
  double search_px = 3;           ///< how far across a predicted edge to look (px)
  int samples = 12;               ///< profiles per edge
  double max_shift_px = 3;        ///< a refined corner may move this far from its prediction (px)
  double min_area_px = 12;        ///< smallest blob (px^2)
  double min_solidity = 0.9;      ///< area / convex hull area
  int lk_window_px = 11;          ///< Lucas-Kanade window (px)
  int lk_levels = 1;              ///< Lucas-Kanade pyramid levels above the image
};

struct EdgeLine {
  cv::Point2d point, direction;  // a point on the fitted line and its direction
  double step = 0;               // mean grey-level step across the edge (inside minus outside)
  int samples = 0;               // profiles used
};

double signed_area(const Corners& c) {
  double a = 0;
  for (size_t k = 0; k < c.size(); ++k) {
    const cv::Point2d& p = c[k];
    const cv::Point2d& q = c[(k + 1) % c.size()];
    a += p.x * q.y - q.x * p.y;
  }
  return 0.5 * a;
}

double bilinear(const cv::Mat& img, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x));
  const int y0 = static_cast<int>(std::floor(y));
  const double fx = x - x0, fy = y - y0;
  const auto at = [&](int yy, int xx) { return static_cast<double>(img.at<unsigned char>(yy, xx)); };
  return (1 - fy) * ((1 - fx) * at(y0, x0) + fx * at(y0, x0 + 1)) +
         fy * ((1 - fx) * at(y0 + 1, x0) + fx * at(y0 + 1, x0 + 1));
}

class FrontEnd {
 public:
  explicit FrontEnd(const FrontEndOptions& options) : opt_(options) {}

  /// Finds the target; corners in canonical order. False when there is none.
  bool detect(const cv::Mat& gray, Corners& corners) const {
    double best_score = -1;
    cv::Mat hist;
    const int channels[] = {0};
    const int bins[] = {256};
    const float range[] = {0, 256};
    const float* ranges[] = {range};
    cv::calcHist(&gray, 1, channels, cv::Mat(), hist, 1, bins, ranges);
    double cum = 0, median = 0, top = 255;
    bool have_median = false;
    for (int v = 0; v < 256; ++v) {
      cum += hist.at<float>(v) / static_cast<double>(gray.total());
      if (!have_median && cum >= 0.5) { median = v; have_median = true; }
      if (cum >= 0.999) { top = v; break; }
    }
    cv::Mat bw;
    const double otsu = cv::threshold(gray, bw, 0, 255, cv::THRESH_BINARY | cv::THRESH_OTSU);
    const std::array<double, 4> levels = {otsu, median + 0.35 * (top - median), median + 0.55 * (top - median),
                                          median + 0.75 * (top - median)};
    for (const double level : levels) {
      cv::threshold(gray, bw, level, 255, cv::THRESH_BINARY);
      std::vector<std::vector<cv::Point>> contours;
      cv::findContours(bw, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
      for (const auto& contour : contours) {
        Corners poly;
        if (!polygon(contour, gray.cols, gray.rows, poly)) continue;
        for (int pass = 0; pass < 2; ++pass) {
          if (!refine(gray, poly, opt_.min_track_step, nullptr)) { poly.clear(); break; }
        }
        if (poly.empty()) continue;
        double score = 1e9;
        std::vector<EdgeLine> lines;
        if (!refine(gray, poly, opt_.min_track_step, &lines)) continue;
        for (const EdgeLine& l : lines) score = std::min(score, l.step);
        if (score >= opt_.min_detect_step && score > best_score) {
          best_score = score;
          corners = poly;
        }
      }
    }
    if (best_score < 0) return false;
    canonical(corners);
    return true;
  }

  /// Sub-pixel corners from the edges of the polygon `corners` (positive signed area),
  /// in place. False (corners untouched) when an edge or a corner cannot be measured.
  bool refine(const cv::Mat& gray, Corners& corners, double min_step, std::vector<EdgeLine>* out) const {
    const size_t n = corners.size();
    std::vector<EdgeLine> lines(n);
    const int J = static_cast<int>(std::lround(2 * opt_.search_px / 0.5)) + 1;
    std::vector<double> prof(static_cast<size_t>(J));
    for (size_t k = 0; k < n; ++k) {
      const cv::Point2d p = corners[k], q = corners[(k + 1) % n];
      const double L = std::hypot(q.x - p.x, q.y - p.y);
      if (L < 2) return false;
      const cv::Point2d d = (q - p) / L;
      const cv::Point2d normal(d.y, -d.x);  // outward for a positive signed area
      const double margin = std::min(1.5, 0.25 * L);
      std::vector<double> s_ok, e_ok, step_ok;
      for (int i = 0; i < opt_.samples; ++i) {
        const double s = margin + (i + 0.5) / opt_.samples * (L - 2 * margin);
        const cv::Point2d base = p + s * d;
        bool inside = true;
        for (int j = 0; j < J && inside; ++j) {
          const cv::Point2d x = base + (-opt_.search_px + 0.5 * j) * normal;
          inside = x.x >= 0 && x.y >= 0 && x.x <= gray.cols - 1.001 && x.y <= gray.rows - 1.001;
          if (inside) prof[static_cast<size_t>(j)] = bilinear(gray, x.x, x.y);
        }
        if (!inside) continue;
        const int q4 = std::max(1, J / 4);
        double in_sum = 0, out_sum = 0;
        for (int j = 0; j < q4; ++j) {
          in_sum += prof[static_cast<size_t>(j)];
          out_sum += prof[static_cast<size_t>(J - 1 - j)];
        }
        const double step = (in_sum - out_sum) / q4;
        if (step < min_step) continue;
        // gradient centroid within 3 samples of the peak
        int peak = 0;
        double gmax = -1e9;
        for (int j = 0; j + 1 < J; ++j) {
          const double g = prof[static_cast<size_t>(j)] - prof[static_cast<size_t>(j + 1)];
          if (g > gmax) { gmax = g; peak = j; }
        }
        if (peak == 0 || peak >= J - 2) continue;
        double gsum = 0, gmom = 0;
        for (int j = std::max(0, peak - 3); j <= std::min(J - 2, peak + 3); ++j) {
          const double g = prof[static_cast<size_t>(j)] - prof[static_cast<size_t>(j + 1)];
          if (g <= 0) continue;
          gsum += g;
          gmom += g * (-opt_.search_px + 0.5 * j + 0.25);
        }
        if (gsum <= 0) continue;
        s_ok.push_back(s);
        e_ok.push_back(gmom / gsum);
        step_ok.push_back(step);
      }
      // line e = alpha + beta s, then once more without the points beyond 2.5 sigma (>= 0.5 px)
      double alpha = 0, beta = 0;
      std::vector<bool> keep(s_ok.size(), true);
      for (int pass = 0; pass < 2; ++pass) {
        double sw = 0, ms = 0, me = 0;
        for (size_t i = 0; i < s_ok.size(); ++i) {
          if (!keep[i]) continue;
          sw += 1;
          ms += s_ok[i];
          me += e_ok[i];
        }
        if (sw < std::max(3, opt_.samples / 2)) return false;
        ms /= sw;
        me /= sw;
        double sxx = 0, sxe = 0;
        for (size_t i = 0; i < s_ok.size(); ++i) {
          if (!keep[i]) continue;
          sxx += (s_ok[i] - ms) * (s_ok[i] - ms);
          sxe += (s_ok[i] - ms) * (e_ok[i] - me);
        }
        beta = sxx > 1e-12 ? sxe / sxx : 0;
        alpha = me - beta * ms;
        if (pass == 1) break;
        double var = 0;
        for (size_t i = 0; i < s_ok.size(); ++i) {
          const double r = e_ok[i] - alpha - beta * s_ok[i];
          var += r * r;
        }
        const double limit = std::max(0.5, 2.5 * std::sqrt(var / sw));
        for (size_t i = 0; i < s_ok.size(); ++i) keep[i] = std::abs(e_ok[i] - alpha - beta * s_ok[i]) <= limit;
      }
      EdgeLine& line = lines[k];
      line.point = p + alpha * normal;
      line.direction = d + beta * normal;
      for (size_t i = 0; i < s_ok.size(); ++i) {
        if (!keep[i]) continue;
        line.step += step_ok[i];
        ++line.samples;
      }
      line.step /= std::max(1, line.samples);
    }
    Corners refined(n);
    for (size_t k = 0; k < n; ++k) {
      const EdgeLine& a = lines[(k + n - 1) % n];  // edge k-1 ends at corner k
      const EdgeLine& b = lines[k];
      const double cross = a.direction.x * b.direction.y - a.direction.y * b.direction.x;
      const double norms = std::hypot(a.direction.x, a.direction.y) * std::hypot(b.direction.x, b.direction.y);
      if (std::abs(cross) < 0.17 * norms) return false;  // lines less than ~10 degrees apart
      const cv::Point2d diff = b.point - a.point;
      const double t = (diff.x * b.direction.y - diff.y * b.direction.x) / cross;
      refined[k] = a.point + t * a.direction;
      if (std::hypot(refined[k].x - corners[k].x, refined[k].y - corners[k].y) > opt_.max_shift_px) return false;
      if (refined[k].x < 0 || refined[k].y < 0 || refined[k].x > gray.cols - 1 || refined[k].y > gray.rows - 1) {
        return false;
      }
    }
    corners = refined;
    if (out != nullptr) *out = lines;
    return true;
  }

  /// Carries `prev` (measured in `prev_frame`) to `frame` with pyramidal LK and refines them
  /// there. False when LK loses a corner or the refinement fails.
  bool track(const cv::Mat& prev_frame, const cv::Mat& frame, const Corners& prev, Corners& next) const {
    std::vector<cv::Point2f> p0, p1;
    for (const cv::Point2d& c : prev) p0.emplace_back(static_cast<float>(c.x), static_cast<float>(c.y));
    std::vector<unsigned char> status;
    std::vector<float> err;
    cv::calcOpticalFlowPyrLK(prev_frame, frame, p0, p1, status, err, cv::Size(opt_.lk_window_px, opt_.lk_window_px),
                             opt_.lk_levels,
                             cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 20, 0.01));
    next.clear();
    for (size_t k = 0; k < p1.size(); ++k) {
      // the tracker's status is checked: a corner it lost, or one that left the image, is lost
      if (status[k] == 0 || p1[k].x < 0 || p1[k].y < 0 || p1[k].x > frame.cols - 1 || p1[k].y > frame.rows - 1) {
        return false;
      }
      next.emplace_back(p1[k].x, p1[k].y);
    }
    return refine(frame, next, opt_.min_track_step, nullptr);
  }

 private:
  bool polygon(const std::vector<cv::Point>& contour, int width, int height, Corners& out) const {
    const double area = cv::contourArea(contour);
    if (area < opt_.min_area_px) return false;
    const cv::Rect box = cv::boundingRect(contour);
    if (box.x <= 0 || box.y <= 0 || box.x + box.width >= width || box.y + box.height >= height) return false;
    std::vector<cv::Point> hull;
    cv::convexHull(contour, hull);
    const double hull_area = cv::contourArea(hull);
    if (hull_area <= 0 || area / hull_area < opt_.min_solidity) return false;
    if (static_cast<int>(hull.size()) < opt_.expected_corners) return false;
    std::vector<cv::Point> poly = hull;
    double lo = 0, hi = 0.5 * cv::arcLength(hull, true);
    for (int i = 0; i < 16 && static_cast<int>(poly.size()) != opt_.expected_corners; ++i) {
      const double eps = 0.5 * (lo + hi);
      cv::approxPolyDP(hull, poly, eps, true);
      if (static_cast<int>(poly.size()) > opt_.expected_corners) lo = eps; else hi = eps;
    }
    if (static_cast<int>(poly.size()) != opt_.expected_corners) return false;
    cv::Point2d centre(0, 0);
    for (const cv::Point& p : poly) centre += cv::Point2d(p.x, p.y);
    centre /= static_cast<double>(poly.size());
    out.clear();
    for (const cv::Point& p : poly) {
      // contour pixels lie inside the blob's edge: start half a pixel further out
      const cv::Point2d r = cv::Point2d(p.x, p.y) - centre;
      out.push_back(cv::Point2d(p.x, p.y) + 0.5 * r / std::max(1e-9, std::hypot(r.x, r.y)));
    }
    if (signed_area(out) < 0) std::reverse(out.begin(), out.end());
    return true;
  }

  static void canonical(Corners& c) {
    cv::Point2d centre(0, 0);
    for (const cv::Point2d& p : c) centre += p;
    centre /= static_cast<double>(c.size());
    size_t first = 0;
    double best = 1e9;
    for (size_t k = 0; k < c.size(); ++k) {
      double a = std::atan2(c[k].y - centre.y, c[k].x - centre.x);
      if (a < 0) a += 2 * CV_PI;
      if (a < best) { best = a; first = k; }
    }
    std::rotate(c.begin(), c.begin() + static_cast<std::ptrdiff_t>(first), c.end());
  }

  FrontEndOptions opt_;
};

// ---------------------------------------------------------------------------
// A synthetic camera (stands in for the driver): textured ground, the target through uavtrack's
// projection, anti-aliased by supersampling, sensor noise.
// ---------------------------------------------------------------------------
class SyntheticCamera {
 public:
  SyntheticCamera(const ut::Camera& camera, const ut::Points3& target) : camera_(camera), target_(target) {
    cv::RNG rng(7);
    ground_.create(kTile, kTile, CV_32F);
    cv::Mat fine(kTile, kTile, CV_32F), coarse(kTile, kTile, CV_32F);
    rng.fill(fine, cv::RNG::NORMAL, 0, 1);
    rng.fill(coarse, cv::RNG::NORMAL, 0, 1);
    cv::GaussianBlur(fine, fine, cv::Size(0, 0), 2.0);
    cv::GaussianBlur(coarse, coarse, cv::Size(0, 0), 8.0);
    cv::Scalar m1, s1, m2, s2;
    cv::meanStdDev(fine, m1, s1);
    cv::meanStdDev(coarse, m2, s2);
    ground_ = 90 + 16 * (fine - m1[0]) / s1[0] + 16 * (coarse - m2[0]) / s2[0];
  }

  /// One uint8 frame at `pose` (the ground tile centred under the origin, 1 cm per texel).
  cv::Mat render(const ut::CameraPose& pose, int seed) const {
    const int W = static_cast<int>(camera_.width_px), H = static_cast<int>(camera_.height_px);
    const ut::Mat3 R = ut::rotation_from_euler(pose.rpy);
    const double f = camera_.focal_px, h = -pose.position_I.z();
    // OpenCV pixel -> ray c = [(x + 0.5 - u0)/f, (y + 0.5 - n0)/f, 1] -> ground P = xi + (h/d_z) d
    cv::Matx33d Kinv(1 / f, 0, (0.5 - camera_.u0_px) / f, 0, 1 / f, (0.5 - camera_.n0_px) / f, 0, 0, 1);
    cv::Matx33d Rm;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) Rm(i, j) = R(i, j);
    const cv::Matx33d Ninv(1, 0, pose.position_I.x() / h, 0, 1, pose.position_I.y() / h, 0, 0, 1 / h);
    const cv::Matx33d tile(1 / kTexel_m, 0, kTile / 2.0, 0, 1 / kTexel_m, kTile / 2.0, 0, 0, 1);
    const cv::Matx33d M = tile * Ninv * Rm * Kinv;
    cv::Mat img;
    cv::warpPerspective(ground_, img, cv::Mat(M), cv::Size(W, H), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                        cv::BORDER_REFLECT);
    // the target: its corners through uavtrack::observe, filled at 8 x 8 sub-pixels
    ut::Points3 vel = ut::Points3::Zero(target_.rows(), 3);
    ut::ImageMeasurement m;
    if (ut::observe(camera_, pose, target_, vel, m) == ut::Status::kOk) {
      constexpr int kSub = 8;
      std::vector<cv::Point2d> sub;
      for (int k = 0; k < m.px.rows(); ++k) sub.emplace_back(m.px(k, 0) * kSub - 0.5, m.px(k, 1) * kSub - 0.5);
      sub = inset_for_fill(sub);
      std::vector<cv::Point> fixed;
      for (const cv::Point2d& p : sub) fixed.emplace_back(static_cast<int>(std::lround(p.x * 256)),
                                                          static_cast<int>(std::lround(p.y * 256)));
      cv::Mat canvas = cv::Mat::zeros(H * kSub, W * kSub, CV_8U), cover;
      cv::fillPoly(canvas, std::vector<std::vector<cv::Point>>{fixed}, cv::Scalar(255), cv::LINE_8, 8);
      cv::resize(canvas, cover, cv::Size(W, H), 0, 0, cv::INTER_AREA);
      cover.convertTo(cover, CV_32F, 1.0 / 255);
      img = img + cover.mul(200.0 - img);
    }
    cv::Mat noise(H, W, CV_32F);
    cv::RNG rng(static_cast<uint64_t>(1000 + seed));
    rng.fill(noise, cv::RNG::NORMAL, 0, 2.0);
    cv::Mat out;
    cv::Mat(img + noise).convertTo(out, CV_8U);  // rounds and saturates
    return out;
  }

 private:
  // fillPoly also sets the outline pixels: move each edge inward by 0.5 max(|cos|, |sin|) px
  static std::vector<cv::Point2d> inset_for_fill(const std::vector<cv::Point2d>& poly) {
    const size_t n = poly.size();
    const double sign = signed_area(poly) > 0 ? 1.0 : -1.0;
    std::vector<std::array<double, 4>> lines;
    for (size_t k = 0; k < n; ++k) {
      const cv::Point2d d0 = poly[(k + 1) % n] - poly[k];
      const double len = std::hypot(d0.x, d0.y);
      const cv::Point2d d = d0 / len;
      const double shift = 0.5 * std::max(std::abs(d.x), std::abs(d.y));
      lines.push_back({poly[k].x - sign * d.y * shift, poly[k].y + sign * d.x * shift, d.x, d.y});
    }
    std::vector<cv::Point2d> out;
    for (size_t k = 0; k < n; ++k) {
      const auto& b = lines[(k + n - 1) % n];
      const auto& a = lines[k];
      const double cross = b[2] * a[3] - b[3] * a[2];
      const double t = ((a[0] - b[0]) * a[3] - (a[1] - b[1]) * a[2]) / cross;
      out.emplace_back(b[0] + t * b[2], b[1] + t * b[3]);
    }
    return out;
  }

  static constexpr int kTile = 1024;
  static constexpr double kTexel_m = 0.01;
  ut::Camera camera_;
  ut::Points3 target_;
  cv::Mat ground_;
};

// Fills a VisionInput from corners (OpenCV pixels) and their flow.
void to_vision_input(const Corners& corners, const std::vector<cv::Point2d>& flow, ut::VisionInput& in) {
  const int n = static_cast<int>(corners.size());
  in.features_px.resize(n, 2);
  in.flow_px.resize(n, 2);
  for (int k = 0; k < n; ++k) {
    in.features_px(k, 0) = corners[static_cast<size_t>(k)].x + 0.5;  // OpenCV -> (u, n)
    in.features_px(k, 1) = corners[static_cast<size_t>(k)].y + 0.5;
    in.flow_px(k, 0) = flow[static_cast<size_t>(k)].x;
    in.flow_px(k, 1) = flow[static_cast<size_t>(k)].y;
  }
}

int run_files(int argc, char** argv) {
  double dt = 0.01;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--dt") == 0 && i + 1 < argc) {
      dt = std::atof(argv[++i]);
    } else {
      files.emplace_back(argv[i]);
    }
  }
  if (files.empty() || files.size() > 2 || !(dt > 0)) {
    std::printf("usage: uavtrack_frontend [--write-frames PREFIX] | FRAME0.pgm [FRAME1.pgm [--dt S]]\n");
    return 2;
  }
  std::vector<cv::Mat> frames;
  for (const std::string& f : files) {
    cv::Mat img = cv::imread(f, cv::IMREAD_GRAYSCALE);
    if (img.empty()) {
      std::printf("cannot read a grey image from %s\n", f.c_str());
      return 2;
    }
    frames.push_back(img);
  }
  FrontEndOptions opt;
  const FrontEnd fe(opt);
  Corners c0;
  if (!fe.detect(frames[0], c0)) {
    std::printf("%s: no target found\n", files[0].c_str());
    return 1;
  }
  std::printf("%s: %zu corners (u, n) px:", files[0].c_str(), c0.size());
  for (const cv::Point2d& c : c0) std::printf(" (%.3f, %.3f)", c.x + 0.5, c.y + 0.5);
  std::printf("\n");
  if (frames.size() == 2) {
    Corners c1;
    if (!fe.track(frames[0], frames[1], c0, c1)) {
      std::printf("%s: target lost by the tracker\n", files[1].c_str());
      return 1;
    }
    std::printf("%s: flow (px/s):", files[1].c_str());
    for (size_t k = 0; k < c1.size(); ++k) std::printf(" (%.2f, %.2f)", (c1[k].x - c0[k].x) / dt, (c1[k].y - c0[k].y) / dt);
    std::printf("\n");
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string write_prefix;
  if (argc == 3 && std::strcmp(argv[1], "--write-frames") == 0) {
    write_prefix = argv[2];
  } else if (argc > 1) {
    return run_files(argc, argv);
  }

  // The scene: the paper's rectangle, the camera at 2 m, tilted, drifting and turning.
  const ut::ControllerParams params{};
  const ut::Points3 target = ut::TargetParams{}.points_m;
  const ut::Points3 still = ut::Points3::Zero(target.rows(), 3);
  const double dt = 0.01;
  ut::CameraPose pose0;
  pose0.position_I = ut::Vec3(0.10, -0.05, -2.0);
  pose0.velocity_I = ut::Vec3(0.3, -0.2, 0.05);
  pose0.rpy = ut::Vec3(0.05, -0.08, 0.2);
  pose0.omega_B = ut::Vec3(0.1, -0.1, 0.2);
  ut::CameraPose pose1 = pose0;
  pose1.position_I += pose0.velocity_I * dt;
  const ut::Mat3 R1 = ut::rotation_from_euler(pose0.rpy) *
                      Eigen::AngleAxis<ut::Scalar>(pose0.omega_B.norm() * dt, pose0.omega_B.normalized()).toRotationMatrix();
  pose1.rpy = ut::euler_from_rotation(R1);

  const SyntheticCamera camera(params.camera, target);
  const cv::Mat frame0 = camera.render(pose0, 0), frame1 = camera.render(pose1, 1);
  if (!write_prefix.empty()) {
    cv::imwrite(write_prefix + "0.pgm", frame0);
    cv::imwrite(write_prefix + "1.pgm", frame1);
  }

  // The front end: detect in frame 0, track into frame 1, flow from the displacement.
  const FrontEnd fe{FrontEndOptions{}};
  Corners c0, c1;
  if (!fe.detect(frame0, c0)) {
    std::printf("FAILED: no target detected in the first frame\n");
    return 1;
  }
  if (!fe.track(frame0, frame1, c0, c1)) {
    std::printf("FAILED: the tracker lost the target\n");
    return 1;
  }
  std::vector<cv::Point2d> flow;
  for (size_t k = 0; k < c1.size(); ++k) flow.push_back((c1[k] - c0[k]) / dt);

  // Truth: uavtrack's projection of the target at frame 1 (rows matched by nearest corner).
  ut::ImageMeasurement truth;
  if (ut::observe(params.camera, pose1, target, still, truth) != ut::Status::kOk) return 1;
  double sq = 0, flow_sq = 0;
  for (size_t k = 0; k < c1.size(); ++k) {
    int best = 0;
    double best_d = 1e9;
    for (int j = 0; j < truth.px.rows(); ++j) {
      const double d = std::hypot(c1[k].x + 0.5 - truth.px(j, 0), c1[k].y + 0.5 - truth.px(j, 1));
      if (d < best_d) { best_d = d; best = j; }
    }
    sq += best_d * best_d;
    flow_sq += std::pow(flow[k].x - truth.px_rate(best, 0), 2) + std::pow(flow[k].y - truth.px_rate(best, 1), 2);
  }
  const double rms = std::sqrt(sq / static_cast<double>(c1.size()));
  const double flow_rms = std::sqrt(flow_sq / static_cast<double>(c1.size()));

  // The controller step on what the front end measured.
  ut::VisionInput in;
  to_vision_input(c1, flow, in);
  in.rpy = pose1.rpy;
  in.omega_B = pose1.omega_B;
  in.height_m = -pose1.position_I.z();
  ut::OuterLoopResult out;
  const ut::Status status = ut::outer_loop_step(params, in, out);
  const ut::Vec3 centroid = target.colwise().mean().transpose();
  const double dxi_err = std::hypot(out.metrology.delta_xi_I.x() - (pose1.position_I.x() - centroid.x()),
                                    out.metrology.delta_xi_I.y() - (pose1.position_I.y() - centroid.y()));

  std::printf("uavtrack C++ front end on two synthetic 160 x 120 frames at 2 m (OpenCV %s)\n", CV_VERSION);
  std::printf("  corners (u, n) px:");
  for (int k = 0; k < in.features_px.rows(); ++k) std::printf(" (%.3f, %.3f)", in.features_px(k, 0), in.features_px(k, 1));
  std::printf("\n  corner error against uavtrack's projection: %.3f px RMS (limit 0.5)\n", rms);
  std::printf("  flow error against the exact pixel rate: %.1f px/s RMS\n", flow_rms);
  std::printf("  outer_loop_step: %s; horizontal error state off the truth by %.4f m (limit 0.02); "
              "dv = (%+.3f, %+.3f, %+.3f) m/s (truth (%+.3f, %+.3f, %+.3f))\n",
              ut::status_message(status), dxi_err, out.velocity.delta_v_I.x(), out.velocity.delta_v_I.y(),
              out.velocity.delta_v_I.z(), pose0.velocity_I.x(), pose0.velocity_I.y(), pose0.velocity_I.z());
  const bool ok = rms < 0.5 && status == ut::Status::kOk && dxi_err < 0.02;
  std::printf("%s\n", ok ? "ok" : "FAILED");
  return ok ? 0 : 1;
}
