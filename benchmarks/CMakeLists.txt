# benchmarks: the harness library (CLI commands, run loop, reports) and the sensorbench binary.
add_library(sb_bench STATIC
  cli_common.cpp config.cpp csv.cpp datasets.cpp file_lock.cpp image_io.cpp methods.cpp plot.cpp progress.cpp run_loop.cpp trivial_learner.cpp
  cmd_bench_env.cpp cmd_bench_train.cpp cmd_demos.cpp cmd_eval.cpp cmd_plot.cpp cmd_render.cpp cmd_train.cpp cmd_views.cpp
  cmd_matrix.cpp matrix.cpp cmd_report.cpp report.cpp cmd_slurm.cpp
  cmd_robustness.cpp cmd_camera_study.cpp cmd_ablation.cpp cmd_tune.cpp report_extra.cpp tune.cpp version.cpp)
target_include_directories(sb_bench PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(sb_bench PRIVATE SB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The commit the binary is built from (generated/build_info.hpp, refreshed at every build).
add_custom_target(sb_build_info
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${CMAKE_BINARY_DIR}/generated/build_info.hpp -P ${PROJECT_SOURCE_DIR}/cmake/build_info.cmake
  BYPRODUCTS ${CMAKE_BINARY_DIR}/generated/build_info.hpp)
add_dependencies(sb_bench sb_build_info)
target_include_directories(sb_bench PRIVATE ${CMAKE_BINARY_DIR}/generated)
# NLopt's C++ package (cmake/nlopt_cxx), pinned: a plain find_package(NLopt) finds the C one (deps.md P6).
find_package(NLopt 2.7 REQUIRED CONFIG PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/nlopt_cxx NO_DEFAULT_PATH)
target_link_libraries(sb_bench PUBLIC sb_baselines sb_agents sb_sim CLI11::CLI11 nlohmann_json::nlohmann_json
  opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)
target_link_libraries(sb_bench PRIVATE NLopt::nlopt_cxx torch hdf5::hdf5 PkgConfig::OSMESA)  # the last three for version.cpp's headers

add_executable(sensorbench main.cpp)
# OSMesa must be a direct dependency of the binary that renders (deps.md P3).
target_link_libraries(sensorbench PRIVATE sb_bench PkgConfig::OSMESA ${JEMALLOC_LIBRARY})
set_target_properties(sensorbench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
