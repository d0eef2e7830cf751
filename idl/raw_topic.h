#pragma once

// Serialized (CDR) access to the protocol's topics, for record and replay: samples are taken
// and written as the bytes that travel on the wire, so a replay is exact.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <chrono>

#include "idl/dds.h"

struct dds_topic_descriptor;

namespace tevir::dds {

/// The protocol's topics, for tools that handle every topic alike.
enum class TopicKind {
  kTask,
  kObservation,
  kReward,
  kPlan,
  kReset,
  kAction,
  kServerStatus,
  kSimStatus
};

struct TopicInfo {
  TopicKind kind;
  const char* short_name;  ///< e.g. "observation" (the full name adds the config's prefix)
  const char* type_name;   ///< IDL type, e.g. "tevir_msg::Observation"
  QosProfile profile;      ///< the QoS every tevir peer offers on it
};

/// All topics of the protocol.
const std::vector<TopicInfo>& AllTopics();
/// The topic with this short name, or null.
const TopicInfo* FindTopic(const std::string& short_name);
/// Human-readable QoS of a profile (JSON), as stored in bags.
std::string DescribeQos(QosProfile profile);

/// Whether a topic's samples travel in their source's partition when source partitions are on
/// (Participant::source_partitions): Task, Observation, Reward and Plan.
bool InSourcePartition(TopicKind kind);

/// One serialized sample: CDR bytes with their 4-byte encapsulation header, as on the wire.
struct RawSample {
  std::vector<uint8_t> cdr;
  int64_t source_ns = 0;   ///< the writer's source timestamp
  int64_t receive_ns = 0;  ///< when this process took it (system clock)
  std::string source;      ///< key: source (or server_id for ServerStatus)
  uint64_t episode = 0;    ///< key: episode (0 for ServerStatus)
  bool disposed = false;   ///< the writer disposed this instance (no data: cdr is empty)
};

/// Takes samples of one topic as CDR bytes (reliable; the topic's own QoS profile).
class RawReader {
 public:
  /// `partitions` (if not empty, patterns allowed) puts the reader's subscriber in them.
  RawReader(const Participant& participant, TopicKind kind,
            const std::vector<std::string>& partitions = {});
  ~RawReader();
  /// Appends up to `max` samples (data, and disposals of instances); never blocks.
  size_t Take(std::vector<RawSample>* out, size_t max = 256);
  int32_t read_condition() const { return condition_.handle(); }
  int MatchedWriters() const;
  TopicKind kind() const { return kind_; }

 private:
  TopicKind kind_;
  Entity topic_;
  Entity subscriber_;
  Entity reader_;
  Entity condition_;
};

struct SertypeRef;

/// Writes CDR bytes to one topic, keeping the recorded source timestamp.
class RawWriter {
 public:
  /// `partitions` (if not empty) puts the writer's publisher in them.
  RawWriter(const Participant& participant, TopicKind kind,
            const std::vector<std::string>& partitions = {});
  ~RawWriter();
  /// Publishes `cdr` (as RawReader took it). Throws DdsError, or InvalidArgument for bytes
  /// that are not a sample of this topic's type.
  void Write(const std::vector<uint8_t>& cdr, int64_t source_ns);
  /// Disposes and unregisters the instance with this key (as the recorded writer did).
  void Dispose(const std::string& source, uint64_t episode);
  bool WaitForReaders(int count, std::chrono::milliseconds timeout) const;

 private:
  TopicKind kind_;
  std::unique_ptr<SertypeRef> sertype_;
  Entity topic_;
  Entity publisher_;
  Entity writer_;
};

/// Decodes CDR bytes of a topic into the C++ messages (for info and export) and encodes
/// messages into the bytes a RawWriter publishes and a bag stores (for relabel).
class CdrCodec {
 public:
  CdrCodec(const Participant& participant, TopicKind kind);
  ~CdrCodec();
  /// Throws InvalidArgument if the bytes do not decode as M (M must match the topic).
  template <typename M>
  M Decode(const std::vector<uint8_t>& cdr) const;
  /// The CDR bytes of `message`, with their 4-byte encapsulation header, as a reader takes
  /// them. Throws InvalidArgument if M is not the topic's type.
  template <typename M>
  std::vector<uint8_t> Encode(const M& message) const;

 private:
  TopicKind kind_;
  std::unique_ptr<SertypeRef> sertype_;
};

/// Serialises and deserialises samples of any idlc-generated C type (CDR with its 4-byte
/// encapsulation header, as a Cyclone writer of the type sends it), without a topic: for types
/// outside the protocol's topics (the ROS 2 messages, idl/ros2/).
class CSampleCodec {
 public:
  CSampleCodec(const Participant& participant, const dds_topic_descriptor* desc);
  ~CSampleCodec();
  /// The bytes of a C sample of the descriptor's type.
  std::vector<uint8_t> Serialize(const void* c_sample) const;
  /// Fills `c_sample` (a zeroed sample of the descriptor's type; the caller frees its contents
  /// with dds_sample_free(..., DDS_FREE_CONTENTS)). Throws InvalidArgument for bytes that are
  /// not a sample of the type.
  void Deserialize(const std::vector<uint8_t>& cdr, void* c_sample) const;

 private:
  const dds_topic_descriptor* desc_;
  std::unique_ptr<SertypeRef> sertype_;
};

}  // namespace tevir::dds
