#include "modules/core/network.h"

#include <cstdint>
#include <sstream>
#include <unordered_map>

#include "modules/core/json_io.h"
#include "modules/core/limits.h"

namespace retrotrack {

namespace {

constexpr char kNetworkFormat[] = "retrotrack.network/1";

double FocalLength(const JsonReader& r, const nlohmann::json& j,
                   const std::string& path, const char* key) {
  const double f = r.Number(r.Member(j, path, key), JsonPath(path, key));
  if (!(f > 0)) {
    std::ostringstream what;
    what << "focal length must be positive, got " << f;
    r.Fail(JsonPath(path, key), what.str());
  }
  return f;
}

NetworkCamera CameraFromJson(const JsonReader& r, const nlohmann::json& j,
                             const std::string& path) {
  r.Object(j, path);
  NetworkCamera nc;
  Camera& camera = nc.camera;
  camera.id = r.Name(r.Member(j, path, "id"), JsonPath(path, "id"));

  const std::string size_path = JsonPath(path, "image_size");
  const nlohmann::json& size = r.Member(j, path, "image_size");
  if (!size.is_array() || size.size() != 2) {
    r.Fail(size_path,
           "expected 2 positive integers [width, height], got " + JsonExcerpt(size));
  }
  int wh[2];
  for (size_t i = 0; i < 2; ++i) {
    const long long v = r.Integer(size[i], JsonPath(size_path, i));
    if (v <= 0) {
      r.Fail(JsonPath(size_path, i),
             "expected a positive integer, got " + JsonExcerpt(size[i]));
    }
    if (v > kMaxImageSide) {
      r.Fail(JsonPath(size_path, i), std::to_string(v) + " pixels, more than the " +
                                         std::to_string(kMaxImageSide) +
                                         " an image side may have");
    }
    wh[i] = static_cast<int>(v);
  }
  if (static_cast<std::int64_t>(wh[0]) * wh[1] > kMaxImagePixels) {
    r.Fail(size_path, std::to_string(wh[0]) + " x " + std::to_string(wh[1]) +
                          " pixels, more than the " + std::to_string(kMaxImagePixels) +
                          " (2^27) an image may have");
  }
  camera.width = wh[0];
  camera.height = wh[1];

  const std::string model =
      r.String(r.Member(j, path, "model"), JsonPath(path, "model"));
  if (model != "opencv") {
    r.Fail(JsonPath(path, "model"),
           "unknown camera model \"" + Excerpt(model) + "\" (expected \"opencv\")");
  }
  camera.fx = FocalLength(r, j, path, "fx");
  camera.fy = FocalLength(r, j, path, "fy");
  camera.cx = r.Number(r.Member(j, path, "cx"), JsonPath(path, "cx"));
  camera.cy = r.Number(r.Member(j, path, "cy"), JsonPath(path, "cy"));
  const std::string dist_path = JsonPath(path, "distortion");
  const nlohmann::json& dist = r.Member(j, path, "distortion");
  if (!dist.is_array() || !IsDistortionCount(static_cast<int>(dist.size()))) {
    r.Fail(dist_path,
           "expected 5, 8, 12 or 14 numbers in OpenCV's order [k1, k2, p1, p2, k3, "
           "k4, k5, k6, s1, s2, s3, s4, tauX, tauY], got " +
               JsonExcerpt(dist));
  }
  camera.num_distortion = static_cast<int>(dist.size());
  for (size_t i = 0; i < dist.size(); ++i) {
    camera.distortion[i] = r.Number(dist[i], JsonPath(dist_path, i));
  }
  nc.T_camera_world = r.Transform(r.Member(j, path, "T_camera_world"),
                                  JsonPath(path, "T_camera_world"));
  nc.extra = UnknownMembers(j, {"id", "image_size", "model", "fx", "fy", "cx", "cy",
                                "distortion", "T_camera_world"});
  return nc;
}

}  // namespace

int Network::FindCamera(const std::string& id) const {
  for (size_t i = 0; i < cameras.size(); ++i) {
    if (cameras[i].camera.id == id) return static_cast<int>(i);
  }
  return -1;
}

Network NetworkFromJson(const nlohmann::json& j, const std::string& source) {
  const JsonReader r(source);
  r.CheckFormat(j, kNetworkFormat);
  Network network;
  if (r.Has(j, "world")) network.world = r.String(j.at("world"), "world");
  const nlohmann::json& cameras = r.Array(r.Member(j, "", "cameras"), "cameras");
  if (cameras.empty()) r.Fail("cameras", "expected at least one camera");
  if (cameras.size() > static_cast<size_t>(kMaxCameras)) {
    r.Fail("cameras", std::to_string(cameras.size()) + " cameras, more than the " +
                          std::to_string(kMaxCameras) + " a network may have");
  }
  std::unordered_map<std::string, size_t> index;
  for (size_t i = 0; i < cameras.size(); ++i) {
    const std::string path = JsonPath("cameras", i);
    NetworkCamera camera = CameraFromJson(r, cameras[i], path);
    const auto [it, inserted] = index.emplace(camera.camera.id, i);
    if (!inserted) {
      r.Fail(JsonPath(path, "id"), "duplicate camera id \"" + camera.camera.id +
                                       "\" (also cameras[" +
                                       std::to_string(it->second) + "])");
    }
    network.cameras.push_back(std::move(camera));
  }
  network.extra = UnknownMembers(j, {"format", "world", "cameras"});
  return network;
}

nlohmann::json NetworkToJson(const Network& network) {
  nlohmann::json cameras = nlohmann::json::array();
  for (const NetworkCamera& nc : network.cameras) {
    const Camera& c = nc.camera;
    nlohmann::json j = nc.extra.is_object() ? nc.extra : nlohmann::json::object();
    j["id"] = c.id;
    j["image_size"] = {c.width, c.height};
    j["model"] = "opencv";
    j["fx"] = c.fx;
    j["fy"] = c.fy;
    j["cx"] = c.cx;
    j["cy"] = c.cy;
    j["distortion"] = std::vector<double>(c.distortion.begin(),
                                          c.distortion.begin() + c.num_distortion);
    j["T_camera_world"] = TransformToJson(nc.T_camera_world);
    cameras.push_back(std::move(j));
  }
  nlohmann::json j =
      network.extra.is_object() ? network.extra : nlohmann::json::object();
  j["format"] = kNetworkFormat;
  j["world"] = network.world;
  j["cameras"] = std::move(cameras);
  return j;
}

Network ReadNetworkFile(const std::string& path) {
  return NetworkFromJson(ReadJsonFile(path), path);
}

void WriteNetworkFile(const std::string& path, const Network& network) {
  WriteJsonFile(path, NetworkToJson(network));
}

}  // namespace retrotrack
