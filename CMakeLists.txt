cmake_minimum_required(VERSION 3.20)
project(retrotrack VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

add_compile_options(-Wall -Wextra)
# -march is left at the distribution default so binaries run on any x86-64;
# the hot loops are written so that SSE2 auto-vectorisation covers them.
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")

option(RETROTRACK_BUILD_TESTS "Build the tests" ON)
# AddressSanitizer and UndefinedBehaviorSanitizer over the whole project and
# its tests (scripts/test --sanitize); any report aborts the test.
option(RETROTRACK_SANITIZE "Build with ASan and UBSan" OFF)
# Only the readers and their libFuzzer targets, with clang (scripts/fuzz).
option(RETROTRACK_FUZZ "Build the readers' libFuzzer targets (clang)" OFF)

if(RETROTRACK_SANITIZE OR RETROTRACK_FUZZ)
  set(sanitizers -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  if(RETROTRACK_FUZZ)
    if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
      message(FATAL_ERROR "RETROTRACK_FUZZ needs clang (libFuzzer): CXX=clang++-14")
    endif()
    list(APPEND sanitizers -fsanitize=fuzzer-no-link)
  endif()
  add_compile_options(${sanitizers} -g)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # GCC's flow analysis sees ASan's instrumentation as uninitialised reads
    # in libstdc++ (std::regex's std::function moves): false positives.
    add_compile_options(-Wno-maybe-uninitialized)
  endif()
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc calib3d features2d)
find_package(Ceres 2 REQUIRED)
find_package(TIFF REQUIRED)
find_package(OpenImageIO REQUIRED)  # only in the lazily loaded reader module (modules/image)
find_package(PNG REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(apriltag CONFIG REQUIRED)
find_package(Threads REQUIRED)

include(cmake/RetrotrackHelpers.cmake)

configure_file(cmake/version.h.in ${CMAKE_BINARY_DIR}/generated/retrotrack/version.h @ONLY)

if(RETROTRACK_BUILD_TESTS AND NOT RETROTRACK_FUZZ)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests/main)
endif()

# Data flows down this list; each module uses only those above it.
add_subdirectory(modules/core)
add_subdirectory(modules/image)
if(RETROTRACK_FUZZ)
  add_subdirectory(fuzz)
  return()
endif()
add_subdirectory(modules/detect)
add_subdirectory(modules/codes)
add_subdirectory(modules/pose)
add_subdirectory(modules/naming)
add_subdirectory(modules/pipeline)
add_subdirectory(modules/track)
add_subdirectory(modules/bundle)
add_subdirectory(modules/tcp)
add_subdirectory(modules/report)
add_subdirectory(modules/sim)
add_subdirectory(modules/run)
add_subdirectory(bench)
add_subdirectory(apps)
if(RETROTRACK_BUILD_TESTS)
  add_subdirectory(tests)
  add_subdirectory(fuzz)
endif()
