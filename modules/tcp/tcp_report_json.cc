#include "modules/tcp/tcp_report_json.h"

#include "modules/core/json_io.h"
#include "modules/tcp/text_format.h"

namespace retrotrack {

namespace {

using nlohmann::json;

const char* TestName(RejectedFrame::Test test) {
  switch (test) {
    case RejectedFrame::Test::kStop:
      return "stop";
    case RejectedFrame::Test::kStopResidual:
      return "stop residual";
    case RejectedFrame::Test::kResidual:
      return "residual";
  }
  return "";
}

json RejectedFrameJson(const RejectedFrame& r) {
  if (r.test == RejectedFrame::Test::kStop) {
    return {{"frame", r.frame},
            {"test", TestName(r.test)},
            {"deviation_mm", r.value_mm},
            {"reason", "its contact point deviates " + Fixed(r.value_mm, 3) +
                           " mm from the median of its stop (bound " +
                           Fixed(r.bound_mm, 3) + " mm)"}};
  }
  const bool stop = r.test == RejectedFrame::Test::kStopResidual;
  return {{"frame", r.frame},
          {"test", TestName(r.test)},
          {"residual_mm", r.value_mm},
          {"reason", std::string(stop ? "its stop's" : "its") + " contact residual " +
                         Fixed(r.value_mm, 3) + " mm exceeds " + Fixed(r.bound_mm, 3) +
                         " mm"}};
}

json CoverageJson(const CoverageDiagnostics& c) {
  return {{"cone_half_angle_deg", c.cone_half_angle_deg},
          {"cone_rms_angle_deg", c.cone_rms_angle_deg},
          {"cone_axis", Vector3ToJson(c.cone_axis)},
          {"coverage_frame", c.in_tool_frame ? "tool" : "sphere"},
          {"condition_number", c.condition_number}};
}

json RadiusCheckJson(const RadiusCheck& r) {
  if (!(r.nominal_mm > 0.0)) {
    return {{"nominal_mm", 0.0}, {"note", "a tip in a divot has no radius to fit"}};
  }
  if (!r.fitted_mm) return {{"nominal_mm", r.nominal_mm}, {"error", r.error}};
  return {{"nominal_mm", r.nominal_mm},
          {"fitted_mm", *r.fitted_mm},
          {"sigma_mm", r.sigma_mm}};
}

// The contact method's diagnostics beyond the coverage.
void AddContactDiagnostics(const ContactDetails& d, json* diagnostics) {
  json& j = *diagnostics;
  j["stop_test"] = nullptr;
  if (d.stop_test) {
    j["stop_test"] = {{"frames", d.stop_test->num_frames},
                      {"scale_mm", d.stop_test->scale_mm},
                      {"bound_mm", d.stop_test->bound_mm},
                      {"rejected", d.stop_test->num_rejected}};
  }
  j["residual_test"] = {{"scale_mm", d.residual_test.scale_mm},
                        {"bound_sigma", d.residual_test.bound_sigma},
                        {"rejected", d.residual_test.num_rejected}};
  if (d.num_stops > 0) {
    json stops = json::array();
    for (const StopResidual& s : d.per_stop) {
      stops.push_back({{"tags", TagsToJson(s.tags)},
                       {"frames", s.num_frames},
                       {"residual_mm", s.residual_mm},
                       {"rejected", s.rejected}});
    }
    json directions = json::object();
    for (const auto& [value, r] : d.per_direction) {
      directions[value] = {{"stops", r.num_stops}, {"rms_mm", r.rms_mm}};
    }
    j["per_stop"] = stops;
    j["per_direction"] = directions;
  }
  j["radius"] = RadiusCheckJson(d.radius);
  if (d.bootstrap) {
    j["bootstrap"] = {
        {"samples", d.bootstrap->num_samples},
        {"over", d.bootstrap->over_stops ? "stops" : "blocks of consecutive frames"},
        {"sigma", Vector3ToJson(d.bootstrap->sigma_mm)},
        {"ratio_to_covariance", Vector3ToJson(d.bootstrap->ratio_to_covariance)}};
  }
}

void AddContactKeys(const ContactDetails& d, json* extra) {
  json& j = *extra;
  j["rms_stops_mm"] = d.rms_stops_mm;
  j["stops"] = d.num_stops;
  j["outlier_test"] =
      "Bonferroni: a frame is rejected when its contact point deviates from its stop's "
      "median, or its stop's contact residual is off, by more than the (1 - alpha/n) "
      "chi-square quantile (3 dof and 1 dof) times a MAD-based robust sigma; alpha = " +
      Fixed(d.family_alpha, 3);
  json rejected = json::array();
  for (const RejectedFrame& r : d.rejected_frames)
    rejected.push_back(RejectedFrameJson(r));
  j["rejected_frames"] = rejected;
}

TcpMethodResult MethodResult(const TcpMethodSolution& m) {
  TcpMethodResult result;
  result.tcp = m.tcp_mm;
  result.sigma = m.sigma_mm;
  json& j = result.extra;
  if (m.num_used_frames) j["used"] = *m.num_used_frames;
  if (m.num_rejected_frames) j["rejected"] = *m.num_rejected_frames;
  // "rms" is spec section 8's name; "rms_mm" the same under the name every
  // other length RMS has (docs/FORMATS.md, "Key names").
  if (m.rms_mm) {
    j["rms"] = *m.rms_mm;
    j["rms_mm"] = *m.rms_mm;
  }
  if (m.covariance_sigma_mm) {
    j["sigma_from"] = m.sigma_from;
    j["covariance_sigma"] = Vector3ToJson(*m.covariance_sigma_mm);
  }
  if (m.contact_radius_mm) j["radius_mm"] = *m.contact_radius_mm;
  if (m.pivot_world_mm) j["pivot"] = Vector3ToJson(*m.pivot_world_mm);
  if (m.pivot_sigma_mm) j["pivot_sigma"] = Vector3ToJson(*m.pivot_sigma_mm);
  if (m.rms_per_axis_mm) j["rms_per_axis_mm"] = *m.rms_per_axis_mm;
  if (m.sphere_mm) j["sphere"] = Vector3ToJson(*m.sphere_mm);
  if (m.sphere_sigma_mm) j["sphere_sigma"] = Vector3ToJson(*m.sphere_sigma_mm);
  if (m.coverage) {
    json diagnostics = CoverageJson(*m.coverage);
    if (m.contact) AddContactDiagnostics(*m.contact, &diagnostics);
    j["diagnostics"] = diagnostics;
  }
  if (m.reliable) j["reliable"] = *m.reliable;
  if (!m.warnings.empty()) j["warnings"] = m.warnings;
  if (m.contact) AddContactKeys(*m.contact, &j);
  if (m.paper1) {
    j["scatter_mm"] = m.paper1->scatter_mm;
    j["origin_sphere_centre"] = Vector3ToJson(m.paper1->origin_sphere_centre);
    j["origin_sphere_radius_mm"] = m.paper1->origin_sphere_radius_mm;
  }
  if (m.paper2) {
    j["fitted_radius_mm"] = m.paper2->fitted_radius_mm;
    j["nominal_radius_mm"] = m.paper2->nominal_radius_mm;
    j["condition_number"] = m.paper2->condition_number;
  }
  if (!m.note.empty()) j["note"] = m.note;
  return result;
}

std::map<std::string, TcpMethodResult> MethodResults(
    const TcpMethodSolutions& methods) {
  std::map<std::string, TcpMethodResult> results;
  for (const auto& [name, m] : methods) results[name] = MethodResult(m);
  return results;
}

json ErrorsJson(const TcpMethodErrors& errors) {
  json j = json::object();
  for (const auto& [name, message] : errors) j[name] = message;
  return j;
}

TcpGroup GroupResult(const TcpGroupSolution& g) {
  TcpGroup group;
  group.tags = g.tags;
  group.methods = MethodResults(g.methods);
  group.extra["frames"] = g.num_frames;
  if (g.error) group.extra["error"] = *g.error;
  if (!g.method_errors.empty())
    group.extra["method_errors"] = ErrorsJson(g.method_errors);
  return group;
}

}  // namespace

TcpReport ToTcpReport(const TcpCalibration& c) {
  TcpReport report;
  report.tool = c.tool;
  report.reference = c.reference;
  report.method = c.method;
  report.methods = MethodResults(c.methods);
  for (const TcpGroupSolution& g : c.groups) report.groups.push_back(GroupResult(g));
  // The recommended method's TCP and sigma, and the fixed point.
  report.tcp = c.tcp_mm;
  report.sigma = c.sigma_mm;
  const auto best = c.methods.find(c.method);
  if (best != c.methods.end() && best->second.covariance_sigma_mm) {
    report.extra["sigma_from"] = best->second.sigma_from;
  }
  report.pivot = c.pivot_world_mm;
  json& extra = report.extra;
  extra["radius_mm"] = c.radius_mm;
  extra["frames"] = {{"in_log", c.num_frames_in_log},
                     {"usable", c.num_usable_frames},
                     {"skipped", static_cast<int>(c.skipped.size())}};
  if (!c.skipped.empty()) {
    json skipped = json::array();
    for (const SkippedFrame& s : c.skipped) {
      skipped.push_back({{"frame", s.frame}, {"reason", s.reason}});
    }
    extra["skipped_frames"] = skipped;
  }
  if (!c.method_errors.empty()) extra["method_errors"] = ErrorsJson(c.method_errors);
  if (c.expected_tcp_mm) {
    extra["expected"] = Vector3ToJson(*c.expected_tcp_mm);
    json table = json::array();
    for (const TcpErrorRow& row : c.errors) {
      table.push_back({{"group", row.group},
                       {"method", row.method},
                       {"error", Vector3ToJson(row.error_mm)},
                       {"norm_mm", row.norm_mm}});
    }
    extra["errors"] = table;
  }
  if (c.sphere) {
    const SphereCheck& s = *c.sphere;
    extra["sphere_check"] = {{"file", Vector3ToJson(s.file_mm)},
                             {"estimate", Vector3ToJson(s.estimate_mm)},
                             {"offset_mm", s.offset_mm},
                             {"chi2", s.chi2},
                             {"p", s.p_value},
                             {"alpha", s.alpha},
                             {"tolerance_mm", s.tolerance_mm},
                             {"file_consistent", s.file_consistent},
                             {"conclusive", s.conclusive},
                             {"used_estimate", s.used_estimate},
                             {"decision", s.decision}};
  }
  extra["reliable"] = c.reliable;
  extra["warnings"] = c.warnings;
  return report;
}

}  // namespace retrotrack
