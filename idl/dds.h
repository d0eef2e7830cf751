#pragma once

// RAII over the Cyclone DDS C API: every entity handle is owned by exactly one object and
// deleted with it. Entity operations are internally locked by Cyclone, so a Writer or Reader
// may be used from several threads; a WaitSet is waited on by one thread at a time.

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "idl/dds_config.h"
#include "idl/messages.h"
#include "idl/qos.h"

namespace tevir::dds {

/// An owned dds_entity_t (a positive int32). Move-only; deletes the entity (and its children)
/// on destruction.
class Entity {
 public:
  Entity() = default;
  explicit Entity(int32_t handle) : handle_(handle) {}
  Entity(Entity&& other) noexcept : handle_(other.handle_) { other.handle_ = 0; }
  Entity& operator=(Entity&& other) noexcept;
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
  ~Entity();

  int32_t handle() const { return handle_; }
  bool valid() const { return handle_ > 0; }

 private:
  int32_t handle_ = 0;
};

class DomainRef;

/// A domain participant on the domain that `config` describes. The first participant of a
/// domain id in a process creates that domain with config.ToXml(); later ones share it.
/// Throws DdsError if Cyclone refuses the configuration.
class Participant {
 public:
  explicit Participant(const DdsConfig& config);
  ~Participant();
  Participant(Participant&&) noexcept;
  Participant& operator=(Participant&&) noexcept;

  int32_t handle() const { return entity_.handle(); }
  const DdsConfig& config() const { return config_; }
  /// Full topic name for a short name: config().topic_prefix + short_name.
  std::string TopicName(const std::string& short_name) const;
  /// Whether each source's Task, Observation, Reward and Plan travel in the source's own
  /// partition (SourcePartition), so that DDS Security's permissions can hold a peer to its
  /// own sources (docs/security.md). On exactly when security is: without it no permission
  /// would hold anyone to a partition, and every peer stays in the default partition.
  bool source_partitions() const { return !config_.keystore.empty(); }
  /// The partitions of an endpoint for `source`'s messages: {SourcePartition(source)} with
  /// source partitions, else {} (the default partition). Throws InvalidArgument for a source
  /// that cannot name a partition (empty, or holding a pattern character * ? [ ] \).
  std::vector<std::string> PartitionsOf(const std::string& source) const;
  /// The partitions of an endpoint that reads the messages of the sources matching the
  /// pattern `sources` (fnmatch, e.g. "sim/*" or "*"): {SourcePartition(sources)} or {}.
  std::vector<std::string> PartitionsMatching(const std::string& sources) const;

 private:
  DdsConfig config_;
  std::shared_ptr<DomainRef> domain_;
  Entity entity_;
};

/// The partition of `source`'s messages when source partitions are on: "tevir.src." + source.
/// A pattern (e.g. "sim/*") gives the pattern of the matching partitions.
std::string SourcePartition(const std::string& source);
/// The prefix of every source partition.
inline constexpr const char* kSourcePartitionPrefix = "tevir.src.";

/// Default short topic names of the protocol.
inline constexpr const char* kTaskTopic = "task";
inline constexpr const char* kObservationTopic = "observation";
inline constexpr const char* kRewardTopic = "reward";
inline constexpr const char* kPlanTopic = "plan";
inline constexpr const char* kResetTopic = "reset";
inline constexpr const char* kActionTopic = "action";
inline constexpr const char* kServerStatusTopic = "server_status";
inline constexpr const char* kSimStatusTopic = "sim_status";

/// Writes messages of type M (one of the tevir::msg structs) on one topic.
template <typename M>
class Writer {
 public:
  /// Creates the topic `participant.TopicName(short_name)` and a writer with `profile`.
  /// `partitions` (if not empty) puts the writer's publisher in those partitions.
  Writer(const Participant& participant, const std::string& short_name, QosProfile profile,
         const std::vector<std::string>& partitions = {});

  /// Publishes `message`. Blocks at most the reliability max-blocking time when the reader
  /// side is full; throws DdsError on failure (e.g. DDS_RETCODE_TIMEOUT).
  void Write(const M& message);
  /// Unregisters the instance of `message`'s key and disposes it, freeing its history.
  void Dispose(const M& message);
  /// Number of readers currently matched.
  int MatchedReaders() const;
  /// Waits until at least `count` readers match; returns false on timeout.
  bool WaitForReaders(int count, std::chrono::milliseconds timeout) const;
  int32_t handle() const { return writer_.handle(); }

 private:
  Entity topic_;
  Entity publisher_;
  Entity writer_;
};

/// Takes messages of type M from one topic.
template <typename M>
class Reader {
 public:
  /// `partitions` (if not empty, patterns allowed) puts the reader's subscriber in them.
  Reader(const Participant& participant, const std::string& short_name, QosProfile profile,
         const std::vector<std::string>& partitions = {});
  ~Reader();
  Reader(Reader&&) noexcept;
  Reader& operator=(Reader&&) noexcept;

  /// Takes up to `max` valid samples (in arrival order per writer) and appends them to `out`.
  /// Returns the number appended. Never blocks. With `partitions`, appends for each sample
  /// the first partition of the writer that wrote it ("" for the default partition, and
  /// "?" for a writer no longer known).
  size_t Take(std::vector<M>* out, size_t max = 64, std::vector<std::string>* partitions = nullptr);
  /// Number of writers currently matched.
  int MatchedWriters() const;
  bool WaitForWriters(int count, std::chrono::milliseconds timeout) const;
  /// A read condition that triggers while unread samples are present (for a WaitSet).
  int32_t read_condition() const { return condition_.handle(); }
  int32_t handle() const { return reader_.handle(); }

 private:
  Entity topic_;
  Entity subscriber_;
  Entity reader_;
  Entity condition_;
  struct WriterPartitions;  // publication handle -> partition, for Take's `partitions`
  std::unique_ptr<WriterPartitions> writer_partitions_;
};

/// A guard condition: a flag another thread sets to wake a WaitSet (e.g. to stop).
class GuardCondition {
 public:
  explicit GuardCondition(const Participant& participant);
  void Trigger();
  void Reset();
  int32_t handle() const { return entity_.handle(); }

 private:
  Entity entity_;
};

/// Waits on read conditions and guard conditions, served by the caller's own thread (never
/// a Cyclone listener thread, which runs under Cyclone's locks).
class WaitSet {
 public:
  explicit WaitSet(const Participant& participant);
  /// Attaches a condition (by handle); Wait returns `token` when it triggers.
  void Attach(int32_t condition, int64_t token);
  /// Blocks until a condition triggers or `timeout` passes; returns the triggered tokens.
  std::vector<int64_t> Wait(std::chrono::nanoseconds timeout);

 private:
  Entity entity_;
};

}  // namespace tevir::dds
