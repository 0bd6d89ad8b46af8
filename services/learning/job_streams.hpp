#pragma once

// pbd-learning's worker's DDS entities (JobRunner's; internal to
// services/learning): shared by job_runner.cpp (the queue, the job
// status writer, the idle drain) and job_steps.cpp (one job's run).

#include "pbd/common/dds.hpp"
#include "pbd/common/msgs.hpp"
#include "pbd/common/request_reply.hpp"

namespace pbd::learning_service {

/// pbd/devices/play: asks pbd-devices to play a bundle as a session.
using PlayRequester =
    common::dds::Requester<pbd_msgs_srv_dds__Play_Request_, pbd_msgs_srv_dds__Play_Response_>;

// The worker's DDS entities: created once, so that readers are matched with
// pbd-devices' and pbd-perception's writers before the first job plays.
struct JobStreams {
  /// Creates the topics, readers, writers and the play requester on `p`.
  explicit JobStreams(const common::dds::Participant& p)
      : session_topic(p, common::kSessionTopic),
        glove_topic(p, common::kGloveTopic),
        tracker_topic(p, common::kTrackerTopic),
        attention_topic(p, common::kAttentionTopic),
        report_topic(p, common::kObjectReportTopic),
        job_topic(p, common::kJobTopic),
        session_reader(p, session_topic, common::dds::Qos::command()),
        glove_reader(p, glove_topic, common::dds::Qos::sensor_replay()),
        tracker_reader(p, tracker_topic, common::dds::Qos::sensor_replay()),
        report_reader(p, report_topic, common::dds::Qos::command()),
        attention_writer(p, attention_topic, common::dds::Qos::command()),
        job_writer(p, job_topic, common::dds::Qos::state()),
        session_cond(session_reader),
        glove_cond(glove_reader),
        tracker_cond(tracker_reader),
        report_cond(report_reader),
        wake(p),
        waitset(p),
        play(p, common::kPlayService) {
    waitset.attach(session_cond, 1);
    waitset.attach(glove_cond, 2);
    waitset.attach(report_cond, 3);
    waitset.attach(wake, 4);
    waitset.attach(tracker_cond, 5);
  }

  // The topics, then the readers of pbd-devices' session events and
  // samples and of pbd-perception's object reports, the writers of
  // attention points and job status, one read condition per reader, the
  // guard that wakes the worker (submit, stop) and the waitset of all.
  common::dds::Topic<pbd_msgs_msg_dds__SessionEvent_> session_topic;
  common::dds::Topic<pbd_msgs_msg_dds__GloveSample_> glove_topic;
  common::dds::Topic<pbd_msgs_msg_dds__TrackerSample_> tracker_topic;
  common::dds::Topic<pbd_msgs_msg_dds__AttentionPointEvent_> attention_topic;
  common::dds::Topic<pbd_msgs_msg_dds__ObjectReport_> report_topic;
  common::dds::Topic<pbd_msgs_msg_dds__JobStatus_> job_topic;
  common::dds::Reader<pbd_msgs_msg_dds__SessionEvent_> session_reader;
  common::dds::Reader<pbd_msgs_msg_dds__GloveSample_> glove_reader;
  common::dds::Reader<pbd_msgs_msg_dds__TrackerSample_> tracker_reader;
  common::dds::Reader<pbd_msgs_msg_dds__ObjectReport_> report_reader;
  common::dds::Writer<pbd_msgs_msg_dds__AttentionPointEvent_> attention_writer;
  common::dds::Writer<pbd_msgs_msg_dds__JobStatus_> job_writer;
  common::dds::ReadCondition session_cond;
  common::dds::ReadCondition glove_cond;
  common::dds::ReadCondition tracker_cond;
  common::dds::ReadCondition report_cond;
  common::dds::GuardCondition wake;
  common::dds::WaitSet waitset;
  // Declared (so created) after the sample readers: Cyclone announces a
  // participant's readers in creation order over one reliable discovery
  // writer, so once pbd-devices has matched this requester's reply reader
  // (ReplyReaders::await, before it starts the playback) its sample writers
  // have matched the readers above, and a playback's first samples are not
  // lost to discovery (volatile topics keep nothing for a late reader).
  PlayRequester play;
};

}  // namespace pbd::learning_service
