// Shared plumbing of the subcommands: parsing with CLI11 and mapping errors
// to the exit codes of the spec (0 ok, 1 failure explained in one line on
// stderr, 2 usage).
#pragma once

#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace retrotrack {

// A command line that does not parse or names impossible options (exit 2).
// Only commands throw it; libraries throw OptionError (modules/core/errors.h, by
// CHECK_OPTION).
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;
// SIGINT or SIGTERM: stopped cleanly, partial files kept (128 + SIGINT, as
// shells report it).
constexpr int kExitInterrupted = 130;

// Parses argv with `app` and runs `body`; catches everything the libraries
// throw and prints "retrotrack <command>: <message>" on stderr, the message
// as OneLine, naming the partial files kept (modules/core/output_file.h).
// Installs the SIGINT and SIGTERM handler first (modules/core/interrupt.h).
int RunCommand(CLI::App& app, int argc, char** argv, const std::function<int()>& body);

// The end of every command's --help: its examples (whole command lines),
// then the exit codes (spec section 9).
void SetHelpFooter(CLI::App& app, const std::vector<std::string>& examples);

// --quiet, the same in every command: no progress on stderr and no summary
// on stdout; warnings and errors still go to stderr.
CLI::Option* AddQuietFlag(CLI::App& app, bool* quiet);

// A command's summary on stdout, printf-style: nothing when its --quiet was
// given (RunCommand notes it after parsing).
void Summary(const char* format, ...) __attribute__((format(printf, 1, 2)));
bool Quiet();

// "retrotrack detect: 12 images missing (skipped): a.png, b.png, ... and 10
// more" on stderr, quiet or not; nothing when count is 0. `listed`: the first
// few paths.
void WarnMissingImages(const std::string& command, long long count,
                       const std::vector<std::string>& listed);

// Creates the folder an output file goes into (and its parents), as every
// command does for its outputs: IoError naming the folder when it cannot.
void CreateParent(const std::string& path);
// The same for a folder the command writes into (and its parents).
void CreateFolder(const std::string& folder);

// A message as one line of UTF-8: control characters (line breaks, tabs, ...)
// written as \n, \r, \t or \xNN, and bytes that are not UTF-8 as \xNN. Text
// from a file (a key holding a line break, a binary file's bytes quoted by a
// parser) cannot split a message in two or garble a terminal.
std::string OneLine(const std::string& text);

// Progress on stderr: "name: 12/240 frames, 3.1 frames/s, 71 s left". On a
// terminal one line redrawn at most twice a second; otherwise (a log file,
// CI) a plain line every kLogIntervalS seconds and a final one. Silent when
// quiet.
class ProgressPrinter {
 public:
  // Seconds between the plain lines when stderr is not a terminal.
  static constexpr double kLogIntervalS = 5.0;

  ProgressPrinter(std::string name, bool quiet);
  void Update(int done, int total, double elapsed_s);

 private:
  std::string name_;
  bool quiet_;
  bool terminal_;  // stderr is a terminal: redraw one line with \r
  double last_print_s_ = -1;
  bool printed_last_ = false;
};

}  // namespace retrotrack
