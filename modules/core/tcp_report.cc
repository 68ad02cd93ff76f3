#include "modules/core/tcp_report.h"

#include <sstream>

#include "modules/core/json_io.h"

namespace retrotrack {

namespace {

constexpr char kTcpFormat[] = "retrotrack.tcp/1";

nlohmann::json ExtraOrEmpty(const nlohmann::json& extra) {
  return extra.is_object() ? extra : nlohmann::json::object();
}

nlohmann::json MethodsToJson(const std::map<std::string, TcpMethodResult>& methods) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [name, result] : methods) {
    nlohmann::json m = ExtraOrEmpty(result.extra);
    m["tcp"] = Vector3ToJson(result.tcp);
    if (result.sigma) m["sigma"] = Vector3ToJson(*result.sigma);
    j[name] = std::move(m);
  }
  return j;
}

// Standard deviations: three numbers >= 0.
Eigen::Vector3d Sigma(const JsonReader& r, const nlohmann::json& j,
                      const std::string& path) {
  const Eigen::Vector3d sigma = r.Vector3(j, path);
  for (int i = 0; i < 3; ++i) {
    if (sigma[i] < 0) {
      std::ostringstream what;
      what << "a standard deviation must be >= 0, got " << sigma[i];
      r.Fail(JsonPath(path, static_cast<size_t>(i)), what.str());
    }
  }
  return sigma;
}

std::map<std::string, TcpMethodResult> MethodsFromJson(const JsonReader& r,
                                                       const nlohmann::json& j,
                                                       const std::string& path) {
  std::map<std::string, TcpMethodResult> methods;
  for (const auto& [name, value] : r.Object(j, path).items()) {
    const std::string method_path = JsonPath(path, name);
    r.Object(value, method_path);
    TcpMethodResult result;
    result.tcp =
        r.Vector3(r.Member(value, method_path, "tcp"), JsonPath(method_path, "tcp"));
    if (r.Has(value, "sigma")) {
      result.sigma = Sigma(r, value.at("sigma"), JsonPath(method_path, "sigma"));
    }
    // The sphere's centre estimated from the probing (spec section 8), kept
    // with the method's other keys but checked like its tcp.
    if (r.Has(value, "sphere")) {
      r.Vector3(value.at("sphere"), JsonPath(method_path, "sphere"));
    }
    if (r.Has(value, "sphere_sigma")) {
      Sigma(r, value.at("sphere_sigma"), JsonPath(method_path, "sphere_sigma"));
    }
    result.extra = UnknownMembers(value, {"tcp", "sigma"});
    methods.emplace(name, std::move(result));
  }
  return methods;
}

}  // namespace

TcpReport TcpReportFromJson(const nlohmann::json& j, const std::string& source) {
  const JsonReader r(source);
  r.CheckFormat(j, kTcpFormat);
  TcpReport report;
  report.tool = r.String(r.Member(j, "", "tool"), "tool");
  if (r.Has(j, "reference")) {
    report.reference = r.String(j.at("reference"), "reference");
  }
  report.tcp = r.Vector3(r.Member(j, "", "tcp"), "tcp");
  if (r.Has(j, "sigma")) report.sigma = Sigma(r, j.at("sigma"), "sigma");
  report.method = r.String(r.Member(j, "", "method"), "method");
  report.methods = MethodsFromJson(r, r.Member(j, "", "methods"), "methods");
  if (r.Has(j, "groups")) {
    const nlohmann::json& groups = r.Array(j.at("groups"), "groups");
    for (size_t i = 0; i < groups.size(); ++i) {
      const std::string path = JsonPath("groups", i);
      const nlohmann::json& g = r.Object(groups[i], path);
      TcpGroup group;
      group.tags =
          TagsFromJson(r.Member(g, path, "tags"), source, JsonPath(path, "tags"));
      group.methods =
          MethodsFromJson(r, r.Member(g, path, "methods"), JsonPath(path, "methods"));
      group.extra = UnknownMembers(g, {"tags", "methods"});
      report.groups.push_back(std::move(group));
    }
  }
  if (r.Has(j, "pivot")) report.pivot = r.Vector3(j.at("pivot"), "pivot");
  report.extra = UnknownMembers(j, {"format", "tool", "reference", "tcp", "sigma",
                                    "method", "methods", "groups", "pivot"});
  return report;
}

nlohmann::json TcpReportToJson(const TcpReport& report) {
  nlohmann::json j = ExtraOrEmpty(report.extra);
  j["format"] = kTcpFormat;
  j["tool"] = report.tool;
  if (!report.reference.empty()) j["reference"] = report.reference;
  j["tcp"] = Vector3ToJson(report.tcp);
  if (report.sigma) j["sigma"] = Vector3ToJson(*report.sigma);
  j["method"] = report.method;
  j["methods"] = MethodsToJson(report.methods);
  nlohmann::json groups = nlohmann::json::array();
  for (const TcpGroup& group : report.groups) {
    nlohmann::json g = ExtraOrEmpty(group.extra);
    g["tags"] = TagsToJson(group.tags);
    g["methods"] = MethodsToJson(group.methods);
    groups.push_back(std::move(g));
  }
  j["groups"] = std::move(groups);
  if (report.pivot) j["pivot"] = Vector3ToJson(*report.pivot);
  return j;
}

TcpReport ReadTcpReport(const std::string& path) {
  return TcpReportFromJson(ReadJsonFile(path), path);
}

void WriteTcpReport(const std::string& path, const TcpReport& report) {
  WriteJsonFile(path, TcpReportToJson(report));
}

}  // namespace retrotrack
