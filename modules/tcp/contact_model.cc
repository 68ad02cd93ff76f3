#include "modules/tcp/contact_model.h"

#include <algorithm>
#include <cmath>

#include "modules/core/errors.h"
#include "modules/tcp/pivot_fit.h"
#include "modules/tcp/sphere_fit.h"
#include "modules/tcp/text_format.h"

namespace retrotrack {

namespace {

constexpr double kDegPerRad = 180.0 / M_PI;

RobustFitOptions MakeRobustOptions(const TcpOptions& options, double radius_mm) {
  RobustFitOptions robust;
  robust.radius_mm = radius_mm;
  robust.seed = options.seed;
  robust.family_alpha = options.family_alpha;
  robust.min_scale_mm = options.min_scale_mm;
  return robust;
}

// The direction whose coverage decides the conditioning. r > 0: from the tip
// to the sphere centre, in the tool frame (the contact normal). r = 0: the
// tool's axis from the tip to the tool origin, in the sphere frame (the cone
// the tool sweeps about the fixed point).
Eigen::Vector3d ContactDirection(const Rigid3d& T_sphere_tool,
                                 const ContactModelFit& fit, double radius_mm) {
  if (radius_mm > 0.0) {
    const Eigen::Vector3d centre =
        fit.pivot ? *fit.pivot : Eigen::Vector3d(Eigen::Vector3d::Zero());
    const Eigen::Vector3d tip_sphere = T_sphere_tool * fit.tcp;
    return (T_sphere_tool.rotation.conjugate() * (centre - tip_sphere)).normalized();
  }
  return (T_sphere_tool.rotation * (-fit.tcp)).normalized();
}

// The cone of the directions about their weighted mean.
void DirectionCoverage(const std::vector<Eigen::Vector3d>& directions,
                       const std::vector<double>& weights, CoverageDiagnostics* c) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < directions.size(); ++i) sum += weights[i] * directions[i];
  if (sum.norm() == 0.0) return;
  c->cone_axis = sum.normalized();
  double sum_w = 0.0, sum_a2 = 0.0;
  for (size_t i = 0; i < directions.size(); ++i) {
    const double a =
        std::acos(std::clamp(directions[i].dot(c->cone_axis), -1.0, 1.0)) * kDegPerRad;
    c->cone_half_angle_deg = std::max(c->cone_half_angle_deg, a);
    sum_a2 += weights[i] * a * a;
    sum_w += weights[i];
  }
  c->cone_rms_angle_deg = std::sqrt(sum_a2 / sum_w);
}

}  // namespace

std::vector<Eigen::Vector3d> SphereCentresInTool(
    const std::vector<Rigid3d>& T_sphere_tool) {
  std::vector<Eigen::Vector3d> x(T_sphere_tool.size());
  for (size_t i = 0; i < x.size(); ++i) x[i] = T_sphere_tool[i].Inverse().translation;
  return x;
}

std::vector<Rigid3d> PosesOf(const std::vector<ContactFrame>& frames) {
  std::vector<Rigid3d> poses;
  poses.reserve(frames.size());
  for (const ContactFrame& f : frames) poses.push_back(f.T_sphere_tool);
  return poses;
}

Eigen::Vector3d SigmaOf(const Eigen::Matrix3d& covariance) {
  return covariance.diagonal().cwiseMax(0.0).cwiseSqrt();
}

