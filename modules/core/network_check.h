// Network check files (spec section 10): what a recalibration found against
// an earlier network, per camera how far it moved and whether the project
// calls that a move. The file's model as it is read and written; the check
// itself is made by modules/bundle (recalibrate.h).
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace retrotrack {

struct NetworkCheckCamera {
  std::string id;
  bool moved = false;
  double dt_mm = 0;          // camera centre, both networks in the earlier one's world
  double dr_deg = 0;         // rotation angle between the two orientations
  double rms_px_before = 0;  // this dataset through the earlier network
  double rms_px_after = 0;   // through the new one
  // Optional keys (sigmas, limits, ...) as they go into the file.
  nlohmann::json extra = nlohmann::json::object();
};

struct NetworkCheck {
  std::string reference;  // the earlier network's path, as given
  std::vector<NetworkCheckCamera> cameras;
  nlohmann::json extra = nlohmann::json::object();

  int FindCamera(const std::string& id) const;  // index or -1
};

NetworkCheck NetworkCheckFromJson(const nlohmann::json& j, const std::string& source);
nlohmann::json NetworkCheckToJson(const NetworkCheck& check);
NetworkCheck ReadNetworkCheck(const std::string& path);
void WriteNetworkCheck(const std::string& path, const NetworkCheck& check);

}  // namespace retrotrack
