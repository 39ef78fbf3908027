# benchmarks: the harness library and the sensorbench binary, in rooms along the data's way
# (each room includes only the rooms after it):
#   cli/      the subcommands (cmd_*.cpp, one per command) and main;
#   report/   reports, the paper's tables and figures, plots;
#   scale/    many runs: the matrix of cells, the NLopt tuner, Slurm arrays;
#   harness/  one run: config layering, the run loop, methods, datasets, checkpoints' files, CSVs.
add_library(sb_bench STATIC
  harness/config.cpp harness/csv.cpp harness/datasets.cpp harness/file_lock.cpp harness/image_io.cpp harness/methods.cpp
  harness/progress.cpp harness/run_loop.cpp harness/trivial_learner.cpp harness/user_input.cpp harness/version.cpp
  scale/matrix.cpp scale/tune.cpp
  report/calibration.cpp report/goal.cpp report/plot.cpp report/statistics.cpp report/report.cpp report/report_extra.cpp
  cli/cmd_bench_env.cpp cli/cmd_bench_train.cpp cli/cmd_demos.cpp cli/cmd_eval.cpp cli/cmd_plot.cpp cli/cmd_render.cpp cli/cmd_train.cpp
  cli/cmd_views.cpp cli/cmd_matrix.cpp cli/cmd_report.cpp cli/cmd_slurm.cpp cli/cmd_robustness.cpp cli/cmd_camera_study.cpp
  cli/cmd_ablation.cpp cli/cmd_tune.cpp cli/cmd_mi.cpp cli/cmd_view_probe.cpp)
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
target_link_libraries(sb_bench PRIVATE NLopt::nlopt_cxx torch hdf5::hdf5 PkgConfig::OSMESA)  # the last three for harness/version.cpp's headers

add_executable(sensorbench cli/main.cpp)
# OSMesa must be a direct dependency of the binary that renders (deps.md P3).
target_link_libraries(sensorbench PRIVATE sb_bench PkgConfig::OSMESA ${JEMALLOC_LIBRARY})
set_target_properties(sensorbench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
