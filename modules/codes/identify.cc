#include "modules/codes/identify.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "modules/codes/dot4.h"
#include "modules/core/errors.h"
#include "modules/detect/deblend.h"

namespace retrotrack {

namespace {

using Clock = std::chrono::steady_clock;

constexpr double kBodyShrinkMm = 0.3;  // targets on a body's faces are not behind it
constexpr double kLimbMarginMm = 2.0;  // see PoseNamer::Predict
constexpr double kIppeAlternativePx = 0.5;  // see SeedPoses
constexpr double kIppeFailurePx = 1.0;      // see SeedPoses
constexpr double kMergeMarginPx = 1.0;      // images closer than this merge (PSF)
constexpr int kFocalHistorySize = 64;
// A target is sought only where the pose predicts it to within the stage's
// gate over kPredictionSigmas sigmas, the sigmas from residuals of at least
// kMinPredictionRmsPx (a few matches can fit better than they measure); its
// gate is the final gate and kPredictionSigmas sigmas in quadrature.
constexpr double kPredictionSigmas = 4.0;
constexpr double kMinPredictionRmsPx = 0.1;
// The same floor in stage 4, where a fit's own light decides and every gate
// is at least split_gate_px: lower, so the faces a few precise matches
// predict (a lone tile's neighbours at grazing angles) are sought. At 0.1,
// 0.5% fewer targets of the independent renders were named; 0.05 is about
// the reprojection error of a calibrated network.
constexpr double kMinSplitPredictionRmsPx = 0.05;
constexpr int kLocalNeighbours = 3;         // see DropLocalOutliers
constexpr double kLeaveOneOutSigmas = 4.0;  // see DropLeveragedOutliers
constexpr int kLeaveOneOutRounds = 3;
constexpr double kElongationBlurPx = 2.0;  // see SizeAgrees
constexpr double kLocalGatePx = 1.0;
constexpr double kLocalGatePerPx = 0.01;  // and this per pixel to the neighbours
// A fit without a blob (SplitMergedImages) keeps its common scale within
// this factor of the predicted size.
constexpr double kHostlessMaxScale = 1.3;
constexpr double kPriorRotationRad = 0.5;  // see PredictionSigmas
constexpr double kPriorTranslationMm = 1e4;
// A weaker pose's matches must fit it this many times worse than the best
// pose fits them (rms, the best's at least kMinFitRmsPx, the detector's
// centre noise) for it not to make the object ambiguous.
constexpr double kRivalRmsRatio = 4.0;
constexpr double kMinFitRmsPx = 0.03;

double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

// A tile reading: the tile (code book index) and the blob of each of its
// four targets, in the family's order.
struct Seed {
  int tile = 0;
  std::array<int, 4> blobs{};
};

// A pose of one object and the matches it makes.
struct PoseResult {
  Rigid3d T_camera_object;
  std::vector<int> blob_of_target;  // -1: not matched
  int count = 0;
  int confirming = 0;  // matched targets outside the seed tile
  int seed_tile = -1;  // the tile reading the pose was grown from
  // Another pose names the matched blobs alike but predicts other targets
  // elsewhere (a face seen nearly frontally); only the agreed names remain.
  std::vector<char> disputed;  // per target; empty when no rival disputes any
  double sought = 0;           // targets the pose predicts in view (CoverageWeight)
  int tiles = 0;  // tile readings of the object whose four blobs the pose names alike
  bool accepted = false;
  double rms_px = 0;
};

Rigid3d FromRvecTvec(const cv::Vec3d& rvec, const cv::Vec3d& tvec) {
  cv::Matx33d R;
  cv::Rodrigues(rvec, R);
  Eigen::Matrix3d Re;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) Re(r, c) = R(r, c);
  }
  return Rigid3d::FromRotationTranslation(Re,
                                          Eigen::Vector3d(tvec[0], tvec[1], tvec[2]));
}

// Largest eigenvalue of a symmetric 2x2 matrix.
double LargestEigenvalue(const Eigen::Matrix2d& S) {
  const double tr = S.trace(), det = S.determinant();
  return 0.5 * tr + std::sqrt(std::max(0.0, 0.25 * tr * tr - det));
}

// d(x/z, y/z) of X = R p + t for a left rotation update dR = exp([w]x)
// (dX = w x X) and a translation update (dX = dt): columns w, then t.
Eigen::Matrix<double, 2, 6> ProjectionJacobian(const Eigen::Vector3d& X) {
  const double iz = 1.0 / X.z();
  Eigen::Matrix<double, 2, 3> dp;
  dp << iz, 0, -X.x() * iz * iz, 0, iz, -X.y() * iz * iz;
  Eigen::Matrix3d skew;
  skew << 0, X.z(), -X.y(), -X.z(), 0, X.x(), X.y(), -X.x(), 0;
  Eigen::Matrix<double, 2, 6> J;
  J.leftCols<3>() = dp * skew;
  J.rightCols<3>() = dp;
  return J;
}

// The usable blobs binned on a coarse grid of the image, for the gated
// searches of the pose stage (images hold hundreds of rejected blobs: hot
// pixels, noise specks).
class BlobGrid {
 public:
  void Build(const std::vector<Eigen::Vector2d>& uv, const std::vector<char>& usable) {
    double max_u = 0, max_v = 0;
    for (size_t i = 0; i < uv.size(); ++i) {
      if (!usable[i]) continue;
      max_u = std::max(max_u, uv[i].x());
      max_v = std::max(max_v, uv[i].y());
    }
    nx_ = static_cast<int>(max_u / kCell) + 1;
    ny_ = static_cast<int>(max_v / kCell) + 1;
    start_.assign(static_cast<size_t>(nx_) * ny_ + 1, 0);
    auto cell = [&](const Eigen::Vector2d& p) {
      const int cx = std::clamp(static_cast<int>(p.x() / kCell), 0, nx_ - 1);
      const int cy = std::clamp(static_cast<int>(p.y() / kCell), 0, ny_ - 1);
      return cy * nx_ + cx;
    };
    for (size_t i = 0; i < uv.size(); ++i) {
      if (usable[i]) ++start_[cell(uv[i]) + 1];
    }
    for (size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
    items_.assign(start_.back(), 0);
    std::vector<int> fill(start_.begin(), start_.end() - 1);
    for (size_t i = 0; i < uv.size(); ++i) {
      if (usable[i]) items_[fill[cell(uv[i])]++] = static_cast<int>(i);
    }
  }

  // Calls f(blob) for every usable blob in the cells that the square of
  // half-width r about p touches.
  template <typename F>
  void ForEachNear(const Eigen::Vector2d& p, double r, F&& f) const {
    if (nx_ == 0) return;
    const int x0 = std::max(0, static_cast<int>(std::floor((p.x() - r) / kCell)));
    const int x1 = std::min(nx_ - 1, static_cast<int>(std::floor((p.x() + r) / kCell)));
    const int y0 = std::max(0, static_cast<int>(std::floor((p.y() - r) / kCell)));
    const int y1 = std::min(ny_ - 1, static_cast<int>(std::floor((p.y() + r) / kCell)));
    for (int cy = y0; cy <= y1; ++cy) {
      for (int cx = x0; cx <= x1; ++cx) {
        const int c = cy * nx_ + cx;
        for (int k = start_[c]; k < start_[c + 1]; ++k) f(items_[k]);
      }
    }
  }

 private:
  static constexpr double kCell = 32.0;
  int nx_ = 0, ny_ = 0;
  std::vector<int> start_, items_;
};

}  // namespace

void IdentifyOptions::Check() const {
  dot4.Check();
  if (!(gate_px > 0) || !(gate_no_intrinsics_px > 0) || !(seed_gate_factor >= 1) ||
      !(max_rms_px > 0) || !(max_rms_no_intrinsics_px > 0) ||
      min_confirming_targets < 0 || !(ambiguity_fraction > 0) ||
      !(max_view_angle_deg > 0 && max_view_angle_deg <= 90) ||
      !(min_focal_widths > 0) || !(max_focal_widths > min_focal_widths) ||
      !(coverage_grazing_view_deg > coverage_full_view_deg) ||
      !(coverage_grazing_weight > 0 && coverage_grazing_weight <= 1) ||
      !(split_gate_px > 0) || !(split_max_gate_px >= split_gate_px) ||
      !(split_max_sigma_px > 0) || !(split_min_amplitude_noise >= 0) ||
      !(max_size_ratio >= 1) || !(max_elongation_ratio >= 1)) {
    throw UsageError("identify options out of range");
  }
}

struct TargetIdentifier::Work {
  std::vector<char> usable;
  std::vector<Eigen::Vector2d> uv;      // measured, pixels
  std::vector<Eigen::Vector2d> affine;  // where tiles are affine: undistorted pixels
  std::vector<Dot4Reading> dot4;
  std::vector<Seed> seeds;
  BlobGrid grid;  // of the usable blobs
};

TargetIdentifier::TargetIdentifier(const std::vector<ObjectModel>& objects,
                                   const IdentifyOptions& options,
                                   const std::vector<std::string>& sources)
    : objects_(objects), options_(options), work_(new Work) {
  options_.Check();
  codebook_ = BuildCodeBook(objects_, sources);
  dot4_diameter_mm_.assign(Dot4Dictionary().size(), 0.0);
  for (size_t id = 0; id < codebook_.dot4.size(); ++id) {
    if (codebook_.dot4[id] >= 0) {
      dot4_diameter_mm_[id] = codebook_.tiles[codebook_.dot4[id]].dot_diameter_mm;
    }
  }
  if (codebook_.has_apriltag36h11 || codebook_.has_apriltag41h12) {
    apriltag_.reset(new AprilTagDecoder(
        codebook_.has_apriltag36h11, codebook_.has_apriltag41h12, options_.apriltag));
  }
}

TargetIdentifier::~TargetIdentifier() = default;

