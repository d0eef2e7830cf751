// Fuzz target: a topic's serialized sample as Cyclone hands it to tevir: every tevir topic
// (CdrCodec) and every ROS 2 message type (ros2::Deserialize), XCDR1 and XCDR2.

#include <cstdint>
#include <memory>
#include <vector>

#include "base/check.h"
#include "idl/dds.h"
#include "idl/raw_topic.h"
#include "idl/ros2/ros2_topic.h"

namespace {

struct Codecs {
  Codecs() : participant(tevir::dds::TestConfig(150)) {
    using tevir::dds::TopicKind;
    for (TopicKind k : {TopicKind::kTask, TopicKind::kObservation, TopicKind::kReward,
                        TopicKind::kPlan, TopicKind::kServerStatus}) {
      codecs.push_back(std::make_unique<tevir::dds::CdrCodec>(participant, k));
    }
  }
  tevir::dds::Participant participant;
  std::vector<std::unique_ptr<tevir::dds::CdrCodec>> codecs;
};

template <typename M>
void Ros(const tevir::dds::Participant& p, const std::vector<uint8_t>& b) {
  try {
    tevir::ros2::Deserialize<M>(p, b);
  } catch (const tevir::InvalidArgument&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace tevir;
  static Codecs* c = new Codecs();  // one DDS participant for the whole run
  if (size < 1) return 0;
  const std::vector<uint8_t> bytes(data + 1, data + size);
  const size_t which = data[0] % 11;
  if (which < 5) {
    dds::CdrCodec& codec = *c->codecs[which];
    try {
      switch (which) {
        case 0: codec.Decode<msg::Task>(bytes); break;
        case 1: codec.Decode<msg::Observation>(bytes); break;
        case 2: codec.Decode<msg::Reward>(bytes); break;
        case 3: codec.Decode<msg::Plan>(bytes); break;
        case 4: codec.Decode<msg::ServerStatus>(bytes); break;
      }
    } catch (const InvalidArgument&) {
    }
    return 0;
  }
  switch (which) {
    case 5: Ros<ros2::String>(c->participant, bytes); break;
    case 6: Ros<ros2::Float32>(c->participant, bytes); break;
    case 7: Ros<ros2::Header>(c->participant, bytes); break;
    case 8: Ros<ros2::Image>(c->participant, bytes); break;
    case 9: Ros<ros2::CompressedImage>(c->participant, bytes); break;
    case 10: Ros<ros2::TevirReward>(c->participant, bytes); break;
  }
  return 0;
}
