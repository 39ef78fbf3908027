// SAC improves clearly over a random policy on a short walker run (about four minutes on one
// core). Labelled "slow" in ctest: `ctest -LE slow` skips it locally.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "benchmarks/harness/config.hpp"
#include "benchmarks/harness/csv.hpp"
#include "benchmarks/harness/methods.hpp"
#include "benchmarks/harness/run_loop.hpp"

using namespace sb::bench;
namespace fs = std::filesystem;

TEST(SacLearning, BeatsRandomOnWalkerWithin50kSteps) {
  const fs::path dir = fs::temp_directory_path() / ("sb-sac-learning-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  RunRequest req;
  req.config = resolve_config(find_method("sac-state"), "walker", "d3a90e-45", 0, "small",
                              {"run.env_steps=50000", "run.eval_every=25000", "run.eval_episodes=3", "agent.random_steps=2000", "agent.update_after=2000"});
  req.dir = dir;
  req.quiet = true;
  run_training(req);
  const auto rows = read_csv(dir / "eval.csv");
  ASSERT_EQ(rows.size(), 4u);  // 0, 25k, 50k
  const double untrained = std::stod(rows[1][2]), trained = std::stod(rows[3][2]);
  std::cout << "[ sac walker ] return at 0: " << untrained << ", at 50k env steps: " << trained << "\n";
  RecordProperty("return_50k", std::to_string(trained));
  // Random walker-walk policies score ~36 (EnvStep.RandomPolicyReturnsLookLikeDmc); standing
  // still upright alone is worth ~167.
  EXPECT_GT(trained, 80.0);
  EXPECT_GT(trained, 2 * std::max(untrained, 36.0));
  fs::remove_all(dir);
}