ContactModelFit FitContactModel(const std::vector<Rigid3d>& T_sphere_tool,
                                const std::vector<double>& weights, bool has_reference,
                                double radius_mm, bool robust,
                                const TcpOptions& options,
                                const ContactModelFit* initial) {
  ContactModelFit out;
  if (has_reference) {
    const std::vector<Eigen::Vector3d> x = SphereCentresInTool(T_sphere_tool);
    SphereFit fit;
    if (robust) {
      fit = FitSphereRobust(x, weights, MakeRobustOptions(options, radius_mm));
    } else {
      fit = FitSphereFixedRadius(
          x, radius_mm, weights,
          initial ? std::optional<Eigen::Vector3d>(initial->tcp) : std::nullopt);
    }
    out.tcp = fit.centre;
    out.tcp_covariance = fit.covariance.topLeftCorner<3, 3>();
    out.rms_mm = fit.rms_mm;
    out.condition_number = fit.condition_number;
    out.inlier = fit.inlier;
    out.converged = fit.converged;
  } else {
    PivotFitOptions pivot_options;
    pivot_options.radius_mm = radius_mm;
    if (initial) {
      pivot_options.initial_tip_tool = initial->tcp;
      pivot_options.initial_pivot_world = initial->pivot;
    }
    const PivotFit fit = robust ? FitPivotRobust(T_sphere_tool, pivot_options, weights,
                                                 MakeRobustOptions(options, radius_mm))
                                : FitPivot(T_sphere_tool, pivot_options, weights);
    out.tcp = fit.tip_tool;
    out.pivot = fit.pivot_world;
    out.tcp_covariance = fit.covariance.topLeftCorner<3, 3>();
    out.pivot_covariance = fit.covariance.block<3, 3>(3, 3);
    out.rms_mm = fit.rms_mm;
    out.rms_per_axis_mm = fit.rms_per_axis_mm;
    out.condition_number = fit.condition_number;
    out.inlier = fit.inlier;
    out.converged = fit.converged;
  }
  return out;
}

// Contact residual of one pose: |x - t| - r (reference) or |R t + p - q| - r.
double ContactResidual(const Rigid3d& T_sphere_tool, const ContactModelFit& fit,
                       double radius_mm) {
  const Eigen::Vector3d centre =
      fit.pivot ? *fit.pivot : Eigen::Vector3d(Eigen::Vector3d::Zero());
  return (T_sphere_tool * fit.tcp - centre).norm() - radius_mm;
}

CoverageDiagnostics CheckCoverage(const std::vector<Rigid3d>& poses,
                                  const std::vector<double>& weights,
                                  const ContactModelFit& fit, double radius_mm,
                                  const TcpOptions& options, const char* method,
                                  std::vector<std::string>* warnings, bool* reliable) {
  std::vector<Eigen::Vector3d> directions;
  for (const Rigid3d& T : poses)
    directions.push_back(ContactDirection(T, fit, radius_mm));
  CoverageDiagnostics coverage;
  DirectionCoverage(directions, weights, &coverage);
  coverage.in_tool_frame = radius_mm > 0;
  coverage.condition_number = fit.condition_number;
  const std::string what = radius_mm > 0
                               ? "the contact directions (tool frame)"
                               : "the tool's orientations about the fixed point";
  if (coverage.cone_half_angle_deg < options.degenerate_cone_half_angle_deg) {
    throw InputError(std::string(method) + ": all " + std::to_string(poses.size()) +
                     " contacts come from one direction (" + what +
                     " span a cone of half-angle " +
                     Fixed(coverage.cone_half_angle_deg, 2) +
                     " deg); the TCP is undetermined: probe from several directions");
  }
  if (coverage.cone_half_angle_deg < options.min_cone_half_angle_deg) {
    warnings->push_back(
        std::string(method) + ": " + what + " span a cone of half-angle only " +
        Fixed(coverage.cone_half_angle_deg, 1) + " deg (< " +
        Fixed(options.min_cone_half_angle_deg, 0) +
        "): the TCP along the cone axis is poorly determined; tilt the tool by 20 to "
        "40 "
        "deg between contacts, from directions spread around the sphere");
    *reliable = false;
  }
  if (!(fit.condition_number <= options.max_condition_number)) {
    warnings->push_back(std::string(method) + ": condition number " +
                        Fixed(fit.condition_number, 1) + " (> " +
                        Fixed(options.max_condition_number, 0) +
                        "): the contacts do not constrain all three TCP coordinates; "
                        "widen the spread of contact directions");
    *reliable = false;
  }
  if (!fit.converged) {
    warnings->push_back(std::string(method) +
                        ": the least-squares solve did not converge");
    *reliable = false;
  }
  return coverage;
}

}  // namespace retrotrack
