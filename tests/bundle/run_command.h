// A subcommand run in the test's process, as the shell would run it: argv
// from `args`, its stdout and stderr captured (into *out and *err when
// given); returns its exit code.
#pragma once

#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace retrotrack {

inline int RunArgs(int (*command)(int, char**), std::vector<std::string> args,
                   std::string* out = nullptr, std::string* err = nullptr) {
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  testing::internal::CaptureStdout();
  testing::internal::CaptureStderr();
  const int code = command(static_cast<int>(argv.size()), argv.data());
  const std::string o = testing::internal::GetCapturedStdout();
  const std::string e = testing::internal::GetCapturedStderr();
  if (out != nullptr) *out = o;
  if (err != nullptr) *err = e;
  return code;
}

}  // namespace retrotrack
