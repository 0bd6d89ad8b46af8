#pragma once

// Test support: readers of pbd-devices' four topics (session, glove, tracker,
// stereo) with the QoS the services use, as pbd-learning and pbd-perception
// read them. Header-only: only the DDS tests include it.

#include "pbd/common/msgs.hpp"

namespace pbd::test {

struct SensorReaders {
  explicit SensorReaders(const common::dds::Participant& p)
      : glove_topic(p, common::kGloveTopic),
        tracker_topic(p, common::kTrackerTopic),
        stereo_topic(p, common::kStereoTopic),
        session_topic(p, common::kSessionTopic),
        glove(p, glove_topic, common::dds::Qos::sensor_replay()),
        tracker(p, tracker_topic, common::dds::Qos::sensor_replay()),
        stereo(p, stereo_topic, common::dds::Qos::sensor_replay()),
        session(p, session_topic, common::dds::Qos::command()) {}

  /// True when each reader sees at least `writers` writers (the session topic: one).
  [[nodiscard]] bool matched(std::uint32_t writers = 1) const {
    return glove.matched_writers() >= writers && tracker.matched_writers() >= writers &&
           stereo.matched_writers() >= writers && session.matched_writers() >= 1;
  }

  common::dds::Topic<pbd_msgs_msg_dds__GloveSample_> glove_topic;
  common::dds::Topic<pbd_msgs_msg_dds__TrackerSample_> tracker_topic;
  common::dds::Topic<pbd_msgs_msg_dds__StereoFrame_> stereo_topic;
  common::dds::Topic<pbd_msgs_msg_dds__SessionEvent_> session_topic;
  common::dds::Reader<pbd_msgs_msg_dds__GloveSample_> glove;
  common::dds::Reader<pbd_msgs_msg_dds__TrackerSample_> tracker;
  common::dds::Reader<pbd_msgs_msg_dds__StereoFrame_> stereo;
  common::dds::Reader<pbd_msgs_msg_dds__SessionEvent_> session;
};

}  // namespace pbd::test
