// retrotrack targets --object FILE... --out DIR
//   One SVG sheet per tile (1:1, A4) of every object, for printing and
//   building the objects.
// retrotrack targets --new N --name NAME --out DIR [--object FILE...]
//   Designs N dot4 tiles with codes no given object uses: DIR/NAME.json (the
//   tiles laid flat in a row; move each tile's four targets to where it is
//   mounted) and their sheets.
#include "apps/targets_command.h"

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "apps/command.h"
#include "modules/codes/codebook.h"
#include "modules/codes/dot4.h"
#include "modules/codes/sheets.h"
#include "modules/core/errors.h"
#include "modules/core/output_file.h"

namespace retrotrack {

namespace {

int WriteSheets(const std::vector<ObjectModel>& objects, const CodeBook& book,
                const std::string& out_dir) {
  int written = 0;
  for (const CodedTile& tile : book.tiles) {
    const ObjectModel& object = objects[tile.object];
    const std::string path = out_dir + "/" + TileSheetFileName(object, tile);
    WriteFileAtomically(path, TileSheetSvg(object, tile));
    Summary("%s\n", path.c_str());
    ++written;
  }
  return written;
}

}  // namespace

int RunTargets(int argc, char** argv) {
  CLI::App app("Printable SVG sheets of coded tiles (1:1), and new dot4 tile designs",
               "retrotrack targets");
  std::vector<std::string> object_files;
  std::string out_dir;
  int new_tiles = 0;
  std::string name = "object";
  double dot_diameter_mm = 6.0;
  double pitch_mm = 50.0;
  app.add_option(
      "--object", object_files,
      "object file(s): sheets of their tiles; with --new, codes already in use");
  app.add_option("--out", out_dir, "output folder")->required();
  auto* design = app.add_option("--new", new_tiles,
                                "design this many new dot4 tiles with unused codes");
  app.add_option("--name", name, "--new: name of the new object")
      ->capture_default_str()
      ->needs(design);
  app.add_option("--dot-diameter", dot_diameter_mm, "--new: dot diameter, mm")
      ->capture_default_str()
      ->needs(design);
  app.add_option("--pitch", pitch_mm, "--new: spacing of the tiles in the template, mm")
      ->capture_default_str()
      ->needs(design);
  bool quiet = false;
  AddQuietFlag(app, &quiet);

  SetHelpFooter(app, {"retrotrack targets --object calib/cube.json --out sheets",
                      "retrotrack targets --new 3 --name mytool --object "
                      "calib/cube.json --out mytool"});

  return RunCommand(app, argc, argv, [&]() {
    if (object_files.empty() && new_tiles <= 0) {
      throw UsageError("give --object FILE (sheets) or --new N (new tiles)");
    }
    if (new_tiles < 0) throw UsageError("--new: expected a positive number of tiles");
    if (!(dot_diameter_mm > 0) || !(pitch_mm >= kDot4TileSizeMm)) {
      throw UsageError("--dot-diameter must be positive and --pitch at least 40 mm");
    }
    std::vector<ObjectModel> objects;
    for (const std::string& file : object_files)
      objects.push_back(ReadObjectFile(file));
    const CodeBook book = BuildCodeBook(objects, object_files);
    CreateFolder(out_dir);
    if (new_tiles == 0) {
      const int n = WriteSheets(objects, book, out_dir);
      Summary("wrote %d sheets to %s (print at 100 %%; check the 100 mm bar)\n", n,
              out_dir.c_str());
      return kExitOk;
    }
    const std::vector<int> unused = UnusedDot4Codes(book);
    if (static_cast<int>(unused.size()) < new_tiles) {
      throw InputError("--new " + std::to_string(new_tiles) + ": only " +
                       std::to_string(unused.size()) +
                       " dot4 codes are unused by the given objects");
    }
    const std::vector<int> codes(unused.begin(), unused.begin() + new_tiles);
    const ObjectModel designed =
        DesignDot4Object(name, codes, dot_diameter_mm, pitch_mm);
    const std::string object_path = out_dir + "/" + name + ".json";
    WriteObjectFile(object_path, designed);
    const CodeBook designed_book = BuildCodeBook({designed}, {object_path});
    WriteSheets({designed}, designed_book, out_dir);
    std::string code_list;
    for (int c : codes) code_list += " dot4:" + std::to_string(c);
    Summary("wrote %s with %d tiles (codes%s); %zu dot4 codes left unused\n",
            object_path.c_str(), new_tiles, code_list.c_str(),
            unused.size() - codes.size());
    return kExitOk;
  });
}

}  // namespace retrotrack
