#include "clients/load/load_generator.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <utility>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "base/check.h"
#include "base/process_stats.h"
#include "base/stats.h"
#include "clients/client_errors.h"
#include "clients/synthetic_scene.h"
#include "reward_server/model/demonstration.h"
#include "reward_server/model/rgb_image.h"

namespace tevir::clients {
namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// The views of one step, encoded once: the same bytes go into every worker's Observation.
using Step = std::vector<msg::Image>;

msg::Image Encode(const std::string& name, const RgbImage& image, const std::string& encoding) {
  msg::Image out;
  out.name = name;
  out.width = static_cast<uint32_t>(image.width);
  out.height = static_cast<uint32_t>(image.height);
  if (encoding == "raw") {
    out.encoding = msg::Encoding::kRgb8;
    out.data = image.pixels;
  } else if (encoding == "png") {
    out.encoding = msg::Encoding::kPng;
    out.data = EncodePng(image);
  } else {
    cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<uint8_t*>(image.pixels.data()));
    cv::Mat bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    out.encoding = msg::Encoding::kJpeg;
    TEVIR_DEMAND(cv::imencode(".jpg", bgr, out.data, {cv::IMWRITE_JPEG_QUALITY, 90}));
  }
  return out;
}

// One worker's outstanding observations and what came back, shared with the answer thread.
struct Worker {
  std::mutex mutex;
  std::condition_variable answered;
  std::map<std::pair<uint64_t, uint32_t>, Clock::time_point> outstanding;  // (episode, step)
  // The last answer, for the lockstep worker (one observation outstanding at a time).
  msg::Status last_status = msg::Status::kOk;
  Clock::time_point last_answer{};
  // Results, read once the run is over.
  std::vector<double> latencies_ms, first_ms;
  std::map<std::string, int64_t> errors;
  int64_t ok = 0, busy = 0, sent = 0, lost = 0, unmatched = 0, episodes = 0;
};

}  // namespace

