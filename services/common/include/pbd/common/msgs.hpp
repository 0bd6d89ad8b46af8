#pragma once

// The idlc-generated C types of api/idl/, registered with the DDS wrapper,
// the topic and service names pbd uses (docs/ARCHITECTURE.md lists them
// with their QoS), and conversions between messages and pbd::api types.

#include <optional>
#include <string>

#include "builtin_interfaces/msg/Time.h"
#include "pbd/api/hand.hpp"
#include "pbd/api/health.hpp"
#include "pbd/common/dds.hpp"
#include "pbd_msgs/msg/AttentionPointEvent.h"
#include "pbd_msgs/msg/GloveSample.h"
#include "pbd_msgs/msg/JobStatus.h"
#include "pbd_msgs/msg/ObjectReport.h"
#include "pbd_msgs/msg/PlanState.h"
#include "pbd_msgs/msg/RequestHeader.h"
#include "pbd_msgs/msg/SceneState.h"
#include "pbd_msgs/msg/ServiceHealth.h"
#include "pbd_msgs/msg/SessionEvent.h"
#include "pbd_msgs/msg/StereoFrame.h"
#include "pbd_msgs/msg/StreamHeader.h"
#include "pbd_msgs/msg/TrackerSample.h"
#include "pbd_msgs/srv/Ping.h"
#include "pbd_msgs/srv/PlanTask.h"
#include "pbd_msgs/srv/Play.h"
#include "pbd_msgs/srv/StartJob.h"

PBD_DDS_TOPIC_TYPE(pbd_msgs_msg_dds__ServiceHealth_);
PBD_DDS_TOPIC_TYPE(pbd_msgs_srv_dds__Ping_Request_);
PBD_DDS_TOPIC_TYPE(pbd_msgs_srv_dds__Ping_Response_);
PBD_DDS_TOPIC_TYPE(pbd_msgs_msg_dds__GloveSample_);
PBD_DDS_TOPIC_TYPE(pbd_msgs_msg_dds__TrackerSample_);
PBD_DDS_TOPIC_TYPE(pbd_msgs_msg_dds__StereoFrame_);
PBD_DDS_TOPIC_TYPE(pbd_msgs_msg_dds__SessionEvent_);
PBD_DDS_TOPIC_TYPE(pbd_msgs_msg_dds__AttentionPointEvent_);
PBD_DDS_TOPIC_TYPE(pbd_msgs_msg_dds__ObjectReport_);
PBD_DDS_TOPIC_TYPE(pbd_msgs_msg_dds__JobStatus_);
PBD_DDS_TOPIC_TYPE(pbd_msgs_msg_dds__SceneState_);
PBD_DDS_TOPIC_TYPE(pbd_msgs_msg_dds__PlanState_);
PBD_DDS_TOPIC_TYPE(pbd_msgs_srv_dds__StartJob_Request_);
PBD_DDS_TOPIC_TYPE(pbd_msgs_srv_dds__StartJob_Response_);
PBD_DDS_TOPIC_TYPE(pbd_msgs_srv_dds__Play_Request_);
PBD_DDS_TOPIC_TYPE(pbd_msgs_srv_dds__Play_Response_);
PBD_DDS_TOPIC_TYPE(pbd_msgs_srv_dds__PlanTask_Request_);
PBD_DDS_TOPIC_TYPE(pbd_msgs_srv_dds__PlanTask_Response_);

namespace pbd::common {

/// Topic every service publishes its heartbeat on (QoS liveliness).
inline constexpr const char* kHealthTopic = "rt/pbd/health";
/// Glove samples of both hands (QoS sensor_replay), written by devices.
inline constexpr const char* kGloveTopic = "rt/pbd/devices/glove";
/// Fingertip-tracker samples of both hands (QoS sensor_replay).
inline constexpr const char* kTrackerTopic = "rt/pbd/devices/tracker";
/// Rectified stereo pairs (QoS sensor_replay).
inline constexpr const char* kStereoTopic = "rt/pbd/devices/stereo";
/// Session start/end with the manifest (QoS command).
inline constexpr const char* kSessionTopic = "rt/pbd/devices/session";
/// Attention points, learning → perception (QoS command).
inline constexpr const char* kAttentionTopic = "rt/pbd/learning/attention";
/// Object models at attention points, perception → learning (QoS command).
inline constexpr const char* kObjectReportTopic = "rt/pbd/perception/objects";
/// Job progress, keyed by job id (QoS state), written by learning.
inline constexpr const char* kJobTopic = "rt/pbd/jobs";
/// The current scene (QoS state), written by perception.
inline constexpr const char* kSceneTopic = "rt/pbd/perception/scene";
/// Plans, keyed by plan id (QoS state), written by motion.
inline constexpr const char* kPlanTopic = "rt/pbd/motion/plans";
/// Services (request/reply topic pairs; see request_reply.hpp).
inline constexpr const char* kStartJobService = "pbd/learning/start_job";
inline constexpr const char* kPlayService = "pbd/devices/play";
inline constexpr const char* kPlanTaskService = "pbd/motion/plan_task";

/// Ping service name of a service: "pbd/<service>/ping".
std::string ping_service_name(const std::string& service);

/// Converts a received heartbeat; nullopt if its state byte is not a known
/// state (a newer peer, or corruption).
std::optional<api::ServiceHealth> from_msg(const pbd_msgs_msg_dds__ServiceHealth_& msg);

/// Fills `msg` from `health` for writing. `msg` points into `health`'s
/// strings, so `health` must outlive the write.
void to_msg(const api::ServiceHealth& health, pbd_msgs_msg_dds__ServiceHealth_& msg);

/// The system clock now as a builtin_interfaces Time.
builtin_interfaces_msg_dds__Time_ now_stamp();

/// Fills a stream header. `session` must outlive the write (msg points into it).
void fill_header(pbd_msgs_msg_dds__StreamHeader_& header, const std::string& session,
                 std::uint64_t seq, double device_stamp_s);

/// Fills `msg` from a glove sample of `hand` (header left to the caller).
void to_msg(const api::GloveSample& sample, api::Hand hand, pbd_msgs_msg_dds__GloveSample_& msg);
/// A received glove sample; nullopt if its hand byte is neither 0 nor 1 or a
/// value is not finite. `hand` receives the hand.
std::optional<api::GloveSample> from_msg(const pbd_msgs_msg_dds__GloveSample_& msg,
                                         api::Hand& hand);

/// Fills `msg` from a tracker sample of `hand` (header left to the caller).
void to_msg(const api::TrackerSample& sample, api::Hand hand,
            pbd_msgs_msg_dds__TrackerSample_& msg);
/// A received tracker sample; nullopt for a bad hand byte or a non-finite value.
std::optional<api::TrackerSample> from_msg(const pbd_msgs_msg_dds__TrackerSample_& msg,
                                           api::Hand& hand);

/// A received string member as std::string ("" for null).
inline std::string str(const char* s) { return s != nullptr ? std::string(s) : std::string(); }

}  // namespace pbd::common
