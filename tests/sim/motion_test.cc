#include "modules/sim/motion.h"

#include <cmath>
#include <set>

#include <gtest/gtest.h>

#include "modules/sim/simulate.h"

namespace retrotrack {
namespace {

int IntTag(const Tags& tags, const std::string& key) {
  for (const auto& [k, v] : tags) {
    if (k == key) return std::stoi(v.text);
  }
  return -1;
}

TEST(TcpMotion, FollowsTheProtocol) {
  const ObjectModel cube = DefaultCube(), tool = DefaultArtefact();
  TcpMotionOptions options;
  options.frames_per_direction = 4;
  const auto frames = MakeTcpMotion(cube, tool, options);
  ASSERT_EQ(frames.size(), 2u * 3u * 8u * 4u);
  const Eigen::Vector3d sphere = cube.FindFeature("sphere")->xyz;
  const Eigen::Vector3d tcp = tool.FindFeature("tcp")->xyz;
  std::map<int, std::set<int>> directions_by_position;
  double last_time = -1;
  for (const SimFrame& f : frames) {
    EXPECT_GT(f.info.time, last_time);
    last_time = f.info.time;
    const int position = IntTag(f.info.tags, "position");
    directions_by_position[position].insert(IntTag(f.info.tags, "direction"));
    EXPECT_GE(IntTag(f.info.tags, "repeat"), 1);
    // The tip touches the sphere: the sphere centre is 3 mm from the TCP in
    // the tool frame, to the few microns of contact variation.
    const Rigid3d T_tool_cube =
        f.T_world_object.at("artefact").Inverse() * f.T_world_object.at("cube");
    const double r = (T_tool_cube * sphere - tcp).norm();
    EXPECT_NEAR(r, 3.0, 0.012);
  }
  ASSERT_EQ(directions_by_position.size(), 2u);
  for (const auto& [position, dirs] : directions_by_position) {
    EXPECT_EQ(dirs.size(), 8u) << "position " << position;
    EXPECT_TRUE(dirs.count(1)) << "direction 1 (top) is always reachable";
  }
}

TEST(TcpMotion, ContactNormalsSweepAConeInTheToolFrame) {
  const ObjectModel cube = DefaultCube(), tool = DefaultArtefact();
  TcpMotionOptions options;
  options.frames_per_direction = 1;
  options.repeats = 1;
  const auto frames = MakeTcpMotion(cube, tool, options);
  const Eigen::Vector3d sphere = cube.FindFeature("sphere")->xyz;
  const Eigen::Vector3d tcp = tool.FindFeature("tcp")->xyz;
  std::vector<Eigen::Vector3d> normals;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const SimFrame& f : frames) {
    const Rigid3d T_tool_cube =
        f.T_world_object.at("artefact").Inverse() * f.T_world_object.at("cube");
    normals.push_back((T_tool_cube * sphere - tcp).normalized());
    mean += normals.back();
  }
  mean.normalize();
  double max_angle = 0;
  for (const auto& n : normals) max_angle = std::max(max_angle, std::acos(n.dot(mean)));
  // If the tool always pointed at the sphere centre every normal would be
  // the same; the protocol tilts the tool by 15 to 40 degrees.
  EXPECT_GT(max_angle * 180 / M_PI, 15.0);
}

TEST(CalibrationMotion, StaysInTheVolume) {
  CalibrationMotionOptions options;
  const auto frames = MakeCalibrationMotion(DefaultCube(), options);
  ASSERT_EQ(frames.size(), 120u);
  for (const SimFrame& f : frames) {
    const Eigen::Vector3d d =
        f.T_world_object.at("cube").translation - options.volume_centre_mm;
    EXPECT_TRUE((d.cwiseAbs().array() <= options.half_extent_mm.array() + 1e-9).all());
    const Eigen::Vector3d up =
        f.T_world_object.at("cube").rotation * Eigen::Vector3d::UnitZ();
    EXPECT_GE(up.z(), std::cos(options.max_tilt_deg * M_PI / 180) - 1e-9);
  }
}

}  // namespace
}  // namespace retrotrack
