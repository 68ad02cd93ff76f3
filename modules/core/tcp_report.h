// TCP reports (spec section 8): the file's model as it is read and written.
// Beyond the TCP and its sigma, a method's keys and the report's diagnostics
// are kept as the file's JSON (`extra`), since the file is the contract;
// modules/tcp fills them from its typed results in one place, ToTcpReport
// (modules/tcp/tcp_report_json.h).
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "modules/core/dataset.h"

namespace retrotrack {

struct TcpMethodResult {
  Eigen::Vector3d tcp = Eigen::Vector3d::Zero();
  std::optional<Eigen::Vector3d> sigma;
  // Any further keys of the method (rms, used, rejected, radius, pivot,
  // diagnostics...) as they go into the file.
  nlohmann::json extra = nlohmann::json::object();
};

struct TcpGroup {
  Tags tags;
  std::map<std::string, TcpMethodResult> methods;
  nlohmann::json extra = nlohmann::json::object();
};

struct TcpReport {
  std::string tool;
  std::string reference;  // empty without --reference
  Eigen::Vector3d tcp = Eigen::Vector3d::Zero();
  std::optional<Eigen::Vector3d> sigma;
  std::string method;
  std::map<std::string, TcpMethodResult> methods;
  std::vector<TcpGroup> groups;
  std::optional<Eigen::Vector3d> pivot;  // fixed point in world, no reference
  nlohmann::json extra = nlohmann::json::object();  // diagnostics, warnings...
};

TcpReport TcpReportFromJson(const nlohmann::json& j, const std::string& source);
nlohmann::json TcpReportToJson(const TcpReport& report);
TcpReport ReadTcpReport(const std::string& path);
void WriteTcpReport(const std::string& path, const TcpReport& report);

}  // namespace retrotrack
