# sim: robots, tasks and rewards, orbit camera, OSMesa renderer, the Env API.
add_library(sb_sim STATIC
  env.cpp physics.cpp renderer.cpp robots.cpp tasks.cpp tolerance.cpp viewpoint.cpp)
target_include_directories(sb_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sb_sim PUBLIC PkgConfig::BULLET64 Eigen3::Eigen PRIVATE PkgConfig::OSMESA)
