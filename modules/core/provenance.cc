#include "modules/core/provenance.h"

#include <openssl/evp.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <memory>
#include <mutex>
#include <vector>

#include "modules/core/errors.h"

namespace retrotrack {

namespace {

struct Input {
  std::string path;
  long long bytes = -1;  // -1: not hashed yet
  std::string sha256;
};

struct Registry {
  std::mutex mutex;
  std::string version = "unknown";
  std::vector<std::string> command;
  std::vector<Input> inputs;
  nlohmann::json notes = nlohmann::json::object();
};

Registry& TheRegistry() {
  static Registry registry;
  return registry;
}

Input* FindOrAdd(Registry& r, const std::string& path) {
  for (Input& input : r.inputs) {
    if (input.path == path) return &input;
  }
  r.inputs.push_back(Input{path, -1, ""});
  return &r.inputs.back();
}

}  // namespace

struct Sha256::Context {
  EVP_MD_CTX* md;
};

Sha256::Sha256() : context_(new Context{EVP_MD_CTX_new()}) {
  if (!context_->md || EVP_DigestInit_ex(context_->md, EVP_sha256(), nullptr) != 1) {
    EVP_MD_CTX_free(context_->md);
    throw IoError("SHA-256: cannot initialise OpenSSL's digest");
  }
}

Sha256::~Sha256() { EVP_MD_CTX_free(context_->md); }

void Sha256::Update(const void* data, size_t size) {
  EVP_DigestUpdate(context_->md, data, size);
}

std::string Sha256::Hex() {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int size = 0;
  EVP_DigestFinal_ex(context_->md, digest, &size);
  static const char kHex[] = "0123456789abcdef";
  std::string hex;
  for (unsigned int i = 0; i < size; ++i) {
    hex += kHex[digest[i] >> 4];
    hex += kHex[digest[i] & 15];
  }
  return hex;
}

std::string UtcNow() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char text[32];
  std::strftime(text, sizeof(text), "%Y-%m-%dT%H:%M:%SZ", &utc);
  return text;
}

void SetProgram(const std::string& version, int argc, char** argv) {
  Registry& r = TheRegistry();
  std::lock_guard<std::mutex> lock(r.mutex);
  r.version = version;
  r.command.assign(argv, argv + argc);
  if (!r.command.empty()) r.command[0] = "retrotrack";
}

void RecordInput(const std::string& path) {
  Registry& r = TheRegistry();
  std::lock_guard<std::mutex> lock(r.mutex);
  FindOrAdd(r, path);
}

void RecordInput(const std::string& path, const std::string& text) {
  RecordInput(path, static_cast<long long>(text.size()), Sha256Hex(text));
}

void RecordInput(const std::string& path, long long bytes, const std::string& sha256) {
  Registry& r = TheRegistry();
  std::lock_guard<std::mutex> lock(r.mutex);
  Input* input = FindOrAdd(r, path);
  input->bytes = bytes;
  input->sha256 = sha256;
}

void AddProvenanceNote(const std::string& key, const nlohmann::json& value) {
  Registry& r = TheRegistry();
  std::lock_guard<std::mutex> lock(r.mutex);
  r.notes[key] = value;
}

nlohmann::json ProvenanceJson() {
  Registry& r = TheRegistry();
  std::lock_guard<std::mutex> lock(r.mutex);
  nlohmann::json inputs = nlohmann::json::array();
  for (Input& input : r.inputs) {
    if (input.bytes < 0) {
      std::error_code error;
      const auto size = std::filesystem::file_size(input.path, error);
      if (!error) {
        try {
          input.sha256 = Sha256OfFile(input.path);
          input.bytes = static_cast<long long>(size);
        } catch (const IoError&) {
          // Gone or unreadable since it was read: listed without a hash.
        }
      }
    }
    nlohmann::json j = {{"path", input.path}};
    if (input.bytes >= 0) {
      j["bytes"] = input.bytes;
      j["sha256"] = input.sha256;
    }
    inputs.push_back(j);
  }
  nlohmann::json p = {{"version", r.version},
                      {"command", r.command},
                      {"inputs", inputs},
                      {"time", UtcNow()}};
  for (const auto& [key, value] : r.notes.items()) p[key] = value;
  return p;
}

std::string Sha256Hex(const std::string& bytes) {
  Sha256 sha;
  sha.Update(bytes.data(), bytes.size());
  return sha.Hex();
}

std::string Sha256OfFile(const std::string& path) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(std::fopen(path.c_str(), "rb"),
                                                       &std::fclose);
  if (!file) throw IoError(path + ": cannot open: " + std::strerror(errno));
  Sha256 sha;
  std::vector<char> chunk(1 << 16);
  size_t n = 0;
  while ((n = std::fread(chunk.data(), 1, chunk.size(), file.get())) > 0) {
    sha.Update(chunk.data(), n);
  }
  if (std::ferror(file.get()))
    throw IoError(path + ": cannot read: " + std::strerror(errno));
  return sha.Hex();
}

}  // namespace retrotrack
