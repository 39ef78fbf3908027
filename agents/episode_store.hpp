// Finished episodes kept on disk once, one file each, so that a checkpoint stores only how many
// episodes it covers (weights and counters are small; the replay is not). Images are delta-coded
// along time and deflated: consecutive 64x64 renders differ in few bytes. Files are written under
// a temporary name and renamed, so a kill mid-append leaves at most a stray ".tmp" that nothing
// reads; an episode file past a checkpoint's count is simply rewritten when the resumed run
// finishes that episode again.
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

namespace sb::agents {

struct StoredEpisode {
  std::vector<std::int64_t> image_shape;  // e.g. [T, 64, 64, 3]
  std::vector<std::uint8_t> images;       // row-major, uint8
  std::vector<std::int64_t> action_shape; // e.g. [T, 9]
  std::vector<float> actions;
};

class EpisodeStore {
 public:
  EpisodeStore() = default;
  explicit EpisodeStore(std::filesystem::path dir) : dir_(std::move(dir)) {}
  bool enabled() const { return !dir_.empty(); }
  const std::filesystem::path& dir() const { return dir_; }
  std::filesystem::path file(const std::string& pool, long index) const;
  // Writes episode `index` of `pool` (e.g. "agent"), replacing any older file of that index.
  void write(const std::string& pool, long index, const StoredEpisode& episode) const;
  // Throws std::runtime_error naming the file if it is missing, truncated or damaged.
  StoredEpisode read(const std::string& pool, long index) const;

 private:
  std::filesystem::path dir_;
};

}  // namespace sb::agents
