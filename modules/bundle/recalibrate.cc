#include "modules/bundle/recalibrate.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>

#include "modules/core/check.h"
#include "modules/core/errors.h"
#include "modules/pose/refine.h"

namespace retrotrack {

void RecalibrateOptions::Check() const {
  moved.Check();
  CHECK_OPTION("RecalibrateOptions", min_pose_targets, min_pose_targets >= 4);
}

namespace {

using FrameObject = std::pair<int, int>;

// T_camera_object of one image of an object through a known camera: SQPnP
// on the undistorted images, then the robust fit through the full model.
bool PoseInCamera(const Camera& camera, const ObjectImage& image,
                  Rigid3d* T_camera_object) {
  std::vector<cv::Point3d> X;
  std::vector<cv::Point2d> x;
  PoseView view;
  view.camera = &camera;
  for (int k = 0; k < image.size(); ++k) {
    const Eigen::Vector3d& p = image.xyz_object[k];
    const Eigen::Vector2d xn = camera.ImageToNormalized(image.uv_px[k]);
    X.emplace_back(p.x(), p.y(), p.z());
    x.emplace_back(xn.x(), xn.y());
    view.AddObservation(p, image.uv_px[k],
                        image.sigma_px.empty() ? 1.0 : image.sigma_px[k]);
  }
  cv::Mat rvec, tvec;
  try {
    if (!cv::solvePnP(X, x, cv::Matx33d::eye(), cv::noArray(), rvec, tvec, false,
                      cv::SOLVEPNP_SQPNP)) {
      return false;
    }
  } catch (const cv::Exception&) {
    return false;  // degenerate points
  }
  cv::Matx33d R_cv;
  cv::Rodrigues(rvec, R_cv);
  Eigen::Matrix3d R;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) R(i, j) = R_cv(i, j);
  }
  *T_camera_object = Rigid3d::FromRotationTranslation(
      R, Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
  // Robust as tracking's seeds (TrackOptions::RobustRefineOptions).
  PoseRefineOptions refine;
  refine.loss = PoseLoss::kHuber;
  refine.max_iterations = 30;
  return T_camera_object->translation.allFinite() &&
         RefinePose(view, refine, T_camera_object);
}

// Adds every camera's observations of the (frame, object)s in index.
void AddObservations(const CalibrationInput& input,
                     const std::map<FrameObject, int>& index,
                     const std::vector<bool>& cameras, NetworkProblem* problem) {
  for (size_t c = 0; c < input.images.size(); ++c) {
    if (!cameras[c]) continue;
    for (const auto& [fo, image] : input.images[c]) {
      const auto it = index.find(fo);
      if (it == index.end()) continue;
      for (int k = 0; k < image.size(); ++k) {
        problem->observations.push_back(
            {static_cast<int>(c), it->second, image.xyz_object[k], image.uv_px[k],
             image.sigma_px.empty() ? 1.0 : image.sigma_px[k], false});
      }
    }
  }
}

// Step 1: every (frame, object) a shared camera poses, through the earlier
// network held fixed. problem->cameras holds every input camera (the
// others without observations).
void PoseThroughReference(const CalibrationInput& input, const Network& reference,
                          const std::vector<int>& ref, const CalibrateOptions& options,
                          const RecalibrateOptions& recalibrate,
                          NetworkProblem* problem, std::map<FrameObject, int>* index,
                          AdjustSummary* summary) {
  const int n = static_cast<int>(input.cameras.size());
  problem->cameras.assign(n, NetworkProblem::CameraState());
  std::map<FrameObject, int> best;  // targets of the start's image
  AdjustOptions adjust = options.adjust;
  adjust.fixed_cameras.clear();
  adjust.fixed_intrinsics.clear();
  for (int i = 0; i < Camera::kNumParams; ++i) adjust.fixed_intrinsics.push_back(i);
  for (int c = 0; c < n; ++c) {
    adjust.fixed_cameras.push_back(c);
    if (ref[c] < 0) continue;
    const NetworkCamera& old = reference.cameras[ref[c]];
    problem->cameras[c] = {old.camera, old.T_camera_world};
    adjust.world_camera = c;
    for (const auto& [fo, image] : input.images[c]) {
      Rigid3d T_camera_object;
      if (image.size() < recalibrate.min_pose_targets ||
          !PoseInCamera(old.camera, image, &T_camera_object)) {
        continue;
      }
      const Rigid3d T_world_object = old.T_camera_world.Inverse() * T_camera_object;
      const auto it = index->find(fo);
      if (it == index->end()) {
        (*index)[fo] = static_cast<int>(problem->frames.size());
        problem->frames.push_back({fo.first, T_world_object});
        best[fo] = image.size();
      } else if (image.size() > best[fo]) {
        problem->frames[it->second].T_world_object = T_world_object;
        best[fo] = image.size();
      }
    }
  }
  std::vector<bool> shared(n);
  for (int c = 0; c < n; ++c) shared[c] = ref[c] >= 0;
  AddObservations(input, *index, shared, problem);
  AdjustNetwork(adjust, problem, summary);
}

// Step 2: cameras the earlier network lacks, started from their own images
// and placed from step 1's object poses. Fills their states and, for the
// (frame, object)s only they see, a pose from the camera that saw most.
bool StartNewCameras(const CalibrationInput& input, const std::vector<int>& ref,
                     const CalibrateOptions& options, NetworkProblem* problem,
                     std::map<FrameObject, int>* index, CalibrationResult* result) {
  const int n = static_cast<int>(input.cameras.size());
  int objects = 1;
  for (const auto& per_camera : input.images) {
    for (const auto& [fo, image] : per_camera)
      objects = std::max(objects, fo.second + 1);
  }
  const auto key = [&](const FrameObject& fo) {
    return static_cast<int>(static_cast<long long>(fo.first) * objects + fo.second);
  };
  // Sightings: [0] the world, which "sees" every posed object at its pose.
  std::vector<std::map<int, Rigid3d>> sightings(1);
  for (const auto& [fo, f] : *index)
    sightings[0][key(fo)] = problem->frames[f].T_world_object;
  std::vector<int> fresh;
  std::vector<std::vector<FrameObject>> keys;
  result->inits.assign(n, CameraInit());
  std::string failed;
  for (int c = 0; c < n; ++c) {
    if (ref[c] >= 0) continue;
    std::vector<ObjectImage> images;
    std::vector<FrameObject> fos;
    for (const auto& [fo, image] : input.images[c]) {
      images.push_back(image);
      fos.push_back(fo);
    }
    CameraInit& init = result->inits[c];
    if (!InitializeCamera(images, input.cameras[c].width, input.cameras[c].height,
                          options.init, &init)) {
      failed += (failed.empty() ? "" : "; ") + input.cameras[c].id + ": " + init.error;
      continue;
    }
    init.camera.id = input.cameras[c].id;
    fresh.push_back(c);
    keys.emplace_back();
    sightings.emplace_back();
    for (size_t i = 0; i < init.used.size(); ++i) {
      keys.back().push_back(fos[init.used[i]]);
      sightings.back()[key(fos[init.used[i]])] = init.T_camera_object[i];
    }
  }
  if (!failed.empty()) {
    result->error = "cannot start camera(s) the earlier network lacks: " + failed;
    return false;
  }
  if (fresh.empty()) return true;
  CameraGraphOptions graph = options.graph;
  graph.reference = 0;
  BuildCameraGraph(sightings, graph, &result->graph);
  std::string unplaced;
  for (size_t j = 0; j < fresh.size(); ++j) {
    if (!result->graph.placed[j + 1]) {
      unplaced += (unplaced.empty() ? "" : ", ") + input.cameras[fresh[j]].id;
    }
  }
  if (!unplaced.empty()) {
    result->error = "camera(s) " + unplaced +
                    " the earlier network lacks share no agreeing frames with it";
    return false;
  }
  std::map<FrameObject, int> best;
  for (size_t j = 0; j < fresh.size(); ++j) {
    const int c = fresh[j];
    problem->cameras[c] = {result->inits[c].camera,
                           result->graph.T_camera_reference[j + 1]};
    for (size_t i = 0; i < keys[j].size(); ++i) {
      const FrameObject& fo = keys[j][i];
      if (index->count(fo) > 0 && best.count(fo) == 0) continue;  // posed in step 1
      const int count = input.images[c].at(fo).size();
      const Rigid3d T_world_object = problem->cameras[c].T_camera_world.Inverse() *
                                     result->inits[c].T_camera_object[i];
      if (best.count(fo) == 0) {
        (*index)[fo] = static_cast<int>(problem->frames.size());
        problem->frames.push_back({fo.first, T_world_object});
        best[fo] = count;
      } else if (count > best[fo]) {
        problem->frames[index->at(fo)].T_world_object = T_world_object;
        best[fo] = count;
      }
    }
  }
  return true;
}

// The median depth of a camera's used observations in the adjusted problem:
// its working distance.
std::vector<double> WorkingDistances(const NetworkProblem& problem) {
  std::vector<std::vector<double>> depth(problem.cameras.size());
  for (const NetworkProblem::Observation& o : problem.observations) {
    if (o.rejected) continue;
    const Eigen::Vector3d p = problem.cameras[o.camera].T_camera_world *
                              (problem.frames[o.frame].T_world_object * o.xyz_object);
    depth[o.camera].push_back(p.z());
  }
  std::vector<double> lever(problem.cameras.size(), 1.0);
  for (size_t c = 0; c < depth.size(); ++c) {
    if (depth[c].empty()) continue;
    std::nth_element(depth[c].begin(), depth[c].begin() + depth[c].size() / 2,
                     depth[c].end());
    lever[c] = std::max(1.0, depth[c][depth[c].size() / 2]);
  }
  return lever;
}

// Per frame of problem (its index), that of the same (frame, object) in
// other_index, or -1.
std::vector<int> SameFrames(const NetworkProblem& problem,
                            const std::map<FrameObject, int>& index,
                            const std::map<FrameObject, int>& other_index) {
  std::vector<int> same(problem.frames.size(), -1);
  for (const auto& [fo, f] : index) {
    const auto it = other_index.find(fo);
    if (it != other_index.end()) same[f] = it->second;
  }
  return same;
}

// rms_px_before: the adjusted problem's used observations, through the
// earlier network's cameras and the objects' poses in unmoved (index
// same[frame]).
std::vector<double> RmsBefore(const NetworkProblem& after, const std::vector<int>& same,
                              const NetworkProblem& unmoved, const Network& reference,
                              const std::vector<int>& ref) {
  const size_t n = after.cameras.size();
  std::vector<double> sum(n, 0.0);
  std::vector<int> count(n, 0);
  for (const NetworkProblem::Observation& o : after.observations) {
    if (o.rejected || same[o.frame] < 0 || ref[o.camera] < 0) continue;
    const NetworkCamera& c = reference.cameras[ref[o.camera]];
    Eigen::Vector2d uv;
    if (!c.camera.Project(
            c.T_camera_world *
                (unmoved.frames[same[o.frame]].T_world_object * o.xyz_object),
            &uv)) {
      continue;
    }
    sum[o.camera] += (uv - o.uv_px).squaredNorm();
    ++count[o.camera];
  }
  std::vector<double> rms(n, 0.0);
  for (size_t c = 0; c < n; ++c)
    rms[c] = count[c] > 0 ? std::sqrt(sum[c] / count[c]) : 0;
  return rms;
}

// The adjustment's options: the world held by the shared camera with the
// most observations. *held: the same for the check, with the shared cameras'
// intrinsics held too (unless asked otherwise).
AdjustOptions AdjustFromReference(const CalibrateOptions& options,
                                  const RecalibrateOptions& recalibrate,
                                  const std::vector<int>& ref,
                                  const NetworkProblem& problem, AdjustOptions* held) {
  const int n = static_cast<int>(problem.cameras.size());
  std::vector<int> seen(n, 0);
  for (const NetworkProblem::Observation& o : problem.observations) ++seen[o.camera];
  AdjustOptions adjust = options.adjust;
  adjust.world_camera = -1;
  for (int c = 0; c < n; ++c) {
    if (ref[c] >= 0 &&
        (adjust.world_camera < 0 || seen[c] > seen[adjust.world_camera])) {
      adjust.world_camera = c;
    }
  }
  for (int c = 0; c < n; ++c) {
    const auto& ids = options.fixed_camera_ids;
    if (std::find(ids.begin(), ids.end(), problem.cameras[c].camera.id) != ids.end()) {
      adjust.fixed_camera_intrinsics.push_back(c);
    }
  }
  *held = adjust;
  for (int c = 0; c < n; ++c) {
    if (ref[c] >= 0 && recalibrate.check_with_lenses_held) {
      held->fixed_camera_intrinsics.push_back(c);
    }
  }
  return adjust;
}

// T_reference_world of the adjusted problem: the rigid transform that best
// maps its used targets onto where the earlier network's unmoved cameras put
// them (the objects' poses in unmoved, index same[frame]).
Rigid3d ObjectsAlignment(const NetworkProblem& problem, const std::vector<int>& same,
                         const NetworkProblem& unmoved) {
  std::vector<Eigen::Vector3d> from, to;
  for (const NetworkProblem::Observation& o : problem.observations) {
    if (o.rejected || same[o.frame] < 0) continue;
    from.push_back(problem.frames[o.frame].T_world_object * o.xyz_object);
    to.push_back(unmoved.frames[same[o.frame]].T_world_object * o.xyz_object);
  }
  THROW_CHECK(!from.empty());
  Eigen::Matrix3Xd a(3, from.size()), b(3, to.size());
  for (size_t i = 0; i < from.size(); ++i) {
    a.col(i) = from[i];
    b.col(i) = to[i];
  }
  return Rigid3d::FromMatrix(Eigen::umeyama(a, b, false));
}

// False (naming them) when cameras see fewer than min_images posed
// (frame, object)s: a shared camera would otherwise keep the earlier pose
// unchecked.
bool EveryCameraSeesEnough(const CalibrationInput& input, const NetworkProblem& problem,
                           int min_images, CalibrationResult* result) {
  std::vector<std::set<int>> frames(problem.cameras.size());
  for (const NetworkProblem::Observation& o : problem.observations) {
    frames[o.camera].insert(o.frame);
  }
  std::string few;
  for (size_t c = 0; c < frames.size(); ++c) {
    if (static_cast<int>(frames[c].size()) < min_images) {
      few += (few.empty() ? "" : ", ") + input.cameras[c].id + " (" +
             std::to_string(frames[c].size()) + ")";
    }
  }
  if (few.empty()) return true;
  result->error = "camera(s) " + few + " see fewer than " + std::to_string(min_images) +
                  " posed images of the objects";
  return false;
}

// The adjusted network in its own world.
Network NetworkFromProblem(const CalibrationInput& input, const NetworkProblem& problem,
                           const AdjustSummary& summary) {
  Network network;
  for (size_t c = 0; c < problem.cameras.size(); ++c) {
    NetworkCamera camera;
    camera.camera = problem.cameras[c].camera;
    camera.camera.id = input.cameras[c].id;
    camera.camera.width = input.cameras[c].width;
    camera.camera.height = input.cameras[c].height;
    camera.T_camera_world = problem.cameras[c].T_camera_world;
    camera.extra["rms_px"] = summary.cameras[c].rms_px;
    camera.extra["observations"] = summary.cameras[c].observations;
    network.cameras.push_back(camera);
  }
  return network;
}

}  // namespace

