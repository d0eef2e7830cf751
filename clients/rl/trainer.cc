#include "clients/rl/trainer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "base/check.h"
#include "clients/rl/replay_buffer.h"
#include "clients/rl/run_report.h"
#include "clients/rl/sac_agent.h"
#include "clients/rl/trace.h"

namespace tevir::rl {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

uint64_t Mix(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

std::string RngState(const std::mt19937_64& rng) {
  std::ostringstream out;
  out << rng;
  return out.str();
}

void SetRngState(std::mt19937_64* rng, const std::string& state) {
  std::istringstream in(state);
  in >> *rng;
  TEVIR_THROW_UNLESS(!in.fail(), "the checkpoint's RNG state is corrupt");
}

// What a run's checkpoint must agree with to be resumed.
json Identity(const RlConfig& c, int state_dim, int action_dim) {
  return json{{"task", c.task},
              {"mode", RewardModeName(c.mode)},
              {"progress_feature", c.progress_feature},
              {"seed", c.seed},
              {"state_dim", state_dim},
              {"action_dim", action_dim},
              {"hidden", c.sac.hidden},
              {"layers", c.sac.layers}};
}

// One evaluation episode's outcome.
struct EvalEpisode {
  bool success = false;
  double tevir = 0.0, shaped = 0.0, mode = 0.0;
  double final_m = 0.0;
  double full_unlock_step = 0.0;
  double dist = 0.0, prog = 0.0;  // summed over the rewarded steps
  int rewarded = 0;
  json trace;  // with config.eval_trace: the episode, step by step
};

}  // namespace

std::vector<EvalRow> ReadMetrics(const std::string& path) {
  std::vector<EvalRow> rows;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    try {
      rows.push_back(json::parse(line).get<EvalRow>());
    } catch (const std::exception& e) {
      TEVIR_THROW_UNLESS(false, "'", path, "' line ", rows.size() + 1,
                         " is not a metrics row: ", e.what());
    }
  }
  return rows;
}

struct Trainer::Impl {
  enum class Phase { kTrain, kEval, kDone };
  struct Job {
    enum Kind { kNone, kTrain, kEval } kind = kNone;
    uint64_t seed = 0;
    int64_t index = 0;  // training episode number / evaluation episode number
  };

  Impl(RlConfig c, std::string out, std::function<void(const std::string&)> l)
      : config(std::move(c)), out_dir(std::move(out)), log(std::move(l)) {
    config.Validate();
  }

  // ---- everything below `mutex` guards, unless said otherwise ----
  RlConfig config;
  std::string out_dir;
  std::function<void(const std::string&)> log;
  std::mutex mutex;
  std::condition_variable changed;
  Phase phase = Phase::kTrain;
  std::unique_ptr<SacAgent> agent;  // the learner thread's only (Save/Update outside the lock)
  std::unique_ptr<ReplayBuffer> replay;
  std::shared_ptr<const PolicySnapshot> policy;
  std::mt19937_64 sample_rng;
  int state_dim = 0;  // the agent's input size
  int env_state_dim = 0;
  int action_dim = 0;

  int64_t env_steps = 0;          // training steps taken
  int64_t env_steps_claimed = 0;  // steps of the training episodes started (at most budget)
  int64_t updates = 0;
  int64_t train_episodes = 0;  // started
  int active_train = 0;
  int64_t next_eval_at = 0;
  int64_t next_checkpoint_at = 0;
  int64_t metrics_rows = 0;
  std::deque<Job> eval_queue;
  std::vector<EvalEpisode> eval_done;
  int eval_in_flight = 0;
  std::map<std::string, int64_t> dropped;
  int64_t dropped_total = 0;
  int64_t lost_episodes = 0;
  int64_t busy_retries = 0;
  // Welford statistics of the composed rewards added (for normalize_reward).
  double reward_count = 0.0, reward_mean = 0.0, reward_m2 = 0.0;
  TimeSplit time;            // over resumes
  double wall_before = 0.0;  // wall seconds of earlier sessions of this run
  double train_s_before = 0.0;
  UpdateStats last_stats;
  std::string fatal;  // an environment failed for good
  bool stop_requested = false;
  std::vector<EvalRow> rows;

