#include "pbd/common/config.hpp"

#include <yaml-cpp/yaml.h>

#include <cctype>
#include <charconv>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace pbd::common {

namespace {

ConfigKey int_key(std::string key, std::string def, std::string doc, double min, double max) {
  return {std::move(key), ConfigType::kInt, std::move(def), std::move(doc), min, max, {}};
}
ConfigKey double_key(std::string key, std::string def, std::string doc, double min, double max) {
  return {std::move(key), ConfigType::kDouble, std::move(def), std::move(doc), min, max, {}};
}
ConfigKey string_key(std::string key, std::string def, std::string doc,
                     std::vector<std::string> choices = {}) {
  return {std::move(key),    ConfigType::kString, std::move(def), std::move(doc), 0, 0,
          std::move(choices)};
}

const ConfigKey* find_key(std::string_view key) {
  for (const auto& k : config_keys()) {
    if (k.key == key) return &k;
  }
  return nullptr;
}

std::string known_keys() {
  std::string out;
  for (const auto& k : config_keys()) out += (out.empty() ? "" : ", ") + k.key;
  return out;
}

// Checks `text` against the key's type and bounds; throws ConfigError naming
// `where` (file or env variable).
void validate(const ConfigKey& k, const std::string& text, const std::string& where) {
  auto fail = [&](const std::string& why) {
    throw ConfigError(k.key, text, why + " (from " + where + ")");
  };
  switch (k.type) {
    case ConfigType::kInt: {
      std::int64_t v = 0;
      const auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
      if (ec != std::errc() || p != text.data() + text.size()) fail("expected an integer");
      if (static_cast<double>(v) < k.min || static_cast<double>(v) > k.max) {
        std::ostringstream os;
        os << "must be in [" << static_cast<std::int64_t>(k.min) << ", "
           << static_cast<std::int64_t>(k.max) << "]";
        fail(os.str());
      }
      break;
    }
    case ConfigType::kDouble: {
      char* end = nullptr;
      const double v = std::strtod(text.c_str(), &end);
      if (text.empty() || *end != '\0') fail("expected a number");
      if (v < k.min || v > k.max) {
        std::ostringstream os;
        os << "must be in [" << k.min << ", " << k.max << "]";
        fail(os.str());
      }
      break;
    }
    case ConfigType::kString:
      if (!k.choices.empty()) {
        bool ok = false;
        std::string list;
        for (const auto& c : k.choices) {
          ok = ok || c == text;
          list += (list.empty() ? "" : ", ") + c;
        }
        if (!ok) fail("must be one of: " + list);
      }
      break;
  }
}

// Flattens nested YAML maps into dotted keys.
void flatten(const YAML::Node& node, const std::string& prefix, const std::string& file,
             std::map<std::string, std::string>& out) {
  if (!node.IsMap()) {
    throw ConfigError(prefix.empty() ? "config" : prefix, file,
                      "expected a mapping of keys (see docs/configuration.md)");
  }
  for (const auto& kv : node) {
    const std::string name = kv.first.as<std::string>();
    const std::string key = prefix.empty() ? name : std::string(prefix).append(".").append(name);
    const YAML::Node& v = kv.second;
    if (v.IsMap()) {
      flatten(v, key, file, out);
    } else if (v.IsScalar()) {
      if (find_key(key) == nullptr) {
        throw ConfigError(key, v.Scalar(),
                          "unknown key in " + file + " (line " +
                              std::to_string(kv.first.Mark().line + 1) +
                              "); known keys: " + known_keys());
      }
      out[key] = v.Scalar();
    } else {
      throw ConfigError(key, file, "expected a single value, not a list or null");
    }
  }
}

}  // namespace

