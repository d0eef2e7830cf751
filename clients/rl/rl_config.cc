#include "clients/rl/rl_config.h"

#include <cmath>

#include <yaml-cpp/yaml.h>

#include "base/check.h"
#include "base/yaml_read.h"

namespace tevir::rl {

// SacConfig's checks live here, not in sac_agent.cc, so that they build without libtorch.
void SacConfig::Validate() const {
  TEVIR_THROW_UNLESS(hidden >= 1 && hidden <= 16384 && layers >= 1 && layers <= 32,
                     "sac.hidden must be in 1..16384 and sac.layers in 1..32 (", hidden, ", ",
                     layers, ")");
  for (double lr : {actor_lr, critic_lr, alpha_lr}) {
    TEVIR_THROW_UNLESS(std::isfinite(lr) && lr > 0, "sac learning rates must be > 0, got ", lr);
  }
  TEVIR_THROW_UNLESS(gamma >= 0 && gamma < 1, "sac.gamma must be in [0, 1), got ", gamma);
  TEVIR_THROW_UNLESS(tau > 0 && tau <= 1, "sac.tau must be in (0, 1], got ", tau);
  TEVIR_THROW_UNLESS(std::isfinite(init_alpha) && init_alpha > 0, "sac.init_alpha must be > 0");
  TEVIR_THROW_UNLESS(actor_update_every >= 1, "sac.actor_update_every must be >= 1");
  TEVIR_THROW_UNLESS(log_std_min < log_std_max, "sac.log_std_min must be below log_std_max");
}

void RlConfig::Validate() const {
  TEVIR_THROW_UNLESS(!task.empty(), "run.task must not be empty");
  TEVIR_THROW_UNLESS(horizon >= 1, "run.horizon must be >= 1, got ", horizon);
  TEVIR_THROW_UNLESS(std::isfinite(beta) && beta >= 0, "run.beta must be >= 0, got ", beta);
  TEVIR_THROW_UNLESS(std::isfinite(oracle_length_m) && oracle_length_m > 0 &&
                         std::isfinite(oracle_reach_m) && oracle_reach_m > 0,
                     "run.oracle_length_m and run.oracle_reach_m must be > 0 (", oracle_length_m,
                     ", ", oracle_reach_m, ")");
  TEVIR_THROW_UNLESS(oracle_dist_to == "argmax" || oracle_dist_to == "farthest",
                     "run.oracle_dist_to must be argmax or farthest, not '", oracle_dist_to, "'");
  TEVIR_THROW_UNLESS(oracle_final == "state" || oracle_final == "object",
                     "run.oracle_final must be state or object, not '", oracle_final, "'");
  TEVIR_THROW_UNLESS(std::isfinite(oracle_final_weight) && oracle_final_weight >= 0,
                     "run.oracle_final_weight must be >= 0, got ", oracle_final_weight);
  TEVIR_THROW_UNLESS(std::isfinite(oracle_final_fraction) && oracle_final_fraction >= 0 &&
                         (oracle_final_fraction == 0 || oracle_final == "object"),
                     "run.oracle_final_fraction must be >= 0, and set only with oracle_final: "
                     "object (got ",
                     oracle_final_fraction, " with ", oracle_final, ")");
  TEVIR_THROW_UNLESS(oracle_skip >= 0, "run.oracle_skip must be >= 0, got ", oracle_skip);
  TEVIR_THROW_UNLESS(oracle_progress_from == "argmax" || oracle_progress_from == "pointer",
                     "run.oracle_progress_from must be argmax or pointer, not '",
                     oracle_progress_from, "'");
  TEVIR_THROW_UNLESS(std::isfinite(oracle_alpha) && oracle_alpha >= 0,
                     "run.oracle_alpha must be >= 0, got ", oracle_alpha);
  TEVIR_THROW_UNLESS(env_steps >= 1, "run.env_steps must be >= 1, got ", env_steps);
  TEVIR_THROW_UNLESS(envs >= 1 && envs <= 64, "run.envs must be in 1..64, got ", envs);
  TEVIR_THROW_UNLESS(max_episode_steps >= 1, "run.max_episode_steps must be >= 1");
  TEVIR_THROW_UNLESS(random_steps >= 0, "run.random_steps must be >= 0");
  TEVIR_THROW_UNLESS(expert_steps >= 0, "run.expert_steps must be >= 0");
  TEVIR_THROW_UNLESS(std::isfinite(utd) && utd > 0 && utd <= 64, "run.utd must be in (0, 64], got ",
                     utd);
  TEVIR_THROW_UNLESS(batch_size >= 1, "run.batch_size must be >= 1");
  TEVIR_THROW_UNLESS(replay_capacity >= 0, "run.replay_capacity must be >= 0");
  TEVIR_THROW_UNLESS(learner_slack_steps >= 1, "run.learner_slack_steps must be >= 1");
  TEVIR_THROW_UNLESS(sync_every_updates >= 1, "run.sync_every_updates must be >= 1");
  TEVIR_THROW_UNLESS(std::isfinite(reward_scale) && reward_scale > 0,
                     "run.reward_scale must be > 0, got ", reward_scale);
  TEVIR_THROW_UNLESS(eval_every >= 1 && eval_episodes >= 1,
                     "run.eval_every and run.eval_episodes must be >= 1");
  TEVIR_THROW_UNLESS(eval_first_seed >= 5000,
                     "run.eval_first_seed must be >= 5000 (training seeds are below 5000), got ",
                     eval_first_seed);
  TEVIR_THROW_UNLESS(checkpoint_every >= 1, "run.checkpoint_every must be >= 1");
  for (double t : {sim_timeout_s, reward_timeout_s, server_wait_s}) {
    TEVIR_THROW_UNLESS(std::isfinite(t) && t > 0, "run timeouts must be > 0 s, got ", t);
  }
  TEVIR_THROW_UNLESS(busy_retries >= 0, "run.busy_retries must be >= 0");
  sac.Validate();
}

RlConfig LoadRlConfig(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    TEVIR_THROW_UNLESS(false, "cannot read RL config '", path, "': ", e.what());
  }
  RlConfig c;
  CheckYamlKeys(root, {"run", "sac"}, path);
  if (const YAML::Node run = root["run"]) {
    const std::string where = path + " run";
    CheckYamlKeys(run,
                  {"task",
                   "mode",
                   "progress_feature",
                   "horizon",
                   "text",
                   "beta",
                   "oracle_length_m",
                   "oracle_reach_m",
                   "oracle_alpha",
                   "oracle_object",
                   "oracle_dist_to",
                   "oracle_dist",
                   "oracle_final",
                   "oracle_final_weight",
                   "oracle_final_fraction",
                   "oracle_skip",
                   "oracle_progress_from",
                   "env_steps",
                   "envs",
                   "max_episode_steps",
                   "random_steps",
                   "expert_steps",
                   "utd",
                   "batch_size",
                   "replay_capacity",
                   "learner_slack_steps",
                   "sync_every_updates",
                   "reward_scale",
                   "normalize_reward",
                   "eval_every",
                   "eval_episodes",
                   "eval_first_seed",
                   "eval_trace",
                   "seed",
                   "checkpoint_every",
                   "checkpoint_replay",
                   "sim_timeout_s",
                   "reward_timeout_s",
                   "server_wait_s",
                   "busy_retries"},
                  where);
    ReadYaml(run, "task", &c.task, where);
    std::string mode;
    ReadYaml(run, "mode", &mode, where);
    if (!mode.empty()) c.mode = ParseRewardMode(mode);
    ReadYaml(run, "progress_feature", &c.progress_feature, where);
    ReadYaml(run, "horizon", &c.horizon, where);
    ReadYaml(run, "text", &c.text, where);
    ReadYaml(run, "beta", &c.beta, where);
    ReadYaml(run, "oracle_length_m", &c.oracle_length_m, where);
    ReadYaml(run, "oracle_reach_m", &c.oracle_reach_m, where);
    ReadYaml(run, "oracle_alpha", &c.oracle_alpha, where);
    ReadYaml(run, "oracle_object", &c.oracle_object, where);
    ReadYaml(run, "oracle_dist_to", &c.oracle_dist_to, where);
    ReadYaml(run, "oracle_dist", &c.oracle_dist, where);
    ReadYaml(run, "oracle_final", &c.oracle_final, where);
    ReadYaml(run, "oracle_final_weight", &c.oracle_final_weight, where);
    ReadYaml(run, "oracle_final_fraction", &c.oracle_final_fraction, where);
    ReadYaml(run, "oracle_skip", &c.oracle_skip, where);
    ReadYaml(run, "oracle_progress_from", &c.oracle_progress_from, where);
    ReadYaml(run, "env_steps", &c.env_steps, where);
    ReadYaml(run, "envs", &c.envs, where);
    ReadYaml(run, "max_episode_steps", &c.max_episode_steps, where);
    ReadYaml(run, "random_steps", &c.random_steps, where);
    ReadYaml(run, "expert_steps", &c.expert_steps, where);
    ReadYaml(run, "utd", &c.utd, where);
    ReadYaml(run, "batch_size", &c.batch_size, where);
    ReadYaml(run, "replay_capacity", &c.replay_capacity, where);
    ReadYaml(run, "learner_slack_steps", &c.learner_slack_steps, where);
    ReadYaml(run, "sync_every_updates", &c.sync_every_updates, where);
    ReadYaml(run, "reward_scale", &c.reward_scale, where);
    ReadYaml(run, "normalize_reward", &c.normalize_reward, where);
    ReadYaml(run, "eval_every", &c.eval_every, where);
    ReadYaml(run, "eval_episodes", &c.eval_episodes, where);
    ReadYaml(run, "eval_first_seed", &c.eval_first_seed, where);
    ReadYaml(run, "eval_trace", &c.eval_trace, where);
    ReadYaml(run, "seed", &c.seed, where);
    ReadYaml(run, "checkpoint_every", &c.checkpoint_every, where);
    ReadYaml(run, "checkpoint_replay", &c.checkpoint_replay, where);
    ReadYaml(run, "sim_timeout_s", &c.sim_timeout_s, where);
    ReadYaml(run, "reward_timeout_s", &c.reward_timeout_s, where);
    ReadYaml(run, "server_wait_s", &c.server_wait_s, where);
    ReadYaml(run, "busy_retries", &c.busy_retries, where);
  }
  if (const YAML::Node sac = root["sac"]) {
    const std::string where = path + " sac";
    CheckYamlKeys(sac,
                  {"hidden", "layers", "actor_lr", "critic_lr", "alpha_lr", "gamma", "tau",
                   "init_alpha", "target_entropy", "actor_update_every", "log_std_min",
                   "log_std_max", "critic_layer_norm", "device"},
                  where);
    ReadYaml(sac, "hidden", &c.sac.hidden, where);
    ReadYaml(sac, "layers", &c.sac.layers, where);
    ReadYaml(sac, "actor_lr", &c.sac.actor_lr, where);
    ReadYaml(sac, "critic_lr", &c.sac.critic_lr, where);
    ReadYaml(sac, "alpha_lr", &c.sac.alpha_lr, where);
    ReadYaml(sac, "gamma", &c.sac.gamma, where);
    ReadYaml(sac, "tau", &c.sac.tau, where);
    ReadYaml(sac, "init_alpha", &c.sac.init_alpha, where);
    ReadYaml(sac, "target_entropy", &c.sac.target_entropy, where);
    ReadYaml(sac, "actor_update_every", &c.sac.actor_update_every, where);
    ReadYaml(sac, "log_std_min", &c.sac.log_std_min, where);
    ReadYaml(sac, "log_std_max", &c.sac.log_std_max, where);
    ReadYaml(sac, "critic_layer_norm", &c.sac.critic_layer_norm, where);
    ReadYaml(sac, "device", &c.sac.device, where);
  }
  try {
    c.Validate();
  } catch (const InvalidArgument& e) {
    TEVIR_THROW_UNLESS(false, path, ": ", e.what());
  }
  return c;
}

}  // namespace tevir::rl
