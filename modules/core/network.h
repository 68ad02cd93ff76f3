// Camera network files (spec section 3): intrinsics and T_camera_world of
// every node.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "modules/core/camera.h"
#include "modules/core/rigid.h"

namespace retrotrack {

struct NetworkCamera {
  Camera camera;
  Rigid3d T_camera_world;
  // Optional keys (rms_px, standard deviations, dates...) kept as they were
  // read so that a rewrite loses nothing.
  nlohmann::json extra = nlohmann::json::object();
};

struct Network {
  std::string world;
  std::vector<NetworkCamera> cameras;
  nlohmann::json extra = nlohmann::json::object();

  int FindCamera(const std::string& id) const;  // index or -1
};

Network NetworkFromJson(const nlohmann::json& j, const std::string& source);
nlohmann::json NetworkToJson(const Network& network);

Network ReadNetworkFile(const std::string& path);
void WriteNetworkFile(const std::string& path, const Network& network);

}  // namespace retrotrack