namespace {

// Everything the pose stage needs for one camera model.
class PoseNamer {
 public:
  PoseNamer(const std::vector<ObjectModel>& objects, const CodeBook& book,
            const IdentifyOptions& options, const Camera& camera, bool intrinsics,
            bool lens_known, double gate_px, double max_rms_px,
            const std::vector<Eigen::Vector2d>& uv, const std::vector<char>& usable,
            const std::vector<Blob>& blobs, const BlobGrid& grid)
      : objects_(objects),
        book_(book),
        options_(options),
        camera_(camera),
        intrinsics_(intrinsics),
        lens_known_(lens_known),
        params_(camera.Params()),
        gate_px_(gate_px),
        max_rms_px_(max_rms_px),
        uv_(uv),
        usable_(usable),
        blobs_(blobs),
        grid_(grid) {
    xn_.resize(uv.size());
    for (size_t i = 0; i < uv.size(); ++i) {
      if (usable[i]) xn_[i] = camera.ImageToNormalized(uv[i]);
    }
    cos_max_view_ = std::cos(options.max_view_angle_deg * M_PI / 180.0);
  }

  // Pose hypotheses of a seed (IPPE: up to two).
  std::vector<Rigid3d> SeedPoses(const Seed& seed) const {
    const CodedTile& tile = book_.tiles[seed.tile];
    const ObjectModel& object = objects_[tile.object];
    std::vector<cv::Point3d> X;
    std::vector<cv::Point2d> x;
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d& p = object.targets[tile.targets[k]].xyz;
      X.emplace_back(p.x(), p.y(), p.z());
      x.emplace_back(xn_[seed.blobs[k]].x(), xn_[seed.blobs[k]].y());
    }
    std::vector<cv::Mat> rvecs, tvecs;
    std::vector<double> errors;
    std::vector<Rigid3d> poses;
    try {
      cv::solvePnPGeneric(X, x, cv::Matx33d::eye(), cv::noArray(), rvecs, tvecs, false,
                          cv::SOLVEPNP_IPPE, cv::noArray(), cv::noArray(), errors);
    } catch (const cv::Exception&) {
      return poses;  // degenerate reading (near-collinear dots)
    }
    // OpenCV 4.6's IPPE can return poses that miss all four dots by tens of
    // pixels for a tile seen obliquely (its object-plane canonicalisation);
    // the iterative solver then gives the pose, and the reading stands or falls by it.
    if (!errors.empty() && errors[0] * camera_.fx > kIppeFailurePx) {
      cv::Mat rvec, tvec;
      // In pixel-sized units: the iterative solver (homography start, then
      // Levenberg-Marquardt) has tolerances in those.
      const double f = camera_.fx;
      std::vector<cv::Point2d> x_px;
      for (const cv::Point2d& p : x) x_px.emplace_back(f * p.x, f * p.y);
      const cv::Matx33d K(f, 0, 0, 0, f, 0, 0, 0, 1);
      try {
        if (cv::solvePnP(X, x_px, K, cv::noArray(), rvec, tvec, false,
                         cv::SOLVEPNP_ITERATIVE)) {
          rvecs.assign(1, rvec);
          tvecs.assign(1, tvec);
          errors.clear();
        }
      } catch (const cv::Exception&) {
        return poses;  // degenerate reading
      }
    }
    // The second IPPE solution is a real alternative only when it explains
    // the four dots about as well (errors are normalized; 1/fx is a pixel).
    if (rvecs.size() == 2 && errors.size() == 2 &&
        errors[1] * camera_.fx >
            std::max(kIppeAlternativePx, 3.0 * errors[0] * camera_.fx)) {
      rvecs.resize(1);
    }
    for (size_t s = 0; s < rvecs.size(); ++s) {
      const cv::Vec3d r(rvecs[s]), t(tvecs[s]);
      if (t[2] > 0) poses.push_back(FromRvecTvec(r, t));
    }
    return poses;
  }

  // Projects the targets of `object` that face the camera and are not
  // behind its own body; visible_ is 1 for those, 2 for targets only just
  // out of sight (beyond the view angle limit, up to grazing, or a sphere
  // seen at the body's edge), which are not sought but keep blobs near them
  // from being named.
  void Predict(const ObjectModel& object, const Rigid3d& T) {
    const size_t n = object.targets.size();
    predicted_.resize(n);
    size_px_.resize(n);
    minor_dir_.resize(n);
    visible_.assign(n, 0);
    view_cos_.assign(n, 1.0);
    target_gate_.assign(n, gate_px_);  // PredictAndSigmas sets each
    const Eigen::Matrix3d R = T.RotationMatrix();
    const Eigen::Vector3d eye_object = -(R.transpose() * T.translation);
    for (size_t t = 0; t < n; ++t) {
      const Target& target = object.targets[t];
      const Eigen::Vector3d X = R * target.xyz + T.translation;
      if (X.z() <= 1.0) continue;
      char state = 1;
      double c = 1.0;
      if (target.shape == TargetShape::kDisc) {
        c = -(R * target.normal).dot(X) / X.norm();
        if (c <= 0.02) continue;
        if (c < cos_max_view_) state = 2;
        view_cos_[t] = c;
      } else if (object.body) {
        if (object.body->Blocks(eye_object, target.xyz, kBodyShrinkMm)) continue;
        // Seen within kLimbMarginMm past the body's edge: hidden from a
        // slightly different pose (without intrinsics, a glint where such a
        // sphere, hidden, would be was named as it).
        if (object.body->Blocks(eye_object, target.xyz, -kLimbMarginMm)) {
          state = 2;
        }
      }
      double uv[2];
      if (!OpenCVProject(params_.data(), X.data(), uv)) continue;
      predicted_[t] = Eigen::Vector2d(uv[0], uv[1]);
      if (camera_.width > 0 && !camera_.IsInImage(predicted_[t], -gate_px_)) continue;
      const double major = camera_.fx * target.diameter_mm / X.z();
      size_px_[t] = Eigen::Vector2d(major, major * c);
      // A disc's image is foreshortened along the image of its normal.
      const Eigen::Vector3d n = R * target.normal;
      const Eigen::Vector2d tilt(n.x() - n.z() * X.x() / X.z(),
                                 n.y() - n.z() * X.y() / X.z());
      minor_dir_[t] = target.shape == TargetShape::kDisc && tilt.norm() > 1e-9
                          ? Eigen::Vector2d(tilt / tilt.norm())
                          : Eigen::Vector2d::Zero();
      visible_[t] = state;
    }
  }

  // The last Predict's images: centre, full axes (major, minor), the minor
  // axis's direction, and the state (0 unseen, 1 sought, 2 beyond the view
  // angle limit).
  const std::vector<Eigen::Vector2d>& predicted() const { return predicted_; }
  const std::vector<Eigen::Vector2d>& size_px() const { return size_px_; }
  const std::vector<Eigen::Vector2d>& minor_dir() const { return minor_dir_; }
  const std::vector<char>& visible() const { return visible_; }
  const std::vector<double>& prediction_sigma() const { return prediction_sigma_; }

  // 1-sigma (px, larger axis) of each predicted target's image from the
  // pose's covariance: the Gauss-Newton normal matrix of the matches with
  // residuals of rms_px.
  void PredictionSigmas(const ObjectModel& object, const Rigid3d& T,
                        const std::vector<int>& blob_of_target, double rms_px) {
    const Eigen::Matrix3d R = T.RotationMatrix();
    auto jacobian = [&](const Eigen::Vector3d& xyz, Eigen::Matrix<double, 2, 6>* J) {
      const Eigen::Vector3d X = R * xyz + T.translation;
      if (!(X.z() > 1e-6)) return false;
      *J = ProjectionJacobian(X);
      return true;
    };
    Eigen::Matrix<double, 6, 6> JtJ = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 2, 6> J;
    for (size_t t = 0; t < blob_of_target.size(); ++t) {
      if (blob_of_target[t] < 0 || !jacobian(object.targets[t].xyz, &J)) continue;
      JtJ += J.transpose() * J;
    }
    prediction_sigma_.assign(object.targets.size(),
                             std::numeric_limits<double>::infinity());
    // Information of the matches plus a weak prior (kPriorRotationRad,
    // kPriorTranslationMm): a face seen frontally leaves its tilt about its
    // own centre unmeasured to first order, and targets on that face are
    // still predicted to a fraction of a pixel, targets off it not at all.
    const double f = 0.5 * (camera_.fx + camera_.fy);
    const double noise = rms_px / f;  // normalized image units
    Eigen::Matrix<double, 6, 6> information = JtJ / (noise * noise);
    for (int k = 0; k < 3; ++k) {
      information(k, k) += 1.0 / (kPriorRotationRad * kPriorRotationRad);
      information(k + 3, k + 3) += 1.0 / (kPriorTranslationMm * kPriorTranslationMm);
    }
    const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(information);
    if (ldlt.info() != Eigen::Success) return;
    const Eigen::Matrix<double, 6, 6> C =
        ldlt.solve(Eigen::Matrix<double, 6, 6>::Identity());
    for (size_t t = 0; t < object.targets.size(); ++t) {
      if (!jacobian(object.targets[t].xyz, &J)) continue;
      prediction_sigma_[t] =
          f * std::sqrt(std::max(0.0, LargestEigenvalue(J * C * J.transpose())));
    }
  }

  // Predict, then PredictionSigmas from residuals of rms_px (at least
  // kMinPredictionRmsPx) and each sought target's gate (target_gate_):
  // `gate` and kPredictionSigmas sigmas in quadrature, at most the stage's.
  // Targets the pose does not predict to within the stage's gate over
  // kPredictionSigmas sigmas (far from the matched ones: an extrapolation)
  // get state 3 and are not sought: a blob in their gate could be anything.
  void PredictAndSigmas(const ObjectModel& object, const Rigid3d& T,
                        const std::vector<int>& match, double rms_px, double gate) {
    Predict(object, T);
    PredictionSigmas(object, T, match, std::max(rms_px, kMinPredictionRmsPx));
    target_gate_.assign(visible_.size(), gate);
    for (size_t t = 0; t < visible_.size(); ++t) {
      const double spread = kPredictionSigmas * prediction_sigma_[t];
      if (visible_[t] == 1 && spread > gate_px_) visible_[t] = 3;
      if (visible_[t] == 1)
        target_gate_[t] = std::min(std::hypot(spread, gate), gate_px_);
    }
  }

