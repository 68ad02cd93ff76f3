// Error types of retrotrack. Library code throws these; the apps catch them at
// the top and map them to exit codes (FormatError, IoError -> 1,
// UsageError -> 2). Every message names the file, frame, camera or key at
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

// A command line that does not parse or names impossible options.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace retrotrack
