#include "clients/bag/recorder.h"

#include <chrono>
#include <memory>

#include <nlohmann/json.hpp>

#include "base/check.h"
#include "clients/bag/bag_file.h"
#include "idl/raw_topic.h"

namespace tevir::bag {
namespace {

using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

}  // namespace

Recorder::Recorder(RecordOptions options) : options_(std::move(options)) {
  for (const std::string& t : options_.topics) {
    TEVIR_THROW_UNLESS(dds::FindTopic(t) != nullptr, "unknown topic '", t, "'");
  }
}

RecordCounts Recorder::Run(const std::function<void(const RecordCounts&, double)>& report) {
  dds::Participant participant(options_.dds);
  nlohmann::json meta = {{"tool", "tevir-bag"},
                         {"version", TEVIR_VERSION},
                         {"domain_id", options_.dds.domain_id},
                         {"topic_prefix", options_.dds.topic_prefix},
                         {"started_ns", msg::NowNs()}};
  BagWriter writer(options_.out, meta.dump());

  // One raw reader per topic, all on one waitset.
  struct Source {
    const dds::TopicInfo* info;
    int64_t topic_id;
    std::unique_ptr<dds::RawReader> reader;
  };
  std::vector<Source> sources;
  dds::WaitSet waitset(participant);
  for (const dds::TopicInfo& info : dds::AllTopics()) {
    if (!options_.topics.empty() && std::find(options_.topics.begin(), options_.topics.end(),
                                              info.short_name) == options_.topics.end()) {
      continue;
    }
    BagTopic topic{0, participant.TopicName(info.short_name), info.type_name, "cdr",
                   dds::DescribeQos(info.profile)};
    const int64_t id = writer.AddTopic(topic, ProtocolIdl());
    // With source partitions, every source's partition of the topics that have them.
    const std::vector<std::string> partitions = dds::InSourcePartition(info.kind)
                                                    ? participant.PartitionsMatching("*")
                                                    : std::vector<std::string>{};
    sources.push_back(
        Source{&info, id, std::make_unique<dds::RawReader>(participant, info.kind, partitions)});
    waitset.Attach(sources.back().reader->read_condition(), static_cast<int64_t>(sources.size()));
  }

  RecordCounts counts;
  for (const Source& s : sources) counts[s.info->short_name] = 0;
  const Clock::time_point start = Clock::now();
  Clock::time_point last_commit = start;
  Clock::time_point last_report = start;
  std::vector<dds::RawSample> batch;
  auto drain = [&] {
    for (Source& s : sources) {
      batch.clear();
      s.reader->Take(&batch, 1024);
      for (const dds::RawSample& r : batch) {
        writer.Write(BagMessage{0, s.topic_id, r.receive_ns, r.source_ns, r.source, r.episode,
                                r.cdr, r.disposed});
      }
      counts[s.info->short_name] += static_cast<int64_t>(batch.size());
    }
  };
  while (!stop_ && (options_.duration_s <= 0 || Since(start) < options_.duration_s)) {
    waitset.Wait(std::chrono::milliseconds(20));
    drain();
    if (Since(last_commit) >= options_.commit_s) {
      writer.Commit();
      last_commit = Clock::now();
    }
    if (report && options_.report_s > 0 && Since(last_report) >= options_.report_s) {
      report(counts, Since(start));
      last_report = Clock::now();
    }
  }
  drain();
  writer.Commit();
  meta["stopped_ns"] = msg::NowNs();
  meta["counts"] = counts;
  writer.SetMetadata(meta.dump());
  return counts;
}

}  // namespace tevir::bag
