// BC is offline: it never learns from its own episodes, only from (image_t, action_{t+1}) pairs
// of the expert dataset (action t+1 is the one the expert took after seeing image t). It runs
// through the same harness loop so that it is evaluated like every other method: with a fixed
// camera at the run's start view.
#include "baselines/bc/bc.hpp"

#include "agents/dataset.hpp"
#include "agents/nn.hpp"
#include "agents/world_model/world_model.hpp"

namespace sb::baselines {

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

struct BcConfig {
  json encoder;
  int units = 400, batch_size = 64;
  double lr = 3e-4;
};

json default_encoder() {
  const json wm = agents::wm::to_json(agents::wm::WorldModelConfig{});
  return {{"encoder", wm["encoder"]}, {"depth", wm["depth"]}, {"embed", wm["embed"]}};
}

struct BcNetImpl : torch::nn::Module {
  agents::wm::ConvEncoder encoder{nullptr};
  torch::nn::Sequential head{nullptr};
  BcNetImpl(const json& enc, int units) {
    agents::wm::WorldModelConfig c;
    c.encoder = enc.at("encoder");
    c.depth = enc.at("depth");
    c.embed = enc.at("embed");
    encoder = register_module("encoder", agents::wm::ConvEncoder(c));
    head = register_module("head", torch::nn::Sequential(torch::nn::Linear(encoder->out_dims, units), torch::nn::Tanh(), torch::nn::Linear(units, units),
                                                         torch::nn::Tanh(), torch::nn::Linear(units, 6), torch::nn::Tanh()));
    agents::wm::glorot_init(*this);
  }
  torch::Tensor forward(const torch::Tensor& images_uint8) { return head->forward(encoder->forward(agents::wm::preprocess(images_uint8))); }
};
TORCH_MODULE(BcNet);

class Bc final : public agents::Learner {
 public:
  explicit Bc(const agents::LearnerContext& ctx)
      : cfg_{ctx.config.at("encoder"), ctx.config.at("units"), ctx.config.at("batch_size"), ctx.config.at("lr")},
        net_(cfg_.encoder, cfg_.units),
        opt_(net_->parameters(), torch::optim::AdamOptions(cfg_.lr)),
        demos_(ctx.data.expert_demos) {
    if (!demos_.empty()) load_pairs();  // evaluation alone needs no data
  }

  void load_pairs() {
    const agents::Dataset ds = agents::read_dataset(demos_);
    std::vector<torch::Tensor> imgs, acts;
    for (const auto& ep : ds.episodes)
      for (std::size_t t = 0; t + 1 < ep.images.size(); ++t) {
        imgs.push_back(agents::nn::image_tensor(ep.images[t]));
        torch::Tensor a = torch::empty({6});
        for (int k = 0; k < 6; ++k) a[k] = ep.actions[t + 1].motor[k];
        acts.push_back(a);
      }
    images_ = torch::stack(imgs);
    actions_ = torch::stack(acts);
  }

  void begin_episode(const sim::Observation&, bool) override {}
  sim::Action act(const sim::Observation& obs, bool) override {
    torch::NoGradGuard no_grad;
    const torch::Tensor a = net_->forward(agents::nn::image_tensor(obs.image).unsqueeze(0));
    sim::Action out;
    for (int k = 0; k < 6; ++k) out.motor[k] = a[0][k].item<double>();
    return out;
  }
  void observe(const sim::Observation&, const sim::Action&, const sim::Step&) override {}
  agents::Scalars train(int updates, const agents::TrainProgress&) override {
    if (!images_.defined()) throw agents::DatasetError("bc needs expert demonstrations");
    double sum = 0.0;
    for (int u = 0; u < updates; ++u) {
      const torch::Tensor idx = torch::randint(images_.size(0), {cfg_.batch_size}, torch::kLong);
      const torch::Tensor loss = torch::mse_loss(net_->forward(images_.index_select(0, idx)), actions_.index_select(0, idx));
      opt_.zero_grad();
      loss.backward();
      opt_.step();
      sum += loss.item<double>();
    }
    return {{"bc_loss", sum / updates}};
  }
  void save(const fs::path& dir) const override {
    agents::nn::save_atomic(net_, dir / "bc.pt");
    agents::nn::save_atomic(opt_, dir / "bc_opt.pt");
    agents::nn::save_tensors(dir / "bc_state.pt", {{"torch_rng", agents::nn::torch_rng_state()}});
  }
  void load(const fs::path& dir) override {
    torch::load(net_, (dir / "bc.pt").string());
    torch::load(opt_, (dir / "bc_opt.pt").string());
    agents::nn::restore_torch_rng(agents::nn::load_tensors(dir / "bc_state.pt", {"torch_rng"})["torch_rng"]);
  }
  void export_policy(const fs::path& file) const override { agents::nn::save_atomic(net_, file); }
  void import_policy(const fs::path& file) override { torch::load(net_, file.string()); }

 private:
  BcConfig cfg_;
  BcNet net_;
  torch::optim::Adam opt_;
  fs::path demos_;
  torch::Tensor images_, actions_;
};

}  // namespace

agents::MethodInfo bc_method() {
  agents::MethodInfo m;
  m.name = "bc";
  m.summary = "behaviour cloning from expert-view images (conv encoder + 3 tanh linear layers), fixed camera";
  m.needs = {.images = true, .active_camera = false};
  m.needs_expert_demos = true;
  m.defaults = [] {
    BcConfig c;
    return json{{"run", {{"train_every", 1000}, {"updates_per_train", 100}}},
                {"agent", {{"encoder", default_encoder()}, {"units", c.units}, {"batch_size", c.batch_size}, {"lr", c.lr}}}};
  };
  m.make = [](const agents::LearnerContext& ctx) { return std::make_unique<Bc>(ctx); };
  return m;
}

}  // namespace sb::baselines