  // True when `grown` keeps every match of `base`.
  static bool Keeps(const std::vector<int>& grown, const std::vector<int>& base) {
    for (size_t t = 0; t < base.size(); ++t) {
      if (base[t] >= 0 && grown[t] != base[t]) return false;
    }
    return true;
  }

  // Gated, separated matching of the predictions (see identify.h); with
  // per_target, each target's gate is target_gate_ (PredictAndSigmas).
  int MatchPredictions(double gate_all, double separation,
                       std::vector<int>* blob_of_target, bool per_target = false) {
    const size_t n = predicted_.size();
    blob_of_target->assign(n, -1);
    candidate_.assign(n, {-1, 0.0});
    for (size_t t = 0; t < n; ++t) {
      if (visible_[t] != 1) continue;
      const double gate = per_target ? target_gate_[t] : gate_all;
      double d1 = std::numeric_limits<double>::infinity(), d2 = d1;
      int best = -1;
      const Eigen::Vector2d& p = predicted_[t];
      grid_.ForEachNear(p, gate + separation, [&](int b) {
        const double dx = uv_[b].x() - p.x();
        if (std::abs(dx) > gate + separation) return;
        const double dy = uv_[b].y() - p.y();
        if (std::abs(dy) > gate + separation) return;
        const double d = std::sqrt(dx * dx + dy * dy);
        if (d < d1) {
          d2 = d1;
          d1 = d;
          best = b;
        } else if (d < d2) {
          d2 = d;
        }
      });
      if (best >= 0 && d1 <= gate && d2 >= d1 + separation &&
          SizeAgrees(blobs_[best], size_px_[t])) {
        candidate_[t] = {best, d1};
      }
    }
    int count = 0;
    for (size_t t = 0; t < n; ++t) {
      const int b = candidate_[t].first;
      if (b < 0) continue;
      // No other predicted target as near to this blob, and none whose
      // image touches this one's (merged images have a centre between the
      // two: neither target's).
      bool alone = true;
      for (size_t o = 0; o < n && alone; ++o) {
        if (o == t || !visible_[o]) continue;
        const Eigen::Vector2d d = predicted_[o] - predicted_[t];
        const double gap = d.norm();
        alone = (predicted_[o] - uv_[b]).norm() >= candidate_[t].second + separation &&
                (gap > 1e-9 ? gap >= RadiusAlong(t, d / gap) + RadiusAlong(o, d / gap) +
                                         kMergeMarginPx
                            : false);
      }
      if (alone) {
        (*blob_of_target)[t] = b;
        ++count;
      }
    }
    return count;
  }

  // Gauss-Newton on the normalized reprojection error of the matches from
  // T (the pose is close: seeds come from IPPE); false when it fails.
  bool Refine(const ObjectModel& object, const std::vector<int>& blob_of_target,
              Rigid3d* T) {
    int m = 0;
    for (int b : blob_of_target) m += b >= 0;
    if (m < 4) return false;
    Eigen::Matrix3d R = T->RotationMatrix();
    Eigen::Vector3d t = T->translation;
    for (int it = 0; it < 6; ++it) {
      Eigen::Matrix<double, 6, 6> JtJ = Eigen::Matrix<double, 6, 6>::Zero();
      Eigen::Matrix<double, 6, 1> Jtr = Eigen::Matrix<double, 6, 1>::Zero();
      for (size_t k = 0; k < blob_of_target.size(); ++k) {
        const int b = blob_of_target[k];
        if (b < 0) continue;
        const Eigen::Vector3d X = R * object.targets[k].xyz + t;
        if (X.z() <= 1e-6) return false;
        const double iz = 1.0 / X.z();
        const Eigen::Vector2d r(X.x() * iz - xn_[b].x(), X.y() * iz - xn_[b].y());
        const Eigen::Matrix<double, 2, 6> J = ProjectionJacobian(X);
        JtJ += J.transpose() * J;
        Jtr += J.transpose() * r;
      }
      const Eigen::Matrix<double, 6, 1> delta = -JtJ.ldlt().solve(Jtr);
      if (!delta.allFinite()) return false;
      const Eigen::Vector3d w = delta.head<3>();
      const double angle = w.norm();
      const Eigen::Matrix3d dR =
          angle > 0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix()
                    : Eigen::Matrix3d::Identity();
      R = dR * R;
      t = dR * t + delta.tail<3>();
      if (delta.norm() < 1e-10 * std::max(1.0, t.norm())) break;
    }
    if (!(t.z() > 0)) return false;
    *T = Rigid3d::FromRotationTranslation(R, t);
    return true;
  }

  // Reprojection residuals of the matched targets: RMS (returned), the
  // largest (max_px) and how many (count). 1e9 if a target falls behind.
  double Residuals(const ObjectModel& object, const Rigid3d& T,
                   const std::vector<int>& blob_of_target, int* count = nullptr,
                   double* max_px = nullptr) const {
    double sum = 0, worst = 0;
    int n = 0;
    for (size_t t = 0; t < blob_of_target.size(); ++t) {
      const int b = blob_of_target[t];
      if (b < 0) continue;
      const Eigen::Vector3d X = T * object.targets[t].xyz;
      double uv[2];
      if (!OpenCVProject(params_.data(), X.data(), uv)) {
        if (max_px != nullptr) *max_px = 1e9;
        return 1e9;
      }
      const double d = (Eigen::Vector2d(uv[0], uv[1]) - uv_[b]).norm();
      sum += d * d;
      worst = std::max(worst, d);
      ++n;
    }
    if (count != nullptr) *count = n;
    if (max_px != nullptr) *max_px = worst;
    return n > 0 ? std::sqrt(sum / n) : 0.0;
  }

  // Seed pose -> refined pose and matches. False when it falls apart.
  bool Evaluate(const Seed& seed, const Rigid3d& T0, PoseResult* result) {
    const CodedTile& tile = book_.tiles[seed.tile];
    const ObjectModel& object = objects_[tile.object];
    Rigid3d T = T0;
    std::vector<int> match;
    // Wide to narrow; the separation is the stage's gate, so a rough pose
    // does not pick among close dots (a tile at a grazing view).
    const double gates[3] = {options_.seed_gate_factor * gate_px_, 2.0 * gate_px_,
                             gate_px_};
    for (double gate : gates) {
      Predict(object, T);
      if (MatchPredictions(gate, gate, &match) < 4) return false;
      if (!Refine(object, match, &T)) return false;
    }
    // Final matching at a gate the pose's own residuals justify.
    const double rms0 = Residuals(object, T, match);
    const double gate =
        std::clamp(options_.rms_gate_factor * rms0, 0.25 * gate_px_, gate_px_);
    PredictAndSigmas(object, T, match, rms0, gate);
    result->count = MatchPredictions(gate, gate_px_, &match, true);
    if (!lens_known_) result->count -= DropLocalOutliers(&match);
    // With the lens modelled, matches that their own leverage hides are
    // dropped (without it, the distortion the pose ignores makes correct
    // targets far from the rest look the same: 2% of the names went).
    Rigid3d T_loo = T;
    std::vector<std::pair<int, int>> dropped;
    if (lens_known_ && result->count > 4 &&
        DropLeveragedOutliers(object, &T_loo, &match, &dropped)) {
      // Matched again from the pose without them, at the usual gates: a
      // target they pulled away from its image finds it again, a dropped
      // match may not come back.
      T = T_loo;
      PredictAndSigmas(object, T, match, Residuals(object, T, match), gate);
      result->count = MatchPredictions(gate, gate_px_, &match, true);
      for (const auto& [t, b] : dropped) {
        if (match[t] != b) continue;
        match[t] = -1;
        --result->count;
      }
    }
    if (result->count < 4) return false;
    result->T_camera_object = T;
    result->rms_px = Residuals(object, T, match);
    result->seed_tile = seed.tile;
    result->blob_of_target = std::move(match);
    result->confirming = Confirming(*result);
    // Targets in view, weighted by how surely they would be detected (see
    // IdentifyOptions::coverage_grazing_weight); state 3, imprecise and not
    // sought, counts too.
    result->sought = 0;
    for (size_t t = 0; t < visible_.size(); ++t) {
      if (visible_[t] != 1 && visible_[t] != 3) continue;
      result->sought += lens_known_ ? CoverageWeight(view_cos_[t]) : 1.0;
    }
    return true;
  }

