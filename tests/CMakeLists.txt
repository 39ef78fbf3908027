find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(sim_tests test_tolerance.cpp test_viewpoint.cpp test_physics.cpp test_env.cpp)
target_link_libraries(sim_tests PRIVATE sb_sim GTest::gtest_main PkgConfig::OSMESA)
gtest_discover_tests(sim_tests DISCOVERY_TIMEOUT 60)

add_executable(harness_tests test_harness.cpp test_dataset.cpp test_matrix.cpp test_slurm.cpp test_tune.cpp)
target_link_libraries(harness_tests PRIVATE sb_bench hdf5::hdf5 GTest::gtest_main PkgConfig::OSMESA)
target_compile_definitions(harness_tests PRIVATE SB_BINARY="$<TARGET_FILE:sensorbench>")
add_dependencies(harness_tests sensorbench)
gtest_discover_tests(harness_tests DISCOVERY_TIMEOUT 120)

# Issue 17's fuzz test: damaged inputs must end in exit 0 or a one-line exit 2.
add_executable(fuzz_tests test_fuzz.cpp)
target_link_libraries(fuzz_tests PRIVATE sb_bench GTest::gtest_main PkgConfig::OSMESA)
target_compile_definitions(fuzz_tests PRIVATE SB_BINARY="$<TARGET_FILE:sensorbench>")
add_dependencies(fuzz_tests sensorbench)
gtest_discover_tests(fuzz_tests DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 600)

add_executable(agent_tests test_sensor.cpp test_world_model.cpp)
target_link_libraries(agent_tests PRIVATE sb_bench torch GTest::gtest_main PkgConfig::OSMESA)
target_precompile_headers(agent_tests PRIVATE <torch/torch.h>)
gtest_discover_tests(agent_tests DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 600)

# One test file per baseline under tests/baselines/.
file(GLOB SB_BASELINE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/baselines/*.cpp)
if(SB_BASELINE_TESTS)
  add_executable(baseline_tests ${SB_BASELINE_TESTS})
  target_link_libraries(baseline_tests PRIVATE sb_bench torch GTest::gtest_main PkgConfig::OSMESA)
  target_precompile_headers(baseline_tests PRIVATE <torch/torch.h>)
  gtest_discover_tests(baseline_tests DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 600)
endif()

# The campaign script's restore and ship steps on a made-up tree (no binary, about 2 s).
add_test(NAME CampaignScript.RestoresAndShipsFinishedCells COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/campaign_script_test.sh)
add_test(NAME TraceSummary.FindsNearLeaveAndFlipSteps COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/trace_summary_test.sh)
# The tune study's parts, the mi sweeps and the whole campaign in lanes, each with a stand-in binary
# (about 1 s, 2 s and 1-3 min).
add_test(NAME TuneStudyScript.RunsEachPartOnceAndShipsIt COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tune_study_test.sh)
add_test(NAME MiSweepsScript.RunsEachSweepOnceTwoAtATime COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mi_sweeps_test.sh)
add_test(NAME CampaignScript.LanesRunEveryCellOnceWithoutIdling COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/campaign_lanes_test.sh)
