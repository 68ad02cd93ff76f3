// Printable tiles and new tile designs.
//
// A sheet is an SVG page (A4, 1:1: user units are millimetres) with one tile:
// the plate outline to cut, each dot as a circle with a centre cross and its
// target name, the tag's black cells for AprilTag tiles, the code, the dot
// diameter, the tile frame's axes as seen from the reflective side, and a
// 100 mm check bar to verify the print scale.
#pragma once

#include <string>
#include <vector>

#include "modules/codes/codebook.h"
#include "modules/core/object.h"

namespace retrotrack {

// The sheet of `tile` of `object` (validated by BuildCodeBook).
std::string TileSheetSvg(const ObjectModel& object, const CodedTile& tile);

// File name for a tile's sheet: "<object>_<family>_<id>.svg".
std::string TileSheetFileName(const ObjectModel& object, const CodedTile& tile);

// dot4 ids no tile of the code book uses, ascending.
std::vector<int> UnusedDot4Codes(const CodeBook& book);

// An object made of dot4 tiles with the given codes, laid flat in the
// object's x-y plane (normal +z) in a row at `pitch_mm`: tile i's frame is
// the object frame shifted by (i * pitch_mm, 0, 0). Targets are named
// "<prefix><i+1>.<k+1>" in canonical order. Users move each tile's four
// targets to where the tile is mounted (same rigid motion for the four).
ObjectModel DesignDot4Object(const std::string& name, const std::vector<int>& codes,
                             double dot_diameter_mm, double pitch_mm,
                             const std::string& prefix = "T");

}  // namespace retrotrack
