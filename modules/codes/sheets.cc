#include "modules/codes/sheets.h"

#include <cstdio>
#include <sstream>

#include "modules/codes/apriltag_tile.h"
#include "modules/codes/dot4.h"

namespace retrotrack {

namespace {

constexpr double kPageWidthMm = 210.0;
constexpr double kPageHeightMm = 297.0;

std::string Num(double x) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3f", x);
  return buf;
}

std::string Escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '&')
      out += "&amp;";
    else if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else if (c == '"')
      out += "&quot;";
    else
      out += c;
  }
  return out;
}

void Text(std::ostringstream& svg, double x, double y, double size,
          const std::string& text, const char* anchor = "start") {
  svg << "<text x=\"" << Num(x) << "\" y=\"" << Num(y) << "\" font-size=\"" << Num(size)
      << "\" font-family=\"sans-serif\" text-anchor=\"" << anchor << "\">"
      << Escape(text) << "</text>\n";
}

void CheckBar(std::ostringstream& svg, double x0, double y) {
  svg << "<g stroke=\"black\" stroke-width=\"0.2\">\n";
  svg << "<line x1=\"" << Num(x0) << "\" y1=\"" << Num(y) << "\" x2=\"" << Num(x0 + 100)
      << "\" y2=\"" << Num(y) << "\"/>\n";
  for (int k = 0; k <= 100; k += 5) {
    const double h = k % 10 == 0 ? 4.0 : 2.0;
    svg << "<line x1=\"" << Num(x0 + k) << "\" y1=\"" << Num(y) << "\" x2=\""
        << Num(x0 + k) << "\" y2=\"" << Num(y - h) << "\"/>\n";
  }
  svg << "</g>\n";
  for (int k = 0; k <= 100; k += 10)
    Text(svg, x0 + k, y + 4, 2.5, std::to_string(k), "middle");
  Text(svg, x0 + 50, y + 9, 3.0,
       "check bar: 100.0 mm between the end marks; print at 100 % (no fit to page)",
       "middle");
}

}  // namespace

std::string TileSheetFileName(const ObjectModel& object, const CodedTile& tile) {
  return object.name + "_" + CodeFamilyName(tile.family) + "_" +
         std::to_string(tile.id) + ".svg";
}

