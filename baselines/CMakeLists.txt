# baselines: BC, V-MAIL(-AS) live in agents/sensor as configurations; DA-DAC-AS, TPIL and
# DisentanGAIL each get a folder here.
add_library(sb_baselines STATIC bc/bc.cpp)
target_include_directories(sb_baselines PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sb_baselines PUBLIC sb_agents PRIVATE torch)
target_precompile_headers(sb_baselines PRIVATE <torch/torch.h>)
