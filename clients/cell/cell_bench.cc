#include "clients/cell/cell_bench.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <thread>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "base/check.h"
#include "base/stats.h"
#include "clients/cell/camera_player.h"
#include "clients/cell/cell.h"
#include "clients/child_peer.h"
#include "clients/synthetic_scene.h"
#include "idl/ros2/ros2_topic.h"

namespace tevir::cell {
namespace {

using nlohmann::json;

}  // namespace

int RunBench(const BenchOptions& o) {
  TEVIR_THROW_UNLESS(o.cameras >= 1 && o.cameras <= 3, "--cameras must be 1..3");
  TEVIR_THROW_UNLESS(o.rate_hz > 0 && o.seconds > o.warmup_s, "--rate > 0, --seconds > warm-up");
  spdlog::set_level(spdlog::level::warn);
  const std::string tag = "tevir-cell-bench-" + std::to_string(::getpid());
  dds::DdsConfig d;
  d.domain_id = static_cast<uint32_t>(o.domain);
  d.tag = tag;

  const std::string server_config =
      o.server_config.empty() ? std::string(TEVIR_DEFAULT_SERVER_CONFIG) : o.server_config;
  const std::string log = "/tmp/" + tag + "-server.log";
  clients::ChildPeer server(
      {clients::ExecutableDir() + "/tevir-server", "serve", "--config", server_config, "--domain",
       std::to_string(d.domain_id), "--tag", tag, "--log-level", "warn"},
      log);

  const std::vector<std::string> views = SyntheticScene::views();
  CellConfig c;
  c.source = tag;
  c.task = "drawer-open";
  c.text = "Open a drawer.";
  c.ros_dds = d;
  c.tevir_dds = d;
  c.server_wait_s = 120;
  c.status_period_s = 0.5;
  const bool compressed = o.encoding == "jpeg" || o.encoding == "png";
  std::vector<PlayedCamera> played;
  for (int i = 0; i < o.cameras; ++i) {
    CameraConfig cam;
    cam.view = views[static_cast<size_t>(i)];
    cam.topic = "/bench/" + cam.view + "/image_raw" + (compressed ? "/compressed" : "");
    cam.compressed = compressed;
    cam.min_gap_s = o.min_gap_s;
    c.cameras.push_back(cam);
    c.sync.min_gap_ns.push_back(static_cast<int64_t>(o.min_gap_s * 1e9));
    PlayedCamera p;
    p.topic = cam.topic;
    p.view = i;
    p.rate_hz = o.rate_hz;
    p.width = o.width;
    p.height = o.height;
    p.encoding = o.encoding;
    p.phase_s = o.unsynchronised ? i / (o.rate_hz * o.cameras) : 0.0;
    played.push_back(p);
  }
  // An episode of the synthetic scene, one step per frame period, played in a loop.
  const SyntheticScene scene(7);
  std::vector<std::vector<RgbImage>> steps;
  const int n = 60;
  for (int s = 0; s < n; ++s) {
    std::vector<RgbImage> v = scene.Render(scene.ExpertState(s / (n - 1.0)));
    v.resize(static_cast<size_t>(o.cameras));
    steps.push_back(std::move(v));
  }

  Cell cell(c);
  std::atomic<bool> stop{false};
  std::thread cell_thread([&] {
    try {
      cell.Run(stop);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "tevir-cell bench: the cell stopped: %s\n", e.what());
      stop = true;
    }
  });
  dds::Participant participant(d);
  ros2::Subscription<ros2::TevirReward> rewards(participant, c.reward_topic, ros2::Qos::kDefault);
  std::fprintf(stderr, "tevir-cell bench: encoding %d frames per camera...\n", n);
  CameraPlayer player(participant, played, steps, o.rate_hz);
  if (!player.WaitForSubscribers(1, std::chrono::seconds(120)) ||
      !rewards.WaitForPublishers(1, std::chrono::seconds(120))) {
    stop = true;
    cell_thread.join();
    std::fprintf(stderr, "tevir-cell bench: the cell's topics did not match\n");
    return 1;
  }
  // Wait for the server (the cell waits too) before the clock starts.
  std::fprintf(stderr, "tevir-cell bench: waiting for the server (log %s)\n", log.c_str());
  int64_t warm_t0 = 0;
  while (!stop && cell.Status()["sets"].get<int64_t>() == 0) {
    // A few frames at a time until the cell has a server and forms a set.
    player.Play(warm_t0, 0.2, &stop);
    warm_t0 += 250'000'000;
    if (!server.Running()) {
      stop = true;
      cell_thread.join();
      std::fprintf(stderr, "tevir-cell bench: tevir-server exited:\n%s\n",
                   server.LogTail().c_str());
      return 1;
    }
  }
  std::fprintf(stderr, "tevir-cell bench: playing %d cameras x %.0f Hz x %dx%d %s for %.0f s\n",
               o.cameras, o.rate_hz, o.width, o.height, o.encoding.c_str(), o.seconds);
  const json before = cell.Status();
  const int64_t t0 = 1'000'000'000'000;  // stamps of this run start here (after the warm-up's)
  std::vector<ros2::TevirReward> got;
  std::vector<int64_t> got_ns;
  std::atomic<bool> playing{true};
  std::thread reader([&] {
    std::vector<ros2::TevirReward> batch;
    while (playing) {
      batch.clear();
      rewards.Take(&batch);
      const int64_t now = msg::SteadyNs();
      for (auto& r : batch) got.push_back(std::move(r)), got_ns.push_back(now);
      if (batch.empty()) std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
  });
  const std::vector<PlayedFrame> frames = player.Play(t0, o.seconds, &stop);
  std::this_thread::sleep_for(std::chrono::seconds(2));  // the last rewards
  playing = false;
  reader.join();
  const json after = cell.Status();
  stop = true;
  cell_thread.join();

  // Latency: the reward's arrival minus the write of the last frame bearing its set's stamp.
  std::map<int64_t, int64_t> last_write;  // stamp -> latest write time
  for (const PlayedFrame& f : frames) {
    last_write[f.stamp_ns] = std::max(last_write[f.stamp_ns], f.steady_ns);
  }
  std::vector<double> e2e;
  int64_t ok = 0, errors = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    const int64_t stamp = got[i].header.stamp.ToNs();
    if (stamp < t0 + static_cast<int64_t>(o.warmup_s * 1e9)) continue;
    if (got[i].status != 0) {
      ++errors;
      continue;
    }
    ++ok;
    const auto it = last_write.find(stamp);
    if (it != last_write.end()) e2e.push_back((got_ns[i] - it->second) / 1e6);
  }
  int64_t received = 0, dropped = 0, used = 0, bad = 0;
  json per_camera = json::array();
  for (size_t i = 0; i < after["cameras"].size(); ++i) {
    const json& a = after["cameras"][i];
    const json& b = before["cameras"][i];
    const int64_t r = a["received"].get<int64_t>() - b["received"].get<int64_t>();
    const int64_t dr = a["dropped_by_sync"].get<int64_t>() - b["dropped_by_sync"].get<int64_t>();
    const int64_t u = a["used"].get<int64_t>() - b["used"].get<int64_t>();
    received += r, dropped += dr, used += u;
    bad += a["undecodable"].get<int64_t>() + a["bad_layout"].get<int64_t>() +
           a["bad_encoding"].get<int64_t>();
    per_camera.push_back({{"view", a["view"]}, {"received", r}, {"used", u}, {"dropped", dr}});
  }
  const int64_t published = static_cast<int64_t>(frames.size());
  json out = {{"cameras", o.cameras},
              {"rate_hz", o.rate_hz},
              {"width", o.width},
              {"height", o.height},
              {"encoding", o.encoding},
              {"seconds", o.seconds},
              {"min_gap_s", o.min_gap_s},
              {"unsynchronised", o.unsynchronised},
              {"frames_published", published},
              {"frames_received", received},
              {"frames_lost_in_transport", published - received},
              {"frames_used", used},
              {"frames_dropped_by_sync", dropped},
              {"bad_frames", bad},
              {"sets", after["sets"].get<int64_t>() - before["sets"].get<int64_t>()},
              {"rewards_ok_after_warmup", ok},
              {"reward_errors_after_warmup", errors},
              {"latency_ms",
               {{"p50", Percentile(e2e, 50)},
                {"p99", Percentile(e2e, 99)},
                {"max", Percentile(e2e, 100)},
                {"n", e2e.size()}}},
              {"cell_latency_ms", after["latency_ms"]},
              {"per_camera", per_camera}};
  std::printf(
      "cell bench: %d cameras x %.0f Hz x %dx%d %s, %.0f s, %s (min_gap %.3f s)\n"
      "  frames: %lld published, %lld received, %lld in sets, %lld dropped by sync (%.1f%%), "
      "%lld bad\n"
      "  sets %lld, rewards OK %lld, errors %lld (after %.0f s warm-up)\n"
      "  latency, last frame written -> reward received: p50 %.1f ms, p99 %.1f ms, max %.1f ms "
      "(n %zu)\n"
      "  in the cell, last frame taken -> reward published: p50 %.1f ms, p99 %.1f ms (every set "
      "since the episode began, the wait for its plan included)\n",
      o.cameras, o.rate_hz, o.width, o.height, o.encoding.c_str(), o.seconds,
      o.unsynchronised ? "cameras out of phase" : "cameras in phase", o.min_gap_s,
      static_cast<long long>(published), static_cast<long long>(received),
      static_cast<long long>(used), static_cast<long long>(dropped),
      received > 0 ? 100.0 * dropped / received : 0.0, static_cast<long long>(bad),
      static_cast<long long>(out["sets"].get<int64_t>()), static_cast<long long>(ok),
      static_cast<long long>(errors), o.warmup_s, Percentile(e2e, 50), Percentile(e2e, 99),
      Percentile(e2e, 100), e2e.size(), after["latency_ms"]["p50"].get<double>(),
      after["latency_ms"]["p99"].get<double>());
  if (!o.json_out.empty()) std::ofstream(o.json_out) << out.dump(2) << "\n";
  return 0;
}

}  // namespace tevir::cell
