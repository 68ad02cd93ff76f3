// The orchestrator of naming: the stages of identify.h in order, each in
// its own file (tiles: modules/codes; poses: object_namer.cc, matching.cc,
// focal_search.cc; merged and faint images: split_images.cc).
#include "modules/naming/identify.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <set>

#include <Eigen/Eigenvalues>

#include "modules/codes/dot4.h"
#include "modules/core/check.h"
#include "modules/core/errors.h"
#include "modules/detect/deblend.h"
#include "modules/naming/focal_search.h"
#include "modules/naming/pose_stage.h"
#include "modules/naming/split_images.h"

namespace retrotrack {

using naming::BlobOwners;
using naming::CameraSetup;
using naming::FitExplains;
using naming::FitMeasured;
using naming::FittedBlob;
using naming::ImageBlobs;
using naming::NamingModel;
using naming::ObjectNamer;
using naming::PoseResult;
using naming::Seed;
using naming::SplitResult;

namespace {

using Clock = std::chrono::steady_clock;

double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

// The pose stage's camera: stage 2 with intrinsics, and stages 2a and 4.
CameraSetup NamingSetup(const IdentifyOptions& options, const Camera& camera,
                        bool intrinsics) {
  CameraSetup setup;
  setup.camera = camera;
  setup.intrinsics = setup.lens_known = intrinsics;
  setup.gate_px =
      intrinsics ? options.match.gate_px : options.match.gate_no_intrinsics_px;
  setup.max_rms_px = options.accept.max_rms_px;
  return setup;
}

}  // namespace

void PoseMatchOptions::Check(const std::string& name) const {
  CHECK_OPTION(name, gate_px, gate_px > 0);
  CHECK_OPTION(name, gate_no_intrinsics_px, gate_no_intrinsics_px > 0);
  CHECK_OPTION(name, seed_gate_factor, seed_gate_factor >= 1);
  CHECK_OPTION(name, rms_gate_factor, rms_gate_factor > 0);
  CHECK_OPTION(name, max_view_angle_deg,
               max_view_angle_deg > 0 && max_view_angle_deg <= 90);
  CHECK_OPTION(name, max_size_ratio, max_size_ratio >= 1);
  CHECK_OPTION(name, size_slack_px, size_slack_px >= 0);
  CHECK_OPTION(name, max_elongation_ratio, max_elongation_ratio >= 1);
}

void PoseAcceptOptions::Check(const std::string& name) const {
  CHECK_OPTION(name, max_rms_px, max_rms_px > 0);
  CHECK_OPTION(name, max_rms_no_intrinsics_px, max_rms_no_intrinsics_px > 0);
  CHECK_OPTION(name, min_confirming_targets, min_confirming_targets >= 0);
  CHECK_OPTION(name, min_confirming_no_intrinsics, min_confirming_no_intrinsics >= 0);
  CHECK_OPTION(name, min_coverage, min_coverage >= 0 && min_coverage <= 1);
  CHECK_OPTION(name, coverage_grazing_view_deg,
               coverage_grazing_view_deg > coverage_full_view_deg);
  CHECK_OPTION(name, coverage_grazing_weight,
               coverage_grazing_weight > 0 && coverage_grazing_weight <= 1);
  CHECK_OPTION(name, ambiguity_fraction, ambiguity_fraction > 0);
}

void SplitImagesOptions::Check(const std::string& name) const {
  CHECK_OPTION(name, gate_px, gate_px > 0);
  CHECK_OPTION(name, max_gate_px, max_gate_px >= gate_px);
  CHECK_OPTION(name, max_sigma_px, max_sigma_px > 0);
  CHECK_OPTION(name, min_amplitude, min_amplitude >= 0);
  CHECK_OPTION(name, min_amplitude_noise, min_amplitude_noise >= 0);
  CHECK_OPTION(name, max_rms_noise, max_rms_noise > 0);
  CHECK_OPTION(name, max_rms_fraction, max_rms_fraction >= 0);
  CHECK_OPTION(name, min_contrast_dn, min_contrast_dn >= 0);
  CHECK_OPTION(name, hostless_min_contrast_dn, hostless_min_contrast_dn >= 0);
}

void FocalSearchOptions::Check(const std::string& name) const {
  CHECK_OPTION(name, image_width, image_width >= 0);
  CHECK_OPTION(name, image_height, image_height >= 0);
  CHECK_OPTION(name, min_focal_widths, min_focal_widths > 0);
  CHECK_OPTION(name, max_focal_widths, max_focal_widths > min_focal_widths);
  CHECK_OPTION(name, min_focal_history, min_focal_history >= 1);
  CHECK_OPTION(name, focal_tolerance, focal_tolerance > 0);
}

void IdentifyOptions::Check() const {
  dot4.Check("IdentifyOptions.dot4");
  CHECK_OPTION("IdentifyOptions", min_contrast_dn, min_contrast_dn > 0);
  match.Check("IdentifyOptions.match");
  accept.Check("IdentifyOptions.accept");
  split.Check("IdentifyOptions.split");
  focal.Check("IdentifyOptions.focal");
  apriltag_read.Check();
  CHECK_OPTION("IdentifyOptions", max_apriltag_film_crops,
               max_apriltag_film_crops >= 0);
}

struct TargetIdentifier::Work {
  ImageBlobs blobs;
  std::vector<Eigen::Vector2d> affine;  // where tiles are affine: undistorted pixels
  std::vector<Dot4Reading> dot4;
  std::vector<Seed> seeds;
};

TargetIdentifier::TargetIdentifier(const std::vector<ObjectModel>& objects,
                                   const IdentifyOptions& options,
                                   const std::vector<std::string>& sources)
    : objects_(objects),
      options_(options),
      work_(new Work),
      focal_history_(new naming::FocalHistory) {
  options_.Check();
  codebook_ = BuildCodeBook(objects_, sources);
  dot4_diameter_mm_.assign(Dot4Dictionary().size(), 0.0);
  for (size_t id = 0; id < codebook_.dot4.size(); ++id) {
    if (codebook_.dot4[id] >= 0) {
      dot4_diameter_mm_[id] = codebook_.tiles[codebook_.dot4[id]].dot_diameter_mm;
    }
  }
  if (codebook_.has_apriltag36h11 || codebook_.has_apriltag41h12) {
    apriltag_reader_ = std::make_unique<AprilTileReader>(codebook_.has_apriltag36h11,
                                                         codebook_.has_apriltag41h12,
                                                         options_.apriltag_read);
    april_side_over_dot_ = AprilTileSideOverDot(codebook_, objects_);
    if (options_.apriltag_whole_image || options_.max_apriltag_film_crops > 0) {
      AprilTagOptions crops = options_.apriltag;
      if (!options_.apriltag_whole_image) crops.quad_decimate = 1.0f;
      apriltag_ = std::make_unique<AprilTagDecoder>(codebook_.has_apriltag36h11,
                                                    codebook_.has_apriltag41h12, crops);
      crops.quad_decimate = 2.0f;
      apriltag_half_ = std::make_unique<AprilTagDecoder>(
          codebook_.has_apriltag36h11, codebook_.has_apriltag41h12, crops);
    }
  }
}

TargetIdentifier::~TargetIdentifier() = default;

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
  SplitResult split;
  IdentifyStats first;
  std::vector<std::string> names = Run(image, *blobs, camera, &first, &split);
  // Tags read whose objects went unnamed, their dots too faint to be blobs:
  // the dots measured where the tags put them, and naming run again. Kept
  // when it names more and every name of the first pass stands (stage 4's
  // at the same place). With intrinsics only: without, a second pass would
  // count the image twice in the focal length's history.
  const Clock::time_point t_faint = Clock::now();
  const size_t n = blobs->size();
  std::vector<Blob> faint;
  if (options_.measure_faint_tile_dots && options_.split.enabled && camera != nullptr)
    faint = FaintTileDots(image, *blobs, names);
  if (!faint.empty()) {
    const double first_ms = first.total_ms;
    std::vector<Blob> more = *blobs;
    more.insert(more.end(), faint.begin(), faint.end());
    SplitResult split2;
    IdentifyStats second;
    // Reset however Run leaves (it may throw).
    struct FaintFrom {
      size_t* at;
      ~FaintFrom() { *at = std::numeric_limits<size_t>::max(); }
    } reset{&faint_from_};
    faint_from_ = n;
    const std::vector<std::string> names2 = Run(image, more, camera, &second, &split2);
    std::vector<char> parent(more.size(), 0);
    for (int p : split2.parents) parent[p] = 1;
    bool kept = second.named > first.named;
    for (size_t i = 0; i < n && kept; ++i)
      kept = names[i].empty() || (names2[i] == names[i] && !parent[i]);
    constexpr double kSameFitPx = 0.5;
    for (size_t i = 0; i < split.names.size() && kept; ++i) {
      bool found = false;
      for (size_t j = 0; j < split2.names.size() && !found; ++j) {
        found = split2.names[j] == split.names[i] &&
                std::hypot(split2.blobs[j].u - split.blobs[i].u,
                           split2.blobs[j].v - split.blobs[i].v) <= kSameFitPx;
      }
      kept = found;
    }
    if (kept) {
      names.assign(names2.begin(), names2.begin() + n);
      // The faint dots named (and not split again) join the blobs, before
      // stage 4's.
      for (size_t j = 0; j < faint.size(); ++j) {
        const size_t i = n + j;
        if (names2[i].empty() || parent[i]) continue;
        blobs->push_back(faint[j]);
        names.push_back(names2[i]);
        ++second.faint_tile_dots;
      }
      split = std::move(split2);
      split.parents.erase(
          std::remove_if(split.parents.begin(), split.parents.end(),
                         [&](int p) { return static_cast<size_t>(p) >= n; }),
          split.parents.end());
      first = std::move(second);
    }
    // Both passes' time.
    first.total_ms = first_ms + Ms(t_faint, Clock::now());
  }
  for (int p : split.parents) {
    (*blobs)[p].reject = RejectReason::kMerged;
    names[p].clear();
  }
  blobs->insert(blobs->end(), split.blobs.begin(), split.blobs.end());
  names.insert(names.end(), split.names.begin(), split.names.end());
  if (stats != nullptr) *stats = std::move(first);
  return names;
}

