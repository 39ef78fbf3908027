# baselines: BC, DA-DAC(-AS), TPIL and DisentanGAIL, one folder each (V-MAIL and V-MAIL-AS are
# configurations of the SENSOR agent in agents/sensor; the SAC they build on is agents/sac).
# common/ holds what the adversarial imitation baselines share beyond it: the gradient penalty
# and the held-out demo probe.
# A new baseline is a new folder: the glob picks it up.
file(GLOB SB_BASELINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/*.cpp)
add_library(sb_baselines STATIC ${SB_BASELINE_SOURCES})
target_include_directories(sb_baselines PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sb_baselines PUBLIC sb_agents PRIVATE torch hdf5::hdf5)
target_precompile_headers(sb_baselines PRIVATE <torch/torch.h>)
