// Validation of coded object files: the calib objects pass; duplicate codes
// across objects, tiles naming missing targets, unknown families and dots
// out of the family's layout are rejected naming the file and the tile.
#include "modules/codes/codebook.h"

#include <gtest/gtest.h>

#include "modules/codes/sheets.h"
#include "modules/core/errors.h"

namespace retrotrack {
namespace {

ObjectModel Calib(const char* name) {
  return ReadObjectFile(std::string(RETROTRACK_SOURCE_DIR) + "/calib/" + name +
                        ".json");
}

std::string Error(const std::vector<ObjectModel>& objects,
                  const std::vector<std::string>& files) {
  try {
    BuildCodeBook(objects, files);
  } catch (const FormatError& e) {
    return e.what();
  }
  return "";
}

TEST(CodeBook, CalibObjectsPass) {
  const CodeBook book = BuildCodeBook({Calib("cube"), Calib("artefact")});
  EXPECT_EQ(book.tiles.size(), 15u);
  EXPECT_EQ(UnusedDot4Codes(book).size(), 9u);
}

TEST(CodeBook, DuplicateCodeAcrossObjects) {
  ObjectModel other = Calib("artefact");
  other.name = "other";
  other.tiles[2].code = "dot4:3";  // the cube's tiles[3]
  const std::string e = Error({Calib("cube"), other}, {"cube.json", "other.json"});
  EXPECT_NE(e.find("other.json"), std::string::npos) << e;
  EXPECT_NE(e.find("tiles[2]"), std::string::npos) << e;
  EXPECT_NE(e.find("duplicate"), std::string::npos) << e;
}

TEST(CodeBook, MissingTarget) {
  ObjectModel cube = Calib("cube");
  cube.tiles[1].targets[2] = "T9.9";
  const std::string e = Error({cube}, {"cube.json"});
  EXPECT_NE(e.find("cube.json: tiles[1]"), std::string::npos) << e;
  EXPECT_NE(e.find("T9.9"), std::string::npos) << e;
}

TEST(CodeBook, UnknownFamily) {
  ObjectModel cube = Calib("cube");
  cube.tiles[4].code = "qr:4";
  const std::string e = Error({cube}, {"cube.json"});
  EXPECT_NE(e.find("cube.json: tiles[4]"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown code family"), std::string::npos) << e;
  cube.tiles[4].code = "dot4:24";
  EXPECT_NE(Error({cube}, {"cube.json"}).find("outside the family"), std::string::npos);
}

TEST(CodeBook, WrongOrderOrWrongCode) {
  ObjectModel cube = Calib("cube");
  std::swap(cube.tiles[0].targets[0], cube.tiles[0].targets[1]);
  EXPECT_NE(Error({cube}, {"cube.json"}).find("layout"), std::string::npos);
  cube = Calib("cube");
  cube.tiles[0].code = "dot4:20";
  EXPECT_NE(Error({cube}, {"cube.json"}).find("layout"), std::string::npos);
}

TEST(CodeBook, DesignedObjectsValidate) {
  const std::vector<int> codes = {13, 14, 15};
  const ObjectModel designed = DesignDot4Object("plate", codes, 6.0, 50.0);
  const CodeBook book = BuildCodeBook({designed});
  ASSERT_EQ(book.tiles.size(), 3u);
  const std::string svg = TileSheetSvg(designed, book.tiles[0]);
  EXPECT_NE(svg.find("width=\"210.000mm\""), std::string::npos);
  EXPECT_NE(svg.find("dot4:13"), std::string::npos);
  EXPECT_NE(svg.find("100.0 mm"), std::string::npos);
}

}  // namespace
}  // namespace retrotrack