  Clock::time_point session_start = Clock::now();
  double session_train_s = 0.0;  // training time of this session (not evaluating)
  Clock::time_point phase_start = Clock::now();

  std::string checkpoint_dir() const { return out_dir + "/checkpoint"; }
  std::string metrics_path() const { return out_dir + "/metrics.jsonl"; }
  double wall_s() const { return wall_before + Since(session_start); }
  double train_s() const {
    return train_s_before + session_train_s + (phase == Phase::kTrain ? Since(phase_start) : 0.0);
  }

  int64_t TargetUpdates() const {
    const int64_t learning = env_steps - config.random_steps;
    return learning <= 0 ? 0 : static_cast<int64_t>(std::floor(config.utd * learning));
  }
  bool LearningStarted() const { return env_steps >= config.random_steps && replay->size() >= 1; }
  bool CanUpdate() const {
    return phase == Phase::kTrain && LearningStarted() && updates < TargetUpdates();
  }
  // An evaluation is due every eval_every env steps and once more at the end of the budget.
  bool EvalDue() const { return env_steps_claimed >= std::min(next_eval_at, config.env_steps); }
  double RewardScale() const {
    double scale = config.reward_scale;
    if (config.normalize_reward && reward_count > 1) {
      scale /= std::max(std::sqrt(reward_m2 / (reward_count - 1)), 1e-3);
    }
    return scale;
  }

  std::vector<double> Feature(const std::vector<double>& state, uint32_t m) const {
    std::vector<double> s = state;
    if (config.progress_feature) s.push_back(static_cast<double>(m) / config.horizon);
    return s;
  }

  // ---- environment threads ----

  Job NextJob() {
    std::unique_lock<std::mutex> lock(mutex);
    for (;;) {
      if (phase == Phase::kDone || !fatal.empty()) return {};
      if (phase == Phase::kEval && !eval_queue.empty()) {
        Job j = eval_queue.front();
        eval_queue.pop_front();
        ++eval_in_flight;
        return j;
      }
      if (phase == Phase::kTrain && !stop_requested && !EvalDue() &&
          env_steps_claimed < config.env_steps) {
        Job j;
        j.kind = Job::kTrain;
        j.index = train_episodes++;
        j.seed = Mix(config.seed * 1000003ull + static_cast<uint64_t>(j.index)) % 5000;
        env_steps_claimed += config.max_episode_steps;
        ++active_train;
        return j;
      }
      if (stop_requested && active_train == 0 && eval_in_flight == 0) return {};
      changed.wait(lock);
    }
  }

  void EnvThread(Environment* env) {
    try {
      for (;;) {
        const Job job = NextJob();
        if (job.kind == Job::kNone) break;
        if (job.kind == Job::kTrain) {
          TrainEpisode(env, job);
        } else {
          EvalEpisodeJob(env, job);
        }
      }
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(mutex);
      if (fatal.empty()) fatal = e.what();
      active_train = 0;
      eval_in_flight = 0;
      changed.notify_all();
    }
  }

  void CountDrop(const StepOutcome& out) {
    ++dropped_total;
    ++dropped[out.lost ? "LOST" : msg::StatusName(out.status)];
  }

