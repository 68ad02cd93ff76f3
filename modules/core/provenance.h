// How an output was made (spec section 1, "provenance"): the retrotrack
// version, the command line, every input file the readers opened (with its
// size and SHA-256) and the time. WriteJsonFile adds it to every JSON
// document with a "format"; notes (the noise a what-if added) go with it.
#pragma once

#include <memory>
#include <string>

#include <nlohmann/json.hpp>

namespace retrotrack {

// Called once by main(): the version and the command line.
void SetProgram(const std::string& version, int argc, char** argv);

// A file a reader opened. Thread-safe; a path is listed once. With its text
// (a JSON reader has it whole), hashed now; else hashed when an output is
// written.
void RecordInput(const std::string& path);
void RecordInput(const std::string& path, const std::string& text);
// With its size and hash, from a reader that went through it.
void RecordInput(const std::string& path, long long bytes, const std::string& sha256);

// A fact about how the outputs were made that a reader must not miss (e.g.
// "noise": the tracking noise `tcp --noise` added to the log), kept in the
// provenance of every JSON output written after it.
void AddProvenanceNote(const std::string& key, const nlohmann::json& value);

// {"version", "command": [...], "inputs": [{"path", "bytes", "sha256"}],
//  "time": "2026-12-15T06:00:00Z", and the notes}.
nlohmann::json ProvenanceJson();

// SHA-256 through OpenSSL, fed in pieces.
class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;
  void Update(const void* data, size_t size);
  std::string Hex();  // 64 lowercase hex digits; once, at the end

 private:
  struct Context;
  std::unique_ptr<Context> context_;
};

// SHA-256 of bytes, as 64 lowercase hex digits; of a file, IoError naming it.
std::string Sha256Hex(const std::string& bytes);
std::string Sha256OfFile(const std::string& path);

// The time now, ISO 8601 in UTC to the second: "2026-12-15T06:00:00Z".
std::string UtcNow();

}  // namespace retrotrack
