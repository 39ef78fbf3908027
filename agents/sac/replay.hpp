// Episode replay for the SAC core (agents/sac/sac_core.hpp): the state expert and the off-policy baselines.
// Torch types: include from .cpp files only.
//
// Storage: one slot per observation, each uint8 frame stored once (frame stacks are assembled
// when a batch is read, not duplicated per transition). Slot p holds observation o_p (frame,
// proprio), the action a_p taken at o_p (zero at an episode's last observation), the env
// reward of o_p -> o_{p+1}, the episode id and the step t within the episode. Slots are
// addressed by logical positions (a counter that never wraps); the newest `capacity` of them
// are kept in a ring. Episode ends are where the episode id changes (or the newest slot):
// DMC has no terminal states, so an end is a truncation and bootstraps; `terminal` marks
// the rare physics divergence, which does not.
//
// Future offsets (o_{t+j}) are clipped at the episode's last stored observation; frame stacks
// reach back at most `max_stack - 1` frames and repeat the episode's first frame before t = 0
// (the DrQ / frame-stack-wrapper convention).
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <memory>
#include <string>

#include "agents/dataset.hpp"
#include "sim/env.hpp"
#include "sim/rng.hpp"

namespace sb::agents::sac {

struct ReplaySpec {
  long capacity = 150000;  // observations kept (about one per agent step)
  int image_size = 64;     // 0: store no frames (a state learner whose method needs no images)
  int proprio_dims = 0;
  int action_dims = 6;     // 6 motor, or 9 = motor then sensor (active camera)
  int max_stack = 4;       // the longest frame stack anyone will read
};

// A batch of n-step transitions. Every tensor is indexed by the batch row b.
struct ReplayBatch {
  torch::Tensor pos;           // [B, n+1] int64: logical positions of o_t, o_{t+1}, ..., o_{t+n}, clipped at the episode's last observation
  torch::Tensor steps;         // [B] int64: m in [1, n], the transitions before the clip; the n-step return sums m rewards
  torch::Tensor reward_mask;   // [B, n] float: 1 for columns i < m
  torch::Tensor not_terminal;  // [B] float: 0 if o_{t+m} is terminal (no bootstrap)
  torch::Tensor action;        // [B, A] float: a_t
  int n = 0;
  long size() const { return pos.size(0); }
  torch::Tensor at(int i) const { return pos.select(1, i); }  // positions of o_{t+i}, [B]
};

class Replay {
 public:
  explicit Replay(const ReplaySpec& spec);

  // Recording, one episode at a time. start_episode() also closes an unfinished one.
  void start_episode(const sim::Observation& first);
  void append(const sim::Action& action, double reward, const sim::Observation& next, bool terminal);
  // Appends every episode of a dataset (its action[t+1] is the action taken at o_t; sensor
  // actions are stored when action_dims is 9). Throws std::invalid_argument on a size mismatch.
  void add_dataset(const Dataset& dataset);

  // Sampling (uniform over what is stored; uses only `rng`).
  // n-step transitions: o_t has a successor in its episode and its whole frame history.
  ReplayBatch sample(int batch_size, int n, sim::Rng& rng) const;
  // Observation positions with their whole frame history; `min_step` 1 skips reset frames.
  torch::Tensor sample_positions(int count, sim::Rng& rng, int min_step = 0) const;

  // Reading at logical positions ([B] int64 tensors).
  torch::Tensor advance(const torch::Tensor& pos, int offset) const;  // o_{t+offset}, clipped at the episode end
  torch::Tensor frames(const torch::Tensor& pos, int stack) const;    // uint8 [B, stack, H, W, 3], oldest first
  torch::Tensor proprio(const torch::Tensor& pos) const;              // float [B, P]
  torch::Tensor actions(const torch::Tensor& pos) const;              // float [B, A]: the action taken at o_t
  torch::Tensor rewards(const torch::Tensor& pos) const;              // float [B]: env reward of o_t -> o_{t+1}
  torch::Tensor steps_in_episode(const torch::Tensor& pos) const;     // int64 [B]: t

  long size() const;             // observations stored now
  long transitions() const;      // stored observations that have a successor
  long episodes_started() const { return next_episode_; }
  const ReplaySpec& spec() const { return spec_; }

  // One file (written through a temporary name); load() checks the spec matches.
  void save(const std::filesystem::path& file) const;
  void load(const std::filesystem::path& file);

 private:
  long oldest() const;
  long slot(long pos) const { return pos % spec_.capacity; }
  bool has_history(long pos) const;
  void reserve(long slots);
  void put_observation(const sim::Observation& obs);

  ReplaySpec spec_;
  torch::Tensor frames_, proprio_, action_, reward_, episode_, step_, terminal_;
  long allocated_ = 0;     // rows allocated (grows by doubling up to capacity)
  long total_ = 0;         // observations ever added: positions are [oldest(), total_)
  long next_episode_ = 0;
  bool open_ = false;      // the newest episode may still grow
};

// A replay holding exactly a dataset's episodes: `spec` with its capacity set to their
// observations (at least 2). Throws std::invalid_argument on a size mismatch (add_dataset).
std::unique_ptr<Replay> replay_of_dataset(const Dataset& dataset, ReplaySpec spec);

}  // namespace sb::agents::sac
