#include "reward_server/service/server_bench.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <fstream>
#include <map>
#include <mutex>
#include <thread>

#include "base/check.h"
#include "base/stats.h"
#include "clients/observation.h"
#include "clients/synthetic_scene.h"
#include "idl/dds.h"
#include "reward_server/service/server_config.h"
#include "reward_server/service/server_models.h"
#include "reward_server/service/server_node.h"

namespace tevir {
namespace {

using Clock = std::chrono::steady_clock;

double ResidentMb() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  }
  return 0.0;
}

// One simulated worker's wait for the reward of its current step.
struct Slot {
  std::mutex mutex;
  std::condition_variable ready;
  uint64_t episode = 0;
  uint32_t step = 0;
  bool got = false;
  msg::Status status = msg::Status::kOk;
};

}  // namespace

nlohmann::json RunServerBench(const ServerBenchOptions& options) {
  TEVIR_THROW_UNLESS(options.workers >= 1 && options.workers <= 1024,
                     "--workers must be in [1, 1024]");
  TEVIR_THROW_UNLESS(options.seconds > 0, "--seconds must be > 0");
  TEVIR_THROW_UNLESS(options.episode_steps >= 2, "--steps must be >= 2");
  ServerConfig config = LoadServerConfig(options.config_path);
  // A private loopback domain and tag, so the bench never meets another server.
  config.dds = dds::TestConfig(static_cast<uint32_t>(200 + ::getpid() % 30));
  config.dds.tag = "tevir-bench-" + std::to_string(::getpid());
  config.max_episodes = std::max(config.max_episodes, 2 * options.workers);
  config.log_level = "warn";
  dds::DdsConfig client_dds = config.dds;
  if (!options.keystore.empty()) {
    // One identity for the process: Cyclone 0.10.2 gives every secure participant of a process
    // the first one's permissions (docs/security.md).
    config.dds.keystore = client_dds.keystore = options.keystore;
    config.dds.enclave = client_dds.enclave = "bench";
  }
  ServerNode node(config, MakeServerModels(config));
  std::thread server([&node] { node.Run(); });

  dds::Participant participant(client_dds);
  // Worker k writes as source bench/k: with source partitions (security) in that source's
  // partition, through writers of its own; without them all share one pair.
  std::vector<std::unique_ptr<dds::Writer<msg::Task>>> task_writers;
  std::vector<std::unique_ptr<dds::Writer<msg::Observation>>> obs_writers;
  for (int k = 0; k < (participant.source_partitions() ? options.workers : 1); ++k) {
    const std::vector<std::string> partitions =
        participant.PartitionsOf("bench/" + std::to_string(k));
    task_writers.push_back(std::make_unique<dds::Writer<msg::Task>>(
        participant, dds::kTaskTopic, dds::QosProfile::kTask, partitions));
    obs_writers.push_back(std::make_unique<dds::Writer<msg::Observation>>(
        participant, dds::kObservationTopic, dds::QosProfile::kObservation, partitions));
  }
  dds::Reader<msg::Reward> reward_reader(participant, dds::kRewardTopic, dds::QosProfile::kReward,
                                         participant.PartitionsMatching("bench/*"));
  dds::Reader<msg::Plan> plan_reader(participant, dds::kPlanTopic, dds::QosProfile::kPlan,
                                     participant.PartitionsMatching("bench/*"));
  const auto wait = std::chrono::seconds(20);
  // (With source partitions the server makes its Reward writer when a source's Task arrives.)
  if (!obs_writers[0]->WaitForReaders(1, wait) ||
      (!participant.source_partitions() && !reward_reader.WaitForWriters(1, wait))) {
    node.Stop();
    server.join();
    TEVIR_THROW_UNLESS(false, "the bench's server did not come up on its loopback domain");
  }

  // The episode every worker plays: the drawn scene's expert, rendered once.
  const SyntheticScene scene(3);
  std::vector<std::vector<RgbImage>> frames;
  for (int t = 0; t < options.episode_steps; ++t) {
    frames.push_back(scene.Render(scene.ExpertState(t / (options.episode_steps - 1.0))));
  }

  std::vector<std::unique_ptr<Slot>> slots;
  for (int k = 0; k < options.workers; ++k) slots.push_back(std::make_unique<Slot>());
  std::atomic<bool> done{false};
  std::mutex plan_mutex;
  std::vector<double> plan_s;
  // Rewards (and plans) are taken by one thread and handed to the waiting worker.
  std::thread taker([&] {
    dds::WaitSet ws(participant);
    ws.Attach(reward_reader.read_condition(), 1);
    std::vector<msg::Reward> rewards;
    std::vector<msg::Plan> plans;
    while (!done) {
      ws.Wait(std::chrono::milliseconds(50));
      rewards.clear();
      reward_reader.Take(&rewards, 256);
      for (const msg::Reward& r : rewards) {
        const int k = std::stoi(r.source.substr(r.source.find('/') + 1));
        if (k < 0 || k >= options.workers) continue;
        Slot& s = *slots[k];
        std::lock_guard<std::mutex> lock(s.mutex);
        if (r.episode == s.episode && r.step == s.step) {
          s.got = true;
          s.status = r.status;
          s.ready.notify_one();
        }
      }
      plans.clear();
      plan_reader.Take(&plans, 16);
      std::lock_guard<std::mutex> lock(plan_mutex);
      for (const msg::Plan& p : plans) plan_s.push_back(p.generation_s);
    }
  });

  std::mutex results_mutex;
  std::vector<double> latencies, first_latencies;
  int errors = 0;
  const auto start = Clock::now();
  const auto end = start + std::chrono::duration_cast<Clock::duration>(
                               std::chrono::duration<double>(options.seconds));
  std::vector<std::thread> clients;
  for (int k = 0; k < options.workers; ++k) {
    clients.emplace_back([&, k] {
      const std::string source = "bench/" + std::to_string(k);
      dds::Writer<msg::Task>& task_writer = *task_writers[task_writers.size() > 1 ? k : 0];
      dds::Writer<msg::Observation>& obs_writer = *obs_writers[obs_writers.size() > 1 ? k : 0];
      Slot& slot = *slots[k];
      std::vector<double> mine, first;
      int my_errors = 0;
      // Until the time is up, and at least one whole episode per worker.
      for (uint64_t episode = 1; episode == 1 || Clock::now() < end; ++episode) {
        msg::Task task;
        task.source = source;
        task.episode = episode;
        task.task_name = "drawer-open";
        task.text = "Open a drawer.";
        task.overrides.seed = episode;
        task_writer.Write(task);
        for (int t = 0; t < options.episode_steps && (episode == 1 || Clock::now() < end); ++t) {
          msg::Observation o = MakeObservation(source, episode, static_cast<uint32_t>(t),
                                               SyntheticScene::views(), frames[t]);
          o.last = t + 1 == options.episode_steps;
          {
            std::lock_guard<std::mutex> lock(slot.mutex);
            slot.episode = episode;
            slot.step = static_cast<uint32_t>(t);
            slot.got = false;
          }
          const auto sent = Clock::now();
          o.stamp_ns = msg::NowNs();
          obs_writer.Write(o);
          std::unique_lock<std::mutex> lock(slot.mutex);
          if (!slot.ready.wait_for(lock, wait, [&slot] { return slot.got; })) {
            ++my_errors;  // no reward within 20 s
            break;
          }
          if (slot.status != msg::Status::kOk) ++my_errors;
          const double ms = std::chrono::duration<double, std::milli>(Clock::now() - sent).count();
          (t == 0 ? first : mine).push_back(ms);
        }
        task_writer.Dispose(task);
      }
      std::lock_guard<std::mutex> lock(results_mutex);
      latencies.insert(latencies.end(), mine.begin(), mine.end());
      first_latencies.insert(first_latencies.end(), first.begin(), first.end());
      errors += my_errors;
    });
  }
  for (std::thread& t : clients) t.join();
  const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  const double rss = ResidentMb();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the last plans' samples
  done = true;
  taker.join();
  node.Stop();
  server.join();

  double plan_mean = 0;
  for (double s : plan_s) plan_mean += s;
  plan_mean = plan_s.empty() ? 0.0 : 1e3 * plan_mean / static_cast<double>(plan_s.size());
  const size_t steps = latencies.size() + first_latencies.size();
  return {
      {"workers", options.workers},
      {"seconds", elapsed},
      {"episode_steps", options.episode_steps},
      {"config", options.config_path},
      {"server_workers", config.workers},
      {"plan_workers", config.plan_workers},
      {"steps", steps},
      {"security", options.keystore.empty() ? "off" : options.keystore},
      {"steps_per_s", static_cast<double>(steps) / elapsed},
      {"p50_ms", Percentile(latencies, 50)},
      {"p99_ms", Percentile(latencies, 99)},
      {"max_ms", latencies.empty() ? 0.0 : *std::max_element(latencies.begin(), latencies.end())},
      {"first_step_p50_ms", Percentile(first_latencies, 50)},
      {"plan_ms", plan_mean},
      {"plans", plan_s.size()},
      {"errors", errors},
      {"rss_mb", rss}};
}

}  // namespace tevir
