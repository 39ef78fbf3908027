// The harness: config layering and rejection, CSV resume, the training loop with the
// trivial learner, and kill-and-resume equivalence of a real (SAC) run.
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "benchmarks/harness/usage_error.hpp"
#include "benchmarks/harness/config.hpp"
#include "agents/dataset.hpp"
#include "agents/runtime.hpp"
#include "benchmarks/harness/csv.hpp"
#include "benchmarks/harness/datasets.hpp"
#include "benchmarks/harness/methods.hpp"
#include "benchmarks/harness/run_loop.hpp"
#include "benchmarks/report/plot.hpp"
#include "sim/viewpoint.hpp"
#include "tests/learner_checks.hpp"
#include "tests/test_util.hpp"

using namespace sb::bench;
namespace fs = std::filesystem;
using json = nlohmann::json;
using sb::test::fresh_dir;
using sb::test::run_binary;
using sb::test::slurp;
using sb::test::with_args;

using sb::test::error_of;

namespace {

// eval.csv without its wall-clock column.
std::vector<std::vector<std::string>> eval_rows(const fs::path& run) {
  auto rows = read_csv(run / "eval.csv");
  for (auto& r : rows) r.erase(r.begin() + 1);
  return rows;
}

// Starts the binary with `args` and SIGKILLs it as soon as `run` holds a complete checkpoint at
// one of `steps`. Fails the test if that never happened or the run finished first.
void kill_at_checkpoint(const std::vector<std::string>& args, const fs::path& run, const std::vector<long>& steps, int max_ms) {
  pid_t pid = 0;
  run_binary(args, &pid, /*wait=*/false);
  bool killed = false;
  for (int i = 0; i < max_ms / 5 && !killed; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    for (long s : steps)
      if (!killed && fs::exists(run / "checkpoints" / ("step" + std::to_string(s)) / "harness.json")) {
        ::kill(pid, SIGKILL);
        killed = true;
      }
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(killed) << "the run never reached the checkpoint";
  ASSERT_TRUE(WIFSIGNALED(status)) << "the run finished before it could be killed";
}

}  // namespace

TEST(Config, LayersDefaultsMethodPresetAndSets) {
  const auto& sac = find_method("sac-state");
  const json cfg = resolve_config(sac, "cheetah", "d5a60e-20", 3, "smoke", {"agent.gamma=0.98", "run.eval_episodes=2", "sim.lookat=com"});
  EXPECT_EQ(cfg["run"]["env_steps"], 400);          // preset
  EXPECT_EQ(cfg["run"]["train_every"], 2);          // method defaults, kept by the preset
  EXPECT_EQ(cfg["agent"]["batch_size"], 32);        // preset's method section
  EXPECT_DOUBLE_EQ(cfg["agent"]["gamma"].get<double>(), 0.98);  // --set
  EXPECT_EQ(cfg["run"]["eval_episodes"], 2);
  EXPECT_EQ(cfg["sim"]["lookat"], "com");
  EXPECT_EQ(cfg["agent"]["hidden"], json::array({32, 32}));
  EXPECT_EQ(cfg["seed"], 3);
}

TEST(Config, RejectsUnknownKeysAndWrongTypesWithTheirPath) {
  const auto& sac = find_method("sac-state");
  auto resolve = [&](std::vector<std::string> sets) { resolve_config(sac, "walker", "d3a90e-45", 0, "smoke", sets); };
  EXPECT_NE(error_of([&] { resolve({"agent.eps1=0.3"}); }).find("'agent.eps1'"), std::string::npos);
  EXPECT_NE(error_of([&] { resolve({"agent.batch_size=big"}); }).find("'agent.batch_size' must be an integer"), std::string::npos);
  EXPECT_NE(error_of([&] { resolve({"agent.batch_size=2.5"}); }).find("'agent.batch_size'"), std::string::npos);
  EXPECT_NE(error_of([&] { resolve({"agent.hidden=[64,\"x\"]"}); }).find("'agent.hidden'"), std::string::npos);
  EXPECT_NE(error_of([&] { resolve({"run=5"}); }).find("'run'"), std::string::npos);
  EXPECT_NE(error_of([&] { resolve({"novalue"}); }).find("key=value"), std::string::npos);
  EXPECT_NE(error_of([&] { resolve({"run.env_steps=0"}); }).find("run.env_steps"), std::string::npos);
  EXPECT_NE(error_of([&] { resolve_config(sac, "walker", "d3a90e-45", 0, "nosuch", {}); }).find("unknown preset 'nosuch'"), std::string::npos);
  EXPECT_NE(error_of([] { find_method("nosuch"); }).find("unknown method 'nosuch'"), std::string::npos);
  // Integral floats are fine for integer keys; integers are fine for float keys.
  EXPECT_EQ(error_of([&] { resolve({"agent.batch_size=64.0", "agent.gamma=1"}); }), "");
}

TEST(Config, BrokenPresetFileIsRejected) {
  const fs::path dir = fresh_dir("preset");
  fs::create_directories(dir);
  std::ofstream(dir / "bad.json") << "{\"run\": {\"env_steps\": 10,}";
  EXPECT_NE(error_of([&] { load_preset((dir / "bad.json").string()); }).find("broken JSON"), std::string::npos);
  std::ofstream(dir / "odd.json") << "{\"runs\": {}}";
  EXPECT_NE(error_of([&] { load_preset((dir / "odd.json").string()); }).find("unknown preset key 'runs'"), std::string::npos);
  fs::remove_all(dir);
}

TEST(Csv, ReopeningKeepsTheHeaderAndTheCheckpointedRows) {
  const fs::path dir = fresh_dir("csv");
  fs::create_directories(dir);
  {
    CsvWriter w;
    w.open(dir / "a.csv", {"x", "y"});
    for (int i = 0; i < 5; ++i) w.row({std::to_string(i), fmt(i * 0.5)});
    EXPECT_EQ(w.rows(), 5);
  }
  CsvWriter w;
  w.open(dir / "a.csv", {"x", "y"}, 3);
  EXPECT_EQ(w.rows(), 3);
  w.row({"9", "9"});
  const auto rows = read_csv(dir / "a.csv");
  ASSERT_EQ(rows.size(), 5u);
  EXPECT_EQ(rows[0], (std::vector<std::string>{"x", "y"}));
  EXPECT_EQ(rows[3], (std::vector<std::string>{"2", "1"}));
  EXPECT_EQ(rows[4], (std::vector<std::string>{"9", "9"}));
  fs::remove_all(dir);
}

TEST(RunLoop, TrivialLearnerOnSmoke) {
  const fs::path dir = fresh_dir("trivial");
  RunRequest req;
  req.config = resolve_config(find_method("trivial"), "walker", "d5a60e-20", 1, "smoke", {});
  req.dir = dir;
  req.quiet = true;
  run_training(req);
  const auto eval = read_csv(dir / "eval.csv");
  ASSERT_EQ(eval.size(), 4u);  // header + evaluations at 0, 200 and 400 env steps
  EXPECT_EQ(eval[1][0], "0");
  EXPECT_EQ(eval[2][0], "200");
  EXPECT_EQ(eval[3][0], "400");
  EXPECT_EQ(eval[3][5], "5");    // fixed camera: d stays at the start view
  EXPECT_EQ(eval[3][7], "-20");
  const auto train = read_csv(dir / "train.csv");
  EXPECT_GE(train.size(), 4u);
  EXPECT_EQ(train[0][5], "train_return");
  EXPECT_EQ(train[0][6], "train_view_error");
  EXPECT_EQ(train[0][7], "bias");
  // The training episodes' camera never moves here: their final error is the start view's.
  EXPECT_NEAR(std::stod(train.back()[6]), sb::sim::viewpoint_error(sb::sim::parse_viewpoint("d5a60e-20")), 1e-3);
  const auto camera = read_csv(dir / "camera.csv");
  EXPECT_EQ(camera.size(), 1u + 3u * 51u);  // 3 evaluations x (50 agent steps + the start)
  const json status = read_json_file(dir / "status.json");
  EXPECT_EQ(status["state"], "finished");
  EXPECT_TRUE(fs::exists(dir / "policy.pt"));
  const json stored = read_json_file(dir / "config.json");
  EXPECT_EQ(stored["resolved"]["method"], "trivial");
  EXPECT_TRUE(stored.contains("git_commit"));
  EXPECT_TRUE(stored["versions"].contains("torch"));
  // A second run into the same directory is refused, and nothing is overwritten.
  EXPECT_NE(error_of([&] { run_training(req); }).find("--resume"), std::string::npos);
  EXPECT_EQ(read_csv(dir / "eval.csv"), eval);
  // Resuming a finished run changes nothing.
  req.resume = true;
  run_training(req);
  EXPECT_EQ(read_csv(dir / "eval.csv").size(), eval.size());
  // ...but a different config is refused.
  req.config["agent"]["scale"] = 0.5;
  EXPECT_NE(error_of([&] { run_training(req); }).find("different config"), std::string::npos);
  // A run made before a key existed (absent from its stored config) resumes with the key at its
  // default, and is refused with the key at any other value.
  json older = read_json_file(dir / "config.json");
  older["resolved"]["agent"].erase("scale");
  write_json_file(dir / "config.json", older);
  EXPECT_NE(error_of([&] { run_training(req); }).find("agent/scale"), std::string::npos);
  req.config["agent"]["scale"] = default_config(find_method("trivial"))["agent"]["scale"];
  EXPECT_NO_THROW(run_training(req));
  fs::remove_all(dir);
}

TEST(RunLoop, KilledAndResumedRunEndsWithTheSameEvalCsv) {
  const fs::path a = fresh_dir("uninterrupted"), b = fresh_dir("killed");
  const std::vector<std::string> base = {"train", "--method", "sac-state", "--env", "cheetah", "--preset", "smoke", "--seed", "7",
                                         "--threads", "1", "--set", "run.env_steps=3000", "--quiet"};
  auto with = [&](const std::vector<std::string>& extra) { return with_args(base, extra); };
  ASSERT_EQ(run_binary(with({"--out", a.string()})), 0);
  // Kill it with SIGKILL once it has written its second checkpoint.
  ASSERT_NO_FATAL_FAILURE(kill_at_checkpoint(with({"--out", b.string()}), b, {400, 500}, 30000));
  const json killed = read_json_file(b / "status.json");
  EXPECT_EQ(killed["state"], "running");
  // status.json carries the CPU seconds up to the checkpoint; the resumed run adds its own.
  ASSERT_TRUE(killed["cpu_s"].is_number());
  const double cpu_killed = killed["cpu_s"];
  EXPECT_GT(cpu_killed, 0.0);
  // Without --resume the directory is refused (exit 2); with it the run completes, here with
  // another checkpoint cadence (which a resume may change: the eval rows below stay the same).
  EXPECT_EQ(run_binary(with({"--out", b.string()})), 2);
  ASSERT_EQ(run_binary(with({"--out", b.string(), "--resume", "--set", "run.checkpoint_every=300"})), 0);
  EXPECT_EQ(read_json_file(b / "config.json")["resolved"]["run"]["checkpoint_every"], 300);
  // Both starts are recorded: the first from step 0, the resume from the killed checkpoint's.
  const json starts = read_json_file(b / "config.json")["starts"];
  ASSERT_EQ(starts.size(), 2u);
  EXPECT_EQ(starts[0]["env_step"], 0);
  EXPECT_TRUE(starts[1]["env_step"] == 400 || starts[1]["env_step"] == 500) << starts[1];
  EXPECT_EQ(starts[1]["threads"], 1);
  EXPECT_EQ(read_json_file(a / "config.json")["starts"].size(), 1u);
  const json finished = read_json_file(b / "status.json"), alone = read_json_file(a / "status.json");
  EXPECT_EQ(finished["state"], "finished");
  ASSERT_TRUE(finished["cpu_s"].is_number());
  EXPECT_GT(finished["cpu_s"].get<double>(), cpu_killed);
  // One thread: the loop's CPU is at most its wall time (plus the clocks' resolution).
  EXPECT_GT(alone["cpu_s"].get<double>(), 0.0);
  EXPECT_LE(alone["cpu_s"].get<double>(), alone["wall_s"].get<double>() + 0.05);
  const auto ra = eval_rows(a), rb = eval_rows(b);
  ASSERT_GT(ra.size(), 10u);
  EXPECT_EQ(ra, rb);
  EXPECT_EQ(read_csv(a / "camera.csv"), read_csv(b / "camera.csv"));
  EXPECT_EQ(read_csv(a / "eval_episodes.csv"), read_csv(b / "eval_episodes.csv"));  // each eval episode's return, once
  EXPECT_EQ(read_csv(a / "eval_episodes.csv").size(), 1 + (ra.size() - 1) * read_json_file(a / "config.json")["resolved"]["run"]["eval_episodes"].get<std::size_t>());
  fs::remove_all(a);
  fs::remove_all(b);
}

// eval --trace: one row per agent step of every episode (reward, camera, view error, the
// proprioceptive observation), whose rewards sum to the returns --json reports.
TEST(Eval, TraceHasEveryAgentStepAndItsRewardsSumToTheReturns) {
  const fs::path dir = fresh_dir("eval-trace");
  ASSERT_EQ(run_binary({"train", "--method", "sac-state", "--env", "cheetah", "--preset", "smoke", "--steps", "200", "--quiet", "--out", (dir / "run").string()}), 0);
  std::string out;
  ASSERT_EQ(sb::test::run_captured({"eval", "--run", (dir / "run").string(), "--episodes", "2", "--json", "--trace", (dir / "trace.csv").string()}, &out), 0);
  const json j = json::parse(out.substr(out.rfind('{')));
  const auto rows = read_csv(dir / "trace.csv");
  ASSERT_GT(rows.size(), 3u);
  EXPECT_EQ(std::vector<std::string>(rows[0].begin(), rows[0].begin() + 8),
            (std::vector<std::string>{"episode", "t", "reward", "camera_d", "camera_a", "camera_e", "view_error", "proprio_0"}));
  EXPECT_EQ(rows[0].size(), 7u + 17u);  // cheetah's 17 proprioceptive numbers
  std::vector<double> sums(2, 0.0);
  for (std::size_t i = 1; i < rows.size(); ++i) sums.at(std::stoi(rows[i][0])) += std::stod(rows[i][2]);
  EXPECT_EQ(rows[1][1], "1");
  EXPECT_EQ(rows.size(), 1u + 2u * std::stoul(rows.back()[1]));  // both episodes, every step
  for (int k = 0; k < 2; ++k) EXPECT_NEAR(sums[k], j["returns"][k].get<double>(), 1e-4 * (rows.size() - 1)) << k;  // 4-decimal rows
  fs::remove_all(dir);
}

// SENSOR keeps its episodes in RUN/episodes, written once as each ends; a checkpoint names how
// many it covers. Killed at a checkpoint, with what a kill during the next append leaves behind
// (a torn episode file past the checkpoint's count, a stray temporary), it resumes to the same
// eval.csv as an uninterrupted run, and no checkpoint carries the images.
TEST(RunLoop, SensorKilledDuringAnEpisodeAppendResumesExactly) {
  const fs::path a = fresh_dir("sensor-uninterrupted"), b = fresh_dir("sensor-killed"), demos = fresh_dir("sensor-demos");
  fs::create_directories(demos);
  sb::test::record_random_demos("walker", demos / "random.h5");
  const std::vector<std::string> base = {"train", "--method", "sensor", "--env", "walker", "--preset", "smoke", "--seed", "3",
                                         "--threads", "1", "--set", "run.env_steps=1000", "--demos", (demos / "random.h5").string(), "--quiet"};
  auto with = [&](const std::vector<std::string>& extra) { return with_args(base, extra); };
  ASSERT_EQ(run_binary(with({"--out", a.string()})), 0);
  ASSERT_NO_FATAL_FAILURE(kill_at_checkpoint(with({"--out", b.string()}), b, {400}, 60000));
  fs::path ckpt;
  for (const auto& e : fs::directory_iterator(b / "checkpoints")) ckpt = e.path();
  const long covered = std::stol(ckpt.filename().string().substr(4)) / 100;  // smoke episodes are 100 env steps
  {
    char name[64];
    std::snprintf(name, sizeof(name), "agent-%07ld.ep", covered);
    std::ofstream(b / "episodes" / name, std::ios::trunc) << "torn";
    std::snprintf(name, sizeof(name), "agent-%07ld.ep.tmp", covered + 1);
    std::ofstream(b / "episodes" / name, std::ios::trunc) << "torn";
  }
  EXPECT_LT(fs::file_size(ckpt / "agent_state.pt"), 100000u);  // counters and lengths, no images
  ASSERT_EQ(run_binary(with({"--out", b.string(), "--resume"})), 0);
  EXPECT_EQ(eval_rows(a), eval_rows(b));
  EXPECT_EQ(read_csv(a / "camera.csv"), read_csv(b / "camera.csv"));
  // A damaged episode file that the checkpoint does cover is a corrupt checkpoint: exit 2.
  std::ofstream(b / "episodes" / "agent-0000000.ep", std::ios::trunc) << "torn";
  EXPECT_EQ(run_binary(with({"--out", b.string(), "--resume", "--set", "run.env_steps=1200"})), 2);
  for (const auto& d : {a, b, demos}) fs::remove_all(d);
}

// bench-train's JSON: per-phase analytic FLOPs and GFLOP/s, the GEMM roof and the acting cost.
TEST(BenchTrain, JsonHasPhaseFlopsPeakAndActCost) {
  const std::string cmd = std::string(SB_BINARY) + " bench-train --method sensor --preset smoke --iters 2 --act-steps 5 --json 2>/dev/null";
  FILE* p = ::popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out, last;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, p)) out += buf;
  ASSERT_EQ(::pclose(p), 0) << out;
  std::istringstream lines(out);
  for (std::string l; std::getline(lines, l);)
    if (!l.empty()) last = l;
  const json j = json::parse(last);
  for (const char* k : {"ms_per_iteration", "act_ms", "peak_gflops", "peak_gflops_fp32", "peak_gflops_bf16", "world_model_flops",
                        "discriminator_flops", "actor_critic_flops", "world_model_gflops", "discriminator_gflops", "actor_critic_gflops"}) {
    ASSERT_TRUE(j.contains(k)) << k;
    EXPECT_GT(j[k].get<double>(), 0.0) << k;
  }
  EXPECT_EQ(j["peak_dtype"], "fp32");  // the smoke preset has no bf16 switch on
}

