// Code families and the code book of a set of loaded objects.
//
// A tile's `code` is "family:id" (spec section 2). The families:
//   dot4:N            N in 0..23: four 6 mm dots on a 40 mm plate (dot4.h);
//                     the tile lists its 4 targets in the canonical dot order.
//   apriltag36h11:N   N in 0..586: a tag36h11 AprilTag of retro-reflective
//                     film with four dots outside it (apriltag_tile.h); the
//                     tile lists its 4 targets in libapriltag's corner order.
//   apriltag41h12:N   N in 0..2114: the same with a tagStandard41h12 tag.
// Every object file that is used for naming goes through BuildCodeBook, which
// rejects (FormatError naming the file and the tile) an unknown family, an id
// outside the family, a tile with the wrong number of targets or naming a
// missing target, dots that are not where the family puts them (a dot4 tile
// whose targets do not form its code in canonical order, an AprilTag tile
// whose dots are not a square), and a code used twice across all objects.
#pragma once

#include <string>
#include <vector>

#include "modules/core/object.h"

namespace retrotrack {

enum class CodeFamily { kDot4, kApriltag36h11, kApriltag41h12 };

// "dot4", "apriltag36h11", "apriltag41h12".
const char* CodeFamilyName(CodeFamily family);
// Parses a family name; false for an unknown one.
bool ParseCodeFamily(const std::string& name, CodeFamily* family);
// Number of ids of a family (24, 587, 2115).
int CodeFamilySize(CodeFamily family);

// One tile of a loaded object, resolved.
struct CodedTile {
  CodeFamily family = CodeFamily::kDot4;
  int id = 0;
  int object = 0;              // index into the objects given to BuildCodeBook
  int tile = 0;                // index into that object's tiles
  std::vector<int> targets;    // target indices, in the family's order
  double dot_diameter_mm = 0;  // mean diameter of the tile's targets
};

struct CodeBook {
  std::vector<CodedTile> tiles;
  // tiles index by dot4 id, or -1 (size 24).
  std::vector<int> dot4;
  bool has_apriltag36h11 = false;
  bool has_apriltag41h12 = false;

  // Index into tiles of a code, or -1.
  int Find(CodeFamily family, int id) const;
};

// Validates the codes of `objects` (see the header comment) and builds the
// code book. `sources[i]` names objects[i] in messages (its file); it may be
// empty, then the object's name is used.
CodeBook BuildCodeBook(const std::vector<ObjectModel>& objects,
                       const std::vector<std::string>& sources = {});

}  // namespace retrotrack
