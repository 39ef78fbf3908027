# agents: neural building blocks, world model, SENSOR, the state-based expert learner.
add_library(sb_agents STATIC dataset.cpp episode_store.cpp nn.cpp runtime.cpp sac/sac_state.cpp
  world_model/world_model.cpp sensor/discriminator.cpp sensor/objectives.cpp sensor/sensor_agent.cpp)
target_include_directories(sb_agents PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sb_agents PUBLIC sb_sim nlohmann_json::nlohmann_json PRIVATE torch hdf5::hdf5 ZLIB::ZLIB)
# torch headers as system includes keep -Wall -Wextra output ours; one PCH for all torch TUs.
target_precompile_headers(sb_agents PRIVATE <torch/torch.h>)
