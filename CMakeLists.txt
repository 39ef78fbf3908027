cmake_minimum_required(VERSION 3.22)
project(sensorbench LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# Bit-identical physics across builds: no fused multiply-add contraction (sim.md 5.9).
add_compile_options(-Wall -Wextra -ffp-contract=off)

find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
# Double-precision Bullet: the float64 libraries plus -DBT_USE_DOUBLE_PRECISION, never mixed
# with the single-precision ones (deps.md P4).
pkg_check_modules(BULLET64 REQUIRED IMPORTED_TARGET bullet-float64)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Torch REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(ZLIB REQUIRED)
# jemalloc with decay off halves world-model update times (deps.md P2b); Debian ships only
# the runtime library, so link it by path.
find_library(JEMALLOC_LIBRARY NAMES jemalloc libjemalloc.so.2 PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE})

enable_testing()

add_subdirectory(sim)
add_subdirectory(agents)
add_subdirectory(baselines)
add_subdirectory(benchmarks)
add_subdirectory(tests)
