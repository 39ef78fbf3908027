// Issue 17's fuzz test: the files a user hands the suite (every file of a checkpoint directory,
// its stored episodes, an HDF5 dataset, a preset, an exported policy), damaged by truncation or
// by overwriting random bytes, and random viewpoint strings and --set values, fed to the commands
// that read them. Every case must end with exit 0 (the damage was harmless) or exit 2 with one
// line on stderr: never a signal, an abort, an uncaught exception or another code. Seeded, so a
// finding reproduces; the list of findings is printed and must be empty.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "benchmarks/harness/config.hpp"
#include "tests/test_util.hpp"

namespace fs = std::filesystem;
using sb::test::fresh_dir;
using sb::test::run_binary;
using sb::test::run_binary_limited;

namespace {

struct Fuzzer {
  std::mt19937_64 rng{20261215};
  int cases = 0;
  std::vector<std::string> findings;

  std::size_t below(std::size_t n) { return n == 0 ? 0 : std::uniform_int_distribution<std::size_t>(0, n - 1)(rng); }

  // Truncates `file` to a random shorter length (even), or overwrites 1-32 random bytes (odd).
  std::string damage(const fs::path& file, int how) {
    std::string bytes = sb::test::slurp(file);
    std::string what;
    if (how % 2 == 0 || bytes.empty()) {
      const std::size_t keep = below(bytes.size());
      bytes.resize(keep);
      what = "truncated to " + std::to_string(keep) + " bytes";
    } else {
      const std::size_t n = 1 + below(32);
      for (std::size_t i = 0; i < n; ++i) bytes[below(bytes.size())] = static_cast<char>(below(256));
      what = std::to_string(n) + " random bytes overwritten";
    }
    std::ofstream(file, std::ios::binary | std::ios::trunc) << bytes;
    return what;
  }

  // Runs one case and records it as a finding unless it exits 0, or 2 with one line on stderr.
  void check(const std::string& name, const std::vector<std::string>& args) {
    ++cases;
    std::string err;
    const int rc = run_binary_limited(args, &err);
    const bool one_line = !err.empty() && err.find('\n') == err.size() - 1;
    if (rc == 0 || (rc == 2 && one_line)) return;
    std::string cmd;
    for (const auto& a : args) cmd += " " + a;
    findings.push_back(name + ": exit " + std::to_string(rc) + (rc < 0 ? " (signal)" : "") + ", stderr: " + err.substr(0, err.find('\n')) +
                       (one_line || err.empty() ? "" : " [+ more lines]") + " |" + cmd);
  }

  std::string random_text(std::size_t max_len) {
    static const std::string alphabet = "dae0123456789.-+eE xyz,;[]{}\"'\\nan inf\t";
    std::string s;
    const std::size_t n = below(max_len + 1);
    for (std::size_t i = 0; i < n; ++i) s += alphabet[below(alphabet.size())];
    return s;
  }
};

}  // namespace