const std::vector<ConfigKey>& config_keys() {
  static const std::vector<ConfigKey> kKeys = {
      int_key("dds.domain", "0", "DDS domain id every pbd process joins", 0, 232),
      string_key("log.format", "text", "log line format: text, or json (one JSON object a line)",
                 {"text", "json"}),
      string_key("log.level", "info", "lowest level logged",
                 {"trace", "debug", "info", "warn", "error", "critical", "off"}),
      double_key("health.period_s", "0.5", "seconds between two heartbeats of a service", 0.05,
                 10.0),
      double_key("health.lease_s", "1.5", "DDS liveliness lease of the heartbeat writer, seconds",
                 0.1, 60.0),
      string_key("gateway.listen_address", "127.0.0.1", "address the gateway's HTTP server binds"),
      int_key("gateway.listen_port", "8080", "TCP port of the gateway's HTTP server", 1, 65535),
      int_key("gateway.body_limit_bytes", "1048576",
              "largest request body the gateway accepts, bytes (larger: HTTP 413)", 0,
              1024.0 * 1024 * 1024),
      double_key("gateway.down_after_s", "2.0",
                 "a service whose last heartbeat is older than this is reported down, seconds", 0.1,
                 60.0),
      int_key("gateway.threads", "16", "HTTP worker threads of the gateway", 1, 64),
      // Shared by learning (writes), gateway and motion (read).
      string_key("store.url", "sqlite:pbd-models.db",
                 "model store: sqlite:<file>, or postgresql:<libpq connection string>"),
      // Shared by gateway (uploads), learning (reports) and perception (pictures).
      string_key("jobs.dir", "pbd-jobs", "directory of the jobs' bundles, reports and pictures"),
      // gateway keys
      int_key("gateway.upload_limit_bytes", "1073741824",
              "largest demonstration bundle (POST /v1/demonstrations body, and its unpacked size), "
              "bytes; "
              "larger: HTTP 413",
              1024, 1099511627776.0),
      string_key(
          "gateway.auth", "tokens",
          "tokens: bearer tokens from gateway.token_file; off: no authentication (explicitly)",
          {"tokens", "off"}),
      string_key("gateway.token_file", "",
                 "file of '<token> <scope>[,<scope>]' lines (scopes read, submit); empty with auth "
                 "tokens: "
                 "every protected route answers 401"),
      double_key("gateway.start_job_timeout_s", "10",
                 "wait for pbd-learning's start_job reply, seconds", 0.1, 600),
      double_key("gateway.plan_timeout_s", "120", "wait for pbd-motion's plan_task reply, seconds",
                 1, 3600),
      double_key("gateway.job_rate", "0",
                 "default playback rate of a job's bundle: 1 real time, 0 as fast as possible", 0,
                 1000),
      // devices keys
      int_key("devices.max_queue", "8",
              "playbacks that may wait behind the running one (more: the play request is refused)",
              0, 1000),
      // learning keys
      string_key("learning.spotter_file", "",
                 "trained gesture spotter (pbd-eval tasks --save-models); empty: <data "
                 "dir>/models/spotter.hmm"),
      string_key("learning.grasp_file", "",
                 "trained grasp recogniser (pbd-eval grasps --save-model); empty: <data "
                 "dir>/models/grasp.json"),
      double_key("learning.hand_calibration_s", "1.0",
                 "the first this-many seconds of each hand's tracker stream (the open hand) "
                 "calibrate its size for the "
                 "grasp recogniser, s",
                 0.05, 10.0),
      int_key("learning.latency_frames", "30",
              "frames between a gesture's end and the spotter's decision", 1, 3000),
      double_key("learning.grasp_lead_s", "1.5",
                 "an attention point is set this long before each grasp starts (the hand not yet "
                 "over the object), s",
                 0.0, 10.0),
      double_key("learning.stream_timeout_s", "5",
                 "a job fails when no sample of its playback arrives for this long, seconds", 0.5,
                 3600),
      double_key("learning.start_timeout_s", "60",
                 "a job fails when its playback has not started this long after pbd-devices "
                 "accepted it (it plays "
                 "one bundle at a time), seconds",
                 0.5, 3600),
      double_key("learning.report_timeout_s", "30",
                 "how long a job waits for a running perception's next object report, after the "
                 "stream and after each report, seconds "
                 "(a perception that is gone fails the job at once)",
                 0.5, 3600),
      double_key("learning.play_timeout_s", "10",
                 "how long a job waits for pbd-devices to start playing, seconds", 0.5, 600),
      int_key("learning.max_attempts", "3",
              "runs of one job across restarts of pbd-learning before it fails", 1, 100),
      int_key("learning.max_queue", "16", "jobs waiting beyond this are refused", 1, 100000),
      // perception keys
      double_key("perception.ring_buffer_s", "30",
                 "device time of stereo frames kept per session (the ring's size at the stream's "
                 "frame rate), s",
                 0.5, 600),
      double_key("perception.frame_rate_hz", "15",
                 "stereo frame rate the ring is sized for when the manifest gives none (slots = "
                 "ring_buffer_s * rate + 1), Hz",
                 1, 120),
      double_key("perception.ring_buffer_max_mb", "128",
                 "most image memory one session's ring preallocates, MiB", 1, 65536),
      int_key("perception.max_sessions", "4",
              "sessions whose frame buffers are kept (oldest ended dropped first)", 1, 64),
      int_key("perception.ap_frames", "3",
              "frames an attention point analyses (the one just before its stamp and older ones); "
              "the best answer wins",
              1, 10),
      double_key(
          "perception.ap_wait_s", "2",
          "how long an attention point waits for the frame just before its stamp, wall-clock s", 0,
          60),
      double_key("perception.scene_period_s", "1", "device time between two scene updates, s", 0.05,
                 3600),
      string_key("perception.octomap_path", "pbd-octomap.bt",
                 "where the table's octomap is saved (.bt or .ot) for the published scene; empty: "
                 "not saved"),
      // motion keys
      string_key("motion.robot_urdf", "",
                 "robot URDF file; empty: robot/pbd_dual_pa10.urdf of the data folder "
                 "($PBD_DATA_DIR or the source tree's data/)"),
      string_key("motion.robot_srdf", "",
                 "robot SRDF-style file; empty: robot/pbd_dual_pa10.srdf of the data folder"),
      string_key("motion.objects_file", "",
                 "object catalogue; empty: objects/objects.json of the data folder"),
      string_key("motion.planner", "RRTConnect",
                 "OMPL planner of every motion (RRTConnect, RRT, PRM, ...)"),
      double_key("motion.time_budget_s", "1.0",
                 "time budget of each planned motion, s (a task plans tens of motions)", 0.05,
                 60.0),
      string_key("motion.start_state", "home",
                 "SRDF group state every plan starts from (\"home\")"),
      double_key("motion.table_x", "0.75",
                 "table-top centre ahead of the robot's base (base_link x), m", -5.0, 5.0),
      double_key("motion.table_y", "0.0", "table-top centre to the robot's left (base_link y), m",
                 -5.0, 5.0),
      double_key("motion.table_height", "0.75", "table top above the robot's base (base_link z), m",
                 0.0, 3.0),
      double_key("motion.table_yaw", "-1.5707963",
                 "yaw of the task model's table frame in base_link, rad (-pi/2: the robot stands "
                 "where the demonstrator stood)",
                 -6.3, 6.3),
      int_key("motion.queue_limit", "8",
              "plan requests waiting at most; more are answered status 2 (busy)", 1, 1000),
      int_key("motion.max_points", "20", "points kept per trajectory in a plan document (0: all)",
              0, 100000),
      double_key("motion.goal_tolerance_m", "0.03",
                 "horizontal error the execution check accepts per goal, m", 0.001, 1.0),
  };
  return kKeys;
}

