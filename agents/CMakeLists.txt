# agents: neural building blocks, world model, SENSOR, the SAC core (state expert and off-policy baselines).
add_library(sb_agents STATIC dataset.cpp episode_store.cpp nn.cpp runtime.cpp sac/pixel_nets.cpp sac/replay.cpp sac/sac_core.cpp sac/sac_env_reward.cpp
  world_model/world_model.cpp sensor/discriminator.cpp sensor/objectives.cpp sensor/sensor_agent.cpp
  sensor/sensor_losses.cpp sensor/sensor_diagnostics.cpp)
target_include_directories(sb_agents PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sb_agents PUBLIC sb_sim nlohmann_json::nlohmann_json PRIVATE torch hdf5::hdf5 ZLIB::ZLIB)
# torch headers as system includes keep -Wall -Wextra output ours; one PCH for all torch TUs.
target_precompile_headers(sb_agents PRIVATE <torch/torch.h>)
