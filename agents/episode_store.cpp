#include "agents/episode_store.hpp"

#include "agents/learner.hpp"

#include <zlib.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <numeric>
#include <stdexcept>
#include <string>

namespace sb::agents {

namespace fs = std::filesystem;

namespace {

constexpr char kMagic[8] = {'S', 'B', 'E', 'P', 'I', 'S', '0', '1'};

std::int64_t count(const std::vector<std::int64_t>& shape) {
  return std::accumulate(shape.begin(), shape.end(), std::int64_t{1}, std::multiplies<>());
}

// Bytes of one frame (one step along the first axis), the stride of the delta coding.
std::size_t frame_bytes(const StoredEpisode& ep) {
  return ep.image_shape.empty() || ep.image_shape[0] == 0 ? ep.images.size() : ep.images.size() / ep.image_shape[0];
}

template <typename T>
void put(std::string& out, const T& v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof(T));
}

void put_shape(std::string& out, const std::vector<std::int64_t>& shape) {
  put(out, static_cast<std::int64_t>(shape.size()));
  for (auto d : shape) put(out, d);
}

struct Reader {
  const std::string& data;
  std::size_t pos = 0;
  const fs::path& file;
  void need(std::size_t n) const {
    if (pos + n > data.size()) throw std::runtime_error("episode file '" + file.string() + "' is truncated");
  }
  template <typename T>
  T get() {
    need(sizeof(T));
    T v;
    std::memcpy(&v, data.data() + pos, sizeof(T));
    pos += sizeof(T);
    return v;
  }
  std::vector<std::int64_t> shape() {
    const auto rank = get<std::int64_t>();
    if (rank < 0 || rank > 8) throw std::runtime_error("episode file '" + file.string() + "' is damaged (bad shape)");
    std::vector<std::int64_t> s(rank);
    for (auto& d : s) {
      d = get<std::int64_t>();
      if (d < 0 || d > (1LL << 32)) throw std::runtime_error("episode file '" + file.string() + "' is damaged (bad shape)");
    }
    return s;
  }
};

}  // namespace

fs::path EpisodeStore::file(const std::string& pool, long index) const {
  char name[64];
  std::snprintf(name, sizeof(name), "%s-%07ld.ep", pool.c_str(), index);
  return dir_ / name;
}

void EpisodeStore::write(const std::string& pool, long index, const StoredEpisode& ep) const {
  if (count(ep.image_shape) != static_cast<std::int64_t>(ep.images.size()) ||
      count(ep.action_shape) != static_cast<std::int64_t>(ep.actions.size()))
    throw std::invalid_argument("EpisodeStore::write: shapes do not match the data");
  // Delta along the first axis (byte-wise, mod 256): frame t is stored as frame t - frame t-1.
  const std::size_t frame = frame_bytes(ep);
  std::vector<std::uint8_t> delta(ep.images.size());
  for (std::size_t i = 0; i < ep.images.size(); ++i)
    delta[i] = static_cast<std::uint8_t>(ep.images[i] - (i >= frame ? ep.images[i - frame] : 0));
  uLongf packed_size = compressBound(delta.size());
  std::vector<Bytef> packed(packed_size);
  if (compress2(packed.data(), &packed_size, delta.data(), delta.size(), 1) != Z_OK)
    throw std::runtime_error("episode store: deflate failed");
  std::string out(kMagic, sizeof(kMagic));
  put_shape(out, ep.image_shape);
  put_shape(out, ep.action_shape);
  put(out, static_cast<std::int64_t>(packed_size));
  out.append(reinterpret_cast<const char*>(packed.data()), packed_size);
  out.append(reinterpret_cast<const char*>(ep.actions.data()), ep.actions.size() * sizeof(float));
  put(out, static_cast<std::uint32_t>(crc32(0, reinterpret_cast<const Bytef*>(out.data()), out.size())));

  fs::create_directories(dir_);
  const fs::path final_file = file(pool, index), tmp = final_file.string() + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    f.write(out.data(), static_cast<std::streamsize>(out.size()));
    f.close();
    if (!f) {
      fs::remove(tmp);
      throw StorageError("cannot write episode file '" + tmp.string() + "' (disk full or not writable?)");
    }
  }
  fs::rename(tmp, final_file);
}

StoredEpisode EpisodeStore::read(const std::string& pool, long index) const {
  const fs::path f = file(pool, index);
  std::ifstream in(f, std::ios::binary);
  if (!in) throw std::runtime_error("episode file '" + f.string() + "' is missing");
  const std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (data.size() < sizeof(kMagic) + 4 || std::memcmp(data.data(), kMagic, sizeof(kMagic)) != 0)
    throw std::runtime_error("episode file '" + f.string() + "' is not an episode file or is truncated");
  std::uint32_t stored_crc;
  std::memcpy(&stored_crc, data.data() + data.size() - 4, 4);
  if (stored_crc != static_cast<std::uint32_t>(crc32(0, reinterpret_cast<const Bytef*>(data.data()), data.size() - 4)))
    throw std::runtime_error("episode file '" + f.string() + "' is damaged (checksum mismatch)");
  Reader r{data, sizeof(kMagic), f};
  StoredEpisode ep;
  ep.image_shape = r.shape();
  ep.action_shape = r.shape();
  const auto packed_size = r.get<std::int64_t>();
  if (packed_size < 0) throw std::runtime_error("episode file '" + f.string() + "' is damaged");
  r.need(static_cast<std::size_t>(packed_size));
  ep.images.resize(count(ep.image_shape));
  uLongf size = ep.images.size();
  if (uncompress(ep.images.data(), &size, reinterpret_cast<const Bytef*>(data.data() + r.pos), packed_size) != Z_OK || size != ep.images.size())
    throw std::runtime_error("episode file '" + f.string() + "' is damaged (bad image data)");
  r.pos += packed_size;
  const std::size_t frame = frame_bytes(ep);
  for (std::size_t i = frame; i < ep.images.size(); ++i) ep.images[i] = static_cast<std::uint8_t>(ep.images[i] + ep.images[i - frame]);
  ep.actions.resize(count(ep.action_shape));
  r.need(ep.actions.size() * sizeof(float) + 4);
  std::memcpy(ep.actions.data(), data.data() + r.pos, ep.actions.size() * sizeof(float));
  return ep;
}

}  // namespace sb::agents
