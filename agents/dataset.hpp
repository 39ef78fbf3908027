// Episode datasets in HDF5 (expert demonstrations and random-policy prior data).
//
// Schema (version 1), E episodes of T agent steps, images H x W:
//   /images          uint8   [E, T+1, H, W, 3]  observation t (t = 0 is the reset frame)
//   /motor_actions   float32 [E, T+1, 6]        the action that produced observation t (row 0 = 0)
//   /sensor_actions  float32 [E, T+1, 3]        camera action that produced observation t (expert: 0)
//   /rewards         float32 [E, T+1]           reward of the step that produced observation t (row 0 = 0)
//   /proprio         float32 [E, T+1, P]        DMC proprioceptive state at observation t
//   /camera          float32 [E, T+1, 3]        camera (d, a, e) at observation t
//   /returns         float32 [E]                episode returns
// Attributes on the root: schema_version (int), env, view, policy ("expert" | "random"),
// action_repeat, time_limit, seed, commit, expert_weights_fnv1a64 (hex, "" for random).
// This is V-MAIL's storage convention: action[t] produced image[t].
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "sim/env.hpp"

namespace sb::agents {

struct DatasetError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct DatasetInfo {
  std::string env, view, policy, commit, expert_hash;
  int action_repeat = 2, time_limit = 1000;
  std::uint64_t seed = 0;
};

struct Episode {
  std::vector<sim::Image> images;          // T+1 (empty images when the dataset has none)
  std::vector<sim::Action> actions;        // T+1, row 0 zero
  std::vector<float> rewards;              // T+1
  std::vector<std::vector<float>> proprio; // T+1
  std::vector<sim::Viewpoint> camera;      // T+1
  double episode_return() const;
};

struct Dataset {
  DatasetInfo info;
  int image_size = 64;
  std::vector<Episode> episodes;
  int steps() const { return episodes.empty() ? 0 : static_cast<int>(episodes.front().actions.size()) - 1; }
};

// Writes episodes one at a time into a temporary file, renamed into place by close().
class DatasetWriter {
 public:
  DatasetWriter(const std::filesystem::path& file, const DatasetInfo& info, int episodes, int steps, int image_size, int proprio_size);
  ~DatasetWriter();
  void add(const Episode& episode);
  void close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Reads and validates the whole file; throws DatasetError naming the file and the problem.
Dataset read_dataset(const std::filesystem::path& file);
// Only the attributes (cheap), for cache checks; throws DatasetError.
DatasetInfo read_dataset_info(const std::filesystem::path& file);

// FNV-1a 64-bit hash of a file's bytes, as 16 hex digits.
std::string file_fnv1a64(const std::filesystem::path& file);

}  // namespace sb::agents
