#include "clients/bag/player.h"

#include <algorithm>
#include <chrono>
#include <map>
#include <memory>
#include <thread>

#include "base/check.h"
#include "clients/bag/bag_file.h"
#include "idl/dds_error.h"
#include "idl/raw_topic.h"

namespace tevir::bag {

Player::Player(PlayOptions options) : options_(std::move(options)) {
  TEVIR_THROW_UNLESS(options_.rate >= 0.0, "rate must be >= 0, got ", options_.rate);
  TEVIR_THROW_UNLESS(options_.start_offset_s >= 0.0, "start offset must be >= 0");
  for (const std::string& t : options_.topics) {
    TEVIR_THROW_UNLESS(dds::FindTopic(t) != nullptr, "unknown topic '", t, "'");
  }
}

std::map<std::string, int64_t> Player::Run(const std::function<void(int64_t, int64_t)>& progress) {
  const BagReader reader(options_.file);
  const BagSummary summary = reader.Summary();
  dds::Participant participant(options_.dds);

  // A writer per recorded topic we play; topic names are matched by their short name. With
  // source partitions, a topic that has them gets a writer per source, made at its first
  // sample (after waiting, bounded, for a reader in that partition).
  struct Target {
    std::string short_name;
    std::unique_ptr<dds::RawWriter> writer;
    dds::TopicKind kind;
    std::map<std::string, std::unique_ptr<dds::RawWriter>> per_source;
  };
  const bool per_source = participant.source_partitions();
  auto writer_for = [&](Target& t, const std::string& source) -> dds::RawWriter& {
    if (!per_source || !dds::InSourcePartition(t.kind)) return *t.writer;
    auto it = t.per_source.find(source);
    if (it == t.per_source.end()) {
      auto w =
          std::make_unique<dds::RawWriter>(participant, t.kind, participant.PartitionsOf(source));
      // A source's writer is made at its first sample: wait as long as asked for its reader,
      // or that sample (a Task, say) goes out before the server matched it and is lost.
      w->WaitForReaders(
          1, std::chrono::milliseconds(static_cast<int64_t>(options_.wait_for_readers_s * 1000)));
      it = t.per_source.emplace(source, std::move(w)).first;
    }
    return *it->second;
  };
  std::map<int64_t, Target> targets;
  std::vector<int64_t> ids;
  int64_t total = 0;
  for (const TopicSummary& ts : summary.topics) {
    const std::string& name = ts.topic.name;
    const dds::TopicInfo* info = nullptr;
    for (const dds::TopicInfo& t : dds::AllTopics()) {
      const std::string suffix = std::string("/") + t.short_name;
      if (name == t.short_name ||
          (name.size() >= suffix.size() &&
           name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0 &&
           ts.topic.type == t.type_name)) {
        info = &t;
      }
    }
    TEVIR_THROW_UNLESS(info != nullptr, "bag topic '", name, "' (", ts.topic.type,
                       ") is not a tevir topic");
    if (ts.count == 0) continue;  // nothing to play on it
    if (!options_.topics.empty() && std::find(options_.topics.begin(), options_.topics.end(),
                                              info->short_name) == options_.topics.end()) {
      continue;
    }
    targets[ts.topic.id] = Target{info->short_name,
                                  per_source && dds::InSourcePartition(info->kind)
                                      ? nullptr
                                      : std::make_unique<dds::RawWriter>(participant, info->kind),
                                  info->kind,
                                  {}};
    ids.push_back(ts.topic.id);
    total += ts.count;
  }
  std::map<std::string, int64_t> published;
  for (const auto& [id, t] : targets) published[t.short_name] = 0;
  if (targets.empty()) return published;

  // Publishing before discovery would lose volatile samples: wait (bounded, for all topics
  // together) until every topic has a reader.
  const auto wait_end =
      std::chrono::steady_clock::now() +
      std::chrono::milliseconds(static_cast<int64_t>(options_.wait_for_readers_s * 1000));
  for (auto& [id, t] : targets) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        wait_end - std::chrono::steady_clock::now());
    if (t.writer == nullptr) continue;  // per-source writers wait when they are made
    if (left.count() <= 0 || !t.writer->WaitForReaders(1, left)) break;
  }

  const int64_t begin_ns = summary.start_ns + static_cast<int64_t>(options_.start_offset_s * 1e9);
  TEVIR_THROW_UNLESS(begin_ns <= summary.end_ns, "start offset ", options_.start_offset_s,
                     " s is past the end of the recording (",
                     static_cast<double>(summary.end_ns - summary.start_ns) * 1e-9, " s)");
  int64_t done = 0;
  for (;;) {
    const int64_t done_before = done;
    const auto wall_start = std::chrono::steady_clock::now();
    reader.ForEach(ids, begin_ns, [&](const BagMessage& m) {
      if (options_.rate > 0) {
        // Wait for the sample's time in slices, so that Stop() is heard during long gaps.
        const auto due =
            wall_start + std::chrono::nanoseconds(static_cast<int64_t>(
                             static_cast<double>(m.timestamp - begin_ns) / options_.rate));
        while (!stop_ && std::chrono::steady_clock::now() < due) {
          std::this_thread::sleep_until(
              std::min(due, std::chrono::steady_clock::now() + std::chrono::milliseconds(50)));
        }
      }
      if (stop_) return false;
      Target& t = targets.at(m.topic_id);
      dds::RawWriter& w = writer_for(t, m.source);
      if (m.disposed) {
        w.Dispose(m.source, m.episode);
      } else {
        // A full reader makes the write time out after 1 s: keep trying (lossless) until stopped.
        dds::RetryOnTimeout([&] { w.Write(m.data, m.source_timestamp); }, 0,
                            [this] { return !stop_; });
      }
      ++published[t.short_name];
      ++done;
      if (progress && done % 100 == 0) progress(done, total);
      return true;
    });
    if (!options_.loop || stop_ || done == done_before) break;
  }
  if (progress) progress(done, total);
  // Let reliable delivery finish and late joiners pick up durable samples.
  const auto linger_end = std::chrono::steady_clock::now() +
                          std::chrono::milliseconds(static_cast<int64_t>(options_.linger_s * 1000));
  while (!stop_ && std::chrono::steady_clock::now() < linger_end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return published;
}

}  // namespace tevir::bag
