// Error types of retrotrack. Library code throws these; the apps catch them at the top
// and map them to exit codes (FormatError, IoError, InputError -> 1; a bad option -> 2,
// like the apps' own UsageError). Every message names the file, frame, camera or key at
// fault, so that a user can act on the one line printed.
#pragma once

#include <stdexcept>
#include <string>

namespace retrotrack {

// A file that exists but does not follow docs/FORMATS.md.
class FormatError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A file that cannot be opened, read or written.
class IoError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Input that is well-formed but cannot be processed (too few frames, ...).
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A tuning option out of its range (CHECK_OPTION, modules/core/check.h);
// the message names "Struct.field". Commands map it to exit code 2.
class OptionError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// SIGINT or SIGTERM arrived (modules/core/interrupt.h): the command stops
// where it is, keeps what it wrote as partial files, and exits 130.
class InterruptedError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A broken invariant inside retrotrack: a bug, not bad input (THROW_CHECK).
class InternalError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

}  // namespace retrotrack