  void TrainEpisode(Environment* env, const Job& job) {
    std::mt19937_64 rng(Mix(config.seed ^ Mix(static_cast<uint64_t>(job.index) + 17)));
    std::uniform_real_distribution<double> uniform(-1.0, 1.0);
    StepOutcome first = env->Reset(job.seed);
    uint32_t m = 1;
    std::vector<double> s = Feature(first.state, m);
    int steps = 0;
    bool lost = false;
    bool expert = false;  // this episode acts with the scripted expert (RlConfig::expert_steps)
    std::vector<double> expert_action = first.expert_action;  // for the state s
    double env_sim0 = env->sim_seconds(), env_rew0 = env->reward_seconds();
    for (;;) {
      // Wait for the learner when it has fallen behind the update-to-data ratio.
      std::shared_ptr<const PolicySnapshot> pi;
      bool random = false;
      {
        std::unique_lock<std::mutex> lock(mutex);
        const Clock::time_point t0 = Clock::now();
        changed.wait(lock, [&] {
          return !fatal.empty() || !LearningStarted() ||
                 TargetUpdates() - updates <=
                     static_cast<int64_t>(config.utd * config.learner_slack_steps);
        });
        time.throttle += Since(t0);
        random = env_steps < config.random_steps || policy == nullptr;
        if (steps == 0) expert = env_steps < config.expert_steps;
        pi = policy;
      }
      const Clock::time_point t_act = Clock::now();
      std::vector<double> a(action_dim);
      if (expert) {
        const std::vector<double>& e =
            CheckedExpertAction(expert_action, a.size(), "run.expert_steps");
        for (size_t i = 0; i < a.size(); ++i) a[i] = std::clamp(e[i], -1.0, 1.0);
      } else if (random) {
        for (double& v : a) v = uniform(rng);
      } else {
        a = pi->Act(s, false, rng);
      }
      const double act = Since(t_act);
      const StepOutcome out = env->Step(a);
      ++steps;
      expert_action = out.expert_action;
      if (out.rewarded) m = FeaturePointer(out.parts);
      std::vector<double> s2 = Feature(out.state, m);
      {
        std::lock_guard<std::mutex> lock(mutex);
        time.act += act;
        ++env_steps;
        busy_retries += out.busy_retries;
        if (out.rewarded) {
          const double r = ComposeReward(config.mode, out.parts);
          replay->Add(s, a, r, s2, 1.0);  // time limits are not terminals
          reward_count += 1.0;
          const double delta = r - reward_mean;
          reward_mean += delta / reward_count;
          reward_m2 += delta * (r - reward_mean);
        } else {
          CountDrop(out);
        }
        if (out.lost) {
          ++lost_episodes;
          lost = true;
        }
        changed.notify_all();
      }
      if (lost || out.last) break;
      s = std::move(s2);
    }
    std::lock_guard<std::mutex> lock(mutex);
    time.sim += env->sim_seconds() - env_sim0;
    time.reward += env->reward_seconds() - env_rew0;
    // An episode cut short (or ended by the bridge before max_episode_steps) gives back the
    // steps it had claimed.
    env_steps_claimed -= std::max(0, config.max_episode_steps - steps);
    --active_train;
    changed.notify_all();
  }

  void EvalEpisodeJob(Environment* env, const Job& job) {
    std::shared_ptr<const PolicySnapshot> pi;
    {
      std::lock_guard<std::mutex> lock(mutex);
      pi = policy;
    }
    std::mt19937_64 rng(job.seed);
    std::uniform_real_distribution<double> uniform(-1.0, 1.0);
    EvalEpisode e;
    bool lost = false;
    StepOutcome first = env->Reset(job.seed);
    uint32_t m = 1;
    std::vector<double> s = Feature(first.state, m);
    int steps = 0;
    json trace_steps = json::array();
    if (config.eval_trace) trace_steps.push_back(TraceStep(0, nullptr, first));
    for (;;) {
      std::vector<double> a(action_dim);
      if (pi == nullptr) {
        for (double& v : a) v = uniform(rng);  // no policy yet: the random one that acts first
      } else {
        a = pi->Act(s, true, rng);
      }
      const StepOutcome out = env->Step(a);
      ++steps;
      e.success = e.success || out.success;
      if (config.eval_trace) trace_steps.push_back(TraceStep(steps, &a, out));
      if (out.rewarded) {
        m = FeaturePointer(out.parts);
        e.tevir += out.parts.total;
        e.shaped += out.parts.shaped;
        e.mode += ComposeReward(config.mode, out.parts);
        e.final_m = out.parts.m;
        e.dist += out.parts.dist;
        e.prog += out.parts.prog;
        ++e.rewarded;
        if (e.full_unlock_step == 0.0 && static_cast<int>(out.parts.m) >= config.horizon) {
          e.full_unlock_step = steps;
        }
      }
      if (out.lost) {
        lost = true;
        break;
      }
      if (out.last) break;
      s = Feature(out.state, m);
    }
    if (e.full_unlock_step == 0.0) e.full_unlock_step = steps + 1;
    if (config.eval_trace) {
      e.trace = {{"seed", job.seed}, {"success", e.success}, {"steps", std::move(trace_steps)}};
    }
    std::lock_guard<std::mutex> lock(mutex);
    --eval_in_flight;
    if (lost) {
      eval_queue.push_back(job);  // the same seed again, once a server is back
    } else {
      eval_done.push_back(e);
    }
    changed.notify_all();
  }

