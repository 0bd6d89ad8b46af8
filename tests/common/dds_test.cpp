// The DDS wrapper against a real Cyclone DDS domain (PBD_DDS_DOMAIN, set per
// test binary by CTest so that parallel runs never meet).

#include "pbd/common/dds.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <memory>
#include <thread>

#include "pbd/common/config.hpp"
#include "pbd/common/msgs.hpp"
#include "pbd/common/request_reply.hpp"
#include "pbd/common/service.hpp"
#include "process.hpp"
#include "service_peer.hpp"

namespace pbd::common::dds {
namespace {

using namespace std::chrono_literals;
using Health = pbd_msgs_msg_dds__ServiceHealth_;
using PingReq = pbd_msgs_srv_dds__Ping_Request_;
using PingRep = pbd_msgs_srv_dds__Ping_Response_;
using test::eventually;

constexpr auto kGuard = 10s;  // hang guard for discovery, never a timing assertion

std::uint32_t test_domain() {
  return static_cast<std::uint32_t>(
      Config::load(std::nullopt, process_env()).get_int("dds.domain"));
}

// Topic names unique per test so that tests in one binary do not meet.
std::string topic_name(const std::string& what) {
  return "rt/pbd/test/" +
         std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "/" + what;
}

Health sample(const char* service, std::uint64_t count) {
  Health h{};
  h.service = const_cast<char*>(service);
  h.version = const_cast<char*>("t");
  h.last_error = const_cast<char*>("");
  h.host = const_cast<char*>("h");
  h.heartbeat_count = count;
  return h;
}

class DdsTest : public ::testing::Test {
 protected:
  Participant p_{test_domain()};
};

TEST_F(DdsTest, ParticipantOnBadDomainThrowsNamingTheDomain) {
  try {
    Participant bad(DDS_DOMAIN_DEFAULT - 1);  // not a valid domain id
    FAIL() << "no throw";
  } catch (const DdsError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot join DDS domain"), std::string::npos);
    EXPECT_LT(e.code(), 0);
  }
}

TEST_F(DdsTest, TopicsCarryRosTypeNames) {
  Topic<Health> t(p_, topic_name("t"));
  char name[128] = {};
  ASSERT_GT(dds_get_type_name(t.handle(), name, sizeof name), 0);
  EXPECT_STREQ(name, "pbd_msgs::msg::dds_::ServiceHealth_");
  EXPECT_EQ(service_topic_names("pbd/devices/ping").request, "rq/pbd/devices/pingRequest");
  EXPECT_EQ(service_topic_names("pbd/devices/ping").reply, "rr/pbd/devices/pingReply");
}

TEST_F(DdsTest, ReliableReaderRejectsBestEffortWriter) {
  Topic<Health> t(p_, topic_name("t"));
  Writer<Health> w(p_, t, Qos::sensor_stream());
  Reader<Health> r(p_, t, Qos::command());
  ASSERT_TRUE(eventually(
      [&] {
        dds_requested_incompatible_qos_status_t st{};
        dds_get_requested_incompatible_qos_status(r.handle(), &st);
        return st.total_count > 0 && st.last_policy_id == DDS_RELIABILITY_QOS_POLICY_ID;
      },
      kGuard));
  EXPECT_EQ(r.matched_writers(), 0u);
  EXPECT_EQ(w.matched_readers(), 0u);
}

TEST_F(DdsTest, BestEffortReaderMatchesReliableWriter) {
  Topic<Health> t(p_, topic_name("t"));
  Writer<Health> w(p_, t, Qos::command());
  Reader<Health> r(p_, t, Qos::sensor_stream());
  EXPECT_TRUE(
      eventually([&] { return r.matched_writers() == 1 && w.matched_readers() == 1; }, kGuard));
}

TEST_F(DdsTest, TransientLocalStateReachesLateJoiner) {
  Topic<Health> t(p_, topic_name("t"));
  Writer<Health> w(p_, t, Qos::state());
  w.write(sample("a", 1));
  w.write(sample("a", 2));  // keep-last 1: only this one is kept
  w.write(sample("b", 5));
  Reader<Health> late(p_, t, Qos::state());
  std::map<std::string, std::uint64_t> got;
  ASSERT_TRUE(eventually(
      [&] {
        late.take_each([&](const Health& h, const dds_sample_info_t& i) {
          if (i.valid_data) got[h.service] = h.heartbeat_count;
        });
        return got.size() == 2;
      },
      kGuard));
  EXPECT_EQ(got["a"], 2u);
  EXPECT_EQ(got["b"], 5u);
}

TEST_F(DdsTest, VolatileCommandIsNotReplayedToLateJoiner) {
  Topic<Health> t(p_, topic_name("t"));
  Writer<Health> w(p_, t, Qos::command());
  w.write(sample("before", 1));
  Reader<Health> late(p_, t, Qos::command());
  ASSERT_TRUE(eventually([&] { return w.matched_readers() == 1; }, kGuard));
  w.write(sample("after", 2));
  std::vector<std::string> got;
  ASSERT_TRUE(eventually(
      [&] {
        late.take_each([&](const Health& h, const dds_sample_info_t& i) {
          if (i.valid_data) got.emplace_back(h.service);
        });
        return !got.empty();
      },
      kGuard));
  EXPECT_EQ(got, std::vector<std::string>{"after"});
}

TEST_F(DdsTest, DeletedWriterDisappearsFromReaderAndDisposesItsInstance) {
  Topic<Health> t(p_, topic_name("t"));
  Reader<Health> r(p_, t, Qos::state());
  {
    Writer<Health> w(p_, t, Qos::liveliness(1000ms));
    ASSERT_TRUE(eventually([&] { return r.matched_writers() == 1; }, kGuard));
    w.write(sample("svc", 1));
  }
  EXPECT_TRUE(eventually([&] { return r.matched_writers() == 0; }, kGuard));
  bool saw_not_alive = false;
  ASSERT_TRUE(eventually(
      [&] {
        r.take_each([&](const Health& h, const dds_sample_info_t& i) {
          // The unread sample itself turns not-alive, or an invalid sample
          // carrying only the key reports it: both name the instance.
          if (i.instance_state != DDS_IST_ALIVE) {
            saw_not_alive = true;
            EXPECT_STREQ(h.service, "svc");
          }
        });
        return saw_not_alive;
      },
      kGuard));
}

TEST_F(DdsTest, EntityMoveTransfersOwnershipAndDeletesOnce) {
  Topic<Health> t(p_, topic_name("t"));
  Writer<Health> a(p_, t, Qos::command());
  const dds_entity_t h = a.handle();
  Writer<Health> b(std::move(a));
  EXPECT_EQ(a.handle(), 0);  // NOLINT(bugprone-use-after-move): checking the moved-from state
  EXPECT_FALSE(static_cast<bool>(a));
  EXPECT_EQ(b.handle(), h);
  Writer<Health> c(p_, t, Qos::command());
  const dds_entity_t hc = c.handle();
  c = std::move(b);  // deletes c's own writer
  EXPECT_EQ(c.handle(), h);
  dds_entity_t parent = dds_get_parent(hc);
  EXPECT_LT(parent, 0) << "the replaced writer was deleted";
  EXPECT_GT(dds_get_parent(h), 0) << "the moved writer lives on";
  c.reset();
  EXPECT_LT(dds_get_parent(h), 0);
}

TEST_F(DdsTest, ChildOutlivingItsParticipantIsHarmless) {
  auto p = std::make_unique<Participant>(test_domain());
  auto t = std::make_unique<Topic<Health>>(*p, topic_name("t"));
  auto w = std::make_unique<Writer<Health>>(*p, *t, Qos::command());
  const dds_entity_t wh = w->handle();
  p.reset();  // deletes the topic and writer with it
  EXPECT_LT(dds_get_parent(wh), 0);
  w.reset();  // second delete: only an error code inside, no crash
  t.reset();
}

TEST_F(DdsTest, GuardConditionWakesWaitSet) {
  GuardCondition g(p_);
  WaitSet ws(p_);
  ws.attach(g, 7);
  EXPECT_TRUE(ws.wait(0ms).empty());
  std::thread other([&] { g.trigger(); });
  const auto woke = ws.wait(std::chrono::nanoseconds(kGuard));
  other.join();
  ASSERT_EQ(woke.size(), 1u);
  EXPECT_EQ(woke[0], 7);
  EXPECT_TRUE(g.take());
  EXPECT_FALSE(g.take());
}

// Serves Ping on its own thread until stopped; answers only while `serving`.
class EchoServer : public test::ServicePeer<PingReq, PingRep> {
 public:
  EchoServer(const Participant& p, const std::string& service)
      : ServicePeer(p, service, [](const PingReq& rq, PingRep& rp) {
          rp.payload = rq.payload;
          rp.responder = const_cast<char*>("echo");
        }) {}
};

PingReq request_with(std::vector<std::uint8_t>& bytes) {
  PingReq rq{};
  rq.payload._buffer = bytes.data();
  rq.payload._length = static_cast<uint32_t>(bytes.size());
  rq.payload._maximum = static_cast<uint32_t>(bytes.size());
  return rq;
}

TEST_F(DdsTest, RequestReplyEchoesPayload) {
  const std::string svc = topic_name("echo").substr(3);
  EchoServer server(p_, svc);
  Requester<PingReq, PingRep> client(p_, svc);
  ASSERT_TRUE(client.wait_for_service(kGuard));
  std::vector<std::uint8_t> bytes = {1, 2, 3, 250};
  PingReq rq = request_with(bytes);
  auto r = client.call(rq, kGuard);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_STREQ(r.value()->responder, "echo");
  ASSERT_EQ(r.value()->payload._length, 4u);
  EXPECT_EQ(r.value()->payload._buffer[3], 250);
  EXPECT_EQ(r.value()->header.client_id, client.client_id());
}

// A replier writes a reply only once its reply writer has matched the
// requester's reply reader (known by the client id in its USER_DATA): across
// processes the requester can see the replier before the replier sees it,
// and a volatile reply written then is lost (seen in CI as a 30 s timeout on
// the first call to pbd-devices). It does not wait for a requester gone.
TEST_F(DdsTest, ReplyWaitsForTheRequestersReaderAndNotForOneGone) {
  Topic<PingReq> rq_topic(p_, topic_name("rq"));
  Topic<PingRep> rp_topic(p_, topic_name("rp"));
  Reader<PingReq> request_reader(p_, rq_topic, Qos::command());
  auto request_writer = std::make_unique<Writer<PingReq>>(p_, rq_topic, Qos::command());
  Writer<PingRep> reply_writer(p_, rp_topic, Qos::command());
  Reader<PingRep> reply_reader(p_, rp_topic, reply_reader_qos(42));

  std::vector<std::uint8_t> none;
  PingReq rq = request_with(none);
  request_writer->write(rq);
  dds_instance_handle_t sender = 0;
  ASSERT_TRUE(eventually(
      [&] {
        request_reader.take_each(
            [&](const PingReq&, const dds_sample_info_t& i) { sender = i.publication_handle; });
        return sender != 0;
      },
      kGuard));

  ReplyReaders readers;
  EXPECT_TRUE(readers.await(reply_writer.handle(), request_reader.handle(), sender, 42));
  // A reader that came later is found too.
  Reader<PingRep> later(p_, rp_topic, reply_reader_qos(43));
  EXPECT_TRUE(readers.await(reply_writer.handle(), request_reader.handle(), sender, 43));
  EXPECT_EQ(readers.unmatched_replies(), 0u);
  // A client id no reader carries, from a sender that went away: not
  // matched, and counted as a reply written unmatched.
  request_writer.reset();
  EXPECT_FALSE(readers.await(reply_writer.handle(), request_reader.handle(), sender, 44));
  EXPECT_EQ(readers.unmatched_replies(), 1u);
}

TEST_F(DdsTest, RequestWithoutReplierFailsAsNoService) {
  Requester<PingReq, PingRep> client(p_, topic_name("nobody").substr(3));
  std::vector<std::uint8_t> none;
  PingReq rq = request_with(none);
  auto r = client.call(rq, 100ms);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, RequestErrorCode::kNoService);
}

// A replier that goes away while a call waits for it (its process killed)
// ends the call as kNoService, not as a timeout at the deadline: the caller
// can say the service is down.
TEST_F(DdsTest, ReplierGoneDuringACallFailsAsNoService) {
  const std::string svc = topic_name("vanishing").substr(3);
  auto server = std::make_unique<EchoServer>(p_, svc);
  server->serving = false;
  Requester<PingReq, PingRep> client(p_, svc);
  ASSERT_TRUE(client.wait_for_service(kGuard));
  // Gone a little after the request was sent (before it, the call fails as
  // kNoService too: either way the code must not be kTimeout).
  std::thread killer([&] {
    std::this_thread::sleep_for(200ms);
    server.reset();
  });
  std::vector<std::uint8_t> bytes = {7};
  PingReq rq = request_with(bytes);
  auto r = client.call(rq, kGuard);
  killer.join();
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, RequestErrorCode::kNoService) << r.error().message;
  EXPECT_NE(r.error().message.find(svc), std::string::npos) << r.error().message;
}

