// FrameTracker on synthetic detections (tests/track/synthetic_frames.h): the
// joint pose against the truth and its stated uncertainty, names agreeing
// across cameras, targets named by prediction in a camera that read no tile,
// the statuses; RelativePose's covariance against Monte Carlo sampling.
#include "modules/track/frame_tracker.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "tests/track/synthetic_frames.h"

namespace retrotrack {
namespace {

using testing_track::FixedPoses;
using testing_track::RandomPoses;
using testing_track::SyntheticCell;
using testing_track::SyntheticFrame;
using testing_track::TargetErrorMm;

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

constexpr int kCube = 0, kArtefact = 1;

// Index of the detection named `name` in images[c], or -1.
int FindBlob(const std::vector<CameraDetections>& images, int c,
             const std::string& name) {
  for (size_t i = 0; i < images[c].blobs.size(); ++i) {
    if (images[c].blobs[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

int CountNamed(const std::vector<CameraDetections>& images, int c,
               const std::string& object) {
  int n = 0;
  for (const Detection& d : images[c].blobs) n += d.name.rfind(object + "/", 0) == 0;
  return n;
}

// A target of `object` that camera c does not see (its name appears nowhere
// in images[c]).
std::string UnseenTarget(const SyntheticCell& cell,
                         const std::vector<CameraDetections>& images, int c,
                         int object) {
  for (const Target& t : cell.objects[object].targets) {
    const std::string name = cell.objects[object].name + "/" + t.name;
    if (FindBlob(images, c, name) < 0) return name;
  }
  return "";
}

TEST(FrameTracker, NoiseFreeDetectionsGiveThePoseExactly) {
  const SyntheticCell cell;
  const std::vector<Rigid3d> truth = FixedPoses();
  std::mt19937_64 rng(1);
  const std::vector<CameraDetections> images =
      SyntheticFrame(cell, truth, 0.0, 0.05, &rng);
  FrameTracker tracker(cell.objects, cell.network, cell.cameras, TrackOptions());
  FrameTrack track;
  tracker.Track(images, &track);
  ASSERT_EQ(track.objects.size(), 2u);
  for (int o : {kCube, kArtefact}) {
    const TrackedObject& t = track.objects[o];
    ASSERT_TRUE(t.ok()) << StatusName(t.status);
    EXPECT_LT(TargetErrorMm(cell.objects[o], t.T_world_object, truth[o]), 1e-6);
    EXPECT_LT(t.rms_px, 1e-6);
    int seen = 0, cameras = 0;
    for (size_t c = 0; c < images.size(); ++c) {
      const int n = CountNamed(images, static_cast<int>(c), cell.objects[o].name);
      seen += n;
      cameras += n > 0;
    }
    EXPECT_EQ(t.observations, seen);
    EXPECT_EQ(t.cameras, cameras);
    EXPECT_GE(t.cameras, 3);  // the poses are chosen to be seen by several cameras
    EXPECT_EQ(t.names_dropped, 0);
    EXPECT_EQ(t.names_added, 0);
  }
}

TEST(FrameTracker, NoisyPoseLiesWithinItsStatedUncertainty) {
  const SyntheticCell cell;
  const std::vector<Rigid3d> truth = FixedPoses();
  const double noise_px = 0.1;
  std::mt19937_64 rng(2);
  const std::vector<CameraDetections> images =
      SyntheticFrame(cell, truth, noise_px, noise_px, &rng);
  FrameTracker tracker(cell.objects, cell.network, cell.cameras, TrackOptions());
  FrameTrack track;
  tracker.Track(images, &track);
  for (int o : {kCube, kArtefact}) {
    const TrackedObject& t = track.objects[o];
    ASSERT_TRUE(t.ok()) << StatusName(t.status);
    // sigma_t_mm is the expected length of the origin's error: beyond three
    // of it has a chance of about 1e-5 for a Gaussian error in 3D.
    const double error_mm =
        (t.T_world_object.translation - truth[o].translation).norm();
    const double error_deg =
        RotationAngleDeg(t.T_world_object.rotation, truth[o].rotation);
    std::printf("%s: %.5f mm (sigma %.5f), %.5f deg (sigma %.5f), scale %.3f\n",
                cell.objects[o].name.c_str(), error_mm, t.sigma_t_mm, error_deg,
                t.sigma_r_deg, t.sigma_scale);
    EXPECT_LT(error_mm, 3.0 * t.sigma_t_mm);
    EXPECT_LT(error_deg, 3.0 * t.sigma_r_deg);
    // 0.1 px at 2.5 m through 12 mm lenses from 3-4 cameras: some microns,
    // not nothing (a covariance scaled to zero would pass the lines above).
    EXPECT_GT(t.sigma_t_mm, 0.001);
    EXPECT_LT(t.sigma_t_mm, 0.05);
    // The noise is what the sigmas say: the residual scale is 1 to within
    // the scatter of a median of 50-100 residuals (10-14%, 1 sigma).
    EXPECT_NEAR(t.sigma_scale, 1.0, 0.4);
    // rms of |r| for 2D noise of noise_px per axis, less the 6 fitted dof.
    const double expected_rms =
        noise_px * std::sqrt(2.0 * (2.0 * t.observations - 6) / (2.0 * t.observations));
    EXPECT_NEAR(t.rms_px / expected_rms, 1.0, 0.25);
  }
}

TEST(FrameTracker, WrongNamesAreDroppedAndThePoseIsUnaffected) {
  const SyntheticCell cell;
  const std::vector<Rigid3d> truth = FixedPoses();
  std::mt19937_64 rng(3);
  const std::vector<CameraDetections> clean =
      SyntheticFrame(cell, truth, 0.05, 0.05, &rng);
  // Camera 1: one of the cube's blobs named as a cube target that camera
  // does not see, another as an artefact target it does not see.
  const int c = 1;
  ASSERT_GE(CountNamed(clean, c, "cube"), 8);
  std::vector<int> cube;
  for (size_t i = 0; i < clean[c].blobs.size(); ++i) {
    if (clean[c].blobs[i].name.rfind("cube/", 0) == 0)
      cube.push_back(static_cast<int>(i));
  }
  const int first = cube.front(), second = cube[cube.size() / 2];
  std::vector<CameraDetections> planted = clean, removed = clean;
  const std::string wrong_cube = UnseenTarget(cell, clean, c, kCube);
  const std::string wrong_artefact = UnseenTarget(cell, clean, c, kArtefact);
  ASSERT_FALSE(wrong_cube.empty());
  ASSERT_FALSE(wrong_artefact.empty());
  planted[c].blobs[first].name = wrong_cube;
  planted[c].blobs[second].name = wrong_artefact;
  removed[c].blobs.erase(removed[c].blobs.begin() + second);
  removed[c].blobs.erase(removed[c].blobs.begin() + first);

  FrameTracker tracker(cell.objects, cell.network, cell.cameras, TrackOptions());
  FrameTrack with_wrong, without;
  tracker.Track(planted, &with_wrong, true);
  tracker.Track(removed, &without);
  for (int o : {kCube, kArtefact}) {
    ASSERT_TRUE(with_wrong.objects[o].ok());
    ASSERT_TRUE(without.objects[o].ok());
    EXPECT_EQ(with_wrong.objects[o].names_dropped, 1) << cell.objects[o].name;
    EXPECT_EQ(with_wrong.objects[o].observations, without.objects[o].observations);
    // The same observations remain: the same pose, to the solver's tolerance.
    EXPECT_LT(TargetErrorMm(cell.objects[o], with_wrong.objects[o].T_world_object,
                            without.objects[o].T_world_object),
              1e-7);
    EXPECT_NEAR(with_wrong.objects[o].sigma_t_mm, without.objects[o].sigma_t_mm, 1e-9);
    EXPECT_LT(
        TargetErrorMm(cell.objects[o], with_wrong.objects[o].T_world_object, truth[o]),
        0.05);
  }
  // The output names: the wrong ones are gone (a rejected name is no other
  // target's either), every other name kept.
  ASSERT_EQ(with_wrong.names.size(), planted.size());
  for (size_t k = 0; k < planted.size(); ++k) {
    ASSERT_EQ(with_wrong.names[k].size(), planted[k].blobs.size());
    for (size_t i = 0; i < planted[k].blobs.size(); ++i) {
      const bool wrong = k == static_cast<size_t>(c) && (static_cast<int>(i) == first ||
                                                         static_cast<int>(i) == second);
      EXPECT_EQ(with_wrong.names[k][i], wrong ? "" : planted[k].blobs[i].name)
          << "camera " << k << " blob " << i;
    }
  }
}

TEST(FrameTracker, ACameraThatReadNoTileIsNamedByPrediction) {
  const SyntheticCell cell;
  const std::vector<Rigid3d> truth = FixedPoses();
  std::mt19937_64 rng(4);
  const std::vector<CameraDetections> named =
      SyntheticFrame(cell, truth, 0.05, 0.05, &rng);
  const int c = 2;
  const int cube_blobs = CountNamed(named, c, "cube");
  ASSERT_GE(cube_blobs, 6);
  std::vector<CameraDetections> unnamed = named;
  for (Detection& d : unnamed[c].blobs) {
    if (d.name.rfind("cube/", 0) == 0) d.name.clear();
  }
  FrameTracker tracker(cell.objects, cell.network, cell.cameras, TrackOptions());
  FrameTrack all, predicted;
  tracker.Track(named, &all);
  tracker.Track(unnamed, &predicted, true);
  const TrackedObject& cube = predicted.objects[kCube];
  ASSERT_TRUE(cube.ok());
  EXPECT_EQ(cube.names_added, cube_blobs);
  EXPECT_EQ(cube.cameras, all.objects[kCube].cameras);
  EXPECT_EQ(cube.cameras_added, 1);
  EXPECT_EQ(cube.observations, all.objects[kCube].observations);
  EXPECT_EQ(all.objects[kCube].names_added, 0);
  // Every blob named back as it was, so the fit is the one with all names.
  for (size_t i = 0; i < named[c].blobs.size(); ++i) {
    EXPECT_EQ(predicted.names[c][i], named[c].blobs[i].name) << "blob " << i;
  }
  EXPECT_LT(TargetErrorMm(cell.objects[kCube], cube.T_world_object,
                          all.objects[kCube].T_world_object),
            1e-7);
  // The artefact is not touched by the cube's predictions.
  EXPECT_EQ(predicted.objects[kArtefact].names_added, 0);
  EXPECT_EQ(predicted.objects[kArtefact].observations,
            all.objects[kArtefact].observations);
}

TEST(FrameTracker, BlobsNearButNotAtAPredictionAreNotTaken) {
  const SyntheticCell cell;
  const std::vector<Rigid3d> truth = FixedPoses();
  std::mt19937_64 rng(5);
  const std::vector<CameraDetections> named =
      SyntheticFrame(cell, truth, 0.05, 0.05, &rng);
  const int c = 2;
  std::vector<int> cube;
  for (size_t i = 0; i < named[c].blobs.size(); ++i) {
    if (named[c].blobs[i].name.rfind("cube/", 0) == 0)
      cube.push_back(static_cast<int>(i));
  }
  ASSERT_GE(cube.size(), 8u);
  // In camera c, which reads no tile of the cube:
  //   cube[0] moved 3 px off (far beyond the gate),
  //   cube[1] moved 1.5 px off (beyond gate_px 1; the pose predicts to
  //           hundredths of a pixel),
  //   cube[2] at its place but three times the predicted size,
  //   cube[3] at its place with a second unnamed blob 1.5 px from it,
  //   the others as they are: named by prediction.
  TrackOptions options;
  ASSERT_EQ(options.gate_px, 1.0);
  std::vector<CameraDetections> images = named;
  std::vector<Detection>& blobs = images[c].blobs;
  for (Detection& d : blobs) {
    if (d.name.rfind("cube/", 0) == 0) d.name.clear();
  }
  blobs[cube[0]].u += 3.0;
  blobs[cube[1]].u -= 0.9;
  blobs[cube[1]].v += 1.2;
  blobs[cube[2]].diameter_px *= 3.0;
  Detection twin = blobs[cube[3]];
  twin.u += 1.5;
  blobs.push_back(twin);

  FrameTracker tracker(cell.objects, cell.network, cell.cameras, options);
  FrameTrack track;
  tracker.Track(images, &track, true);
  const TrackedObject& t = track.objects[kCube];
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(t.names_added, static_cast<int>(cube.size()) - 4);
  for (int k = 0; k < 4; ++k)
    EXPECT_EQ(track.names[c][cube[k]], "") << "cube[" << k << "]";
  EXPECT_EQ(track.names[c].back(), "");
  for (size_t k = 4; k < cube.size(); ++k) {
    EXPECT_EQ(track.names[c][cube[k]], named[c].blobs[cube[k]].name);
  }
  EXPECT_LT(TargetErrorMm(cell.objects[kCube], t.T_world_object, truth[kCube]), 0.05);
}

// Error over many noisy frames against the stated sigmas: RMS error / RMS
// sigma. With 400 poses (200 frames, two objects) the mean squared error is
// known to about 7% (1 sigma) if the error of a pose lies along one
// direction, 4% if spread evenly over three; its root to half that, so
// 0.8-1.25 is 5.5 sigmas or more on either side.
struct Calibration {
  double t_ratio = 0, r_ratio = 0;
  int ok = 0, poses = 0;
};

Calibration RunFrames(const SyntheticCell& cell, const TrackOptions& options,
                      double noise_px, double sigma_px, uint64_t seed) {
  std::mt19937_64 rng(seed);
  FrameTracker tracker(cell.objects, cell.network, cell.cameras, options);
  FrameTrack track;
  double et2 = 0, st2 = 0, er2 = 0, sr2 = 0;
  Calibration result;
  for (int f = 0; f < 200; ++f) {
    const std::vector<Rigid3d> truth = RandomPoses(&rng);
    tracker.Track(SyntheticFrame(cell, truth, noise_px, sigma_px, &rng), &track);
    for (int o : {kCube, kArtefact}) {
      ++result.poses;
      const TrackedObject& t = track.objects[o];
      if (!t.ok()) continue;
      ++result.ok;
      const double et = (t.T_world_object.translation - truth[o].translation).norm();
      const double er = RotationAngleDeg(t.T_world_object.rotation, truth[o].rotation);
      et2 += et * et;
      er2 += er * er;
      st2 += t.sigma_t_mm * t.sigma_t_mm;
      sr2 += t.sigma_r_deg * t.sigma_r_deg;
    }
  }
  result.t_ratio = std::sqrt(et2 / st2);
  result.r_ratio = std::sqrt(er2 / sr2);
  return result;
}

TEST(FrameTracker, StatedUncertaintyMatchesTheErrorsOf200Frames) {
  const SyntheticCell cell;
  const Calibration c = RunFrames(cell, TrackOptions(), 0.1, 0.1, 6);
  std::printf("noise 0.1 px stated 0.1: %d of %d ok, error/sigma %.3f (t), %.3f (r)\n",
              c.ok, c.poses, c.t_ratio, c.r_ratio);
  EXPECT_GE(c.ok, 0.95 * c.poses);
  EXPECT_GT(c.t_ratio, 0.8);
  EXPECT_LT(c.t_ratio, 1.25);
  EXPECT_GT(c.r_ratio, 0.8);
  EXPECT_LT(c.r_ratio, 1.25);
}

TEST(FrameTracker, CovarianceScaledByResidualsHoldsWhenSigmasUnderstateTheNoise) {
  // The centres' noise is twice their stated sigma: the residual scale
  // brings the covariance to the errors; the sigmas taken as given
  // (--sigmas-as-given) understate them by that factor.
  const SyntheticCell cell;
  const Calibration scaled = RunFrames(cell, TrackOptions(), 0.1, 0.05, 7);
  TrackOptions as_given;
  as_given.scale_covariance_by_residuals = false;
  const Calibration given = RunFrames(cell, as_given, 0.1, 0.05, 7);
  std::printf(
      "noise 0.1 px stated 0.05: error/sigma %.3f, %.3f scaled; %.3f, %.3f "
      "as given\n",
      scaled.t_ratio, scaled.r_ratio, given.t_ratio, given.r_ratio);
  EXPECT_GE(scaled.ok, 0.95 * scaled.poses);
  EXPECT_GT(scaled.t_ratio, 0.8);
  EXPECT_LT(scaled.t_ratio, 1.25);
  EXPECT_GT(scaled.r_ratio, 0.8);
  EXPECT_LT(scaled.r_ratio, 1.25);
  EXPECT_GT(given.t_ratio, 1.6);
  EXPECT_LT(given.t_ratio, 2.5);
  EXPECT_GT(given.r_ratio, 1.6);
  EXPECT_LT(given.r_ratio, 2.5);
}

TEST(FrameTracker, Statuses) {
  const SyntheticCell cell;
  const std::vector<Rigid3d> truth = FixedPoses();
  std::mt19937_64 rng(8);
  const std::vector<CameraDetections> images =
      SyntheticFrame(cell, truth, 0.05, 0.05, &rng);
  FrameTracker tracker(cell.objects, cell.network, cell.cameras, TrackOptions());
  FrameTrack track;
  using Status = TrackedObject::Status;

  // No camera has an image (missing or unreadable): no_images.
  std::vector<CameraDetections> none(cell.cameras.size());
  none[1].status = CameraDetections::Status::kFailed;
  tracker.Track(none, &track);
  EXPECT_EQ(track.objects[kCube].status, Status::kNoImages);
  EXPECT_EQ(track.objects[kArtefact].status, Status::kNoImages);
  EXPECT_STREQ(StatusName(Status::kNoImages), "no_images");

  // Images, but only three of the cube's targets named in any camera (the
  // same three): too_few_targets; the artefact unaffected.
  std::vector<CameraDetections> three = images;
  std::vector<std::string> kept;
  for (CameraDetections& image : three) {
    std::vector<Detection> blobs;
    for (const Detection& d : image.blobs) {
      if (d.name.rfind("cube/", 0) != 0) {
        blobs.push_back(d);
        continue;
      }
      if (kept.size() < 3 &&
          std::find(kept.begin(), kept.end(), d.name) == kept.end()) {
        kept.push_back(d.name);
      }
      if (std::find(kept.begin(), kept.end(), d.name) != kept.end()) blobs.push_back(d);
    }
    image.blobs = blobs;
  }
  tracker.Track(three, &track);
  EXPECT_EQ(track.objects[kCube].status, Status::kTooFewTargets);
  EXPECT_EQ(track.objects[kCube].targets, 3);
  EXPECT_STREQ(StatusName(Status::kTooFewTargets), "too_few_targets");
  EXPECT_TRUE(track.objects[kArtefact].ok());

  // Four or more targets in all, but no camera with four to seed from:
  // too_few_targets.
  std::vector<CameraDetections> sparse = images;
  for (size_t c = 0; c < sparse.size(); ++c) {
    std::vector<Detection> blobs;
    int cube = 0;
    for (const Detection& d : sparse[c].blobs) {
      if (d.name.rfind("cube/", 0) != 0) {
        blobs.push_back(d);
      } else if (cube++ / 3 == static_cast<int>(c)) {
        blobs.push_back(d);  // camera c keeps its cube blobs 3c to 3c + 2
      }
    }
    sparse[c].blobs = blobs;
  }
  tracker.Track(sparse, &track);
  EXPECT_GE(track.objects[kCube].targets, 4);
  EXPECT_EQ(track.objects[kCube].status, Status::kTooFewTargets);

  // The artefact out of view (above the cameras): no detections of it.
  std::vector<Rigid3d> away = truth;
  away[kArtefact].translation = Eigen::Vector3d(900, 0, 6000);
  const std::vector<CameraDetections> out_of_view =
      SyntheticFrame(cell, away, 0.05, 0.05, &rng);
  for (size_t c = 0; c < out_of_view.size(); ++c) {
    ASSERT_EQ(CountNamed(out_of_view, static_cast<int>(c), "artefact"), 0);
  }
  tracker.Track(out_of_view, &track);
  EXPECT_TRUE(track.objects[kCube].ok());
  EXPECT_EQ(track.objects[kArtefact].status, Status::kTooFewTargets);
  EXPECT_EQ(track.objects[kArtefact].targets, 0);

  // Names that fit no pose (the cube's scrambled within each camera): no ok.
  std::vector<CameraDetections> scrambled = images;
  std::mt19937_64 shuffle(9);
  for (CameraDetections& image : scrambled) {
    std::vector<std::string> names;
    for (const Detection& d : image.blobs) {
      if (d.name.rfind("cube/", 0) == 0) names.push_back(d.name);
    }
    std::shuffle(names.begin(), names.end(), shuffle);
    size_t k = 0;
    for (Detection& d : image.blobs) {
      if (d.name.rfind("cube/", 0) == 0) d.name = names[k++];
    }
  }
  tracker.Track(scrambled, &track);
  EXPECT_FALSE(track.objects[kCube].ok()) << StatusName(track.objects[kCube].status);
  EXPECT_TRUE(track.objects[kArtefact].ok());
}

TEST(PoseSigmas, AreTheRootsOfTheTracesOfPositionAndRotation) {
  // A pure translation covariance: sigma_t is its root trace; a rotation
  // about the world origin moves an object at t by w x t.
  Matrix6d cov = Matrix6d::Zero();
  cov.diagonal() << 0, 0, 1e-6, 0.01, 0.04, 0.09;  // rad^2, mm^2
  const Rigid3d T(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1000, 0, 0));
  double st = 0, sr = 0;
  PoseSigmas(T, cov, &st, &sr);
  // w_z = 1e-3 rad at x = 1000 mm moves the origin 1 mm along y.
  EXPECT_NEAR(st, std::sqrt(0.01 + 0.04 + 1.0 + 0.09), 1e-12);
  EXPECT_NEAR(sr, 1e-3 * 180.0 / M_PI, 1e-12);
}

// Exp of the left update (w, dt), as modules/pose applies it.
Rigid3d Exp(const Vector6d& e) {
  const Eigen::Vector3d w = e.head<3>();
  const double angle = w.norm();
  const Eigen::Quaterniond q =
      angle > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(angle, w / angle))
                : Eigen::Quaterniond::Identity();
  return Rigid3d(q, e.tail<3>());
}

// The left update taking b to a: a = Exp(e) b.
Vector6d Log(const Rigid3d& a, const Rigid3d& b) {
  const Rigid3d d = a * b.Inverse();
  const Eigen::AngleAxisd aa(d.rotation);
  Vector6d e;
  e.head<3>() = aa.angle() * aa.axis();
  e.tail<3>() = d.translation;
  return e;
}

Matrix6d RandomCovariance(std::mt19937_64* rng, double sigma_rad, double sigma_mm) {
  std::normal_distribution<double> gauss(0, 1);
  Matrix6d A;
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) A(i, j) = gauss(*rng);
  }
  Eigen::Matrix<double, 6, 1> s;
  s << sigma_rad, sigma_rad, sigma_rad, sigma_mm, sigma_mm, sigma_mm;
  // Correlated, and of the scale of a tracked pose.
  Matrix6d cov = A * A.transpose() / 6.0;
  return s.asDiagonal() * cov * s.asDiagonal();
}

TEST(RelativePose, CovarianceMatchesMonteCarloSampling) {
  std::mt19937_64 rng(10);
  const Rigid3d T_world_tool = Rigid3d::FromRotationTranslation(
      RotationFromEulerXyzDeg(20, -35, 110), Eigen::Vector3d(1100, 250, 700));
  const Rigid3d T_world_reference = Rigid3d::FromRotationTranslation(
      RotationFromEulerXyzDeg(-10, 5, -60), Eigen::Vector3d(850, -300, 450));
  const Matrix6d cov_tool = RandomCovariance(&rng, 1e-4, 0.01);
  const Matrix6d cov_reference = RandomCovariance(&rng, 2e-4, 0.005);
  Rigid3d T_reference_tool;
  Matrix6d propagated;
  RelativePose(T_world_tool, cov_tool, T_world_reference, cov_reference,
               &T_reference_tool, &propagated);
  const Rigid3d expected = T_world_reference.Inverse() * T_world_tool;
  EXPECT_LT((T_reference_tool.translation - expected.translation).norm(), 1e-9);
  EXPECT_LT(RotationAngleDeg(T_reference_tool.rotation, expected.rotation), 1e-9);

  // Both poses perturbed by their covariances; the relative pose's error as
  // a left update in the reference frame.
  const Eigen::LLT<Matrix6d> L_tool(cov_tool), L_reference(cov_reference);
  const int samples = 20000;
  std::normal_distribution<double> gauss(0, 1);
  Matrix6d sample = Matrix6d::Zero();
  for (int s = 0; s < samples; ++s) {
    Vector6d a, b;
    for (int i = 0; i < 6; ++i) a(i) = gauss(rng);
    for (int i = 0; i < 6; ++i) b(i) = gauss(rng);
    const Rigid3d tool = Exp(L_tool.matrixL() * a) * T_world_tool;
    const Rigid3d reference = Exp(L_reference.matrixL() * b) * T_world_reference;
    const Vector6d e = Log(reference.Inverse() * tool, T_reference_tool);
    sample += e * e.transpose() / samples;
  }
  // Whitened by the propagated covariance the sample covariance is the
  // identity, each diagonal entry to sqrt(2 / 20000) = 1% and each other one
  // to 0.7% (1 sigma): 5% is 5 sigmas or more.
  const Eigen::LLT<Matrix6d> L(propagated);
  ASSERT_EQ(L.info(), Eigen::Success);
  const Matrix6d Li = L.matrixL().solve(Matrix6d::Identity());
  const Matrix6d whitened = Li * sample * Li.transpose();
  EXPECT_LT((whitened - Matrix6d::Identity()).cwiseAbs().maxCoeff(), 0.05)
      << "whitened sample covariance:\n"
      << whitened;
  // Without the lever arm (t x R w) of the adjoint the same sample is far
  // from white: the comparison can tell.
  const Eigen::Matrix3d R = T_world_reference.Inverse().RotationMatrix();
  Matrix6d Ad = Matrix6d::Zero();
  Ad.topLeftCorner<3, 3>() = R;
  Ad.bottomRightCorner<3, 3>() = R;
  const Eigen::LLT<Matrix6d> L_wrong(Ad * (cov_tool + cov_reference) * Ad.transpose());
  const Matrix6d Li_wrong = L_wrong.matrixL().solve(Matrix6d::Identity());
  EXPECT_GT((Li_wrong * sample * Li_wrong.transpose() - Matrix6d::Identity())
                .cwiseAbs()
                .maxCoeff(),
            0.5);
}

}  // namespace
}  // namespace retrotrack
