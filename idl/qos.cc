#include "idl/qos.h"

#include <dds/dds.h>

namespace tevir::dds {

QosPtr MakeQos(QosProfile profile) {
  QosPtr qos(dds_create_qos(), &dds_delete_qos);
  dds_qos_t* q = qos.get();
  // Every topic is reliable; a writer blocks at most 1 s when readers are full (then TIMEOUT).
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  switch (profile) {
    case QosProfile::kTask:
    case QosProfile::kPlan:
      // Late joiners get the last sample of every live instance. The depth a late reader
      // receives is the durability-service history, not the history QoS (measured in 0.10.2).
      dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
      dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
      dds_qset_durability_service(q, 0, DDS_HISTORY_KEEP_LAST, 1, DDS_LENGTH_UNLIMITED,
                                  DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
      break;
    case QosProfile::kObservation:
    case QosProfile::kReward:
    case QosProfile::kCommand:
      // KEEP_LAST silently overwrites unacknowledged samples under load; KEEP_ALL with resource
      // limits turns a full reader into backpressure on the writer instead.
      dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
      dds_qset_resource_limits(q, kMaxQueuedSamples, DDS_LENGTH_UNLIMITED,
                               kMaxQueuedSamplesPerInstance);
      break;
    case QosProfile::kStatus:
      dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
      dds_qset_liveliness(q, DDS_LIVELINESS_AUTOMATIC, DDS_SECS(3));
      break;
  }
  return qos;
}

}  // namespace tevir::dds
