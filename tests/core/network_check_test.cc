// The network check file (spec section 10): the spec's example read and
// written back unchanged, and each malformed case named by file and key.
#include "modules/core/network_check.h"

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "modules/core/errors.h"
#include "modules/core/json_io.h"

namespace retrotrack {
namespace {

using nlohmann::json;

// The spec's example, with an extra key per camera and at the top.
json SpecExample() {
  return json::parse(R"({
    "format": "retrotrack.check/1",
    "reference": "network_2026-12-01.json",
    "cameras": [
      {"id": "node1", "moved": false, "dt_mm": 0.004, "dr_deg": 0.0003,
       "rms_px_before": 0.031, "rms_px_after": 0.030, "sigma_dt_mm": 0.002},
      {"id": "node3", "moved": true, "dt_mm": 1.512, "dr_deg": 0.0201,
       "rms_px_before": 2.84, "rms_px_after": 0.029}
    ],
    "k_sigma": 5
  })");
}

std::string Write(const std::string& name, const json& j) {
  const std::string path = ::testing::TempDir() + "/network_check_" + name;
  std::ofstream(path) << j.dump(2);
  return path;
}

// The FormatError's message for j.
std::string ErrorOf(const json& j) {
  try {
    NetworkCheckFromJson(j, "check.json");
  } catch (const FormatError& e) {
    return e.what();
  }
  return "";
}

TEST(NetworkCheckFile, TheSpecExampleReadsAndWritesBackUnchanged) {
  const std::string path = Write("spec.json", SpecExample());
  const NetworkCheck check = ReadNetworkCheck(path);
  EXPECT_EQ(check.reference, "network_2026-12-01.json");
  ASSERT_EQ(check.cameras.size(), 2u);
  EXPECT_EQ(check.cameras[1].id, "node3");
  EXPECT_TRUE(check.cameras[1].moved);
  EXPECT_FALSE(check.cameras[0].moved);
  EXPECT_DOUBLE_EQ(check.cameras[1].dt_mm, 1.512);
  EXPECT_DOUBLE_EQ(check.cameras[1].dr_deg, 0.0201);
  EXPECT_DOUBLE_EQ(check.cameras[1].rms_px_before, 2.84);
  EXPECT_DOUBLE_EQ(check.cameras[0].rms_px_after, 0.030);
  EXPECT_DOUBLE_EQ(check.cameras[0].extra["sigma_dt_mm"].get<double>(), 0.002);
  EXPECT_EQ(check.FindCamera("node3"), 1);
  EXPECT_EQ(check.FindCamera("node2"), -1);
  const std::string copy = Write("copy.json", json());
  WriteNetworkCheck(copy, check);
  nlohmann::json written = ReadJsonFile(copy);
  EXPECT_TRUE(written.contains("provenance"));
  written.erase("provenance");
  EXPECT_EQ(written, SpecExample());
}

TEST(NetworkCheckFile, MalformedFilesAreNamedByKey) {
  json j = SpecExample();
  j["format"] = "retrotrack.check/2";
  EXPECT_NE(ErrorOf(j).find("check.json: format"), std::string::npos) << ErrorOf(j);
  j = SpecExample();
  j.erase("reference");
  EXPECT_NE(ErrorOf(j).find("reference"), std::string::npos) << ErrorOf(j);
  j = SpecExample();
  j["cameras"][1]["moved"] = "yes";
  EXPECT_NE(ErrorOf(j).find("cameras[1].moved"), std::string::npos) << ErrorOf(j);
  j = SpecExample();
  j["cameras"][0]["dt_mm"] = -0.1;
  EXPECT_NE(ErrorOf(j).find("cameras[0].dt_mm"), std::string::npos) << ErrorOf(j);
  j = SpecExample();
  j["cameras"][0].erase("rms_px_after");
  EXPECT_NE(ErrorOf(j).find("cameras[0].rms_px_after"), std::string::npos)
      << ErrorOf(j);
  j = SpecExample();
  j["cameras"][1]["id"] = "node1";
  EXPECT_NE(ErrorOf(j).find("cameras[1].id"), std::string::npos) << ErrorOf(j);
  j = SpecExample();
  j["cameras"] = json::object();
  EXPECT_NE(ErrorOf(j).find("cameras"), std::string::npos) << ErrorOf(j);
  EXPECT_THROW(ReadNetworkCheck(::testing::TempDir() + "/no_such_check.json"), IoError);
}

}  // namespace
}  // namespace retrotrack
