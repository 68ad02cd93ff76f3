#include "modules/bundle/calibrate_sequence.h"

#include <algorithm>
#include <memory>
#include <unordered_map>

#include "modules/core/errors.h"
#include "modules/naming/identify.h"

namespace retrotrack {

namespace {

constexpr size_t kMaxListedFailures = 20;

}  // namespace

// One image's blobs as the detector measured them (no deblended ones: those
// need the image) and their current names.
struct CalibrateSequence::Kept {
  int camera = 0, frame = 0;
  std::vector<Blob> blobs;
  std::vector<std::string> names;
};

CalibrateSequence::CalibrateSequence(const Dataset& dataset,
                                     const std::vector<ObjectModel>& objects,
                                     const std::vector<std::string>& object_sources,
                                     const CalibrateSequenceOptions& options)
    : dataset_(dataset),
      objects_(objects),
      object_sources_(object_sources),
      options_(options) {
  options_.pipeline.Check();
  if (options_.max_renaming_rounds < 0) {
    throw OptionError("CalibrateSequenceOptions.max_renaming_rounds must be 0 or more");
  }
  // The world's choice names something that exists, before any image is read.
  const std::string& world = options_.world;
  if (world.rfind("camera:", 0) == 0) {
    const std::string id = world.substr(7);
    if (std::find(dataset.cameras.begin(), dataset.cameras.end(), id) ==
        dataset.cameras.end()) {
      throw InputError("--world " + world + ": the dataset has no camera '" + id + "'");
    }
  } else if (world.rfind("object:", 0) == 0) {
    const std::string rest = world.substr(7);
    const size_t at = rest.find('@');
    bool known = false;
    for (const ObjectModel& o : objects_) known |= o.name == rest.substr(0, at);
    if (!known || at == std::string::npos) {
      throw InputError("--world " + world +
                       ": expected object:NAME@FRAME with NAME one of the objects");
    }
  } else if (!world.empty()) {
    throw InputError("--world " + world + ": expected camera:ID or object:NAME@FRAME");
  }
  if (options_.reference) {
    if (!world.empty()) {
      throw OptionError(
          "CalibrateSequenceOptions.world must be empty with a reference network");
    }
    options_.recalibrate.Check();
    options_.pipeline.network_may_lack_cameras = true;
    bool shared = false;
    for (const std::string& id : dataset.cameras) {
      shared |= options_.reference->FindCamera(id) >= 0;
    }
    if (!shared) {
      std::string ids;
      for (const NetworkCamera& c : options_.reference->cameras)
        ids += (ids.empty() ? "" : ", ") + c.camera.id;
      throw InputError(options_.reference_source +
                       ": holds none of the dataset's cameras (it has " +
                       (ids.empty() ? std::string("none") : ids) + ")");
    }
  }
}

CalibrationInput CalibrateSequence::InputFromNames(
    const std::vector<Kept>& kept, const std::vector<int>& input_camera) const {
  std::unordered_map<std::string, std::pair<int, int>> index;
  for (size_t o = 0; o < objects_.size(); ++o) {
    for (size_t t = 0; t < objects_[o].targets.size(); ++t) {
      index[objects_[o].name + "/" + objects_[o].targets[t].name] = {
          static_cast<int>(o), static_cast<int>(t)};
    }
  }
  CalibrationInput input;
  for (size_t c = 0; c < dataset_.cameras.size(); ++c) {
    if (input_camera[c] >= 0) input.cameras.push_back({dataset_.cameras[c], 0, 0});
  }
  input.images.resize(input.cameras.size());
  input.objects = objects_;
  for (const Kept& k : kept) {
    if (input_camera[k.camera] < 0) continue;
    for (size_t i = 0; i < k.blobs.size(); ++i) {
      if (k.names[i].empty()) continue;
      const auto it = index.find(k.names[i]);
      if (it == index.end()) continue;
      const Blob& b = k.blobs[i];
      const double sigma =
          b.sigma_px > 0 ? std::sqrt(b.sigma_px * b.sigma_px + 1e-4) : 0.05;
      input.Add(input_camera[k.camera], k.frame, it->second.first,
                objects_[it->second.first].targets[it->second.second].xyz,
                Eigen::Vector2d(b.u, b.v), sigma);
    }
  }
  return input;
}

CalibrationRun CalibrateSequence::Run(const Progress& progress, const Warn& warn) {
  CalibrationRun run;
  std::vector<Kept> kept;
  std::vector<int> width(dataset_.cameras.size(), 0),
      height(dataset_.cameras.size(), 0);
  // Pass 1: naming without intrinsics.
  {
    FramePipeline pipeline(dataset_, objects_, object_sources_,
                           options_.reference ? &*options_.reference : nullptr,
                           options_.pipeline);
    pipeline.Run(
        [&](const FrameResult& frame) {
          for (size_t c = 0; c < frame.images.size(); ++c) {
            const CameraImage& image = frame.images[c];
            if (image.status == CameraImage::Status::kMissing) {
              ++run.missing;
              continue;
            }
            if (image.status == CameraImage::Status::kFailed) {
              ++run.failed;
              const std::string message =
                  "frame " + std::to_string(frame.frame->frame) + ", camera " +
                  dataset_.cameras[c] + ": " + image.error;
              if (run.failures.size() < kMaxListedFailures)
                run.failures.push_back(message);
              if (warn) warn(message);
              continue;
            }
            ++run.images;
            width[c] = image.width;
            height[c] = image.height;
            Kept k;
            k.camera = static_cast<int>(c);
            k.frame = frame.frame->frame;
            for (size_t i = 0; i < image.blobs.size(); ++i) {
              const Blob& b = image.blobs[i];
              if (b.reject != RejectReason::kNone || b.deblended) continue;
              k.blobs.push_back(b);
              k.names.push_back(image.names.empty() ? "" : image.names[i]);
            }
            kept.push_back(std::move(k));
          }
        },
        progress);
  }
  const auto count_named = [&]() {
    long long n = 0;
    for (const Kept& k : kept) {
      for (const std::string& name : k.names) n += !name.empty();
    }
    return n;
  };
  run.named.push_back(count_named());
  // Dataset camera -> the calibration input's (-1: left out).
  std::vector<int> input_camera(dataset_.cameras.size());
  for (size_t c = 0; c < input_camera.size(); ++c)
    input_camera[c] = static_cast<int>(c);
  const auto calibrate = [&]() {
    while (true) {
      CalibrationInput input = InputFromNames(kept, input_camera);
      for (size_t c = 0; c < dataset_.cameras.size(); ++c) {
        if (input_camera[c] < 0) continue;
        input.cameras[input_camera[c]].width = width[c];
        input.cameras[input_camera[c]].height = height[c];
      }
      if (options_.reference) {
        if (!RecalibrateNetwork(input, *options_.reference, options_.calibrate,
                                options_.recalibrate, &run.result, &run.check)) {
          throw InputError("calibrate from " + options_.reference_source + ": " +
                           run.result.error);
        }
        break;
      }
      if (CalibrateNetwork(input, options_.calibrate, &run.result)) break;
      const int left =
          static_cast<int>(input.cameras.size() - run.result.failed_cameras.size());
      if (!options_.allow_missing || run.result.failed_cameras.empty() || left < 2) {
        throw InputError("calibrate: " + run.result.error +
                         (options_.allow_missing
                              ? " (fewer than two cameras would be left)"
                              : " (--allow-missing leaves such cameras out)"));
      }
      // Leave the cameras at fault out and calibrate the others.
      if (warn) warn("warning: " + run.result.error + "; left out (--allow-missing)");
      for (const int f : run.result.failed_cameras) {
        for (size_t c = 0; c < input_camera.size(); ++c) {
          if (input_camera[c] == f) {
            run.left_out.push_back(dataset_.cameras[c]);
            input_camera[c] = -1;
          }
        }
      }
      int next = 0;
      for (int& index : input_camera) {
        if (index >= 0) index = next++;
      }
    }
    ++run.rounds;
  };
  calibrate();
  // Naming again through the network, from the kept blobs, until the names
  // stop changing.
  for (int round = 0; round < options_.max_renaming_rounds; ++round) {
    std::vector<std::unique_ptr<TargetIdentifier>> identifiers;
    for (size_t c = 0; c < dataset_.cameras.size(); ++c) {
      identifiers.push_back(std::make_unique<TargetIdentifier>(
          objects_, options_.pipeline.identify, object_sources_));
    }
    long long changed = 0;
    const Image no_image;
    for (Kept& k : kept) {
      if (input_camera[k.camera] < 0) continue;
      const Camera& camera = run.result.network.cameras[input_camera[k.camera]].camera;
      std::vector<std::string> names =
          identifiers[k.camera]->Identify(no_image, k.blobs, &camera);
      for (size_t i = 0; i < names.size(); ++i) changed += names[i] != k.names[i];
      k.names = std::move(names);
    }
    run.changed.push_back(changed);
    run.named.push_back(count_named());
    if (changed == 0) break;
    calibrate();
  }
  SetWorld(&run);
  return run;
}

void CalibrateSequence::SetWorld(CalibrationRun* run) const {
  const std::string& world = options_.world;
  Network& network = run->result.network;
  if (world.empty()) return;
  Rigid3d T_world_new;  // the new world's pose in the current one
  if (world.rfind("camera:", 0) == 0) {
    const std::string id = world.substr(7);
    const int c = network.FindCamera(id);
    if (c < 0) throw InputError("--world " + world + ": no camera '" + id + "'");
    T_world_new = network.cameras[c].T_camera_world.Inverse();
    network.world = "frame of camera " + id + " (retrotrack calibrate)";
  } else if (world.rfind("object:", 0) == 0) {
    const std::string rest = world.substr(7);
    const size_t at = rest.find('@');
    int object = -1;
    for (size_t o = 0; o < objects_.size(); ++o) {
      if (objects_[o].name == rest.substr(0, at)) object = static_cast<int>(o);
    }
    int frame = -1;
    try {
      frame = at == std::string::npos ? -1 : std::stoi(rest.substr(at + 1));
    } catch (const std::exception&) {
      frame = -1;
    }
    const auto it = run->result.T_world_object.find({frame, object});
    if (object < 0 || it == run->result.T_world_object.end()) {
      throw InputError("--world " + world +
                       ": expected object:NAME@FRAME of an object posed in that frame");
    }
    T_world_new = it->second;
    network.world = "frame of object " + objects_[object].name + " at frame " +
                    std::to_string(frame) + " (retrotrack calibrate)";
  } else {
    throw InputError("--world " + world + ": expected camera:ID or object:NAME@FRAME");
  }
  for (NetworkCamera& c : network.cameras)
    c.T_camera_world = c.T_camera_world * T_world_new;
  for (auto& [fo, T] : run->result.T_world_object) T = T_world_new.Inverse() * T;
}

}  // namespace retrotrack
