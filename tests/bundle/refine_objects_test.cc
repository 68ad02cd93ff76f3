// Object refinement (modules/bundle/refine_objects.h): targets 0.05 mm off
// their file come back to where they are (beyond a similarity), a certified
// distance sets the scale, and the options are checked.
#include "modules/bundle/refine_objects.h"

#include <gtest/gtest.h>

#include "modules/bundle/compare.h"
#include "modules/core/errors.h"
#include "tests/bundle/synthetic_network.h"

namespace retrotrack {
namespace {

// RMS distance between two versions of an object's targets after the
// similarity that best maps a onto b, and that similarity's scale - 1 (ppm).
double ShapeRmsMm(const ObjectModel& a, const ObjectModel& b, double* scale_ppm) {
  Eigen::Matrix3Xd from(3, a.targets.size()), to(3, a.targets.size());
  for (size_t i = 0; i < a.targets.size(); ++i) {
    from.col(i) = a.targets[i].xyz;
    to.col(i) = b.targets[i].xyz;
  }
  const Eigen::Matrix4d S = Eigen::umeyama(from, to, true);
  if (scale_ppm) *scale_ppm = (S.block<3, 3>(0, 0).col(0).norm() - 1) * 1e6;
  double sum = 0;
  for (int i = 0; i < from.cols(); ++i) {
    sum += (S.block<3, 3>(0, 0) * from.col(i) + S.block<3, 1>(0, 3) - to.col(i))
               .squaredNorm();
  }
  return std::sqrt(sum / from.cols());
}

// The cube's targets seen in the frames, restricted to those refined.
ObjectModel Seen(const ObjectModel& object, const RefinedObjects& refined,
                 const ObjectModel& file) {
  ObjectModel seen = object;
  seen.targets.clear();
  for (size_t t = 0; t < object.targets.size(); ++t) {
    if (refined.objects[0].targets[t].xyz != file.targets[t].xyz) {
      seen.targets.push_back(object.targets[t]);
    }
  }
  return seen;
}

TEST(RefineObjects, TargetsOffTheirFileComeBack) {
  const Truth truth(40, nullptr, 0.02, 0.05);
  NetworkProblem problem = truth.problem;
  AdjustSummary summary;
  AdjustNetwork(AdjustOptions(), &problem, &summary);
  const double rms_before = summary.rms_px;
  ObjectRefineOptions options;
  options.enabled = true;
  RefinedObjects refined;
  RefineObjects(options, {truth.cube}, std::vector<int>(problem.frames.size(), 0),
                AdjustOptions(), &problem, &summary, &refined);
  ASSERT_EQ(refined.objects.size(), 1u);
  EXPECT_GE(refined.per_object[0].targets, 24);
  // The images now agree with the targets to the noise.
  EXPECT_LT(summary.rms_px, rms_before);
  EXPECT_NEAR(summary.rms_px, 0.02 * std::sqrt(2.0), 0.003);
  const ObjectModel file = Seen(truth.cube, refined, truth.cube);
  const ObjectModel real = Seen(truth.true_cube, refined, truth.cube);
  const ObjectModel est = Seen(refined.objects[0], refined, truth.cube);
  const double file_off = ShapeRmsMm(file, real, nullptr);
  const double refined_off = ShapeRmsMm(est, real, nullptr);
  EXPECT_GT(file_off, 0.07);      // 0.05 mm per axis
  EXPECT_LT(refined_off, 0.012);  // what 0.02 px over 40 frames allows
  EXPECT_NEAR(refined.per_object[0].moved_rms_mm, file_off, 0.02);
}

// A file that is right stays right: refining it costs the network nothing.
TEST(RefineObjects, AnExactFileCostsTheNetworkNothing) {
  const Truth truth(40, nullptr, 0.02, 0.0);
  NetworkProblem problem = truth.problem;
  AdjustSummary summary;
  AdjustNetwork(AdjustOptions(), &problem, &summary);
  const Eigen::Vector3d centre(900, 0, 600), half(500, 500, 300);
  const NetworkComparison before =
      CompareNetworks(truth.network, truth.NetworkOf(problem), centre, half);
  ObjectRefineOptions options;
  options.enabled = true;
  RefinedObjects refined;
  RefineObjects(options, {truth.cube}, std::vector<int>(problem.frames.size(), 0),
                AdjustOptions(), &problem, &summary, &refined);
  const NetworkComparison after =
      CompareNetworks(truth.network, truth.NetworkOf(problem), centre, half);
  EXPECT_LT(after.rms_mm, before.rms_mm * 1.5 + 0.001);
}

TEST(RefineObjects, ACertifiedDistanceSetsTheScale) {
  const Truth truth(40, nullptr, 0.02, 0.05);
  // The two disc targets farthest apart (a scale bar's ends).
  int a = -1, b = -1;
  double longest = 0;
  for (size_t i = 0; i < truth.cube.targets.size(); ++i) {
    for (size_t j = i + 1; j < truth.cube.targets.size(); ++j) {
      const Target &ti = truth.cube.targets[i], &tj = truth.cube.targets[j];
      if (ti.shape != TargetShape::kDisc || tj.shape != TargetShape::kDisc) continue;
      if ((ti.xyz - tj.xyz).norm() > longest) {
        longest = (ti.xyz - tj.xyz).norm();
        a = static_cast<int>(i);
        b = static_cast<int>(j);
      }
    }
  }
  const double certified =
      (truth.true_cube.targets[a].xyz - truth.true_cube.targets[b].xyz).norm();
  // The refined object's scale against the real one, with the certified
  // distance right and 200 ppm long: the network follows the distance (its
  // 0.5 um over ~90 mm), not the file's 0.05 mm target errors.
  const auto refine = [&](double mm, ObjectModel* out) {
    char text[100];
    std::snprintf(text, sizeof(text), "%s,%s,%.6f,0.0005",
                  truth.cube.targets[a].name.c_str(),
                  truth.cube.targets[b].name.c_str(), mm);
    const ScaleDistance d = ScaleDistance::Parse(text, {truth.cube});
    EXPECT_EQ(d.a, a);
    EXPECT_EQ(d.b, b);
    EXPECT_DOUBLE_EQ(d.sigma_mm, 0.0005);
    NetworkProblem problem = truth.problem;
    AdjustSummary summary;
    AdjustNetwork(AdjustOptions(), &problem, &summary);
    ObjectRefineOptions options;
    options.enabled = true;
    options.distances = {d};
    RefinedObjects refined;
    RefineObjects(options, {truth.cube}, std::vector<int>(problem.frames.size(), 0),
                  AdjustOptions(), &problem, &summary, &refined);
    const Eigen::Vector3d pa = refined.objects[0].targets[a].xyz;
    const Eigen::Vector3d pb = refined.objects[0].targets[b].xyz;
    EXPECT_NEAR((pa - pb).norm(), mm, 0.001);
    *out = Seen(refined.objects[0], refined, truth.cube);
    double ppm = 0;
    ShapeRmsMm(*out, Seen(truth.true_cube, refined, truth.cube), &ppm);
    return ppm;
  };
  ObjectModel right, long_one;
  const double ppm_right = refine(certified, &right);
  const double ppm_long = refine(certified * (1 + 200e-6), &long_one);
  // (the similarity maps the estimate onto the real cube: -200 ppm)
  EXPECT_NEAR(ppm_long - ppm_right, -200.0, 10.0);
  // What is left is the two ends' own precision from the images (a few um).
  EXPECT_LT(std::abs(ppm_right) * 1e-6 * certified, 0.008);
}

TEST(RefineObjects, ScaleDistancesAreChecked) {
  const ObjectModel cube = ReadObjectFile(RETROTRACK_SOURCE_DIR "/calib/cube.json");
  EXPECT_THROW(ScaleDistance::Parse("T1.1,T5.3", {cube}), OptionError);
  EXPECT_THROW(ScaleDistance::Parse("T1.1,nope,100", {cube}), OptionError);
  EXPECT_THROW(ScaleDistance::Parse("T1.1,T1.1,100", {cube}), OptionError);
  EXPECT_THROW(ScaleDistance::Parse("T1.1,T5.3,-1", {cube}), OptionError);
  EXPECT_THROW(ScaleDistance::Parse("T1.1,T5.3,100,x", {cube}), OptionError);
  EXPECT_NO_THROW(ScaleDistance::Parse("cube:T1.1,cube:T5.3,100", {cube}));
  // Scaling the file to a distance.
  std::vector<ObjectModel> objects = {cube};
  const ScaleDistance d = ScaleDistance::Parse("T1.1,T5.3,100", objects);
  const double file = (cube.targets[d.a].xyz - cube.targets[d.b].xyz).norm();
  EXPECT_NEAR(ApplyScaleDistance(d, &objects), (100 / file - 1) * 1e6, 1e-6);
  EXPECT_NEAR((objects[0].targets[d.a].xyz - objects[0].targets[d.b].xyz).norm(), 100,
              1e-9);
  // The file's scale sigma: 0 without sigma_mm, then sigma / sqrt(spread).
  EXPECT_EQ(FileScaleSigmaPpm(cube), 0.0);
  ObjectModel stated = cube;
  for (Target& t : stated.targets) t.sigma_mm = 0.02;
  EXPECT_GT(FileScaleSigmaPpm(stated), 10.0);
  EXPECT_LT(FileScaleSigmaPpm(stated), 200.0);
}

}  // namespace
}  // namespace retrotrack
