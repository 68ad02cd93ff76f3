#include "modules/tcp/tcp_calibration.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>

#include <Eigen/Cholesky>

#include "modules/core/check.h"
#include "modules/core/errors.h"
#include "modules/core/suggest.h"
#include "modules/tcp/contact_model.h"
#include "modules/tcp/tcp_methods.h"
#include "modules/tcp/text_format.h"

namespace retrotrack {

namespace {

std::string GroupLabel(const Tags& tags) {
  return tags.empty() ? std::string("all") : TagsToString(tags);
}

// Throws InputError naming the log, the objects and why frames were skipped
// when fewer than options.min_frames are usable.
void CheckEnoughFrames(const ContactFrameSet& data, const TcpOptions& options) {
  if (static_cast<int>(data.frames.size()) >= options.min_frames) return;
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

// The frames by the values of the options.group_by tags, in order of first
// appearance.
std::vector<std::pair<Tags, std::vector<ContactFrame>>> GroupFrames(
    const std::vector<ContactFrame>& frames, const std::vector<std::string>& group_by) {
  std::vector<std::pair<Tags, std::vector<ContactFrame>>> groups;
  std::map<std::string, size_t> group_of;
  for (const ContactFrame& f : frames) {
    Tags key;
    for (const std::string& name : group_by) {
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
  return groups;
}

std::vector<TcpGroupSolution> SolveGroups(const ContactFrameSet& data,
                                          const TcpOptions& options,
                                          const SphereSource& sphere) {
  std::vector<TcpGroupSolution> solutions;
  for (auto& [tags, frames] : GroupFrames(data.frames, options.group_by)) {
    TcpGroupSolution group;
    group.tags = tags;
    group.num_frames = static_cast<int>(frames.size());
    try {
      group.methods = SolveTcpMethods(frames, data.has_reference(), options,
                                      &group.method_errors, sphere);
    } catch (const InputError& e) {
      group.error = e.what();
    }
    solutions.push_back(std::move(group));
  }
  return solutions;
}

// The upper tail of the chi-square distribution with 3 degrees of freedom.
double ChiSquare3Tail(double x) {
  if (!(x > 0.0)) return 1.0;
  return std::erfc(std::sqrt(x / 2.0)) + std::sqrt(2.0 * x / M_PI) * std::exp(-x / 2.0);
}

// The object file's sphere centre against contact_sphere's estimate, and
// which the recommended contact TCP takes.
SphereCheck CheckSphere(const ContactFrameSet& data, const TcpMethodSolution& estimate,
                        const TcpOptions& options) {
  SphereCheck check;
  check.file_mm = data.sphere_centre_reference;
  check.estimate_mm = *estimate.sphere_mm;
  check.covariance = *estimate.pivot_covariance;
  const Eigen::Vector3d d = check.estimate_mm - check.file_mm;
  check.offset_mm = d.norm();
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(check.covariance);
  check.chi2 = ldlt.info() == Eigen::Success && ldlt.isPositive()
                   ? d.dot(ldlt.solve(d))
                   : std::numeric_limits<double>::infinity();
  check.p_value = ChiSquare3Tail(check.chi2);
  check.alpha = options.sphere_alpha;
  check.tolerance_mm = options.sphere_tolerance_mm;
  const bool significant = check.p_value < options.sphere_alpha;
  check.file_consistent =
      !significant || check.offset_mm <= options.sphere_tolerance_mm;
  const Eigen::Vector3d s = SigmaOf(check.covariance);
  char p_text[32];
  std::snprintf(p_text, sizeof(p_text), "%.2g", check.p_value);
  const std::string offset =
      Fixed(check.offset_mm, 4) + " mm from the file's (1-sigma " + Fixed(s.norm(), 4) +
      " mm, chi-square " + Fixed(check.chi2, 1) + " on 3 dof, p " + p_text + ")";
  check.conclusive = s.norm() <= options.sphere_max_sigma_mm;
  if (options.sphere == "estimate") {
    check.used_estimate = true;
    check.decision =
        "the sphere's centre is estimated from the probing, as asked "
        "(--sphere estimate): " +
        offset;
  } else if (!check.conclusive) {
    check.decision = "the probing does not pin the sphere's centre (1-sigma " +
                     Fixed(s.norm(), 4) + " mm > " +
                     Fixed(options.sphere_max_sigma_mm, 3) +
                     "): the TCP uses the object file's centre, untested; vary the "
                     "tool's orientation between contacts (tilts of 20 to 40 deg) to "
                     "check it";
  } else if (check.file_consistent && significant) {
    check.decision = "the probing puts the sphere's centre " + offset +
                     ": significant, but within the tolerance of " +
                     Fixed(options.sphere_tolerance_mm, 3) +
                     " mm (the tracking's systematic errors): the TCP uses the file's "
                     "centre, which is more precise";
  } else if (check.file_consistent) {
    check.decision = "the object file's sphere centre agrees with the probing's, " +
                     offset + ": the TCP uses the file's centre, which is more precise";
  } else {
    check.used_estimate = true;
    check.decision =
        "the object file's sphere centre does not agree with the "
        "probing's estimate, " +
        offset + ": the TCP uses the centre estimated from the probing";
  }
  return check;
}

// Where the tip touched the sphere in each frame, under `method`'s fit.
std::vector<ContactPoint> ContactPointsOf(const std::vector<ContactFrame>& frames,
                                          const TcpMethodSolution& method,
                                          const SphereCheck* sphere, double radius_mm) {
  std::vector<ContactPoint> points;
  std::set<int> rejected;
  if (method.contact) {
    for (const RejectedFrame& r : method.contact->rejected_frames)
      rejected.insert(r.frame);
  }
  const std::vector<ContactFrame> moved =
      sphere != nullptr
          ? MoveSphereCentre(frames, sphere->estimate_mm - sphere->file_mm)
          : frames;
  for (const ContactFrame& f : moved) {
    ContactPoint p;
    p.frame = f.frame;
    p.tags = f.tags;
    const Eigen::Vector3d v = f.sphere_centre_tool - method.tcp_mm;
    if (v.norm() > 0.0) p.direction_tool = v.normalized();
    p.residual_mm = v.norm() - radius_mm;
    p.used = rejected.count(f.frame) == 0;
    points.push_back(p);
  }
  return points;
}

// The error table against the expected TCP: all frames, then each group.
std::vector<TcpErrorRow> ErrorTable(const TcpCalibration& calibration,
                                    const Eigen::Vector3d& expected) {
  std::vector<TcpErrorRow> table;
  const auto add_rows = [&](const Tags& tags, const TcpMethodSolutions& methods) {
    for (const std::string& name : TcpMethodNames()) {
      const auto it = methods.find(name);
      if (it == methods.end()) continue;
      const Eigen::Vector3d e = it->second.tcp_mm - expected;
      table.push_back({GroupLabel(tags), name, e, e.norm()});
    }
  };
  add_rows({}, calibration.methods);
  for (const TcpGroupSolution& g : calibration.groups) add_rows(g.tags, g.methods);
  return table;
}

}  // namespace

void TcpOptions::Check(bool has_reference) const {
  const std::vector<std::string> methods = ApplicableTcpMethods(has_reference);
  CHECK_OPTION("TcpOptions", method,
               std::find(methods.begin(), methods.end(), method) != methods.end());
  CHECK_OPTION("TcpOptions", radius_mm, radius_mm >= 0.0 && std::isfinite(radius_mm));
  CHECK_OPTION("TcpOptions", family_alpha, family_alpha > 0.0 && family_alpha < 1.0);
  CHECK_OPTION("TcpOptions", bootstrap_samples, bootstrap_samples >= 0);
  CHECK_OPTION("TcpOptions", min_frames, min_frames >= 4);
  CHECK_OPTION("TcpOptions", sphere,
               sphere == "auto" || sphere == "file" || sphere == "estimate");
  CHECK_OPTION("TcpOptions", sphere_alpha, sphere_alpha > 0.0 && sphere_alpha < 1.0);
  CHECK_OPTION("TcpOptions", sphere_max_sigma_mm, sphere_max_sigma_mm > 0.0);
  CHECK_OPTION("TcpOptions", sphere_tolerance_mm, sphere_tolerance_mm >= 0.0);
  CHECK_OPTION("TcpOptions", method,
               method != "contact_sphere" || !has_reference || sphere != "file");
  if (this->expected_tcp) {
    for (int k = 0; k < 3; ++k) {
      const double expected_tcp = (*this->expected_tcp)[k];  // for the message
      CHECK_OPTION("TcpOptions", expected_tcp, std::isfinite(expected_tcp));
    }
  }
}

const std::vector<std::string>& TcpMethodNames() {
  static const std::vector<std::string> names = {
      "contact", "contact_sphere", "lsq", "paper1", "paper2", "paper2_z3"};
  return names;
}

std::vector<std::string> ApplicableTcpMethods(bool has_reference) {
  if (has_reference) return TcpMethodNames();
  return {"contact", "lsq", "paper1"};  // the sphere is the unknown fixed point
}

TcpMethodSolutions SolveTcpMethods(const std::vector<ContactFrame>& frames,
                                   bool has_reference, const TcpOptions& options,
                                   TcpMethodErrors* errors,
                                   const SphereSource& sphere) {
  if (static_cast<int>(frames.size()) < options.min_frames) {
    throw InputError("only " + std::to_string(frames.size()) +
                     " usable frames; need at least " +
                     std::to_string(options.min_frames));
  }
  TcpMethodSolutions methods;
  const auto attempt = [&](const std::string& name, auto&& solve) {
    try {
      methods[name] = solve();
    } catch (const InputError& e) {
      if (errors != nullptr) (*errors)[name] = e.what();
    }
  };
  attempt("lsq", [&] { return SolveLsq(frames, has_reference, options); });
  attempt("contact", [&] { return SolveContact(frames, has_reference, options); });
  if (has_reference && sphere.estimate) {
    attempt("contact_sphere", [&] {
      if (!sphere.known_offset) {
        return SolveContactSphere(frames, sphere.file_mm, options);
      }
      // A group: the contact fit about the centre all frames estimated.
      TcpMethodSolution m =
          SolveContact(MoveSphereCentre(frames, *sphere.known_offset), true, options);
      m.sphere_mm = sphere.file_mm + *sphere.known_offset;
      m.sphere_sigma_mm = sphere.known_sigma_mm;
      m.note = "contact about the sphere centre estimated from all frames";
      return m;
    });
  }
  attempt("paper1", [&] { return SolvePaper1(frames, has_reference, options); });
  if (has_reference) {
    attempt("paper2", [&] { return SolvePaper2(frames, options); });
    if (methods.count("paper2")) {
      TcpMethodSolution z3;
      z3.tcp_mm = methods["paper2"].tcp_mm + Eigen::Vector3d(0, 0, options.radius_mm);
      z3.note = "paper2 centre + radius along tool z, as read in the paper";
      methods["paper2_z3"] = z3;
    } else if (errors != nullptr && errors->count("paper2")) {
      (*errors)["paper2_z3"] = (*errors)["paper2"];
    }
  }
  return methods;
}

// A --group-by tag that no frame carries (a slip: "posiiton") groups nothing:
// an OptionError naming it, the tags the frames do carry and the nearest.
void CheckGroupTags(const ContactFrameSet& data,
                    const std::vector<std::string>& group_by) {
  std::set<std::string> present;
  for (const ContactFrame& f : data.frames) {
    for (const auto& tag : f.tags) present.insert(tag.first);
  }
  const std::vector<std::string> known(present.begin(), present.end());
  for (const std::string& name : group_by) {
    if (present.count(name)) continue;
    std::string list;
    for (const std::string& k : known) list += (list.empty() ? "" : ", ") + k;
    throw OptionError("--group-by: no frame of " + data.source + " has the tag '" +
                      name + "' (" +
                      (list.empty() ? "its frames have no tags" : "its tags: " + list) +
                      ")" + DidYouMean(name, known));
  }
}

TcpCalibration CalibrateTcp(const ContactFrameSet& data, const TcpOptions& options) {
  options.Check(data.has_reference());
  CheckEnoughFrames(data, options);
  CheckGroupTags(data, options.group_by);
  TcpCalibration calibration;
  calibration.tool = data.tool;
  calibration.reference = data.reference;
  calibration.method = options.method;
  SphereSource sphere;
  sphere.estimate = data.has_reference() && options.sphere != "file";
  sphere.file_mm = data.sphere_centre_reference;
  calibration.methods = SolveTcpMethods(data.frames, data.has_reference(), options,
                                        &calibration.method_errors, sphere);
  std::vector<std::string> sphere_warnings;
  const auto estimated = calibration.methods.find("contact_sphere");
  if (estimated != calibration.methods.end()) {
    calibration.sphere = CheckSphere(data, estimated->second, options);
    if (calibration.sphere->used_estimate && options.method == "contact") {
      calibration.method = "contact_sphere";
    }
    // A file's centre the probing contradicts is a warning; one it cannot
    // test (the usual probing, tilts too small) is the summary's sphere line
    // and the report's decision, not a warning on every clean run.
    if (!calibration.sphere->file_consistent) {
      sphere_warnings.push_back(calibration.sphere->decision);
    }
    sphere.known_offset = calibration.sphere->estimate_mm - calibration.sphere->file_mm;
    sphere.known_sigma_mm = SigmaOf(calibration.sphere->covariance);
  } else if (sphere.estimate) {
    const auto error = calibration.method_errors.find("contact_sphere");
    sphere_warnings.push_back(
        "the sphere's centre could not be estimated from the probing (" +
        (error != calibration.method_errors.end() ? error->second : "no result") +
        "): the TCP uses the object file's centre untested");
    if (options.method == "contact_sphere" || options.sphere == "estimate") {
      throw InputError(data.source + ": " + sphere_warnings.back());
    }
  }
  const auto recommended = calibration.methods.find(calibration.method);
  if (recommended == calibration.methods.end()) {
    const auto error = calibration.method_errors.find(calibration.method);
    throw InputError(
        data.source + ": " +
        (error != calibration.method_errors.end() ? error->second : "no result"));
  }
  const TcpMethodSolution& best = recommended->second;
  calibration.tcp_mm = best.tcp_mm;
  calibration.sigma_mm = best.sigma_mm;
  calibration.covariance_sigma_mm = best.covariance_sigma_mm;
  calibration.sigma_from = best.sigma_from;
  if (best.pivot_world_mm) {
    calibration.pivot_world_mm = best.pivot_world_mm;
  } else if (!data.has_reference() && calibration.methods.count("lsq")) {
    calibration.pivot_world_mm = calibration.methods["lsq"].pivot_world_mm;
  }
  calibration.reliable = best.reliable.value_or(true);
  calibration.warnings = best.warnings;
  calibration.warnings.insert(calibration.warnings.end(), sphere_warnings.begin(),
                              sphere_warnings.end());
  calibration.radius_mm = options.radius_mm;
  calibration.num_frames_in_log = data.frames_in_log;
  calibration.num_usable_frames = static_cast<int>(data.frames.size());
  calibration.skipped = data.skipped;
  if (data.has_reference()) {
    const bool moved = calibration.method == "contact_sphere";
    calibration.contact_points = ContactPointsOf(
        data.frames, best, moved ? &*calibration.sphere : nullptr, options.radius_mm);
  }
  if (!options.group_by.empty())
    calibration.groups = SolveGroups(data, options, sphere);
  if (options.expected_tcp) {
    calibration.expected_tcp_mm = *options.expected_tcp;
    calibration.errors = ErrorTable(calibration, *options.expected_tcp);
  }
  return calibration;
}

}  // namespace retrotrack
