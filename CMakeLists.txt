cmake_minimum_required(VERSION 3.25)
project(dca VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(DCA_WERROR "Treat compiler warnings as errors" OFF)
option(DCA_BUILD_TESTS "Build the test suite" ON)
option(DCA_BUILD_BENCH "Build the benchmarks (bench/; never run by the tests)" ON)

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)
if(DCA_WERROR)
  add_compile_options(-Werror)
endif()

# Every dependency is a Debian package; nothing is downloaded at build time.
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZMQ REQUIRED IMPORTED_TARGET libzmq)
find_package(cppzmq REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
# cpp-httplib (libcpp-httplib-dev) for dca-master serve; its pkg-config file carries the
# defines the compiled library was built with, which its header must see too.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
# GLPK (libglpk-dev) ships neither a pkg-config file nor a CMake package: found by hand.
find_path(GLPK_INCLUDE_DIR glpk.h REQUIRED)
find_library(GLPK_LIBRARY glpk REQUIRED)
add_library(GLPK::GLPK UNKNOWN IMPORTED)
set_target_properties(GLPK::GLPK PROPERTIES IMPORTED_LOCATION "${GLPK_LIBRARY}"
                                            INTERFACE_INCLUDE_DIRECTORIES "${GLPK_INCLUDE_DIR}")

include(cmake/rooms.cmake)
add_subdirectory(common)
add_subdirectory(master)
add_subdirectory(worker)
dca_write_rooms("${PROJECT_BINARY_DIR}/rooms.txt")

# What the tests and the benchmarks share (processes, files, ports): built for either.
if(DCA_BUILD_TESTS OR DCA_BUILD_BENCH)
  add_subdirectory(tests/support)
endif()

if(DCA_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

# After tests/, whose fakes the worker benchmark uses when they are built.
if(DCA_BUILD_BENCH)
  add_subdirectory(bench)
endif()