  // ---- learner thread (the caller of Run) ----

  void StartEval() {
    session_train_s += Since(phase_start);
    phase = Phase::kEval;
    phase_start = Clock::now();
    eval_done.clear();
    eval_queue.clear();
    for (int i = 0; i < config.eval_episodes; ++i) {
      Job j;
      j.kind = Job::kEval;
      j.index = i;
      j.seed = config.eval_first_seed + static_cast<uint64_t>(i);
      eval_queue.push_back(j);
    }
    changed.notify_all();
  }

  // Called with the lock held; releases it while writing files.
  void FinishEval(std::unique_lock<std::mutex>& lock) {
    EvalRow r;
    r.env_steps = env_steps;
    r.updates = updates;
    r.episodes = static_cast<int>(eval_done.size());
    for (const EvalEpisode& e : eval_done) {
      r.success_rate += e.success ? 1.0 : 0.0;
      r.tevir_return += e.tevir;
      r.shaped_return += e.shaped;
      r.mode_return += e.mode;
      r.final_m += e.final_m;
      r.full_unlock_step += e.full_unlock_step;
      r.dist_mean += e.rewarded > 0 ? e.dist / e.rewarded : 0.0;
      r.prog_mean += e.rewarded > 0 ? e.prog / e.rewarded : 0.0;
    }
    const double n = std::max(1, r.episodes);
    r.success_rate /= n;
    r.tevir_return /= n;
    r.shaped_return /= n;
    r.mode_return /= n;
    r.final_m /= n;
    r.full_unlock_step /= n;
    r.dist_mean /= n;
    r.prog_mean /= n;
    r.wall_s = wall_s();
    const double ts = train_s();
    r.env_steps_per_s = ts > 0 ? env_steps / ts : 0.0;
    r.updates_per_s = time.learn > 0 ? updates / time.learn : 0.0;
    r.alpha = last_stats.alpha;
    r.critic_loss = last_stats.critic_loss;
    r.entropy = last_stats.entropy;
    r.dropped = dropped_total;
    r.lost_episodes = lost_episodes;
    r.time_s = time;
    rows.push_back(r);
    const bool finished = env_steps_claimed >= config.env_steps;
    const bool checkpoint = finished || env_steps >= next_checkpoint_at;
    next_eval_at = env_steps + config.eval_every;
    lock.unlock();
    {
      std::ofstream out(metrics_path(), std::ios::app);
      out << json(r).dump() << "\n";
    }
    if (config.eval_trace) WriteTrace(r.env_steps);
    lock.lock();
    ++metrics_rows;
    if (log) {
      char line[256];
      std::snprintf(line, sizeof(line),
                    "eval at %lld env steps: success %.2f, TeViR return %.1f, shaped return %.1f, "
                    "final M %.1f",
                    static_cast<long long>(r.env_steps), r.success_rate, r.tevir_return,
                    r.shaped_return, r.final_m);
      log(line);
    }
    if (checkpoint) {
      while (next_checkpoint_at <= env_steps) next_checkpoint_at += config.checkpoint_every;
      SaveCheckpoint(lock);
    }
    lock.unlock();
    WriteRunReport(out_dir, config, rows);
    lock.lock();
    phase = finished ? Phase::kDone : Phase::kTrain;
    phase_start = Clock::now();
    changed.notify_all();
  }

