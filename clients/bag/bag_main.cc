// tevir-bag: record and replay tevir topics (docs/bags.md).
//
//   tevir-bag record --out FILE [--topics T,...] [--domain D] [--tag T] [--duration S]
//   tevir-bag play FILE [--rate X] [--start-offset S] [--loop] [--topics T,...] [--domain D]
//   tevir-bag info FILE|ROSBAG2 [--json]     (ROSBAG2: a rosbag2 folder, .db3 or .mcap)
//   tevir-bag export FILE --episode SOURCE/EPISODE --out DIR
//   tevir-bag relabel FILE --out DIR (--config C | --connect) [--parallel N] [--window W]
//   tevir-bag relabel --cell CELL.yaml [--task T] [--text "..."] ROSBAG2 --out DIR
//                     (--config C | --connect) [--bag sqlite3|mcap]
//   tevir-bag publish-load --rate HZ --seconds S [--domain D]   synthetic observations (benchmark)

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <thread>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "base/check.h"
#include "clients/bag/bag_file.h"
#include "clients/bag/cell_relabeler.h"
#include "clients/bag/closed_loop.h"
#include "clients/bag/exporter.h"
#include "clients/bag/player.h"
#include "clients/bag/recorder.h"
#include "clients/bag/relabeler.h"
#include "clients/bag/rosbag2/rosbag2_info.h"
#include "clients/observation.h"
#include "clients/synthetic_scene.h"
#include "idl/dds.h"
#include "idl/stop_signals.h"
#include "reward_server/core/string_list.h"

namespace {

using namespace tevir;

// Runs `body` while SIGINT/SIGTERM call `stop`.
template <typename Body, typename Stop>
auto WithSignals(Body body, Stop stop) {
  const StopSignals signals(stop);
  return body();
}

std::string Seconds(int64_t ns) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3f s", static_cast<double>(ns) * 1e-9);
  return buf;
}

