#include "modules/codes/dot4.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

namespace retrotrack {
namespace {

std::array<Eigen::Vector2d, 4> Dots(const Dot4Code& c) { return c.dots_mm; }

TEST(Dot4, DictionaryHasTheClaimedProperties) {
  const auto& dict = Dot4Dictionary();
  ASSERT_EQ(dict.size(), 24u);
  for (const Dot4Code& code : dict) {
    const Dot4Descriptor d = ComputeDot4Descriptor(Dots(code));
    ASSERT_TRUE(d.valid);
    // Stored in canonical order.
    for (int k = 0; k < 4; ++k) EXPECT_EQ(d.order[k], k) << "code " << code.id;
    EXPECT_GE(d.sorted_area[0], kDot4MinArea - 1e-12);
    for (int k = 0; k < 3; ++k) {
      EXPECT_GE(d.sorted_area[k + 1] - d.sorted_area[k], kDot4MinLabelGap - 1e-12);
    }
    for (int i = 0; i < 4; ++i) {
      EXPECT_LE(code.dots_mm[i].cwiseAbs().maxCoeff(), kDot4HalfSpanMm + 1e-12);
      for (int j = i + 1; j < 4; ++j) {
        EXPECT_GE((code.dots_mm[i] - code.dots_mm[j]).norm(),
                  kDot4MinDotSpacingMm - 1e-12);
      }
    }
  }
  for (size_t a = 0; a < dict.size(); ++a) {
    for (size_t b = a + 1; b < dict.size(); ++b) {
      const double d = Dot4Distance(ComputeDot4Descriptor(Dots(dict[a])),
                                    ComputeDot4Descriptor(Dots(dict[b])));
      EXPECT_GE(d, kDot4MinCodeDistance - 1e-12) << a << " vs " << b;
    }
  }
}

TEST(Dot4, DescriptorIgnoresLabellingAndRotation) {
  std::mt19937_64 rng(5);
  for (const Dot4Code& code : Dot4Dictionary()) {
    const Dot4Descriptor ref = ComputeDot4Descriptor(Dots(code));
    std::array<int, 4> perm = {0, 1, 2, 3};
    for (int trial = 0; trial < 10; ++trial) {
      std::shuffle(perm.begin(), perm.end(), rng);
      const double angle = std::uniform_real_distribution<double>(0, 2 * M_PI)(rng);
      const Eigen::Rotation2Dd R(angle);
      std::array<Eigen::Vector2d, 4> pts;
      for (int k = 0; k < 4; ++k) pts[k] = R * code.dots_mm[perm[k]] * 3.7;
      const Dot4Descriptor d = ComputeDot4Descriptor(pts);
      EXPECT_LT(Dot4Distance(ref, d), 1e-12);
      // The canonical order recovers the labels.
      for (int k = 0; k < 4; ++k) EXPECT_EQ(perm[d.order[k]], k);
    }
  }
}

TEST(Dot4, MirrorImageHasTheOtherOrientation) {
  const Dot4Code& code = Dot4Dictionary()[3];
  std::array<Eigen::Vector2d, 4> mirrored;
  for (int k = 0; k < 4; ++k)
    mirrored[k] = Eigen::Vector2d(-code.dots_mm[k].x(), code.dots_mm[k].y());
  const Dot4Descriptor a = ComputeDot4Descriptor(Dots(code));
  const Dot4Descriptor b = ComputeDot4Descriptor(mirrored);
  EXPECT_EQ(a.orientation, -b.orientation);
  EXPECT_TRUE(std::isinf(Dot4Distance(a, b)));
}

TEST(Dot4, CollinearPointsAreInvalid) {
  const std::array<Eigen::Vector2d, 4> line = {
      Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 1), Eigen::Vector2d(2, 2),
      Eigen::Vector2d(5, 5)};
  EXPECT_FALSE(ComputeDot4Descriptor(line).valid);
}

}  // namespace
}  // namespace retrotrack