  // OUT/traces/eval-<env steps>.jsonl: one line per evaluation episode, in seed order. Runs
  // without the lock while the evaluation's episodes are all done (nothing writes eval_done).
  void WriteTrace(int64_t at) {
    std::vector<const EvalEpisode*> episodes;
    for (const EvalEpisode& e : eval_done) episodes.push_back(&e);
    std::sort(episodes.begin(), episodes.end(), [](const EvalEpisode* a, const EvalEpisode* b) {
      return a->trace.value("seed", uint64_t{0}) < b->trace.value("seed", uint64_t{0});
    });
    const std::string dir = out_dir + "/traces";
    std::filesystem::create_directories(dir);
    const std::string path = dir + "/eval-" + std::to_string(at) + ".jsonl";
    std::ofstream out(path + ".tmp");
    for (const EvalEpisode* e : episodes) out << e->trace.dump() << "\n";
    out.close();
    std::filesystem::rename(path + ".tmp", path);
  }

  // Called with the lock held and no episode in flight; releases it while writing.
  void SaveCheckpoint(std::unique_lock<std::mutex>& lock) {
    fs::create_directories(checkpoint_dir());
    json state = {{"identity", Identity(config, env_state_dim, action_dim)},
                  {"env_steps", env_steps},
                  {"env_steps_claimed", env_steps_claimed},
                  {"updates", updates},
                  {"train_episodes", train_episodes},
                  {"next_eval_at", next_eval_at},
                  {"next_checkpoint_at", next_checkpoint_at},
                  {"metrics_rows", metrics_rows},
                  {"dropped", dropped},
                  {"dropped_total", dropped_total},
                  {"lost_episodes", lost_episodes},
                  {"busy_retries", busy_retries},
                  {"reward_stats", {reward_count, reward_mean, reward_m2}},
                  {"time_s", {time.sim, time.reward, time.act, time.throttle, time.learn}},
                  {"wall_s", wall_s()},
                  {"train_s", train_s()},
                  {"sample_rng", RngState(sample_rng)},
                  {"replay", config.checkpoint_replay}};
    lock.unlock();
    const std::string dir = checkpoint_dir();
    agent->Save(dir + "/agent.pt.next");
    if (config.checkpoint_replay) replay->Save(dir + "/replay.bin.next");
    {
      std::ofstream out(dir + "/state.json.next");
      out << state.dump(1) << "\n";
      TEVIR_THROW_UNLESS(out.good(), "cannot write the checkpoint in '", dir, "'");
    }
    // The three files move into place together: state.json last, and a resume that finds
    // *.next files beside an older state.json finishes the move (see LoadCheckpoint).
    fs::rename(dir + "/agent.pt.next", dir + "/agent.pt");
    if (config.checkpoint_replay) fs::rename(dir + "/replay.bin.next", dir + "/replay.bin");
    fs::rename(dir + "/state.json.next", dir + "/state.json");
    if (log)
      log("checkpoint written at " + std::to_string(state["env_steps"].get<int64_t>()) +
          " env steps");
    lock.lock();
  }

