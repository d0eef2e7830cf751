// The peers of scripts/soak (docs/soak.md), besides the server and the sim bridge.
//
//   soak_peer worker --source sim/3 --ledger FILE [--task T] [--seconds S] [--window W] DDS...
//     drives one environment of a tevir-sim bridge with the expert's action and watches the
//     Reward of every Observation through RewardClient::Expect(obs), which sends unanswered
//     observations again to a restarted server. At most W observations wait for their Reward
//     at a time, as in an RL worker that needs its reward. One ledger line per event.
//   soak_peer audit --events FILE [--seconds S] DDS...
//     a bystander on its own host: reads every Observation and every Reward on the domain and
//     writes one line per sample, with its arrival time, for scripts/soak's report.
//
// Both stop at SIGINT/SIGTERM or after S seconds (0: until a signal). Times are the system
// clock in ns, shared by the namespaces of one machine.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "clients/client_errors.h"
#include "clients/reward_client.h"
#include "clients/sim_client.h"
#include "idl/dds.h"
#include "idl/stop_signals.h"

namespace {

using namespace std::chrono_literals;
using tevir::msg::NowNs;

// A line-per-event file, flushed at each line so that a kill -9 loses at most the line being
// written.
class Ledger {
 public:
  explicit Ledger(const std::string& path) : file_(std::fopen(path.c_str(), "a")) {
    if (file_ == nullptr) throw std::runtime_error("cannot open " + path);
  }
  ~Ledger() { std::fclose(file_); }
  Ledger(const Ledger&) = delete;
  Ledger& operator=(const Ledger&) = delete;

  template <typename... Args>
  void Line(const char* format, Args... args) {
    std::lock_guard<std::mutex> lock(mutex_);
    std::fprintf(file_, format, args...);
    std::fputc('\n', file_);
    std::fflush(file_);
  }

 private:
  std::mutex mutex_;
  FILE* file_;
};

struct Deadline {
  explicit Deadline(double seconds)
      : end(std::chrono::steady_clock::now() +
            std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                std::chrono::duration<double>(seconds > 0 ? seconds : 1e9))) {}
  bool Passed() const { return std::chrono::steady_clock::now() >= end; }
  std::chrono::steady_clock::time_point end;
};

int RunWorker(const tevir::dds::DdsConfig& dds, const std::string& source, const std::string& task,
              double seconds, int window, const std::string& ledger_path, std::atomic<bool>* stop) {
  Ledger ledger(ledger_path);
  const tevir::dds::Participant participant(dds);
  tevir::clients::SimClient sim(participant, source);
  tevir::clients::RewardClient rewards(participant, source);
  std::mutex mutex;
  std::condition_variable answered;
  int outstanding = 0;
  const auto watch = [&](const tevir::msg::Observation& obs) {
    ledger.Line("S %lld %s %llu %u", static_cast<long long>(NowNs()), obs.source.c_str(),
                static_cast<unsigned long long>(obs.episode), obs.step);
    {
      std::lock_guard<std::mutex> lock(mutex);
      ++outstanding;
    }
    rewards.Expect(obs, 120s,
                   [&, src = obs.source, ep = obs.episode,
                    step = obs.step](const tevir::clients::RewardResult& r) {
                     const long long t = NowNs();
                     if (r.reward) {
                       ledger.Line("A %lld %s %llu %u OK", t, src.c_str(),
                                   static_cast<unsigned long long>(ep), step);
                     } else {
                       try {
                         std::rethrow_exception(r.error);
                       } catch (const tevir::clients::StatusError& e) {
                         ledger.Line("A %lld %s %llu %u %s", t, src.c_str(),
                                     static_cast<unsigned long long>(ep), step,
                                     tevir::msg::StatusName(e.status()));
                       } catch (const std::exception&) {
                         ledger.Line("T %lld %s %llu %u", t, src.c_str(),
                                     static_cast<unsigned long long>(ep), step);
                       }
                     }
                     std::lock_guard<std::mutex> lock(mutex);
                     --outstanding;
                     answered.notify_all();
                   });
  };
  const Deadline deadline(seconds);
  // As an RL worker does: hear the server before the first step, so that its first Rewards
  // are not written before this client matches it (with security, before the handshake).
  while (!stop->load() && !deadline.Passed()) {
    try {
      rewards.WaitForServer(60s);
      break;
    } catch (const std::exception& e) {
      ledger.Line("E %lld %s", static_cast<long long>(NowNs()), e.what());
    }
  }
  std::mt19937_64 rng(std::hash<std::string>{}(source));
  std::normal_distribution<double> noise(0.0, 0.1);
  uint64_t seed = 0;
  while (!stop->load() && !deadline.Passed()) {
    try {
      sim.WaitForBridge(60s);
      tevir::msg::Observation obs = sim.Reset({task, seed++, 0, "", {}}, 10s);
      watch(obs);
      while (!obs.last && !stop->load() && !deadline.Passed()) {
        {
          std::unique_lock<std::mutex> lock(mutex);
          answered.wait_for(lock, 130s, [&] { return outstanding < window || stop->load(); });
        }
        std::vector<double> action = obs.expert_action;
        if (action.empty()) action.assign(4, 0.0);
        for (double& a : action) a = std::clamp(a + noise(rng), -1.0, 1.0);
        obs = sim.Step(action, 10s);
        watch(obs);
      }
    } catch (const std::exception& e) {
      // The bridge went away (kill -9) or refused a command: start a new episode once it is back.
      ledger.Line("E %lld %s", static_cast<long long>(NowNs()), e.what());
      std::this_thread::sleep_for(200ms);
    }
  }
  // Every watched observation ends in a Reward, a status or a timeout before the worker goes.
  std::unique_lock<std::mutex> lock(mutex);
  answered.wait_for(lock, 125s, [&] { return outstanding == 0; });
  return 0;
}

