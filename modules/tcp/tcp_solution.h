// What the TCP solvers find, as types: one TcpMethodSolution per method, the
// contact method's diagnostics, and TcpCalibration, the whole result of
// CalibrateTcp (all frames, groups, error table). Lengths are in mm, angles in
// degrees, as the field names say. These are converted to the report file's
// JSON in one place, ToTcpReport (tcp_report_json.h).
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "modules/core/dataset.h"
#include "modules/tcp/contact_frames.h"

namespace retrotrack {

// How well the contact directions constrain the TCP (lsq and contact).
struct CoverageDiagnostics {
  double cone_half_angle_deg = 0.0;  // largest angle from the mean direction
  double cone_rms_angle_deg = 0.0;
  Eigen::Vector3d cone_axis = Eigen::Vector3d::UnitZ();
  // r > 0: directions in the tool frame (contact normals); r = 0: the tool
  // axis in the sphere frame.
  bool in_tool_frame = true;
  double condition_number = 0.0;
};

// The contact method's test of each frame against the median of its stop.
struct StopTestSummary {
  int num_frames = 0;  // frames in stops of two or more
  double scale_mm = 0.0;
  double bound_mm = 0.0;
  int num_rejected = 0;
};

// The contact method's test of the stop (or frame) residuals.
struct ResidualTestSummary {
  double scale_mm = 0.0;
  double bound_sigma = 0.0;
  int num_rejected = 0;  // stops or frames
};

struct RejectedFrame {
  enum class Test { kStop, kStopResidual, kResidual };
  int frame = 0;
  Test test = Test::kStop;
  // kStop: the contact point's deviation from its stop's median; otherwise
  // the contact residual of the frame's stop (or of the frame).
  double value_mm = 0.0;
  double bound_mm = 0.0;
};

struct StopResidual {
  Tags tags;
  int num_frames = 0;
  double residual_mm = 0.0;
  bool rejected = false;
};

// The free-radius fit: a radius far from the nominal one means the tip does
// not touch the sphere the object file describes. r = 0 has nothing to fit.
struct RadiusCheck {
  double nominal_mm = 0.0;
  std::optional<double> fitted_mm;  // r > 0 and the fit succeeded
  double sigma_mm = 0.0;
  std::string error;  // r > 0 and the fit failed
};

struct DirectionResidual {
  int num_stops = 0;
  double rms_mm = 0.0;
};

struct BootstrapSummary {
  int num_samples = 0;     // successful resamples
  bool over_stops = true;  // else over blocks of consecutive frames
  Eigen::Vector3d sigma_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d ratio_to_covariance = Eigen::Vector3d::Zero();
};

struct ContactDetails {
  double rms_stops_mm = 0.0;  // of the fit over the stop means
  int num_stops = 0;          // 0 without direction tags
  double family_alpha = 0.0;  // of the outlier tests
  std::vector<RejectedFrame> rejected_frames;
  std::optional<StopTestSummary> stop_test;  // none: no stop of two frames
  ResidualTestSummary residual_test;
  std::vector<StopResidual> per_stop;                      // with stops only
  std::map<std::string, DirectionResidual> per_direction;  // with stops only
  RadiusCheck radius;
  std::optional<BootstrapSummary> bootstrap;
};

// Xue et al.'s method 1: per-frame TCPs towards the centre of the sphere
// through the tool origins.
struct Paper1Details {
  double scatter_mm = 0.0;  // RMS of the per-frame TCPs about their mean
  Eigen::Vector3d origin_sphere_centre = Eigen::Vector3d::Zero();
  double origin_sphere_radius_mm = 0.0;
};

// Xue et al.'s method 2: the free-radius algebraic sphere.
struct Paper2Details {
  double fitted_radius_mm = 0.0;
  double nominal_radius_mm = 0.0;
  double condition_number = 0.0;
};

struct TcpMethodSolution {
  Eigen::Vector3d tcp_mm = Eigen::Vector3d::Zero();
  // The 1-sigma per axis to believe: for contact (and contact_sphere) the
  // larger per axis of the covariance's and the bootstrap's, sigma_from
  // saying which ("covariance", "bootstrap", or per axis).
  std::optional<Eigen::Vector3d> sigma_mm;
  std::optional<Eigen::Vector3d> covariance_sigma_mm;
  std::string sigma_from;
  std::optional<int> num_used_frames;
  std::optional<int> num_rejected_frames;
  std::optional<double> rms_mm;
  std::optional<double> contact_radius_mm;        // the radius lsq and contact assume
  std::optional<Eigen::Vector3d> pivot_world_mm;  // no reference: the fixed point
  std::optional<Eigen::Vector3d> pivot_sigma_mm;
  // Of pivot_world_mm or, contact_sphere, of sphere_mm.
  std::optional<Eigen::Matrix3d> pivot_covariance;
  // contact_sphere: the reference sphere's centre estimated from the probing,
  // in the reference object's frame, and its 1-sigma per axis.
  std::optional<Eigen::Vector3d> sphere_mm;
  std::optional<Eigen::Vector3d> sphere_sigma_mm;
  std::optional<double> rms_per_axis_mm;  // lsq, r = 0, no reference
  // lsq and contact: coverage, the verdict and its reasons.
  std::optional<CoverageDiagnostics> coverage;
  std::optional<bool> reliable;
  std::vector<std::string> warnings;
  std::optional<Paper1Details> paper1;
  std::optional<Paper2Details> paper2;
  std::optional<ContactDetails> contact;
  std::string note;  // paper2_z3: how it derives from paper2
};

// Method name -> solution, and method name -> why it failed.
using TcpMethodSolutions = std::map<std::string, TcpMethodSolution>;
using TcpMethodErrors = std::map<std::string, std::string>;

struct TcpGroupSolution {
  Tags tags;
  int num_frames = 0;
  TcpMethodSolutions methods;
  std::optional<std::string> error;  // the group as a whole failed
  TcpMethodErrors method_errors;
};

// One row of the error table against an expected TCP (the paper's Table 1).
struct TcpErrorRow {
  std::string group;  // "all" or the group's tags
  std::string method;
  Eigen::Vector3d error_mm = Eigen::Vector3d::Zero();
  double norm_mm = 0.0;
};

// The object file's sphere centre tested against the centre estimated from
// the probing (contact_sphere), and what the recommendation took.
struct SphereCheck {
  Eigen::Vector3d file_mm = Eigen::Vector3d::Zero();  // reference frame
  Eigen::Vector3d estimate_mm = Eigen::Vector3d::Zero();
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // of the estimate
  double offset_mm = 0.0;                                // |estimate - file|
  double chi2 = 0.0;  // of the offset against the covariance, 3 dof
  double p_value = 1.0;
  double alpha = 0.0;         // the test's level
  double tolerance_mm = 0.0;  // TcpOptions::sphere_tolerance_mm
  // Not significant at alpha, or within TcpOptions::sphere_tolerance_mm.
  bool file_consistent = true;
  // The estimate's 1-sigma is within TcpOptions::sphere_max_sigma_mm: the
  // test may overrule the file.
  bool conclusive = true;
  bool used_estimate = false;  // the recommended TCP uses the estimate
  std::string decision;        // one sentence: what was taken and why
};

// Where the tip touched the sphere in one frame, for the report's picture
// of the contact points on the tip (the paper's Figure 8): under the
// recommended method's fit.
struct ContactPoint {
  int frame = 0;
  Tags tags;
  Eigen::Vector3d direction_tool = Eigen::Vector3d::UnitZ();  // unit, TCP -> sphere
  double residual_mm = 0.0;                                   // |x - t| - r
  bool used = true;  // false: rejected by an outlier test
};

struct TcpCalibration {
  std::string tool;
  std::string reference;  // empty without a reference
  std::string method;     // the recommended one
  Eigen::Vector3d tcp_mm = Eigen::Vector3d::Zero();
  std::optional<Eigen::Vector3d> sigma_mm;  // the recommended method's
  std::optional<Eigen::Vector3d> covariance_sigma_mm;
  std::string sigma_from;
  std::optional<Eigen::Vector3d> pivot_world_mm;  // fixed point, no reference
  TcpMethodSolutions methods;
  TcpMethodErrors method_errors;
  std::vector<TcpGroupSolution> groups;
  double radius_mm = 0.0;
  int num_frames_in_log = 0;
  int num_usable_frames = 0;
  std::vector<SkippedFrame> skipped;
  std::optional<Eigen::Vector3d> expected_tcp_mm;
  std::vector<TcpErrorRow> errors;    // with an expected TCP
  std::optional<SphereCheck> sphere;  // with a reference and the sphere estimated
  std::vector<ContactPoint> contact_points;  // with a reference
  bool reliable = true;
  std::vector<std::string> warnings;
};

}  // namespace retrotrack
