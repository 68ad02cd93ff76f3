// Checks of invariants and options, in the manner of COLMAP's THROW_CHECK.
//
// THROW_CHECK(cond) and its comparisons guard what the code itself must get
// right: a failure is a bug of retrotrack, thrown as InternalError with the
// file, line and expression (and the values compared).
//
// CHECK_OPTION(struct_name, field, cond) guards a tuning value a caller set: a
// failure throws OptionError naming the struct's field, so that a command can
// tell the user which flag or setting is at fault. In a Check() method:
//   CHECK_OPTION(name, gate_px, gate_px > 0);  // "IdentifyOptions.match.gate_px"
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

#include "modules/core/errors.h"

namespace retrotrack {

namespace check_internal {

[[noreturn]] void ThrowCheck(const char* file, int line, const std::string& what);
[[noreturn]] void ThrowOption(const std::string& field, const char* condition,
                              const std::string& value);

template <typename A, typename B>
std::string Values(const A& a, const B& b) {
  std::ostringstream s;
  s << " (" << a << " vs " << b << ")";
  return s.str();
}

template <typename T>
std::string Value(const T& v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace check_internal
}  // namespace retrotrack

#define THROW_CHECK(cond)                                                             \
  do {                                                                                \
    if (!(cond)) ::retrotrack::check_internal::ThrowCheck(__FILE__, __LINE__, #cond); \
  } while (false)

#define RETROTRACK_THROW_CHECK_OP(a, b, op)                              \
  do {                                                                   \
    const auto& check_a_ = (a);                                          \
    const auto& check_b_ = (b);                                          \
    if (!(check_a_ op check_b_)) {                                       \
      ::retrotrack::check_internal::ThrowCheck(                          \
          __FILE__, __LINE__,                                            \
          std::string(#a " " #op " " #b) +                               \
              ::retrotrack::check_internal::Values(check_a_, check_b_)); \
    }                                                                    \
  } while (false)

#define THROW_CHECK_EQ(a, b) RETROTRACK_THROW_CHECK_OP(a, b, ==)
#define THROW_CHECK_NE(a, b) RETROTRACK_THROW_CHECK_OP(a, b, !=)
#define THROW_CHECK_LT(a, b) RETROTRACK_THROW_CHECK_OP(a, b, <)
#define THROW_CHECK_LE(a, b) RETROTRACK_THROW_CHECK_OP(a, b, <=)
#define THROW_CHECK_GT(a, b) RETROTRACK_THROW_CHECK_OP(a, b, >)
#define THROW_CHECK_GE(a, b) RETROTRACK_THROW_CHECK_OP(a, b, >=)

#define CHECK_OPTION(struct_name, field, cond)          \
  do {                                                  \
    if (!(cond)) {                                      \
      ::retrotrack::check_internal::ThrowOption(        \
          std::string(struct_name) + "." #field, #cond, \
          ::retrotrack::check_internal::Value(field));  \
    }                                                   \
  } while (false)