  // A match of much leverage (a sphere far from the tiles) pulls the pose
  // towards itself, so a distractor where its target's image is missing can
  // sit inside its gate with a small residual, and inflate the others'. The
  // match whose leave-one-out residual ((I - H_ii)^-1 e_i, H_ii = J_i
  // (J^T J)^-1 J_i^T: what the pose fitted without it predicts) is largest
  // against its own spread is refitted without: it is dropped when its
  // residual from that pose exceeds kLeaveOneOutSigmas robust sigmas of the
  // other residuals (their median), widened by its prediction's spread
  // sqrt(1 + J_i C J_i^T). Repeats while one is dropped, up to
  // kLeaveOneOutRounds times; *T is the pose without them, *dropped their
  // targets and blobs. False when none was.
  bool DropLeveragedOutliers(const ObjectModel& object, Rigid3d* T,
                             std::vector<int>* match,
                             std::vector<std::pair<int, int>>* dropped) {
    const double f = 0.5 * (camera_.fx + camera_.fy);
    const double min_sigma = kMinPredictionRmsPx / std::sqrt(2.0) / f;
    // Residuals and Jacobians of the matches at pose T, their normal matrix.
    struct Fit {
      std::vector<int> matched;
      std::vector<Eigen::Matrix<double, 2, 6>> J;
      std::vector<Eigen::Vector2d> e;
      Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt;
      double sigma = 0;  // robust, per axis, normalized units
    };
    auto linearize = [&](const Rigid3d& pose, const std::vector<int>& m, Fit* fit) {
      const Eigen::Matrix3d R = pose.RotationMatrix();
      Eigen::Matrix<double, 6, 6> JtJ = Eigen::Matrix<double, 6, 6>::Zero();
      std::vector<double> norms;
      for (size_t t = 0; t < m.size(); ++t) {
        if (m[t] < 0) continue;
        const Eigen::Vector3d X = R * object.targets[t].xyz + pose.translation;
        if (!(X.z() > 1e-6)) return false;
        fit->matched.push_back(static_cast<int>(t));
        fit->J.push_back(ProjectionJacobian(X));
        fit->e.push_back(xn_[m[t]] - X.head<2>() / X.z());
        JtJ += fit->J.back().transpose() * fit->J.back();
        norms.push_back(fit->e.back().norm());
      }
      if (norms.size() <= 4) return false;
      fit->ldlt.compute(JtJ);
      if (fit->ldlt.info() != Eigen::Success) return false;
      std::nth_element(norms.begin(), norms.begin() + norms.size() / 2, norms.end());
      // The median length of a 2-D Gaussian residual is 1.1774 sigmas.
      fit->sigma = std::max(norms[norms.size() / 2] / 1.1774, min_sigma);
      return true;
    };
    dropped->clear();
    for (int round = 0; round < kLeaveOneOutRounds; ++round) {
      Fit fit;
      if (!Refine(object, *match, T) || !linearize(*T, *match, &fit)) break;
      // The leave-one-out residual against its spread, (I - H_ii)^-1 e_i
      // times sqrt(1 - h_ii), to first order e_i / sqrt(1 - h_ii), h_ii the
      // largest leverage (at most 0.99).
      int worst = -1;
      double worst_score = 0;
      for (size_t i = 0; i < fit.matched.size(); ++i) {
        const Eigen::Matrix2d H = fit.J[i] * fit.ldlt.solve(fit.J[i].transpose());
        const double h = std::clamp(LargestEigenvalue(H), 0.0, 0.99);
        const double score = fit.e[i].norm() / std::sqrt(1.0 - h);
        if (score > worst_score) {
          worst_score = score;
          worst = fit.matched[i];
        }
      }
      if (worst < 0) break;
      std::vector<int> without = *match;
      without[worst] = -1;
      Rigid3d T_without = *T;
      Fit rest;
      if (!Refine(object, without, &T_without) || !linearize(T_without, without, &rest))
        break;
      const Eigen::Vector3d X = T_without * object.targets[worst].xyz;
      if (!(X.z() > 1e-6)) break;
      const Eigen::Matrix<double, 2, 6> J = ProjectionJacobian(X);
      const double spread = std::sqrt(
          1.0 + std::max(0.0, LargestEigenvalue(J * rest.ldlt.solve(J.transpose()))));
      const Eigen::Vector2d e = xn_[(*match)[worst]] - X.head<2>() / X.z();
      if (e.norm() <= kLeaveOneOutSigmas * rest.sigma * spread) break;
      dropped->emplace_back(worst, (*match)[worst]);
      *match = std::move(without);
      *T = T_without;
    }
    return !dropped->empty();
  }

  // Without intrinsics the gate is wide for the unmodelled distortion, which
  // varies smoothly across the image: a match whose residual departs from
  // the mean residual of its kLocalNeighbours nearest matched targets by more
  // than kLocalGatePx, plus kLocalGatePerPx times their mean distance (a
  // glint on a dot, a distractor where a target is missing) is dropped. (A
  // fixed 1 px dropped spheres of the cube far from its tiles in the
  // independent renders.) Returns how many were.
  int DropLocalOutliers(std::vector<int>* match) const {
    std::vector<int> matched;
    for (size_t t = 0; t < match->size(); ++t) {
      if ((*match)[t] >= 0) matched.push_back(static_cast<int>(t));
    }
    if (static_cast<int>(matched.size()) <= kLocalNeighbours) return 0;
    std::vector<Eigen::Vector2d> residual(match->size(), Eigen::Vector2d::Zero());
    for (int t : matched) residual[t] = uv_[(*match)[t]] - predicted_[t];
    std::vector<int> outliers;
    std::vector<std::pair<double, int>> near;
    for (int t : matched) {
      near.clear();
      for (int o : matched) {
        if (o != t) near.emplace_back((predicted_[o] - predicted_[t]).squaredNorm(), o);
      }
      std::partial_sort(near.begin(), near.begin() + kLocalNeighbours, near.end());
      Eigen::Vector2d local = Eigen::Vector2d::Zero();
      double reach = 0;
      for (int k = 0; k < kLocalNeighbours; ++k) {
        local += residual[near[k].second];
        reach += std::sqrt(near[k].first);
      }
      local /= kLocalNeighbours;
      reach /= kLocalNeighbours;
      if ((residual[t] - local).norm() > kLocalGatePx + kLocalGatePerPx * reach)
        outliers.push_back(t);
    }
    for (int t : outliers) (*match)[t] = -1;
    return static_cast<int>(outliers.size());
  }

  // Weight of a target seen at acos(cos_view) in the coverage: 1 up to
  // coverage_full_view_deg, falling linearly to coverage_grazing_weight at
  // coverage_grazing_view_deg and beyond.
  double CoverageWeight(double cos_view) const {
    const double deg = std::acos(std::clamp(cos_view, -1.0, 1.0)) * 180.0 / M_PI;
    const double w = options_.coverage_grazing_weight;
    const double x =
        (deg - options_.coverage_full_view_deg) /
        (options_.coverage_grazing_view_deg - options_.coverage_full_view_deg);
    return 1.0 - (1.0 - w) * std::clamp(x, 0.0, 1.0);
  }

  // Matched targets of r outside its seed tile.
  int Confirming(const PoseResult& r) const {
    const std::vector<int>& seed_targets = book_.tiles[r.seed_tile].targets;
    int confirming = 0;
    for (size_t t = 0; t < r.blob_of_target.size(); ++t) {
      confirming += r.blob_of_target[t] >= 0 &&
                    std::find(seed_targets.begin(), seed_targets.end(),
                              static_cast<int>(t)) == seed_targets.end();
    }
    return confirming;
  }

  bool Accepted(const PoseResult& r) const {
    if (!(r.rms_px <= max_rms_px_ && r.count >= options_.min_coverage * r.sought))
      return false;
    if (options_.name_unconfirmed_tiles) return true;
    if (!intrinsics_) {
      // Without intrinsics the focal length is fitted to the same matches
      // that confirm the pose, so a wrong pose (a mirror or rotation of a
      // symmetric constellation) can fit a few targets; it must be confirmed
      // by a second tile reading or by many targets.
      return (r.tiles >= 2 && r.confirming >= options_.min_confirming_targets) ||
             r.confirming >= options_.min_confirming_no_intrinsics;
    }
    return r.confirming >= options_.min_confirming_targets;
  }

  // Tile readings of the object whose four blobs the matches name alike.
  int TilesAgreeing(int object_index, const std::vector<Seed>& seeds,
                    const std::vector<int>& blob_of_target) const {
    int agreeing = 0;
    for (const Seed& seed : seeds) {
      const CodedTile& tile = book_.tiles[seed.tile];
      if (tile.object != object_index) continue;
      bool same = true;
      for (int k = 0; k < 4 && same; ++k)
        same = blob_of_target[tile.targets[k]] == seed.blobs[k];
      agreeing += same;
    }
    return agreeing;
  }

  // Best accepted pose of an object from its seeds; false when there is none
  // or it is ambiguous. When none is accepted, the poses that fit their
  // matches but lack confirmation or coverage go to *unconfirmed (if given).
  bool NameObject(int object_index, const std::vector<Seed>& seeds, PoseResult* best,
                  std::vector<PoseResult>* unconfirmed = nullptr) {
    std::vector<PoseResult> accepted;
    for (const Seed& seed : seeds) {
      if (book_.tiles[seed.tile].object != object_index) continue;
      // A seed the best pose so far already explains would only find it again.
      if (!accepted.empty()) {
        const PoseResult& top = *std::max_element(
            accepted.begin(), accepted.end(),
            [](const PoseResult& a, const PoseResult& b) { return a.count < b.count; });
        bool explained = true;
        for (int k = 0; k < 4 && explained; ++k) {
          explained =
              top.blob_of_target[book_.tiles[seed.tile].targets[k]] == seed.blobs[k];
        }
        if (explained) continue;
      }
      for (const Rigid3d& T0 : SeedPoses(seed)) {
        PoseResult r;
        const bool ok = Evaluate(seed, T0, &r);
        if (ok && r.rms_px <= max_rms_px_) {
          r.tiles = TilesAgreeing(object_index, seeds, r.blob_of_target);
          r.accepted = Accepted(r);
          accepted.push_back(std::move(r));
        }
      }
    }
    // The best accepted pose; every other fitting pose competes with it.
    int top = -1;
    for (size_t i = 0; i < accepted.size(); ++i) {
      if (!accepted[i].accepted) continue;
      if (top < 0 || accepted[i].count > accepted[top].count ||
          (accepted[i].count == accepted[top].count &&
           accepted[i].rms_px < accepted[top].rms_px)) {
        top = static_cast<int>(i);
      }
    }
    if (top < 0) {
      if (unconfirmed != nullptr) *unconfirmed = std::move(accepted);
      return false;
    }
    // Targets that a competing pose, agreeing on every name it gives, does
    // not match where the best pose does.
    std::vector<char> disputed(accepted[top].blob_of_target.size(), 0);
    bool any_disputed = false;
    for (size_t i = 0; i < accepted.size(); ++i) {
      if (static_cast<int>(i) == top ||
          accepted[i].count < options_.ambiguity_fraction * accepted[top].count) {
        continue;
      }
      // A competing pose: names that conflict, or a pose that does not
      // reproduce the best one's matches.
      if (Conflicts(accepted[i].blob_of_target, accepted[top].blob_of_target))
        return false;
      // A pose that matches fewer targets, all matched by the best one too,
      // and fits them much worse than the best pose does is the other
      // branch of a planar pose ambiguity (a face of tiles seen at a
      // moderate angle), not a rival.
      if (accepted[i].count < accepted[top].count &&
          Keeps(accepted[top].blob_of_target, accepted[i].blob_of_target)) {
        const double rms_best =
            Residuals(objects_[object_index], accepted[top].T_camera_object,
                      accepted[i].blob_of_target);
        if (accepted[i].rms_px > kRivalRmsRatio * std::max(rms_best, kMinFitRmsPx))
          continue;
      }
      double worst_px = 0;
      Residuals(objects_[object_index], accepted[i].T_camera_object,
                accepted[top].blob_of_target, nullptr, &worst_px);
      if (worst_px > 2 * gate_px_) {
        for (size_t t = 0; t < disputed.size(); ++t) {
          if (accepted[top].blob_of_target[t] >= 0 &&
              accepted[i].blob_of_target[t] != accepted[top].blob_of_target[t]) {
            disputed[t] = 1;
            any_disputed = true;
          }
        }
      }
    }
    if (any_disputed) {
      // Both poses name the remaining blobs alike: those names stand, on the
      // best pose refitted to them, if they are still accepted on their own.
      PoseResult& r = accepted[top];
      for (size_t t = 0; t < disputed.size(); ++t) {
        if (disputed[t]) r.blob_of_target[t] = -1;
      }
      const ObjectModel& object = objects_[object_index];
      if (!Refine(object, r.blob_of_target, &r.T_camera_object)) return false;
      r.rms_px = Residuals(object, r.T_camera_object, r.blob_of_target, &r.count);
      r.confirming = Confirming(r);
      r.tiles = TilesAgreeing(object_index, seeds, r.blob_of_target);
      r.disputed = std::move(disputed);
      if (!Accepted(r)) return false;
    }
    *best = std::move(accepted[top]);
    return true;
  }