namespace {

// Fits of two poses measuring a target this close measured the same light.
constexpr double kAlikeFitsPx = 0.5;

// A blob this large may be a tag's film (the white border of a 26 px tag
// is about 380 px).
constexpr int kMinFilmAreaPx = 150;
constexpr int kMinAcceptedFilmAreaPx = 400;
// Larger ones are not searched (a 60 px tag's film spans about 200 px).
constexpr double kMaxFilmMajorPx = 400;
// Film blobs with a longer major axis (their tag 80 px or more) are
// searched at half resolution.
constexpr double kHalfResolutionFilmMajorPx = 150;

// The blobs naming may use: accepted by the detector, of min_blob_quality,
// their peak min_contrast over their background, with finite centres.
void PrepareBlobs(const std::vector<Blob>& blobs, const IdentifyOptions& options,
                  double min_contrast, size_t faint_from, ImageBlobs* out,
                  IdentifyStats* stats) {
  // Dots measured where a tag read predicts them: held to the contrast of
  // stage 4's fits, which also measure at a predicted place.
  const double faint_contrast =
      min_contrast * options.split.min_contrast_dn / options.min_contrast_dn;
  const size_t n = blobs.size();
  out->blobs = &blobs;
  out->usable.assign(n, 0);
  out->uv.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const Blob& b = blobs[i];
    out->uv[i] = Eigen::Vector2d(b.u, b.v);
    // A detector that gives no peak (0) is not held to the contrast.
    const bool bright =
        !(b.peak > 0) ||
        b.peak - b.background >= (i >= faint_from ? faint_contrast : min_contrast);
    out->usable[i] = b.reject == RejectReason::kNone &&
                     b.quality >= options.min_blob_quality && bright &&
                     std::isfinite(b.u) && std::isfinite(b.v);
    stats->usable_blobs += out->usable[i];
  }
  out->grid.Build(out->uv, out->usable);
}

