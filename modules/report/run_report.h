// The run report: what `retrotrack run` found, as one self-contained HTML page
// a metrology engineer files with the job. Nothing in it is fetched: the
// figures are inline SVG drawn here, the styles inline, no script, and a
// Content-Security-Policy of default-src 'none' makes a browser refuse (and
// report) any fetch a future edit might add.
//
// The page: the TCP with its 1-sigma and the verdict; the methods of Xue et
// al. beside the recommended one; the TCP per group of tags in the layout of
// the paper's Table 1 (errors against the expected TCP when given); the
// reference sphere's check; the contact points on the tip's sphere (the
// paper's Figure 8) with the coverage cone; residuals per direction; the
// rejected and skipped frames with reasons; per object the pose-log
// timeline; per camera detections and reprojection RMS; the network's
// calibration summary when the run calibrated it; the run's facts.
//
// Usage:
//   PoseTimeline timeline;                 // fed as the pose log is written
//   RunReportInput input;
//   input.run.dataset = "data/job42"; ...
//   input.tcp = &calibration;              // or tcp_error = "why"
//   input.timeline = &timeline;
//   input.cameras = {...};
//   WriteRunReport("out/report.html", input);
#pragma once

#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include "modules/report/pose_timeline.h"
#include "modules/tcp/tcp_solution.h"

namespace retrotrack {

// What one camera contributed to the run.
struct ReportCamera {
  std::string id;
  long long images_ok = 0;       // read and detected
  long long images_missing = 0;  // no file for the frame (not an error, spec 4)
  long long images_failed = 0;   // unreadable or wrongly sized
  long long detections = 0;      // blobs detected
  long long observations = 0;    // target images used in the final pose fits
  double rms_px = std::numeric_limits<double>::quiet_NaN();  // of those; NaN: none
};

// How the run was made.
struct RunFacts {
  std::string dataset;               // path as given
  std::string network;               // the network file used (or written)
  std::vector<std::string> objects;  // object files
  std::vector<std::string> command;  // argv, "retrotrack" first
  std::string start_time;            // ISO 8601, UTC
  double duration_s = std::numeric_limits<double>::quiet_NaN();
  int frames = 0;                     // frames of the dataset processed
  std::vector<std::string> outputs;   // files written beside the report
  std::vector<std::string> warnings;  // the run's, beyond the TCP's own
  // --expected (the TCP's error table comes with the calibration, whose
  // expected TCP is shown when this is not set).
  std::optional<Eigen::Vector3d> expected_tcp_mm;
};

struct RunReportInput {
  RunFacts run;
  // The TCP result (not owned; null when the TCP could not be solved, then
  // tcp_error says why).
  const TcpCalibration* tcp = nullptr;
  std::string tcp_error;
  // The tag naming a robot stop's contact direction (TcpOptions::direction_tag).
  std::string direction_tag = "direction";
  // The pose log's timeline (not owned; null: no timeline section).
  const PoseTimeline* timeline = nullptr;
  std::vector<ReportCamera> cameras;
  // The network file's JSON when the run calibrated the network first (not
  // owned; null: no calibration section). Spec section 3 with the optional
  // keys calibrate writes; absent or odd keys are shown as missing.
  const nlohmann::json* calibrated_network = nullptr;
};

// The page, UTF-8. All text from the inputs is escaped.
std::string RenderRunReport(const RunReportInput& input);

// Writes the page beside path and renames it into place (WriteFileAtomically), so a
// reader never sees half a report. Throws IoError naming the file.
void WriteRunReport(const std::string& path, const RunReportInput& input);

}  // namespace retrotrack
