// Object refinement with the network (issue 13): the targets' coordinates
// become unknowns of the adjustment, each held near its object file's place by
// a prior of its stated sigma_mm (or a default), so that what the images do
// not fix (the object frame's position, orientation and scale) stays the
// file's. A certified distance between two targets (ScaleDistance) fixes the
// scale instead, to its own uncertainty.
//
// The scale the network inherits: with the file alone, the similarity that
// best maps the true targets onto the file's is uncertain by
// sigma / sqrt(sum |x_i - mean|^2) (each coordinate off by sigma); with a
// certified distance d known to sigma_d, by sigma_d / d.
//
// Usage:
//   ObjectRefineOptions options;           // .distances from --scale-distance
//   RefineObjects(options, objects, object_of_frame, adjust, &problem, &summary,
//                 &refined);
//   refined.objects[o] (the object file with the refined xyz)
#pragma once

#include <string>
#include <vector>

#include "modules/bundle/adjust.h"
#include "modules/core/object.h"

namespace retrotrack {

// `--scale-distance A,B,MM[,SIGMA]`: targets A and B (NAME, or OBJECT:NAME
// where names repeat) certified MM apart, to SIGMA mm (default 0.001).
struct ScaleDistance {
  int object = -1, a = -1, b = -1;  // indices into the objects and targets
  double mm = 0, sigma_mm = 0.001;
  std::string text;  // as given

  // OptionError naming the option for malformed text or unknown targets.
  static ScaleDistance Parse(const std::string& text,
                             const std::vector<ObjectModel>& objects);
};

// The file's scale changed to the certified distance: every coordinate of
// that object times mm / |xyz_a - xyz_b| (for calibrations that do not refine
// the objects). Returns the change in ppm.
double ApplyScaleDistance(const ScaleDistance& d, std::vector<ObjectModel>* objects);

struct ObjectRefineOptions {
  bool enabled = false;
  // The prior of a target whose file states no sigma_mm.
  double default_sigma_mm = 0.1;
  std::vector<ScaleDistance> distances;

  void Check() const;  // OptionError naming the field
};

struct RefinedObjects {
  std::vector<ObjectModel> objects;  // the files with refined coordinates
  struct PerObject {
    int targets = 0;          // refined (observed) targets
    double moved_rms_mm = 0;  // |refined - file| after a similarity fit
    double moved_max_mm = 0;
    double scale_ppm = 0;  // the similarity's scale, minus one
  };
  std::vector<PerObject> per_object;
};

// The sigma of the scale an object's file gives (ppm), from its targets'
// sigma_mm (0 when the file states none).
double FileScaleSigmaPpm(const ObjectModel& object);

// object_of_frame[f]: the object of problem->frames[f]. Observations'
// xyz_object must be the objects' targets' coordinates (matched exactly).
void RefineObjects(const ObjectRefineOptions& options,
                   const std::vector<ObjectModel>& objects,
                   const std::vector<int>& object_of_frame, const AdjustOptions& adjust,
                   NetworkProblem* problem, AdjustSummary* summary,
                   RefinedObjects* refined);

}  // namespace retrotrack
