#include "modules/codes/dot4.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace retrotrack {

namespace {

double SignedArea(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                  const Eigen::Vector2d& c) {
  return 0.5 * ((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x());
}

// Dot centres of each code in the tile frame (mm), canonical order. Found by
// the search described in dot4.h; tests/codes/dot4_test.cc re-checks every
// property claimed there.
constexpr double kCodeTable[24][4][2] = {
    {{-3.0, -15.0}, {-9.0, 9.0}, {-15.0, -15.0}, {-15.0, -3.0}},   // 0
    {{3.0, 3.0}, {-15.0, -15.0}, {-9.0, 9.0}, {-15.0, -3.0}},      // 1
    {{3.0, 12.0}, {15.0, 9.0}, {-15.0, -15.0}, {-6.0, -6.0}},      // 2
    {{12.0, -9.0}, {-15.0, -15.0}, {9.0, 3.0}, {-12.0, -3.0}},     // 3
    {{-9.0, 12.0}, {-15.0, -15.0}, {3.0, 9.0}, {-3.0, -12.0}},     // 4
    {{-15.0, -3.0}, {-15.0, -15.0}, {9.0, -12.0}, {-3.0, -12.0}},  // 5
    {{15.0, 12.0}, {-15.0, -15.0}, {3.0, 12.0}, {-6.0, 3.0}},      // 6
    {{-15.0, -15.0}, {-15.0, -3.0}, {12.0, 3.0}, {-3.0, -3.0}},    // 7
    {{12.0, 3.0}, {9.0, 15.0}, {-15.0, -15.0}, {-6.0, -6.0}},      // 8
    {{-15.0, 3.0}, {-15.0, -15.0}, {15.0, -12.0}, {-3.0, -9.0}},   // 9
    {{-15.0, -15.0}, {12.0, 15.0}, {-15.0, -3.0}, {-6.0, 6.0}},    // 10
    {{6.0, 9.0}, {0.0, -15.0}, {-15.0, -3.0}, {-15.0, -15.0}},     // 11
    {{0.0, 9.0}, {-15.0, 12.0}, {-15.0, -15.0}, {-12.0, -3.0}},    // 12
    {{-15.0, -15.0}, {-15.0, 15.0}, {12.0, 0.0}, {0.0, 3.0}},      // 13
    {{12.0, 3.0}, {-15.0, -3.0}, {0.0, -15.0}, {-15.0, -15.0}},    // 14
    {{-15.0, -15.0}, {15.0, -6.0}, {-12.0, 3.0}, {3.0, 6.0}},      // 15
    {{9.0, 12.0}, {-15.0, -15.0}, {-6.0, 15.0}, {-12.0, 3.0}},     // 16
    {{-15.0, 3.0}, {15.0, -6.0}, {-15.0, -15.0}, {-3.0, -9.0}},    // 17
    {{-15.0, -15.0}, {0.0, 12.0}, {6.0, -15.0}, {9.0, -3.0}},      // 18
    {{-15.0, -15.0}, {-12.0, 12.0}, {12.0, -6.0}, {0.0, -3.0}},    // 19
    {{15.0, -3.0}, {-6.0, 15.0}, {-15.0, -15.0}, {-15.0, -3.0}},   // 20
    {{-15.0, -15.0}, {15.0, -3.0}, {-15.0, 15.0}, {-6.0, 6.0}},    // 21
    {{0.0, 15.0}, {-15.0, -15.0}, {15.0, 6.0}, {6.0, -3.0}},       // 22
    {{-15.0, -15.0}, {3.0, -12.0}, {-9.0, 9.0}, {-6.0, -3.0}},     // 23
};

}  // namespace

const std::vector<Dot4Code>& Dot4Dictionary() {
  static const std::vector<Dot4Code> dictionary = [] {
    std::vector<Dot4Code> codes;
    for (int id = 0; id < 24; ++id) {
      Dot4Code code;
      code.id = id;
      for (int k = 0; k < 4; ++k) {
        code.dots_mm[k] = Eigen::Vector2d(kCodeTable[id][k][0], kCodeTable[id][k][1]);
      }
      codes.push_back(code);
    }
    return codes;
  }();
  return dictionary;
}

Dot4Descriptor ComputeDot4Descriptor(const std::array<Eigen::Vector2d, 4>& points) {
  Dot4Descriptor d;
  std::array<double, 4> area;
  for (int i = 0; i < 4; ++i) {
    std::array<Eigen::Vector2d, 3> rest;
    int n = 0;
    for (int j = 0; j < 4; ++j) {
      if (j != i) rest[n++] = points[j];
    }
    area[i] = std::abs(SignedArea(rest[0], rest[1], rest[2]));
  }
  const double total = area[0] + area[1] + area[2] + area[3];
  // A set whose largest triangle is tiny against the spread of its points is
  // collinear to within noise.
  double spread2 = 0;
  for (int i = 0; i < 4; ++i) {
    for (int j = i + 1; j < 4; ++j) {
      spread2 = std::max(spread2, (points[i] - points[j]).squaredNorm());
    }
  }
  if (!(total > 1e-6 * spread2) || !std::isfinite(total)) return d;
  std::iota(d.order.begin(), d.order.end(), 0);
  std::sort(d.order.begin(), d.order.end(),
            [&](int a, int b) { return area[a] < area[b]; });
  for (int k = 0; k < 4; ++k) d.sorted_area[k] = area[d.order[k]] / total;
  const double s =
      SignedArea(points[d.order[0]], points[d.order[1]], points[d.order[2]]);
  d.orientation = s > 0 ? 1 : -1;
  d.valid = true;
  return d;
}

double Dot4Distance(const Dot4Descriptor& a, const Dot4Descriptor& b) {
  if (!a.valid || !b.valid || a.orientation != b.orientation) {
    return std::numeric_limits<double>::infinity();
  }
  double m = 0;
  for (int k = 0; k < 4; ++k)
    m = std::max(m, std::abs(a.sorted_area[k] - b.sorted_area[k]));
  return m;
}

}  // namespace retrotrack