bool RecalibrateNetwork(const CalibrationInput& input_in, const Network& reference,
                        const CalibrateOptions& options,
                        const RecalibrateOptions& recalibrate,
                        CalibrationResult* result, RecalibrationCheck* check) {
  recalibrate.Check();
  CalibrationInput input = input_in;
  input.images.resize(input.cameras.size());
  const int n = static_cast<int>(input.cameras.size());
  *result = CalibrationResult();
  *check = RecalibrationCheck();
  int shared = 0;
  for (int c = 0; c < n; ++c) {
    check->reference.push_back(reference.FindCamera(input.cameras[c].id));
    shared += check->reference.back() >= 0;
  }
  if (shared == 0) {
    result->error = "the earlier network holds none of the cameras";
    return false;
  }
  // 1. The objects' poses through the earlier network.
  NetworkProblem before;
  std::map<FrameObject, int> index;
  AdjustSummary start;
  PoseThroughReference(input, reference, check->reference, options, recalibrate,
                       &before, &index, &start);
  // 2. The cameras it lacks.
  NetworkProblem problem;
  problem.cameras = before.cameras;
  problem.frames = before.frames;
  if (!StartNewCameras(input, check->reference, options, &problem, &index, result)) {
    return false;
  }
  AddObservations(input, index, std::vector<bool>(n, true), &problem);
  if (!EveryCameraSeesEnough(input, problem, options.init.min_images, result)) {
    return false;
  }
  // 3. The check: the poses adjusted with the shared cameras' intrinsics
  // held, aligned onto the earlier world on the cameras that did not move.
  const AdjustOptions adjust = AdjustFromReference(
      options, recalibrate, check->reference, problem, &check->held_adjust);
  AdjustNetwork(check->held_adjust, &problem, &check->held);
  std::string error;
  if (!EstimateNetworkCovariance(check->held_adjust, problem, recalibrate.covariance,
                                 &check->covariance, &error) ||
      !AlignOnUnmovedCameras(reference, NetworkFromProblem(input, problem, check->held),
                             check->covariance.poses, WorkingDistances(problem),
                             recalibrate.moved, &check->alignment, &error)) {
    result->error = error;
    return false;
  }
  // 4. Everything adjusted from there: the new network, in the earlier world
  // as the earlier network's unmoved cameras measure the objects it saw.
  AdjustNetwork(adjust, &problem, &result->summary);
  result->network = NetworkFromProblem(input, problem, result->summary);
  std::vector<int> unmoved_ref(n, -1);
  for (int c : check->alignment.unmoved) unmoved_ref[c] = check->reference[c];
  NetworkProblem through_unmoved;
  std::map<FrameObject, int> unmoved_index;
  PoseThroughReference(input, reference, unmoved_ref, options, recalibrate,
                       &through_unmoved, &unmoved_index, &check->before);
  const std::vector<int> same = SameFrames(problem, index, unmoved_index);
  const Rigid3d T = ObjectsAlignment(problem, same, through_unmoved);
  const Rigid3d T_inverse = T.Inverse();
  result->network.world = reference.world;
  for (NetworkCamera& c : result->network.cameras) {
    c.T_camera_world = c.T_camera_world * T_inverse;
  }
  for (const auto& [fo, f] : index) {
    result->T_world_object[fo] = T * problem.frames[f].T_world_object;
  }
  check->rms_px_before =
      RmsBefore(problem, same, through_unmoved, reference, check->reference);
  // What the result can be trusted for, as after a calibration from scratch.
  result->frame_objects.assign(problem.frames.size(), {0, 0});
  for (const auto& [fo, f] : index) result->frame_objects[f] = fo;
  FinishCalibration(input, adjust, std::move(problem), result);
  return true;
}

