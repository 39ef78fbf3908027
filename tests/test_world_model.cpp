// The world model's building blocks: module shapes, the transposed convolutions computed as
// phase convolutions, bf16 conv stacks and dense products, the analytic FLOP counts, and the
// batched sequence filter against its step-by-step form.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <tuple>
#include <vector>

#include "agents/nn.hpp"
#include "agents/world_model/world_model.hpp"

using namespace sb;

TEST(WorldModel, ShapesThroughEveryModule) {
  for (const char* encoder : {"paper", "vmail"}) {
    agents::wm::WorldModelConfig c;
    c.encoder = encoder;
    c.depth = 8;
    c.embed = 64;
    agents::wm::WorldModel model(c);
    const torch::Tensor images = torch::randint(0, 256, {2, 5, 64, 64, 3}, torch::kUInt8);
    const torch::Tensor x = agents::wm::preprocess(images);
    EXPECT_EQ(x.sizes(), (std::vector<long>{10, 3, 64, 64}));
    EXPECT_LE(x.max().item<double>(), 0.5);
    const torch::Tensor e = model->encoder->forward(x);
    EXPECT_EQ(e.size(1), std::string(encoder) == "paper" ? 64 : 8 * 8 * 2 * 2);  // vmail: 2x2x(8 depth)
    const auto obs = model->observe(e.reshape({2, 5, -1}), torch::zeros({2, 5, 9}));
    EXPECT_EQ(obs.post_feat.sizes(), (std::vector<long>{2, 5, 230}));
    EXPECT_EQ(obs.flat_post.feat().sizes(), (std::vector<long>{10, 230}));
    EXPECT_EQ(model->decoder->forward(obs.post_feat.flatten(0, 1)).sizes(), (std::vector<long>{10, 3, 64, 64}));
    const auto loss = model->loss(images, torch::zeros({2, 5, 9}));
    EXPECT_TRUE(std::isfinite(loss.total.item<double>()));
    EXPECT_GE(loss.total.item<double>(), 3.0);  // free nats floor on the KL term
  }
  agents::wm::WorldModelConfig paper;
  EXPECT_EQ(agents::wm::WorldModel(paper)->encoder->out_dims, 1024);  // 2304 -> linear -> 1024
  paper.encoder = "vmail";
  EXPECT_EQ(agents::wm::WorldModel(paper)->encoder->out_dims, 1024);  // 2x2x256
  agents::wm::WorldModelConfig dec;
  dec.depth = 4;
  dec.decoupled = true;
  agents::wm::WorldModel two(dec);
  EXPECT_EQ(two->feat_dims(), 460);
  EXPECT_EQ(two->rssms.size(), 2u);
  EXPECT_EQ(two->rssms[0]->img_in->options.in_features(), 30 + 6);  // motor RSSM: a^z
  EXPECT_EQ(two->rssms[1]->img_in->options.in_features(), 30 + 3);  // sensor RSSM: a^c
}

TEST(WorldModel, TransposedConvAsConvMatchesConvTranspose2d) {
  namespace F = torch::nn::functional;
  torch::manual_seed(3);
  for (const auto& [k, h, channels_last] : std::vector<std::tuple<long, long, bool>>{{5, 1, false}, {5, 5, true}, {6, 13, false}, {6, 30, true}, {4, 7, false}}) {
    torch::Tensor x = torch::randn({3, 6, h, h});
    if (channels_last) x = x.contiguous(torch::MemoryFormat::ChannelsLast);
    const torch::Tensor w = torch::randn({6, 4, k, k}, torch::requires_grad()), b = torch::randn({4}, torch::requires_grad());
    const torch::Tensor x1 = x.clone().requires_grad_(), x2 = x.clone().requires_grad_();
    const torch::Tensor ref = F::conv_transpose2d(x1, w, F::ConvTranspose2dFuncOptions().bias(b).stride(2));
    const torch::Tensor got = agents::wm::conv_transpose2d_as_conv(x2, w, b, 2);
    ASSERT_EQ(got.sizes(), ref.sizes()) << "k " << k << " h " << h;
    EXPECT_TRUE(torch::allclose(got, ref, 1e-4, 1e-4)) << "k " << k << " h " << h;
    const torch::Tensor probe = torch::randn_like(ref);
    const auto g_ref = torch::autograd::grad({(ref * probe).sum()}, {x1, w, b});
    const auto g_got = torch::autograd::grad({(got * probe).sum()}, {x2, w, b});
    for (int i = 0; i < 3; ++i) EXPECT_TRUE(torch::allclose(g_got[i], g_ref[i], 1e-3, 1e-3)) << "gradient " << i << " k " << k << " h " << h;
  }
}

