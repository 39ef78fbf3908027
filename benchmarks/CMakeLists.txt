# benchmarks: the harness library (CLI commands, run loop, reports) and the sensorbench binary.
add_library(sb_bench STATIC cli_common.cpp image_io.cpp cmd_views.cpp cmd_render.cpp cmd_bench_env.cpp)
target_include_directories(sb_bench PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sb_bench PUBLIC sb_sim CLI11::CLI11 nlohmann_json::nlohmann_json
  opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)

add_executable(sensorbench main.cpp)
target_link_libraries(sensorbench PRIVATE sb_bench)
# OSMesa must be a direct dependency of the binary that renders (deps.md P3).
target_link_libraries(sensorbench PRIVATE PkgConfig::OSMESA)
set_target_properties(sensorbench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