TEST_F(DdsTest, SilentReplierTimesOutThenStaleReplyIsDiscarded) {
  const std::string svc = topic_name("slow").substr(3);
  EchoServer server(p_, svc);
  server.serving = false;
  Requester<PingReq, PingRep> client(p_, svc);
  ASSERT_TRUE(client.wait_for_service(kGuard));
  std::vector<std::uint8_t> first = {1};
  PingReq rq1 = request_with(first);
  auto r1 = client.call(rq1, 50ms);
  ASSERT_FALSE(r1.has_value());
  EXPECT_EQ(r1.error().code, RequestErrorCode::kTimeout);
  EXPECT_NE(r1.error().message.find("within 50 ms"), std::string::npos) << r1.error().message;

  server.serving = true;  // now answers request 1 (late) and then request 2
  std::vector<std::uint8_t> second = {2};
  PingReq rq2 = request_with(second);
  auto r2 = client.call(rq2, kGuard);
  ASSERT_TRUE(r2.has_value()) << r2.error().message;
  ASSERT_EQ(r2.value()->payload._length, 1u);
  EXPECT_EQ(r2.value()->payload._buffer[0], 2) << "the late reply to request 1 must be skipped";
  EXPECT_EQ(r2.value()->header.sequence_number, 2);
}

TEST_F(DdsTest, TwoRequestersGetOnlyTheirOwnReplies) {
  const std::string svc = topic_name("shared").substr(3);
  EchoServer server(p_, svc);
  Requester<PingReq, PingRep> a(p_, svc);
  Requester<PingReq, PingRep> b(p_, svc);
  ASSERT_TRUE(a.wait_for_service(kGuard));
  ASSERT_TRUE(b.wait_for_service(kGuard));
  for (std::uint8_t i = 0; i < 20; ++i) {
    std::vector<std::uint8_t> pa = {i};
    std::vector<std::uint8_t> pb = {static_cast<std::uint8_t>(100 + i)};
    PingReq ra = request_with(pa);
    PingReq rb = request_with(pb);
    auto xa = a.call(ra, kGuard);
    auto xb = b.call(rb, kGuard);
    ASSERT_TRUE(xa.has_value() && xb.has_value());
    EXPECT_EQ(xa.value()->payload._buffer[0], i);
    EXPECT_EQ(xb.value()->payload._buffer[0], 100 + i);
  }
}