TEST(WorldModel, Bf16ConvStacksGiveNearlyTheFp32Outputs) {
  const torch::Tensor images = torch::randint(0, 256, {2, 6, 64, 64, 3}, torch::kUInt8), actions = torch::rand({2, 6, 9});
  const torch::Tensor feat = torch::randn({4, 230});
  std::vector<torch::Tensor> embeds, recons;
  std::vector<double> losses;
  for (bool bf16 : {false, true}) {
    agents::wm::WorldModelConfig c;
    c.depth = 8;
    c.embed = 64;
    c.bf16 = bf16;
    torch::manual_seed(11);  // same weights, same sampling noise
    agents::wm::WorldModel model(c);
    const auto l = model->loss(images, actions);
    losses.push_back(l.total.item<double>());
    embeds.push_back(model->encoder->forward(agents::wm::preprocess(images)));
    recons.push_back(model->decoder->forward(feat));
    EXPECT_EQ(embeds.back().scalar_type(), torch::kFloat);
    EXPECT_EQ(recons.back().scalar_type(), torch::kFloat);
    for (const auto& g : torch::autograd::grad({l.total}, model->decoder->parameters())) EXPECT_EQ(g.scalar_type(), torch::kFloat);
  }
  // bf16 has 8 mantissa bits: outputs differ (so it is in effect) but by a few parts per thousand.
  for (const auto* pair : {&embeds, &recons}) {
    const double scale = (*pair)[0].abs().max().item<double>(), diff = ((*pair)[1] - (*pair)[0]).abs().max().item<double>();
    EXPECT_GT(diff, 0.0) << "bf16 had no effect";
    EXPECT_LT(diff, 0.05 * scale);
  }
  EXPECT_NEAR(losses[1], losses[0], 0.001 * std::abs(losses[0]));
}

// agent.bf16_matmul's mechanism: inside a scope, products of >= 64 rows run in bf16 (close to
// fp32, not equal, fp32 out), smaller ones stay exactly fp32; an MLP chain likewise; without
// autograd a one-row product is a matrix-vector product with the same result.
TEST(Nn, Bf16MatmulScopeChangesOnlyLargeProducts) {
  torch::manual_seed(1);
  torch::nn::Sequential net = agents::nn::mlp(40, {64, 64}, 8, agents::nn::Act::kELU);
  const torch::Tensor big = torch::randn({128, 40}), small = torch::randn({8, 40});
  const torch::Tensor ref_big = net->forward(big), ref_small = net->forward(small);
  {
    agents::nn::Bf16MatmulScope on(true);
    const torch::Tensor got_big = agents::nn::mlp_forward(net, big), got_small = agents::nn::mlp_forward(net, small);
    EXPECT_EQ(got_big.scalar_type(), torch::kFloat);
    EXPECT_FALSE(torch::equal(got_big, ref_big));  // bf16 really ran
    EXPECT_LT((got_big - ref_big).abs().max().item<double>(), 0.05 * ref_big.abs().max().item<double>());
    EXPECT_TRUE(torch::allclose(got_small, ref_small, 1e-6, 1e-6));  // under 64 rows: fp32
  }
  EXPECT_TRUE(torch::allclose(agents::nn::mlp_forward(net, big), ref_big, 1e-6, 1e-6));  // the scope has ended
  torch::NoGradGuard no_grad;
  const torch::Tensor row = small.narrow(0, 0, 1);
  EXPECT_TRUE(torch::allclose(agents::nn::mlp_forward(net, row), net->forward(row), 1e-5, 1e-6));
}

// nn::elu must be torch::elu: in values, gradients and the second-order gradients of a gradient
// penalty, in fp32 and bf16, also where the activations are transposed views.
TEST(Nn, EluMatchesTorchEluThroughSecondOrderGradients) {
  for (const auto dtype : {torch::kFloat, torch::kBFloat16}) {
    for (const bool transposed : {false, true}) {
      torch::manual_seed(3);
      const torch::Tensor w1 = torch::randn({3, 24, 16}), w2 = torch::randn({3, 16, 1}), input = torch::randn({3, 40, 24});
      // With `act` as the activation: the output, its gradients (w1, w2, input) and the gradient
      // of a penalty on those with respect to w1 and w2.
      const auto penalty_grads = [&](const std::function<torch::Tensor(const torch::Tensor&)>& act) {
        const torch::Tensor a = w1.clone().requires_grad_(), b = w2.clone().requires_grad_();
        const torch::Tensor x = (transposed ? input.transpose(0, 1).contiguous().transpose(0, 1) : input).requires_grad_();
        torch::Tensor h = torch::bmm(x.to(dtype), a.to(dtype));
        if (transposed) h = h.transpose(1, 2).contiguous().transpose(1, 2);
        const torch::Tensor out = torch::bmm(act(h), b.to(dtype)).to(torch::kFloat);
        const auto g = torch::autograd::grad({out.sum()}, {a, b, x}, {}, true, true);
        const torch::Tensor penalty = g[0].pow(2).sum() + g[1].pow(2).sum() + g[2].pow(2).sum();
        const auto gg = torch::autograd::grad({penalty}, {a, b});
        return std::vector<torch::Tensor>{out, g[0], g[1], g[2], gg[0], gg[1]};
      };
      const auto ours = penalty_grads([](const torch::Tensor& t) { return agents::nn::elu(t); });
      const auto theirs = penalty_grads([](const torch::Tensor& t) { return torch::elu(t); });
      // Values and first-order gradients to the bit; the second-order ones to rounding (autograd sums
      // their contributions in another order through the custom node: measured 3e-8 relative).
      for (std::size_t i = 0; i < ours.size(); ++i) {
        const std::string what = "tensor " + std::to_string(i) + (dtype == torch::kFloat ? " fp32" : " bf16") + (transposed ? " transposed" : "");
        if (i < 4) EXPECT_TRUE(torch::equal(ours[i], theirs[i])) << what;
        else EXPECT_TRUE(torch::allclose(ours[i], theirs[i], 1e-6, 1e-6 * theirs[i].abs().max().item<double>())) << what;
      }
    }
  }
  torch::NoGradGuard no_grad;  // outside autograd it is torch::elu itself
  const torch::Tensor x = torch::randn({5, 7});
  EXPECT_TRUE(torch::equal(agents::nn::elu(x), torch::elu(x)));
}

