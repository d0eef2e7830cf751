#include "sim_bridge/bench.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "idl/dds.h"
#include "sim_bridge/renderer.h"
#include "sim_bridge/sim_env.h"

namespace tevir::sim {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

}  // namespace

BenchResult RunBench(const std::string& task, int image_size, double seconds, uint32_t domain) {
  BenchResult r;
  r.task = task;
  r.image_size = image_size;
  r.seconds = seconds;
  SimEnv env(task);
  Renderer renderer(env.model(), image_size, image_size, {"left", "top", "close"});
  r.gl_renderer = renderer.egl().renderer();
  uint64_t seed = 0;
  env.Reset(seed);

  // One observation: expert step, then the three views.
  auto step = [&] {
    if (env.done()) env.Reset(++seed);
    env.Step(env.ExpertAction());
    return renderer.Render(env.model(), env.data());
  };

  // Without DDS.
  int64_t n = 0;
  Clock::time_point t0 = Clock::now();
  while (SecondsSince(t0) < seconds) {
    step();
    ++n;
  }
  r.obs_per_s = static_cast<double>(n) / SecondsSince(t0);

  // With DDS: publish every observation; a reader in the same process takes them.
  dds::DdsConfig config = dds::TestConfig(domain);
  config.tag = "tevir-bench-" + std::to_string(::getpid());
  dds::Participant participant(config);
  dds::Writer<msg::Observation> writer(participant, dds::kObservationTopic,
                                       dds::QosProfile::kObservation);
  dds::Participant reader_participant(config);
  dds::Reader<msg::Observation> reader(reader_participant, dds::kObservationTopic,
                                       dds::QosProfile::kObservation);
  writer.WaitForReaders(1, std::chrono::seconds(5));
  std::atomic<bool> done{false};
  std::atomic<int64_t> received{0};
  std::thread taker([&] {
    try {
      std::vector<msg::Observation> got;
      for (;;) {
        got.clear();
        const size_t k = reader.Take(&got, 256);
        received += static_cast<int64_t>(k);
        if (k == 0) {
          if (done) break;
          std::this_thread::sleep_for(std::chrono::microseconds(200));
        }
      }
    } catch (const std::exception&) {
      // The count so far stands; the main thread reports received < published.
    }
  });
  // Whatever the loop below throws, the taker is stopped and joined first.
  struct StopTaker {
    std::atomic<bool>& done;
    std::thread& thread;
    ~StopTaker() {
      done = true;
      if (thread.joinable()) thread.join();
    }
  } stop_taker{done, taker};
  static const char* kViews[] = {"left", "top", "close"};
  n = 0;
  t0 = Clock::now();
  while (SecondsSince(t0) < seconds) {
    const std::vector<RgbImage> images = step();
    msg::Observation o;
    o.source = "bench";
    o.episode = seed;
    o.step = static_cast<uint32_t>(env.step());
    for (size_t v = 0; v < images.size(); ++v) {
      o.views.push_back(msg::Image{kViews[v], static_cast<uint32_t>(image_size),
                                   static_cast<uint32_t>(image_size), msg::Encoding::kRgb8,
                                   images[v].pixels});
    }
    o.has_sparse = true;
    o.sparse_reward = env.success() ? 1.0 : 0.0;
    o.state = env.State();
    o.stamp_ns = msg::NowNs();
    writer.Write(o);
    ++n;
  }
  r.obs_per_s_dds = static_cast<double>(n) / SecondsSince(t0);
  // Let the reader catch up (bounded), then stop it.
  const auto deadline = Clock::now() + std::chrono::seconds(5);
  while (received < n && Clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  done = true;
  taker.join();
  r.dds_received = received;
  return r;
}

}  // namespace tevir::sim
