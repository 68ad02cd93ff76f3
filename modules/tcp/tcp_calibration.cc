#include "modules/tcp/tcp_calibration.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "modules/core/check.h"
#include "modules/core/errors.h"
#include "modules/tcp/tcp_methods.h"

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
                                          const TcpOptions& options) {
  std::vector<TcpGroupSolution> solutions;
  for (auto& [tags, frames] : GroupFrames(data.frames, options.group_by)) {
    TcpGroupSolution group;
    group.tags = tags;
    group.num_frames = static_cast<int>(frames.size());
    try {
      group.methods =
          SolveTcpMethods(frames, data.has_reference(), options, &group.method_errors);
    } catch (const InputError& e) {
      group.error = e.what();
    }
    solutions.push_back(std::move(group));
  }
  return solutions;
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
  if (this->expected_tcp) {
    for (int k = 0; k < 3; ++k) {
      const double expected_tcp = (*this->expected_tcp)[k];  // for the message
      CHECK_OPTION("TcpOptions", expected_tcp, std::isfinite(expected_tcp));
    }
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

TcpMethodSolutions SolveTcpMethods(const std::vector<ContactFrame>& frames,
                                   bool has_reference, const TcpOptions& options,
                                   TcpMethodErrors* errors) {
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

TcpCalibration CalibrateTcp(const ContactFrameSet& data, const TcpOptions& options) {
  options.Check(data.has_reference());
  CheckEnoughFrames(data, options);
  TcpCalibration calibration;
  calibration.tool = data.tool;
  calibration.reference = data.reference;
  calibration.method = options.method;
  calibration.methods = SolveTcpMethods(data.frames, data.has_reference(), options,
                                        &calibration.method_errors);
  const auto recommended = calibration.methods.find(options.method);
  if (recommended == calibration.methods.end()) {
    const auto error = calibration.method_errors.find(options.method);
    throw InputError(
        data.source + ": " +
        (error != calibration.method_errors.end() ? error->second : "no result"));
  }
  const TcpMethodSolution& best = recommended->second;
  calibration.tcp_mm = best.tcp_mm;
  calibration.sigma_mm = best.sigma_mm;
  if (best.pivot_world_mm) {
    calibration.pivot_world_mm = best.pivot_world_mm;
  } else if (!data.has_reference() && calibration.methods.count("lsq")) {
    calibration.pivot_world_mm = calibration.methods["lsq"].pivot_world_mm;
  }
  calibration.reliable = best.reliable.value_or(true);
  calibration.warnings = best.warnings;
  calibration.radius_mm = options.radius_mm;
  calibration.num_frames_in_log = data.frames_in_log;
  calibration.num_usable_frames = static_cast<int>(data.frames.size());
  calibration.skipped = data.skipped;
  if (!options.group_by.empty()) calibration.groups = SolveGroups(data, options);
  if (options.expected_tcp) {
    calibration.expected_tcp_mm = *options.expected_tcp;
    calibration.errors = ErrorTable(calibration, *options.expected_tcp);
  }
  return calibration;
}

}  // namespace retrotrack
