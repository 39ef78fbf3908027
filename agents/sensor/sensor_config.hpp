// The SENSOR family's `agent` config: every switch, its default and its check. Torch types
// (through the world model's config): include from .cpp files only.
#pragma once

#include <nlohmann/json.hpp>

#include <algorithm>
#include <stdexcept>
#include <string>
#include <vector>

#include "agents/world_model/world_model.hpp"

namespace sb::agents::sensor {

struct SensorConfig {
  nlohmann::json world_model = wm::to_json(wm::WorldModelConfig{});
  bool active_sensing = true, separate_actors = true, decoupled = false;
  std::vector<int> ensemble{5, 3};
  double eps0 = 0.1;
  // The per-step reward the returns sum: "log" = log r (SENSOR), "prob" = r (V-MAIL), "logit" =
  // log r - log(1 - r), zero-centred (objectives.hpp, transformed_reward).
  std::string reward = "log";
  bool bootstrap = true;        // value bootstrap at the end of the K-step return
  // The return the actors climb and the critic regresses: "kstep" = the paper's K-step sum
  // bootstrapped at step K (return_k); "lambda" = Dreamer's lambda-return (every imagined step
  // bootstraps, weight 1 - lambda).
  std::string return_kind = "kstep";
  double lambda = 0.95;
  // A slow target critic for the returns' bootstrap values, copied from the critic every N
  // updates (Dreamer v2: 100); 0 = the critic being trained gives them (the paper's).
  int target_critic_every = 0;
  // The camera part of the evaluation policy: "mode" = tanh of the mean (as the motor part),
  // "sample" = a draw of the sensor policy (without exploration noise).
  std::string sensor_eval = "mode";
  // Camera actions of the prefill: "uniform" = U[-s, s] per step and axis (s =
  // prefill_sensor_scale); "sweep" = per episode, each axis holds one U[-s, s] action for
  // U{0..prefill_sweep_steps[axis]} agent steps, then stays still, so that the prefill's poses
  // spread over a box around the start view instead of random-walking into the range corners.
  std::string prefill_sensor = "uniform";
  std::vector<int> prefill_sweep_steps{5, 90, 45};
  // Pessimism where the model is unsure: an ensemble of prior_heads one-step predictors of the
  // next posterior mean from (feature, action), trained on replayed posteriors; each imagined
  // step's reward loses pessimism x their spread (std over heads, mean over dimensions), so
  // imagined moves into latent regions the data does not cover stop paying. 0 = the paper's.
  double pessimism = 0.0;
  int prior_heads = 5;
  int horizon = 15, return_k = 15;
  double gamma = 0.99;
  int batch_size = 50, seq_len = 50;
  double model_lr = 6e-4, disc_lr = 8e-5, actor_lr = 8e-5, critic_lr = 8e-5;
  double weight_decay = -1;     // < 0: the paper's per task (cheetah 0.001, walker 0)
  double grad_clip = 100, gp_weight = 1.0, expl_noise = 0.1, min_reward = 1e-6;
  int actor_units = 400, actor_layers = 4, critic_units = 400, critic_layers = 3;
  int disc_units = 400, disc_layers = 2, state_units = 200;  // state_units: G_z / G_c width
  long prefill = 5000;          // env steps of uniform random actions before training
  // Camera actions during the prefill: uniform in [-s, s] per axis. 1 random-walks d to the range
  // ends (inside the torso at d = 0, a dot at 10) in nearly every early episode; 0 keeps the
  // camera at the start view.
  double prefill_sensor_scale = 1.0;
  // Exploration noise on the camera dimensions; < 0: the same as expl_noise (on the motor ones).
  double sensor_expl_noise = -1.0;
  // Per camera axis (d, a, e), overriding sensor_expl_noise when given: noise teaches the world
  // model the angles' effect but washed out the distance's (issue 15), so the axes can differ.
  std::vector<double> sensor_expl_noise_axes{};
  // Which action dimensions D sees next to the latent feature: "all" = concat(a^z, a^c) with
  // the expert's camera actions 0 (the paper: D judges (s, a) pairs and its proof uses
  // pi_E^c(a^c|c) = 1 at a^c = 0, so D penalises needless camera motion), "motor" = a^z only.
  std::string disc_action = "all";
  // Initial pre-tanh std of the camera actions, which start zero-mean; 0 = Dreamer's init (std 5,
  // random mean), under which a fresh policy slams the camera to the range limits in a few steps.
  double sensor_init_std = 0.1;
  // Bound of the camera actions' pre-tanh mean (Dreamer: 5, where tanh's slope is 1e-4, so a
  // saturated camera head gets no gradient back; 1 keeps the slope above 0.4).
  double sensor_mean_bound = 5.0;
  // D's negatives: "imagined" = the policy's imagined (prior) pairs, as Algorithm 1 and V-MAIL;
  // "replay" = posterior pairs of the agent's own replayed sequences (DAC-style); "both" = the
  // two together. A D trained on replay alone calls the imagined pairs expert-like (they lie off
  // the posterior distribution), so the policy can climb D in imagination only.
  std::string disc_negatives = "imagined";
  // The latent part D reads beside the actions: "feat" = the whole state s = (stochastic,
  // deterministic), as the paper; "deter" = the GRU state alone, which prior and posterior share
  // (view-probe, issue 18: along d the imagined pictures go home but D on the whole imagined
  // state does not rise, as if D told prior from posterior draws). The coupled model only.
  std::string disc_input = "feat";
  // The camera-gradient probe (cam_grad_* in train.csv), once per train() call; a diagnostic
  // that costs about half an update, so off when profiling.
  bool camera_probe = true;
  // The dense layers' matrix products (RSSM, actors, critic, discriminators) in bfloat16 during
  // updates (nn::Bf16MatmulScope), the gradient penalty included; acting stays fp32. The conv stacks
  // have their own switch, world_model.bf16.
  bool bf16_matmul = false;
  // Gradient-penalty mixes: "all" = every policy pair, each with an expert pair resampled with
  // replacement (V-MAIL); "min" = min(#policy, #expert) pairs of each, without replacement.
  std::string gp_mix = "all";
  // The actor's input in imagination: false = stop_gradient(feature) (Dreamer, V-MAIL); true =
  // the gradient also flows through the actor's input back along the imagined trajectory.
  bool actor_input_grad = false;
  // Where the actors' reward comes from: "discriminator" = the imitation reward of the D
  // ensemble (SENSOR, V-MAIL); "env" = a reward head on the world model's features, trained on
  // the env's reward with the world model (Dreamer v1: 0.5 (r - r_hat)^2), the reward of
  // imagined step t that of the state it reaches. No discriminator, no expert data (dreamer).
  std::string reward_source = "discriminator";
  int reward_units = 400, reward_layers = 2;
  // Weight of a camera-pose head on the world model's deterministic state: an MLP regresses the
  // agent's own camera pose (d, a, e, each scaled to [-1, 1] over its range) from the posterior's
  // GRU state, on the agent's replayed sequences only (the agent knows where its camera is; the
  // expert's pose is never a label). The GRU is what imagination rolls forward from the actions,
  // so the pose it is made to carry moves with imagined camera actions (issue 15: without it an
  // imagined move from d = 8 to the expert view changes D by 7% of what the real move does).
  // 0 = no head (the paper's world model).
  double camera_head = 0.0;

