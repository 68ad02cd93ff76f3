// The lsq, paper1 and paper2 methods (tcp_methods.h).
#include <cmath>

#include "modules/tcp/contact_model.h"
#include "modules/tcp/sphere_fit.h"
#include "modules/tcp/tcp_methods.h"

namespace retrotrack {

TcpMethodSolution SolveLsq(const std::vector<ContactFrame>& frames, bool has_reference,
                           const TcpOptions& options) {
  const std::vector<Rigid3d> poses = PosesOf(frames);
  const std::vector<double> weights(poses.size(), 1.0);
  const ContactModelFit fit = FitContactModel(
      poses, {}, has_reference, options.radius_mm, false, options, nullptr);
  TcpMethodSolution result;
  result.tcp_mm = fit.tcp;
  result.sigma_mm = SigmaOf(fit.tcp_covariance);
  result.rms_mm = fit.rms_mm;
  result.num_used_frames = static_cast<int>(frames.size());
  result.num_rejected_frames = 0;
  result.contact_radius_mm = options.radius_mm;
  if (fit.pivot) {
    result.pivot_world_mm = *fit.pivot;
    result.pivot_sigma_mm = SigmaOf(fit.pivot_covariance);
    if (options.radius_mm == 0.0) result.rms_per_axis_mm = fit.rms_per_axis_mm;
  }
  bool reliable = true;
  result.coverage = CheckCoverage(poses, weights, fit, options.radius_mm, options,
                                  "lsq", &result.warnings, &reliable);
  result.reliable = reliable;
  return result;
}

TcpMethodSolution SolvePaper1(const std::vector<ContactFrame>& frames,
                              bool has_reference, const TcpOptions& options) {
  std::vector<Eigen::Vector3d> origins;
  for (const ContactFrame& f : frames) origins.push_back(f.tool_origin_sphere);
  const SphereFit sphere = FitSphereAlgebraic(origins);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> per_frame;
  for (const ContactFrame& f : frames) {
    const Eigen::Vector3d path =
        f.T_sphere_tool.rotation.conjugate() * (sphere.centre - f.tool_origin_sphere);
    const Eigen::Vector3d tcp = path - options.radius_mm * path.normalized();
    per_frame.push_back(tcp);
    sum += tcp;
  }
  TcpMethodSolution result;
  result.tcp_mm = sum / static_cast<double>(frames.size());
  double scatter2 = 0.0;
  for (const Eigen::Vector3d& t : per_frame)
    scatter2 += (t - result.tcp_mm).squaredNorm();
  Paper1Details details;
  details.scatter_mm = std::sqrt(scatter2 / per_frame.size());
  details.origin_sphere_centre = sphere.centre;
  details.origin_sphere_radius_mm = sphere.radius_mm;
  result.paper1 = details;
  result.num_used_frames = static_cast<int>(frames.size());
  if (!has_reference) result.pivot_world_mm = sphere.centre;
  return result;
}

TcpMethodSolution SolvePaper2(const std::vector<ContactFrame>& frames,
                              const TcpOptions& options) {
  std::vector<Eigen::Vector3d> x;
  for (const ContactFrame& f : frames) x.push_back(f.sphere_centre_tool);
  const SphereFit sphere = FitSphereAlgebraic(x);
  TcpMethodSolution result;
  result.tcp_mm = sphere.centre;
  Paper2Details details;
  details.fitted_radius_mm = sphere.radius_mm;
  details.nominal_radius_mm = options.radius_mm;
  details.condition_number = sphere.condition_number;
  result.paper2 = details;
  result.rms_mm = sphere.rms_mm;
  result.num_used_frames = static_cast<int>(frames.size());
  return result;
}

}  // namespace retrotrack
