#include "modules/naming/split_images.h"

#include <algorithm>
#include <cmath>

#include "modules/codes/apriltag_tile.h"
#include "modules/detect/deblend.h"

namespace retrotrack {
namespace naming {

namespace {

// The floor of the prediction sigmas' residuals in stage 4, where a fit's
// own light decides and every gate is at least split.gate_px: lower than
// kMinPredictionRmsPx, so the faces a few precise matches predict (a lone
// tile's neighbours at grazing angles) are sought. At 0.1, 0.5% fewer
// targets of the independent renders were named; 0.05 is about the
// reprojection error of a calibrated network.
constexpr double kMinSplitPredictionRmsPx = 0.05;
// A fit without a blob keeps its common scale within this factor of the
// predicted size.
constexpr double kHostlessMaxScale = 1.3;

bool CanHostMerged(const Blob& blob) {
  return blob.reject == RejectReason::kNone || blob.reject == RejectReason::kMerged ||
         blob.reject == RejectReason::kLowFill ||
         blob.reject == RejectReason::kElongated;
}

// A target image the named objects' poses predict.
struct PredictedTarget {
  int object = 0, target = 0;
  TargetImage::State state = TargetImage::kOutOfView;  // only kSought is named
  int blob = -1;  // the blob named after it, -1 when none
  Eigen::Vector2d uv, size_px, minor_dir;
  Eigen::Vector2d offset = Eigen::Vector2d::Zero();  // local residual of its object
  double gate = 0;
  // A dot of an AprilTag tile whose film has white corners: the film's
  // corner next to it (apex where documented, relative to uv; the apex
  // sought from there to where the film would touch the dot), its edges'
  // directions, and the tag's centre.
  bool film = false;
  Eigen::Vector2d film_apex = Eigen::Vector2d::Zero(),
                  film_search = Eigen::Vector2d::Zero();
  Eigen::Vector2d film_edge[2] = {Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  Eigen::Vector2d tag_centre = Eigen::Vector2d::Zero();

  Eigen::Vector2d At() const { return uv + offset; }
};

// The local offset of each unmatched prediction of one object (preds from
// `first` on): the mean residual of its three nearest matched targets (the
// lens distortion a camera without intrinsics ignores, mostly).
void SetLocalOffsets(const std::vector<Blob>& blobs, size_t first,
                     std::vector<PredictedTarget>* preds) {
  std::vector<PredictedTarget>& p = *preds;
  for (size_t i = first; i < p.size(); ++i) {
    if (p[i].blob >= 0) continue;
    std::vector<std::pair<double, Eigen::Vector2d>> near;
    for (size_t j = first; j < p.size(); ++j) {
      if (p[j].blob < 0) continue;
      const Blob& b = blobs[p[j].blob];
      near.emplace_back((p[j].uv - p[i].uv).squaredNorm(),
                        Eigen::Vector2d(b.u, b.v) - p[j].uv);
    }
    const size_t m = std::min<size_t>(3, near.size());
    std::partial_sort(near.begin(), near.begin() + m, near.end(),
                      [](const auto& a, const auto& b) { return a.first < b.first; });
    for (size_t k = 0; k < m; ++k) p[i].offset += near[k].second / m;
  }
}

// The film corner beside each dot of the object's AprilTag tiles with white
// film corners, through pose T (preds of this object from `first` on).
void SetFilmCorners(const ObjectModel& object, const Camera& camera, const Rigid3d& T,
                    size_t first, std::vector<PredictedTarget>* preds) {
  for (const Tile& tile : object.tiles) {
    CodeFamily family;
    if (!ParseCodeFamily(tile.Family(), &family) ||
        !AprilTileFilmCornersWhite(family) || tile.targets.size() != 4)
      continue;
    int t[4];
    Eigen::Vector3d dot[4];
    bool all = true;
    for (int k = 0; k < 4; ++k) {
      t[k] = object.FindTarget(tile.targets[k]);
      all = all && t[k] >= 0;
      if (all) dot[k] = object.targets[t[k]].xyz;
    }
    if (!all) continue;
    const Eigen::Vector3d centre = 0.25 * (dot[0] + dot[1] + dot[2] + dot[3]);
    const double documented = AprilTileFilmScale(family) / AprilTileDotScale(family);
    Eigen::Vector2d centre_uv;
    if (!camera.Project(T * centre, &centre_uv)) continue;
    for (int k = 0; k < 4; ++k) {
      PredictedTarget* p = nullptr;
      for (size_t i = first; i < preds->size() && !p; ++i) {
        if ((*preds)[i].target == t[k]) p = &(*preds)[i];
      }
      if (!p) continue;
      // The film where it would touch the dot: its corner at the dot's rim.
      const double reach = (dot[k] - centre).norm();
      const double touching =
          reach > 0 ? 1 - 0.5 * object.targets[t[k]].diameter_mm / reach : documented;
      if (!(touching > documented)) continue;
      Eigen::Vector2d apex, far, side[2];
      const Eigen::Vector3d A = centre + documented * (dot[k] - centre);
      const Eigen::Vector3d B = centre + touching * (dot[k] - centre);
      const Eigen::Vector3d S0 = A + 0.25 * (dot[(k + 1) % 4] - dot[k]);
      const Eigen::Vector3d S1 = A + 0.25 * (dot[(k + 3) % 4] - dot[k]);
      if (!camera.Project(T * A, &apex) || !camera.Project(T * B, &far) ||
          !camera.Project(T * S0, &side[0]) || !camera.Project(T * S1, &side[1]))
        continue;
      p->film = true;
      p->film_apex = apex - p->uv;
      p->film_search = far - apex;
      p->film_edge[0] = (side[0] - apex).normalized();
      p->film_edge[1] = (side[1] - apex).normalized();
      p->tag_centre = centre_uv - p->uv;
    }
  }
}

// Every named object's predicted images that are in view. Not sought (kept
// in the blends as light, kNearlyHidden): where the pose does not predict
// them precisely, where a rival pose places them elsewhere, and where
// another object hides them (2b).
std::vector<PredictedTarget> CollectPredictions(const ObjectNamer& namer,
                                                const std::vector<ObjectModel>& objects,
                                                const std::vector<PoseResult>& results,
                                                const std::vector<Blob>& blobs,
                                                const std::vector<int>& owner,
                                                const SplitImagesOptions& options) {
  std::vector<PredictedTarget> preds;
  const std::vector<const Rigid3d*> poses = NamedPoses(results);
  Prediction prediction;
  for (size_t o = 0; o < results.size(); ++o) {
    if (results[o].count == 0) continue;
    const Rigid3d& T = results[o].T_camera_object;
    namer.Predict(objects[o], T, &prediction);
    PredictImageSigmas(objects[o], namer.camera(), T, results[o].blob_of_target,
                       std::max(results[o].rms_px, kMinSplitPredictionRmsPx),
                       PosePrior(), &prediction.images);
    const size_t first = preds.size();
    for (size_t t = 0; t < objects[o].targets.size(); ++t) {
      const TargetImage& im = prediction.images[t];
      if (im.state == TargetImage::kOutOfView) continue;
      PredictedTarget p;
      p.object = static_cast<int>(o);
      p.target = static_cast<int>(t);
      p.state = im.state;
      const double spread = kPredictionSigmas * im.sigma_px;
      p.gate = std::hypot(options.gate_px, spread);
      if (p.state == TargetImage::kSought && spread > options.max_gate_px)
        p.state = TargetImage::kNearlyHidden;
      if (p.state == TargetImage::kSought && !results[o].disputed.empty() &&
          results[o].disputed[t])
        p.state = TargetImage::kNearlyHidden;
      if (p.state == TargetImage::kSought &&
          HiddenByOtherBodies(objects, poses, static_cast<int>(o), static_cast<int>(t),
                              kLimbMarginMm))
        p.state = TargetImage::kNearlyHidden;
      const int b = results[o].blob_of_target[t];
      p.blob = b >= 0 && owner[b] == static_cast<int>(o) ? b : -1;
      p.uv = im.uv_px;
      p.size_px = im.size_px;
      p.minor_dir = im.minor_dir;
      preds.push_back(p);
    }
    SetLocalOffsets(blobs, first, &preds);
    SetFilmCorners(objects[o], namer.camera(), T, first, &preds);
  }
  return preds;
}

// Fits groups of predicted images and names what the fits measure.
class SplitFitter {
 public:
  SplitFitter(const Image& image, const std::vector<ObjectModel>& objects,
              const std::vector<Blob>& blobs, const std::vector<PredictedTarget>& preds,
              const IdentifyOptions& options, double min_contrast, SplitResult* result)
      : image_(image),
        objects_(objects),
        blobs_(blobs),
        preds_(preds),
        options_(options.split),
        split_min_contrast_(min_contrast * options.split.min_contrast_dn /
                            options.min_contrast_dn),
        used_(preds.size(), 0),
        result_(result) {}