// The analytic FLOP counts bench-train divides by, checked by hand for a depth-4 model.
TEST(WorldModel, AnalyticFlopsByHand) {
  agents::wm::WorldModelConfig c;
  c.depth = 4;
  c.embed = 32;
  agents::wm::WorldModel model(c);
  // Encoder: 3->4 k4 to 31x31, 4->8 k4 to 14x14, 8->8 k4 to 6x6, then 288 -> 32; 2 per multiply-add.
  EXPECT_DOUBLE_EQ(model->encoder_flops(1), 2.0 * (4 * 3 * 16 * 961 + 8 * 4 * 16 * 196 + 8 * 8 * 16 * 36 + 288 * 32));
  // Decoder: 230 -> 128, then transposed convs 128->16 k5 on 1x1, 16->8 k5 on 5x5, 8->4 k6 on 13x13, 4->3 k6 on 30x30.
  EXPECT_DOUBLE_EQ(model->decoder_flops(2), 2 * 2.0 * (230 * 128 + 128 * 16 * 25 + 16 * 8 * 25 * 25 + 8 * 4 * 36 * 169 + 4 * 3 * 36 * 900));
  // Prior step: img_in (30 + 9 -> 200), GRU (3 x 200 x (200 + 200)), img_out, img_dist; posterior adds obs_out, obs_dist.
  const double img = 2.0 * (39 * 200 + 600 * 200 + 600 * 200 + 200 * 200 + 200 * 60);
  EXPECT_DOUBLE_EQ(model->img_step_flops(3), 3 * img);
  EXPECT_DOUBLE_EQ(model->obs_step_flops(1), img + 2.0 * ((200 + 32) * 200 + 200 * 60));
}

TEST(WorldModel, DecoderMatchesItsConvTranspose2dModules) {
  // The decoder computes its first layer (on a 1x1 input) as a matrix product and the rest as
  // phase convolutions: it must equal running its own ConvTranspose2d modules.
  agents::wm::WorldModelConfig c;
  c.depth = 4;
  agents::wm::WorldModel model(c);
  const torch::Tensor feat = torch::randn({3, model->feat_dims()});
  torch::Tensor ref = model->decoder->fc->forward(feat).reshape({3, model->decoder->width, 1, 1});
  ref = model->decoder->deconvs->forward(ref);
  const torch::Tensor got = model->decoder->forward(feat);
  ASSERT_EQ(got.sizes(), ref.sizes());
  EXPECT_TRUE(torch::allclose(got, ref, 1e-4, 1e-5)) << (got - ref).abs().max().item<double>();
}

TEST(WorldModel, SequenceFilterMatchesStepByStep) {
  // observe() filters a whole sequence with its input layers batched over time: it must equal
  // obs_step applied step by step with the same random draws.
  agents::wm::WorldModelConfig c;
  c.depth = 4;
  c.embed = 32;
  agents::wm::WorldModel model(c);
  const torch::Tensor embed = torch::randn({2, 6, 32}), action = torch::rand({2, 6, 9}) * 2 - 1;
  torch::manual_seed(5);
  const auto seq = model->observe(embed, action);
  torch::manual_seed(5);
  agents::wm::LatentState s = model->initial(2);
  for (long t = 0; t < 6; ++t) {
    s = model->obs_step(s, action.select(1, t), embed.select(1, t));
    EXPECT_TRUE(torch::allclose(seq.post_feat.select(1, t), s.feat(), 1e-4, 1e-5)) << "step " << t;
  }
  // The acting filter's posterior (no prior sample) equals obs_step's, means taken.
  agents::wm::LatentState a = model->initial(2), b = model->initial(2);
  for (long t = 0; t < 6; ++t) {
    a = model->obs_step(a, action.select(1, t), embed.select(1, t), nullptr, false);
    b = model->posterior_step(b, action.select(1, t), embed.select(1, t), false);
    EXPECT_TRUE(torch::allclose(a.feat(), b.feat(), 1e-5, 1e-6)) << "step " << t;
  }
}
