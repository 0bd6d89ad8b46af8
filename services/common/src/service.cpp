#include "pbd/common/service.hpp"

#include <pthread.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <optional>
#include <thread>

#include "pbd/api/version.hpp"
#include "pbd/common/logging.hpp"
#include "pbd/common/msgs.hpp"
#include "pbd/common/request_reply.hpp"

namespace pbd::common {

namespace {

using PingReplier = dds::Replier<pbd_msgs_srv_dds__Ping_Request_, pbd_msgs_srv_dds__Ping_Response_>;

std::string host_name() {
  char buf[256] = {};
  if (gethostname(buf, sizeof buf - 1) != 0) return "unknown";
  return buf;
}

// Waits for SIGINT/SIGTERM on its own thread (the signals are blocked in
// every other thread, Cyclone's included) and wakes the service loop through
// a guard condition: nothing runs in a signal handler. SIGUSR1, blocked
// too, is only the destructor's way to end the wait.
class SignalWatcher {
 public:
  explicit SignalWatcher(const dds::GuardCondition& guard, spdlog::logger& log)
      : thread_([this, &guard, &log] {
          sigset_t set = stop_signals();
          int sig = 0;
          while (sigwait(&set, &sig) == 0) {
            if (sig == SIGUSR1 || exiting_.load()) return;
            log.info("received {}, stopping", sig == SIGINT ? "SIGINT" : "SIGTERM");
            guard.trigger();
          }
        }) {}
  SignalWatcher(const SignalWatcher&) = delete;
  SignalWatcher& operator=(const SignalWatcher&) = delete;
  SignalWatcher(SignalWatcher&&) = delete;
  SignalWatcher& operator=(SignalWatcher&&) = delete;
  ~SignalWatcher() {
    exiting_.store(true);
    pthread_kill(thread_.native_handle(), SIGUSR1);
    thread_.join();
  }

  static sigset_t stop_signals() {
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    sigaddset(&set, SIGUSR1);
    return set;
  }

 private:
  std::atomic<bool> exiting_{false};
  std::thread thread_;
};

void publish(const dds::Writer<pbd_msgs_msg_dds__ServiceHealth_>& writer,
             const api::ServiceHealth& health) {
  pbd_msgs_msg_dds__ServiceHealth_ msg{};
  to_msg(health, msg);
  writer.write(msg);
}

// A startup failure is one line (a container's last log line, a health
// check's message): libraries' messages (libpq's, for one) may span several.
std::string one_line(std::string text) {
  while (!text.empty() && (text.back() == '\n' || text.back() == '\t' || text.back() == ' '))
    text.pop_back();
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    if (c == '\n' || c == '\r' || c == '\t') {
      if (!out.empty() && out.back() != ' ') out += ' ';
    } else {
      out += c;
    }
  }
  return out;
}

// Tokens of the service loop's waitset: 0 is the stop guard, handler i gets
// kFirstHandlerToken + i.
constexpr dds_attach_t kStopToken = 0;
constexpr dds_attach_t kFirstHandlerToken = 1;

}  // namespace

ServiceContext::ServiceContext(std::string name, const Config& config,
                               std::shared_ptr<spdlog::logger> log, dds::Participant& participant)
    : name_(std::move(name)),
      config_(config),
      log_(std::move(log)),
      participant_(participant),
      started_(std::chrono::steady_clock::now()) {
  health_.service = name_;
  health_.version = api::kVersion;
  health_.pid = static_cast<std::int32_t>(getpid());
  health_.host = host_name();
}

void ServiceContext::on_condition(const dds::Entity& condition, std::function<void()> handler) {
  handlers_.push_back({&condition, std::move(handler)});
}

void ServiceContext::on_drain(std::function<void()> drain) { drains_.push_back(std::move(drain)); }

void ServiceContext::set_degraded(const std::string& error) {
  std::lock_guard lock(mu_);
  health_.state = api::ServiceState::kDegraded;
  health_.last_error = error;
}

void ServiceContext::set_ready() { set_state(api::ServiceState::kReady); }

void ServiceContext::watch_count(std::string what, std::function<std::uint64_t()> count) {
  watches_.push_back({std::move(what), std::move(count), 0});
}

void ServiceContext::check_counts() {
  for (auto& w : watches_) {
    const std::uint64_t n = w.count();
    if (n <= w.last) continue;
    w.last = n;
    const std::string msg = w.what + ": " + std::to_string(n);
    log_->warn("{}", msg);
    std::lock_guard lock(mu_);
    health_.last_error = msg;
  }
}

void ServiceContext::set_state(api::ServiceState state) {
  std::lock_guard lock(mu_);
  health_.state = state;
}

