#include "modules/core/check.h"

namespace retrotrack {
namespace check_internal {

void ThrowCheck(const char* file, int line, const std::string& what) {
  throw InternalError(std::string("internal error at ") + file + ":" +
                      std::to_string(line) + ": check failed: " + what);
}

void ThrowOption(const std::string& field, const char* condition,
                 const std::string& value) {
  throw OptionError(field + " = " + value + " is out of range (needs " + condition +
                    ")");
}

}  // namespace check_internal
}  // namespace retrotrack
