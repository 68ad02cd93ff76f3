#include "apps/command.h"

#include <unistd.h>

#include <cstdarg>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "modules/core/check.h"
#include "modules/core/errors.h"
#include "modules/core/interrupt.h"
#include "modules/core/output_file.h"
#include "modules/core/suggest.h"

namespace retrotrack {

namespace {

// The length of the UTF-8 character at text[i], or 0 when the bytes there
// are not one (a stray continuation byte, a truncated or overlong sequence).
size_t Utf8Length(const std::string& text, size_t i) {
  const auto byte = [&](size_t k) { return static_cast<unsigned char>(text[k]); };
  const unsigned char lead = byte(i);
  size_t length = 0;
  if (lead >= 0xC2 && lead <= 0xDF) {
    length = 2;
  } else if (lead >= 0xE0 && lead <= 0xEF) {
    length = 3;
  } else if (lead >= 0xF0 && lead <= 0xF4) {
    length = 4;
  } else {
    return 0;
  }
  if (i + length > text.size()) return 0;
  for (size_t k = 1; k < length; ++k) {
    if ((byte(i + k) & 0xC0) != 0x80) return 0;
  }
  if (lead == 0xE0 && byte(i + 1) < 0xA0) return 0;  // overlong
  if (lead == 0xF0 && byte(i + 1) < 0x90) return 0;  // overlong
  if (lead == 0xF4 && byte(i + 1) > 0x8F) return 0;  // beyond U+10FFFF
  return length;
}

// "; kept a.partial.csv, b.partial.json (what was written up to here)", or
// nothing: said after any error, so that a user knows what is on disk.
std::string KeptNote() {
  const std::vector<std::string> kept = KeptPartialFiles();
  if (kept.empty()) return std::string();
  std::string list;
  for (const std::string& path : kept) list += (list.empty() ? "" : ", ") + path;
  return "; kept " + list + " (what was written up to here)";
}

}  // namespace

std::string OneLine(const std::string& text) {
  std::string line;
  line.reserve(text.size());
  for (size_t i = 0; i < text.size();) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c >= 0x20 && c < 0x7F) {
      line += text[i++];
      continue;
    }
    const size_t length = c >= 0x80 ? Utf8Length(text, i) : 0;
    if (length > 0) {
      line.append(text, i, length);
      i += length;
      continue;
    }
    if (c == '\n') {
      line += "\\n";
    } else if (c == '\r') {
      line += "\\r";
    } else if (c == '\t') {
      line += "\\t";
    } else {
      char escaped[8];
      std::snprintf(escaped, sizeof(escaped), "\\x%02X", c);
      line += escaped;
    }
    ++i;
  }
  return line;
}

void SetHelpFooter(CLI::App& app, const std::vector<std::string>& examples) {
  std::string footer = "\nExamples:\n";
  for (const std::string& e : examples) footer += "  " + e + "\n";
  footer +=
      "\nExit codes: 0 done; 1 failed, with one line on stderr naming the file, "
      "frame,\n"
      "camera or key (what could be done is still written); 2 usage error; 130\n"
      "interrupted by SIGINT or SIGTERM (partial outputs kept as NAME.partial.EXT).\n"
      "Formats: docs/FORMATS.md.";
  app.footer(footer);
}

CLI::Option* AddQuietFlag(CLI::App& app, bool* quiet) {
  return app.add_flag("--quiet", *quiet,
                      "no progress on stderr and no summary on stdout (warnings and "
                      "errors still on stderr)");
}

namespace {

bool g_quiet = false;

}  // namespace

void Summary(const char* format, ...) {
  if (g_quiet) return;
  va_list args;
  va_start(args, format);
  std::vprintf(format, args);
  va_end(args);
}

bool Quiet() { return g_quiet; }

namespace {

// "; did you mean '--threads'?" for an argument CLI11 did not expect that is
// near one of the command's flags.
std::string FlagSuggestion(const CLI::App& app,
                           const std::vector<std::string>& extras) {
  std::vector<std::string> flags;
  for (const CLI::Option* o : app.get_options()) {
    for (const std::string& name : o->get_lnames()) flags.push_back("--" + name);
  }
  for (const std::string& arg : extras) {
    if (arg.rfind("--", 0) != 0) continue;
    const std::string word = arg.substr(0, arg.find('='));
    const std::string suggestion = DidYouMean(word, flags);
    if (!suggestion.empty()) return suggestion;
  }
  return "";
}

}  // namespace

