#include "modules/bundle/calibrate.h"

#include <algorithm>
#include <utility>

#include "modules/bundle/covariance.h"
#include "modules/core/check.h"
#include "modules/core/errors.h"

namespace retrotrack {

void CalibrationInput::Add(int camera, int frame, int object,
                           const Eigen::Vector3d& xyz, const Eigen::Vector2d& uv,
                           double sigma) {
  THROW_CHECK(camera >= 0 && camera < static_cast<int>(cameras.size()));
  images.resize(cameras.size());
  ObjectImage& image = images[camera][{frame, object}];
  image.frame = frame;
  image.Add(xyz, uv, sigma);
}

namespace {

const char* const kParamNames[Camera::kNumParams] = {
    "fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2",   "k3",
    "k4", "k5", "k6", "s1", "s2", "s3", "s4", "tauX", "tauY"};

}  // namespace

bool IsParameterName(const std::string& name) {
  for (const char* p : kParamNames) {
    if (name == p) return true;
  }
  return name == "intrinsics" || name == "focal" || name == "principal" ||
         name == "distortion";
}

std::vector<int> FixedIntrinsics(const std::vector<std::string>& names) {
  std::vector<int> fixed;
  for (const std::string& name : names) {
    const auto add = [&](int first, int last) {
      for (int i = first; i <= last; ++i) fixed.push_back(i);
    };
    if (name == "intrinsics") {
      add(0, Camera::kNumParams - 1);
    } else if (name == "focal") {
      add(0, 1);
    } else if (name == "principal") {
      add(2, 3);
    } else if (name == "distortion") {
      add(4, Camera::kNumParams - 1);
    } else {
      int index = -1;
      for (int i = 0; i < Camera::kNumParams; ++i) {
        if (name == kParamNames[i]) index = i;
      }
      if (index < 0) {
        throw InputError(
            "--fix " + name +
            ": expected fx, fy, cx, cy, k1, k2, p1, p2, k3, k4, k5, k6, s1, s2, s3, "
            "s4, tauX, tauY, focal, principal, distortion or intrinsics");
      }
      fixed.push_back(index);
    }
  }
  std::sort(fixed.begin(), fixed.end());
  fixed.erase(std::unique(fixed.begin(), fixed.end()), fixed.end());
  return fixed;
}

namespace {

// Per camera its parameters' standard deviations, the strong correlations
// between them (|r| >= 0.9) and its centre's sigma, from the adjustment's
// covariance, as optional keys of the network file.
void AddUncertainties(const AdjustOptions& adjust, const NetworkProblem& problem,
                      CalibrationResult* result) {
  NetworkCovariance covariance;
  std::string error;
  if (!EstimateNetworkCovariance(adjust, problem, CovarianceOptions(), &covariance,
                                 &error)) {
    result->quality.warnings.push_back("no parameter uncertainties: " + error);
    return;
  }
  result->network.extra["variance_factor"] = covariance.variance_factor;
  for (size_t c = 0; c < result->network.cameras.size(); ++c) {
    const CameraCovariance& cc = covariance.cameras[c];
    const Camera& camera = problem.cameras[c].camera;
    const auto sigma = cc.IntrinsicsSigma();
    const IntrinsicsMatrix r = cc.IntrinsicsCorrelation();
    nlohmann::json sigmas = nlohmann::json::object();
    nlohmann::json strong = nlohmann::json::array();
    for (int i = 0; i < camera.NumParams(); ++i) {
      sigmas[kParamNames[i]] = sigma[i];
      for (int j = i + 1; j < camera.NumParams(); ++j) {
        if (std::abs(r(i, j)) >= 0.9) {
          strong.push_back(
              {{"a", kParamNames[i]}, {"b", kParamNames[j]}, {"r", r(i, j)}});
        }
      }
    }
    const Eigen::Matrix3d centre =
        CentreCovariance(problem.cameras[c].T_camera_world, cc.pose);
    nlohmann::json& extra = result->network.cameras[c].extra;
    extra["sigma"] = sigmas;
    extra["correlations"] = strong;
    extra["sigma_centre_mm"] = std::sqrt(std::max(0.0, centre.trace()));
  }
}

}  // namespace

void FinishCalibration(const CalibrationInput& input, const AdjustOptions& adjust,
                       NetworkProblem problem, CalibrationResult* result) {
  THROW_CHECK_EQ(result->frame_objects.size(), problem.frames.size());
  THROW_CHECK_EQ(result->network.cameras.size(), problem.cameras.size());
  result->object_of_frame.assign(problem.frames.size(), 0);
  int objects = static_cast<int>(input.objects.size());
  for (size_t f = 0; f < problem.frames.size(); ++f) {
    result->object_of_frame[f] = result->frame_objects[f].second;
    objects = std::max(objects, result->frame_objects[f].second + 1);
  }
  std::vector<std::string> ids, names;
  for (const auto& c : input.cameras) ids.push_back(c.id);
  for (int o = 0; o < objects; ++o) {
    names.push_back(o < static_cast<int>(input.objects.size()) ? input.objects[o].name
                                                               : std::to_string(o));
  }
  result->quality = AssessCalibration(problem, result->object_of_frame, ids, names);
  for (size_t c = 0; c < result->network.cameras.size(); ++c) {
    result->network.cameras[c].extra["quality"] =
        CameraQualityJson(result->quality.cameras[c]);
  }
  nlohmann::json objects_json = nlohmann::json::array();
  for (const ObjectQuality& o : result->quality.objects)
    objects_json.push_back(ObjectQualityJson(o));
  result->network.extra["objects"] = objects_json;
  AddUncertainties(adjust, problem, result);
  result->network.extra["warnings"] = result->quality.warnings;
  result->problem = std::move(problem);
}

namespace {

// Keys of (frame, object) as one integer for the camera graph's sightings.
long long Key(const std::pair<int, int>& fo, int objects) {
  return static_cast<long long>(fo.first) * objects + fo.second;
}

}  // namespace

bool CalibrateNetwork(const CalibrationInput& input_in, const CalibrateOptions& options,
                      CalibrationResult* result) {
  CalibrationInput input = input_in;
  input.images.resize(input.cameras.size());
  const int n = static_cast<int>(input.cameras.size());
  *result = CalibrationResult();
  int objects = 1;
  for (const auto& per_camera : input.images) {
    for (const auto& [fo, image] : per_camera)
      objects = std::max(objects, fo.second + 1);
  }
  // 1. Each camera's start: from the given network, or from its own images.
  std::vector<NetworkProblem::CameraState> states(n);
  std::vector<std::map<int, Rigid3d>> sightings(n);  // key -> T_camera_object
  std::vector<std::vector<std::pair<int, int>>> keys(n);
  result->inits.resize(n);
  std::string failed;
  for (int c = 0; c < n; ++c) {
    std::vector<ObjectImage> images;
    for (const auto& [fo, image] : input.images[c]) {
      images.push_back(image);
      keys[c].push_back(fo);
    }
    CameraInit& init = result->inits[c];
    init.camera.id = input.cameras[c].id;
    if (!InitializeCamera(images, input.cameras[c].width, input.cameras[c].height,
                          options.init, &init)) {
      failed += (failed.empty() ? "" : "; ") + input.cameras[c].id + ": " + init.error;
      result->failed_cameras.push_back(c);
      continue;
    }
    init.camera.id = input.cameras[c].id;
    states[c].camera = init.camera;
    for (size_t i = 0; i < init.used.size(); ++i) {
      sightings[c][static_cast<int>(Key(keys[c][init.used[i]], objects))] =
          init.T_camera_object[i];
    }
  }
  if (!failed.empty()) {
    result->error = "cannot start camera(s) from their images: " + failed;
    return false;
  }
  // 2. The cameras placed relative to each other.
  if (!BuildCameraGraph(sightings, options.graph, &result->graph)) {
    std::string names;
    for (int c = 0; c < n; ++c) {
      if (!result->graph.placed[c]) {
        names += (names.empty() ? "" : ", ") + input.cameras[c].id;
        result->failed_cameras.push_back(c);
      }
    }
    result->error = "camera(s) " + names + " share no agreeing frames with the others";
    return false;
  }
  for (int c = 0; c < n; ++c)
    states[c].T_camera_world = result->graph.T_camera_reference[c];
  // 3. Every (frame, object)'s start from the camera that saw most of it.
  NetworkProblem problem;
  problem.cameras = states;
  std::map<std::pair<int, int>, int> frame_index;
  std::map<std::pair<int, int>, int> best_count;
  for (int c = 0; c < n; ++c) {
    const CameraInit& init = result->inits[c];
    for (size_t i = 0; i < init.used.size(); ++i) {
      const std::pair<int, int>& fo = keys[c][init.used[i]];
      const int count = input.images[c].at(fo).size();
      auto it = frame_index.find(fo);
      const Rigid3d T_world_object =
          states[c].T_camera_world.Inverse() * init.T_camera_object[i];
      if (it == frame_index.end()) {
        frame_index[fo] = static_cast<int>(problem.frames.size());
        problem.frames.push_back({fo.first, T_world_object});
        best_count[fo] = count;
      } else if (count > best_count[fo]) {
        problem.frames[it->second].T_world_object = T_world_object;
        best_count[fo] = count;
      }
    }
  }
  // 4. All observations of posed (frame, object)s, adjusted together.
  for (int c = 0; c < n; ++c) {
    for (const auto& [fo, image] : input.images[c]) {
      const auto it = frame_index.find(fo);
      if (it == frame_index.end()) continue;
      for (int k = 0; k < image.size(); ++k) {
        problem.observations.push_back(
            {c, it->second, image.xyz_object[k], image.uv_px[k],
             image.sigma_px.empty() ? 1.0 : image.sigma_px[k], false});
      }
    }
  }
  AdjustOptions adjust = options.adjust;
  adjust.world_camera = result->graph.reference;
  for (int c = 0; c < n; ++c) {
    const auto& ids = options.fixed_camera_ids;
    if (std::find(ids.begin(), ids.end(), input.cameras[c].id) != ids.end()) {
      adjust.fixed_camera_intrinsics.push_back(c);
    }
  }
  AdjustNetwork(adjust, &problem, &result->summary);
  SelectDistortionModels(options.distortion, adjust, &problem, &result->summary,
                         &result->distortion);
  std::vector<int>& object_of_frame = result->object_of_frame;
  object_of_frame.assign(problem.frames.size(), 0);
  for (const auto& [fo, index] : frame_index) object_of_frame[index] = fo.second;
  if (options.refine.enabled) {
    THROW_CHECK_GE(static_cast<int>(input.objects.size()), objects);
    RefineObjects(options.refine, input.objects, object_of_frame, adjust, &problem,
                  &result->summary, &result->refined);
  }
  result->frame_objects.resize(problem.frames.size());
  for (const auto& [fo, index] : frame_index) {
    result->T_world_object[fo] = problem.frames[index].T_world_object;
    result->frame_objects[index] = fo;
  }
  result->network.world = "frame of camera " +
                          input.cameras[result->graph.reference].id +
                          " (retrotrack calibrate)";
  for (int c = 0; c < n; ++c) {
    NetworkCamera camera;
    camera.camera = problem.cameras[c].camera;
    camera.camera.id = input.cameras[c].id;
    camera.camera.width = input.cameras[c].width;
    camera.camera.height = input.cameras[c].height;
    camera.T_camera_world = problem.cameras[c].T_camera_world;
    camera.extra["rms_px"] = result->summary.cameras[c].rms_px;
    camera.extra["observations"] = result->summary.cameras[c].observations;
    const DistortionChoice& d = result->distortion[c];
    camera.extra["distortion_model"] = {
        {"coefficients", d.num_distortion},
        {"residual_pattern_px", d.structure.systematic_px},
        {"residual_pattern_p", d.structure.p_value},
        {"steps", d.steps}};
    result->network.cameras.push_back(camera);
  }
  FinishCalibration(input, adjust, std::move(problem), result);
  return true;
}

}  // namespace retrotrack
