#include "benchmarks/harness/trivial_learner.hpp"

#include <cmath>
#include <fstream>

#include "benchmarks/harness/usage_error.hpp"

namespace sb::bench {

namespace {

class TrivialLearner final : public agents::Learner {
 public:
  explicit TrivialLearner(const agents::LearnerContext& ctx) : rng_(ctx.seed), scale_(ctx.config.at("scale")) {}
  void begin_episode(const sim::Observation&, bool) override {}
  sim::Action act(const sim::Observation&, bool deterministic) override {
    sim::Action a;
    for (double& m : a.motor) m = deterministic ? bias_ : std::clamp(bias_ + scale_ * rng_.uniform(-1, 1), -1.0, 1.0);
    return a;
  }
  void observe(const sim::Observation&, const sim::Action&, const sim::Step& s) override {
    reward_sum_ += s.reward;
    ++count_;
  }
  agents::Scalars train(int updates, const agents::TrainProgress& progress) override {
    if (count_ == 0) return {};
    for (int u = 0; u < updates; ++u) {
      bias_ = 0.9 * bias_ + 0.1 * std::tanh(reward_sum_ / count_ - 0.5);
      if (++updates_ == progress.fault_nan_at_update) bias_ = std::nan("");  // run.fault_nan_at_update
      if (!std::isfinite(bias_)) throw agents::NonFiniteError("bias is nan at update " + std::to_string(updates_));
    }
    return {{"bias", bias_}, {"mean_reward", reward_sum_ / count_}};
  }
  void save(const std::filesystem::path& dir) const override {
    std::ofstream out(dir / "trivial.txt");
    const auto s = rng_.state();
    out.precision(17);
    out << bias_ << " " << reward_sum_ << " " << count_ << " " << s[0] << " " << s[1] << " " << s[2] << " " << s[3] << " " << updates_ << "\n";
    out.close();
    if (!out) throw UsageError("cannot write '" + (dir / "trivial.txt").string() + "' (disk full or file too large?)");
  }
  void load(const std::filesystem::path& dir) override {
    std::ifstream in(dir / "trivial.txt");
    std::array<std::uint64_t, 4> s{};
    if (!(in >> bias_ >> reward_sum_ >> count_ >> s[0] >> s[1] >> s[2] >> s[3])) throw UsageError("corrupt checkpoint '" + (dir / "trivial.txt").string() + "'");
    rng_.set_state(s);
    if (!(in >> updates_)) updates_ = 0;  // absent in checkpoints from before the update count
  }
  void export_policy(const std::filesystem::path& file) const override {
    std::ofstream out(file);
    out.precision(17);
    out << bias_ << "\n";
  }
  void import_policy(const std::filesystem::path& file) override {
    std::ifstream in(file);
    if (!(in >> bias_)) throw UsageError("corrupt policy file '" + file.string() + "'");
  }

 private:
  sim::Rng rng_;
  double scale_;
  double bias_ = 0.0, reward_sum_ = 0.0;
  long count_ = 0, updates_ = 0;
};

}  // namespace

agents::MethodInfo trivial_method() {
  agents::MethodInfo m;
  m.name = "trivial";
  m.summary = "harness test learner (no network): random actions around a learned bias";
  m.needs = {.images = false, .active_camera = false};
  m.defaults = [] { return nlohmann::json{{"run", {{"train_every", 100}, {"updates_per_train", 3}}}, {"agent", {{"scale", 1.0}}}}; };
  m.make = [](const agents::LearnerContext& ctx) { return std::make_unique<TrivialLearner>(ctx); };
  return m;
}

}  // namespace sb::bench
