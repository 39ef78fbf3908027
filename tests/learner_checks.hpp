// Checks the learners' test suites share: a random-policy dataset standing in for expert and
// prior data, and the checkpoint round trip every method must pass to resume a killed run.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "benchmarks/harness/datasets.hpp"
#include "benchmarks/harness/methods.hpp"
#include "benchmarks/harness/run_loop.hpp"

namespace sb::test {

// Two 100-step random-policy episodes: for learner tests, shapes are what matters.
inline void record_random_demos(const std::string& env, const std::filesystem::path& file) {
  bench::DemoRequest r;
  r.env = env;
  r.policy = "random";
  r.episodes = 2;
  r.time_limit = 100;
  r.quiet = true;
  bench::record_dataset(r, file);
}

struct RoundTripPlan {
  int warm_episodes = 2;  // collected before the first updates
  int updates = 2;        // before the save, and again after it
  long total_env_steps = 400;
  // Non-empty: both learners keep their episodes in this store (as a run does), so the
  // checkpoint holds only the count and the second learner reads them back from here.
  std::filesystem::path episode_dir;
};

// Trains a learner briefly and checkpoints it into `ck`; then the original and a fresh learner
// loaded from `ck` each collect one more episode and train: every logged number (timings aside)
// and the next greedy action must be identical, so weights, optimisers, replay and RNG states
// all came back.
inline void expect_checkpoint_round_trip(const nlohmann::json& cfg, const agents::DataPaths& data, const std::filesystem::path& ck,
                                         const RoundTripPlan& plan = {}) {
  const agents::MethodInfo& method = bench::find_method(cfg.at("method").get<std::string>());
  auto a = bench::make_learner(cfg, data, plan.episode_dir);
  sim::Env env(bench::make_env_config(cfg, method.needs));
  for (int e = 0; e < plan.warm_episodes; ++e) bench::collect_episode(*a, env, e);
  ASSERT_FALSE(a->train(plan.updates, {200, plan.total_env_steps}).empty());
  std::filesystem::create_directories(ck);
  a->save(ck);
  bench::collect_episode(*a, env, 7);
  const agents::Scalars sa = a->train(plan.updates, {300, plan.total_env_steps});
  auto b = bench::make_learner(cfg, data, plan.episode_dir);
  b->load(ck);
  bench::collect_episode(*b, env, 7);
  const agents::Scalars sb = b->train(plan.updates, {300, plan.total_env_steps});
  ASSERT_FALSE(sa.empty());
  for (const auto& [k, v] : sa) {
    if (k.find("_ms") == std::string::npos) {
      EXPECT_DOUBLE_EQ(v, sb.at(k)) << k;
    }
  }
  const sim::Observation obs = env.reset(99);
  a->begin_episode(obs, true);
  b->begin_episode(obs, true);
  EXPECT_EQ(a->act(obs, true).motor, b->act(obs, true).motor);
}

}  // namespace sb::test