// The camera without intrinsics: a pinhole of the image's size, its focal
// length to be found.
Camera PinholeGuess(const Image& image, const FocalSearchOptions& options) {
  Camera model;
  model.width = !image.empty() ? image.width : options.image_width;
  model.height = !image.empty() ? image.height : options.image_height;
  if (model.width <= 0 || model.height <= 0) {
    throw InputError(
        "identify: without intrinsics the image size is needed (an image, or "
        "IdentifyOptions.focal.image_width/height)");
  }
  model.cx = (model.width - 1) / 2.0;
  model.cy = (model.height - 1) / 2.0;
  model.fx = model.fy = 0.0;  // set by the focal search, when it finds one
  return model;
}

// 2a. An object whose pose fits its matches but lacks confirmation or
// coverage (a lone tile in view, the other faces at grazing angles, too
// faint for the detector) may be confirmed by fits of its predicted images
// (stage 4, with every named object's predictions): with the targets those
// measure it must meet the same confirmation (outside its seed tile) and
// coverage as any pose; only one of its poses may, unless those that do
// measure the same targets at the same places (a tile's two planar poses,
// with few targets off it to tell them apart, name alike: the one fitting
// its matches best is taken); and no pose that names the blobs otherwise
// may fit as many. Stage 4 checks it again. Returns which objects were
// promoted.
std::vector<char> ConfirmByFits(const Image& image, const NamingModel& model,
                                const ObjectNamer& namer,
                                const std::vector<Blob>& blobs,
                                const std::vector<std::vector<PoseResult>>& unconfirmed,
                                double min_contrast, std::vector<PoseResult>* results) {
  std::vector<char> promoted(results->size(), 0);
  const double ambiguity = model.options.accept.ambiguity_fraction;
  for (size_t o = 0; o < results->size(); ++o) {
    if ((*results)[o].count > 0) continue;
    const std::vector<int> owner = BlobOwners(*results, blobs.size());
    // The candidates the fits confirm, with what they measure of the object.
    std::vector<std::pair<int, std::vector<std::pair<std::string, Eigen::Vector2d>>>>
        passing;
    const std::string prefix = model.objects[o].name + "/";
    for (size_t c = 0; c < unconfirmed[o].size(); ++c) {
      std::vector<PoseResult> trial = *results;
      trial[o] = unconfirmed[o][c];
      std::vector<int> with = owner;
      bool free = true;
      for (int b : trial[o].blob_of_target) {
        if (b < 0) continue;
        free = free && owner[b] == -1;
        with[b] = static_cast<int>(o);
      }
      if (!free) continue;
      const SplitResult fits = SplitMergedImages(
          image, namer, model.objects, trial, blobs, with, model.options, min_contrast);
      if (ConfirmedByFitsOf(model.objects[o], model.book.tiles[trial[o].seed_tile],
                            trial[o], fits.names, model.options.accept)) {
        std::vector<std::pair<std::string, Eigen::Vector2d>> measured;
        for (size_t i = 0; i < fits.names.size(); ++i) {
          if (fits.names[i].rfind(prefix, 0) == 0)
            measured.emplace_back(fits.names[i],
                                  Eigen::Vector2d(fits.blobs[i].u, fits.blobs[i].v));
        }
        std::sort(measured.begin(), measured.end(),
                  [](const auto& a, const auto& b) { return a.first < b.first; });
        passing.emplace_back(static_cast<int>(c), std::move(measured));
      }
    }
    if (passing.empty()) continue;
    // Several poses confirmed: only when they measure the same targets at
    // the same places (a tile's two planar poses, with few targets off it
    // to tell them apart, name alike), the one fitting its matches best.
    bool alike = true;
    int passed = passing[0].first;
    for (size_t k = 1; k < passing.size() && alike; ++k) {
      const auto& a = passing[0].second;
      const auto& b = passing[k].second;
      alike = a.size() == b.size();
      for (size_t i = 0; i < a.size() && alike; ++i) {
        alike = a[i].first == b[i].first &&
                (a[i].second - b[i].second).norm() <= kAlikeFitsPx;
      }
      if (unconfirmed[o][passing[k].first].rms_px < unconfirmed[o][passed].rms_px)
        passed = passing[k].first;
    }
    if (!alike) continue;
    const PoseResult& best = unconfirmed[o][passed];
    bool rival = false;
    for (size_t c = 0; c < unconfirmed[o].size() && !rival; ++c) {
      const PoseResult& other = unconfirmed[o][c];
      rival = static_cast<int>(c) != passed && other.count >= ambiguity * best.count &&
              ObjectNamer::Conflicts(other.blob_of_target, best.blob_of_target);
    }
    if (rival) continue;
    (*results)[o] = best;
    promoted[o] = 1;
  }
  return promoted;
}