  // Number of targets of `object` that match a blob under pose T at a
  // gate, counting nearest blobs only (the focal-length search).
  int CountAgreeing(const ObjectModel& object, const Rigid3d& T, double gate) {
    Predict(object, T);
    int count = 0;
    const double g2 = gate * gate;
    for (size_t t = 0; t < predicted_.size(); ++t) {
      if (visible_[t] != 1) continue;
      bool found = false;
      grid_.ForEachNear(predicted_[t], gate, [&](int b) {
        found = found || (uv_[b] - predicted_[t]).squaredNorm() <= g2;
      });
      count += found;
    }
    return count;
  }

  // Half-extent of target t's predicted image along the unit direction u.
  double RadiusAlong(size_t t, const Eigen::Vector2d& u) const {
    const double a = 0.5 * size_px_[t].x(), b = std::max(0.5 * size_px_[t].y(), 1e-3);
    if (minor_dir_[t].isZero()) return a;
    const double c = u.dot(minor_dir_[t]);
    return 1.0 / std::sqrt(c * c / (b * b) + (1.0 - c * c) / (a * a));
  }

  // A blob's size against a target's predicted image (major, minor axes);
  // blurred small images are larger, hence the slack.
  bool SizeAgrees(const Blob& blob, const Eigen::Vector2d& predicted) const {
    const double r = options_.max_size_ratio, s = options_.size_slack_px;
    auto agrees = [&](double measured, double expected) {
      if (!(measured > 0)) return true;  // the detector gave no size
      const double q = (measured + s) / (expected + s);
      return q <= r && q * r >= 1.0;
    };
    const double major = blob.major_px > 0 ? blob.major_px : blob.diameter_px;
    const double minor = blob.minor_px > 0 ? blob.minor_px : blob.diameter_px;
    if (!agrees(major, predicted.x()) || !agrees(minor, predicted.y())) return false;
    if (!(blob.major_px > 0) || !(blob.minor_px > 0)) return true;  // no axes given
    // The prediction blurred (kElongationBlurPx in quadrature): thin
    // images are measured wider than their geometric width.
    const double b2 = kElongationBlurPx * kElongationBlurPx;
    const double q = ((minor + s) / (major + s)) /
                     ((std::sqrt(predicted.y() * predicted.y() + b2) + s) /
                      (std::sqrt(predicted.x() * predicted.x() + b2) + s));
    return q <= options_.max_elongation_ratio &&
           q * options_.max_elongation_ratio >= 1.0;
  }

  static bool Conflicts(const std::vector<int>& a, const std::vector<int>& b) {
    for (size_t t = 0; t < a.size(); ++t) {
      if (a[t] < 0 || b[t] < 0) continue;
      if (a[t] != b[t]) return true;
    }
    for (size_t t = 0; t < a.size(); ++t) {
      if (a[t] < 0) continue;
      for (size_t o = 0; o < b.size(); ++o) {
        if (o != t && b[o] == a[t]) return true;
      }
    }
    return false;
  }

 private:
  const std::vector<ObjectModel>& objects_;
  const CodeBook& book_;
  const IdentifyOptions& options_;
  const Camera& camera_;
  bool intrinsics_;  // accepted as with intrinsics (given, or focal established)
  bool lens_known_;  // the camera's intrinsics were given (distortion modelled)
  std::array<double, Camera::kNumParams> params_;
  double gate_px_, max_rms_px_;
  const std::vector<Eigen::Vector2d>& uv_;
  const std::vector<char>& usable_;
  const std::vector<Blob>& blobs_;
  const BlobGrid& grid_;
  std::vector<Eigen::Vector2d> xn_;
  double cos_max_view_ = 0;
  std::vector<Eigen::Vector2d> predicted_;
  std::vector<Eigen::Vector2d> size_px_;    // predicted major, minor axis
  std::vector<Eigen::Vector2d> minor_dir_;  // image direction of a disc's minor axis
  std::vector<char> visible_;
  std::vector<double> view_cos_;  // cosine of each target's view angle (1: spheres)
  std::vector<double> prediction_sigma_;
  std::vector<double> target_gate_;
  std::vector<std::pair<int, double>> candidate_;
};

// Runs the pose stage for every object; results[o].count == 0 when object o
// is not named, and then (*unconfirmed)[o] holds its poses that fit but
// lack confirmation (if unconfirmed is given).
std::vector<PoseResult> NameAllObjects(
    PoseNamer& namer, size_t num_objects, const std::vector<Seed>& seeds,
    std::vector<std::vector<PoseResult>>* unconfirmed = nullptr) {
  std::vector<PoseResult> results(num_objects);
  if (unconfirmed != nullptr) unconfirmed->assign(num_objects, {});
  for (size_t o = 0; o < num_objects; ++o) {
    PoseResult r;
    if (namer.NameObject(static_cast<int>(o), seeds, &r,
                         unconfirmed != nullptr ? &(*unconfirmed)[o] : nullptr)) {
      results[o] = std::move(r);
    }
  }
  return results;
}

// True when target t of object o, at its pose in results, is seen through
// (or within its radius and kLimbMarginMm of) the body of another object
// with a pose in results.
bool HiddenByOthers(const std::vector<ObjectModel>& objects,
                    const std::vector<PoseResult>& results, int o, int t) {
  const Target& target = objects[o].targets[t];
  const Eigen::Vector3d X = results[o].T_camera_object * target.xyz;
  for (size_t p = 0; p < results.size(); ++p) {
    if (static_cast<int>(p) == o || results[p].count == 0 || !objects[p].body) continue;
    const Rigid3d T_p_camera = results[p].T_camera_object.Inverse();
    if (objects[p].body->Blocks(T_p_camera.translation, T_p_camera * X,
                                -(0.5 * target.diameter_mm + kLimbMarginMm))) {
      return true;
    }
  }
  return false;
}

// Owner of each of n blobs: the object whose result matches it, -2 when two
// do, -1 when none.
std::vector<int> BlobOwners(const std::vector<PoseResult>& results, size_t n) {
  std::vector<int> owner(n, -1);
  for (size_t o = 0; o < results.size(); ++o) {
    for (int b : results[o].blob_of_target) {
      if (b >= 0)
        owner[b] = owner[b] == -1 || owner[b] == static_cast<int>(o)
                       ? static_cast<int>(o)
                       : -2;
    }
  }
  return owner;
}

// True when the targets of `object` that stage 4 measured (split_names,
// "object/target"), added to those pose r matches, make up its
// confirmation (outside its seed tile) and coverage.
bool ConfirmedByFitsOf(const ObjectModel& object, const CodedTile& seed_tile,
                       const PoseResult& r, const std::vector<std::string>& split_names,
                       const IdentifyOptions& options) {
  const std::string prefix = object.name + "/";
  int measured = 0, outside = 0;
  for (const std::string& name : split_names) {
    if (name.rfind(prefix, 0) != 0) continue;
    const int t = object.FindTarget(name.substr(prefix.size()));
    if (t < 0 || r.blob_of_target[t] >= 0) continue;
    ++measured;
    outside += std::find(seed_tile.targets.begin(), seed_tile.targets.end(), t) ==
               seed_tile.targets.end();
  }
  return r.confirming + outside >= options.min_confirming_targets &&
         r.count + measured >= options.min_coverage * r.sought;
}

bool CanHostMerged(const Blob& blob) {
  return blob.reject == RejectReason::kNone || blob.reject == RejectReason::kMerged ||
         blob.reject == RejectReason::kLowFill ||
         blob.reject == RejectReason::kElongated;
}

// A target image the named objects' poses predict.
struct PredictedTarget {
  int object = 0, target = 0;
  char state = 0;  // 1 sought, 2 beyond the view angle limit (not named)
  int blob = -1;   // the blob named after it, -1 when none
  Eigen::Vector2d uv, size_px, minor_dir;
  Eigen::Vector2d offset = Eigen::Vector2d::Zero();  // local residual of its object
  double gate = 0;
};