  // Fits the predicted images of `group` (with the other blobs reaching into
  // their window) and names them when the fit passes; true if it did.
  bool FitAndName(const std::vector<int>& group, int host, double background,
                  double noise, bool free_scale);

  bool used(int i) const { return used_[i] != 0; }

 private:
  // The group's images, then the other blobs reaching into their window
  // (with their own moments, so their light is not taken for the targets').
  std::vector<BlendImage> BlendImages(const std::vector<int>& group, int host) const;

  const Image& image_;
  const std::vector<ObjectModel>& objects_;
  const std::vector<Blob>& blobs_;
  const std::vector<PredictedTarget>& preds_;
  const SplitImagesOptions& options_;
  double split_min_contrast_;
  std::vector<char> used_;
  SplitResult* result_;
};

std::vector<BlendImage> SplitFitter::BlendImages(const std::vector<int>& group,
                                                 int host) const {
  std::vector<BlendImage> images;
  for (int i : group) {
    BlendImage im;
    im.uv = preds_[i].At();
    im.major_px = preds_[i].size_px.x();
    im.minor_px = preds_[i].size_px.y();
    if (preds_[i].minor_dir.norm() > 0) im.minor_dir = preds_[i].minor_dir;
    images.push_back(im);
  }
  double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
  for (const BlendImage& im : images) {
    const double r = 0.5 * im.major_px + 4.0;
    x0 = std::min(x0, im.uv.x() - r);
    x1 = std::max(x1, im.uv.x() + r);
    y0 = std::min(y0, im.uv.y() - r);
    y1 = std::max(y1, im.uv.y() + r);
  }
  const size_t n_group = images.size();
  // The film beside a tile's dot is fitted as its corner, and the film's
  // own blob (holding the tag's centre) is not fitted as an ellipse.
  std::vector<Eigen::Vector2d> tag_centres;
  for (int i : group) {
    const PredictedTarget& p = preds_[i];
    if (!p.film) continue;
    BlendImage corner;
    corner.kind = BlendImage::Kind::kCorner;
    corner.context = true;
    corner.uv = p.At() + p.film_apex;
    corner.search = p.film_search;
    corner.edge_dir[0] = p.film_edge[0];
    corner.edge_dir[1] = p.film_edge[1];
    images.push_back(corner);
    tag_centres.push_back(p.At() + p.tag_centre);
  }
  for (size_t b = 0; b < blobs_.size(); ++b) {
    if (static_cast<int>(b) == host || blobs_[b].reject == RejectReason::kHotPixel)
      continue;
    const Blob& o = blobs_[b];
    bool film = false;
    for (const Eigen::Vector2d& c : tag_centres)
      film = film || InsideBlob(o, c.x(), c.y(), 0);
    if (film) continue;
    // Without a host, fragments of the target's own faint image (rejected
    // as too small or faint) are its light.
    bool own = false;
    for (size_t k = 0; host < 0 && k < n_group && !own; ++k)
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
  return images;
}

bool SplitFitter::FitAndName(const std::vector<int>& group, int host, double background,
                             double noise, bool free_scale) {
  const std::vector<BlendImage> images = BlendImages(group, host);
  const DeblendResult fit = DeblendImages(image_, images, background, noise);
  if (!fit.ok) return false;
  double top = 0;
  for (size_t k = 0; k < group.size(); ++k) top = std::max(top, fit.amplitude[k]);
  bool good = FitExplains(fit, top, free_scale, options_);
  // Each sought image is measured when its light is clear enough; one
  // measured away from its prediction means the model is wrong, and nothing
  // is named.
  std::vector<char> measured(group.size(), 0);
  int n_measured = 0;
  for (size_t k = 0; k < group.size() && good; ++k) {
    const PredictedTarget& p = preds_[group[k]];
    if (p.state != TargetImage::kSought) continue;
    measured[k] = FitMeasured(fit, k, top, split_min_contrast_, options_);
    n_measured += measured[k];
    if (measured[k]) good = (fit.uv[k] - images[k].uv).norm() <= p.gate;
  }
  if (!good || n_measured == 0) return false;
  for (size_t k = 0; k < group.size(); ++k) {
    const PredictedTarget& p = preds_[group[k]];
    used_[group[k]] = 1;
    if (!measured[k]) continue;
    Blob b = FittedBlob(fit, images[k], k, noise);
    b.saturated = host >= 0 && blobs_[host].saturated;
    result_->blobs.push_back(b);
    result_->names.push_back(objects_[p.object].name + "/" +
                             objects_[p.object].targets[p.target].name);
  }
  return true;
}

// Unnamed blobs that could hold a merged image, holding a sought, unmatched
// prediction.
std::vector<int> FindHosts(const std::vector<Blob>& blobs,
                           const std::vector<int>& owner,
                           const std::vector<PredictedTarget>& preds) {
  std::vector<int> candidates, hosts;
  for (size_t b = 0; b < blobs.size(); ++b) {
    if (owner[b] == -1 && CanHostMerged(blobs[b]))
      candidates.push_back(static_cast<int>(b));
  }
  for (const PredictedTarget& p : preds) {
    if (p.state != TargetImage::kSought || p.blob >= 0) continue;
    const Eigen::Vector2d at = p.At();
    for (int b : candidates) {
      if (!InsideBlob(blobs[b], at.x(), at.y(), 0.5)) continue;
      if (std::find(hosts.begin(), hosts.end(), b) == hosts.end()) hosts.push_back(b);
    }
  }
  return hosts;
}

// The brightest pixel of the predicted image at `at` (half-width r).
double BrightestNear(const Image& image, const Eigen::Vector2d& at, double r) {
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
  return brightest;
}

// Sought images in no blob that could hold them, nor in a named one: film
// too faint (at a steep entrance angle) for the detector to make a
// component of it. The fit at the predicted place and shape, with the
// background and noise of the object's nearest matched target, decides.
void SplitHostless(const Image& image, const std::vector<Blob>& blobs,
                   const std::vector<int>& owner,
                   const std::vector<PredictedTarget>& preds, double min_contrast,
                   SplitFitter* fitter, const SplitResult& so_far) {
  auto in_some_blob = [&](const Eigen::Vector2d& at) {
    for (size_t b = 0; b < blobs.size(); ++b) {
      if ((owner[b] >= 0 || CanHostMerged(blobs[b])) &&
          InsideBlob(blobs[b], at.x(), at.y(), 0.5))
        return true;
    }
    for (const Blob& b : so_far.blobs) {
      if (InsideBlob(b, at.x(), at.y(), 0.5)) return true;
    }
    return false;
  };
  for (size_t i = 0; i < preds.size(); ++i) {
    const PredictedTarget& p = preds[i];
    if (p.state != TargetImage::kSought || p.blob >= 0 || fitter->used(i) ||
        in_some_blob(p.At()))
      continue;
    // Its neighbours' images that touch it, and lie in no blob either, are
    // fitted with it (a blob's light is fitted as that blob).
    std::vector<int> group = {static_cast<int>(i)};
    for (size_t j = 0; j < preds.size(); ++j) {
      if (j == i || preds[j].blob >= 0 || fitter->used(j) ||
          in_some_blob(preds[j].At()))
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
    const double r = 0.5 * p.size_px.x() + 1.0;
    if (BrightestNear(image, p.At(), r) - background < min_contrast) continue;
    fitter->FitAndName(group, -1, background, std::max(blobs[nearest].noise, 0.5),
                       false);
  }
}

}  // namespace

bool FitExplains(const DeblendResult& fit, double top, bool free_scale,
                 const SplitImagesOptions& split) {
  // Without a blob, nothing but the fit says the light has the predicted
  // shape: its common scale must stay near 1.
  if (!free_scale && std::abs(std::log(fit.scale)) > std::log(kHostlessMaxScale))
    return false;
  return fit.rms <= split.max_rms_noise * fit.noise + split.max_rms_fraction * top;
}

bool FitMeasured(const DeblendResult& fit, size_t k, double top, double min_peak,
                 const SplitImagesOptions& split) {
  return fit.amplitude[k] >= split.min_amplitude * top &&
         fit.amplitude[k] >= split.min_amplitude_noise * fit.noise &&
         fit.peak[k] >= min_peak && fit.sigma_px[k] <= split.max_sigma_px;
}

Blob FittedBlob(const DeblendResult& fit, const BlendImage& image, size_t k,
                double noise) {
  Blob b;
  b.u = fit.uv[k].x();
  b.v = fit.uv[k].y();
  b.sigma_px = fit.sigma_px[k];
  b.major_px = fit.scale * image.major_px;
  b.minor_px = fit.scale * image.minor_px;
  b.diameter_px = std::sqrt(b.major_px * b.minor_px);
  const Eigen::Vector2d major_dir(-image.minor_dir.y(), image.minor_dir.x());
  b.angle_deg = std::atan2(major_dir.y(), major_dir.x()) * 180.0 / M_PI;
  b.background = fit.background;
  b.peak = fit.background + fit.peak[k];
  b.flux = fit.amplitude[k] * M_PI * 0.25 * b.major_px * b.minor_px;
  b.noise = noise;
  b.quality = 0.5;
  b.deblended = true;
  return b;
}

SplitResult SplitMergedImages(const Image& image, const ObjectNamer& namer,
                              const std::vector<ObjectModel>& objects,
                              const std::vector<PoseResult>& results,
                              const std::vector<Blob>& blobs,
                              const std::vector<int>& owner,
                              const IdentifyOptions& options, double min_contrast) {
  SplitResult result;
  const std::vector<PredictedTarget> preds =
      CollectPredictions(namer, objects, results, blobs, owner, options.split);
  SplitFitter fitter(image, objects, blobs, preds, options, min_contrast, &result);
  for (int h : FindHosts(blobs, owner, preds)) {
    const Blob& host = blobs[h];
    std::vector<int> group;
    for (size_t i = 0; i < preds.size(); ++i) {
      if (preds[i].blob >= 0) continue;
      const Eigen::Vector2d at = preds[i].At();
      if (InsideBlob(host, at.x(), at.y(), 0.5)) group.push_back(static_cast<int>(i));
    }
    if (group.empty()) continue;
    bool clash = false;
    for (int i : group) clash = clash || fitter.used(i);
    if (clash) continue;
    if (fitter.FitAndName(group, h, host.background, std::max(host.noise, 0.5), true))
      result.parents.push_back(h);
  }
  if (options.split.hostless) {
    const double hostless_min_contrast =
        min_contrast * options.split.hostless_min_contrast_dn / options.min_contrast_dn;
    SplitHostless(image, blobs, owner, preds, hostless_min_contrast, &fitter, result);
  }
  return result;
}

bool ConfirmedByFitsOf(const ObjectModel& object, const CodedTile& seed_tile,
                       const PoseResult& r, const std::vector<std::string>& split_names,
                       const PoseAcceptOptions& options) {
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

}  // namespace naming
}  // namespace retrotrack
