// What a file is, from its content: for the message when a file of one kind
// is given where another was expected ("poses.csv: not valid JSON: this is a
// pose log (CSV), not a JSON file"), instead of a parser's complaint about
// its first bytes.
#pragma once

#include <string>
#include <string_view>

namespace retrotrack {

// The kind of a file from its first bytes (a few kB are enough): "a PNG
// image", "a TIFF image", "a detections log (CSV)", "a pose log (CSV)", "a
// TUM trajectory", "a network file (JSON)" and the other retrotrack JSON
// formats when their "format" is among those bytes, "a JSON file" otherwise
// for what starts like JSON; "" when none of these.
std::string FileKindOfText(std::string_view head);

// The same of a file's first kFileKindBytes bytes; "" when it cannot be read.
constexpr size_t kFileKindBytes = 64 * 1024;
std::string FileKindOfFile(const std::string& path);

// The kind a retrotrack JSON format string names: "retrotrack.network/1" is
// "a network file (JSON)"; "" for a format retrotrack does not know.
std::string FileKindOfFormat(std::string_view format);

constexpr char kDetectionsLogKind[] = "a detections log (CSV)";
constexpr char kPoseLogKind[] = "a pose log (CSV)";

// The kind a CSV header names (its column names, comma-separated): "a
// detections log (CSV)", "a pose log (CSV)", "a rejected-blobs log (CSV)";
// "" when none of them.
std::string FileKindOfCsvHeader(std::string_view header);

}  // namespace retrotrack