// 2b. A target that another named object's body hides from the camera, even
// in part, cannot be seen whole, so a blob where it would be is something
// else (a glint, the other object's target) or its image cut by the edge:
// its match is dropped.
void DropHiddenByOthers(const std::vector<ObjectModel>& objects,
                        std::vector<PoseResult>* results) {
  const std::vector<const Rigid3d*> poses = naming::NamedPoses(*results);
  for (size_t o = 0; o < results->size(); ++o) {
    PoseResult& r = (*results)[o];
    if (r.count == 0) continue;
    for (size_t t = 0; t < r.blob_of_target.size(); ++t) {
      if (r.blob_of_target[t] < 0 ||
          !HiddenByOtherBodies(objects, poses, static_cast<int>(o), static_cast<int>(t),
                               naming::kLimbMarginMm))
        continue;
      r.blob_of_target[t] = -1;
      --r.count;
    }
  }
}

// An object named on its fits (2a) keeps its names only if the fits of
// every object together still confirm it; otherwise its names go.
void RecheckPromoted(const NamingModel& model, std::vector<char>* promoted,
                     std::vector<int>* owner, std::vector<std::string>* names,
                     std::vector<PoseResult>* results, SplitResult* split) {
  for (size_t o = 0; o < results->size(); ++o) {
    PoseResult& r = (*results)[o];
    if (!(*promoted)[o] ||
        ConfirmedByFitsOf(model.objects[o], model.book.tiles[r.seed_tile], r,
                          split->names, model.options.accept))
      continue;
    for (size_t b = 0; b < owner->size(); ++b) {
      if ((*owner)[b] == static_cast<int>(o)) {
        (*owner)[b] = -1;
        (*names)[b].clear();
      }
    }
    const std::string prefix = model.objects[o].name + "/";
    for (size_t i = split->names.size(); i-- > 0;) {
      if (split->names[i].rfind(prefix, 0) != 0) continue;
      split->names.erase(split->names.begin() + i);
      split->blobs.erase(split->blobs.begin() + i);
    }
    r = PoseResult();
    (*promoted)[o] = 0;
  }
}

