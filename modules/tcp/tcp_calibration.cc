#include "modules/tcp/tcp_calibration.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <sstream>

#include "modules/core/errors.h"
#include "modules/core/json_io.h"
#include "modules/tcp/robust_stats.h"
#include "modules/tcp/sphere_fit.h"

namespace retrotrack {

namespace {

constexpr double kDegPerRad = 180.0 / M_PI;
// A bootstrap sigma this many times larger or smaller than the covariance
// sigma means the residuals are not independent; the report warns.
constexpr double kMaxBootstrapRatio = 2.0;
// Fewer successful bootstrap resamples than this give no bootstrap sigma.
constexpr int kMinBootstrapSamples = 20;
// Without robot stops the bootstrap resamples this many blocks of
// consecutive frames.
constexpr size_t kBootstrapBlocks = 24;

std::string Fixed(double v, int decimals) {
  char text[64];
  std::snprintf(text, sizeof(text), "%.*f", decimals, v);
  return text;
}

std::string VectorText(const Eigen::Vector3d& v, int decimals) {
  return Fixed(v.x(), decimals) + " " + Fixed(v.y(), decimals) + " " +
         Fixed(v.z(), decimals);
}

// One observation of the contact model: a robot stop (frames averaged) or a
// single frame.
struct Unit {
  std::vector<int> frames;  // indices into the frame vector
  Rigid3d T_sphere_tool;
  double weight = 1.0;
  Tags tags;
  bool is_stop = false;
};

// Mean of the poses: translation mean and sign-aligned quaternion mean,
// accurate for the micron-sized spread of a robot standing still.
Rigid3d AveragePoses(const std::vector<ContactFrame>& frames,
                     const std::vector<int>& indices) {
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Vector4d q = Eigen::Vector4d::Zero();
  const Eigen::Quaterniond& q0 = frames[indices.front()].T_sphere_tool.rotation;
  for (int i : indices) {
    const Rigid3d& T = frames[i].T_sphere_tool;
    t += T.translation;
    q += (T.rotation.dot(q0) < 0 ? -1.0 : 1.0) * T.rotation.coeffs();
  }
  t /= static_cast<double>(indices.size());
  Eigen::Quaterniond mean;
  mean.coeffs() = q.normalized();
  return Rigid3d(mean, t);
}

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

RobustFitOptions MakeRobustOptions(const TcpOptions& options, double radius_mm) {
  RobustFitOptions robust;
  robust.radius_mm = radius_mm;
  robust.seed = options.seed;
  robust.family_alpha = options.family_alpha;
  robust.min_scale_mm = options.min_scale_mm;
  return robust;
}

std::vector<Eigen::Vector3d> SphereCentresInTool(
    const std::vector<Rigid3d>& T_sphere_tool) {
  std::vector<Eigen::Vector3d> x(T_sphere_tool.size());
  for (size_t i = 0; i < x.size(); ++i) x[i] = T_sphere_tool[i].Inverse().translation;
  return x;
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

struct Coverage {
  double cone_half_angle_deg = 0.0;  // largest angle from the mean direction
  double rms_angle_deg = 0.0;
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
};

Coverage DirectionCoverage(const std::vector<Eigen::Vector3d>& directions,
                           const std::vector<double>& weights) {
  Coverage c;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < directions.size(); ++i) sum += weights[i] * directions[i];
  if (sum.norm() == 0.0) return c;
  c.axis = sum.normalized();
  double sum_w = 0.0, sum_a2 = 0.0;
  for (size_t i = 0; i < directions.size(); ++i) {
    const double a =
        std::acos(std::clamp(directions[i].dot(c.axis), -1.0, 1.0)) * kDegPerRad;
    c.cone_half_angle_deg = std::max(c.cone_half_angle_deg, a);
    sum_a2 += weights[i] * a * a;
    sum_w += weights[i];
  }
  c.rms_angle_deg = std::sqrt(sum_a2 / sum_w);
  return c;
}

Eigen::Vector3d SigmaOf(const Eigen::Matrix3d& covariance) {
  return covariance.diagonal().cwiseMax(0.0).cwiseSqrt();
}

// Coverage checks shared by lsq and contact; throws when degenerate.
void CheckCoverage(const std::vector<Rigid3d>& poses,
                   const std::vector<double>& weights, const ContactModelFit& fit,
                   double radius_mm, const TcpOptions& options, const char* method,
                   nlohmann::json* diagnostics, std::vector<std::string>* warnings,
                   bool* reliable) {
  std::vector<Eigen::Vector3d> directions;
  for (const Rigid3d& T : poses)
    directions.push_back(ContactDirection(T, fit, radius_mm));
  const Coverage coverage = DirectionCoverage(directions, weights);
  (*diagnostics)["cone_half_angle_deg"] = coverage.cone_half_angle_deg;
  (*diagnostics)["cone_rms_angle_deg"] = coverage.rms_angle_deg;
  (*diagnostics)["cone_axis"] = Vector3ToJson(coverage.axis);
  (*diagnostics)["coverage_frame"] = radius_mm > 0 ? "tool" : "sphere";
  (*diagnostics)["condition_number"] = fit.condition_number;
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
}

void PutWarnings(const std::vector<std::string>& warnings, bool reliable,
                 TcpMethodResult* result) {
  result->extra["reliable"] = reliable;
  if (!warnings.empty()) result->extra["warnings"] = warnings;
}

std::vector<Rigid3d> PosesOf(const std::vector<ContactFrame>& frames) {
  std::vector<Rigid3d> poses;
  poses.reserve(frames.size());
  for (const ContactFrame& f : frames) poses.push_back(f.T_sphere_tool);
  return poses;
}

TcpMethodResult SolveLsq(const std::vector<ContactFrame>& frames, bool has_reference,
                         const TcpOptions& options) {
  const std::vector<Rigid3d> poses = PosesOf(frames);
  const std::vector<double> weights(poses.size(), 1.0);
  const ContactModelFit fit = FitContactModel(
      poses, {}, has_reference, options.radius_mm, false, options, nullptr);
  TcpMethodResult result;
  result.tcp = fit.tcp;
  result.sigma = SigmaOf(fit.tcp_covariance);
  result.extra["rms"] = fit.rms_mm;
  result.extra["used"] = static_cast<int>(frames.size());
  result.extra["rejected"] = 0;
  result.extra["radius"] = options.radius_mm;
  if (fit.pivot) {
    result.extra["pivot"] = Vector3ToJson(*fit.pivot);
    result.extra["pivot_sigma"] = Vector3ToJson(SigmaOf(fit.pivot_covariance));
    if (options.radius_mm == 0.0) result.extra["rms_per_axis"] = fit.rms_per_axis_mm;
  }
  nlohmann::json diagnostics = nlohmann::json::object();
  std::vector<std::string> warnings;
  bool reliable = true;
  CheckCoverage(poses, weights, fit, options.radius_mm, options, "lsq", &diagnostics,
                &warnings, &reliable);
  result.extra["diagnostics"] = diagnostics;
  PutWarnings(warnings, reliable, &result);
  return result;
}

TcpMethodResult SolvePaper1(const std::vector<ContactFrame>& frames, bool has_reference,
                            const TcpOptions& options) {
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
  TcpMethodResult result;
  result.tcp = sum / static_cast<double>(frames.size());
  double scatter2 = 0.0;
  for (const Eigen::Vector3d& t : per_frame) scatter2 += (t - result.tcp).squaredNorm();
  result.extra["scatter"] = std::sqrt(scatter2 / per_frame.size());
  result.extra["origin_sphere_centre"] = Vector3ToJson(sphere.centre);
  result.extra["origin_sphere_radius"] = sphere.radius_mm;
  result.extra["used"] = static_cast<int>(frames.size());
  if (!has_reference) result.extra["pivot"] = Vector3ToJson(sphere.centre);
  return result;
}

TcpMethodResult SolvePaper2(const std::vector<ContactFrame>& frames,
                            const TcpOptions& options) {
  std::vector<Eigen::Vector3d> x;
  for (const ContactFrame& f : frames) x.push_back(f.sphere_centre_tool);
  const SphereFit sphere = FitSphereAlgebraic(x);
  TcpMethodResult result;
  result.tcp = sphere.centre;
  result.extra["radius"] = sphere.radius_mm;
  result.extra["radius_nominal"] = options.radius_mm;
  result.extra["rms"] = sphere.rms_mm;
  result.extra["used"] = static_cast<int>(frames.size());
  result.extra["condition_number"] = sphere.condition_number;
  return result;
}

TcpMethodResult SolveContact(const std::vector<ContactFrame>& frames,
                             bool has_reference, const TcpOptions& options) {
  const double r = options.radius_mm;
  const int n = static_cast<int>(frames.size());
  const std::vector<Rigid3d> poses = PosesOf(frames);
  nlohmann::json rejected = nlohmann::json::array();
  std::vector<bool> frame_used(n, true);

  // 1. Robust first estimate over all frames.
  const ContactModelFit first =
      FitContactModel(poses, {}, has_reference, r, true, options, nullptr);

  // 2. Robot stops: frames with equal tags, including the direction tag.
  std::vector<Unit> units;
  std::map<std::string, int> stop_of_key;
  for (int i = 0; i < n; ++i) {
    bool has_direction = false;
    for (const auto& [key, value] : frames[i].tags) {
      has_direction = has_direction || key == options.direction_tag;
    }
    if (!has_direction) {
      Unit u;
      u.frames = {i};
      u.tags = frames[i].tags;
      units.push_back(std::move(u));
      continue;
    }
    const std::string key = TagsToString(frames[i].tags);
    auto it = stop_of_key.find(key);
    if (it == stop_of_key.end()) {
      it = stop_of_key.emplace(key, static_cast<int>(units.size())).first;
      Unit u;
      u.tags = frames[i].tags;
      u.is_stop = true;
      units.push_back(std::move(u));
    }
    units[it->second].frames.push_back(i);
  }
  const bool have_stops = !stop_of_key.empty();

  // In-stop test on the contact point (the tip in the sphere frame), which
  // stands still during a stop.
  nlohmann::json stop_test = nullptr;
  double stop_scale_mm = 0.0;
  {
    std::vector<double> deviation;
    std::vector<int> frame_of;
    for (const Unit& u : units) {
      if (u.frames.size() < 2) continue;
      std::vector<double> axis[3];
      std::vector<Eigen::Vector3d> y;
      for (int i : u.frames) {
        y.push_back(poses[i] * first.tcp);
        for (int k = 0; k < 3; ++k) axis[k].push_back(y.back()[k]);
      }
      const Eigen::Vector3d median(Median(axis[0]), Median(axis[1]), Median(axis[2]));
      for (size_t j = 0; j < y.size(); ++j) {
        deviation.push_back((y[j] - median).norm());
        frame_of.push_back(u.frames[j]);
      }
    }
    if (!deviation.empty()) {
      const OutlierTestResult test = BonferroniOutlierTest(
          deviation, {}, 3, options.family_alpha, options.min_scale_mm);
      const double bound = test.threshold * test.scale;
      stop_scale_mm = test.scale;
      for (size_t j = 0; j < deviation.size(); ++j) {
        if (test.inlier[j]) continue;
        frame_used[frame_of[j]] = false;
        rejected.push_back(
            {{"frame", frames[frame_of[j]].frame},
             {"test", "stop"},
             {"deviation_mm", deviation[j]},
             {"reason", "its contact point deviates " + Fixed(deviation[j], 3) +
                            " mm from the median of its stop (bound " +
                            Fixed(bound, 3) + " mm)"}});
      }
      stop_test = {{"frames", static_cast<int>(deviation.size())},
                   {"scale_mm", test.scale},
                   {"bound_mm", bound},
                   {"rejected", test.num_rejected}};
    }
  }

  // 3. One pose per stop.
  std::vector<Unit> kept_units;
  for (Unit& u : units) {
    std::vector<int> kept;
    for (int i : u.frames) {
      if (frame_used[i]) kept.push_back(i);
    }
    if (kept.empty()) continue;
    u.frames = kept;
    u.T_sphere_tool = AveragePoses(frames, kept);
    u.weight = static_cast<double>(kept.size());
    kept_units.push_back(std::move(u));
  }
  units = std::move(kept_units);
  const size_t min_units = has_reference ? (r > 0 ? 3 : 1) : (r > 0 ? 8 : 4);
  if (units.size() < min_units) {
    throw InputError("contact: only " + std::to_string(units.size()) +
                     (have_stops ? " stops" : " frames") +
                     " left after the outlier test; need at least " +
                     std::to_string(min_units));
  }
  std::vector<Rigid3d> unit_poses;
  std::vector<double> unit_weights;
  for (const Unit& u : units) {
    unit_poses.push_back(u.T_sphere_tool);
    unit_weights.push_back(u.weight);
  }

  // 4. Robust fit over the stops, with the Bonferroni test on their residuals.
  // A stop mean of k frames has sigma s / sqrt(k) at least, s the in-stop
  // per-frame sigma: the floor of the robust scale, so that the MAD of a few
  // stops does not reject good ones.
  TcpOptions unit_options = options;
  unit_options.min_scale_mm = std::max(options.min_scale_mm, stop_scale_mm);
  // With robot stops there are few units and gross errors were already
  // removed inside the stops: backward elimination from the least-squares fit
  // of all stops (remove the worst stop while any fails the test), which
  // does not reject good stops the way a RANSAC mask of a few stops can.
  // Without stops (frames as units): RANSAC over minimal sets, then the test.
  const int dof = r > 0 ? 1 : 3;
  const int num_parameters = has_reference ? 3 : 6;
  std::vector<double> unit_residuals(units.size());
  OutlierTestResult unit_test;
  ContactModelFit fit;
  const auto residuals_of = [&](const ContactModelFit& f) {
    for (size_t u = 0; u < units.size(); ++u) {
      unit_residuals[u] = ContactResidual(unit_poses[u], f, r);
    }
  };
  if (have_stops) {
    std::vector<bool> inlier(units.size(), true);
    for (;;) {
      std::vector<Rigid3d> kept_poses;
      std::vector<double> kept_weights;
      for (size_t u = 0; u < units.size(); ++u) {
        if (!inlier[u]) continue;
        kept_poses.push_back(unit_poses[u]);
        kept_weights.push_back(unit_weights[u]);
      }
      fit = FitContactModel(kept_poses, kept_weights, has_reference, r, false,
                            unit_options, nullptr);
      residuals_of(fit);
      unit_test =
          BonferroniOutlierTest(unit_residuals, unit_weights, dof, options.family_alpha,
                                unit_options.min_scale_mm, inlier, num_parameters);
      int worst = -1;
      double worst_z = 0.0;
      for (size_t u = 0; u < units.size(); ++u) {
        const double z = std::abs(unit_residuals[u]) * std::sqrt(unit_weights[u]);
        if (inlier[u] && !unit_test.inlier[u] && z > worst_z) {
          worst_z = z;
          worst = static_cast<int>(u);
        }
      }
      if (worst < 0 || kept_poses.size() <= min_units) break;
      inlier[worst] = false;
    }
    fit.inlier = inlier;
  } else {
    fit = FitContactModel(unit_poses, unit_weights, has_reference, r, true,
                          unit_options, nullptr);
    residuals_of(fit);
    unit_test =
        BonferroniOutlierTest(unit_residuals, unit_weights, dof, options.family_alpha,
                              unit_options.min_scale_mm, fit.inlier, num_parameters);
  }
  std::vector<Rigid3d> inlier_poses;
  std::vector<double> inlier_weights;
  int used_frames = 0;
  for (size_t u = 0; u < units.size(); ++u) {
    if (fit.inlier[u]) {
      inlier_poses.push_back(unit_poses[u]);
      inlier_weights.push_back(unit_weights[u]);
      used_frames += static_cast<int>(units[u].frames.size());
      continue;
    }
    const double bound =
        unit_test.threshold * unit_test.scale / std::sqrt(unit_weights[u]);
    for (int i : units[u].frames) {
      frame_used[i] = false;
      rejected.push_back(
          {{"frame", frames[i].frame},
           {"test", units[u].is_stop ? "stop residual" : "residual"},
           {"residual_mm", unit_residuals[u]},
           {"reason", std::string(units[u].is_stop ? "its stop's" : "its") +
                          " contact residual " + Fixed(unit_residuals[u], 3) +
                          " mm exceeds " + Fixed(bound, 3) + " mm"}});
    }
  }

  TcpMethodResult result;
  result.tcp = fit.tcp;
  result.sigma = SigmaOf(fit.tcp_covariance);
  // RMS of the frames used, under the final model.
  double sum_e2 = 0.0;
  int count = 0;
  for (int i = 0; i < n; ++i) {
    if (!frame_used[i]) continue;
    const double e = ContactResidual(poses[i], fit, r);
    sum_e2 += e * e;
    ++count;
  }
  result.extra["rms"] = count > 0 ? std::sqrt(sum_e2 / count) : 0.0;
  result.extra["rms_stops"] = fit.rms_mm;
  result.extra["used"] = used_frames;
  result.extra["rejected"] = n - used_frames;
  result.extra["radius"] = r;
  result.extra["stops"] = have_stops ? static_cast<int>(units.size()) : 0;
  result.extra["outlier_test"] =
      "Bonferroni: a frame is rejected when its contact point deviates from its stop's "
      "median, or its stop's contact residual is off, by more than the (1 - alpha/n) "
      "chi-square quantile (3 dof and 1 dof) times a MAD-based robust sigma; alpha = " +
      Fixed(options.family_alpha, 3);
  if (fit.pivot) {
    result.extra["pivot"] = Vector3ToJson(*fit.pivot);
    result.extra["pivot_sigma"] = Vector3ToJson(SigmaOf(fit.pivot_covariance));
  }
  result.extra["rejected_frames"] = rejected;

  nlohmann::json diagnostics = nlohmann::json::object();
  std::vector<std::string> warnings;
  bool reliable = true;
  CheckCoverage(inlier_poses, inlier_weights, fit, r, options, "contact", &diagnostics,
                &warnings, &reliable);
  diagnostics["stop_test"] = stop_test;
  diagnostics["residual_test"] = {
      {"scale_mm", unit_test.scale},
      {"bound_sigma", unit_test.threshold},
      {"rejected",
       static_cast<int>(units.size()) - static_cast<int>(inlier_poses.size())}};

  // Per-direction residuals.
  if (have_stops) {
    nlohmann::json stops = nlohmann::json::array();
    std::map<std::string, std::pair<double, int>> by_direction;
    for (size_t u = 0; u < units.size(); ++u) {
      stops.push_back({{"tags", TagsToJson(units[u].tags)},
                       {"frames", static_cast<int>(units[u].frames.size())},
                       {"residual_mm", unit_residuals[u]},
                       {"rejected", !fit.inlier[u]}});
      for (const auto& [key, value] : units[u].tags) {
        if (key != options.direction_tag) continue;
        auto& acc = by_direction[value.text];
        acc.first += unit_residuals[u] * unit_residuals[u];
        acc.second += 1;
      }
    }
    nlohmann::json directions = nlohmann::json::object();
    for (const auto& [value, acc] : by_direction) {
      directions[value] = {{"stops", acc.second},
                           {"rms_mm", std::sqrt(acc.first / acc.second)}};
    }
    diagnostics["per_stop"] = stops;
    diagnostics["per_direction"] = directions;
  }

  // Free-radius fit: a radius far from the nominal one means the tip does not
  // touch the sphere the object file describes.
  if (r > 0.0) {
    try {
      double fitted = 0.0, sigma_r = 0.0;
      if (has_reference) {
        const SphereFit free_fit = FitSphereGeometric(
            SphereCentresInTool(inlier_poses), inlier_weights,
            Eigen::Vector4d(fit.tcp.x(), fit.tcp.y(), fit.tcp.z(), r));
        fitted = free_fit.radius_mm;
        sigma_r = std::sqrt(std::max(free_fit.covariance(3, 3), 0.0));
      } else {
        PivotFitOptions free_options;
        free_options.radius_mm = r;
        free_options.fit_radius = true;
        free_options.initial_tip_tool = fit.tcp;
        free_options.initial_pivot_world = fit.pivot;
        const PivotFit free_fit = FitPivot(inlier_poses, free_options, inlier_weights);
        fitted = free_fit.radius_mm;
        sigma_r = std::sqrt(std::max(free_fit.covariance(6, 6), 0.0));
      }
      diagnostics["radius"] = {{"nominal", r}, {"fitted", fitted}, {"sigma", sigma_r}};
      if (std::abs(fitted - r) > std::max(3.0 * sigma_r, 0.01)) {
        warnings.push_back("contact: the free-radius fit gives " + Fixed(fitted, 4) +
                           " +- " + Fixed(sigma_r, 4) + " mm against the nominal " +
                           Fixed(r, 4) +
                           " mm: check the sphere radius in the object file, the tip "
                           "(worn, dirty) and that it really touches");
      }
    } catch (const InputError& e) {
      diagnostics["radius"] = {{"nominal", r}, {"error", e.what()}};
    }
  } else {
    diagnostics["radius"] = {{"nominal", 0.0},
                             {"note", "a tip in a divot has no radius to fit"}};
  }

  // 5. Bootstrap over the stops (directions), or frames without tags.
  if (options.bootstrap_samples > 0 && inlier_poses.size() >= min_units + 1) {
    std::mt19937_64 rng(options.seed * 7919 + 17);
    std::vector<Eigen::Vector3d> estimates;
    std::vector<Rigid3d> sample_poses;
    std::vector<double> sample_weights;
    // Without stops, consecutive frames share their errors (the tool moves
    // slowly): resample blocks of consecutive frames, which stand for the
    // directions the tool passes through.
    const size_t m = inlier_poses.size();
    const size_t num_blocks = have_stops ? m : std::min<size_t>(m, kBootstrapBlocks);
    std::uniform_int_distribution<size_t> pick_block(0, num_blocks - 1);
    for (int b = 0; b < options.bootstrap_samples; ++b) {
      sample_poses.clear();
      sample_weights.clear();
      for (size_t k = 0; k < num_blocks; ++k) {
        const size_t block = pick_block(rng);
        for (size_t j = block * m / num_blocks; j < (block + 1) * m / num_blocks; ++j) {
          sample_poses.push_back(inlier_poses[j]);
          sample_weights.push_back(inlier_weights[j]);
        }
      }
      try {
        const ContactModelFit f = FitContactModel(
            sample_poses, sample_weights, has_reference, r, false, options, &fit);
        if (f.tcp.allFinite()) estimates.push_back(f.tcp);
      } catch (const InputError&) {
        // A resample without enough distinct directions: skipped.
      }
    }
    if (static_cast<int>(estimates.size()) >= kMinBootstrapSamples) {
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (const Eigen::Vector3d& e : estimates) mean += e;
      mean /= static_cast<double>(estimates.size());
      Eigen::Vector3d var = Eigen::Vector3d::Zero();
      for (const Eigen::Vector3d& e : estimates) var += (e - mean).cwiseAbs2();
      const Eigen::Vector3d sigma_boot = (var / (estimates.size() - 1.0)).cwiseSqrt();
      const Eigen::Vector3d ratio =
          sigma_boot.cwiseQuotient(result.sigma->cwiseMax(1e-12));
      diagnostics["bootstrap"] = {
          {"samples", static_cast<int>(estimates.size())},
          {"over", have_stops ? "stops" : "blocks of consecutive frames"},
          {"sigma", Vector3ToJson(sigma_boot)},
          {"ratio_to_covariance", Vector3ToJson(ratio)}};
      if (ratio.maxCoeff() > kMaxBootstrapRatio ||
          ratio.minCoeff() < 1.0 / kMaxBootstrapRatio) {
        warnings.push_back(
            "contact: the bootstrap sigma (" + VectorText(sigma_boot, 4) +
            " mm) differs from the covariance sigma by up to a factor " +
            Fixed(std::max(ratio.maxCoeff(), 1.0 / ratio.minCoeff()), 1) +
            ": the residuals are not independent (drift, correlated tracking errors); "
            "trust the larger");
      }
    }
  }
  if (inlier_poses.size() < 6) {
    warnings.push_back("contact: only " + std::to_string(inlier_poses.size()) +
                       (have_stops ? " stops" : " frames") +
                       " support the fit; probe from more directions");
    reliable = false;
  }
  result.extra["diagnostics"] = diagnostics;
  PutWarnings(warnings, reliable, &result);
  return result;
}

std::string GroupLabel(const Tags& tags) {
  return tags.empty() ? std::string("all") : TagsToString(tags);
}

}  // namespace

void TcpOptions::Check(bool has_reference) const {
  const auto& names = TcpMethodNames();
  if (std::find(names.begin(), names.end(), method) == names.end()) {
    throw UsageError("--method: unknown method '" + method +
                     "' (expected contact, lsq, paper1, paper2 or paper2_z3)");
  }
  if (!has_reference && (method == "paper2" || method == "paper2_z3")) {
    throw UsageError("--method " + method +
                     ": needs --reference (a sphere on an object)");
  }
  if (!(radius_mm >= 0.0 && std::isfinite(radius_mm))) {
    throw UsageError("--radius: must be a finite number >= 0 (mm)");
  }
  if (!(family_alpha > 0.0 && family_alpha < 1.0)) {
    throw UsageError("outlier test alpha must be in (0, 1)");
  }
  if (bootstrap_samples < 0) throw UsageError("bootstrap samples must be >= 0");
  if (min_frames < 4) throw UsageError("min_frames must be >= 4");
  if (expected_tcp && !expected_tcp->allFinite()) {
    throw UsageError("--expected: expected three finite numbers X,Y,Z");
  }
}

const std::vector<std::string>& TcpMethodNames() {
  static const std::vector<std::string> names = {"contact", "lsq", "paper1", "paper2",
                                                 "paper2_z3"};
  return names;
}

std::vector<std::string> ApplicableTcpMethods(bool has_reference) {
  if (has_reference) return TcpMethodNames();
  return {"contact", "lsq", "paper1"};
}

std::map<std::string, TcpMethodResult> SolveTcpMethods(
    const std::vector<ContactFrame>& frames, bool has_reference,
    const TcpOptions& options, nlohmann::json* errors) {
  if (static_cast<int>(frames.size()) < options.min_frames) {
    throw InputError("only " + std::to_string(frames.size()) +
                     " usable frames; need at least " +
                     std::to_string(options.min_frames));
  }
  std::map<std::string, TcpMethodResult> methods;
  const auto attempt = [&](const std::string& name, auto&& solve) {
    try {
      methods[name] = solve();
    } catch (const InputError& e) {
      if (errors != nullptr) (*errors)[name] = e.what();
    }
  };
  attempt("lsq", [&] { return SolveLsq(frames, has_reference, options); });
  attempt("contact", [&] { return SolveContact(frames, has_reference, options); });
  attempt("paper1", [&] { return SolvePaper1(frames, has_reference, options); });
  if (has_reference) {
    attempt("paper2", [&] { return SolvePaper2(frames, options); });
    if (methods.count("paper2")) {
      TcpMethodResult z3;
      z3.tcp = methods["paper2"].tcp + Eigen::Vector3d(0, 0, options.radius_mm);
      z3.extra["note"] = "paper2 centre + radius along tool z, as read in the paper";
      methods["paper2_z3"] = z3;
    } else if (errors != nullptr && errors->contains("paper2")) {
      (*errors)["paper2_z3"] = (*errors)["paper2"];
    }
  }
  return methods;
}

TcpReport CalibrateTcp(const ContactFrameSet& data, const TcpOptions& options) {
  options.Check(data.has_reference());
  if (static_cast<int>(data.frames.size()) < options.min_frames) {
    std::map<std::string, int> reasons;
    for (const SkippedFrame& s : data.skipped) ++reasons[s.reason];
    std::string why;
    for (const auto& [reason, count] : reasons) {
      why += (why.empty() ? "" : ", ") + std::to_string(count) + " " + reason;
    }
    throw InputError(data.source + ": only " + std::to_string(data.frames.size()) +
                     " usable frames for tool '" + data.tool + "'" +
                     (data.has_reference() ? " with reference '" + data.reference + "'"
                                           : std::string()) +
                     " (need at least " + std::to_string(options.min_frames) + ")" +
                     (why.empty() ? std::string() : "; skipped: " + why));
  }
  TcpReport report;
  report.tool = data.tool;
  report.reference = data.reference;
  report.method = options.method;
  nlohmann::json errors = nlohmann::json::object();
  report.methods = SolveTcpMethods(data.frames, data.has_reference(), options, &errors);
  const auto recommended = report.methods.find(options.method);
  if (recommended == report.methods.end()) {
    const std::string why = errors.contains(options.method)
                                ? errors[options.method].get<std::string>()
                                : std::string("no result");
    throw InputError(data.source + ": " + why);
  }
  report.tcp = recommended->second.tcp;
  report.sigma = recommended->second.sigma;
  if (recommended->second.extra.contains("pivot")) {
    const auto& p = recommended->second.extra["pivot"];
    report.pivot =
        Eigen::Vector3d(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
  } else if (!data.has_reference() && report.methods.count("lsq")) {
    const auto& p = report.methods["lsq"].extra["pivot"];
    report.pivot =
        Eigen::Vector3d(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
  }
  bool reliable = recommended->second.extra.value("reliable", true);
  std::vector<std::string> warnings;
  if (recommended->second.extra.contains("warnings")) {
    for (const auto& w : recommended->second.extra["warnings"]) {
      warnings.push_back(w.get<std::string>());
    }
  }

  nlohmann::json& extra = report.extra;
  extra["radius_mm"] = options.radius_mm;
  extra["frames"] = {{"in_log", data.frames_in_log},
                     {"usable", static_cast<int>(data.frames.size())},
                     {"skipped", static_cast<int>(data.skipped.size())}};
  if (!data.skipped.empty()) {
    nlohmann::json skipped = nlohmann::json::array();
    for (const SkippedFrame& s : data.skipped) {
      skipped.push_back({{"frame", s.frame}, {"reason", s.reason}});
    }
    extra["skipped_frames"] = skipped;
  }
  if (!errors.empty()) extra["method_errors"] = errors;

  // Groups.
  if (!options.group_by.empty()) {
    std::vector<std::pair<Tags, std::vector<ContactFrame>>> groups;
    std::map<std::string, size_t> group_of;
    for (const ContactFrame& f : data.frames) {
      Tags key;
      for (const std::string& name : options.group_by) {
        for (const auto& [k, v] : f.tags) {
          if (k == name) key.emplace_back(k, v);
        }
      }
      const std::string text = TagsToString(key);
      auto it = group_of.find(text);
      if (it == group_of.end()) {
        it = group_of.emplace(text, groups.size()).first;
        groups.emplace_back(key, std::vector<ContactFrame>());
      }
      groups[it->second].second.push_back(f);
    }
    for (auto& [tags, frames] : groups) {
      TcpGroup group;
      group.tags = tags;
      group.extra["frames"] = static_cast<int>(frames.size());
      nlohmann::json group_errors = nlohmann::json::object();
      try {
        TcpOptions group_options = options;
        group.methods =
            SolveTcpMethods(frames, data.has_reference(), group_options, &group_errors);
      } catch (const InputError& e) {
        group.extra["error"] = e.what();
      }
      if (!group_errors.empty()) group.extra["method_errors"] = group_errors;
      report.groups.push_back(std::move(group));
    }
  }

  // Error table against an expected TCP (the paper's Table 1).
  if (options.expected_tcp) {
    extra["expected"] = Vector3ToJson(*options.expected_tcp);
    nlohmann::json table = nlohmann::json::array();
    const auto add_rows = [&](const Tags& tags,
                              const std::map<std::string, TcpMethodResult>& methods) {
      for (const std::string& name : TcpMethodNames()) {
        const auto it = methods.find(name);
        if (it == methods.end()) continue;
        const Eigen::Vector3d e = it->second.tcp - *options.expected_tcp;
        table.push_back({{"group", GroupLabel(tags)},
                         {"method", name},
                         {"error", Vector3ToJson(e)},
                         {"norm", e.norm()}});
      }
    };
    add_rows({}, report.methods);
    for (const TcpGroup& g : report.groups) add_rows(g.tags, g.methods);
    extra["errors"] = table;
  }
  extra["reliable"] = reliable;
  extra["warnings"] = warnings;
  return report;
}

std::string FormatTcpSummary(const TcpReport& report) {
  std::ostringstream out;
  const nlohmann::json& extra = report.extra;
  out << "tcp: tool " << report.tool;
  if (!report.reference.empty()) out << ", reference " << report.reference;
  if (extra.contains("radius_mm")) {
    out << ", radius " << Fixed(extra["radius_mm"].get<double>(), 3) << " mm";
  }
  if (extra.contains("frames")) {
    out << ", " << extra["frames"]["usable"].get<int>() << " of "
        << extra["frames"]["in_log"].get<int>() << " frames usable";
  }
  out << "\n";
  out << "TCP (" << report.method << "): " << VectorText(report.tcp, 4) << " mm";
  if (report.sigma) out << "  1-sigma " << VectorText(*report.sigma, 4) << " mm";
  out << "\n";
  if (report.pivot) out << "pivot (world): " << VectorText(*report.pivot, 4) << " mm\n";
  for (const std::string& name : TcpMethodNames()) {
    const auto it = report.methods.find(name);
    if (it == report.methods.end()) continue;
    const TcpMethodResult& m = it->second;
    char line[256];
    std::snprintf(line, sizeof(line), "  %-10s %10.4f %10.4f %10.4f", name.c_str(),
                  m.tcp.x(), m.tcp.y(), m.tcp.z());
    out << line;
    if (m.extra.contains("rms"))
      out << "  rms " << Fixed(m.extra["rms"].get<double>(), 4);
    if (m.extra.contains("rejected") && m.extra["rejected"].get<int>() > 0) {
      out << "  rejected " << m.extra["rejected"].get<int>();
    }
    if (name == "paper2" && m.extra.contains("radius")) {
      out << "  fitted radius " << Fixed(m.extra["radius"].get<double>(), 4);
    }
    out << "\n";
  }
  if (extra.contains("errors")) {
    out << "errors against expected "
        << VectorText(Eigen::Vector3d(extra["expected"][0].get<double>(),
                                      extra["expected"][1].get<double>(),
                                      extra["expected"][2].get<double>()),
                      3)
        << " (mm):\n";
    char line[256];
    std::snprintf(line, sizeof(line), "  %-28s %-10s %9s %9s %9s %9s\n", "group",
                  "method", "dx", "dy", "dz", "|e|");
    out << line;
    for (const auto& row : extra["errors"]) {
      std::snprintf(line, sizeof(line), "  %-28s %-10s %9.4f %9.4f %9.4f %9.4f\n",
                    row["group"].get<std::string>().c_str(),
                    row["method"].get<std::string>().c_str(),
                    row["error"][0].get<double>(), row["error"][1].get<double>(),
                    row["error"][2].get<double>(), row["norm"].get<double>());
      out << line;
    }
  }
  if (extra.contains("warnings")) {
    for (const auto& w : extra["warnings"])
      out << "warning: " << w.get<std::string>() << "\n";
  }
  if (!extra.value("reliable", true))
    out << "result flagged UNRELIABLE (see warnings)\n";
  return out.str();
}

}  // namespace retrotrack