NetworkCheck ToNetworkCheck(const Network& reference, const CalibrationResult& result,
                            const RecalibrationCheck& check,
                            const std::string& reference_path) {
  NetworkCheck out;
  out.reference = reference_path;
  nlohmann::json fresh = nlohmann::json::array();
  for (size_t c = 0; c < result.network.cameras.size(); ++c) {
    const std::string& id = result.network.cameras[c].camera.id;
    if (check.reference[c] < 0) {
      fresh.push_back(id);
      continue;
    }
    const CameraMove& move = check.alignment.cameras[c];
    NetworkCheckCamera camera;
    camera.id = id;
    camera.moved = move.moved;
    camera.dt_mm = move.dt_mm;
    camera.dr_deg = move.dr_deg;
    camera.rms_px_before = check.rms_px_before[c];
    camera.rms_px_after = result.summary.cameras[c].rms_px;
    camera.extra["sigma_dt_mm"] = move.sigma_dt_mm;
    camera.extra["sigma_dr_deg"] = move.sigma_dr_deg;
    camera.extra["limit_dt_mm"] = move.limit_dt_mm;
    camera.extra["limit_dr_deg"] = move.limit_dr_deg;
    camera.extra["working_distance_mm"] = move.lever_mm;
    camera.extra["rms_px_lens_held"] = check.held.cameras[c].rms_px;
    out.cameras.push_back(camera);
  }
  nlohmann::json unseen = nlohmann::json::array();
  for (const NetworkCamera& c : reference.cameras) {
    if (result.network.FindCamera(c.camera.id) < 0) unseen.push_back(c.camera.id);
  }
  nlohmann::json unmoved = nlohmann::json::array();
  for (int c : check.alignment.unmoved)
    unmoved.push_back(result.network.cameras[c].camera.id);
  out.extra["aligned_on"] = unmoved;
  out.extra["k_sigma"] = check.alignment.options.k_sigma;
  out.extra["floor_mm"] = check.alignment.options.floor_mm;
  out.extra["variance_factor"] = check.covariance.variance_factor;
  if (!fresh.empty()) out.extra["new_cameras"] = fresh;
  if (!unseen.empty()) out.extra["cameras_not_seen"] = unseen;
  return out;
}

}  // namespace retrotrack
