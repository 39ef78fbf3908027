#include "agents/sac/replay.hpp"

#include <algorithm>
#include <cstring>
#include <stdexcept>

#include "agents/nn.hpp"

namespace sb::agents::sac {

namespace {

std::int64_t* longs(const torch::Tensor& t) { return t.data_ptr<std::int64_t>(); }

void check_positions(const torch::Tensor& pos) {
  if (pos.dim() != 1 || pos.scalar_type() != torch::kInt64) throw std::invalid_argument("replay positions must be a 1-d int64 tensor");
}

}  // namespace

Replay::Replay(const ReplaySpec& spec) : spec_(spec) {
  if (spec.capacity < 2) throw std::invalid_argument("replay capacity must be at least 2");
  if (spec.max_stack < 1) throw std::invalid_argument("replay max_stack must be at least 1");
  if (spec.action_dims != sim::kMotorDims && spec.action_dims != sim::kMotorDims + sim::kSensorDims)
    throw std::invalid_argument("replay action_dims must be 6 (motor) or 9 (motor + sensor)");
  reserve(std::min<long>(spec.capacity, 1024));
}

void Replay::reserve(long slots) {
  slots = std::min(slots, spec_.capacity);
  if (slots <= allocated_) return;
  // Only grows before the ring wraps, so physical rows equal logical positions here.
  auto grow = [&](torch::Tensor& t, std::vector<long> row_shape, torch::ScalarType type) {
    std::vector<long> shape{slots};
    shape.insert(shape.end(), row_shape.begin(), row_shape.end());
    torch::Tensor bigger = torch::zeros(shape, type);
    if (allocated_ > 0) bigger.narrow(0, 0, allocated_).copy_(t.narrow(0, 0, allocated_));
    t = bigger;
  };
  const long s = spec_.image_size;
  grow(frames_, s > 0 ? std::vector<long>{s, s, 3} : std::vector<long>{0}, torch::kUInt8);
  grow(proprio_, {spec_.proprio_dims}, torch::kFloat);
  grow(action_, {spec_.action_dims}, torch::kFloat);
  grow(reward_, {}, torch::kFloat);
  grow(episode_, {}, torch::kInt64);
  grow(step_, {}, torch::kInt64);
  grow(terminal_, {}, torch::kUInt8);
  allocated_ = slots;
}

long Replay::oldest() const { return std::max<long>(0, total_ - spec_.capacity); }
long Replay::size() const { return total_ - oldest(); }

long Replay::transitions() const {
  // Every stored observation but each episode's last has a successor; counting episodes
  // inside the window would need a scan, and this is only a readiness check, so an
  // estimate from below is enough: the newest slot, and one per episode in the window.
  const long first_episode = size() > 0 ? episode_[slot(oldest())].item<std::int64_t>() : 0;
  return std::max<long>(0, size() - (next_episode_ - first_episode));
}

void Replay::put_observation(const sim::Observation& obs) {
  if (total_ >= allocated_ && allocated_ < spec_.capacity) reserve(std::max<long>(2 * allocated_, total_ + 1));
  const long r = slot(total_);
  if (spec_.image_size > 0) {
    const long bytes = static_cast<long>(spec_.image_size) * spec_.image_size * 3;
    if (obs.image.width != spec_.image_size || obs.image.height != spec_.image_size || static_cast<long>(obs.image.rgb.size()) != bytes)
      throw std::invalid_argument("replay expects " + std::to_string(spec_.image_size) + "x" + std::to_string(spec_.image_size) + " RGB frames");
    std::memcpy(frames_[r].data_ptr<std::uint8_t>(), obs.image.rgb.data(), bytes);
  }
  if (static_cast<int>(obs.proprio.size()) != spec_.proprio_dims)
    throw std::invalid_argument("replay expects proprio of size " + std::to_string(spec_.proprio_dims) + ", got " + std::to_string(obs.proprio.size()));
  float* p = proprio_[r].data_ptr<float>();
  for (int i = 0; i < spec_.proprio_dims; ++i) p[i] = static_cast<float>(obs.proprio[i]);
  action_[r].zero_();
  reward_[r] = 0.0f;
  terminal_[r] = 0;
}

void Replay::start_episode(const sim::Observation& first) {
  put_observation(first);
  const long r = slot(total_);
  episode_[r] = next_episode_;
  step_[r] = 0;
  ++total_;
  ++next_episode_;
  open_ = true;
}

void Replay::append(const sim::Action& action, double reward, const sim::Observation& next, bool terminal) {
  if (!open_) throw std::logic_error("replay: append() outside an episode (call start_episode first)");
  const long prev = slot(total_ - 1);
  float* a = action_[prev].data_ptr<float>();
  for (int i = 0; i < sim::kMotorDims; ++i) a[i] = static_cast<float>(action.motor[i]);
  if (spec_.action_dims > sim::kMotorDims)
    for (int i = 0; i < sim::kSensorDims; ++i) a[sim::kMotorDims + i] = static_cast<float>(action.sensor[i]);
  reward_[prev] = static_cast<float>(reward);
  const std::int64_t episode = episode_[prev].item<std::int64_t>(), step = step_[prev].item<std::int64_t>();
  put_observation(next);
  const long r = slot(total_);
  episode_[r] = episode;
  step_[r] = step + 1;
  terminal_[r] = terminal ? 1 : 0;
  ++total_;
  if (terminal) open_ = false;
}

void Replay::add_dataset(const Dataset& ds) {
  for (const auto& ep : ds.episodes) {
    const std::size_t n = ep.actions.size();
    if (n == 0) continue;
    if (ep.proprio.size() != n || (spec_.image_size > 0 && ep.images.size() != n))
      throw std::invalid_argument("dataset episode has inconsistent lengths");
    auto obs_at = [&](std::size_t t) {
      sim::Observation o;
      if (spec_.image_size > 0) o.image = ep.images[t];
      o.proprio.assign(ep.proprio[t].begin(), ep.proprio[t].end());
      return o;
    };
    start_episode(obs_at(0));
    for (std::size_t t = 1; t < n; ++t) append(ep.actions[t], ep.rewards[t], obs_at(t), false);
    open_ = false;
  }
}

std::unique_ptr<Replay> replay_of_dataset(const Dataset& dataset, ReplaySpec spec) {
  long observations = 0;
  for (const auto& ep : dataset.episodes) observations += static_cast<long>(ep.actions.size());
  spec.capacity = std::max(observations, 2L);
  auto replay = std::make_unique<Replay>(spec);
  replay->add_dataset(dataset);
  return replay;
}

bool Replay::has_history(long pos) const {
  const long back = std::min<long>(step_[slot(pos)].item<std::int64_t>(), spec_.max_stack - 1);
  return pos - back >= oldest();
}

ReplayBatch Replay::sample(int batch_size, int n, sim::Rng& rng) const {
  if (n < 1) throw std::invalid_argument("n-step must be at least 1");
  if (size() < 2) throw std::logic_error("replay: sample() with fewer than two observations");
  const long lo = oldest(), count = size();
  const std::int64_t* ep = longs(episode_);
  const std::int64_t* st = longs(step_);
  torch::Tensor pos = torch::empty({batch_size, n + 1}, torch::kInt64);
  torch::Tensor steps = torch::empty({batch_size}, torch::kInt64);
  torch::Tensor not_terminal = torch::empty({batch_size}, torch::kFloat);
  std::int64_t* pp = longs(pos);
  const std::uint8_t* term = terminal_.data_ptr<std::uint8_t>();
  for (int b = 0; b < batch_size; ++b) {
    long p = 0;
    for (int tries = 0;; ++tries) {
      if (tries > 100000) throw std::logic_error("replay: no transition to sample");
      p = lo + static_cast<long>(rng.uniform() * count);
      if (p + 1 >= total_ || ep[slot(p + 1)] != ep[slot(p)]) continue;  // an episode's last observation
      const long back = std::min<long>(st[slot(p)], spec_.max_stack - 1);
      if (p - back >= lo) break;
    }
    int m = 0;
    pp[b * (n + 1)] = p;
    for (int i = 1; i <= n; ++i) {
      const long q = p + i;
      if (m == i - 1 && q < total_ && ep[slot(q)] == ep[slot(p)]) m = i;
      pp[b * (n + 1) + i] = p + m;
    }
    longs(steps)[b] = m;
    not_terminal.data_ptr<float>()[b] = term[slot(p + m)] ? 0.0f : 1.0f;
  }
  ReplayBatch batch;
  batch.pos = pos;
  batch.steps = steps;
  batch.reward_mask = (torch::arange(n, torch::kInt64).unsqueeze(0) < steps.unsqueeze(1)).to(torch::kFloat);
  batch.not_terminal = not_terminal;
  batch.action = actions(pos.select(1, 0).contiguous());
  batch.n = n;
  return batch;
}

torch::Tensor Replay::sample_positions(int count, sim::Rng& rng, int min_step) const {
  if (size() < 1) throw std::logic_error("replay: sample_positions() on an empty replay");
  const long lo = oldest(), n = size();
  const std::int64_t* st = longs(step_);
  torch::Tensor out = torch::empty({count}, torch::kInt64);
  for (int b = 0; b < count; ++b) {
    for (int tries = 0;; ++tries) {
      if (tries > 100000) throw std::logic_error("replay: no observation to sample");
      const long p = lo + static_cast<long>(rng.uniform() * n);
      const long back = std::min<long>(st[slot(p)], spec_.max_stack - 1);
      if (st[slot(p)] < min_step || p - back < lo) continue;
      longs(out)[b] = p;
      break;
    }
  }
  return out;
}

torch::Tensor Replay::advance(const torch::Tensor& pos, int offset) const {
  check_positions(pos);
  if (offset < 0) throw std::invalid_argument("replay advance() takes offsets >= 0");
  const torch::Tensor p = pos.contiguous();
  torch::Tensor out = torch::empty_like(p);
  const std::int64_t* ep = longs(episode_);
  for (long b = 0; b < p.size(0); ++b) {
    const long start = longs(p)[b];
    long q = start;
    while (q - start < offset && q + 1 < total_ && ep[slot(q + 1)] == ep[slot(start)]) ++q;
    longs(out)[b] = q;
  }
  return out;
}

torch::Tensor Replay::frames(const torch::Tensor& pos, int stack) const {
  check_positions(pos);
  if (spec_.image_size == 0) throw std::logic_error("replay stores no frames");
  if (stack < 1 || stack > spec_.max_stack)
    throw std::invalid_argument("frame stack " + std::to_string(stack) + " outside [1, max_stack " + std::to_string(spec_.max_stack) + "]");
  const torch::Tensor p = pos.contiguous();
  const long B = p.size(0);
  torch::Tensor rows = torch::empty({B * stack}, torch::kInt64);
  const std::int64_t* st = longs(step_);
  for (long b = 0; b < B; ++b) {
    const long q = longs(p)[b];
    if (q < oldest() || q >= total_) throw std::out_of_range("replay position outside the stored window");
    for (int k = 0; k < stack; ++k) {
      const long back = std::min<long>(stack - 1 - k, st[slot(q)]);  // before t = 0: the first frame again
      longs(rows)[b * stack + k] = slot(std::max(q - back, oldest()));
    }
  }
  const long s = spec_.image_size;
  return frames_.index_select(0, rows).view({B, stack, s, s, 3});
}

torch::Tensor Replay::proprio(const torch::Tensor& pos) const { return proprio_.index_select(0, pos.remainder(spec_.capacity)); }
torch::Tensor Replay::actions(const torch::Tensor& pos) const { return action_.index_select(0, pos.remainder(spec_.capacity)); }
torch::Tensor Replay::rewards(const torch::Tensor& pos) const { return reward_.index_select(0, pos.remainder(spec_.capacity)); }
torch::Tensor Replay::steps_in_episode(const torch::Tensor& pos) const { return step_.index_select(0, pos.remainder(spec_.capacity)); }

void Replay::save(const std::filesystem::path& file) const {
  const long rows = std::min(total_, spec_.capacity);
  const torch::Tensor meta = torch::tensor({spec_.capacity, static_cast<long>(spec_.image_size), static_cast<long>(spec_.proprio_dims),
                                            static_cast<long>(spec_.action_dims), static_cast<long>(spec_.max_stack), total_, next_episode_,
                                            open_ ? 1L : 0L},
                                           torch::kInt64);
  nn::save_tensors(file, {{"meta", meta},
                                  {"frames", frames_.narrow(0, 0, rows)},
                                  {"proprio", proprio_.narrow(0, 0, rows)},
                                  {"action", action_.narrow(0, 0, rows)},
                                  {"reward", reward_.narrow(0, 0, rows)},
                                  {"episode", episode_.narrow(0, 0, rows)},
                                  {"step", step_.narrow(0, 0, rows)},
                                  {"terminal", terminal_.narrow(0, 0, rows)}});
}

void Replay::load(const std::filesystem::path& file) {
  auto t = nn::load_tensors(file, {"meta", "frames", "proprio", "action", "reward", "episode", "step", "terminal"});
  const torch::Tensor meta = t["meta"];
  if (meta.numel() != 8 || meta[0].item<long>() != spec_.capacity || meta[1].item<long>() != spec_.image_size ||
      meta[2].item<long>() != spec_.proprio_dims || meta[3].item<long>() != spec_.action_dims || meta[4].item<long>() != spec_.max_stack)
    throw std::invalid_argument("replay file '" + file.string() + "' was saved with a different replay spec");
  const long total = meta[5].item<long>();
  const long rows = std::min(total, spec_.capacity);
  for (const char* key : {"frames", "proprio", "action", "reward", "episode", "step", "terminal"})
    if (t[key].size(0) != rows) throw std::invalid_argument("replay file '" + file.string() + "' is inconsistent (" + key + ")");
  allocated_ = 0;
  reserve(std::max<long>(rows, 1));
  frames_.narrow(0, 0, rows).copy_(t["frames"]);
  proprio_.narrow(0, 0, rows).copy_(t["proprio"]);
  action_.narrow(0, 0, rows).copy_(t["action"]);
  reward_.narrow(0, 0, rows).copy_(t["reward"]);
  episode_.narrow(0, 0, rows).copy_(t["episode"]);
  step_.narrow(0, 0, rows).copy_(t["step"]);
  terminal_.narrow(0, 0, rows).copy_(t["terminal"]);
  total_ = total;
  next_episode_ = meta[6].item<long>();
  open_ = meta[7].item<long>() != 0;
}

}  // namespace sb::agents::sac