// 4. Targets merged with a neighbour's image, or too thin and faint for the
// detector's shape tests (film seen near grazing). A sought target of a
// named object without a blob of its own whose prediction falls inside a
// blob that carries no name, together with every other predicted image
// there, is measured by fitting the predicted ellipses to the pixels
// (DeblendImages).
// The fit must explain the pixels (residuals near the noise) and put every
// image it measures (a plausible amplitude, a precise centre) where it was
// predicted (within its gate, after the local offset of the object's
// matched targets nearby), or nothing in that blob is named. The new blobs
// go to *added with their names; the blobs they split, to *split.
void SplitMergedImages(const Image& image, PoseNamer& namer,
                       const std::vector<ObjectModel>& objects,
                       const std::vector<PoseResult>& results,
                       const std::vector<Blob>& blobs, const std::vector<int>& owner,
                       const IdentifyOptions& options, double min_contrast,
                       std::vector<Blob>* added, std::vector<std::string>* added_names,
                       std::vector<int>* split) {
  const double split_min_contrast =
      min_contrast * options.split_min_contrast_dn / options.min_contrast_dn;
  const double hostless_min_contrast =
      min_contrast * options.split_hostless_min_contrast_dn / options.min_contrast_dn;
  std::vector<PredictedTarget> preds;
  for (size_t o = 0; o < results.size(); ++o) {
    if (results[o].count == 0) continue;
    namer.Predict(objects[o], results[o].T_camera_object);
    namer.PredictionSigmas(objects[o], results[o].T_camera_object,
                           results[o].blob_of_target,
                           std::max(results[o].rms_px, kMinSplitPredictionRmsPx));
    const size_t first = preds.size();
    for (size_t t = 0; t < objects[o].targets.size(); ++t) {
      if (namer.visible()[t] == 0) continue;
      // Not sought where the pose does not predict it precisely (kept in
      // the blends as light, state 2).
      PredictedTarget p;
      p.object = static_cast<int>(o);
      p.target = static_cast<int>(t);
      p.state = namer.visible()[t];
      p.gate = std::hypot(options.split_gate_px,
                          kPredictionSigmas * namer.prediction_sigma()[t]);
      if (p.state == 1 &&
          kPredictionSigmas * namer.prediction_sigma()[t] > options.split_max_gate_px) {
        p.state = 2;
      }
      // Targets a rival pose places elsewhere are not named here either,
      // nor those another object hides (2b).
      if (p.state == 1 && !results[o].disputed.empty() && results[o].disputed[t])
        p.state = 2;
      if (p.state == 1 &&
          HiddenByOthers(objects, results, static_cast<int>(o), static_cast<int>(t)))
        p.state = 2;
      const int b = results[o].blob_of_target[t];
      p.blob = b >= 0 && owner[b] == static_cast<int>(o) ? b : -1;
      p.uv = namer.predicted()[t];
      p.size_px = namer.size_px()[t];
      p.minor_dir = namer.minor_dir()[t];
      preds.push_back(p);
    }
    // The local offset: mean residual of the three nearest matched targets
    // (the lens distortion a camera without intrinsics ignores, mostly).
    for (size_t i = first; i < preds.size(); ++i) {
      if (preds[i].blob >= 0) continue;
      std::vector<std::pair<double, Eigen::Vector2d>> near;
      for (size_t j = first; j < preds.size(); ++j) {
        if (preds[j].blob < 0) continue;
        const Blob& b = blobs[preds[j].blob];
        near.emplace_back((preds[j].uv - preds[i].uv).squaredNorm(),
                          Eigen::Vector2d(b.u, b.v) - preds[j].uv);
      }
      const size_t m = std::min<size_t>(3, near.size());
      std::partial_sort(near.begin(), near.begin() + m, near.end(),
                        [](const auto& a, const auto& b) { return a.first < b.first; });
      for (size_t k = 0; k < m; ++k) preds[i].offset += near[k].second / m;
    }
  }
  // Hosts: unnamed blobs holding a sought, unmatched prediction.
  std::vector<int> candidates, hosts;
  for (size_t b = 0; b < blobs.size(); ++b) {
    if (owner[b] == -1 && CanHostMerged(blobs[b]))
      candidates.push_back(static_cast<int>(b));
  }
  for (const PredictedTarget& p : preds) {
    if (p.state != 1 || p.blob >= 0) continue;
    const Eigen::Vector2d at = p.uv + p.offset;
    for (int b : candidates) {
      if (!InsideBlob(blobs[b], at.x(), at.y(), 0.5)) continue;
      if (std::find(hosts.begin(), hosts.end(), static_cast<int>(b)) == hosts.end())
        hosts.push_back(static_cast<int>(b));
    }
  }
  std::vector<char> used(preds.size(), 0);
  // Fits the predicted images of `group` (with the other blobs reaching into
  // their window) and names them when the fit passes; true if it did.
  auto fit_and_name = [&](const std::vector<int>& group, int host, double background,
                          double noise, bool free_scale) {
    std::vector<BlendImage> images;
    for (int i : group) {
      BlendImage im;
      im.uv = preds[i].uv + preds[i].offset;
      im.major_px = preds[i].size_px.x();
      im.minor_px = preds[i].size_px.y();
      if (preds[i].minor_dir.norm() > 0) im.minor_dir = preds[i].minor_dir;
      images.push_back(im);
    }
    // Other blobs reaching into the window are fitted too (with their own
    // moments), so their light is not taken for the targets'.
    double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
    for (const BlendImage& im : images) {
      const double r = 0.5 * im.major_px + 4.0;
      x0 = std::min(x0, im.uv.x() - r);
      x1 = std::max(x1, im.uv.x() + r);
      y0 = std::min(y0, im.uv.y() - r);
      y1 = std::max(y1, im.uv.y() + r);
    }
    for (size_t b = 0; b < blobs.size(); ++b) {
      if (static_cast<int>(b) == host || blobs[b].reject == RejectReason::kHotPixel)
        continue;
      const Blob& o = blobs[b];
      // Without a host, fragments of the target's own faint image (rejected
      // as too small or faint) are its light.
      bool own = false;
      for (size_t k = 0; host < 0 && k < group.size() && !own; ++k)
        own = InsideBlob(o, images[k].uv.x(), images[k].uv.y(), 0.5);
      if (own) continue;
      const double r = 0.5 * o.major_px;
      if (o.u + r < x0 || o.u - r > x1 || o.v + r < y0 || o.v - r > y1) continue;
      BlendImage im;
      im.uv = Eigen::Vector2d(o.u, o.v);
      im.major_px = std::max(1.0, o.major_px - 1.5);
      im.minor_px = std::max(1.0, o.minor_px - 1.5);
      const double a = o.angle_deg * M_PI / 180.0;
      im.minor_dir = Eigen::Vector2d(-std::sin(a), std::cos(a));
      im.context = true;
      images.push_back(im);
    }
    const DeblendResult fit = DeblendImages(image, images, background, noise);
    if (!fit.ok) return false;
    // Without a blob, nothing but the fit says the light has the predicted
    // shape: its common scale must stay near 1.
    const bool scale_bad =
        !free_scale && std::abs(std::log(fit.scale)) > std::log(kHostlessMaxScale);
    double top = 0;
    for (size_t k = 0; k < group.size(); ++k) top = std::max(top, fit.amplitude[k]);
    bool good = !scale_bad && fit.rms <= options.split_max_rms_noise * fit.noise +
                                             options.split_max_rms_fraction * top;
    // Each sought image is measured when its light is clear enough; one
    // measured away from its prediction means the model is wrong, and
    // nothing is named.
    std::vector<char> measured(group.size(), 0);
    int n_measured = 0;
    for (size_t k = 0; k < group.size() && good; ++k) {
      const PredictedTarget& p = preds[group[k]];
      if (p.state != 1) continue;
      measured[k] = fit.amplitude[k] >= options.split_min_amplitude * top &&
                    fit.amplitude[k] >= options.split_min_amplitude_noise * fit.noise &&
                    fit.peak[k] >= split_min_contrast &&
                    fit.sigma_px[k] <= options.split_max_sigma_px;
      n_measured += measured[k];
      if (measured[k]) good = (fit.uv[k] - images[k].uv).norm() <= p.gate;
    }
    if (!good || n_measured == 0) return false;
    for (size_t k = 0; k < group.size(); ++k) {
      const PredictedTarget& p = preds[group[k]];
      used[group[k]] = 1;
      if (!measured[k]) continue;
      Blob b;
      b.u = fit.uv[k].x();
      b.v = fit.uv[k].y();
      b.sigma_px = fit.sigma_px[k];
      b.major_px = fit.scale * p.size_px.x();
      b.minor_px = fit.scale * p.size_px.y();
      b.diameter_px = std::sqrt(b.major_px * b.minor_px);
      const Eigen::Vector2d major_dir(-images[k].minor_dir.y(),
                                      images[k].minor_dir.x());
      b.angle_deg = std::atan2(major_dir.y(), major_dir.x()) * 180.0 / M_PI;
      b.background = fit.background;
      b.peak = fit.background + fit.peak[k];
      b.flux = fit.amplitude[k] * M_PI * 0.25 * b.major_px * b.minor_px;
      b.noise = noise;
      b.saturated = host >= 0 && blobs[host].saturated;
      b.quality = 0.5;
      b.deblended = true;
      added->push_back(b);
      added_names->push_back(objects[p.object].name + "/" +
                             objects[p.object].targets[p.target].name);
    }
    return true;
  };
  for (int h : hosts) {
    const Blob& host = blobs[h];
    std::vector<int> group;
    for (size_t i = 0; i < preds.size(); ++i) {
      if (preds[i].blob >= 0) continue;
      if (InsideBlob(host, preds[i].uv.x() + preds[i].offset.x(),
                     preds[i].uv.y() + preds[i].offset.y(), 0.5))
        group.push_back(static_cast<int>(i));
    }
    if (group.empty()) continue;
    bool clash = false;
    for (int i : group) clash = clash || used[i];
    if (clash) continue;
    if (fit_and_name(group, h, host.background, std::max(host.noise, 0.5), true))
      split->push_back(h);
  }
  // Sought images in no blob that could hold them, nor in a named one:
  // film too faint (at a steep entrance angle) for the detector to make a
  // component of it. The fit at the predicted place and shape, with the
  // background and noise of the object's nearest matched target, decides.
  if (!options.split_hostless) return;
  auto in_some_blob = [&](const Eigen::Vector2d& at) {
    for (size_t b = 0; b < blobs.size(); ++b) {
      if ((owner[b] >= 0 || CanHostMerged(blobs[b])) &&
          InsideBlob(blobs[b], at.x(), at.y(), 0.5))
        return true;
    }
    for (const Blob& b : *added) {
      if (InsideBlob(b, at.x(), at.y(), 0.5)) return true;
    }
    return false;
  };
  for (size_t i = 0; i < preds.size(); ++i) {
    const PredictedTarget& p = preds[i];
    if (p.state != 1 || p.blob >= 0 || used[i] || in_some_blob(p.uv + p.offset))
      continue;
    // Its neighbours' images that touch it, and lie in no blob either, are
    // fitted with it (a blob's light is fitted as that blob).
    std::vector<int> group = {static_cast<int>(i)};
    for (size_t j = 0; j < preds.size(); ++j) {
      if (j == i || preds[j].blob >= 0 || used[j] ||
          in_some_blob(preds[j].uv + preds[j].offset))
        continue;
      const double reach =
          0.5 * (p.size_px.x() + preds[j].size_px.x()) + kMergeMarginPx;
      if ((preds[j].uv - p.uv).norm() <= reach) group.push_back(static_cast<int>(j));
    }
    int nearest = -1;
    double nearest_d2 = 1e18;
    for (const PredictedTarget& q : preds) {
      if (q.object != p.object || q.blob < 0) continue;
      const double d2 = (q.uv - p.uv).squaredNorm();
      if (d2 < nearest_d2) {
        nearest_d2 = d2;
        nearest = q.blob;
      }
    }
    if (nearest < 0) continue;
    // A fit is worth trying only where some pixel of the predicted image
    // rises the contrast a fit must reach above the background.
    const double background = blobs[nearest].background;
    const Eigen::Vector2d at = p.uv + p.offset;
    const double r = 0.5 * p.size_px.x() + 1.0;
    double brightest = 0;
    const int y0 = std::max(0, static_cast<int>(std::floor(at.y() - r)));
    const int y1 = std::min(image.height - 1, static_cast<int>(std::ceil(at.y() + r)));
    const int x0 = std::max(0, static_cast<int>(std::floor(at.x() - r)));
    const int x1 = std::min(image.width - 1, static_cast<int>(std::ceil(at.x() + r)));
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        const size_t k = static_cast<size_t>(y) * image.width + x;
        brightest = std::max(brightest, image.bits == 8 ? double(image.data8[k])
                                                        : double(image.data16[k]));
      }
    }
    if (brightest - background < hostless_min_contrast) continue;
    fit_and_name(group, -1, background, std::max(blobs[nearest].noise, 0.5), false);
  }
}

}  // namespace

