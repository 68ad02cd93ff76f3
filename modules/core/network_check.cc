#include "modules/core/network_check.h"

#include <set>

#include "modules/core/json_io.h"

namespace retrotrack {

namespace {

constexpr char kCheckFormat[] = "retrotrack.check/1";

bool Bool(const JsonReader& r, const nlohmann::json& j, const std::string& path) {
  if (!j.is_boolean())
    r.Fail(path, "expected true or false, got " + std::string(j.type_name()));
  return j.get<bool>();
}

// A non-negative number (a distance, an angle, an RMS).
double NonNegative(const JsonReader& r, const nlohmann::json& j,
                   const std::string& path) {
  const double v = r.Number(j, path);
  if (v < 0) r.Fail(path, "expected a number >= 0, got " + std::to_string(v));
  return v;
}

}  // namespace

int NetworkCheck::FindCamera(const std::string& id) const {
  for (size_t i = 0; i < cameras.size(); ++i) {
    if (cameras[i].id == id) return static_cast<int>(i);
  }
  return -1;
}

NetworkCheck NetworkCheckFromJson(const nlohmann::json& j, const std::string& source) {
  const JsonReader r(source);
  r.CheckFormat(j, kCheckFormat);
  NetworkCheck check;
  check.reference = r.String(r.Member(j, "", "reference"), "reference");
  const nlohmann::json& cameras = r.Array(r.Member(j, "", "cameras"), "cameras");
  std::set<std::string> ids;
  for (size_t i = 0; i < cameras.size(); ++i) {
    const std::string path = JsonPath("cameras", i);
    const nlohmann::json& c = r.Object(cameras[i], path);
    NetworkCheckCamera camera;
    camera.id = r.Name(r.Member(c, path, "id"), JsonPath(path, "id"));
    if (!ids.insert(camera.id).second) {
      r.Fail(JsonPath(path, "id"), "camera '" + camera.id + "' appears twice");
    }
    camera.moved = Bool(r, r.Member(c, path, "moved"), JsonPath(path, "moved"));
    camera.dt_mm = NonNegative(r, r.Member(c, path, "dt_mm"), JsonPath(path, "dt_mm"));
    camera.dr_deg =
        NonNegative(r, r.Member(c, path, "dr_deg"), JsonPath(path, "dr_deg"));
    camera.rms_px_before = NonNegative(r, r.Member(c, path, "rms_px_before"),
                                       JsonPath(path, "rms_px_before"));
    camera.rms_px_after = NonNegative(r, r.Member(c, path, "rms_px_after"),
                                      JsonPath(path, "rms_px_after"));
    camera.extra = UnknownMembers(
        c, {"id", "moved", "dt_mm", "dr_deg", "rms_px_before", "rms_px_after"});
    check.cameras.push_back(std::move(camera));
  }
  check.extra = UnknownMembers(j, {"format", "reference", "cameras"});
  return check;
}

nlohmann::json NetworkCheckToJson(const NetworkCheck& check) {
  nlohmann::json j = check.extra.is_object() ? check.extra : nlohmann::json::object();
  j["format"] = kCheckFormat;
  j["reference"] = check.reference;
  nlohmann::json cameras = nlohmann::json::array();
  for (const NetworkCheckCamera& camera : check.cameras) {
    nlohmann::json c =
        camera.extra.is_object() ? camera.extra : nlohmann::json::object();
    c["id"] = camera.id;
    c["moved"] = camera.moved;
    c["dt_mm"] = camera.dt_mm;
    c["dr_deg"] = camera.dr_deg;
    c["rms_px_before"] = camera.rms_px_before;
    c["rms_px_after"] = camera.rms_px_after;
    cameras.push_back(std::move(c));
  }
  j["cameras"] = std::move(cameras);
  return j;
}

NetworkCheck ReadNetworkCheck(const std::string& path) {
  return NetworkCheckFromJson(ReadJsonFile(path), path);
}

void WriteNetworkCheck(const std::string& path, const NetworkCheck& check) {
  WriteJsonFile(path, NetworkCheckToJson(check));
}

}  // namespace retrotrack
