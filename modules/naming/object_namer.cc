// The pose stage (2) of naming: a seed's pose, refined on its matches,
// accepted when it is confirmed and covers what it predicts, and weighed
// against the object's other poses.
#include <algorithm>
#include <cmath>

#include "modules/naming/pose_stage.h"
#include "modules/pose/planar.h"
#include "modules/pose/refine.h"

namespace retrotrack {
namespace naming {

namespace {

constexpr double kIppeAlternativePx = 0.5;  // see PlanarPoses
constexpr double kIppeFailurePx = 1.0;      // see PlanarPoses
// A weaker pose's matches must fit it this many times worse than the best
// pose fits them (rms, the best's at least kMinFitRmsPx, the detector's
// centre noise) for it not to make the object ambiguous.
constexpr double kRivalRmsRatio = 4.0;
constexpr double kMinFitRmsPx = 0.03;

// True when `grown` keeps every match of `base`.
bool Keeps(const std::vector<int>& grown, const std::vector<int>& base) {
  for (size_t t = 0; t < base.size(); ++t) {
    if (base[t] >= 0 && grown[t] != base[t]) return false;
  }
  return true;
}

// The camera of normalized coordinates, in which naming refines poses.
const Camera& NormalizedCamera() {
  static const Camera camera = [] {
    Camera c;
    c.fx = c.fy = 1.0;
    return c;
  }();
  return camera;
}

}  // namespace

void BlobGrid::Build(const std::vector<Eigen::Vector2d>& uv,
                     const std::vector<char>& usable) {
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

ObjectNamer::ObjectNamer(const NamingModel& model, const CameraSetup& setup,
                         const ImageBlobs& blobs)
    : model_(model), setup_(setup), blobs_(blobs) {
  xn_.resize(blobs.uv.size());
  for (size_t i = 0; i < blobs.uv.size(); ++i) {
    if (blobs.usable[i]) xn_[i] = setup_.camera.ImageToNormalized(blobs.uv[i]);
  }
  predict_.max_view_angle_deg = model.options.match.max_view_angle_deg;
  predict_.image_margin_px = -setup.gate_px;
  predict_.limb_margin_mm = kLimbMarginMm;
}

std::vector<Rigid3d> ObjectNamer::SeedPoses(const Seed& seed) const {
  const CodedTile& tile = model_.book.tiles[seed.tile];
  const ObjectModel& object = model_.objects[tile.object];
  std::array<Eigen::Vector3d, 4> xyz;
  std::array<Eigen::Vector2d, 4> xn;
  for (int k = 0; k < 4; ++k) {
    xyz[k] = object.targets[tile.targets[k]].xyz;
    xn[k] = seed.blobs[k] >= 0 ? xn_[seed.blobs[k]]
                               : setup_.camera.ImageToNormalized(seed.predicted_uv[k]);
  }
  return PlanarPoses(xyz, xn, setup_.camera.fx, kIppeAlternativePx, kIppeFailurePx);
}

void ObjectNamer::Predict(const ObjectModel& object, const Rigid3d& T,
                          Prediction* p) const {
  PredictTargetImages(object, setup_.camera, T, predict_, &p->images);
  p->gate_px.assign(p->images.size(), setup_.gate_px);
}

void ObjectNamer::PredictWithSigmas(const ObjectModel& object, const Rigid3d& T,
                                    const std::vector<int>& match, double rms_px,
                                    double gate, Prediction* p) const {
  PredictTargetImages(object, setup_.camera, T, predict_, &p->images);
  PredictImageSigmas(object, setup_.camera, T, match,
                     std::max(rms_px, kMinPredictionRmsPx), PosePrior(), &p->images);
  p->gate_px.assign(p->images.size(), gate);
  for (size_t t = 0; t < p->images.size(); ++t) {
    TargetImage& im = p->images[t];
    const double spread = kPredictionSigmas * im.sigma_px;
    if (im.state == TargetImage::kSought && spread > setup_.gate_px)
      im.state = TargetImage::kImprecise;
    if (im.state == TargetImage::kSought)
      p->gate_px[t] = std::min(std::hypot(spread, gate), setup_.gate_px);
  }
}

bool RefineMatches(const ObjectModel& object, const std::vector<int>& blob_of_target,
                   const std::vector<Eigen::Vector2d>& xn, Rigid3d* T,
                   double step_tolerance) {
  PoseView view;
  view.camera = &NormalizedCamera();
  const size_t n = blob_of_target.size() -
                   std::count(blob_of_target.begin(), blob_of_target.end(), -1);
  view.xyz_object.reserve(n);
  view.uv_px.reserve(n);
  view.sigma_px.reserve(n);
  for (size_t k = 0; k < blob_of_target.size(); ++k) {
    if (blob_of_target[k] >= 0)
      view.AddObservation(object.targets[k].xyz, xn[blob_of_target[k]]);
  }
  // Six plain steps from a seed's pose; the gates shrink between
  // refinements (see PoseSolver::kGaussNewton).
  PoseRefineOptions options;
  options.solver = PoseSolver::kGaussNewton;
  options.max_iterations = 6;
  if (step_tolerance >= 0) options.step_tolerance = step_tolerance;
  Rigid3d refined = *T;
  if (!RefinePose(view, options, &refined)) return false;
  if (!(refined.translation.z() > 0)) return false;
  *T = refined;
  return true;
}

double MatchResiduals(const ObjectModel& object, const Camera& camera, const Rigid3d& T,
                      const std::vector<int>& blob_of_target,
                      const std::vector<Eigen::Vector2d>& uv, int* count,
                      double* max_px) {
  const auto params = camera.Params();
  double sum = 0, worst = 0;
  int n = 0;
  for (size_t t = 0; t < blob_of_target.size(); ++t) {
    const int b = blob_of_target[t];
    if (b < 0) continue;
    const Eigen::Vector3d X = T * object.targets[t].xyz;
    double p[2];
    if (!OpenCVProject(params.data(), camera.num_distortion, X.data(), p)) {
      if (max_px != nullptr) *max_px = 1e9;
      return 1e9;
    }
    const double d = (Eigen::Vector2d(p[0], p[1]) - uv[b]).norm();
    sum += d * d;
    worst = std::max(worst, d);
    ++n;
  }
  if (count != nullptr) *count = n;
  if (max_px != nullptr) *max_px = worst;
  return n > 0 ? std::sqrt(sum / n) : 0.0;
}

bool ObjectNamer::Refine(const ObjectModel& object,
                         const std::vector<int>& blob_of_target, Rigid3d* T) const {
  return RefineMatches(object, blob_of_target, xn_, T);
}

double ObjectNamer::Residuals(const ObjectModel& object, const Rigid3d& T,
                              const std::vector<int>& blob_of_target, int* count,
                              double* max_px) const {
  return MatchResiduals(object, setup_.camera, T, blob_of_target, blobs_.uv, count,
                        max_px);
}

bool ObjectNamer::Evaluate(const Seed& seed, const Rigid3d& T0,
                           PoseResult* result) const {
  const CodedTile& tile = model_.book.tiles[seed.tile];
  const ObjectModel& object = model_.objects[tile.object];
  const double gate_px = setup_.gate_px;
  Rigid3d T = T0;
  std::vector<int> match;
  Prediction p;
  // Wide to narrow; the separation is the round's gate, so a rough pose
  // does not pick among close dots (a tile at a grazing view).
  const double gates[3] = {model_.options.match.seed_gate_factor * gate_px,
                           2.0 * gate_px, gate_px};
  for (double gate : gates) {
    Predict(object, T, &p);
    if (Match(p, gate, gate, false, &match) < 4) return false;
    if (!Refine(object, match, &T)) return false;
  }
  // Final matching at a gate the pose's own residuals justify.
  const double rms0 = Residuals(object, T, match);
  const double gate =
      std::clamp(model_.options.match.rms_gate_factor * rms0, 0.25 * gate_px, gate_px);
  PredictWithSigmas(object, T, match, rms0, gate, &p);
  result->count = Match(p, gate, gate_px, true, &match);
  if (!setup_.lens_known) result->count -= DropLocalOutliers(p, &match);
  // With the lens modelled, matches that their own leverage hides are
  // dropped (without it, the distortion the pose ignores makes correct
  // targets far from the rest look the same: 2% of the names went).
  Rigid3d T_loo = T;
  std::vector<std::pair<int, int>> dropped;
  if (setup_.lens_known && result->count > 4 &&
      DropLeveragedOutliers(object, &T_loo, &match, &dropped)) {
    // Matched again from the pose without them, at the usual gates: a
    // target they pulled away from its image finds it again, a dropped
    // match may not come back.
    T = T_loo;
    PredictWithSigmas(object, T, match, Residuals(object, T, match), gate, &p);
    result->count = Match(p, gate, gate_px, true, &match);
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
  result->coded_seed = seed.coded;
  result->blob_of_target = std::move(match);
  result->confirming = Confirming(*result);
  // Targets in view, weighted by how surely they would be detected (see
  // PoseAcceptOptions::coverage_grazing_weight); imprecise ones, not
  // sought, count too.
  result->sought = 0;
  for (const TargetImage& im : p.images) {
    if (im.state != TargetImage::kSought && im.state != TargetImage::kImprecise)
      continue;
    result->sought += setup_.lens_known ? CoverageWeight(im.view_cos) : 1.0;
  }
  return true;
}

// Weight of a target seen at acos(cos_view) in the coverage: 1 up to
// coverage_full_view_deg, falling linearly to coverage_grazing_weight at
// coverage_grazing_view_deg and beyond.
double ObjectNamer::CoverageWeight(double cos_view) const {
  const PoseAcceptOptions& o = model_.options.accept;
  const double deg = std::acos(std::clamp(cos_view, -1.0, 1.0)) * 180.0 / M_PI;
  const double w = o.coverage_grazing_weight;
  const double x = (deg - o.coverage_full_view_deg) /
                   (o.coverage_grazing_view_deg - o.coverage_full_view_deg);
  return 1.0 - (1.0 - w) * std::clamp(x, 0.0, 1.0);
}

// Matched targets of r outside its seed tile.
int ObjectNamer::Confirming(const PoseResult& r) const {
  const std::vector<int>& seed_targets = model_.book.tiles[r.seed_tile].targets;
  int confirming = 0;
  for (size_t t = 0; t < r.blob_of_target.size(); ++t) {
    confirming += r.blob_of_target[t] >= 0 &&
                  std::find(seed_targets.begin(), seed_targets.end(),
                            static_cast<int>(t)) == seed_targets.end();
  }
  return confirming;
}

bool ObjectNamer::Accepted(const PoseResult& r) const {
  const PoseAcceptOptions& o = model_.options.accept;
  if (!(r.rms_px <= setup_.max_rms_px && r.count >= o.min_coverage * r.sought))
    return false;
  // Grown from a tile whose tag was not read: only the geometry says which
  // tile and rotation it is, so another reading must agree.
  if (!r.coded_seed && r.tiles < 2) return false;
  if (o.name_unconfirmed_tiles) return true;
  if (!setup_.intrinsics) {
    // Without intrinsics the focal length is fitted to the same matches
    // that confirm the pose, so a wrong pose (a mirror or rotation of a
    // symmetric constellation) can fit a few targets; it must be confirmed
    // by a second tile reading or by many targets.
    return (r.tiles >= 2 && r.confirming >= o.min_confirming_targets) ||
           r.confirming >= o.min_confirming_no_intrinsics;
  }
  return r.confirming >= o.min_confirming_targets;
}

// Tile readings of the object whose four blobs the matches name alike.
int ObjectNamer::TilesAgreeing(int object_index, const std::vector<Seed>& seeds,
                               const std::vector<int>& blob_of_target) const {
  int agreeing = 0;
  for (const Seed& seed : seeds) {
    const CodedTile& tile = model_.book.tiles[seed.tile];
    if (tile.object != object_index) continue;
    bool same = true;
    for (int k = 0; k < 4 && same; ++k)
      same = seed.blobs[k] < 0 || blob_of_target[tile.targets[k]] == seed.blobs[k];
    agreeing += same;
  }
  return agreeing;
}

bool ObjectNamer::NameObject(int object_index, const std::vector<Seed>& seeds,
                             PoseResult* best,
                             std::vector<PoseResult>* unconfirmed) const {
  std::vector<PoseResult> fitting;
  for (const Seed& seed : seeds) {
    if (model_.book.tiles[seed.tile].object != object_index) continue;
    // A seed the best pose so far already explains would only find it again.
    if (!fitting.empty()) {
      const PoseResult& top = *std::max_element(
          fitting.begin(), fitting.end(),
          [](const PoseResult& a, const PoseResult& b) { return a.count < b.count; });
      bool explained = true;
      for (int k = 0; k < 4 && explained; ++k) {
        explained = seed.blobs[k] < 0 ||
                    top.blob_of_target[model_.book.tiles[seed.tile].targets[k]] ==
                        seed.blobs[k];
      }
      if (explained) continue;
    }
    for (const Rigid3d& T0 : SeedPoses(seed)) {
      PoseResult r;
      const bool ok = Evaluate(seed, T0, &r);
      if (ok && r.rms_px <= setup_.max_rms_px) {
        r.tiles = TilesAgreeing(object_index, seeds, r.blob_of_target);
        r.accepted = Accepted(r);
        fitting.push_back(std::move(r));
      }
    }
  }
  // The best accepted pose; every other fitting pose competes with it.
  int top = -1;
  for (size_t i = 0; i < fitting.size(); ++i) {
    if (!fitting[i].accepted) continue;
    if (top < 0 || fitting[i].count > fitting[top].count ||
        (fitting[i].count == fitting[top].count &&
         fitting[i].rms_px < fitting[top].rms_px)) {
      top = static_cast<int>(i);
    }
  }
  if (top < 0) {
    if (unconfirmed != nullptr) *unconfirmed = std::move(fitting);
    return false;
  }
  if (!ResolveRivals(object_index, seeds, &fitting, top)) return false;
  *best = std::move(fitting[top]);
  return true;
}

bool ObjectNamer::ResolveRivals(int object_index, const std::vector<Seed>& seeds,
                                std::vector<PoseResult>* fitting, int top) const {
  const ObjectModel& object = model_.objects[object_index];
  PoseResult& r = (*fitting)[top];
  // Targets that a competing pose, agreeing on every name it gives, does
  // not match where the best pose does.
  std::vector<char> disputed(r.blob_of_target.size(), 0);
  bool any_disputed = false;
  for (size_t i = 0; i < fitting->size(); ++i) {
    const PoseResult& other = (*fitting)[i];
    if (static_cast<int>(i) == top ||
        other.count < model_.options.accept.ambiguity_fraction * r.count) {
      continue;
    }
    // A competing pose: names that conflict, or a pose that does not
    // reproduce the best one's matches.
    if (Conflicts(other.blob_of_target, r.blob_of_target)) return false;
    // A pose that matches fewer targets, all matched by the best one too,
    // and fits them much worse than the best pose does is the other branch
    // of a planar pose ambiguity (a face of tiles seen at a moderate angle),
    // not a rival.
    if (other.count < r.count && Keeps(r.blob_of_target, other.blob_of_target)) {
      const double rms_best =
          Residuals(object, r.T_camera_object, other.blob_of_target);
      if (other.rms_px > kRivalRmsRatio * std::max(rms_best, kMinFitRmsPx)) continue;
    }
    double worst_px = 0;
    Residuals(object, other.T_camera_object, r.blob_of_target, nullptr, &worst_px);
    if (worst_px > 2 * setup_.gate_px) {
      for (size_t t = 0; t < disputed.size(); ++t) {
        if (r.blob_of_target[t] >= 0 &&
            other.blob_of_target[t] != r.blob_of_target[t]) {
          disputed[t] = 1;
          any_disputed = true;
        }
      }
    }
  }
  if (!any_disputed) return true;
  // Both poses name the remaining blobs alike: those names stand, on the
  // best pose refitted to them, if they are still accepted on their own.
  for (size_t t = 0; t < disputed.size(); ++t) {
    if (disputed[t]) r.blob_of_target[t] = -1;
  }
  if (!Refine(object, r.blob_of_target, &r.T_camera_object)) return false;
  r.rms_px = Residuals(object, r.T_camera_object, r.blob_of_target, &r.count);
  r.confirming = Confirming(r);
  r.tiles = TilesAgreeing(object_index, seeds, r.blob_of_target);
  r.disputed = std::move(disputed);
  return Accepted(r);
}

std::vector<PoseResult> NameAllObjects(
    const ObjectNamer& namer, size_t num_objects, const std::vector<Seed>& seeds,
    std::vector<std::vector<PoseResult>>* unconfirmed) {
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

std::vector<const Rigid3d*> NamedPoses(const std::vector<PoseResult>& results) {
  std::vector<const Rigid3d*> poses(results.size(), nullptr);
  for (size_t o = 0; o < results.size(); ++o) {
    if (results[o].count > 0) poses[o] = &results[o].T_camera_object;
  }
  return poses;
}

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

}  // namespace naming
}  // namespace retrotrack
