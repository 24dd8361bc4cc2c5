// compare_trajectories A B POSITION_TOL_M ATTITUDE_TOL_RAD: the largest differences between two
// trajectory_dump outputs; exit status 0 when both are within tolerance.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

namespace {
std::vector<double> read(const char* path) {
  std::ifstream in(path);
  std::vector<double> values;
  double x = 0;
  while (in >> x) values.push_back(x);
  return values;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: %s A B POSITION_TOL_M ATTITUDE_TOL_RAD\n", argv[0]);
    return 2;
  }
  const std::vector<double> a = read(argv[1]), b = read(argv[2]);
  if (a.empty() || a.size() != b.size() || a.size() % 7 != 0) {
    std::fprintf(stderr, "the trajectories differ in length (%zu, %zu values)\n", a.size(), b.size());
    return 1;
  }
  double max_pos = 0, max_att = 0;
  for (std::size_t i = 0; i < a.size(); i += 7) {
    for (int c = 1; c <= 3; ++c) max_pos = std::fmax(max_pos, std::fabs(a[i + c] - b[i + c]));
    for (int c = 4; c <= 6; ++c) max_att = std::fmax(max_att, std::fabs(a[i + c] - b[i + c]));
  }
  const double pos_tol = std::atof(argv[3]), att_tol = std::atof(argv[4]);
  std::printf("%zu samples: max |position difference| = %.3g m (tolerance %g), "
              "max |attitude difference| = %.3g rad (tolerance %g)\n",
              a.size() / 7, max_pos, pos_tol, max_att, att_tol);
  return max_pos <= pos_tol && max_att <= att_tol ? 0 : 1;
}
