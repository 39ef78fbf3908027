// `sensorbench view-probe`: does a trained run's discriminator prefer the expert's view on real
// observations? The same states (the expert's or a random policy's trajectories, recorded with
// the run's sim settings) are rendered from views that move one camera parameter away from the
// expert's (3, 90, -45); each episode is filtered through the run's world model and scored by its
// discriminators (the ensemble's mean). Scores that peak at the expert view are a signal a camera
// could climb on real data; a flat or tilted profile puts the camera's failure in D, before any
// imagination (issue 15). Beside it, the same question in the run's imagination, where the
// sensor policy learns: from posterior states at the expert view, the model imagines the camera
// moving to each view (at full speed, the episode's motor actions), and from each view back to
// the expert's; D scores where imagination ends, against D on the real states there. A control
// imagines the same number of steps with the camera held still, from both starts: D drifts in
// imagination whatever the camera does (its negatives are imagined states), and the *_net
// fractions count only what the move adds to that drift. In pixels, the same question without D:
// the decoder's image where the imagined way home ends, against the real expert-view frame of
// that step, beside the imagined still camera's (pixel_home_fraction = 1 - their ratio of mean
// squared errors); a figure shows one such step per view.
// Writes OUT/view-probe-<vary>-<policy>.csv and .png (default OUT: RUN/view-probe).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <memory>

#include "agents/dataset.hpp"
#include "agents/runtime.hpp"
#include "benchmarks/cli/commands.hpp"
#include "benchmarks/harness/config.hpp"
#include "benchmarks/harness/csv.hpp"
#include "benchmarks/harness/datasets.hpp"
#include "benchmarks/harness/image_io.hpp"
#include "benchmarks/harness/run_loop.hpp"
#include "benchmarks/harness/usage_error.hpp"
#include "benchmarks/harness/user_input.hpp"
#include "benchmarks/report/plot.hpp"
#include "benchmarks/report/report.hpp"