json RunLoad(const dds::Participant& participant, const LoadOptions& o) {
  TEVIR_THROW_UNLESS(o.workers >= 1 && o.workers <= 1024, "--workers must be in [1, 1024]");
  TEVIR_THROW_UNLESS(o.seconds > 0, "--seconds must be > 0");
  TEVIR_THROW_UNLESS(o.episode_steps >= 2, "--steps must be >= 2");
  TEVIR_THROW_UNLESS(o.encoding == "raw" || o.encoding == "png" || o.encoding == "jpeg",
                     "--encoding must be raw, png or jpeg, not '", o.encoding, "'");
  TEVIR_THROW_UNLESS(std::isfinite(o.rate_hz) && o.rate_hz >= 0 && o.rate_hz <= 10000,
                     "--rate must be in [0, 10000] Hz (0: lockstep)");
  TEVIR_THROW_UNLESS(std::isfinite(o.think_ms) && o.think_ms >= 0 && o.think_ms <= 10000,
                     "--think-ms must be in [0, 10000]");
  TEVIR_THROW_UNLESS(o.think_ms == 0 || o.rate_hz == 0, "--think-ms is for lockstep workers");
  TEVIR_THROW_UNLESS(o.timeout_s > 0 && o.busy_retries >= 0, "bad --timeout or --busy-retries");
  TEVIR_THROW_UNLESS(!o.source_prefix.empty(), "--prefix must not be empty");

  // The episode every worker plays, its views encoded once.
  std::string task = o.task, text = o.text, scene;
  std::vector<std::string> names = SyntheticScene::views();
  std::vector<std::vector<RgbImage>> frames;
  if (o.demo_dir.empty()) {
    const SyntheticScene s(o.scene_seed);
    for (int t = 0; t < o.episode_steps; ++t) {
      frames.push_back(s.Render(s.ExpertState(t / (o.episode_steps - 1.0))));
    }
    scene = "synthetic:" + std::to_string(o.scene_seed);
  } else {
    Demonstration demo = LoadDemonstration(o.demo_dir, names);
    TEVIR_THROW_UNLESS(!demo.frames.empty(), "the demo ", o.demo_dir, " has no frames");
    const std::filesystem::path meta = std::filesystem::path(o.demo_dir) / "episode.json";
    if (std::filesystem::exists(meta)) {
      const json j = json::parse(std::ifstream(meta), nullptr, false);
      if (j.is_object() && j.contains("task") && j["task"].is_string()) task = j["task"];
    }
    if (!demo.text.empty()) text = demo.text;
    // Stretched over the episode: step t shows the recorded frame nearest its fraction.
    const double last = static_cast<double>(demo.frames.size() - 1);
    for (int t = 0; t < o.episode_steps; ++t) {
      const auto k = static_cast<size_t>(std::lround(last * t / (o.episode_steps - 1.0)));
      frames.push_back(demo.frames[k]);
    }
    scene = "demo:" + o.demo_dir;
  }
  std::vector<Step> steps;
  for (const std::vector<RgbImage>& views : frames) {
    Step step;
    for (size_t v = 0; v < views.size(); ++v)
      step.push_back(Encode(names[v], views[v], o.encoding));
    steps.push_back(std::move(step));
  }
  frames.clear();

  // Worker k writes as source PREFIX/k: with source partitions (DDS Security) in that source's
  // partition, through writers of its own; without them all share one pair.
  const auto source_of = [&o](int k) { return o.source_prefix + "/" + std::to_string(k); };
  std::vector<std::unique_ptr<dds::Writer<msg::Task>>> task_writers;
  std::vector<std::unique_ptr<dds::Writer<msg::Observation>>> obs_writers;
  for (int k = 0; k < (participant.source_partitions() ? o.workers : 1); ++k) {
    const std::vector<std::string> partitions = participant.PartitionsOf(source_of(k));
    task_writers.push_back(std::make_unique<dds::Writer<msg::Task>>(
        participant, dds::kTaskTopic, dds::QosProfile::kTask, partitions));
    obs_writers.push_back(std::make_unique<dds::Writer<msg::Observation>>(
        participant, dds::kObservationTopic, dds::QosProfile::kObservation, partitions));
  }
  const std::vector<std::string> ours = participant.PartitionsMatching(o.source_prefix + "/*");
  dds::Reader<msg::Reward> reward_reader(participant, dds::kRewardTopic, dds::QosProfile::kReward,
                                         ours);
  std::optional<dds::Reader<msg::Plan>> plan_reader;
  if (o.read_plans) plan_reader.emplace(participant, dds::kPlanTopic, dds::QosProfile::kPlan, ours);
  dds::Reader<msg::ServerStatus> status_reader(participant, dds::kServerStatusTopic,
                                               dds::QosProfile::kStatus);

  // A server's heartbeat first (a killed server's readers stay matched until their lease ends).
  std::vector<msg::ServerStatus> statuses;
  {
    const auto deadline =
        Clock::now() + std::chrono::milliseconds(static_cast<int64_t>(o.server_wait_s * 1000));
    while (statuses.empty() && Clock::now() < deadline) {
      status_reader.Take(&statuses, 16);
      if (statuses.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (statuses.empty()) {
      throw TimeoutError("no tevir-server heard on domain " +
                         std::to_string(participant.config().domain_id) + " within " +
                         std::to_string(o.server_wait_s) + " s");
    }
    if (!obs_writers[0]->WaitForReaders(1, std::chrono::seconds(10))) {
      throw TimeoutError("the server's heartbeat came but it reads no Observation");
    }
  }
  const msg::ServerStatus status_before = statuses.back();
  msg::ServerStatus status_after = status_before;
  double rss_max = status_before.rss_mb;
  const std::string server_id = status_before.server_id;

  std::vector<std::unique_ptr<Worker>> workers;
  for (int k = 0; k < o.workers; ++k) workers.push_back(std::make_unique<Worker>());
  std::atomic<bool> done{false};
  std::vector<double> plan_s;
  // Rewards, plans and heartbeats are taken by one thread; a Reward completes its worker's
  // outstanding step.
  std::thread taker([&] {
    dds::WaitSet ws(participant);
    ws.Attach(reward_reader.read_condition(), 1);
    std::vector<msg::Reward> rewards;
    std::vector<msg::Plan> plans;
    std::vector<msg::ServerStatus> st;
    const std::string prefix = o.source_prefix + "/";
    while (!done) {
      ws.Wait(std::chrono::milliseconds(50));
      rewards.clear();
      reward_reader.Take(&rewards, 256);
      const auto now = Clock::now();
      for (const msg::Reward& r : rewards) {
        if (r.source.rfind(prefix, 0) != 0) continue;
        int k = -1;
        try {
          k = std::stoi(r.source.substr(prefix.size()));
        } catch (const std::exception&) {
          continue;
        }
        if (k < 0 || k >= o.workers) continue;
        Worker& w = *workers[static_cast<size_t>(k)];
        std::lock_guard<std::mutex> lock(w.mutex);
        const auto it = w.outstanding.find({r.episode, r.step});
        if (it == w.outstanding.end()) {
          ++w.unmatched;
          continue;
        }
        const double ms = std::chrono::duration<double, std::milli>(now - it->second).count();
        w.outstanding.erase(it);
        w.last_status = r.status;
        w.last_answer = now;
        if (r.status == msg::Status::kOk) {
          ++w.ok;
          (r.step == 0 ? w.first_ms : w.latencies_ms).push_back(ms);
        } else if (r.status == msg::Status::kBusy) {
          ++w.busy;
        } else {
          ++w.errors[msg::StatusName(r.status)];
        }
        w.answered.notify_all();
      }
      plans.clear();
      if (plan_reader) plan_reader->Take(&plans, 64);
      for (const msg::Plan& p : plans) {
        if (p.source.rfind(prefix, 0) == 0) plan_s.push_back(p.generation_s);
      }
      st.clear();
      status_reader.Take(&st, 16);
      for (const msg::ServerStatus& s : st) {
        if (s.server_id != server_id) continue;
        status_after = s;
        rss_max = std::max(rss_max, s.rss_mb);
      }
    }
  });

  const double cpu_before = ProcessCpuSeconds();
  const auto start = Clock::now();
  const auto end =
      start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.seconds));
  const auto timeout =
      std::chrono::milliseconds(static_cast<int64_t>(std::llround(o.timeout_s * 1000)));
  // Episode keys never reused across runs against a long-lived server: microseconds now.
  const uint64_t first_episode = static_cast<uint64_t>(msg::NowNs() / 1000);
  std::atomic<int64_t> sent_total{0};

  auto play = [&](int k) {
    Worker& w = *workers[static_cast<size_t>(k)];
    const std::string source = source_of(k);
    dds::Writer<msg::Task>& task_writer = *task_writers[task_writers.size() > 1 ? k : 0];
    dds::Writer<msg::Observation>& obs_writer = *obs_writers[obs_writers.size() > 1 ? k : 0];
    auto write = [&](msg::Observation& obs) {
      const auto now = Clock::now();
      {
        std::lock_guard<std::mutex> lock(w.mutex);
        w.outstanding[{obs.episode, obs.step}] = now;
        ++w.sent;
      }
      obs.stamp_ns = msg::NowNs();
      obs_writer.Write(obs);
      ++sent_total;
    };
    const auto period = o.rate_hz > 0 ? std::chrono::duration_cast<Clock::duration>(
                                            std::chrono::duration<double>(1.0 / o.rate_hz))
                                      : Clock::duration::zero();
    const auto think = std::chrono::duration_cast<Clock::duration>(
        std::chrono::duration<double, std::milli>(o.think_ms));
    auto next_send = Clock::now();
    // Until the time is up, and at least one whole episode per worker.
    for (uint64_t e = 0; e == 0 || Clock::now() < end; ++e) {
      msg::Task t;
      t.source = source;
      t.episode = first_episode + e;
      t.task_name = task;
      t.text = text;
      t.overrides.seed = first_episode + e;
      t.stamp_ns = msg::NowNs();
      task_writer.Write(t);
      {
        std::lock_guard<std::mutex> lock(w.mutex);
        ++w.episodes;
      }
      bool cut = false;
      for (int s = 0; s < o.episode_steps && !cut && (e == 0 || Clock::now() < end); ++s) {
        msg::Observation obs;
        obs.source = source;
        obs.episode = t.episode;
        obs.step = static_cast<uint32_t>(s);
        obs.views = steps[static_cast<size_t>(s)];
        obs.last = s + 1 == o.episode_steps;
        if (o.rate_hz > 0) {
          // Open loop: on schedule (or at once when behind it), never waiting for answers.
          std::this_thread::sleep_until(next_send);
          next_send = std::max(next_send + period, Clock::now() - period);
          write(obs);
          continue;
        }
        // Lockstep: the answer before the next step; BUSY resent after a backoff.
        auto backoff = std::chrono::milliseconds(5);
        for (int attempt = 0;; ++attempt) {
          write(obs);
          std::unique_lock<std::mutex> lock(w.mutex);
          const std::pair<uint64_t, uint32_t> key{obs.episode, obs.step};
          if (!w.answered.wait_for(lock, timeout, [&] { return w.outstanding.count(key) == 0; })) {
            w.outstanding.erase(key);
            ++w.lost;  // no answer in time: the server may be gone; this episode ends here
            cut = true;
            break;
          }
          if (w.last_status != msg::Status::kBusy || attempt >= o.busy_retries) break;
          lock.unlock();
          std::this_thread::sleep_for(backoff);
          backoff = std::min(backoff * 2, std::chrono::milliseconds(200));
        }
        if (think > Clock::duration::zero() && !obs.last && !cut)
          std::this_thread::sleep_for(think);
      }
      task_writer.Dispose(t);
    }
  };

  std::vector<std::thread> threads;
  for (int k = 0; k < o.workers; ++k) threads.emplace_back(play, k);
  std::atomic<bool> playing{true};
  std::thread progress([&] {
    if (!o.progress) return;
    auto next = start + std::chrono::seconds(5);
    while (playing) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      if (Clock::now() < next) continue;
      next += std::chrono::seconds(5);
      int64_t ok = 0, busy = 0;
      for (const auto& w : workers) {
        std::lock_guard<std::mutex> lock(w->mutex);
        ok += w->ok, busy += w->busy;
      }
      const double t = Since(start);
      std::fprintf(stderr,
                   "tevir-load: %.0f of %.0f s, %lld sent, %lld rewarded (%.0f/s), %lld busy\n", t,
                   o.seconds, static_cast<long long>(sent_total.load()), static_cast<long long>(ok),
                   ok / t, static_cast<long long>(busy));
    }
  });
  for (std::thread& t : threads) t.join();
  const double send_elapsed = Since(start);
  playing = false;
  progress.join();

  // Open loop: what is still outstanding gets until the timeout.
  const auto drain_deadline = Clock::now() + timeout;
  for (const auto& w : workers) {
    std::unique_lock<std::mutex> lock(w->mutex);
    w->answered.wait_until(lock, drain_deadline, [&w] { return w->outstanding.empty(); });
    w->lost += static_cast<int64_t>(w->outstanding.size());
    w->outstanding.clear();
  }
  // Rates are over the time until the last answer (open loop: answers may trail the sends).
  double elapsed = send_elapsed;
  for (const auto& w : workers) {
    std::lock_guard<std::mutex> lock(w->mutex);
    if (w->last_answer > start) {
      elapsed = std::max(elapsed, std::chrono::duration<double>(w->last_answer - start).count());
    }
  }
  const double load_cpu = ProcessCpuSeconds() - cpu_before;
  // A heartbeat after the last step, for the server's CPU over the run (1 s period).
  const double uptime_at_end = status_after.uptime_s;
  for (int i = 0; i < 30 && status_after.uptime_s <= uptime_at_end; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  done = true;
  taker.join();

  std::vector<double> latencies, first;
  json errors = json::object();
  int64_t ok = 0, busy = 0, sent = 0, lost = 0, unmatched = 0, episodes = 0;
  for (const auto& w : workers) {
    latencies.insert(latencies.end(), w->latencies_ms.begin(), w->latencies_ms.end());
    first.insert(first.end(), w->first_ms.begin(), w->first_ms.end());
    for (const auto& [name, n] : w->errors) errors[name] = errors.value(name, int64_t{0}) + n;
    ok += w->ok, busy += w->busy, sent += w->sent, lost += w->lost, unmatched += w->unmatched;
    episodes += w->episodes;
  }
  double plan_mean = 0;
  for (double s : plan_s) plan_mean += s;
  plan_mean = plan_s.empty() ? 0.0 : 1e3 * plan_mean / static_cast<double>(plan_s.size());
  const double server_span = status_after.uptime_s - status_before.uptime_s;
  return {
      {"workers", o.workers},
      {"mode", o.rate_hz > 0 ? "open-loop" : "lockstep"},
      {"rate_hz", o.rate_hz},
      {"think_ms", o.think_ms},
      {"encoding", o.encoding},
      {"scene", scene},
      {"task", task},
      {"episode_steps", o.episode_steps},
      {"seconds", elapsed},
      {"send_seconds", send_elapsed},
      {"sent", sent},
      {"steps", ok},
      {"steps_per_s", static_cast<double>(ok) / elapsed},
      {"p50_ms", Percentile(latencies, 50)},
      {"p99_ms", Percentile(latencies, 99)},
      {"p999_ms", Percentile(latencies, 99.9)},
      {"max_ms", latencies.empty() ? 0.0 : *std::max_element(latencies.begin(), latencies.end())},
      {"first_step_p50_ms", Percentile(first, 50)},
      {"first_step_p99_ms", Percentile(first, 99)},
      {"episodes", episodes},
      {"read_plans", o.read_plans},
      {"plans", plan_s.size()},
      {"plan_ms", plan_mean},
      {"busy", busy},
      {"errors", errors},
      {"lost", lost},
      {"unmatched", unmatched},
      {"server",
       {{"server_id", server_id},
        {"model_id", status_before.model_id},
        {"workers", status_before.workers},
        {"cpu_cores",
         server_span > 0 ? (status_after.cpu_s - status_before.cpu_s) / server_span : 0.0},
        {"rss_mb", status_after.rss_mb},
        {"rss_mb_max", rss_max}}},
      {"load_cpu_cores", load_cpu / elapsed}};
}

std::string LoadSummary(const json& f) {
  char line[512];
  int64_t errors = 0;
  for (const auto& [name, n] : f["errors"].items()) errors += n.get<int64_t>();
  std::snprintf(line, sizeof line,
                "%d workers (%s, %s, %d-step episodes): %.0f rewarded steps/s; step p50 %.2f ms, "
                "p99 %.2f ms, p99.9 %.2f ms; first step p50 %.0f ms; %lld busy, %lld errors, "
                "%lld lost; server %.2f cores, %.0f MB",
                f["workers"].get<int>(), f["mode"].get<std::string>().c_str(),
                f["encoding"].get<std::string>().c_str(), f["episode_steps"].get<int>(),
                f["steps_per_s"].get<double>(), f["p50_ms"].get<double>(),
                f["p99_ms"].get<double>(), f["p999_ms"].get<double>(),
                f["first_step_p50_ms"].get<double>(),
                static_cast<long long>(f["busy"].get<int64_t>()), static_cast<long long>(errors),
                static_cast<long long>(f["lost"].get<int64_t>()),
                f["server"]["cpu_cores"].get<double>(), f["server"]["rss_mb_max"].get<double>());
  return line;
}

}  // namespace tevir::clients