// The sightings and tile counts of the stats.
void CountSightings(const NamingModel& model, const std::vector<PoseResult>& results,
                    const std::vector<int>& owner, const std::vector<Seed>& seeds,
                    const SplitResult* split, IdentifyStats* stats) {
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
      const std::string prefix = model.objects[o].name + "/";
      for (const std::string& name : split->names)
        s.targets += name.rfind(prefix, 0) == 0;
    }
    stats->sightings.push_back(s);
  }
  for (const Seed& seed : seeds) {
    const CodedTile& tile = model.book.tiles[seed.tile];
    bool confirmed = results.size() > static_cast<size_t>(tile.object) &&
                     results[tile.object].count > 0;
    for (int k = 0; k < 4 && confirmed; ++k) {
      confirmed = seed.blobs[k] < 0 ||
                  results[tile.object].blob_of_target[tile.targets[k]] == seed.blobs[k];
    }
    if (confirmed) {
      ++stats->tiles_confirmed;
      for (ObjectSighting& s : stats->sightings) {
        if (s.object == tile.object) ++s.tiles_confirmed;
      }
    } else {
      ++stats->tiles_dropped;
    }
  }
}

}  // namespace

std::vector<std::string> TargetIdentifier::Run(const Image& image,
                                               const std::vector<Blob>& blobs,
                                               const Camera* camera,
                                               IdentifyStats* stats_out,
                                               SplitResult* split) {
  const Clock::time_point t_start = Clock::now();
  IdentifyStats stats;
  Work& w = *work_;
  const NamingModel model{objects_, codebook_, options_};
  const size_t n = blobs.size();
  std::vector<std::string> names(n);
  stats.blobs = static_cast<int>(n);
  bool sixteen_bit = !image.empty() && image.bits == 16;
  for (size_t i = 0; i < n && image.empty(); ++i)
    sixteen_bit = sixteen_bit || blobs[i].peak > 255;
  const double min_contrast = options_.min_contrast_dn * (sixteen_bit ? 256.0 : 1.0);
  PrepareBlobs(blobs, options_, min_contrast, faint_from_, &w.blobs, &stats);
  const bool intrinsics = camera != nullptr;
  Camera cam = intrinsics ? *camera : PinholeGuess(image, options_.focal);

  // 1. Tiles.
  ReadTiles(image, cam, intrinsics, &stats);
  const Clock::time_point t_pose = Clock::now();

  // 2. Poses.
  std::vector<PoseResult> results;
  std::vector<std::vector<PoseResult>> unconfirmed;
  if (!w.seeds.empty()) {
    if (intrinsics) {
      CameraSetup setup = NamingSetup(options_, cam, true);
      results = naming::NameAllObjects(ObjectNamer(model, setup, w.blobs),
                                       objects_.size(), w.seeds, &unconfirmed);
    } else {
      results = naming::NameWithoutIntrinsics(model, w.blobs, w.seeds, &cam,
                                              focal_history_.get(), &unconfirmed);
    }
  }
  stats.focal_px = cam.fx;

  // Stages 2a and 4 see the camera as named with; made when needed (it
  // undistorts every blob).
  const bool stage4 = split != nullptr && options_.split.enabled && !image.empty();
  std::optional<ObjectNamer> split_namer;
  auto namer_for_fits = [&]() -> const ObjectNamer& {
    if (!split_namer)
      split_namer.emplace(model, NamingSetup(options_, cam, intrinsics), w.blobs);
    return *split_namer;
  };
  std::vector<char> promoted(objects_.size(), 0);
  if (!unconfirmed.empty() && stage4 && options_.split.confirm_by_fits) {
    promoted = ConfirmByFits(image, model, namer_for_fits(), blobs, unconfirmed,
                             min_contrast, &results);
  }
  DropHiddenByOthers(objects_, &results);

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

  // 4. Merged and faint images.
  bool any_named = false;
  for (const PoseResult& r : results) any_named = any_named || r.count > 0;
  if (stage4 && any_named) {
    *split = SplitMergedImages(image, namer_for_fits(), objects_, results, blobs, owner,
                               options_, min_contrast);
    RecheckPromoted(model, &promoted, &owner, &names, &results, split);
    stats.deblended = static_cast<int>(split->blobs.size());
  }
  for (char p : promoted) stats.confirmed_by_fits += p;
  CountSightings(model, results, owner, w.seeds, split, &stats);
  for (const std::string& name : names) stats.named += !name.empty();
  stats.named += stats.deblended;
  const Clock::time_point t_end = Clock::now();
  stats.pose_ms = Ms(t_pose, t_split);
  stats.split_ms = Ms(t_split, t_end);
  stats.total_ms = Ms(t_start, t_end);
  if (stats_out != nullptr) *stats_out = std::move(stats);
  return names;
}