void WarnMissingImages(const std::string& command, long long count,
                       const std::vector<std::string>& listed) {
  if (count <= 0) return;
  std::string line = command + ": " + std::to_string(count) +
                     (count == 1 ? " image" : " images") + " missing (skipped): ";
  for (size_t i = 0; i < listed.size(); ++i) line += (i > 0 ? ", " : "") + listed[i];
  const long long more = count - static_cast<long long>(listed.size());
  if (more > 0) line += " and " + std::to_string(more) + " more";
  std::cerr << OneLine(line) << "\n";
}

void CreateFolder(const std::string& folder) {
  if (folder.empty()) return;
  std::error_code error;
  std::filesystem::create_directories(folder, error);
  if (error) throw IoError(folder + ": cannot create: " + error.message());
}

void CreateParent(const std::string& path) {
  CreateFolder(std::filesystem::path(path).parent_path().string());
}

int RunCommand(CLI::App& app, int argc, char** argv, const std::function<int()>& body) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    const std::string hint = dynamic_cast<const CLI::ExtrasError*>(&e) != nullptr
                                 ? FlagSuggestion(app, app.remaining())
                                 : "";
    std::cerr << app.get_name() << ": " << OneLine(e.what()) << hint << "\n"
              << "usage: " << app.get_name() << " --help\n";
    return kExitUsage;
  }
  const CLI::Option* quiet = app.get_option_no_throw("--quiet");
  g_quiet = quiet != nullptr && quiet->count() > 0;
  InstallInterruptHandler();
  try {
    return body();
  } catch (const InterruptedError& e) {
    std::cerr << app.get_name() << ": "
              << OneLine(e.what() + (": stopped" + KeptNote()))
              << "; no output was completed after the signal\n";
    return kExitInterrupted;
  } catch (const UsageError& e) {
    std::cerr << app.get_name() << ": " << OneLine(e.what()) << "\n";
    return kExitUsage;
  } catch (const OptionError& e) {
    std::cerr << app.get_name() << ": " << OneLine(e.what()) << "\n";
    return kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << app.get_name() << ": " << OneLine(e.what() + KeptNote()) << "\n";
    return kExitFailure;
  }
}

ProgressPrinter::ProgressPrinter(std::string name, bool quiet)
    : name_(std::move(name)), quiet_(quiet), terminal_(isatty(fileno(stderr)) != 0) {}

void ProgressPrinter::Update(int done, int total, double elapsed_s) {
  if (quiet_) return;
  const bool last = done >= total;
  // A terminal gets one line redrawn twice a second; a log file (CI, nohup)
  // a plain line every few seconds, and the last one.
  const double interval_s = terminal_ ? 0.5 : kLogIntervalS;
  if (!last && last_print_s_ >= 0 && elapsed_s - last_print_s_ < interval_s) return;
  if (!last && !terminal_ && last_print_s_ < 0 && elapsed_s < kLogIntervalS) return;
  if (last && printed_last_) return;
  last_print_s_ = elapsed_s;
  printed_last_ = last;
  const double rate = elapsed_s > 0 ? done / elapsed_s : 0;
  const double left = rate > 0 ? (total - done) / rate : 0;
  if (terminal_) {
    std::fprintf(stderr, "\r%s: %d/%d frames, %.1f frames/s, %.0f s left   ",
                 name_.c_str(), done, total, rate, left);
    if (last) std::fprintf(stderr, "\n");
  } else if (last) {
    std::fprintf(stderr, "%s: %d/%d frames, %.1f frames/s, done in %.0f s\n",
                 name_.c_str(), done, total, rate, elapsed_s);
  } else {
    std::fprintf(stderr, "%s: %d/%d frames, %.1f frames/s, %.0f s left\n",
                 name_.c_str(), done, total, rate, left);
  }
  std::fflush(stderr);
}

}  // namespace retrotrack