// A watched count that grows shows in the next heartbeat's last_error,
// with its value; the state stays as it was; a count that stays puts nothing.
TEST(ServiceContextTest, AGrownWatchedCountShowsInLastErrorAndTheStateStays) {
  Participant p(test_domain());
  const Config config = Config::load(
      std::nullopt, [](const std::string&) -> std::optional<std::string> { return std::nullopt; });
  auto log = std::make_shared<spdlog::logger>("watch-test");
  ServiceContext ctx("watch-test", config, log, p);
  std::uint64_t lost = 0;
  ctx.watch_count("replies written before the requester's reader was matched",
                  [&lost] { return lost; });
  ctx.set_ready();
  ctx.check_counts();
  EXPECT_EQ(ctx.health().last_error, "");
  lost = 2;
  ctx.check_counts();
  EXPECT_EQ(ctx.health().last_error,
            "replies written before the requester's reader was matched: 2");
  EXPECT_EQ(ctx.health().state, api::ServiceState::kReady);
  ctx.set_degraded("disk full");
  ctx.check_counts();  // unchanged: the other error stays
  EXPECT_EQ(ctx.health().last_error, "disk full");
  EXPECT_EQ(ctx.health().state, api::ServiceState::kDegraded);
}

}  // namespace
}  // namespace pbd::common::dds