void TargetIdentifier::ReadTiles(const Image& image, const Camera& camera,
                                 bool intrinsics, IdentifyStats* stats) {
  Work& w = *work_;
  const size_t n = w.blobs.uv.size();
  const Clock::time_point t_dot4 = Clock::now();
  w.affine.resize(n);
  for (size_t i = 0; i < n; ++i) {
    if (!w.blobs.usable[i]) continue;
    w.affine[i] = intrinsics
                      ? Eigen::Vector2d(camera.fx, camera.fy)
                                .cwiseProduct(camera.ImageToNormalized(w.blobs.uv[i])) +
                            Eigen::Vector2d(camera.cx, camera.cy)
                      : w.blobs.uv[i];
  }
  w.dot4.clear();
  DecodeDot4Tiles(w.affine, *w.blobs.blobs, w.blobs.usable, dot4_diameter_mm_,
                  options_.dot4, &w.dot4);
  stats->dot4_candidates = static_cast<int>(w.dot4.size());
  w.seeds.clear();
  for (const Dot4Reading& r : w.dot4) {
    Seed s;
    s.tile = codebook_.dot4[r.code_id];
    s.blobs = r.blobs;
    w.seeds.push_back(s);
  }
  const Clock::time_point t_april = Clock::now();
  stats->tiles_ms = Ms(t_dot4, t_april);
  if (apriltag_reader_ && options_.decode_apriltags && !image.empty()) {
    std::vector<std::array<int, 4>> unread;
    std::vector<AprilTagReading> readings =
        apriltag_reader_->Read(image, *w.blobs.blobs, w.blobs.usable,
                               april_side_over_dot_.first, april_side_over_dot_.second,
                               options_.name_unread_apriltags ? &unread : nullptr);
    stats->apriltag_candidates = apriltag_reader_->candidates();
    if (apriltag_ && options_.apriltag_whole_image) {
      const std::vector<AprilTagReading> whole = apriltag_->Decode(image);
      readings.insert(readings.end(), whole.begin(), whole.end());
    } else if (apriltag_) {
      // Film blobs no reading covers: libapriltag in a crop about each,
      // the largest first.
      const std::vector<Blob>& all = *w.blobs.blobs;
      std::vector<std::pair<int, int>> films;  // (-area, blob)
      for (size_t b = 0; b < all.size(); ++b) {
        // A film's blob: its ring (ragged) or the film with dots merged
        // into it, large, no streak (a tilt to 70 degrees leaves a third).
        const Blob& f = all[b];
        // Accepted as one round blob too: the film with its dots merged
        // can pass for a disc (then larger than a 26 px tag's ring).
        const bool film_like =
            f.reject == RejectReason::kLowFill || f.reject == RejectReason::kMerged ||
            f.reject == RejectReason::kTooLarge ||
            (f.reject == RejectReason::kNone && f.area_px >= kMinAcceptedFilmAreaPx);
        if (film_like && f.area_px >= kMinFilmAreaPx && std::isfinite(f.u) &&
            std::isfinite(f.v) && f.major_px > 0 && f.major_px <= kMaxFilmMajorPx &&
            f.minor_px >= 0.33 * f.major_px) {
          films.emplace_back(-f.area_px, static_cast<int>(b));
        }
      }
      std::sort(films.begin(), films.end());
      for (const auto& [area, b] : films) {
        if (stats->apriltag_crops >= options_.max_apriltag_film_crops) break;
        const Blob& film = all[b];
        bool covered = false;
        for (const AprilTagReading& r : readings) {
          const Eigen::Vector3d t =
              r.H_image_tag.inverse() * Eigen::Vector3d(film.u, film.v, 1.0);
          covered = covered || (t.z() != 0 && std::abs(t.x() / t.z()) < 2.5 &&
                                std::abs(t.y() / t.z()) < 2.5);
        }
        if (covered) continue;
        ++stats->apriltag_crops;
        // The film's ring spans 3.7 tag units along its axes (the tag 2),
        // with merged dots up to about 4.5: half the axis and a margin hold
        // the tag and its white border. A large one is searched at half
        // resolution (its tag 40 px or more there).
        const int half = static_cast<int>(std::ceil(0.55 * film.major_px)) + 4;
        AprilTagDecoder& decoder =
            film.major_px > kHalfResolutionFilmMajorPx ? *apriltag_half_ : *apriltag_;
        const std::vector<AprilTagReading> found = decoder.DecodeRegion(
            image, static_cast<int>(film.u) - half, static_cast<int>(film.v) - half,
            2 * half + 1, 2 * half + 1);
        readings.insert(readings.end(), found.begin(), found.end());
      }
    }
    for (const AprilTagReading& r : readings) {
      const int tile = codebook_.Find(r.family, r.id);
      if (tile < 0) continue;
      ++stats->apriltag_readings;
      // The four dots' blobs (apriltag_tile.h: predicted by the homography,
      // gated, unrivalled, blobs on the tag itself left out).
      Seed s;
      s.tile = tile;
      for (int k = 0; k < 4; ++k) s.predicted_uv[k] = r.DotImage(k);
      if (MatchAprilTileDots(r, w.blobs.uv, w.blobs.usable, &s.blobs))
        w.seeds.push_back(s);
    }
    // Tiles that look like one but whose tag did not read: each AprilTag
    // tile of the code book in each rotation.
    stats->apriltag_unread = static_cast<int>(unread.size());
    for (const std::array<int, 4>& quad : unread) {
      for (size_t t = 0; t < codebook_.tiles.size(); ++t) {
        if (codebook_.tiles[t].family == CodeFamily::kDot4) continue;
        for (int turn = 0; turn < 4; ++turn) {
          Seed s;
          s.tile = static_cast<int>(t);
          s.coded = false;
          for (int k = 0; k < 4; ++k) s.blobs[k] = quad[(k + turn) % 4];
          w.seeds.push_back(s);
        }
      }
    }
  }
  stats->apriltag_ms = Ms(t_april, Clock::now());
  stats->seeds = static_cast<int>(w.seeds.size());
}

