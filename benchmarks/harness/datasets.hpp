// Demonstration and prior datasets: recording them, and finding or building the ones a run
// needs (cached under data/).
#pragma once

#include <array>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "agents/learner.hpp"
#include "sim/image.hpp"
#include "sim/viewpoint.hpp"

namespace sb::bench {

struct DemoRequest {
  std::string env;
  std::string view = "d3a90e-45";
  int episodes = 10;
  std::string policy = "expert";       // expert | random
  std::filesystem::path expert;        // expert weights (default results/experts/<env>.pt)
  std::uint64_t seed = 0;
  int action_repeat = 2;
  int time_limit = 1000;
  int image_size = 64;
  int supersample = 1;
  std::string lookat = "torso";        // torso | com
  std::array<double, 3> sensor_scale{1.0, 1.0, 1.0};
  bool quiet = false;
};

// What a cached dataset's name is keyed on: every setting that changes its pixels or actions
// (env, policy, view, episodes, seed, time limit, action repeat, image size, supersampling,
// look-at, sensor scale), a fingerprint of the renderer (a hash of one frame it draws with
// these settings, so a changed renderer or OSMesa never reuses an old file) and of the expert
// (its weights' hash and a hash of its action on that frame's state). 16 hex digits.
std::string dataset_cache_key(const DemoRequest& request);

// Records a dataset (agents/dataset.hpp schema) deterministically; returns the mean return.
double record_dataset(const DemoRequest& request, const std::filesystem::path& out);

// The states of the request's trajectories (its policy, the camera at request.view), every
// `stride`-th observation of each episode, each rendered from every one of `views`: frames[v][i]
// for all v show the same physics state (`sensorbench mi`).
std::vector<std::vector<sim::Image>> render_states_from_views(const DemoRequest& request, const std::vector<sim::Viewpoint>& views, int stride);

// The request that records data the way a run with `config` sees it (its sim settings and time
// limit), for `policy` with the camera at `view`.
DemoRequest demo_request_for(const nlohmann::json& config, const std::string& policy, const std::string& view, bool quiet);
// The request's episodes in memory, images from request.view. The states do not depend on the
// view (the policies act on proprioception or at random, with the same seeds), so two requests
// that differ only in their view give the same states seen from two cameras (`view-probe`).
std::vector<agents::Episode> record_episodes(const DemoRequest& request);

std::filesystem::path data_dir();      // $SENSORBENCH_DATA or <source>/data
std::filesystem::path experts_dir();   // <source>/results/experts
std::filesystem::path default_expert(const std::string& env);

// The datasets `method` needs for a run with `config`: `demos` when given, else cached files
// under data/, built when missing or stale.
agents::DataPaths prepare_datasets(const agents::MethodInfo& method, const nlohmann::json& config, const std::string& demos, bool quiet);

// Trains the resolved `config` into `dir` with the cached datasets its method needs, going on
// from dir's newest checkpoint when dir already holds a run (matrix cells, tune trials and mi's
// short runs are restarted unattended; `train` asks for --resume instead).
void train_or_resume(const nlohmann::json& config, const std::filesystem::path& dir, bool quiet);

}  // namespace sb::bench