int RunAudit(const tevir::dds::DdsConfig& dds, double seconds, const std::string& events_path,
             std::atomic<bool>* stop) {
  Ledger events(events_path);
  const tevir::dds::Participant participant(dds);
  tevir::dds::Reader<tevir::msg::Observation> observations(
      participant, tevir::dds::kObservationTopic, tevir::dds::QosProfile::kObservation,
      participant.PartitionsMatching("*"));
  tevir::dds::Reader<tevir::msg::Reward> rewards(participant, tevir::dds::kRewardTopic,
                                                 tevir::dds::QosProfile::kReward,
                                                 participant.PartitionsMatching("*"));
  tevir::dds::WaitSet waitset(participant);
  waitset.Attach(observations.read_condition(), 1);
  waitset.Attach(rewards.read_condition(), 2);
  const Deadline deadline(seconds);
  std::vector<tevir::msg::Observation> obs;
  std::vector<tevir::msg::Reward> rew;
  while (!stop->load() && !deadline.Passed()) {
    waitset.Wait(200ms);
    obs.clear();
    rew.clear();
    observations.Take(&obs, 256);
    rewards.Take(&rew, 256);
    const long long t = NowNs();
    for (const auto& o : obs) {
      events.Line("O %lld %s %llu %u", t, o.source.c_str(),
                  static_cast<unsigned long long>(o.episode), o.step);
    }
    for (const auto& r : rew) {
      events.Line("R %lld %s %llu %u %s", t, r.source.c_str(),
                  static_cast<unsigned long long>(r.episode), r.step,
                  tevir::msg::StatusName(r.status));
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"the soak's worker and auditor (docs/soak.md)"};
  app.require_subcommand(1);
  tevir::dds::DdsConfig dds;
  double seconds = 0;
  auto add_dds = [&](CLI::App* sub) {
    sub->add_option("--domain", dds.domain_id, "DDS domain id");
    sub->add_option("--tag", dds.tag, "DDS discovery tag");
    sub->add_option("--interface", dds.interface, "network interface");
    sub->add_option("--keystore", dds.keystore, "DDS Security keystore");
    sub->add_option("--enclave", dds.enclave, "this peer's enclave in the keystore");
    sub->add_option("--seconds", seconds, "stop after this long (0: at a signal)");
  };
  std::string source;
  std::string task = "drawer-open";
  std::string ledger;
  int window = 2;
  CLI::App* worker = app.add_subcommand("worker", "drive one environment, watch its rewards");
  add_dds(worker);
  worker->add_option("--source", source, "the environment, e.g. sim/3")->required();
  worker->add_option("--task", task, "task name");
  worker->add_option("--window", window, "observations waiting for their Reward at most")
      ->check(CLI::Range(1, 64));
  worker->add_option("--ledger", ledger, "event file (appended)")->required();
  std::string events;
  CLI::App* audit = app.add_subcommand("audit", "record every Observation and Reward");
  add_dds(audit);
  audit->add_option("--events", events, "event file (appended)")->required();
  CLI11_PARSE(app, argc, argv);

  std::atomic<bool> stop{false};
  const tevir::StopSignals signals([&stop] { stop = true; });
  try {
    if (worker->parsed()) return RunWorker(dds, source, task, seconds, window, ledger, &stop);
    return RunAudit(dds, seconds, events, &stop);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "soak_peer: %s\n", e.what());
    return 1;
  }
}