std::string env_name(std::string_view key) {
  std::string out = "PBD_";
  for (char c : key)
    out += c == '.' ? '_' : static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

EnvLookup process_env() {
  return [](const std::string& name) -> std::optional<std::string> {
    const char* v = std::getenv(name.c_str());
    if (v == nullptr) return std::nullopt;
    return std::string(v);
  };
}

Config Config::load(const std::optional<std::filesystem::path>& file, const EnvLookup& env) {
  Config cfg;
  for (const auto& k : config_keys()) cfg.values_[k.key] = {k.default_value, "default"};

  if (file) {
    const std::string path = file->string();
    std::ifstream in(*file);
    if (!in)
      throw ConfigError("config", path, "cannot open the config file (missing or unreadable)");
    YAML::Node root;
    try {
      root = YAML::Load(in);
    } catch (const YAML::Exception& e) {
      throw ConfigError("config", path,
                        "malformed YAML at line " + std::to_string(e.mark.line + 1) + ", column " +
                            std::to_string(e.mark.column + 1) + ": " + e.msg);
    }
    std::map<std::string, std::string> flat;
    if (root.IsDefined() && !root.IsNull()) flatten(root, "", path, flat);
    for (const auto& [key, text] : flat) {
      validate(*find_key(key), text, path);
      cfg.values_[key] = {text, path};
    }
  }

  for (const auto& k : config_keys()) {
    const std::string name = env_name(k.key);
    if (auto v = env(name)) {
      validate(k, *v, "environment variable " + name);
      cfg.values_[k.key] = {*v, name};
    }
  }
  return cfg;
}

const Config::Value& Config::find(std::string_view key, ConfigType want) const {
  const ConfigKey* k = find_key(key);
  // Asking for a key that is not in the table, or with the wrong type, is a
  // programming error in pbd, not bad input.
  if (k == nullptr ||
      (k->type != want && !(want == ConfigType::kDouble && k->type == ConfigType::kInt))) {
    std::abort();
  }
  return values_.find(key)->second;
}

std::int64_t Config::get_int(std::string_view key) const {
  return std::stoll(find(key, ConfigType::kInt).text);
}

double Config::get_double(std::string_view key) const {
  return std::strtod(find(key, ConfigType::kDouble).text.c_str(), nullptr);
}

const std::string& Config::get_string(std::string_view key) const {
  return find(key, ConfigType::kString).text;
}

std::string Config::describe() const {
  std::ostringstream os;
  for (const auto& [key, v] : values_) os << key << " = " << v.text << "    # " << v.source << "\n";
  return os.str();
}

}  // namespace pbd::common
