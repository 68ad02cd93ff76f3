// `retrotrack calibrate` as a library: a dataset's images of known objects
// through the frame pipeline without intrinsics (each camera's pinhole
// estimated by naming), the network from what was named (calibrate.h), then
// naming again through that network from the kept blobs and adjusting again,
// until the names stop changing (at most max_renaming_rounds). Given an
// earlier network (options.reference), naming goes through it from the
// start and each network is a recalibration from it (recalibrate.h): in its
// world, with the check of which cameras moved.
//
// Memory holds the named blobs of every image (a calibration needs them all
// at once), not the images.
//
// Usage:
//   CalibrateSequence calibration(dataset, objects, object_files, options);
//   CalibrationRun run = calibration.Run(progress, warn);
//   run.result.network (world: options.world), run.rounds
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "modules/bundle/calibrate.h"
#include "modules/bundle/recalibrate.h"
#include "modules/core/dataset.h"
#include "modules/core/object.h"
#include "modules/pipeline/frame_pipeline.h"

namespace retrotrack {

struct CalibrateSequenceOptions {
  PipelineOptions pipeline;
  CalibrateOptions calibrate;
  int max_renaming_rounds = 3;
  // The world frame: "" (the best connected camera's), "camera:ID", or
  // "object:NAME@FRAME" (that object at that frame).
  std::string world;
  // Cameras that cannot be calibrated are left out (CalibrationRun::left_out)
  // while two or more remain, instead of failing.
  bool allow_missing = false;
  // An earlier network (--network), named in errors as reference_source;
  // world must then be "" (the network is in the earlier one's world).
  std::optional<Network> reference;
  std::string reference_source;
  RecalibrateOptions recalibrate;
};

struct CalibrationRun {
  CalibrationResult result;
  int rounds = 0;  // adjustments made
  // Named target images per round (the first: naming without intrinsics),
  // and how many names changed in each renaming.
  std::vector<long long> named;
  std::vector<long long> changed;
  long long images = 0, missing = 0, failed = 0;
  std::vector<std::string> failures;  // "frame F, camera C: why" (first 20)
  std::vector<std::string> left_out;  // camera ids (allow_missing)
  RecalibrationCheck check;           // with options.reference
};

class CalibrateSequence {
 public:
  CalibrateSequence(const Dataset& dataset, const std::vector<ObjectModel>& objects,
                    const std::vector<std::string>& object_sources,
                    const CalibrateSequenceOptions& options);

  using Progress = std::function<void(int done, int total)>;
  using Warn = std::function<void(const std::string& message)>;
  // InputError naming the camera(s) when no network can be made, or the
  // --world choice when it names nothing.
  CalibrationRun Run(const Progress& progress = nullptr, const Warn& warn = nullptr);

 private:
  struct Kept;
  CalibrationInput InputFromNames(const std::vector<Kept>& kept,
                                  const std::vector<int>& input_camera) const;
  void SetWorld(CalibrationRun* run) const;

  const Dataset& dataset_;
  std::vector<ObjectModel> objects_;
  std::vector<std::string> object_sources_;
  CalibrateSequenceOptions options_;
};

}  // namespace retrotrack
