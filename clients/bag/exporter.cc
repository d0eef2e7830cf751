#include "clients/bag/exporter.h"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "base/check.h"
#include "clients/bag/bag_file.h"
#include "clients/bag/bag_topics.h"
#include "idl/raw_topic.h"
#include "reward_server/model/rgb_image.h"

namespace tevir::bag {
namespace {

// The bag topic id of a tevir type, or -1.
int64_t TopicId(const BagReader& reader, dds::TopicKind kind) {
  const BagTopic* t = FindBagTopic(reader, kind);
  return t != nullptr ? t->id : -1;
}

// The data samples of one episode on one topic (disposals carry no data).
std::vector<BagMessage> Samples(const BagReader& reader, int64_t topic, const std::string& source,
                                uint64_t episode) {
  std::vector<BagMessage> out;
  if (topic < 0) return out;
  for (BagMessage& m : reader.Episode(topic, source, episode)) {
    if (!m.disposed) out.push_back(std::move(m));
  }
  return out;
}

}  // namespace

ExportResult ExportEpisode(const std::string& file, const std::string& source, uint64_t episode,
                           const std::string& out_dir) {
  namespace fs = std::filesystem;
  const BagReader reader(file);
  // Decoding needs Cyclone's type objects: a private loopback participant (nothing is sent).
  dds::DdsConfig config = dds::TestConfig(230);
  config.tag = "tevir-bag-export-" + std::to_string(::getpid());
  dds::Participant participant(config);
  ExportResult result;
  const std::vector<BagMessage> observations =
      Samples(reader, TopicId(reader, dds::TopicKind::kObservation), source, episode);
  const std::vector<BagMessage> rewards =
      Samples(reader, TopicId(reader, dds::TopicKind::kReward), source, episode);
  TEVIR_THROW_UNLESS(!observations.empty() || !rewards.empty(),
                     "the bag has no observation or reward of episode ", source, "/", episode);
  fs::create_directories(out_dir);
  if (!observations.empty()) {
    const dds::CdrCodec decoder(participant, dds::TopicKind::kObservation);
    for (const BagMessage& m : observations) {
      const msg::Observation o = decoder.Decode<msg::Observation>(m.data);
      for (const msg::Image& v : o.views) {
        RgbImage image;
        if (v.encoding == msg::Encoding::kRgb8) {
          TEVIR_THROW_UNLESS(v.data.size() == static_cast<size_t>(v.width) * v.height * 3, "step ",
                             o.step, " view '", v.name, "': bad RGB8 size");
          image.width = static_cast<int>(v.width);
          image.height = static_cast<int>(v.height);
          image.pixels = v.data;
        } else {
          image = DecodeCompressed(v.data);
        }
        const fs::path dir = fs::path(out_dir) / v.name;
        fs::create_directories(dir);
        char name[32];
        std::snprintf(name, sizeof(name), "%06u.png", o.step);
        WriteImageFile((dir / name).string(), image);
      }
      ++result.frames;
    }
  }
  std::ofstream csv(fs::path(out_dir) / "rewards.csv");
  csv << "step,status,total,dist,prog,expl,h_star,m,latency_ms,message\n";
  if (!rewards.empty()) {
    const dds::CdrCodec decoder(participant, dds::TopicKind::kReward);
    for (const BagMessage& m : rewards) {
      const msg::Reward r = decoder.Decode<msg::Reward>(m.data);
      const double latency_ms =
          r.obs_stamp_ns > 0 ? static_cast<double>(r.stamp_ns - r.obs_stamp_ns) * 1e-6 : 0.0;
      csv << r.step << "," << msg::StatusName(r.status) << "," << r.total << "," << r.dist << ","
          << r.prog << "," << r.expl << "," << r.h_star << "," << r.m << "," << latency_ms << ","
          << CsvQuote(r.message) << "\n";
      ++result.rewards;
    }
  }
  TEVIR_THROW_UNLESS(csv.good(), "cannot write rewards.csv in '", out_dir, "'");
  return result;
}

}  // namespace tevir::bag
