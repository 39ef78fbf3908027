// SAC improves clearly over a random policy on a short cheetah run (about two minutes on one
// core). Labelled "slow" in ctest: `ctest -LE slow` skips it locally.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "benchmarks/config.hpp"
#include "benchmarks/csv.hpp"
#include "benchmarks/methods.hpp"
#include "benchmarks/run_loop.hpp"

using namespace sb::bench;
namespace fs = std::filesystem;

TEST(SacLearning, BeatsRandomOnCheetahWithin40kSteps) {
  const fs::path dir = fs::temp_directory_path() / ("sb-sac-learning-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  RunRequest req;
  req.config = resolve_config(find_method("sac-state"), "cheetah", "d3a90e-45", 0, "small",
                              {"run.env_steps=40000", "run.eval_every=20000", "run.eval_episodes=3", "agent.random_steps=1000",
                               "agent.hidden=[128,128]"});
  req.dir = dir;
  req.quiet = true;
  run_training(req);
  const auto rows = read_csv(dir / "eval.csv");
  ASSERT_EQ(rows.size(), 4u);  // 0, 20k, 40k
  const double untrained = std::stod(rows[1][2]), trained = std::stod(rows[3][2]);
  std::cout << "[ sac cheetah ] return at 0: " << untrained << ", at 40k env steps: " << trained << "\n";
  RecordProperty("return_40k", std::to_string(trained));
  // Random cheetah-run policies score ~6 (EnvStep.RandomPolicyReturnsLookLikeDmc).
  EXPECT_GT(trained, 30.0);  // 5x random
  EXPECT_GT(trained, 5 * std::max(untrained, 6.0));
  fs::remove_all(dir);
}
