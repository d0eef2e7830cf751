#pragma once

#include <memory>

struct dds_qos;  // dds_qos_t, from Cyclone's C API

namespace tevir::dds {

/// The named QoS profiles of the protocol (docs/protocol.md gives each one's reasons).
enum class QosProfile {
  /// Task: reliable, transient-local, KEEP_LAST 1 per instance (late joiners learn the task).
  kTask,
  /// Observation: reliable, KEEP_ALL bounded by resource limits (no silent overwrite).
  kObservation,
  /// Reward: reliable, KEEP_ALL bounded by resource limits.
  kReward,
  /// Plan: reliable, transient-local, KEEP_LAST 1 per instance.
  kPlan,
  /// Reset and Action: reliable, KEEP_ALL bounded.
  kCommand,
  /// ServerStatus: reliable, KEEP_LAST 1, volatile, with a liveliness lease.
  kStatus,
};

/// Owns a dds_qos_t.
using QosPtr = std::unique_ptr<dds_qos, void (*)(dds_qos*)>;

/// A freshly allocated QoS for `profile`; the same for readers and writers (so they match).
QosPtr MakeQos(QosProfile profile);

/// Resource limits shared by the KEEP_ALL profiles (samples held per reader or writer).
inline constexpr int kMaxQueuedSamples = 2048;
inline constexpr int kMaxQueuedSamplesPerInstance = 256;

}  // namespace tevir::dds
