// Example: score your own camera frames with RewardClient.
//
//   score_frames [--domain D] [--tag T] [--steps N]
//
// Starts one episode ("Open a drawer."), sends N observations of the drawn synthetic scene
// (stand-ins for your camera images) and prints each reward as its future completes. An error
// the server answers (a bad image, a plan that failed) arrives as a tevir::clients::StatusError,
// no answer at all as a TimeoutError. Run it against `tevir-server serve` on the same domain
// and tag, e.g. with reward_server/config/demo.yaml.

#include <chrono>
#include <cstdio>
#include <future>
#include <vector>

#include <CLI/CLI.hpp>

#include "clients/observation.h"
#include "clients/reward_client.h"
#include "clients/synthetic_scene.h"

int main(int argc, char** argv) {
  CLI::App app{"score frames with tevir-server through RewardClient"};
  tevir::dds::DdsConfig dds;
  int steps = 20;
  app.add_option("--domain", dds.domain_id, "DDS domain id");
  app.add_option("--tag", dds.tag, "DDS discovery tag");
  app.add_option("--steps", steps, "observations to send")->check(CLI::Range(2, 1000));
  CLI11_PARSE(app, argc, argv);
  using std::chrono::milliseconds;
  try {
    const tevir::dds::Participant participant(dds);
    tevir::clients::RewardClient client(participant, "example-cell");
    const tevir::msg::ServerStatus server = client.WaitForServer(milliseconds(10000));
    std::printf("server %s, model %s\n", server.server_id.c_str(), server.model_id.c_str());

    const uint64_t episode = client.StartEpisode({"drawer-open", "Open a drawer.", {}});
    const tevir::SyntheticScene scene(/*seed=*/7);
    // Send everything first, then collect: the server answers in order, and the first
    // observations wait while the episode's plan is made.
    std::vector<std::future<tevir::msg::Reward>> rewards;
    for (int t = 0; t < steps; ++t) {
      const double progress = static_cast<double>(t) / (steps - 1);
      tevir::msg::Observation obs = tevir::MakeObservation(
          client.source(), episode, static_cast<uint32_t>(t), tevir::SyntheticScene::views(),
          scene.Render(scene.ExpertState(progress)));
      obs.last = t == steps - 1;
      rewards.push_back(client.Send(obs, milliseconds(10000)));
    }
    double sum = 0.0;
    for (int t = 0; t < steps; ++t) {
      try {
        const tevir::msg::Reward r = rewards[static_cast<size_t>(t)].get();
        sum += r.total;
        std::printf("step %3d  r %.4f  (dist %.4f, prog %.4f)  M %u\n", t, r.total, r.dist, r.prog,
                    r.m);
      } catch (const tevir::clients::StatusError& e) {
        std::printf("step %3d  error %s\n", t, e.what());
      }
    }
    std::printf("return %.4f\n", sum);
    client.EndEpisode(episode);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "score_frames: %s\n", e.what());
    return 1;
  }
}