TEST(RunLoop, CorruptCheckpointIsAUsageError) {
  const fs::path dir = fresh_dir("corrupt");
  const std::vector<std::string> args = {"train", "--method", "sac-state", "--env", "walker", "--preset", "smoke", "--quiet", "--out", dir.string()};
  ASSERT_EQ(run_binary(args), 0);
  for (const auto& e : fs::directory_iterator(dir / "checkpoints")) std::ofstream(e.path() / "sac_policy.pt", std::ios::trunc) << "garbage";
  std::vector<std::string> resume = args;
  resume.push_back("--resume");
  EXPECT_EQ(run_binary(resume), 2);
  fs::remove_all(dir);
}

// A checkpoint file overwritten in place (same size, a few bytes changed: it may still load, and
// random bytes in an optimiser's moments diverge the run updates later) is refused on resume by
// the hash harness.json recorded for it: exit 2, one line naming the file.
TEST(RunLoop, CheckpointFileChangedInPlaceIsRefusedByItsHash) {
  const fs::path dir = fresh_dir("hash");
  const std::vector<std::string> args = {"train", "--method", "sac-state", "--env", "walker", "--preset", "smoke", "--quiet", "--out", dir.string()};
  ASSERT_EQ(run_binary(args), 0);
  for (const auto& e : fs::directory_iterator(dir / "checkpoints")) {
    std::fstream f(e.path() / "sac_actor_opt.pt", std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(fs::file_size(e.path() / "sac_actor_opt.pt") / 2));
    f.write("\x7f\x7f\x7f\x7f", 4);
  }
  std::string err;
  EXPECT_EQ(sb::test::run_binary_limited(sb::test::with_args(args, {"--resume"}), &err), 2);
  EXPECT_NE(err.find("sac_actor_opt.pt has changed since it was written"), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  fs::remove_all(dir);
}

// A short random-policy cheetah recording.
DemoRequest random_cheetah_demos(int episodes, int time_limit) {
  DemoRequest r;
  r.env = "cheetah";
  r.policy = "random";
  r.episodes = episodes;
  r.time_limit = time_limit;
  r.quiet = true;
  return r;
}

TEST(Datasets, RecordingTwiceGivesIdenticalBytes) {
  const fs::path dir = fresh_dir("record");
  fs::create_directories(dir);
  DemoRequest r = random_cheetah_demos(2, 20);
  r.view = "d5a60e-20";
  record_dataset(r, dir / "a.h5");
  record_dataset(r, dir / "b.h5");
  auto bytes = [](const fs::path& f) {
    std::ifstream in(f, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  EXPECT_EQ(bytes(dir / "a.h5"), bytes(dir / "b.h5"));
  const auto ds = sb::agents::read_dataset(dir / "a.h5");
  EXPECT_EQ(ds.info.view, "d5a60e-20");
  EXPECT_EQ(ds.info.policy, "random");
  ASSERT_EQ(ds.episodes.size(), 2u);
  EXPECT_EQ(ds.steps(), 10);  // 20 control steps at action repeat 2
  EXPECT_EQ(ds.episodes[0].camera[5], (sb::sim::Viewpoint{5, 60, -20}));
  EXPECT_FALSE(ds.episodes[0].images[0] == ds.episodes[1].images[0]);  // different episode seeds
  r.policy = "scripted";
  EXPECT_THROW(record_dataset(r, dir / "c.h5"), UsageError);
  fs::remove_all(dir);
}

// Recording runs on one thread but gives the caller its own count back: bench-train (and mi)
// set --threads first and record stand-in data after, and once ran every "2-thread" update on 1.
TEST(Datasets, RecordingLeavesTheCallersThreadCount) {
  const fs::path dir = fresh_dir("record-threads");
  fs::create_directories(dir);
  const DemoRequest r = random_cheetah_demos(1, 10);
  const int before = sb::agents::compute_threads();
  sb::agents::set_compute_threads(2);
  record_dataset(r, dir / "a.h5");
  EXPECT_EQ(sb::agents::compute_threads(), 2);
  sb::agents::set_compute_threads(before);
  fs::remove_all(dir);
}

// Far views show the floor's smallest mip levels; they once depended on heap bytes past the
// texture buffer (GL's 4-byte unpack alignment on 6-byte rows), so two processes rendered
// different pixels. Separate processes, because one process reuses its own heap.
TEST(Render, FarViewIsIdenticalAcrossProcesses) {
  const fs::path dir = fresh_dir("render");
  fs::create_directories(dir);
  std::vector<std::string> bytes;
  for (int k = 0; k < 3; ++k) {
    const fs::path out = dir / ("far" + std::to_string(k) + ".png");
    ASSERT_EQ(run_binary({"render", "--env", "cheetah", "--view", "d10a90e-10", "--steps", "3", "--frames", "3", "--policy", "zero", "--out", out.string()}), 0);
    std::ifstream in(out, std::ios::binary);
    bytes.emplace_back(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  EXPECT_FALSE(bytes[0].empty());
  EXPECT_EQ(bytes[0], bytes[1]);
  EXPECT_EQ(bytes[0], bytes[2]);
  fs::remove_all(dir);
}

namespace {

// stderr is exactly one line.
bool one_line(const std::string& err) { return !err.empty() && err.back() == '\n' && err.find('\n') == err.size() - 1; }

// eval.csv without its wall-clock column: what a resumed run must reproduce.
std::string eval_without_wall(const fs::path& file) {
  std::string out;
  for (const auto& row : read_csv(file)) {
    for (std::size_t i = 0; i < row.size(); ++i)
      if (i != 1) out += row[i] + ",";
    out += "\n";
  }
  return out;
}

}  // namespace

// A NaN in the learner's main loss (run.fault_nan_at_update) stops the run within that update:
// one line naming the loss and the env step, status.json failed with the same message, the
// checkpoint from before kept; --resume then goes on from it and ends where a clean run ends.
TEST(Faults, NonFiniteLossStopsTheRunAndResumeGoesOnFromTheLastGoodCheckpoint) {
  const fs::path clean = fresh_dir("nan-clean"), run = fresh_dir("nan-run");
  const std::vector<std::string> base = {"train", "--method", "trivial", "--env", "cheetah", "--preset", "smoke", "--quiet"};
  auto with = [&](const std::vector<std::string>& extra) { return sb::test::with_args(base, extra); };
  ASSERT_EQ(run_binary(with({"--out", clean.string()})), 0);
  std::string err;
  EXPECT_EQ(sb::test::run_binary_limited(with({"--out", run.string(), "--set", "run.fault_nan_at_update=25"}), &err), 1);
  EXPECT_TRUE(one_line(err)) << err;
  EXPECT_NE(err.find("bias is nan at update 25"), std::string::npos) << err;
  EXPECT_NE(err.find("diverged at env step 2"), std::string::npos) << err;  // the update after the step-200 checkpoint
  const json status = read_json_file(run / "status.json");
  EXPECT_EQ(status.at("state"), "failed");
  EXPECT_NE(status.at("error").get<std::string>().find("bias is nan"), std::string::npos);
  EXPECT_TRUE(fs::exists(run / "checkpoints/step200/harness.json"));
  ASSERT_EQ(run_binary(with({"--out", run.string(), "--resume"})), 0);
  EXPECT_EQ(read_json_file(run / "status.json").at("state"), "finished");
  EXPECT_EQ(eval_without_wall(run / "eval.csv"), eval_without_wall(clean / "eval.csv"));

  // SENSOR: the world-model loss, caught inside train(); the resumption may lower a learning rate.
  const fs::path sensor = fresh_dir("nan-sensor");
  const std::vector<std::string> s = {"train", "--method", "sensor", "--env", "cheetah", "--preset", "smoke", "--quiet", "--out", sensor.string()};
  auto s_with = [&](const std::vector<std::string>& extra) { return sb::test::with_args(s, extra); };
  EXPECT_EQ(sb::test::run_binary_limited(s_with({"--set", "run.fault_nan_at_update=5"}), &err), 1);
  EXPECT_TRUE(one_line(err)) << err;
  EXPECT_NE(err.find("model_loss is nan at update 5"), std::string::npos) << err;
  EXPECT_EQ(read_json_file(sensor / "status.json").at("state"), "failed");
  EXPECT_EQ(run_binary(s_with({"--resume", "--set", "agent.gamma=0.9"})), 2);  // other keys still may not change on resume
  EXPECT_EQ(run_binary(s_with({"--resume", "--set", "agent.model_lr=1e-4"})), 0);
  EXPECT_EQ(read_json_file(sensor / "status.json").at("state"), "finished");
  EXPECT_EQ(read_json_file(sensor / "config.json").at("resolved").at("agent").at("model_lr"), 1e-4);
  fs::remove_all(clean), fs::remove_all(run), fs::remove_all(sensor);
}

// A checkpoint that hits a file-size limit (a full disk) part-way: exit 2 with one line, the
// previous checkpoint intact; once the limit is gone, --resume finishes the run as a clean one.
TEST(Faults, CheckpointWriteFailingPartWayKeepsThePreviousOneAndResumes) {
  const fs::path clean = fresh_dir("disk-clean"), run = fresh_dir("disk-run");
  const std::vector<std::string> base = {"train", "--method", "sensor", "--env", "cheetah", "--preset", "smoke", "--quiet"};
  auto with = [&](const std::vector<std::string>& extra) { return sb::test::with_args(base, extra); };
  // SENSOR's eps schedule depends on the budget, so the clean run also goes 200 steps, then 400.
  ASSERT_EQ(run_binary(with({"--out", clean.string(), "--steps", "200"})), 0);
  ASSERT_EQ(run_binary(with({"--out", clean.string(), "--resume"})), 0);
  ASSERT_EQ(run_binary(with({"--out", run.string(), "--steps", "200"})), 0);
  const std::string model_before = slurp(run / "checkpoints/step200/world_model.pt");
  // 200 kB: the episodes (~135 kB each) and the logs fit, the model's optimiser state (~630 kB) does not.
  std::string err;
  EXPECT_EQ(sb::test::run_binary_limited(with({"--out", run.string(), "--resume"}), &err, 200 * 1024), 2);
  EXPECT_TRUE(one_line(err)) << err;
  EXPECT_NE(err.find("cannot write the checkpoint at env step"), std::string::npos) << err;
  EXPECT_NE(err.find("is intact"), std::string::npos) << err;
  EXPECT_TRUE(fs::exists(run / "checkpoints/step200/harness.json"));
  EXPECT_EQ(slurp(run / "checkpoints/step200/world_model.pt"), model_before);
  for (const auto& e : fs::directory_iterator(run / "checkpoints")) EXPECT_EQ(e.path().filename(), "step200");  // no half-written one left
  ASSERT_EQ(run_binary(with({"--out", run.string(), "--resume"})), 0);
  EXPECT_EQ(eval_without_wall(run / "eval.csv"), eval_without_wall(clean / "eval.csv"));
  fs::remove_all(clean), fs::remove_all(run);
}

// An --out that cannot be created (its parent is a file; as a user, a read-only directory) is
// bad input: exit 2, one line, nothing else written.
TEST(Faults, UncreatableRunDirectoryIsBadInput) {
  const fs::path root = fresh_dir("uncreatable");
  fs::create_directories(root);
  { std::ofstream(root / "file") << "x"; }
  std::string err;
  EXPECT_EQ(sb::test::run_binary_limited({"train", "--method", "trivial", "--env", "cheetah", "--preset", "smoke", "--quiet", "--out",
                                          (root / "file" / "run").string()}, &err), 2);
  EXPECT_TRUE(one_line(err)) << err;
  EXPECT_NE(err.find("cannot create the run directory"), std::string::npos) << err;
  fs::remove_all(root);
}

// A config value the learner rejects (here a SensorConfig key of `dreamer`, which needs no data)
// is bad input: exit 2, one line naming the key, and no run directory left behind.
TEST(Faults, RejectedConfigValueLeavesNoRunDirectory) {
  const fs::path root = fresh_dir("rejected-config");
  std::string err;
  EXPECT_EQ(sb::test::run_binary_limited({"train", "--method", "dreamer", "--env", "cheetah", "--preset", "smoke", "--quiet", "--set",
                                          "agent.sensor_expl_noise_axes=[0.5,0.5]", "--out", (root / "run").string()}, &err), 2);
  EXPECT_TRUE(one_line(err)) << err;
  EXPECT_NE(err.find("agent.sensor_expl_noise_axes"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(root / "run"));
  fs::remove_all(root);
}

// The shipped state experts (exported before the expert learner moved onto the shared SAC
// core) still load and act exactly as when they were shipped: every episode's return of their
// 10-episode evaluation (results/experts/<env>-eval10.json) again, to 1e-9.
TEST(Experts, ShippedExpertsScoreAsTheirShippedEvaluation) {
  for (const std::string env : {"cheetah", "walker"}) {
    const fs::path weights = experts_dir() / (env + ".pt");
    const json shipped = json::parse(sb::test::slurp(experts_dir() / (env + "-eval10.json")));
    const std::string cmd = std::string(SB_BINARY) + " eval --method sac-state --checkpoint " + weights.string() + " --env " + env +
                            " --episodes 10 --json 2>/dev/null";
    FILE* pipe = ::popen(cmd.c_str(), "r");
    ASSERT_NE(pipe, nullptr);
    std::string out, last;
    char buf[4096];
    while (std::fgets(buf, sizeof buf, pipe)) out += buf;
    ASSERT_EQ(::pclose(pipe), 0) << env;
    std::istringstream lines(out);
    for (std::string line; std::getline(lines, line);)
      if (!line.empty()) last = line;
    const json now = json::parse(last);
    ASSERT_EQ(now["returns"].size(), shipped["returns"].size()) << env;
    for (std::size_t i = 0; i < shipped["returns"].size(); ++i)
      EXPECT_NEAR(now["returns"][i].get<double>(), shipped["returns"][i].get<double>(), 1e-9) << env << " episode " << i;
  }
}

// The preset screen's figure of return against core-hours: the x column divided by --x-divide;
// a non-positive divisor is bad input.
TEST(Plot, XDivideScalesTheAxisAndRefusesANonPositiveDivisor) {
  const fs::path dir = fresh_dir("plot-x-divide");
  fs::create_directories(dir);
  std::ofstream(dir / "eval.csv") << "env_step,wall_s,return_mean,return_std\n0,0,1,0.5\n10000,3600,5,1\n20000,7200,9,1\n";
  const std::vector<std::string> base = {"plot", "--runs", dir.string(), "--x", "wall_s", "--xlabel", "core-hours", "--out", (dir / "p.png").string()};
  ASSERT_EQ(sb::test::run_binary(sb::test::with_args(base, {"--x-divide", "3600"})), 0);
  const cv::Mat hours = cv::imread((dir / "p.png").string());
  ASSERT_FALSE(hours.empty());
  ASSERT_EQ(sb::test::run_binary(base), 0);  // the same curve over 0..7200: other tick labels
  EXPECT_FALSE(cv::norm(hours, cv::imread((dir / "p.png").string()), cv::NORM_L1) == 0.0);
  std::string err;
  EXPECT_EQ(sb::test::run_binary_limited(sb::test::with_args(base, {"--x-divide", "0"}), &err), 2);
  EXPECT_TRUE(one_line(err)) << err;
  EXPECT_NE(err.find("--x-divide"), std::string::npos) << err;
  fs::remove_all(dir);
}

// The legend sits in headroom above the data and is drawn last: no curve crosses it, not even
// an expert line at the top of the range (the campaign's curves had it running through the box).
TEST(Plot, LegendHidesNoCurveAndNoCurveCrossesIt) {
  sb::bench::Plot plot;
  const cv::Scalar ours(180, 119, 31), expert(40, 39, 214);
  plot.series.push_back({"ours", {0, 5, 10}, {0, 60, 100}, {}, false, ours});
  plot.series.push_back({"expert", {0, 10}, {100, 100}, {}, true, expert});
  const cv::Mat img = plot.render(640, 400);
  // Plot::render's layout: area from x 70 to 620 and from y 44; two labels in a box 150 px
  // wide (short labels) and 8 + 16 * 2 px high, the sample lines from x 470 to 495.
  const int box_left = 620 - 150 - 6, box_bottom = 44 + 8 + 16 * 2, sample_left = 468, sample_right = 497;
  auto near = [&](const cv::Vec3b& p, const cv::Scalar& c) {
    return std::abs(p[0] - c[0]) + std::abs(p[1] - c[1]) + std::abs(p[2] - c[2]) < 60;
  };
  int crossings = 0;
  for (int y = 44; y < box_bottom; ++y)
    for (int x = box_left; x < 620; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      if ((near(p, ours) || near(p, expert)) && (x < sample_left || x > sample_right)) ++crossings;
    }
  EXPECT_EQ(crossings, 0) << "curve pixels inside the legend box";
  int expert_row = -1;  // the expert line's row at the left edge, clear of the legend
  for (int y = 44; y < 350 && expert_row < 0; ++y)
    if (near(img.at<cv::Vec3b>(y, 72), expert)) expert_row = y;
  EXPECT_GE(expert_row, box_bottom) << "the expert line runs at the legend's height";
}

// `sensorbench mi` (paper Sec. 3.2): one row per agent view, the expert view itself among them
// at gap 0; a parameter that is not d, a or e, and a value outside the sensor range, are bad input.
// view-probe: one row per view with D's scores of the same expert states, from a trained run's
// newest checkpoint; bad parameters, a run without a checkpoint and a method without a
// discriminator exit 2 with one line.
TEST(ViewProbe, ScoresTheSameStatesFromEachViewAndRefusesBadInput) {
  const fs::path dir = fresh_dir("view-probe");
  const fs::path run = dir / "sensor";
  ASSERT_EQ(sb::test::run_binary({"train", "--method", "sensor", "--env", "cheetah", "--preset", "smoke", "--quiet", "--out", run.string()}), 0);
  const std::vector<std::string> base = {"view-probe", "--run", run.string(), "--episodes", "1", "--quiet", "--out", (dir / "probe").string()};
  ASSERT_EQ(sb::test::run_binary(sb::test::with_args(base, {"--vary", "a", "--values", "60", "90"})), 0);
  const auto rows = read_csv(dir / "probe" / "view-probe-a-expert.csv");
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0], (std::vector<std::string>{"env", "method", "checkpoint_env_steps", "policy", "vary", "value", "view", "view_error", "episodes",
                                               "pairs", "d_mean", "d_std", "logit_mean", "imagine_steps", "real_d_at_end",
                                               "imagined_d_from_expert", "expert_real_d_at_end", "imagined_d_to_expert", "away_fraction",
                                               "home_fraction", "imagined_d_still_from_expert", "imagined_d_still_at_view",
                                               "away_fraction_net", "home_fraction_net", "pixel_mse_real_gap", "pixel_mse_still",
                                               "pixel_mse_home", "pixel_home_fraction"}));
  EXPECT_EQ(rows[1][6], "d3a60e-45");
  EXPECT_EQ(rows[2][6], "d3a90e-45");
  EXPECT_EQ(rows[2][7], "0.0000");
  EXPECT_EQ(rows[1][2], "400");
  EXPECT_EQ(rows[1][9], "50");  // one 100-step episode at action repeat 2: 50 pairs
  const double d60 = std::stod(rows[1][10]), d90 = std::stod(rows[2][10]);
  EXPECT_GT(d60, 0.0);
  EXPECT_LT(d60, 1.0);
  EXPECT_NE(d60, d90);  // the same states from another camera score differently
  EXPECT_EQ(rows[1][13], "30");  // 30 degrees of azimuth at 1 degree per full-speed step
  EXPECT_EQ(rows[2][13], "0");
  for (int c : {14, 15, 16, 17}) EXPECT_GT(std::stod(rows[1][c]), 0.0) << c;
  // The fractions follow from the row's own scores (away: from the expert view's mean D, which the
  // expert-view row's d_mean is) and are empty at the expert view.
  const auto num = [&](int r, int c) { return std::stod(rows[r][c]); };
  if (!rows[1][19].empty()) {
    EXPECT_NEAR(num(1, 19), (num(1, 17) - num(1, 10)) / (num(1, 16) - num(1, 10)), 2e-3 / std::abs(num(1, 16) - num(1, 10)));
  }
  if (!rows[1][18].empty()) {
    EXPECT_NEAR(num(1, 18), (num(1, 15) - num(2, 10)) / (num(1, 14) - num(2, 10)), 2e-3 / std::abs(num(1, 14) - num(2, 10)));
  }
  EXPECT_EQ(rows[2][18], "");
  EXPECT_EQ(rows[2][19], "");
  // The still-camera control: a D score, and the net fractions subtract it from the move's end.
  for (int c : {20, 21}) EXPECT_GT(num(1, c), 0.0) << c;
  EXPECT_EQ(rows[2][20], "");  // no steps at the expert view: nothing imagined
  if (!rows[1][22].empty()) {
    EXPECT_NEAR(num(1, 22), (num(1, 15) - num(1, 20)) / (num(1, 14) - num(2, 10)), 2e-3 / std::abs(num(1, 14) - num(2, 10)));
  }
  if (!rows[1][23].empty()) {
    EXPECT_NEAR(num(1, 23), (num(1, 17) - num(1, 21)) / (num(1, 16) - num(1, 10)), 2e-3 / std::abs(num(1, 16) - num(1, 10)));
  }
  EXPECT_EQ(rows[2][22], "");
  EXPECT_EQ(rows[2][23], "");
  // In pixels: the real frames of the two views differ, and the fraction follows from the errors.
  for (int c : {24, 25, 26}) EXPECT_GT(num(1, c), 0.0) << c;
  EXPECT_NEAR(num(1, 27), 1.0 - num(1, 26) / num(1, 25), 1e-3 / num(1, 25));
  for (int c : {24, 25, 26, 27}) EXPECT_EQ(rows[2][c], "") << c;
  EXPECT_TRUE(fs::exists(dir / "probe" / "view-probe-a-expert-frames.png"));
  // A rerun gives the same bytes (the posterior draws are seeded).
  ASSERT_EQ(sb::test::run_binary({"view-probe", "--run", run.string(), "--episodes", "1", "--quiet", "--out", (dir / "again").string(), "--vary", "a",
                                  "--values", "60", "90"}),
            0);
  EXPECT_EQ(slurp(dir / "again" / "view-probe-a-expert.csv"), slurp(dir / "probe" / "view-probe-a-expert.csv"));
  EXPECT_TRUE(fs::exists(dir / "probe" / "view-probe-a-expert.png"));
  const fs::path dreamer = dir / "dreamer";
  ASSERT_EQ(sb::test::run_binary({"train", "--method", "dreamer", "--env", "cheetah", "--preset", "smoke", "--steps", "200", "--quiet", "--out", dreamer.string()}), 0);
  fs::create_directories(dir / "empty");
  fs::copy_file(run / "config.json", dir / "empty" / "config.json");
  for (const auto& bad : std::vector<std::vector<std::string>>{{"--vary", "x"},
                                                               {"--vary", "d", "--values", "11"},
                                                               {"--policy", "agent"},
                                                               {"--episodes", "0"}}) {
    std::string err;
    EXPECT_EQ(sb::test::run_binary_limited(sb::test::with_args(base, bad), &err), 2) << bad[1];
    EXPECT_TRUE(one_line(err)) << err;
  }
  for (const fs::path& other : {dir / "empty", dreamer, dir / "missing"}) {
    std::string err;
    EXPECT_EQ(sb::test::run_binary_limited({"view-probe", "--run", other.string(), "--episodes", "1", "--values", "3", "--quiet"}, &err), 2) << other;
    EXPECT_TRUE(one_line(err)) << err;
  }
  fs::remove_all(dir);
}

TEST(Mi, WritesOneRowPerAgentViewAndRefusesBadParameters) {
  const fs::path dir = fresh_dir("mi");
  const std::vector<std::string> base = {"mi", "--env", "cheetah", "--episodes", "1", "--stride", "50", "--mine-steps", "5",
                                         "--train-steps", "0", "--quiet", "--out", dir.string()};
  ASSERT_EQ(sb::test::run_binary(sb::test::with_args(base, {"--vary", "d", "--values", "3", "6"})), 0);
  const auto rows = read_csv(dir / "mi-cheetah-d.csv");
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0], (std::vector<std::string>{"env", "vary", "value", "view", "view_gap", "mi_bits", "mi_bits_std", "mine_train_bits", "pairs",
                                               "disentangail_return", "disentangail_env_steps"}));
  EXPECT_EQ(rows[1][3], "d3a90e-45");
  EXPECT_EQ(rows[1][4], "0.0000");
  EXPECT_EQ(rows[2][3], "d6a90e-45");
  EXPECT_EQ(rows[2][8], "22");  // 2 policies x 1 episode x 11 kept observations (501 at stride 50)
  EXPECT_TRUE(fs::exists(dir / "mi-cheetah-d.png"));
  for (const auto& bad : std::vector<std::vector<std::string>>{{"--vary", "x"}, {"--vary", "e", "--values", "10"}}) {
    std::string err;
    EXPECT_EQ(sb::test::run_binary_limited(sb::test::with_args(base, bad), &err), 2) << bad[1];
    EXPECT_TRUE(one_line(err)) << err;
  }
  fs::remove_all(dir);
}