std::string TileSheetSvg(const ObjectModel& object, const CodedTile& tile) {
  std::ostringstream svg;
  svg << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << Num(kPageWidthMm)
      << "mm\" height=\"" << Num(kPageHeightMm) << "mm\" viewBox=\"0 0 "
      << Num(kPageWidthMm) << " " << Num(kPageHeightMm) << "\">\n";
  const double cx = kPageWidthMm / 2, cy = 120.0;
  const std::string code =
      std::string(CodeFamilyName(tile.family)) + ":" + std::to_string(tile.id);
  // Dot centres on the page (mm, y down) and the plate's half size.
  std::vector<Eigen::Vector2d> dots;
  double half_plate = kDot4TileSizeMm / 2;
  if (tile.family == CodeFamily::kDot4) {
    for (const Eigen::Vector2d& d : Dot4Dictionary()[tile.id].dots_mm) {
      dots.emplace_back(cx + d.x(), cy - d.y());  // tile y up, page y down
    }
  } else {
    // Tag border length L from the object's dot square: side = s * L.
    double side = 0;
    for (int k = 0; k < 4; ++k) {
      side += (object.targets[tile.targets[k]].xyz -
               object.targets[tile.targets[(k + 1) % 4]].xyz)
                  .norm() /
              4;
    }
    const double s = AprilTileDotScale(tile.family);
    const double half_border = side / s / 2;
    int n = 0, w = 0;
    const std::vector<uint8_t> cells = AprilTagCells(tile.family, tile.id, &n, &w);
    const double cell = 2 * half_border / w;
    svg << "<g fill=\"black\" stroke=\"none\">\n";
    for (int r = 0; r < n; ++r) {
      for (int c = 0; c < n; ++c) {
        if (cells[r * n + c] != 0) continue;
        const double x = -half_border * n / w + c * cell,
                     y = -half_border * n / w + r * cell;
        svg << "<rect x=\"" << Num(cx + x) << "\" y=\"" << Num(cy + y) << "\" width=\""
            << Num(cell + 0.01) << "\" height=\"" << Num(cell + 0.01) << "\"/>\n";
      }
    }
    svg << "</g>\n";
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector2d t = AprilTileDotTag(tile.family, k) * half_border;
      dots.emplace_back(cx + t.x(), cy + t.y());  // tag y down as printed
    }
    half_plate = s * half_border + tile.dot_diameter_mm;
  }
  // Plate outline (cut line).
  svg << "<rect x=\"" << Num(cx - half_plate) << "\" y=\"" << Num(cy - half_plate)
      << "\" width=\"" << Num(2 * half_plate) << "\" height=\"" << Num(2 * half_plate)
      << "\" fill=\"none\" stroke=\"gray\" stroke-width=\"0.2\" "
         "stroke-dasharray=\"2,1\"/>\n";
  for (size_t k = 0; k < dots.size(); ++k) {
    const Target& target = object.targets[tile.targets[k]];
    const double r = target.diameter_mm / 2;
    svg << "<circle cx=\"" << Num(dots[k].x()) << "\" cy=\"" << Num(dots[k].y())
        << "\" r=\"" << Num(r)
        << "\" fill=\"#c8c8c8\" stroke=\"black\" stroke-width=\"0.15\"/>\n";
    svg << "<path d=\"M" << Num(dots[k].x() - r) << " " << Num(dots[k].y()) << " h"
        << Num(2 * r) << " M" << Num(dots[k].x()) << " " << Num(dots[k].y() - r) << " v"
        << Num(2 * r) << "\" stroke=\"black\" stroke-width=\"0.1\"/>\n";
    Text(svg, dots[k].x() + r + 0.8, dots[k].y() - r, 2.2,
         std::to_string(k + 1) + " " + target.name);
  }
  // Tile frame axes (seen from the reflective side), below the plate.
  const double ax = cx - half_plate, ay = cy + half_plate + 12;
  svg << "<path d=\"M" << Num(ax) << " " << Num(ay) << " h10 M" << Num(ax) << " "
      << Num(ay) << " v-10\" stroke=\"black\" stroke-width=\"0.3\" fill=\"none\"/>\n";
  Text(svg, ax + 11, ay + 1, 3, tile.family == CodeFamily::kDot4 ? "x" : "tag x");
  Text(svg, ax - 1, ay - 11, 3, tile.family == CodeFamily::kDot4 ? "y" : "tag -y");
  Text(svg, cx, 25, 7, code, "middle");
  Text(svg, cx, 34, 3.5,
       "object " + object.name + ", tile " + std::to_string(tile.tile) + ", targets " +
           object.targets[tile.targets[0]].name + " .. " +
           object.targets[tile.targets[3]].name,
       "middle");
  std::ostringstream info;
  info << "dot diameter " << Num(tile.dot_diameter_mm)
       << " mm (retro-reflective film), dots "
       << "numbered in the tile's order";
  Text(svg, cx, 40, 3.0, info.str(), "middle");
  if (tile.family != CodeFamily::kDot4) {
    Text(svg, cx, 45, 3.0,
         "black cells printed on retro-reflective film; dots outside the tag",
         "middle");
  }
  Text(svg, cx, 50, 3.0, "seen from the reflective side; cut on the dashed line",
       "middle");
  CheckBar(svg, cx - 50, 250);
  svg << "</svg>\n";
  return svg.str();
}

std::vector<int> UnusedDot4Codes(const CodeBook& book) {
  std::vector<int> unused;
  for (size_t id = 0; id < book.dot4.size(); ++id) {
    if (book.dot4[id] < 0) unused.push_back(static_cast<int>(id));
  }
  return unused;
}

ObjectModel DesignDot4Object(const std::string& name, const std::vector<int>& codes,
                             double dot_diameter_mm, double pitch_mm,
                             const std::string& prefix) {
  ObjectModel object;
  object.name = name;
  for (size_t i = 0; i < codes.size(); ++i) {
    Tile tile;
    tile.code = "dot4:" + std::to_string(codes[i]);
    const Dot4Code& code = Dot4Dictionary().at(codes[i]);
    for (int k = 0; k < 4; ++k) {
      Target t;
      t.name = prefix + std::to_string(i + 1) + "." + std::to_string(k + 1);
      t.xyz =
          Eigen::Vector3d(i * pitch_mm + code.dots_mm[k].x(), code.dots_mm[k].y(), 0.0);
      t.diameter_mm = dot_diameter_mm;
      t.shape = TargetShape::kDisc;
      t.normal = Eigen::Vector3d::UnitZ();
      tile.targets.push_back(t.name);
      object.targets.push_back(t);
    }
    object.tiles.push_back(tile);
  }
  return object;
}

}  // namespace retrotrack