  void validate() const {
    if (ensemble.size() != 2 || ensemble[1] < 1 || ensemble[1] > ensemble[0])
      throw std::invalid_argument("config key 'agent.ensemble' must be [N1, N2] with 1 <= N2 <= N1");
    if (reward != "log" && reward != "prob" && reward != "logit")
      throw std::invalid_argument("config key 'agent.reward' must be log, prob or logit");
    if (return_kind != "kstep" && return_kind != "lambda") throw std::invalid_argument("config key 'agent.return_kind' must be kstep or lambda");
    if (!(lambda >= 0 && lambda <= 1)) throw std::invalid_argument("config key 'agent.lambda' must be in [0, 1]");
    if (return_kind == "lambda" && !bootstrap) throw std::invalid_argument("config key 'agent.return_kind' = lambda needs agent.bootstrap = true");
    if (target_critic_every < 0) throw std::invalid_argument("config key 'agent.target_critic_every' must be >= 0");
    if (sensor_eval != "mode" && sensor_eval != "sample") throw std::invalid_argument("config key 'agent.sensor_eval' must be mode or sample");
    if (prefill_sensor != "uniform" && prefill_sensor != "sweep")
      throw std::invalid_argument("config key 'agent.prefill_sensor' must be uniform or sweep");
    if (!(pessimism >= 0)) throw std::invalid_argument("config key 'agent.pessimism' must be >= 0");
    if (prior_heads < 2) throw std::invalid_argument("config key 'agent.prior_heads' must be >= 2 (a spread needs two heads)");
    if (prefill_sweep_steps.size() != 3 || *std::min_element(prefill_sweep_steps.begin(), prefill_sweep_steps.end()) < 0)
      throw std::invalid_argument("config key 'agent.prefill_sweep_steps' must be 3 integers >= 0");
    if (decoupled && !separate_actors) throw std::invalid_argument("agent.decoupled needs agent.separate_actors");
    if (!(sensor_init_std >= 0)) throw std::invalid_argument("config key 'agent.sensor_init_std' must be >= 0");
    if (!sensor_expl_noise_axes.empty() &&
        (sensor_expl_noise_axes.size() != 3 || !(*std::min_element(sensor_expl_noise_axes.begin(), sensor_expl_noise_axes.end()) >= 0)))
      throw std::invalid_argument("config key 'agent.sensor_expl_noise_axes' must be empty or 3 numbers >= 0 (d, a, e)");
    if (!(sensor_mean_bound > 0)) throw std::invalid_argument("config key 'agent.sensor_mean_bound' must be > 0");
    if (return_k < 1 || horizon < 1) throw std::invalid_argument("agent.horizon and agent.return_k must be positive");
    if (disc_action != "all" && disc_action != "motor") throw std::invalid_argument("config key 'agent.disc_action' must be all or motor");
    if (gp_mix != "all" && gp_mix != "min") throw std::invalid_argument("config key 'agent.gp_mix' must be all or min");
    if (!(prefill_sensor_scale >= 0 && prefill_sensor_scale <= 1))
      throw std::invalid_argument("config key 'agent.prefill_sensor_scale' must be in [0, 1]");
    if (reward_source != "discriminator" && reward_source != "env")
      throw std::invalid_argument("config key 'agent.reward_source' must be discriminator or env");
    if (reward_units < 1 || reward_layers < 0) throw std::invalid_argument("agent.reward_units must be >= 1 and agent.reward_layers >= 0");
    if (!(camera_head >= 0)) throw std::invalid_argument("config key 'agent.camera_head' must be >= 0");
    if (disc_negatives != "imagined" && disc_negatives != "replay" && disc_negatives != "both")
      throw std::invalid_argument("config key 'agent.disc_negatives' must be imagined, replay or both");
    if (disc_input != "feat" && disc_input != "deter") throw std::invalid_argument("config key 'agent.disc_input' must be feat or deter");
    if (disc_input == "deter" && decoupled) throw std::invalid_argument("agent.disc_input=deter needs the coupled world model (agent.decoupled=false)");
  }
};

NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(SensorConfig, world_model, active_sensing, separate_actors, decoupled, ensemble, eps0, reward, bootstrap,
                                   horizon, return_k, gamma, batch_size, seq_len, model_lr, disc_lr, actor_lr, critic_lr, weight_decay,
                                   grad_clip, gp_weight, expl_noise, min_reward, sensor_init_std, sensor_mean_bound, actor_units, actor_layers, critic_units, critic_layers,
                                   disc_units, disc_layers, state_units, prefill, disc_action, disc_negatives, disc_input, camera_probe, bf16_matmul,
                                   prefill_sensor_scale, sensor_expl_noise, sensor_expl_noise_axes, gp_mix, actor_input_grad, return_kind, lambda,
                                   target_critic_every, sensor_eval, prefill_sensor, prefill_sweep_steps, pessimism, prior_heads,
                                   reward_source, reward_units, reward_layers, camera_head)

inline SensorConfig parse_sensor_config(const nlohmann::json& j) {
  SensorConfig c = j.get<SensorConfig>();
  c.validate();
  return c;
}

}  // namespace sb::agents::sensor
