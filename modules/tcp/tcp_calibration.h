// TCP calibration from relative transforms (contact_frames.h): the methods of
// Xue, Martin, Southon and Yu and the project's recommended one, their
// uncertainty and the diagnostics a user needs to trust the result, per group
// of tags and for all frames together, assembled into a TCP report (spec
// section 8).
//
// Methods (x_i: the sphere centre in the tool frame; o_i: the tool origin in
// the sphere frame S; r: the contact radius; t: the TCP):
//   paper1     a sphere fitted (algebraically) through the o_i gives the sphere
//              centre c; per frame the path from the tool origin to c in the
//              tool frame, TCP_i = path - r * path / |path|; their mean.
//              It assumes the tool points at the sphere centre.
//   paper2     an algebraic free-radius sphere fit of the x_i: t = its centre;
//              the fitted radius is reported.
//   paper2_z3  paper2 read as in the paper: the centre plus r along tool z.
//   lsq        the contact model |x_i - t| = r with r fixed, plain least
//              squares over all frames. Without a reference,
//              |R_i t + p_i - q| = r with the fixed point q in world as a second
//              unknown; r = 0 is classic pivot calibration (exact linear LS).
//   contact    the same model made robust (recommended, the default):
//              1. a robust first estimate (RANSAC + LMedS, sphere_fit.h);
//              2. frames with the same tags including `direction` are one
//                 robot stop: a frame whose contact point deviates from its
//                 stop's median is rejected by the Bonferroni chi-square (3
//                 dof) test of robust_stats.h;
//              3. each stop is averaged into one pose, weighted by its frames;
//              4. stops (or frames, without direction tags) whose contact
//                 residual fails the Bonferroni test are rejected, refit;
//              5. 1-sigma from the covariance, checked by a bootstrap over the
//                 stops (directions); the free-radius fit as a diagnostic.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "modules/core/tcp_report.h"
#include "modules/tcp/contact_frames.h"

namespace retrotrack {

struct TcpOptions {
  std::string method = "contact";     // the recommended estimate in the report
  double radius_mm = 0.0;             // contact radius (0: tip in a divot)
  std::vector<std::string> group_by;  // tags; one solution per combination
  std::optional<Eigen::Vector3d> expected_tcp;  // gives an error table
  std::string direction_tag = "direction";
  double family_alpha = 0.01;   // of the outlier tests
  double min_scale_mm = 1e-4;   // floor of robust scales
  int bootstrap_samples = 200;  // 0: no bootstrap
  uint64_t seed = 1;            // RANSAC and bootstrap
  // Coverage of the contact directions (cone half-angle in the tool frame):
  // below `min_cone_half_angle_deg` the result is flagged unreliable, below
  // `degenerate_cone_half_angle_deg` it is an error.
  double min_cone_half_angle_deg = 10.0;
  double degenerate_cone_half_angle_deg = 1.0;
  double max_condition_number = 50.0;  // above: flagged unreliable
  int min_frames = 4;

  void Check(bool has_reference) const;  // throws UsageError
};

// Every method name, in report order.
const std::vector<std::string>& TcpMethodNames();
// The methods that apply: without a reference paper2 and paper2_z3 do not.
std::vector<std::string> ApplicableTcpMethods(bool has_reference);

// Runs every applicable method on `frames` (a subset of data.frames, or all).
// Method results carry tcp, sigma (lsq, contact) and extra keys: rms, used,
// rejected, radius, pivot, diagnostics, warnings, reliable. A method that
// fails is left out and its message put into *errors[name] (errors may be
// null). Throws InputError when fewer than options.min_frames frames are given.
std::map<std::string, TcpMethodResult> SolveTcpMethods(
    const std::vector<ContactFrame>& frames, bool has_reference,
    const TcpOptions& options, nlohmann::json* errors);

// The whole report: all frames together, the groups, the error table.
// Throws InputError (naming the log) for too few usable frames, or when the
// recommended method fails (all contacts from one direction, ...).
TcpReport CalibrateTcp(const ContactFrameSet& data, const TcpOptions& options);

// A few lines for stdout: the TCP, its sigma, the methods, warnings and,
// with an expected TCP, the error table per group and method (as Table 1 of
// the paper).
std::string FormatTcpSummary(const TcpReport& report);

}  // namespace retrotrack