std::vector<Blob> TargetIdentifier::FaintTileDots(
    const Image& image, const std::vector<Blob>& blobs,
    const std::vector<std::string>& names) const {
  std::vector<Blob> found;
  if (image.empty()) return found;
  const SplitImagesOptions& split = options_.split;
  const double scale_dn = image.bits == 16 ? 256.0 : 1.0;
  std::vector<char> named(objects_.size(), 0);
  for (size_t o = 0; o < objects_.size(); ++o) {
    const std::string prefix = objects_[o].name + "/";
    for (const std::string& name : names)
      named[o] = named[o] || name.rfind(prefix, 0) == 0;
  }
  std::set<std::pair<int, int>> done;  // (tile, dot)
  for (const Seed& seed : work_->seeds) {
    if (!seed.coded) continue;
    const CodedTile& tile = codebook_.tiles[seed.tile];
    if (tile.family == CodeFamily::kDot4 || named[tile.object]) continue;
    const ObjectModel& object = objects_[tile.object];
    // The tile's side in the object (mm): its dots' square.
    const double side_mm =
        (object.targets[tile.targets[1]].xyz - object.targets[tile.targets[0]].xyz)
            .norm();
    if (!(side_mm > 0)) continue;
    const std::array<Eigen::Vector2d, 4>& uv = seed.predicted_uv;
    const double side_px = 0.25 * ((uv[1] - uv[0]).norm() + (uv[2] - uv[1]).norm() +
                                   (uv[3] - uv[2]).norm() + (uv[0] - uv[3]).norm());
    const double gate = std::max(3.0, 0.06 * side_px);  // as MatchAprilTileDots'
    for (int k = 0; k < 4; ++k) {
      if (seed.blobs[k] >= 0 || !done.insert({seed.tile, k}).second) continue;
      const Target& target = object.targets[tile.targets[k]];
      // The dot's ellipse: the tile's sides at dot k map mm to pixels.
      Eigen::Matrix2d A;
      A.col(0) = (uv[(k + 1) % 4] - uv[k]) / side_mm;
      A.col(1) = (uv[(k + 3) % 4] - uv[k]) / side_mm;
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(A * A.transpose());
      const double r = 0.5 * target.diameter_mm;
      BlendImage im;
      im.uv = uv[k];
      im.major_px = 2 * r * std::sqrt(std::max(0.0, eig.eigenvalues()(1)));
      im.minor_px = 2 * r * std::sqrt(std::max(0.0, eig.eigenvalues()(0)));
      im.minor_dir = eig.eigenvectors().col(0);
      if (!(im.minor_px >= 1.0) || !uv[k].allFinite()) continue;
      // Background and noise of the nearest blob (the detector's grid).
      const Blob* near = nullptr;
      double d2 = 1e18;
      for (const Blob& b : blobs) {
        const double e = (Eigen::Vector2d(b.u, b.v) - uv[k]).squaredNorm();
        if (e < d2 && std::isfinite(b.background) && b.noise > 0) {
          d2 = e;
          near = &b;
        }
      }
      if (near == nullptr) continue;
      const double noise = std::max(near->noise, 0.5);
      const DeblendResult fit = DeblendImages(image, {im}, near->background, noise);
      if (!fit.ok || !FitExplains(fit, fit.amplitude[0], false, split) ||
          !FitMeasured(fit, 0, fit.amplitude[0], split.min_contrast_dn * scale_dn,
                       split) ||
          (fit.uv[0] - uv[k]).norm() > gate)
        continue;
      found.push_back(FittedBlob(fit, im, 0, noise));
    }
  }
  return found;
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