  bool LoadCheckpoint() {
    const std::string dir = checkpoint_dir();
    if (!fs::exists(dir + "/state.json")) return false;
    // A crash after state.json.next was written but before it was moved: the .next set is
    // complete (state.json.next is written last), so finish the move.
    if (fs::exists(dir + "/state.json.next")) {
      if (fs::exists(dir + "/agent.pt.next")) fs::rename(dir + "/agent.pt.next", dir + "/agent.pt");
      if (fs::exists(dir + "/replay.bin.next"))
        fs::rename(dir + "/replay.bin.next", dir + "/replay.bin");
      fs::rename(dir + "/state.json.next", dir + "/state.json");
    }
    std::ifstream in(dir + "/state.json");
    json state;
    try {
      state = json::parse(in);
    } catch (const std::exception& e) {
      TEVIR_THROW_UNLESS(false, "checkpoint '", dir, "/state.json' is corrupt: ", e.what());
    }
    const json expect = Identity(config, env_state_dim, action_dim);
    TEVIR_THROW_UNLESS(state["identity"] == expect, "the checkpoint in '", dir,
                       "' is of another run (", state["identity"].dump(), "; this run is ",
                       expect.dump(), "): use another --out or leave out --resume");
    agent->Load(dir + "/agent.pt");
    env_steps = state["env_steps"].get<int64_t>();
    env_steps_claimed = state["env_steps_claimed"].get<int64_t>();
    updates = state["updates"].get<int64_t>();
    TEVIR_THROW_UNLESS(updates == agent->updates(), "checkpoint '", dir,
                       "': the agent file and state.json disagree (", agent->updates(), " vs ",
                       updates, " updates)");
    train_episodes = state["train_episodes"].get<int64_t>();
    next_eval_at = state["next_eval_at"].get<int64_t>();
    next_checkpoint_at = state["next_checkpoint_at"].get<int64_t>();
    metrics_rows = state["metrics_rows"].get<int64_t>();
    dropped = state["dropped"].get<std::map<std::string, int64_t>>();
    dropped_total = state["dropped_total"].get<int64_t>();
    lost_episodes = state["lost_episodes"].get<int64_t>();
    busy_retries = state["busy_retries"].get<int64_t>();
    const auto stats = state["reward_stats"].get<std::vector<double>>();
    reward_count = stats.at(0);
    reward_mean = stats.at(1);
    reward_m2 = stats.at(2);
    const auto t = state["time_s"].get<std::vector<double>>();
    time.sim = t.at(0);
    time.reward = t.at(1);
    time.act = t.at(2);
    time.throttle = t.at(3);
    time.learn = t.at(4);
    wall_before = state["wall_s"].get<double>();
    train_s_before = state["train_s"].get<double>();
    SetRngState(&sample_rng, state["sample_rng"].get<std::string>());
    if (state["replay"].get<bool>() && fs::exists(dir + "/replay.bin")) {
      replay->Load(dir + "/replay.bin");
    } else {
      // Without the buffer the run refills it with its current policy before learning again.
      config.random_steps = 0;
    }
    // The metrics rows after the checkpoint belong to training that is now redone.
    std::vector<EvalRow> all = ReadMetrics(metrics_path());
    if (static_cast<int64_t>(all.size()) > metrics_rows) all.resize(metrics_rows);
    rows = all;
    {
      std::ofstream out(metrics_path(), std::ios::trunc);
      for (const EvalRow& r : rows) out << json(r).dump() << "\n";
    }
    last_stats.alpha = agent->alpha();
    return true;
  }

  void ProgressLine(double* last_print) {
    const double now = wall_s();
    if (!log || now - *last_print < 5.0) return;
    *last_print = now;
    const double ts = train_s();
    const double rate =
        ts > 1 ? (env_steps - steps_at_session_start) / std::max(1.0, ts - train_s_before) : 0.0;
    const double left = rate > 0 ? (config.env_steps - env_steps) / rate : 0.0;
    char line[256];
    std::snprintf(line, sizeof(line),
                  "%s %s seed %llu: %lld/%lld env steps (%.0f/s), %lld updates, %s, ETA %.0f min, "
                  "last success %.2f, dropped %lld",
                  config.task.c_str(), RewardModeName(config.mode),
                  static_cast<unsigned long long>(config.seed), static_cast<long long>(env_steps),
                  static_cast<long long>(config.env_steps), rate, static_cast<long long>(updates),
                  phase == Phase::kEval ? "evaluating" : "training", left / 60.0,
                  rows.empty() ? 0.0 : rows.back().success_rate,
                  static_cast<long long>(dropped_total));
    log(line);
  }

  int64_t steps_at_session_start = 0;

