// The contact method (tcp_calibration.h, steps 1 to 5): a robust first
// estimate, the in-stop test, one pose per robot stop, the outlier test on
// the stops' contact residuals, then the uncertainty checks (free radius,
// bootstrap).
#include <algorithm>
#include <cmath>
#include <map>
#include <random>

#include "modules/core/errors.h"
#include "modules/tcp/contact_model.h"
#include "modules/tcp/pivot_fit.h"
#include "modules/tcp/robust_stats.h"
#include "modules/tcp/sphere_fit.h"
#include "modules/tcp/tcp_methods.h"
#include "modules/tcp/text_format.h"

namespace retrotrack {

namespace {

// Fewer successful bootstrap resamples than this give no bootstrap sigma.
constexpr int kMinBootstrapSamples = 20;
// Without robot stops the bootstrap resamples this many blocks of
// consecutive frames.
constexpr size_t kBootstrapBlocks = 24;

// One observation of the contact model: a robot stop (frames averaged) or a
// single frame.
struct Unit {
  std::vector<int> frames;  // indices into the frame vector
  Rigid3d T_sphere_tool;
  double weight = 1.0;
  Tags tags;
  bool is_stop = false;
};

// The units and the fit over them, as the steps after the stop test see them.
struct UnitFit {
  std::vector<Unit> units;
  std::vector<Rigid3d> poses;  // per unit
  std::vector<double> weights;
  std::vector<double> residuals_mm;
  OutlierTestResult test;
  ContactModelFit fit;  // fit.inlier: per unit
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

// Step 2: frames with equal tags, including the direction tag, are one robot
// stop; a frame without the direction tag is a unit of its own.
std::vector<Unit> GroupIntoStops(const std::vector<ContactFrame>& frames,
                                 const std::string& direction_tag) {
  std::vector<Unit> units;
  std::map<std::string, int> stop_of_key;
  for (int i = 0; i < static_cast<int>(frames.size()); ++i) {
    bool has_direction = false;
    for (const auto& [key, value] : frames[i].tags) {
      has_direction = has_direction || key == direction_tag;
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
  return units;
}

// The in-stop test on the contact point (the tip in the sphere frame), which
// stands still during a stop: the Bonferroni test (3 dof) on each frame's
// deviation from its stop's median. Clears frame_used of the frames rejected.
std::optional<StopTestSummary> TestWithinStops(const std::vector<Unit>& units,
                                               const std::vector<Rigid3d>& poses,
                                               const std::vector<ContactFrame>& frames,
                                               const Eigen::Vector3d& tcp,
                                               const TcpOptions& options,
                                               std::vector<bool>* frame_used,
                                               std::vector<RejectedFrame>* rejected) {
  std::vector<double> deviation;
  std::vector<int> frame_of;
  for (const Unit& u : units) {
    if (u.frames.size() < 2) continue;
    std::vector<double> axis[3];
    std::vector<Eigen::Vector3d> y;
    for (int i : u.frames) {
      y.push_back(poses[i] * tcp);
      for (int k = 0; k < 3; ++k) axis[k].push_back(y.back()[k]);
    }
    const Eigen::Vector3d median(Median(axis[0]), Median(axis[1]), Median(axis[2]));
    for (size_t j = 0; j < y.size(); ++j) {
      deviation.push_back((y[j] - median).norm());
      frame_of.push_back(u.frames[j]);
    }
  }
  if (deviation.empty()) return std::nullopt;
  const OutlierTestResult test = BonferroniOutlierTest(
      deviation, {}, 3, options.family_alpha, options.min_scale_mm);
  const double bound = test.threshold * test.scale;
  for (size_t j = 0; j < deviation.size(); ++j) {
    if (test.inlier[j]) continue;
    (*frame_used)[frame_of[j]] = false;
    rejected->push_back(
        {frames[frame_of[j]].frame, RejectedFrame::Test::kStop, deviation[j], bound});
  }
  StopTestSummary summary;
  summary.num_frames = static_cast<int>(deviation.size());
  summary.scale_mm = test.scale;
  summary.bound_mm = bound;
  summary.num_rejected = test.num_rejected;
  return summary;
}

// Step 3: one pose per stop (the mean of its frames kept), weighted by them;
// units without a frame kept are dropped.
std::vector<Unit> AverageStops(std::vector<Unit> units,
                               const std::vector<ContactFrame>& frames,
                               const std::vector<bool>& frame_used) {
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
  return kept_units;
}

// Step 4 with robot stops: few units, gross errors already removed inside the
// stops, so backward elimination from the least-squares fit of all stops
// (remove the worst stop while any fails the test), which does not reject
// good stops the way a RANSAC mask of a few stops can.
void EliminateStops(bool has_reference, double r, int dof, int num_parameters,
                    size_t min_units, const TcpOptions& options,
                    const TcpOptions& unit_options, UnitFit* u) {
  const size_t n = u->units.size();
  std::vector<bool> inlier(n, true);
  for (;;) {
    std::vector<Rigid3d> kept_poses;
    std::vector<double> kept_weights;
    for (size_t k = 0; k < n; ++k) {
      if (!inlier[k]) continue;
      kept_poses.push_back(u->poses[k]);
      kept_weights.push_back(u->weights[k]);
    }
    u->fit = FitContactModel(kept_poses, kept_weights, has_reference, r, false,
                             unit_options, nullptr);
    for (size_t k = 0; k < n; ++k) {
      u->residuals_mm[k] = ContactResidual(u->poses[k], u->fit, r);
    }
    u->test =
        BonferroniOutlierTest(u->residuals_mm, u->weights, dof, options.family_alpha,
                              unit_options.min_scale_mm, inlier, num_parameters);
    int worst = -1;
    double worst_z = 0.0;
    for (size_t k = 0; k < n; ++k) {
      const double z = std::abs(u->residuals_mm[k]) * std::sqrt(u->weights[k]);
      if (inlier[k] && !u->test.inlier[k] && z > worst_z) {
        worst_z = z;
        worst = static_cast<int>(k);
      }
    }
    if (worst < 0 || kept_poses.size() <= min_units) break;
    inlier[worst] = false;
  }
  u->fit.inlier = inlier;
}

// Step 4: the fit over the units and the Bonferroni test on their residuals.
// A stop mean of k frames has sigma s / sqrt(k) at least, s the in-stop
// per-frame sigma: the floor of the robust scale, so that the MAD of a few
// stops does not reject good ones. Without stops (frames as units): RANSAC
// over minimal sets, then the test.
UnitFit FitUnits(std::vector<Unit> units, bool have_stops, bool has_reference,
                 size_t min_units, double stop_scale_mm, const TcpOptions& options) {
  const double r = options.radius_mm;
  UnitFit u;
  u.units = std::move(units);
  for (const Unit& unit : u.units) {
    u.poses.push_back(unit.T_sphere_tool);
    u.weights.push_back(unit.weight);
  }
  u.residuals_mm.resize(u.units.size());
  TcpOptions unit_options = options;
  unit_options.min_scale_mm = std::max(options.min_scale_mm, stop_scale_mm);
  const int dof = r > 0 ? 1 : 3;
  const int num_parameters = has_reference ? 3 : 6;
  if (have_stops) {
    EliminateStops(has_reference, r, dof, num_parameters, min_units, options,
                   unit_options, &u);
    return u;
  }
  u.fit = FitContactModel(u.poses, u.weights, has_reference, r, true, unit_options,
                          nullptr);
  for (size_t k = 0; k < u.units.size(); ++k) {
    u.residuals_mm[k] = ContactResidual(u.poses[k], u.fit, r);
  }
  u.test =
      BonferroniOutlierTest(u.residuals_mm, u.weights, dof, options.family_alpha,
                            unit_options.min_scale_mm, u.fit.inlier, num_parameters);
  return u;
}

// The frames of the units the test rejected: cleared in frame_used and
// listed with their residual and bound.
void RejectFailedUnits(const UnitFit& u, const std::vector<ContactFrame>& frames,
                       std::vector<bool>* frame_used,
                       std::vector<RejectedFrame>* rejected) {
  for (size_t k = 0; k < u.units.size(); ++k) {
    if (u.fit.inlier[k]) continue;
    const double bound = u.test.threshold * u.test.scale / std::sqrt(u.weights[k]);
    for (int i : u.units[k].frames) {
      (*frame_used)[i] = false;
      rejected->push_back({frames[i].frame,
                           u.units[k].is_stop ? RejectedFrame::Test::kStopResidual
                                              : RejectedFrame::Test::kResidual,
                           u.residuals_mm[k], bound});
    }
  }
}

// RMS of the contact residuals of the frames used, under the final model.
double RmsOfUsedFrames(const std::vector<Rigid3d>& poses,
                       const std::vector<bool>& frame_used, const ContactModelFit& fit,
                       double r) {
  double sum_e2 = 0.0;
  int count = 0;
  for (size_t i = 0; i < poses.size(); ++i) {
    if (!frame_used[i]) continue;
    const double e = ContactResidual(poses[i], fit, r);
    sum_e2 += e * e;
    ++count;
  }
  return count > 0 ? std::sqrt(sum_e2 / count) : 0.0;
}

// Residual per stop and RMS per value of the direction tag.
void PerStopResiduals(const UnitFit& u, const std::string& direction_tag,
                      ContactDetails* details) {
  std::map<std::string, std::pair<double, int>> by_direction;
  for (size_t k = 0; k < u.units.size(); ++k) {
    details->per_stop.push_back({u.units[k].tags,
                                 static_cast<int>(u.units[k].frames.size()),
                                 u.residuals_mm[k], !u.fit.inlier[k]});
    for (const auto& [key, value] : u.units[k].tags) {
      if (key != direction_tag) continue;
      auto& acc = by_direction[value.text];
      acc.first += u.residuals_mm[k] * u.residuals_mm[k];
      acc.second += 1;
    }
  }
  for (const auto& [value, acc] : by_direction) {
    details->per_direction[value] = {acc.second, std::sqrt(acc.first / acc.second)};
  }
}

// The free-radius fit over the inlier units; warns when its radius is off the
// nominal one by more than 3 sigma (and 10 microns).
RadiusCheck CheckFreeRadius(const std::vector<Rigid3d>& poses,
                            const std::vector<double>& weights,
                            const ContactModelFit& fit, bool has_reference, double r,
                            std::vector<std::string>* warnings) {
  RadiusCheck check;
  check.nominal_mm = r;
  if (!(r > 0.0)) return check;
  try {
    double fitted = 0.0, sigma_r = 0.0;
    if (has_reference) {
      const SphereFit free_fit =
          FitSphereGeometric(SphereCentresInTool(poses), weights,
                             Eigen::Vector4d(fit.tcp.x(), fit.tcp.y(), fit.tcp.z(), r));
      fitted = free_fit.radius_mm;
      sigma_r = std::sqrt(std::max(free_fit.covariance(3, 3), 0.0));
    } else {
      PivotFitOptions free_options;
      free_options.radius_mm = r;
      free_options.fit_radius = true;
      free_options.initial_tip_tool = fit.tcp;
      free_options.initial_pivot_world = fit.pivot;
      const PivotFit free_fit = FitPivot(poses, free_options, weights);
      fitted = free_fit.radius_mm;
      sigma_r = std::sqrt(std::max(free_fit.covariance(6, 6), 0.0));
    }
    check.fitted_mm = fitted;
    check.sigma_mm = sigma_r;
    if (std::abs(fitted - r) > std::max(3.0 * sigma_r, 0.01)) {
      warnings->push_back("contact: the free-radius fit gives " + Fixed(fitted, 4) +
                          " +- " + Fixed(sigma_r, 4) + " mm against the nominal " +
                          Fixed(r, 4) +
                          " mm: check the sphere radius in the object file, the tip "
                          "(worn, dirty) and that it really touches");
    }
  } catch (const InputError& e) {
    check.error = e.what();
  }
  return check;
}

// Step 5: the bootstrap over the stops (directions), or over blocks of
// consecutive frames without stops; warns when its sigma and the covariance
// sigma disagree. None when too few resamples succeed.
std::optional<BootstrapSummary> Bootstrap(const std::vector<Rigid3d>& poses,
                                          const std::vector<double>& weights,
                                          const ContactModelFit& fit,
                                          const Eigen::Vector3d& sigma, bool have_stops,
                                          bool has_reference,
                                          const TcpOptions& options) {
  std::mt19937_64 rng(options.seed * 7919 + 17);
  std::vector<Eigen::Vector3d> estimates;
  std::vector<Rigid3d> sample_poses;
  std::vector<double> sample_weights;
  // Without stops, consecutive frames share their errors (the tool moves
  // slowly): resample blocks of consecutive frames, which stand for the
  // directions the tool passes through.
  const size_t m = poses.size();
  const size_t num_blocks = have_stops ? m : std::min<size_t>(m, kBootstrapBlocks);
  std::uniform_int_distribution<size_t> pick_block(0, num_blocks - 1);
  for (int b = 0; b < options.bootstrap_samples; ++b) {
    sample_poses.clear();
    sample_weights.clear();
    for (size_t k = 0; k < num_blocks; ++k) {
      const size_t block = pick_block(rng);
      for (size_t j = block * m / num_blocks; j < (block + 1) * m / num_blocks; ++j) {
        sample_poses.push_back(poses[j]);
        sample_weights.push_back(weights[j]);
      }
    }
    try {
      const ContactModelFit f =
          FitContactModel(sample_poses, sample_weights, has_reference,
                          options.radius_mm, false, options, &fit);
      if (f.tcp.allFinite()) estimates.push_back(f.tcp);
    } catch (const InputError&) {
      // A resample without enough distinct directions: skipped.
    }
  }
  if (static_cast<int>(estimates.size()) < kMinBootstrapSamples) return std::nullopt;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& e : estimates) mean += e;
  mean /= static_cast<double>(estimates.size());
  Eigen::Vector3d var = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& e : estimates) var += (e - mean).cwiseAbs2();
  BootstrapSummary summary;
  summary.num_samples = static_cast<int>(estimates.size());
  summary.over_stops = have_stops;
  summary.sigma_mm = (var / (estimates.size() - 1.0)).cwiseSqrt();
  summary.ratio_to_covariance = summary.sigma_mm.cwiseQuotient(sigma.cwiseMax(1e-12));
  return summary;
}

// "bootstrap on x, z; covariance on y": which gave each axis its sigma.
std::string SigmaSources(const Eigen::Vector3d& covariance,
                         const Eigen::Vector3d& boot) {
  std::string bootstrap_axes, covariance_axes;
  for (int i = 0; i < 3; ++i) {
    std::string& axes = boot[i] > covariance[i] ? bootstrap_axes : covariance_axes;
    axes += std::string(axes.empty() ? "" : ", ") + "xyz"[i];
  }
  return "bootstrap on " + bootstrap_axes + "; covariance on " + covariance_axes;
}

}  // namespace

TcpMethodSolution SolveContact(const std::vector<ContactFrame>& frames,
                               bool has_reference, const TcpOptions& options) {
  const double r = options.radius_mm;
  const int n = static_cast<int>(frames.size());
  const std::vector<Rigid3d> poses = PosesOf(frames);
  ContactDetails details;
  details.family_alpha = options.family_alpha;
  std::vector<bool> frame_used(n, true);

  // 1. Robust first estimate over all frames.
  const ContactModelFit first =
      FitContactModel(poses, {}, has_reference, r, true, options, nullptr);

  // 2. Robot stops, and the in-stop test.
  std::vector<Unit> units = GroupIntoStops(frames, options.direction_tag);
  const bool have_stops =
      std::any_of(units.begin(), units.end(), [](const Unit& u) { return u.is_stop; });
  details.stop_test = TestWithinStops(units, poses, frames, first.tcp, options,
                                      &frame_used, &details.rejected_frames);
  const double stop_scale_mm = details.stop_test ? details.stop_test->scale_mm : 0.0;

  // 3. One pose per stop.
  units = AverageStops(std::move(units), frames, frame_used);
  const size_t min_units = has_reference ? (r > 0 ? 3 : 1) : (r > 0 ? 8 : 4);
  if (units.size() < min_units) {
    throw InputError("contact: only " + std::to_string(units.size()) +
                     (have_stops ? " stops" : " frames") +
                     " left after the outlier test; need at least " +
                     std::to_string(min_units));
  }

  // 4. The fit over the stops, with the Bonferroni test on their residuals.
  const UnitFit u = FitUnits(std::move(units), have_stops, has_reference, min_units,
                             stop_scale_mm, options);
  const ContactModelFit& fit = u.fit;
  RejectFailedUnits(u, frames, &frame_used, &details.rejected_frames);
  std::vector<Rigid3d> inlier_poses;
  std::vector<double> inlier_weights;
  int used_frames = 0;
  for (size_t k = 0; k < u.units.size(); ++k) {
    if (!fit.inlier[k]) continue;
    inlier_poses.push_back(u.poses[k]);
    inlier_weights.push_back(u.weights[k]);
    used_frames += static_cast<int>(u.units[k].frames.size());
  }

  TcpMethodSolution result;
  result.tcp_mm = fit.tcp;
  result.sigma_mm = SigmaOf(fit.tcp_covariance);
  result.rms_mm = RmsOfUsedFrames(poses, frame_used, fit, r);
  result.num_used_frames = used_frames;
  result.num_rejected_frames = n - used_frames;
  result.contact_radius_mm = r;
  details.rms_stops_mm = fit.rms_mm;
  details.num_stops = have_stops ? static_cast<int>(u.units.size()) : 0;
  if (fit.pivot) {
    result.pivot_world_mm = *fit.pivot;
    result.pivot_sigma_mm = SigmaOf(fit.pivot_covariance);
    result.pivot_covariance = fit.pivot_covariance;
  }
  bool reliable = true;
  result.coverage = CheckCoverage(inlier_poses, inlier_weights, fit, r, options,
                                  "contact", &result.warnings, &reliable);
  details.residual_test.scale_mm = u.test.scale;
  details.residual_test.bound_sigma = u.test.threshold;
  details.residual_test.num_rejected =
      static_cast<int>(u.units.size()) - static_cast<int>(inlier_poses.size());
  if (have_stops) PerStopResiduals(u, options.direction_tag, &details);
  details.radius = CheckFreeRadius(inlier_poses, inlier_weights, fit, has_reference, r,
                                   &result.warnings);

  // 5. Bootstrap over the stops (directions), or frames without tags.
  if (options.bootstrap_samples > 0 && inlier_poses.size() >= min_units + 1) {
    details.bootstrap = Bootstrap(inlier_poses, inlier_weights, fit, *result.sigma_mm,
                                  have_stops, has_reference, options);
  }
  // The headline 1-sigma is the larger per axis of the covariance's and the
  // bootstrap's: the covariance assumes independent residuals, the bootstrap
  // over stops also sees errors the frames of a stop share (and is itself
  // uncertain with few stops), so neither alone is the figure to believe.
  result.covariance_sigma_mm = result.sigma_mm;
  result.sigma_from = "covariance";
  if (details.bootstrap) {
    const Eigen::Vector3d& boot = details.bootstrap->sigma_mm;
    std::string from;
    int from_bootstrap = 0;
    for (int i = 0; i < 3; ++i) {
      if (boot[i] > (*result.sigma_mm)[i]) {
        (*result.sigma_mm)[i] = boot[i];
        ++from_bootstrap;
      }
    }
    result.sigma_from = from_bootstrap == 3 ? "bootstrap"
                        : from_bootstrap == 0
                            ? "covariance"
                            : SigmaSources(*result.covariance_sigma_mm, boot);
  }
  if (inlier_poses.size() < 6) {
    result.warnings.push_back("contact: only " + std::to_string(inlier_poses.size()) +
                              (have_stops ? " stops" : " frames") +
                              " support the fit; probe from more directions");
    reliable = false;
  }
  result.reliable = reliable;
  result.contact = std::move(details);
  return result;
}

TcpMethodSolution SolveContactSphere(const std::vector<ContactFrame>& frames,
                                     const Eigen::Vector3d& sphere_file_mm,
                                     const TcpOptions& options) {
  TcpMethodSolution result = SolveContact(frames, /*has_reference=*/false, options);
  for (std::string& w : result.warnings) {
    if (w.rfind("contact:", 0) == 0) w = "contact_sphere:" + w.substr(8);
  }
  // The fixed point of the fit is the sphere's centre in S.
  result.sphere_mm = sphere_file_mm + *result.pivot_world_mm;
  result.sphere_sigma_mm = result.pivot_sigma_mm;
  result.pivot_world_mm.reset();
  result.pivot_sigma_mm.reset();
  const double sigma = result.sphere_sigma_mm->norm();
  if (sigma > options.sphere_max_sigma_mm) {
    result.warnings.push_back(
        "contact_sphere: the sphere's centre is poorly determined (1-sigma " +
        Fixed(sigma, 4) + " mm): vary the tool's orientation between contacts");
    result.reliable = false;
  }
  return result;
}

}  // namespace retrotrack
