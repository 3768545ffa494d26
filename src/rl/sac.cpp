#include "graspose/rl/sac.h"

#include <torch/nn/functional/activation.h>
#include <torch/nn/modules/activation.h>
#include <torch/nn/modules/linear.h>
#include <torch/utils.h>

#include <cmath>
#include <mutex>

#include "graspose/core/error.h"

namespace graspose::rl {
namespace {

torch::Tensor RowsTensor(const std::vector<float>& values, int64_t rows, int64_t columns) {
  return torch::from_blob(const_cast<float*>(values.data()), {rows, columns}, torch::kFloat32)
      .clone();
}

std::vector<torch::Tensor> ParametersOf(const std::vector<const torch::nn::Module*>& modules) {
  std::vector<torch::Tensor> parameters;
  for (const torch::nn::Module* module : modules) {
    for (const torch::Tensor& parameter : module->parameters()) parameters.push_back(parameter);
  }
  return parameters;
}

}  // namespace

torch::Tensor SquashedGaussianLogProb(const torch::Tensor& u, const torch::Tensor& mean,
                                      const torch::Tensor& log_std) {
  const double half_log_two_pi = 0.5 * std::log(2.0 * M_PI);
  const torch::Tensor z = (u - mean) * torch::exp(-log_std);
  const torch::Tensor gaussian = -0.5 * z * z - log_std - half_log_two_pi;
  // log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2u)).
  const torch::Tensor log_jacobian =
      2.0 * (std::log(2.0) - u - torch::nn::functional::softplus(-2.0 * u));
  return (gaussian - log_jacobian).sum(-1);
}

void PolyakUpdate(torch::nn::Module& target, const torch::nn::Module& source, double tau) {
  GRASPOSE_CHECK_ARG(tau > 0.0 && tau <= 1.0, "PolyakUpdate: tau must be in (0, 1], got " << tau);
  const std::vector<torch::Tensor> targets = target.parameters();
  const std::vector<torch::Tensor> sources = source.parameters();
  GRASPOSE_CHECK_ARG(targets.size() == sources.size(), "PolyakUpdate: the modules have "
                                                           << targets.size() << " and "
                                                           << sources.size() << " parameters");
  torch::NoGradGuard no_grad;
  for (size_t i = 0; i < targets.size(); ++i) {
    GRASPOSE_CHECK_ARG(targets[i].sizes() == sources[i].sizes(),
                       "PolyakUpdate: parameter " << i << " differs in shape");
    targets[i].mul_(1.0 - tau).add_(sources[i], tau);
  }
}

torch::nn::Sequential MakeMlp(int in, const std::vector<int>& hidden, int out) {
  torch::nn::Sequential mlp;
  int width = in;
  for (const int next : hidden) {
    mlp->push_back(torch::nn::Linear(width, next));
    mlp->push_back(torch::nn::ReLU());
    width = next;
  }
  if (out > 0) mlp->push_back(torch::nn::Linear(width, out));
  return mlp;
}

SacNetworksImpl::SacNetworksImpl(const SacConfig& config, int observation_dim, int action_dim)
    : log_std_min_(config.log_std_min), log_std_max_(config.log_std_max) {
  actor_trunk = register_module("actor_trunk", MakeMlp(observation_dim, config.hidden, 0));
  actor_mean = register_module("actor_mean", torch::nn::Linear(config.hidden.back(), action_dim));
  actor_log_std =
      register_module("actor_log_std", torch::nn::Linear(config.hidden.back(), action_dim));
  const int q_in = observation_dim + action_dim;
  q1 = register_module("q1", MakeMlp(q_in, config.hidden, 1));
  q2 = register_module("q2", MakeMlp(q_in, config.hidden, 1));
  q1_target = register_module("q1_target", MakeMlp(q_in, config.hidden, 1));
  q2_target = register_module("q2_target", MakeMlp(q_in, config.hidden, 1));
  PolyakUpdate(*q1_target, *q1, 1.0);
  PolyakUpdate(*q2_target, *q2, 1.0);
  for (torch::Tensor& parameter : q1_target->parameters()) parameter.set_requires_grad(false);
  for (torch::Tensor& parameter : q2_target->parameters()) parameter.set_requires_grad(false);
  log_alpha = register_parameter(
      "log_alpha", torch::full({1}, std::log(config.initial_temperature), torch::kFloat32),
      config.auto_temperature);
}

std::pair<torch::Tensor, torch::Tensor> SacNetworksImpl::Policy(
    const torch::Tensor& observation) const {
  const torch::Tensor latent = actor_trunk.ptr()->forward(observation);
  const torch::Tensor mean = actor_mean.ptr()->forward(latent);
  const torch::Tensor log_std =
      actor_log_std.ptr()->forward(latent).clamp(log_std_min_, log_std_max_);
  return {mean, log_std};
}

std::pair<torch::Tensor, torch::Tensor> SacNetworksImpl::Q(const torch::Tensor& observation,
                                                           const torch::Tensor& action,
                                                           bool target) const {
  const torch::Tensor input = torch::cat({observation, action}, 1);
  const torch::nn::Sequential& first = target ? q1_target : q1;
  const torch::nn::Sequential& second = target ? q2_target : q2;
  return {first.ptr()->forward(input).squeeze(1), second.ptr()->forward(input).squeeze(1)};
}

std::vector<torch::Tensor> SacNetworksImpl::ActorParameters() const {
  return ParametersOf({actor_trunk.get(), actor_mean.get(), actor_log_std.get()});
}

std::vector<torch::Tensor> SacNetworksImpl::CriticParameters() const {
  return ParametersOf({q1.get(), q2.get()});
}

SacAgent::SacAgent(const SacConfig& config, int observation_dim, int action_dim, uint64_t seed)
    : config_(config), observation_dim_(observation_dim), action_dim_(action_dim) {
  config_.ValidateOrThrow();
  GRASPOSE_CHECK_ARG(observation_dim >= 1 && action_dim >= 1,
                     "SacAgent: dimensions must be >= 1, got observation "
                         << observation_dim << " and action " << action_dim);
  target_entropy_ = config_.target_entropy_per_dim * action_dim;
  {
    // torch's generator is global: agents built on several threads at once (seeds trained in
    // parallel) take turns, so that each gets the initialisation of its seed.
    static std::mutex generator_mutex;
    std::lock_guard<std::mutex> lock(generator_mutex);
    torch::manual_seed(seed);
    networks_ = SacNetworks(config_, observation_dim, action_dim);
  }
  const torch::optim::AdamOptions options(config_.learning_rate);
  actor_optimizer_ = std::make_unique<torch::optim::Adam>(networks_->ActorParameters(), options);
  critic_optimizer_ = std::make_unique<torch::optim::Adam>(networks_->CriticParameters(), options);
  temperature_optimizer_ = std::make_unique<torch::optim::Adam>(
      std::vector<torch::Tensor>{networks_->log_alpha}, options);
}

torch::Tensor SacAgent::Noise(int64_t rows, core::Rng& rng) const {
  std::vector<float> values(static_cast<size_t>(rows * action_dim_));
  for (float& value : values) value = static_cast<float>(rng.Normal());
  return RowsTensor(values, rows, action_dim_);
}

std::vector<float> SacAgent::Act(const std::vector<float>& observation, bool deterministic,
                                 core::Rng& rng) const {
  GRASPOSE_CHECK_ARG(static_cast<int>(observation.size()) == observation_dim_,
                     "SacAgent::Act: the observation has "
                         << observation.size() << " values, expected " << observation_dim_);
  torch::NoGradGuard no_grad;
  const auto [mean, log_std] = networks_->Policy(RowsTensor(observation, 1, observation_dim_));
  torch::Tensor u = mean;
  if (!deterministic) u = mean + torch::exp(log_std) * Noise(1, rng);
  const torch::Tensor action = torch::tanh(u).contiguous();
  const float* data = action.data_ptr<float>();
  return std::vector<float>(data, data + action_dim_);
}

double SacAgent::temperature() const { return std::exp(networks_->log_alpha.item<double>()); }

std::map<std::string, torch::optim::Optimizer*> SacAgent::optimizers() {
  return {{"actor", actor_optimizer_.get()},
          {"critic", critic_optimizer_.get()},
          {"temperature", temperature_optimizer_.get()}};
}

SacUpdateStats SacAgent::Update(const TransitionBatch& batch, core::Rng& rng) {
  GRASPOSE_CHECK_ARG(batch.size >= 1, "SacAgent::Update: the batch is empty");
  const int64_t rows = batch.size;
  const torch::Tensor observation = RowsTensor(batch.observation, rows, observation_dim_);
  const torch::Tensor next_observation = RowsTensor(batch.next_observation, rows, observation_dim_);
  const torch::Tensor action = RowsTensor(batch.action, rows, action_dim_);
  const torch::Tensor reward = RowsTensor(batch.reward, rows, 1).squeeze(1);
  const torch::Tensor terminated = RowsTensor(batch.terminated, rows, 1).squeeze(1);
  SacUpdateStats stats;

  // The policy's actions for the batch's states (for the temperature and the actor).
  const auto [mean, log_std] = networks_->Policy(observation);
  const torch::Tensor u = mean + torch::exp(log_std) * Noise(rows, rng);
  const torch::Tensor policy_action = torch::tanh(u);
  const torch::Tensor log_prob = SquashedGaussianLogProb(u, mean, log_std);
  stats.entropy = -log_prob.mean().item<double>();

  // 1. The temperature (alpha of this update is the one before the step, as in SB3).
  const double alpha = std::exp(networks_->log_alpha.item<double>());
  if (config_.auto_temperature) {
    const torch::Tensor temperature_loss =
        -(networks_->log_alpha * (log_prob.detach() + target_entropy_)).mean();
    temperature_optimizer_->zero_grad();
    temperature_loss.backward();
    temperature_optimizer_->step();
    stats.temperature_loss = temperature_loss.item<double>();
  }

  // 2. The critics.
  torch::Tensor target;
  {
    torch::NoGradGuard no_grad;
    const auto [next_mean, next_log_std] = networks_->Policy(next_observation);
    const torch::Tensor next_u = next_mean + torch::exp(next_log_std) * Noise(rows, rng);
    const torch::Tensor next_action = torch::tanh(next_u);
    const torch::Tensor next_log_prob = SquashedGaussianLogProb(next_u, next_mean, next_log_std);
    const auto [q1_next, q2_next] = networks_->Q(next_observation, next_action, /*target=*/true);
    const torch::Tensor soft_value = torch::min(q1_next, q2_next) - alpha * next_log_prob;
    target = reward + (1.0 - terminated) * config_.gamma * soft_value;
  }
  const auto [q1, q2] = networks_->Q(observation, action, /*target=*/false);
  const torch::Tensor critic_loss =
      0.5 * ((q1 - target).pow(2).mean() + (q2 - target).pow(2).mean());
  critic_optimizer_->zero_grad();
  critic_loss.backward();
  critic_optimizer_->step();
  stats.critic_loss = critic_loss.item<double>();
  stats.q_mean = q1.mean().item<double>();

  // 3. The actor, against the updated critics.
  const auto [q1_policy, q2_policy] = networks_->Q(observation, policy_action, /*target=*/false);
  const torch::Tensor actor_loss = (alpha * log_prob - torch::min(q1_policy, q2_policy)).mean();
  actor_optimizer_->zero_grad();
  actor_loss.backward();
  actor_optimizer_->step();
  stats.actor_loss = actor_loss.item<double>();

  // 4. The target critics.
  PolyakUpdate(*networks_->q1_target, *networks_->q1, config_.tau);
  PolyakUpdate(*networks_->q2_target, *networks_->q2, config_.tau);
  stats.temperature = temperature();
  return stats;
}

}  // namespace graspose::rl