namespace sb::bench {

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

constexpr int kStride = 10;  // imagination starts every 10th step of an episode

struct ViewProbeOptions {
  std::string run, vary = "d", policy = "expert", out;
  std::vector<double> values;
  int episodes = 2, threads = 1;
  std::uint64_t seed = 1;
  bool quiet = false;
};

struct Moments {
  double mean = 0, std = 0, logit = 0;
};

// The camera actions that move the camera from `from` to `to` at full speed (each action in
// [-1, 1], `scale` per unit as sim.sensor_scale says), all dimensions arriving together.
std::vector<std::array<double, 3>> camera_moves(const sim::Viewpoint& from, const sim::Viewpoint& to, const std::array<double, 3>& scale) {
  const std::array<double, 3> delta{to.d - from.d, to.a - from.a, to.e - from.e};
  long steps = 0;
  for (int i = 0; i < 3; ++i) steps = std::max(steps, static_cast<long>(std::ceil(std::abs(delta[i]) / scale[i] - 1e-9)));
  std::array<double, 3> a{};
  for (int i = 0; i < 3; ++i) a[i] = steps ? delta[i] / (static_cast<double>(steps) * scale[i]) : 0.0;
  return std::vector<std::array<double, 3>>(static_cast<std::size_t>(steps), a);
}

// Mean of real[t + k] over the starts t = 0, stride, ... that imagined_discriminator_scores used.
double real_at_ends(const std::vector<double>& real, std::size_t starts, long k, int stride) {
  double s = 0;
  for (std::size_t i = 0; i < starts; ++i) s += real.at(i * stride + k);
  return starts ? s / static_cast<double>(starts) : NAN;
}


// Mean squared difference of two same-sized images, pixel values in [0, 1].
double squared_error(const sim::Image& a, const sim::Image& b) {
  if (a.rgb.size() != b.rgb.size()) throw std::runtime_error("view-probe: frames of different sizes");
  double s = 0;
  for (std::size_t i = 0; i < a.rgb.size(); ++i) {
    const double d = (static_cast<double>(a.rgb[i]) - static_cast<double>(b.rgb[i])) / 255.0;
    s += d * d;
  }
  return s / static_cast<double>(a.rgb.size());
}

Moments moments(const std::vector<double>& d) {
  Moments m;
  if (d.empty()) return {NAN, NAN, NAN};
  for (double x : d) m.mean += x, m.logit += std::log(std::max(x, 1e-6)) - std::log(std::max(1 - x, 1e-6));
  m.mean /= static_cast<double>(d.size());
  m.logit /= static_cast<double>(d.size());
  for (double x : d) m.std += (x - m.mean) * (x - m.mean);
  m.std = std::sqrt(m.std / static_cast<double>(d.size()));
  return m;
}

void run_view_probe(const ViewProbeOptions& o) {
  if (o.episodes < 1 || o.threads < 1) throw UsageError("--episodes and --threads must be positive");
  if (o.policy != "expert" && o.policy != "random") throw UsageError("--policy must be expert or random (got '" + o.policy + "')");
  const ViewSweep sweep = view_sweep(o.vary, o.values);
  const fs::path run(o.run);
  if (!fs::exists(run / "config.json")) throw UsageError("'" + o.run + "' is not a run directory (no config.json)");
  const json config = read_json_file(run / "config.json").at("resolved");
  const fs::path checkpoint = latest_checkpoint(run);
  if (checkpoint.empty()) throw UsageError("run '" + o.run + "' has no checkpoint (the probe needs its discriminators, which policy.pt does not hold)");
  const fs::path out = o.out.empty() ? run / "view-probe" : fs::path(o.out);
  const std::string stem = "view-probe-" + o.vary + "-" + o.policy;
  std::error_code ec;
  fs::create_directories(out, ec);  // check_writable names the problem when this failed
  check_writable(out / (stem + ".csv"));

  agents::set_compute_threads(o.threads);
  agents::seed_torch(o.seed);  // D reads posterior draws: the same draws on every rerun
  auto learner = make_learner(config, {});  // scoring needs no datasets
  load_learner_state(*learner, checkpoint);
  const long ckpt_steps = read_json_file(checkpoint / "harness.json").value("env_steps", 0L);
  const std::string env = config.at("env"), method = config.at("method");

  const std::vector<double> scale_v = config.at("sim").at("sensor_scale").get<std::vector<double>>();
  const std::array<double, 3> scale{scale_v.at(0), scale_v.at(1), scale_v.at(2)};
  auto record = [&](const sim::Viewpoint& view) {
    DemoRequest r = demo_request_for(config, o.policy, sim::format_viewpoint(view), true);
    r.episodes = o.episodes;
    r.seed = o.seed;
    return record_episodes(r);
  };
  auto scores_of = [&](const agents::Episode& ep) {
    const std::vector<double> s = learner->discriminator_scores(ep);
    if (s.empty()) throw UsageError("method '" + method + "' has no discriminator on its latent states to probe");
    return s;
  };
  const std::vector<agents::Episode> at_expert = record(sim::kExpertView);
  std::vector<std::vector<double>> expert_scores;
  std::vector<double> all_expert_scores;
  for (const agents::Episode& ep : at_expert) {
    expert_scores.push_back(scores_of(ep));
    all_expert_scores.insert(all_expert_scores.end(), expert_scores.back().begin(), expert_scores.back().end());
  }
  const double expert_mean = moments(all_expert_scores).mean;

  std::string csv = "env,method,checkpoint_env_steps,policy,vary,value,view,view_error,episodes,pairs,d_mean,d_std,logit_mean,"
                    "imagine_steps,real_d_at_end,imagined_d_from_expert,expert_real_d_at_end,imagined_d_to_expert,away_fraction,home_fraction,"
                    "imagined_d_still_from_expert,imagined_d_still_at_view,away_fraction_net,home_fraction_net,"
                    "pixel_mse_real_gap,pixel_mse_still,pixel_mse_home,pixel_home_fraction\n";
  Series series, away, home;
  std::vector<cv::Mat> frame_tiles;  // per view: real, imagined still, imagined home, real expert view
  series.label = "D on real " + o.policy + " states from each view (mean +- std over step pairs)";
  away.label = "D after imagining the camera move from the expert view to it";
  home.label = "D after imagining the camera move from it to the expert view";
  away.dashed = home.dashed = true;
  for (std::size_t k = 0; k < sweep.views.size(); ++k) {
    const sim::Viewpoint& view = sweep.views[k];
    const std::string spec = sim::format_viewpoint(view);
    // The expert view's own row reuses the expert episodes and their scores: D's input is a
    // posterior draw, so a second scoring would differ by sampling noise, and the fractions'
    // reference (expert_mean) must be exactly that row's d_mean.
    const bool at_home = view == sim::kExpertView;
    const std::vector<agents::Episode> recorded = at_home ? std::vector<agents::Episode>{} : record(view);
    const std::vector<agents::Episode>& at_view = at_home ? at_expert : recorded;
    const auto to_view = camera_moves(sim::kExpertView, view, scale), to_expert = camera_moves(view, sim::kExpertView, scale);
    const long steps = static_cast<long>(to_view.size());
    const std::vector<std::array<double, 3>> still(static_cast<std::size_t>(steps), std::array<double, 3>{0.0, 0.0, 0.0});
    std::vector<double> scores, from_expert, back_home, still_expert, still_view;
    double gap_se = 0, still_se = 0, home_se = 0;  // summed squared pixel errors against the real expert-view frames
    long frames_compared = 0;
    double real_end = 0, expert_end = 0;
    for (std::size_t e = 0; e < at_view.size(); ++e) {
      const std::vector<double> s = at_home ? expert_scores[e] : scores_of(at_view[e]);
      scores.insert(scores.end(), s.begin(), s.end());
      const std::vector<double> im_away = learner->imagined_discriminator_scores(at_expert[e], to_view, kStride);
      const std::vector<double> im_home = learner->imagined_discriminator_scores(at_view[e], to_expert, kStride);
      real_end += real_at_ends(s, im_away.size(), steps, kStride) / static_cast<double>(at_view.size());
      expert_end += real_at_ends(expert_scores[e], im_home.size(), steps, kStride) / static_cast<double>(at_view.size());
      from_expert.insert(from_expert.end(), im_away.begin(), im_away.end());
      back_home.insert(back_home.end(), im_home.begin(), im_home.end());
      if (steps > 0) {
        const std::vector<double> se = learner->imagined_discriminator_scores(at_expert[e], still, kStride);
        const std::vector<double> sv = learner->imagined_discriminator_scores(at_view[e], still, kStride);
        still_expert.insert(still_expert.end(), se.begin(), se.end());
        still_view.insert(still_view.end(), sv.begin(), sv.end());
        const std::vector<sim::Image> home_frames = learner->imagined_end_frames(at_view[e], to_expert, kStride);
        const std::vector<sim::Image> still_frames = learner->imagined_end_frames(at_view[e], still, kStride);
        for (std::size_t i = 0; i < home_frames.size(); ++i) {
          const std::size_t t = i * kStride + static_cast<std::size_t>(steps);  // the step where imagination ends
          const sim::Image& target = at_expert[e].images.at(t);
          gap_se += squared_error(at_view[e].images.at(t), target);
          still_se += squared_error(still_frames.at(i), target);
          home_se += squared_error(home_frames.at(i), target);
          ++frames_compared;
          if (e == 0 && i == home_frames.size() / 2)  // one step per view for the figure
            for (const auto& [frame, caption] : {std::pair<const sim::Image&, std::string>{at_view[e].images.at(t), spec + " real"},
                                                 {still_frames.at(i), "imagined, still"},
                                                 {home_frames.at(i), "imagined, home"},
                                                 {target, "expert view, real"}})
              frame_tiles.push_back(labelled(to_bgr(frame, 2), caption));
        }
      }
    }
    const Moments m = moments(scores);
    // How much of the real change in D the imagined camera move reproduces: away = the move from
    // the expert view to this one (real: this view's D against the expert view's), home = the
    // move back (real: the expert view's D against this one's). 1 = all of it, 0 = none, < 0 =
    // the wrong way; empty where the real change is below the scores' resolution (the expert view).
    auto fraction = [&](double imagined, double start, double real_end) {
      return view == sim::kExpertView || std::abs(real_end - start) < 1e-3 ? std::string() : f4((imagined - start) / (real_end - start));
    };
    const std::string away_fraction = fraction(moments(from_expert).mean, expert_mean, real_end);
    const std::string home_fraction = fraction(moments(back_home).mean, m.mean, expert_end);
    // The same with the camera held still as the start: what the move itself carries.
    const double still_from_expert = moments(still_expert).mean, still_at_view = moments(still_view).mean;
    auto net = [&](double imagined, double still_end, double start, double real_end) {
      return view == sim::kExpertView || std::abs(real_end - start) < 1e-3 ? std::string() : f4((imagined - still_end) / (real_end - start));
    };
    const std::string away_net = net(moments(from_expert).mean, still_from_expert, expert_mean, real_end);
    const std::string home_net = net(moments(back_home).mean, still_at_view, m.mean, expert_end);
    const double per_frame = frames_compared ? 1.0 / static_cast<double>(frames_compared) : NAN;
    const double gap_mse = gap_se * per_frame, still_mse = still_se * per_frame, home_mse = home_se * per_frame;
    if (!o.quiet)
      std::fprintf(stderr, "view-probe %s %s=%g (%s): D %.4f +- %.4f; imagined from the expert view %.4f (real %.4f), to it %.4f (real %.4f)\n",
                   env.c_str(), o.vary.c_str(), sweep.values[k], spec.c_str(), m.mean, m.std, moments(from_expert).mean, real_end, moments(back_home).mean, expert_end);
    csv += env + "," + method + "," + std::to_string(ckpt_steps) + "," + o.policy + "," + o.vary + "," + fmt(sweep.values[k]) + "," + spec + "," +
           f4(sim::viewpoint_error(view)) + "," + std::to_string(o.episodes) + "," + std::to_string(scores.size()) + "," + f4(m.mean) + "," +
           f4(m.std) + "," + f4(m.logit) + "," + std::to_string(steps) + "," + f4(real_end) + "," + f4(moments(from_expert).mean) + "," + f4(expert_end) + "," +
           f4(moments(back_home).mean) + "," + away_fraction + "," + home_fraction + "," + f4(still_from_expert) + "," + f4(still_at_view) + "," +
           away_net + "," + home_net + "," + f4(gap_mse) + "," + f4(still_mse) + "," + f4(home_mse) + "," +
           (still_mse > 0 ? f4(1.0 - home_mse / still_mse) : std::string()) + "\n";
    series.x.push_back(sweep.values[k]);
    series.y.push_back(m.mean);
    series.band.push_back(m.std);
    away.x.push_back(sweep.values[k]);
    away.y.push_back(moments(from_expert).mean);
    home.x.push_back(sweep.values[k]);
    home.y.push_back(moments(back_home).mean);
  }
  write_file_atomic(out / (stem + ".csv"), csv);
  Plot plot;
  plot.title = env + " " + method + " at " + std::to_string(ckpt_steps) + " env steps: D against the camera";
  plot.xlabel = sweep.axis_label;
  plot.ylabel = "D (ensemble mean)";
  plot.series.push_back(series);
  plot.series.push_back(away);
  plot.series.push_back(home);
  write_image(out / (stem + ".png"), plot.render());
  if (!frame_tiles.empty()) write_image(out / (stem + "-frames.png"), grid(frame_tiles, 4));
  if (!o.quiet) std::fprintf(stderr, "view-probe: wrote %s\n", (out / (stem + ".csv")).c_str());
}

}  // namespace