api::ServiceHealth ServiceContext::health() const {
  std::lock_guard lock(mu_);
  api::ServiceHealth h = health_;
  h.uptime_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
  return h;
}

ProbeResult probe_service(dds::Participant& participant, const std::string& name,
                          const std::string& host, std::chrono::milliseconds timeout) {
  using Clock = std::chrono::steady_clock;
  const auto deadline = Clock::now() + timeout;
  const auto left = [&] {
    return std::max(std::chrono::milliseconds(0),
                    std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()));
  };
  dds::Topic<pbd_msgs_msg_dds__ServiceHealth_> topic(participant, kHealthTopic);
  dds::Reader<pbd_msgs_msg_dds__ServiceHealth_> beats(participant, topic, dds::Qos::state());
  dds::Requester<pbd_msgs_srv_dds__Ping_Request_, pbd_msgs_srv_dds__Ping_Response_> ping(
      participant, ping_service_name(name));
  const std::string where = host.empty() ? "" : " on host " + host;
  const auto secs = std::to_string(timeout.count() / 1000.0).substr(0, 4) + " s";
  if (!ping.wait_for_service(left())) {
    return {false, "no " + name + " service answers on DDS domain " +
                       std::to_string(participant.domain()) + " within " + secs};
  }
  pbd_msgs_srv_dds__Ping_Request_ rq{};
  auto reply = ping.call(rq, left());
  if (!reply) return {false, reply.error().message};

  std::optional<api::ServiceHealth> newest;
  while (Clock::now() < deadline) {
    beats.take_each(
        [&](const pbd_msgs_msg_dds__ServiceHealth_& msg, const dds_sample_info_t& info) {
          if (!info.valid_data || msg.service == nullptr || name != msg.service) return;
          auto h = from_msg(msg);
          if (h && (host.empty() || h->host == host)) newest = std::move(*h);
        });
    if (newest && newest->state == api::ServiceState::kReady) return {true, "ready"};
    dds_sleepfor(DDS_MSECS(20));
  }
  if (!newest) return {false, "no heartbeat from " + name + where + " within " + secs};
  std::string msg(api::to_string(newest->state));
  if (!newest->last_error.empty()) msg += ": " + newest->last_error;
  return {false, msg};
}