int Info(const std::string& file, bool json) {
  // A rosbag2 bag (a folder, an .mcap, a .db3 that is not tevir's) gets the ROS 2 view.
  if (bag::rosbag2::IsRosbag2Path(file)) {
    bag::rosbag2::PrintRosbag2Info(file, json, std::cout);
    return 0;
  }
  const bag::BagReader reader(file);
  const bag::BagSummary s = reader.Summary();
  if (json) {
    nlohmann::json topics = nlohmann::json::array();
    for (const auto& t : s.topics) {
      topics.push_back({{"name", t.topic.name},
                        {"type", t.topic.type},
                        {"serialization_format", t.topic.serialization_format},
                        {"offered_qos", nlohmann::json::parse(t.topic.offered_qos)},
                        {"count", t.count},
                        {"bytes", t.bytes}});
    }
    nlohmann::json out = {{"file", file},
                          {"messages", s.messages},
                          {"start_ns", s.start_ns},
                          {"end_ns", s.end_ns},
                          {"duration_s", static_cast<double>(s.end_ns - s.start_ns) * 1e-9},
                          {"file_bytes", s.file_bytes},
                          {"topics", topics},
                          {"episodes", s.episodes}};
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  std::printf("file:      %s (%.1f MB)\n", file.c_str(), static_cast<double>(s.file_bytes) / 1e6);
  std::printf("messages:  %lld\n", static_cast<long long>(s.messages));
  std::printf("duration:  %s\n", Seconds(s.end_ns - s.start_ns).c_str());
  std::printf("%-24s %-26s %9s %12s  qos\n", "topic", "type", "count", "bytes");
  for (const auto& t : s.topics) {
    std::printf("%-24s %-26s %9lld %12lld  %s\n", t.topic.name.c_str(), t.topic.type.c_str(),
                static_cast<long long>(t.count), static_cast<long long>(t.bytes),
                t.topic.offered_qos.c_str());
  }
  std::printf("episodes:  %zu\n", s.episodes.size());
  for (const auto& [key, n] : s.episodes) {
    std::printf("  %-30s %lld messages\n", key.c_str(), static_cast<long long>(n));
  }
  return 0;
}

// The progress line of relabel: rewritten in place on a terminal, every 10 s otherwise.
void RelabelProgress(const bag::RelabelSummary& s) {
  static int calls = 0;
  const bool tty = isatty(2) != 0;
  if (!tty && ++calls % 20 != 1) return;
  const double rate = s.observations_per_s;
  const double left = rate > 0 ? static_cast<double>(s.observations - s.answered) / rate : 0.0;
  std::fprintf(stderr,
               "%srelabel: %lld/%lld observations (%.0f%%), %lld/%lld episodes, %.0f obs/s, ETA "
               "%.0f s; BUSY retried %lld, restarts %lld%s",
               tty ? "\r" : "", static_cast<long long>(s.answered),
               static_cast<long long>(s.observations),
               s.observations > 0
                   ? 100.0 * static_cast<double>(s.answered) / static_cast<double>(s.observations)
                   : 100.0,
               static_cast<long long>(s.episodes_done), static_cast<long long>(s.episodes), rate,
               left, static_cast<long long>(s.busy_retries), static_cast<long long>(s.restarts),
               tty ? "   " : "\n");
}

int RunRelabel(const bag::RelabelOptions& options) {
  std::atomic<bool> stop{false};
  const StopSignals signals([&] { stop = true; });
  bag::RelabelSummary s;
  try {
    s = bag::Relabel(options, RelabelProgress, &stop);
  } catch (const bag::StoppedError&) {
    std::fprintf(stderr, "\ntevir-bag relabel: interrupted while waiting for a server\n");
    return 2;
  }
  std::fprintf(stderr, "\n");
  std::string statuses;
  for (const auto& [name, n] : s.new_status)
    statuses += (statuses.empty() ? "" : ", ") + name + " " + std::to_string(n);
  std::printf(
      "relabelled %lld of %lld episodes, %lld of %lld observations, in %.1f s (%.0f "
      "observations/s, %d episodes at once)\n",
      static_cast<long long>(s.episodes_done), static_cast<long long>(s.episodes),
      static_cast<long long>(s.answered), static_cast<long long>(s.observations), s.seconds,
      s.observations_per_s, s.parallel);
  std::printf("final answers: %s; BUSY retried %lld; episodes started again %lld\n",
              statuses.empty() ? "none" : statuses.c_str(), static_cast<long long>(s.busy_retries),
              static_cast<long long>(s.restarts));
  std::printf("wrote %s and %s/report.md, report.json, rewards.csv, curves.png\n", s.bag.c_str(),
              options.out.c_str());
  if (s.interrupted) {
    std::fprintf(stderr, "tevir-bag relabel: interrupted; the episodes done are written\n");
    return 2;
  }
  return 0;
}

// relabel --cell: a rosbag2 recording of a robot cell.
int RunCellRelabel(const bag::CellRelabelOptions& options) {
  std::atomic<bool> stop{false};
  const StopSignals signals([&] { stop = true; });
  bag::CellRelabelSummary s;
  const bool tty = isatty(2) != 0;
  try {
    s = bag::RelabelCell(
        options,
        [tty](int64_t done, int64_t total) {
          static int calls = 0;
          if (!tty && ++calls % 20 != 1) return;
          std::fprintf(stderr, "%srelabel --cell: %lld/%lld sets%s", tty ? "\r" : "",
                       static_cast<long long>(done), static_cast<long long>(total),
                       tty ? "   " : "\n");
        },
        &stop);
  } catch (const bag::StoppedError&) {
    std::fprintf(stderr, "\ntevir-bag relabel: interrupted while waiting for a server\n");
    return 2;
  }
  std::fprintf(stderr, "\n");
  std::string statuses;
  for (const auto& [name, n] : s.status)
    statuses += (statuses.empty() ? "" : ", ") + name + " " + std::to_string(n);
  std::printf(
      "relabelled %lld camera frames into %lld synchronised sets, %lld episodes, in %.1f s "
      "(%.0f sets/s); answers: %s\n",
      static_cast<long long>(s.frames), static_cast<long long>(s.sets),
      static_cast<long long>(s.episodes), s.seconds, s.observations_per_s,
      statuses.empty() ? "none" : statuses.c_str());
  for (size_t i = 0; i < s.cameras.size(); ++i) {
    std::printf("  camera %zu: %lld received, %lld in sets, %lld dropped by sync, %lld bad\n", i,
                static_cast<long long>(s.cameras[i]["received"]),
                static_cast<long long>(s.cameras[i]["used"]),
                static_cast<long long>(s.cameras[i]["dropped_by_sync"]),
                static_cast<long long>(s.cameras[i]["bad_encoding"] + s.cameras[i]["bad_layout"] +
                                       s.cameras[i]["undecodable"] + s.cameras[i]["out_of_order"]));
  }
  std::printf("wrote %s/rewards.csv, rewards.json%s%s\n", options.out.c_str(),
              s.bag.empty() ? "" : " and the rosbag2 folder ", s.bag.c_str());
  if (s.interrupted) {
    std::fprintf(stderr, "tevir-bag relabel: interrupted; what was scored is written\n");
    return 2;
  }
  return 0;
}

// Publishes synthetic three-view 64x64 observations at a fixed rate (for the load benchmark).
int PublishLoad(const dds::DdsConfig& config, double rate_hz, double seconds) {
  dds::Participant participant(config);
  dds::Writer<msg::Observation> writer(participant, dds::kObservationTopic,
                                       dds::QosProfile::kObservation,
                                       participant.PartitionsOf("load"));
  if (!writer.WaitForReaders(1, std::chrono::seconds(10))) {
    std::cerr << "tevir-bag publish-load: no reader (start tevir-bag record first)\n";
    return 3;
  }
  const SyntheticScene scene(1);
  std::vector<std::vector<RgbImage>> frames;
  for (int i = 0; i < 50; ++i) frames.push_back(scene.Render(scene.ExpertState(i / 49.0)));
  const auto names = SyntheticScene::views();
  const auto start = std::chrono::steady_clock::now();
  const auto period = std::chrono::nanoseconds(static_cast<int64_t>(1e9 / rate_hz));
  int64_t published = 0;
  for (int64_t i = 0;; ++i) {
    const auto due = start + i * period;
    if (std::chrono::duration<double>(due - start).count() >= seconds) break;
    std::this_thread::sleep_until(due);
    writer.Write(MakeObservation("load", static_cast<uint64_t>(i / 150),
                                 static_cast<uint32_t>(i % 150), names,
                                 frames[static_cast<size_t>(i % 50)]));
    ++published;
  }
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("published %lld observations in %.1f s (%.1f/s)\n", static_cast<long long>(published),
              elapsed, static_cast<double>(published) / elapsed);
  std::this_thread::sleep_for(std::chrono::seconds(1));  // let reliable delivery finish
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tevir-bag: record, inspect, export and replay tevir topics"};
  app.require_subcommand(1);
  dds::DdsConfig dds_config;
  auto add_dds = [&](CLI::App* c) {
    c->add_option("--domain", dds_config.domain_id, "DDS domain id");
    c->add_option("--tag", dds_config.tag, "DDS discovery tag");
    c->add_option("--interface", dds_config.interface, "network interface (default lo)");
    c->add_option("--prefix", dds_config.topic_prefix, "topic name prefix");
    c->add_option("--keystore", dds_config.keystore, "DDS Security keystore (docs/security.md)");
    c->add_option("--enclave", dds_config.enclave, "this process's enclave in the keystore");
  };

  bag::RecordOptions rec;
  std::string rec_topics;
  CLI::App* record = app.add_subcommand("record", "record topics into a new bag file");
  record->add_option("--out,-o", rec.out, "bag file to create")->required();
  record->add_option("--topics", rec_topics, "comma-separated short names (default: all)");
  record->add_option("--duration", rec.duration_s, "stop after this many seconds");
  add_dds(record);

  bag::PlayOptions play;
  std::string play_topics;
  CLI::App* pl = app.add_subcommand("play", "republish a bag");
  pl->add_option("file", play.file, "bag file")->required()->check(CLI::ExistingFile);
  pl->add_option("--rate,-r", play.rate, "time scale (0: as fast as possible)");
  pl->add_option("--start-offset", play.start_offset_s, "skip this many seconds");
  pl->add_flag("--loop,-l", play.loop, "play again at the end until interrupted");
  pl->add_option("--topics", play_topics, "comma-separated short names (default: all)");
  pl->add_option("--wait-for-readers", play.wait_for_readers_s, "seconds to wait for readers");
  add_dds(pl);

  std::string info_file;
  bool info_json = false;
  CLI::App* in = app.add_subcommand("info", "what a bag holds");
  in->add_option("file", info_file, "tevir bag file, or a rosbag2 folder, .db3 or .mcap")
      ->required()
      ->check(CLI::ExistingPath);
  in->add_flag("--json", info_json, "print JSON");

  std::string export_file;
  std::string export_episode;
  std::string export_out;
  CLI::App* ex = app.add_subcommand("export", "one episode's frames (PNG) and rewards (CSV)");
  ex->add_option("file", export_file, "bag file")->required()->check(CLI::ExistingFile);
  ex->add_option("--episode", export_episode, "SOURCE/EPISODE, e.g. sim/0/3")->required();
  ex->add_option("--out", export_out, "output folder")->required();

  bag::RelabelOptions relabel;
  std::string relabel_episodes;
  CLI::App* rel = app.add_subcommand(
      "relabel",
      "score a recorded bag again (new model or parameters), closed-loop, losing nothing");
  rel->add_option("file", relabel.in, "recorded bag (a rosbag2 folder or file with --cell)")
      ->required()
      ->check(CLI::ExistingPath);
  rel->add_option("--out,-o", relabel.out, "folder to create (new bag and report)")->required();
  CLI::Option* rel_config =
      rel->add_option("--config,-c", relabel.config,
                      "server config: start a tevir-server of its own (private domain)");
  rel->add_option("--bundle", relabel.bundle, "with --config: the bundle to serve instead")
      ->needs(rel_config);
  rel->add_flag("--connect", relabel.connect, "use the running server on --domain/--tag")
      ->excludes(rel_config);
  rel->add_option("--parallel", relabel.parallel, "episodes at once (0: the server's workers)");
  rel->add_option("--window", relabel.window, "unanswered observations per episode");
  rel->add_option("--timeout", relabel.timeout_s,
                  "seconds without an answer before the server counts as lost");
  rel->add_option("--server-wait", relabel.server_wait_s, "seconds to wait for a server");
  rel->add_option("--curves", relabel.curves, "episodes drawn in curves.png");
  rel->add_option("--episodes", relabel_episodes, "comma-separated SOURCE/EPISODE (default: all)");
  bag::CellRelabelOptions cell_relabel;
  CLI::Option* rel_cell =
      rel->add_option("--cell", cell_relabel.cell,
                      "cell config: FILE is a rosbag2 recording of the cell's cameras");
  rel->add_option("--task", cell_relabel.task, "with --cell: the server's task name")
      ->needs(rel_cell);
  rel->add_option("--text", cell_relabel.text, "with --cell: the instruction")->needs(rel_cell);
  rel->add_option("--bag", cell_relabel.bag_storage,
                  "with --cell: also write OUT/bag, a rosbag2 folder (sqlite3 or mcap) with the "
                  "reward topic added")
      ->needs(rel_cell);
  add_dds(rel);

  double load_rate = 250.0;
  double load_seconds = 60.0;
  CLI::App* load = app.add_subcommand("publish-load", "publish synthetic observations at a rate");
  load->add_option("--rate", load_rate, "observations per second");
  load->add_option("--seconds", load_seconds, "duration");
  add_dds(load);

  CLI11_PARSE(app, argc, argv);
  try {
    if (*record) {
      rec.dds = dds_config;
      rec.topics = SplitList(rec_topics);
      bag::Recorder recorder(rec);
      const bag::RecordCounts counts = WithSignals(
          [&] {
            return recorder.Run([](const bag::RecordCounts& c, double s) {
              std::fprintf(stderr, "[%6.1f s]", s);
              for (const auto& [t, n] : c) {
                if (n > 0) std::fprintf(stderr, " %s %lld", t.c_str(), static_cast<long long>(n));
              }
              std::fprintf(stderr, "\n");
            });
          },
          [&] { recorder.Stop(); });
      std::printf("recorded to %s:\n", rec.out.c_str());
      for (const auto& [t, n] : counts)
        std::printf("  %-16s %lld\n", t.c_str(), static_cast<long long>(n));
      return 0;
    }
    if (*pl) {
      play.dds = dds_config;
      play.topics = SplitList(play_topics);
      bag::Player player(play);
      const auto published = WithSignals(
          [&] {
            return player.Run([](int64_t done, int64_t total) {
              std::fprintf(stderr, "\rplayed %lld/%lld", static_cast<long long>(done),
                           static_cast<long long>(total));
            });
          },
          [&] { player.Stop(); });
      std::fprintf(stderr, "\n");
      for (const auto& [t, n] : published)
        std::printf("  %-16s %lld\n", t.c_str(), static_cast<long long>(n));
      return 0;
    }
    if (*in) return Info(info_file, info_json);
    if (*rel && !cell_relabel.cell.empty()) {
      cell_relabel.in = relabel.in;
      cell_relabel.out = relabel.out;
      cell_relabel.config = relabel.config;
      cell_relabel.bundle = relabel.bundle;
      cell_relabel.connect = relabel.connect;
      cell_relabel.dds = dds_config;
      cell_relabel.window = relabel.window;
      cell_relabel.timeout_s = relabel.timeout_s;
      cell_relabel.server_wait_s = relabel.server_wait_s;
      return RunCellRelabel(cell_relabel);
    }
    if (*rel) {
      relabel.dds = dds_config;
      relabel.episodes = SplitList(relabel_episodes);
      return RunRelabel(relabel);
    }
    if (*ex) {
      const size_t slash = export_episode.rfind('/');
      TEVIR_THROW_UNLESS(slash != std::string::npos && slash + 1 < export_episode.size(),
                         "--episode must be SOURCE/EPISODE, got '", export_episode, "'");
      const std::string source = export_episode.substr(0, slash);
      const uint64_t episode = std::stoull(export_episode.substr(slash + 1));
      const bag::ExportResult r = bag::ExportEpisode(export_file, source, episode, export_out);
      std::printf("wrote %lld frames and %lld rewards of %s#%llu to %s\n",
                  static_cast<long long>(r.frames), static_cast<long long>(r.rewards),
                  source.c_str(), static_cast<unsigned long long>(episode), export_out.c_str());
      return 0;
    }
    if (*load) return PublishLoad(dds_config, load_rate, load_seconds);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tevir-bag: %s\n", e.what());
    return 1;
  }
  return 0;
}