struct TargetIdentifier::Split {
  std::vector<Blob> blobs;
  std::vector<std::string> names;
  std::vector<int> parents;
};

std::vector<std::string> TargetIdentifier::Identify(const Image& image,
                                                    const std::vector<Blob>& blobs,
                                                    const Camera* camera,
                                                    IdentifyStats* stats) {
  return Run(image, blobs, camera, stats, nullptr);
}

std::vector<std::string> TargetIdentifier::Identify(const Image& image,
                                                    std::vector<Blob>* blobs,
                                                    const Camera* camera,
                                                    IdentifyStats* stats) {
  Split split;
  std::vector<std::string> names = Run(image, *blobs, camera, stats, &split);
  for (int p : split.parents) {
    (*blobs)[p].reject = RejectReason::kMerged;
    names[p].clear();
  }
  blobs->insert(blobs->end(), split.blobs.begin(), split.blobs.end());
  names.insert(names.end(), split.names.begin(), split.names.end());
  return names;
}

std::vector<std::string> TargetIdentifier::Run(const Image& image,
                                               const std::vector<Blob>& blobs,
                                               const Camera* camera,
                                               IdentifyStats* stats_out, Split* split) {
  const Clock::time_point t_start = Clock::now();
  IdentifyStats stats;
  Work& w = *work_;
  const size_t n = blobs.size();
  std::vector<std::string> names(n);
  stats.blobs = static_cast<int>(n);
  w.usable.assign(n, 0);
  w.uv.resize(n);
  bool sixteen_bit = !image.empty() && image.bits == 16;
  for (size_t i = 0; i < n && image.empty(); ++i)
    sixteen_bit = sixteen_bit || blobs[i].peak > 255;
  const double min_contrast = options_.min_contrast_dn * (sixteen_bit ? 256.0 : 1.0);
  for (size_t i = 0; i < n; ++i) {
    const Blob& b = blobs[i];
    w.uv[i] = Eigen::Vector2d(b.u, b.v);
    // A detector that gives no peak (0) is not held to the contrast.
    const bool bright = !(b.peak > 0) || b.peak - b.background >= min_contrast;
    w.usable[i] = b.reject == RejectReason::kNone &&
                  b.quality >= options_.min_blob_quality && bright &&
                  std::isfinite(b.u) && std::isfinite(b.v);
    stats.usable_blobs += w.usable[i];
  }
  w.grid.Build(w.uv, w.usable);

  // The camera the pose stage works with.
  Camera model;
  const bool intrinsics = camera != nullptr;
  if (intrinsics) {
    model = *camera;
  } else {
    model.width = !image.empty() ? image.width : options_.image_width;
    model.height = !image.empty() ? image.height : options_.image_height;
    if (model.width <= 0 || model.height <= 0) {
      throw UsageError(
          "identify: without intrinsics the image size is needed (an image, or "
          "IdentifyOptions::image_width/height)");
    }
    model.cx = (model.width - 1) / 2.0;
    model.cy = (model.height - 1) / 2.0;
    model.fx = model.fy = 1.4 * model.width;  // replaced by the search below
  }

  // 1. Tiles.
  const Clock::time_point t_tiles = Clock::now();
  w.affine.resize(n);
  for (size_t i = 0; i < n; ++i) {
    if (!w.usable[i]) continue;
    w.affine[i] = intrinsics ? Eigen::Vector2d(model.fx, model.fy)
                                       .cwiseProduct(model.ImageToNormalized(w.uv[i])) +
                                   Eigen::Vector2d(model.cx, model.cy)
                             : w.uv[i];
  }
  w.dot4.clear();
  DecodeDot4Tiles(w.affine, blobs, w.usable, dot4_diameter_mm_, options_.dot4, &w.dot4);
  stats.dot4_candidates = static_cast<int>(w.dot4.size());
  w.seeds.clear();
  for (const Dot4Reading& r : w.dot4) {
    Seed s;
    s.tile = codebook_.dot4[r.code_id];
    s.blobs = r.blobs;
    w.seeds.push_back(s);
  }
  const Clock::time_point t_april = Clock::now();
  stats.tiles_ms = Ms(t_tiles, t_april);
  if (apriltag_ && options_.decode_apriltags && !image.empty()) {
    for (const AprilTagReading& r : apriltag_->Decode(image)) {
      const int tile = codebook_.Find(r.family, r.id);
      if (tile < 0) continue;
      ++stats.apriltag_readings;
      // The four dots' blobs (apriltag_tile.h: predicted by the homography,
      // gated, unrivalled, blobs on the tag itself left out).
      Seed s;
      s.tile = tile;
      if (MatchAprilTileDots(r, w.uv, w.usable, &s.blobs)) w.seeds.push_back(s);
    }
  }
  const Clock::time_point t_pose = Clock::now();
  stats.apriltag_ms = Ms(t_april, t_pose);
  stats.seeds = static_cast<int>(w.seeds.size());

  // 2. Poses.
  std::vector<PoseResult> results;
  std::vector<std::vector<PoseResult>> unconfirmed;
  if (!w.seeds.empty()) {
    if (intrinsics) {
      PoseNamer namer(objects_, codebook_, options_, model, true, true,
                      options_.gate_px, options_.max_rms_px, w.uv, w.usable, blobs,
                      w.grid);
      results = NameAllObjects(namer, objects_.size(), w.seeds, &unconfirmed);
    } else {
      // Focal length search: for each f of a geometric grid, the number of
      // targets that agree with the best seed pose of each object.
      const double gate = options_.gate_no_intrinsics_px;
      // A focal length established by earlier images of this identifier
      // (the median of confident estimates) replaces the grid search and
      // lets poses be accepted as with intrinsics; the golden-section search
      // below then only follows the lens of this camera within a few percent.
      const bool established =
          static_cast<int>(focal_history_.size()) >= options_.min_focal_history;
      double best_f = 0;
      double step = 1.2;
      if (established) {
        std::vector<double> sorted = focal_history_;
        std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2,
                         sorted.end());
        best_f = sorted[sorted.size() / 2];
        step = 1.0 + options_.focal_tolerance;
      }
      int best_score = 0;
      for (double f = options_.min_focal_widths * model.width;
           !established && f <= options_.max_focal_widths * model.width; f *= step) {
        model.fx = model.fy = f;
        PoseNamer namer(objects_, codebook_, options_, model, false, false, gate,
                        options_.max_rms_no_intrinsics_px, w.uv, w.usable, blobs,
                        w.grid);
        std::vector<int> per_object(objects_.size(), 0);
        for (const Seed& seed : w.seeds) {
          const int o = codebook_.tiles[seed.tile].object;
          for (const Rigid3d& T : namer.SeedPoses(seed)) {
            per_object[o] = std::max(
                per_object[o],
                namer.CountAgreeing(objects_[o], T, options_.seed_gate_factor * gate));
          }
        }
        int score = 0;
        for (int c : per_object) score += c;
        if (score > best_score) {
          best_score = score;
          best_f = f;
        }
      }
      if (best_f > 0) {
        model.fx = model.fy = best_f;
        {
          PoseNamer namer(objects_, codebook_, options_, model, established, false,
                          gate, options_.max_rms_no_intrinsics_px, w.uv, w.usable,
                          blobs, w.grid);
          results = NameAllObjects(namer, objects_.size(), w.seeds);
        }
        // Golden-section search of f on the reprojection error of the
        // matches, each object's pose re-solved at every f.
        auto cost = [&](double f) {
          Camera c = model;
          c.fx = c.fy = f;
          PoseNamer namer(objects_, codebook_, options_, c, established, false, gate,
                          options_.max_rms_no_intrinsics_px, w.uv, w.usable, blobs,
                          w.grid);
          double sum = 0;
          for (size_t o = 0; o < results.size(); ++o) {
            if (results[o].count == 0) continue;
            Rigid3d T = results[o].T_camera_object;
            T.translation *= f / model.fx;  // keeps the image scale
            if (!namer.Refine(objects_[o], results[o].blob_of_target, &T)) return 1e18;
            int k = 0;
            const double rms =
                namer.Residuals(objects_[o], T, results[o].blob_of_target, &k);
            sum += rms * rms * k;
          }
          return sum;
        };
        bool any = false;
        for (const PoseResult& r : results) any = any || r.count > 0;
        if (any) {
          const double phi = 0.5 * (std::sqrt(5.0) - 1.0);
          double a = std::log(best_f / step), b = std::log(best_f * step);
          double c1 = b - phi * (b - a), c2 = a + phi * (b - a);
          double f1 = cost(std::exp(c1)), f2 = cost(std::exp(c2));
          for (int it = 0; it < 24; ++it) {
            if (f1 < f2) {
              b = c2;
              c2 = c1;
              f2 = f1;
              c1 = b - phi * (b - a);
              f1 = cost(std::exp(c1));
            } else {
              a = c1;
              c1 = c2;
              f1 = f2;
              c2 = a + phi * (b - a);
              f2 = cost(std::exp(c2));
            }
          }
          model.fx = model.fy = std::exp(0.5 * (a + b));
          PoseNamer namer(objects_, codebook_, options_, model, established, false,
                          gate, options_.max_rms_no_intrinsics_px, w.uv, w.usable,
                          blobs, w.grid);
          results = NameAllObjects(namer, objects_.size(), w.seeds,
                                   established ? &unconfirmed : nullptr);
        }
        // Confident images (an object confirmed by two tile readings, or
        // accepted under the strict rule before the focal length was
        // established) feed the focal length history.
        bool confident = false;
        for (const PoseResult& r : results) {
          confident = confident || (r.count > 0 && (!established || r.tiles >= 2));
        }
        if (confident) {
          if (static_cast<int>(focal_history_.size()) >= kFocalHistorySize) {
            focal_history_.erase(focal_history_.begin());
          }
          focal_history_.push_back(model.fx);
        }
      }
    }
  }
  stats.focal_px = model.fx;

  // 2a. An object whose pose fits its matches but lacks confirmation or
  // coverage (a lone tile in view, the other faces at grazing angles, too
  // faint for the detector) may be confirmed by fits of its predicted images
  // (stage 4, with every named object's predictions): with the targets those
  // measure it must meet the same confirmation (outside its seed tile) and
  // coverage as any pose, only one of its poses may, and no pose that names
  // the blobs otherwise may fit as many. Without intrinsics only once the
  // focal length is established. Stage 4 checks it again.
  std::vector<char> promoted(objects_.size(), 0);
  auto split_namer = [&]() {
    return PoseNamer(objects_, codebook_, options_, model, intrinsics, intrinsics,
                     intrinsics ? options_.gate_px : options_.gate_no_intrinsics_px,
                     options_.max_rms_px, w.uv, w.usable, blobs, w.grid);
  };
  auto confirmed_by_fits = [&](int o, const PoseResult& r,
                               const std::vector<std::string>& split_names) {
    return ConfirmedByFitsOf(objects_[o], codebook_.tiles[r.seed_tile], r, split_names,
                             options_);
  };
  if (!unconfirmed.empty() && split != nullptr && options_.split_merged &&
      options_.confirm_by_fits && !image.empty()) {
    PoseNamer namer = split_namer();
    for (size_t o = 0; o < results.size(); ++o) {
      if (results[o].count > 0) continue;
      const std::vector<int> owner = BlobOwners(results, n);
      int passed = -1, n_passed = 0;
      for (size_t c = 0; c < unconfirmed[o].size(); ++c) {
        std::vector<PoseResult> trial = results;
        trial[o] = unconfirmed[o][c];
        std::vector<int> with = owner;
        bool free = true;
        for (int b : trial[o].blob_of_target) {
          if (b < 0) continue;
          free = free && owner[b] == -1;
          with[b] = static_cast<int>(o);
        }
        if (!free) continue;
        Split fits;
        SplitMergedImages(image, namer, objects_, trial, blobs, with, options_,
                          min_contrast, &fits.blobs, &fits.names, &fits.parents);
        if (confirmed_by_fits(static_cast<int>(o), trial[o], fits.names)) {
          passed = static_cast<int>(c);
          ++n_passed;
        }
      }
      if (n_passed != 1) continue;
      const PoseResult& best = unconfirmed[o][passed];
      bool rival = false;
      for (size_t c = 0; c < unconfirmed[o].size() && !rival; ++c) {
        const PoseResult& other = unconfirmed[o][c];
        rival = static_cast<int>(c) != passed &&
                other.count >= options_.ambiguity_fraction * best.count &&
                PoseNamer::Conflicts(other.blob_of_target, best.blob_of_target);
      }
      if (rival) continue;
      results[o] = best;
      promoted[o] = 1;
    }
  }

  // 2b. A target that another named object's body hides from the camera,
  // even in part, cannot be seen whole, so a blob where it would be is
  // something else (a glint, the other object's target) or its image cut
  // by the edge: its match is dropped.
  for (size_t o = 0; o < results.size(); ++o) {
    if (results[o].count == 0) continue;
    for (size_t t = 0; t < results[o].blob_of_target.size(); ++t) {
      if (results[o].blob_of_target[t] < 0 ||
          !HiddenByOthers(objects_, results, static_cast<int>(o), static_cast<int>(t)))
        continue;
      results[o].blob_of_target[t] = -1;
      --results[o].count;
    }
  }

  // 3. Names; a blob claimed by two objects keeps none.
  std::vector<int> owner = BlobOwners(results, n);
  for (size_t o = 0; o < results.size(); ++o) {
    for (size_t t = 0; t < results[o].blob_of_target.size(); ++t) {
      const int b = results[o].blob_of_target[t];
      if (b >= 0 && owner[b] == static_cast<int>(o))
        names[b] = objects_[o].name + "/" + objects_[o].targets[t].name;
    }
  }
  stats.conflicts = static_cast<int>(std::count(owner.begin(), owner.end(), -2));
  const Clock::time_point t_split = Clock::now();
  // 4. Merged images.
  if (split != nullptr && options_.split_merged && !image.empty()) {
    bool any = false;
    for (const PoseResult& r : results) any = any || r.count > 0;
    if (any) {
      PoseNamer namer = split_namer();
      SplitMergedImages(image, namer, objects_, results, blobs, owner, options_,
                        min_contrast, &split->blobs, &split->names, &split->parents);
      // An object named on its fits keeps its names only if the fits of
      // every object together still confirm it.
      for (size_t o = 0; o < results.size(); ++o) {
        if (!promoted[o] ||
            confirmed_by_fits(static_cast<int>(o), results[o], split->names))
          continue;
        for (size_t b = 0; b < n; ++b) {
          if (owner[b] == static_cast<int>(o)) {
            owner[b] = -1;
            names[b].clear();
          }
        }
        const std::string prefix = objects_[o].name + "/";
        for (size_t i = split->names.size(); i-- > 0;) {
          if (split->names[i].rfind(prefix, 0) != 0) continue;
          split->names.erase(split->names.begin() + i);
          split->blobs.erase(split->blobs.begin() + i);
        }
        results[o] = PoseResult();
        promoted[o] = 0;
      }
      stats.deblended = static_cast<int>(split->blobs.size());
    }
  }
  for (char p : promoted) stats.confirmed_by_fits += p;
  for (size_t o = 0; o < results.size(); ++o) {
    if (results[o].count == 0) continue;
    ObjectSighting s;
    s.object = static_cast<int>(o);
    s.T_camera_object = results[o].T_camera_object;
    s.rms_px = results[o].rms_px;
    s.ambiguous_pose = !results[o].disputed.empty();
    for (size_t t = 0; t < results[o].blob_of_target.size(); ++t) {
      const int b = results[o].blob_of_target[t];
      if (b >= 0 && owner[b] == static_cast<int>(o)) ++s.targets;
    }
    if (split != nullptr) {
      const std::string prefix = objects_[o].name + "/";
      for (const std::string& name : split->names)
        s.targets += name.rfind(prefix, 0) == 0;
    }
    stats.sightings.push_back(s);
  }
  for (const Seed& seed : w.seeds) {
    const CodedTile& tile = codebook_.tiles[seed.tile];
    bool confirmed = results.size() > static_cast<size_t>(tile.object) &&
                     results[tile.object].count > 0;
    for (int k = 0; k < 4 && confirmed; ++k) {
      confirmed = results[tile.object].blob_of_target[tile.targets[k]] == seed.blobs[k];
    }
    if (confirmed) {
      ++stats.tiles_confirmed;
      for (ObjectSighting& s : stats.sightings) {
        if (s.object == tile.object) ++s.tiles_confirmed;
      }
    } else {
      ++stats.tiles_dropped;
    }
  }
  for (const std::string& name : names) stats.named += !name.empty();
  stats.named += stats.deblended;
  const Clock::time_point t_end = Clock::now();
  stats.pose_ms = Ms(t_pose, t_split);
  stats.split_ms = Ms(t_split, t_end);
  stats.total_ms = Ms(t_start, t_end);
  if (stats_out != nullptr) *stats_out = std::move(stats);
  return names;
}

std::vector<std::string> IdentifyTargets(const Image& image,
                                         const std::vector<Blob>& blobs,
                                         const std::vector<ObjectModel>& objects,
                                         const Camera* camera,
                                         const IdentifyOptions& options,
                                         IdentifyStats* stats) {
  TargetIdentifier identifier(objects, options);
  return identifier.Identify(image, blobs, camera, stats);
}

}  // namespace retrotrack