TEST(Fuzz, DamagedInputsEndInExitZeroOrOneLineExitTwo) {
  const fs::path root = fresh_dir("fuzz");
  fs::create_directories(root);
  Fuzzer f;
  const std::vector<std::string> sensor = {"train", "--method", "sensor", "--env", "cheetah", "--preset", "smoke", "--quiet"};
  auto with = [](std::vector<std::string> a, const std::vector<std::string>& extra) {
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };

  // 1. A SENSOR run stopped at 200 of 400 env steps: each file of its checkpoint and each stored
  //    episode damaged in turn, then --resume.
  const fs::path base = root / "base";
  ASSERT_EQ(run_binary(with(sensor, {"--out", base.string(), "--steps", "200"})), 0);
  std::vector<fs::path> targets;
  for (const auto& e : fs::directory_iterator(base / "checkpoints/step200")) targets.push_back(fs::relative(e.path(), base));
  for (const auto& e : fs::directory_iterator(base / "episodes")) targets.push_back(fs::relative(e.path(), base));
  targets.push_back("config.json");
  std::sort(targets.begin(), targets.end());
  int how = 0;
  for (const auto& t : targets) {
    const fs::path run = root / ("ckpt-" + std::to_string(how));
    fs::copy(base, run, fs::copy_options::recursive);
    const std::string what = f.damage(run / t, how++);
    f.check("checkpoint file " + t.string() + " " + what, with(sensor, {"--out", run.string(), "--resume"}));
    fs::remove_all(run);
  }

  // 2. The exported policy, damaged, evaluated.
  const fs::path finished = root / "finished";
  ASSERT_EQ(run_binary(with(sensor, {"--out", finished.string()})), 0);
  for (int k = 0; k < 4; ++k) {
    const fs::path policy = root / ("policy-" + std::to_string(k) + ".pt");
    fs::copy_file(finished / "policy.pt", policy);
    const std::string what = f.damage(policy, k);
    f.check("policy.pt " + what,
            {"eval", "--method", "sensor", "--env", "cheetah", "--preset", "smoke", "--checkpoint", policy.string(), "--episodes", "1"});
  }

  // 3. An HDF5 dataset of expert demonstrations, damaged, given to train --demos.
  const fs::path demos = root / "demos.h5";
  ASSERT_EQ(run_binary({"demos", "--env", "cheetah", "--episodes", "1", "--policy", "random", "--time-limit", "100", "--out", demos.string(), "--quiet"}), 0);
  for (int k = 0; k < 6; ++k) {
    const fs::path d = root / ("demos-" + std::to_string(k) + ".h5");
    fs::copy_file(demos, d);
    const std::string what = f.damage(d, k);
    f.check("demos.h5 " + what, with(sensor, {"--out", (root / ("demos-run-" + std::to_string(k))).string(), "--demos", d.string(), "--steps", "200"}));
  }

  // 4. A preset file, damaged.
  const fs::path smoke = sb::bench::preset_dir() / "smoke.json";
  for (int k = 0; k < 8; ++k) {
    const fs::path p = root / ("preset-" + std::to_string(k) + ".json");
    fs::copy_file(smoke, p);
    const std::string what = f.damage(p, k);
    f.check("preset " + what, {"train", "--method", "trivial", "--env", "cheetah", "--preset", p.string(), "--quiet", "--steps", "100", "--out",
                               (root / ("preset-run-" + std::to_string(k))).string()});
  }

  // 5. Random viewpoint strings and --set values.
  for (int k = 0; k < 10; ++k) {
    const std::string view = k % 2 ? "d" + f.random_text(6) + "a" + f.random_text(6) + "e" + f.random_text(6) : f.random_text(14);
    f.check("view '" + view + "'", {"train", "--method", "trivial", "--env", "cheetah", "--preset", "smoke", "--quiet", "--steps", "100", "--view", view,
                                    "--out", (root / ("view-run-" + std::to_string(k))).string()});
  }
  const std::vector<std::string> keys = {"run.env_steps", "run.eval_every", "run.threads", "sim.sensor_scale", "sim.image_size", "agent.scale",
                                         "run.fault_nan_at_update", "sim.lookat", "run.time_limit", "nope.key", "agent", "run"};
  const std::vector<std::string> values = {"-1", "0", "1e400", "nan", "\"x\"", "[1,2]", "{}", "null", "true", "99999999999999999999", "[1e9,1,1]", ""};
  for (int k = 0; k < 12; ++k) {
    const std::string set = keys[f.below(keys.size())] + "=" + (k % 3 == 2 ? f.random_text(8) : values[f.below(values.size())]);
    f.check("--set " + set, {"train", "--method", "trivial", "--env", "cheetah", "--preset", "smoke", "--quiet", "--steps", "100", "--set", set,
                             "--out", (root / ("set-run-" + std::to_string(k))).string()});
  }

  std::printf("fuzz: %d cases, %zu findings\n", f.cases, f.findings.size());
  for (const auto& line : f.findings) std::printf("  finding: %s\n", line.c_str());
  EXPECT_TRUE(f.findings.empty());
  fs::remove_all(root);
}
