// pbd-devices: sensor playback and simulation. Answers pbd/devices/play
// (srv/Play.idl): source = a bundle directory (docs/bundle.md) or a live
// simulation "sim:pour:<seed>" / "sim:table:<seed>". Playbacks run one at a
// time, in request order, from a queue of devices.max_queue waiting ones;
// each writes SessionEvent "start" (the manifest), then the glove, tracker
// and stereo samples in device-time order (paced by `rate`: 1 real time, 0 as
// fast as the readers take them, sensor_replay QoS), then "end" with the
// sample count, or "aborted" with the reason (a frame file that turns out
// bad, a reader that stopped taking, or the service stopping).

#include <cmath>

#include "pbd/api/error.hpp"
#include "pbd/common/msgs.hpp"
#include "pbd/common/request_reply.hpp"
#include "pbd/common/service.hpp"
#include "player.hpp"

namespace {

using namespace pbd;

struct Devices {
  common::dds::Replier<pbd_msgs_srv_dds__Play_Request_, pbd_msgs_srv_dds__Play_Response_> replier;
  devices::Player player;
  std::string message, field;  // the reply's strings (valid until the reply is written)

  Devices(common::ServiceContext& ctx)
      : replier(ctx.participant(), common::kPlayService),
        player(ctx.participant(),
               static_cast<std::size_t>(ctx.config().get_int("devices.max_queue")), ctx.log_ptr()) {
  }

  void answer(common::ServiceContext& ctx, const pbd_msgs_srv_dds__Play_Request_& req,
              pbd_msgs_srv_dds__Play_Response_& rep) {
    const std::string session = common::str(req.session);
    const std::string source = common::str(req.source);
    rep.status = 1;
    field.clear();
    try {
      if (session.empty()) throw api::InputError("session", session, "a session id is required");
      if (!std::isfinite(req.rate) || req.rate < 0) {
        throw api::InputError("rate", std::to_string(req.rate),
                              "must be 0 (as fast as possible) or positive (1 = real time)");
      }
      devices::Playback p{session, source, req.rate, devices::open_source(source)};
      const int ahead = player.enqueue(std::move(p));
      if (ahead < 0) {
        field = "session";
        message = "playback queue full (devices.max_queue = " +
                  std::to_string(ctx.config().get_int("devices.max_queue")) +
                  ") or pbd-devices stopping";
      } else {
        rep.status = 0;
        message =
            ahead == 0 ? "playback started" : "playback queued behind " + std::to_string(ahead);
      }
    } catch (const bundle::BundleError& e) {
      field = e.field().empty() ? "source" : "source:" + e.file() + ":" + e.field();
      message = std::string("bad bundle: ") + e.what();
    } catch (const api::InputError& e) {
      field = e.field();
      message = e.what();
    } catch (const std::exception& e) {
      field = "source";
      message = std::string("cannot open the source: ") + e.what();
    }
    if (rep.status != 0) ctx.log().warn("play {} from '{}' rejected: {}", session, source, message);
    rep.message = message.data();
    rep.field = field.data();
  }
};

}  // namespace

int main(int argc, char** argv) {
  std::unique_ptr<Devices>
      devices;  // its DDS entities die with the participant, inside run_service
  return common::run_service(argc, argv, "devices", [&devices](common::ServiceContext& ctx) {
    devices = std::make_unique<Devices>(ctx);
    Devices* d = devices.get();
    ctx.watch_count("play replies written before the requester's reader was matched",
                    [d] { return d->replier.unmatched_replies(); });
    ctx.on_condition(d->replier.condition(), [d, &ctx] {
      d->replier.serve([d, &ctx](const auto& req, auto& rep) { d->answer(ctx, req, rep); });
    });
    ctx.on_drain([d] { d->player.stop(); });
  });
}
