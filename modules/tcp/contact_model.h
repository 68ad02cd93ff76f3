// The contact model |x_i - t| = r (with a reference) or |R_i t + p_i - q| = r
// (without, q the fixed point in world) fitted to poses T_S_tool, and what
// the lsq and contact methods judge a fit by: its residuals and the coverage
// of the contact directions.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "modules/core/rigid.h"
#include "modules/tcp/contact_frames.h"
#include "modules/tcp/tcp_options.h"
#include "modules/tcp/tcp_solution.h"

namespace retrotrack {

// The contact model fitted to a set of poses T_S_tool.
struct ContactModelFit {
  Eigen::Vector3d tcp = Eigen::Vector3d::Zero();
  std::optional<Eigen::Vector3d> pivot;  // no reference: the sphere centre in world
  Eigen::Matrix3d tcp_covariance = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d pivot_covariance = Eigen::Matrix3d::Zero();
  double rms_mm = 0.0;
  double rms_per_axis_mm = 0.0;
  double condition_number = 0.0;
  std::vector<bool> inlier;
  bool converged = true;
};

// Robust (sphere_fit.h's RANSAC and outlier tests) or plain least squares,
// from `initial` when given (plain fits only). weights may be empty (all 1).
ContactModelFit FitContactModel(const std::vector<Rigid3d>& T_sphere_tool,
                                const std::vector<double>& weights, bool has_reference,
                                double radius_mm, bool robust,
                                const TcpOptions& options,
                                const ContactModelFit* initial);

// Contact residual of one pose: |x - t| - r (reference) or |R t + p - q| - r.
double ContactResidual(const Rigid3d& T_sphere_tool, const ContactModelFit& fit,
                       double radius_mm);

// The coverage of the contact directions and the conditioning of `fit` over
// `poses`. Throws InputError (naming `method`) when all contacts come from
// one direction; appends a warning and clears *reliable when the cone is
// narrow, the condition number high or the solve did not converge.
CoverageDiagnostics CheckCoverage(const std::vector<Rigid3d>& poses,
                                  const std::vector<double>& weights,
                                  const ContactModelFit& fit, double radius_mm,
                                  const TcpOptions& options, const char* method,
                                  std::vector<std::string>* warnings, bool* reliable);

// The sphere centre in the tool frame of every pose, T_tool_S * 0.
std::vector<Eigen::Vector3d> SphereCentresInTool(
    const std::vector<Rigid3d>& T_sphere_tool);
std::vector<Rigid3d> PosesOf(const std::vector<ContactFrame>& frames);
// Per-axis 1-sigma of a covariance.
Eigen::Vector3d SigmaOf(const Eigen::Matrix3d& covariance);

}  // namespace retrotrack
