// Matching predicted images to blobs (stage 2 of naming), and the matches
// the pose stage drops again: those their own leverage hides, and, without
// the lens modelled, those that depart from their neighbours' residuals.
#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>

#include "modules/naming/pose_stage.h"
#include "modules/pose/refine.h"

namespace retrotrack {
namespace naming {

namespace {

constexpr double kElongationBlurPx = 2.0;  // see SizeAgrees
constexpr int kLocalNeighbours = 3;        // see DropLocalOutliers
constexpr double kLocalGatePx = 1.0;
constexpr double kLocalGatePerPx = 0.01;    // and this per pixel to the neighbours
constexpr double kLeaveOneOutSigmas = 4.0;  // see DropLeveragedOutliers
constexpr int kLeaveOneOutRounds = 3;

}  // namespace

int ObjectNamer::Match(const Prediction& p, double gate_all, double separation,
                       bool per_target, std::vector<int>* blob_of_target) const {
  const std::vector<TargetImage>& images = p.images;
  const size_t n = images.size();
  const std::vector<Blob>& blobs = *blobs_.blobs;
  blob_of_target->assign(n, -1);
  std::vector<std::pair<int, double>> candidate(n, {-1, 0.0});
  for (size_t t = 0; t < n; ++t) {
    if (images[t].state != TargetImage::kSought) continue;
    const double gate = per_target ? p.gate_px[t] : gate_all;
    double d1 = std::numeric_limits<double>::infinity(), d2 = d1;
    int best = -1;
    const Eigen::Vector2d& at = images[t].uv_px;
    blobs_.grid.ForEachNear(at, gate + separation, [&](int b) {
      const double dx = blobs_.uv[b].x() - at.x();
      if (std::abs(dx) > gate + separation) return;
      const double dy = blobs_.uv[b].y() - at.y();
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
        SizeAgrees(blobs[best], images[t].size_px)) {
      candidate[t] = {best, d1};
    }
  }
  int count = 0;
  for (size_t t = 0; t < n; ++t) {
    const int b = candidate[t].first;
    if (b < 0) continue;
    // No other predicted target as near to this blob, and none whose image
    // touches this one's (merged images have a centre between the two:
    // neither target's).
    bool alone = true;
    for (size_t o = 0; o < n && alone; ++o) {
      if (o == t || images[o].state == TargetImage::kOutOfView) continue;
      const Eigen::Vector2d d = images[o].uv_px - images[t].uv_px;
      const double gap = d.norm();
      alone =
          (images[o].uv_px - blobs_.uv[b]).norm() >= candidate[t].second + separation &&
          (gap > 1e-9 ? gap >= images[t].RadiusAlong(d / gap) +
                                   images[o].RadiusAlong(d / gap) + kMergeMarginPx
                      : false);
    }
    if (alone) {
      (*blob_of_target)[t] = b;
      ++count;
    }
  }
  return count;
}

int ObjectNamer::CountAgreeing(const ObjectModel& object, const Rigid3d& T, double gate,
                               Prediction* scratch) const {
  Prediction& p = *scratch;
  Predict(object, T, &p);
  int count = 0;
  const double g2 = gate * gate;
  for (const TargetImage& im : p.images) {
    if (im.state != TargetImage::kSought) continue;
    bool found = false;
    blobs_.grid.ForEachNear(im.uv_px, gate, [&](int b) {
      found = found || (blobs_.uv[b] - im.uv_px).squaredNorm() <= g2;
    });
    count += found;
  }
  return count;
}

// A blob's size against a target's predicted image (major, minor axes);
// blurred small images are larger, hence the slack.
bool ObjectNamer::SizeAgrees(const Blob& blob, const Eigen::Vector2d& predicted) const {
  const PoseMatchOptions& o = model_.options.match;
  const double r = o.max_size_ratio, s = o.size_slack_px;
  auto agrees = [&](double measured, double expected) {
    if (!(measured > 0)) return true;  // the detector gave no size
    const double q = (measured + s) / (expected + s);
    return q <= r && q * r >= 1.0;
  };
  const double major = blob.major_px > 0 ? blob.major_px : blob.diameter_px;
  const double minor = blob.minor_px > 0 ? blob.minor_px : blob.diameter_px;
  if (!agrees(major, predicted.x()) || !agrees(minor, predicted.y())) return false;
  if (!(blob.major_px > 0) || !(blob.minor_px > 0)) return true;  // no axes given
  // The prediction blurred (kElongationBlurPx in quadrature): thin images
  // are measured wider than their geometric width.
  const double b2 = kElongationBlurPx * kElongationBlurPx;
  const double q = ((minor + s) / (major + s)) /
                   ((std::sqrt(predicted.y() * predicted.y() + b2) + s) /
                    (std::sqrt(predicted.x() * predicted.x() + b2) + s));
  return q <= o.max_elongation_ratio && q * o.max_elongation_ratio >= 1.0;
}

bool ObjectNamer::Conflicts(const std::vector<int>& a, const std::vector<int>& b) {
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

// A match of much leverage (a sphere far from the tiles) pulls the pose
// towards itself, so a distractor where its target's image is missing can
// sit inside its gate with a small residual, and inflate the others'. The
// match whose leave-one-out residual ((I - H_ii)^-1 e_i, H_ii = J_i (J^T
// J)^-1 J_i^T: what the pose fitted without it predicts) is largest against
// its own spread is refitted without: it is dropped when its residual from
// that pose exceeds kLeaveOneOutSigmas robust sigmas of the other residuals
// (their median), widened by its prediction's spread sqrt(1 + J_i C J_i^T).
// Repeats while one is dropped, up to kLeaveOneOutRounds times; *T is the
// pose without them, *dropped their targets and blobs. False when none was.
bool ObjectNamer::DropLeveragedOutliers(
    const ObjectModel& object, Rigid3d* T, std::vector<int>* match,
    std::vector<std::pair<int, int>>* dropped) const {
  const double f = 0.5 * (setup_.camera.fx + setup_.camera.fy);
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
      fit->J.push_back(NormalizedProjectionJacobian(X));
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
    const Eigen::Matrix<double, 2, 6> J = NormalizedProjectionJacobian(X);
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
// varies smoothly across the image: a match whose residual departs from the
// mean residual of its kLocalNeighbours nearest matched targets by more than
// kLocalGatePx, plus kLocalGatePerPx times their mean distance (a glint on a
// dot, a distractor where a target is missing) is dropped. (A fixed 1 px
// dropped spheres of the cube far from its tiles in the independent
// renders.) Returns how many were.
int ObjectNamer::DropLocalOutliers(const Prediction& p, std::vector<int>* match) const {
  std::vector<int> matched;
  for (size_t t = 0; t < match->size(); ++t) {
    if ((*match)[t] >= 0) matched.push_back(static_cast<int>(t));
  }
  if (static_cast<int>(matched.size()) <= kLocalNeighbours) return 0;
  const std::vector<TargetImage>& images = p.images;
  std::vector<Eigen::Vector2d> residual(match->size(), Eigen::Vector2d::Zero());
  for (int t : matched) residual[t] = blobs_.uv[(*match)[t]] - images[t].uv_px;
  std::vector<int> outliers;
  std::vector<std::pair<double, int>> near;
  for (int t : matched) {
    near.clear();
    for (int o : matched) {
      if (o != t)
        near.emplace_back((images[o].uv_px - images[t].uv_px).squaredNorm(), o);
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

}  // namespace naming
}  // namespace retrotrack