int run_service(int argc, char** argv, const std::string& name,
                const std::function<void(ServiceContext&)>& setup) {
  const std::string prog = "pbd-" + name;
  // Block the stop signals before any thread exists so that every thread
  // (ours, Cyclone's, httplib's) inherits the mask and only SignalWatcher
  // sees them.
  sigset_t stop = SignalWatcher::stop_signals();
  pthread_sigmask(SIG_BLOCK, &stop, nullptr);

  CLI::App app(prog + ": pbd " + name + " service");
  std::string config_file;
  std::optional<std::string> log_format;
  bool print_config = false;
  bool health_check = false;
  double health_timeout_s = 5.0;
  app.add_option("--config", config_file,
                 "YAML config file (default: $PBD_CONFIG, else built-in defaults)");
  app.add_option("--log-format", log_format,
                 "log line format: text or json (overrides log.format)");
  app.add_flag("--print-config", print_config, "print the effective configuration and exit");
  app.add_flag(
      "--health-check", health_check,
      "ask the running service on this host over DDS whether it is ready; exit 0 if so, else 1");
  app.add_option("--health-timeout", health_timeout_s, "seconds --health-check waits for an answer")
      ->check(CLI::PositiveNumber);
  app.set_version_flag("--version", std::string(api::kVersion));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kExitOk : kExitUsage;
  }

  std::optional<Config> config;
  try {
    std::optional<std::filesystem::path> file;
    if (!config_file.empty()) {
      file = config_file;
    } else if (const char* env = std::getenv("PBD_CONFIG"); env != nullptr && *env != '\0') {
      file = env;
    }
    EnvLookup env = process_env();
    if (log_format) {
      env = [base = env, fmt = *log_format](const std::string& n) -> std::optional<std::string> {
        return n == env_name("log.format") ? std::optional<std::string>(fmt) : base(n);
      };
    }
    config = Config::load(file, env);
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "%s: config error: %s\n", prog.c_str(), e.what());
    return kExitConfig;
  }
  if (print_config) {
    std::cout << config->describe();
    return kExitOk;
  }
  if (health_check) {
    // One line and 0/1, nothing else: the output of a container health check.
    try {
      dds::Participant participant(static_cast<std::uint32_t>(config->get_int("dds.domain")));
      const auto timeout =
          std::chrono::milliseconds(static_cast<std::int64_t>(health_timeout_s * 1000));
      const ProbeResult r = probe_service(participant, name, host_name(), timeout);
      std::printf("%s: %s\n", prog.c_str(), r.message.c_str());
      return r.healthy ? kExitOk : 1;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s: health check: %s\n", prog.c_str(), e.what());
      return 1;
    }
  }

  auto log = make_logger(prog, config->get_string("log.format"), config->get_string("log.level"));
  const auto fatal = [&](ExitCode code, const std::string& what) {
    log->critical("{}", one_line(what));
    log->flush();
    return static_cast<int>(code);
  };

  // Cyclone's own log lines go to our log. Until the participant exists its
  // errors are left out: the one fatal line below already carries them.
  auto joined = std::make_shared<std::atomic<bool>>(false);
  dds::set_cyclone_log_sink([log, joined](std::uint32_t prio, const std::string& msg) {
    if ((prio & (DDS_LC_ERROR | DDS_LC_FATAL)) == 0) {
      log->warn("cyclonedds: {}", msg);
    } else if (joined->load()) {
      log->error("cyclonedds: {}", msg);
    }
  });
  try {
    const auto domain = static_cast<std::uint32_t>(config->get_int("dds.domain"));
    std::optional<dds::Participant> participant;
    try {
      participant.emplace(domain);
      joined->store(true);
    } catch (const dds::DdsError& e) {
      return fatal(kExitDds, e.what());
    }
    ServiceContext ctx(name, *config, log, *participant);

    const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(config->get_double("health.period_s")));
    const auto lease = std::chrono::duration_cast<std::chrono::milliseconds>(
        std::chrono::duration<double>(config->get_double("health.lease_s")));
    dds::Topic<pbd_msgs_msg_dds__ServiceHealth_> health_topic(*participant, kHealthTopic);
    dds::Writer<pbd_msgs_msg_dds__ServiceHealth_> health_writer(*participant, health_topic,
                                                                dds::Qos::liveliness(lease));
    std::uint64_t sequence = 0;
    const auto beat = [&] {
      ctx.check_counts();
      api::ServiceHealth h = ctx.health();
      h.sequence = sequence++;
      publish(health_writer, h);
    };
    beat();  // starting

    // Ping is answered on Cyclone's receive thread: it only echoes, and a
    // probe should not wait behind the service's own work.
    PingReplier ping(*participant, ping_service_name(name));
    ping.serve_on_arrival(
        [&name](const pbd_msgs_srv_dds__Ping_Request_& req, pbd_msgs_srv_dds__Ping_Response_& rep) {
          rep.payload = req.payload;  // shallow: written before `req` is returned
          rep.responder = const_cast<char*>(name.c_str());
        });
    ctx.watch_count("ping replies written before the prober's reader was matched",
                    [&ping] { return ping.unmatched_replies(); });
    ctx.watch_count("ping replies that could not be written",
                    [&ping] { return ping.failed_replies(); });
    dds::GuardCondition stop_guard(*participant);
    dds::WaitSet waitset(*participant);
    waitset.attach(stop_guard, kStopToken);

    try {
      setup(ctx);
    } catch (const StartupError& e) {
      return fatal(kExitStartup, e.what());
    } catch (const api::InputError& e) {
      return fatal(kExitConfig, e.what());
    }
    for (std::size_t i = 0; i < ctx.handlers_.size(); ++i) {
      waitset.attach(*ctx.handlers_[i].condition,
                     kFirstHandlerToken + static_cast<dds_attach_t>(i));
    }

    SignalWatcher signals(stop_guard, *log);
    ctx.set_state(api::ServiceState::kReady);
    log->info("ready on DDS domain {} (pid {}, version {})", domain, getpid(), api::kVersion);
    beat();

    auto next_beat = std::chrono::steady_clock::now() + period;
    bool stopping = false;
    while (!stopping) {
      for (dds_attach_t token : waitset.wait(next_beat - std::chrono::steady_clock::now())) {
        if (token == kStopToken) {
          stopping = true;
        } else {
          // A failing handler degrades the service; it does not end it.
          try {
            ctx.handlers_[static_cast<std::size_t>(token - kFirstHandlerToken)].fn();
          } catch (const std::exception& e) {
            log->error("{}", e.what());
            ctx.set_degraded(e.what());
          }
        }
      }
      const auto now = std::chrono::steady_clock::now();
      if (now >= next_beat) {
        beat();
        next_beat += period;
        // After a stall, beat again one period from now rather than in a burst.
        if (next_beat <= now) next_beat = now + period;
      }
    }

    ctx.set_state(api::ServiceState::kStopping);
    beat();
    for (auto& drain : ctx.drains_) drain();
    beat();
    log->info("stopped");
    return kExitOk;
  } catch (const std::exception& e) {
    return fatal(kExitRuntime, std::string("unexpected error: ") + e.what());
  }
}

}  // namespace pbd::common
