// tevir-cell: a robot cell's ROS 2 camera topics in, rewards out (docs/robot-cell.md).
//
//   tevir-cell run --config CELL.yaml [--log-level L]
//   tevir-cell check --config CELL.yaml
//   tevir-cell bench [--server-config C] [--cameras 3] [--rate 30] [--width 640 --height 480]
//                    [--seconds 20] [--min-gap S] [--in-phase] [--json FILE]
//
// Exit status: 0 done, 1 error, 2 bad config or usage.

#include <atomic>
#include <cstdio>
#include <fstream>
#include <iostream>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "base/check.h"
#include "clients/cell/cell.h"
#include "clients/cell/cell_bench.h"
#include "clients/cell/cell_config.h"
#include "idl/stop_signals.h"

namespace {

using namespace tevir;

void PrintConfig(const cell::CellConfig& c) {
  std::printf("source %s, task '%s', %s\n", c.source.c_str(), c.task.c_str(),
              c.text.empty() ? ("instruction from " + c.instruction_topic).c_str()
                             : ("text \"" + c.text + "\"").c_str());
  for (const cell::CameraConfig& cam : c.cameras) {
    std::printf(
        "  view %-8s <- %s (%s%s)\n", cam.view.c_str(), cam.topic.c_str(),
        cam.compressed ? "sensor_msgs/CompressedImage" : "sensor_msgs/Image",
        cam.min_gap_s > 0 ? (", min gap " + std::to_string(cam.min_gap_s) + " s").c_str() : "");
  }
  std::printf("  sync: queue %d, max interval %.3f s, age penalty %.2f\n", c.sync.queue_size,
              c.sync.max_interval_ns / 1e9, c.sync.age_penalty);
  std::printf("  image: %dx%d, %s, %s\n", c.width, c.height, cell::ToString(c.resize),
              cell::ToString(c.interpolation));
  std::printf("  rewards: %s (tevir_msgs/Reward), %s (std_msgs/Float32); status %s\n",
              c.reward_topic.c_str(), c.reward_total_topic.c_str(), c.status_topic.c_str());
  std::printf("  ROS domain %u on %s; tevir domain %u on %s\n", c.ros_dds.domain_id,
              c.ros_dds.interface.c_str(), c.tevir_dds.domain_id, c.tevir_dds.interface.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tevir-cell: ROS 2 camera topics in, TeViR rewards out"};
  app.require_subcommand(1);
  std::string config_path, log_level = "info";

  CLI::App* run = app.add_subcommand("run", "serve a cell");
  run->add_option("--config,-c", config_path, "cell config (YAML)")->required();
  run->add_option("--log-level", log_level, "trace, debug, info, warn, error");

  CLI::App* check = app.add_subcommand("check", "parse a cell config and print it");
  check->add_option("--config,-c", config_path, "cell config (YAML)")->required();

  cell::BenchOptions bench;
  CLI::App* b = app.add_subcommand(
      "bench", "latency of a cell fed by synthetic cameras, with a server of its own");
  b->add_option("--server-config", bench.server_config, "tevir-server config");
  b->add_option("--cameras", bench.cameras, "cameras (views left, top, close)");
  b->add_option("--rate", bench.rate_hz, "frames per second per camera");
  b->add_option("--width", bench.width, "frame width");
  b->add_option("--height", bench.height, "frame height");
  b->add_option("--encoding", bench.encoding, "jpeg, png, bgr8 or rgb8");
  b->add_option("--seconds", bench.seconds, "how long to publish");
  b->add_option("--min-gap", bench.min_gap_s, "cameras' min_gap_s in the cell config");
  b->add_option("--domain", bench.domain, "DDS domain");
  b->add_flag("!--in-phase", bench.unsynchronised, "cameras' frames at the same instants");
  b->add_option("--json", bench.json_out, "write the figures here too");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }

  try {
    if (*check) {
      PrintConfig(cell::LoadCellConfig(config_path));
      return 0;
    }
    if (*b) return cell::RunBench(bench);
    spdlog::set_level(spdlog::level::from_str(log_level));
    cell::CellConfig config;
    try {
      config = cell::LoadCellConfig(config_path);
    } catch (const InvalidArgument& e) {
      std::fprintf(stderr, "tevir-cell: %s\n", e.what());
      return 2;
    }
    std::atomic<bool> stop{false};
    const StopSignals signals([&] { stop = true; });
    cell::Cell c(std::move(config));
    c.Run(stop);
    std::cout << c.Status().dump(2) << "\n";
    return 0;
  } catch (const InvalidArgument& e) {
    std::fprintf(stderr, "tevir-cell: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tevir-cell: %s\n", e.what());
    return 1;
  }
}
