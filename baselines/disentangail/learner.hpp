// The DisentanGAIL Learner (disentangail.cpp), declared here for the tests. Torch types:
// include from .cpp files only.
#pragma once

#include <torch/torch.h>

#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "agents/learner.hpp"
#include "agents/sac/sac_core.hpp"
#include "baselines/disentangail/discriminator.hpp"

namespace sb::baselines::disentangail {

struct LearnerConfig {
  std::string learner = "state";        // "state": SAC on proprio (privileged, the reference's); "pixels": image SAC
  agents::sac::SacConfig sac;                // agent.sac_state or agent.sac_pixels, whichever `learner` names
  DiscriminatorConfig disc;             // agent.discriminator
  double disc_updates_per_update = 1.0; // discriminator (and MINE) updates per SAC update
};

LearnerConfig parse_learner_config(const nlohmann::json& agent);
nlohmann::json default_agent_config();

class DisentanGail final : public agents::Learner {
 public:
  explicit DisentanGail(const agents::LearnerContext& ctx);
  ~DisentanGail() override;

  void begin_episode(const sim::Observation& first, bool eval) override;
  sim::Action act(const sim::Observation& obs, bool deterministic) override;
  void observe(const sim::Observation& obs, const sim::Action& action, const sim::Step& step) override;
  agents::Scalars train(int updates, const agents::TrainProgress& progress) override;
  void save(const std::filesystem::path& dir) const override;
  void load(const std::filesystem::path& dir) override;
  void export_policy(const std::filesystem::path& file) const override;
  void import_policy(const std::filesystem::path& file) override;

  // The reward hook the core calls on every sampled batch: [B, n] from the current networks.
  torch::Tensor batch_rewards(const agents::sac::ReplayBatch& batch);
  // Encoder-mean latents [B, S * frame_dims] of the agent stacks ending at replay positions
  // `pos`, through a per-frame cache that is valid while the discriminator is unchanged.
  torch::Tensor agent_latents(const torch::Tensor& pos);
  // Replay positions [B, S] of the frames in the stacks ending at `pos`, oldest first.
  torch::Tensor stack_frame_positions(const torch::Tensor& pos) const;
  // A fresh batch of frame stacks uint8 [B, S, H, W, 3] from one source, ending at t >= 1.
  torch::Tensor sample_stacks(Source source, int batch);

  agents::sac::SacCore& core() { return *core_; }
  DisentanglingDiscriminator& discriminator() { return disc_; }

 private:
  LearnerConfig cfg_;
  int image_size_, proprio_dims_;
  DisentanglingDiscriminator disc_;
  std::unique_ptr<agents::sac::SacCore> core_;
  std::unique_ptr<agents::sac::Replay> expert_, prior_expert_, prior_agent_;
  // Per-frame encoder means by replay slot, with the position and discriminator version
  // they were computed for.
  torch::Tensor cache_latents_, cache_pos_, cache_version_;
};

}  // namespace sb::baselines::disentangail