  RunSummary Run(const EnvFactory& make_env, bool resume, const std::atomic<bool>* stop) {
    fs::create_directories(out_dir);
    std::vector<std::unique_ptr<Environment>> envs;
    for (int i = 0; i < config.envs; ++i) envs.push_back(make_env(i));
    env_state_dim = envs.front()->state_dim();
    action_dim = envs.front()->action_dim();
    state_dim = config.AgentStateDim(env_state_dim);
    SacConfig sac = config.sac;
    sac.seed = Mix(config.seed + 101);
    agent = std::make_unique<SacAgent>(sac, state_dim, action_dim);
    replay = std::make_unique<ReplayBuffer>(
        config.replay_capacity > 0 ? config.replay_capacity : config.env_steps, state_dim,
        action_dim);
    sample_rng.seed(Mix(config.seed + 202));
    bool resumed = false;
    if (resume) {
      resumed = LoadCheckpoint();
    } else {
      TEVIR_THROW_UNLESS(!fs::exists(checkpoint_dir() + "/state.json"), "'", out_dir,
                         "' already holds a run: add --resume to go on with it, or choose "
                         "another --out");
      fs::remove(metrics_path());
    }
    if (log) {
      log(resumed ? "resumed at " + std::to_string(env_steps) + " env steps, " +
                        std::to_string(updates) + " updates"
                  : "new run in " + out_dir);
    }
    if (updates > 0 || resumed) policy = std::make_shared<PolicySnapshot>(agent->Snapshot());
    steps_at_session_start = env_steps;
    session_start = Clock::now();
    phase_start = Clock::now();
    phase = env_steps_claimed >= config.env_steps && next_eval_at > env_steps ? Phase::kDone
                                                                              : Phase::kTrain;

    std::vector<std::thread> threads;
    for (auto& env : envs) threads.emplace_back([this, e = env.get()] { EnvThread(e); });

    double last_print = 0.0;
    std::unique_lock<std::mutex> lock(mutex);
    for (;;) {
      if (stop != nullptr && stop->load() && !stop_requested) {
        stop_requested = true;
        changed.notify_all();
      }
      if (!fatal.empty() || phase == Phase::kDone) break;
      if (stop_requested && active_train == 0) break;
      if (phase == Phase::kEval && eval_queue.empty() && eval_in_flight == 0) {
        FinishEval(lock);
        continue;
      }
      if (CanUpdate()) {
        const Batch batch = replay->Sample(config.batch_size, RewardScale(), sample_rng);
        lock.unlock();
        const Clock::time_point t0 = Clock::now();
        const UpdateStats stats = agent->Update(batch);
        const double dt = Since(t0);
        std::shared_ptr<const PolicySnapshot> snapshot;
        if ((agent->updates() % config.sync_every_updates) == 0) {
          snapshot = std::make_shared<PolicySnapshot>(agent->Snapshot());
        }
        lock.lock();
        time.learn += dt;
        ++updates;
        last_stats = stats;
        if (snapshot) policy = std::move(snapshot);
        changed.notify_all();
        ProgressLine(&last_print);
        continue;
      }
      // An evaluation starts once the episodes before it ended and the learner caught up.
      if (phase == Phase::kTrain && EvalDue() && active_train == 0 && !stop_requested) {
        StartEval();
        continue;
      }
      changed.wait_for(lock, std::chrono::milliseconds(500));
      ProgressLine(&last_print);
    }
    const bool finished = phase == Phase::kDone;
    if (!finished && fatal.empty() && active_train == 0 && eval_in_flight == 0) {
      // Stopped between episodes: everything is consistent, so keep it.
      SaveCheckpoint(lock);
    }
    phase = Phase::kDone;
    changed.notify_all();
    lock.unlock();
    for (std::thread& t : threads) t.join();
    if (!fatal.empty()) {
      throw std::runtime_error("tevir-rl: an environment failed: " + fatal +
                               (rows.empty() ? "" : " (the last checkpoint can be resumed)"));
    }
    RunSummary s;
    s.finished = finished;
    s.env_steps = env_steps;
    s.updates = updates;
    s.evals = rows;
    s.dropped_by_status = dropped;
    s.lost_episodes = lost_episodes;
    s.busy_retries = busy_retries;
    s.wall_s = wall_s();
    return s;
  }
};

Trainer::Trainer(RlConfig config, std::string out_dir, std::function<void(const std::string&)> log)
    : impl_(std::make_unique<Impl>(std::move(config), std::move(out_dir), std::move(log))) {}

Trainer::~Trainer() = default;

RunSummary Trainer::Run(const EnvFactory& make_env, bool resume, const std::atomic<bool>* stop) {
  return impl_->Run(make_env, resume, stop);
}

}  // namespace tevir::rl