void add_view_probe_command(CLI::App& app) {
  auto o = std::make_shared<ViewProbeOptions>();
  CLI::App* cmd = app.add_subcommand("view-probe", "A trained run's discriminator on the same real states seen from views one camera parameter "
                                                   "away from the expert's: does D prefer the expert view?");
  cmd->add_option("--run", o->run, "run directory (its newest checkpoint is probed)")->required();
  cmd->add_option("--vary", o->vary, "the camera parameter moved away from the expert's: d, a or e")->capture_default_str();
  cmd->add_option("--values", o->values, "its values (default d: 1 2 3 4 6 8; a: 30 60 90 120 150; e: -10 -25 -45 -60 -80)");
  cmd->add_option("--policy", o->policy, "whose states: expert (the state expert) or random")->capture_default_str();
  cmd->add_option("--episodes", o->episodes, "episodes per view")->capture_default_str();
  cmd->add_option("--seed", o->seed, "trajectory seed (0 gives the states of the run's own demonstrations)")->capture_default_str();
  cmd->add_option("--threads", o->threads, "compute threads")->capture_default_str();
  cmd->add_option("--out", o->out, "output directory (default: RUN/view-probe)");
  cmd->add_flag("--quiet", o->quiet, "no progress output");
  cmd->callback([o] { run_view_probe(*o); });
}

}  // namespace sb::bench
