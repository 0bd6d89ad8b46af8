// pbd-learning: learns task models from demonstrations. On start_job it has
// pbd-devices play the bundle, spots the gestures of both hands online,
// recognises each grasp's robot grasp from the fingertip tracker,
// sends an attention point to pbd-perception before each grasp, attaches
// the object models that come back, abstracts the task and stores it
// (store.url); progress on rt/pbd/jobs, a report in <job_dir>/report.html.
// The work is in job_runner.cpp and job_steps.cpp; this file is the
// service glue.

#include <filesystem>

#include "job_runner.hpp"
#include "pbd/api/objects.hpp"
#include "pbd/common/msgs.hpp"
#include "pbd/common/request_reply.hpp"
#include "pbd/common/service.hpp"

namespace {

namespace dds = pbd::common::dds;
namespace ls = pbd::learning_service;
using StartJobReplier =
    dds::Replier<pbd_msgs_srv_dds__StartJob_Request_, pbd_msgs_srv_dds__StartJob_Response_>;
using pbd::common::Config;

/// The gesture spotter of learning.spotter_file (default
/// <data>/models/spotter.hmm); `file` gets the path.
pbd::learning::SpotterModel load_spotter(const Config& cfg, std::string& file) {
  file = cfg.get_string("learning.spotter_file");
  if (file.empty()) file = pbd::api::default_data_dir() + "/models/spotter.hmm";
  try {
    return pbd::learning::load_spotter(file);
  } catch (const pbd::api::InputError& e) {
    throw pbd::common::StartupError("cannot load the gesture spotter (learning.spotter_file) " +
                                    file + ": " + e.what());
  }
}

/// The grasp recogniser of learning.grasp_file (default
/// <data>/models/grasp.json); `file` gets the path.
std::optional<pbd::learning::GraspRecognizer> load_grasps(const Config& cfg, std::string& file) {
  file = cfg.get_string("learning.grasp_file");
  if (file.empty()) file = pbd::api::default_data_dir() + "/models/grasp.json";
  try {
    return pbd::learning::GraspRecognizer::load(file);
  } catch (const pbd::api::InputError& e) {
    throw pbd::common::StartupError("cannot load the grasp recogniser (learning.grasp_file) " +
                                    file + ": " + e.what());
  }
}

std::unique_ptr<pbd::store::ModelStore> open_model_store(const Config& cfg) {
  try {
    return pbd::store::open_store(cfg.get_string("store.url"));
  } catch (const std::exception& e) {
    throw pbd::common::StartupError(std::string("cannot open the model store (store.url): ") +
                                    e.what());
  }
}

ls::RunnerSettings runner_settings(const Config& cfg) {
  ls::RunnerSettings settings;
  settings.latency_frames = static_cast<int>(cfg.get_int("learning.latency_frames"));
  settings.grasp_lead_s = cfg.get_double("learning.grasp_lead_s");
  settings.hand_calibration_s = cfg.get_double("learning.hand_calibration_s");
  settings.stream_timeout_s = cfg.get_double("learning.stream_timeout_s");
  settings.start_timeout_s = cfg.get_double("learning.start_timeout_s");
  settings.report_timeout_s = cfg.get_double("learning.report_timeout_s");
  settings.play_timeout_s = cfg.get_double("learning.play_timeout_s");
  settings.max_attempts = static_cast<int>(cfg.get_int("learning.max_attempts"));
  settings.max_queue = static_cast<std::size_t>(cfg.get_int("learning.max_queue"));
  return settings;
}

/// The job a start_job request asks for.
ls::Job job_of(const pbd_msgs_srv_dds__StartJob_Request_& req) {
  ls::Job job;
  job.id = pbd::common::str(req.job_id);
  job.bundle_path = pbd::common::str(req.bundle_path);
  job.job_dir = pbd::common::str(req.job_dir);
  job.rate = req.rate;
  return job;
}

/// Why start_job refuses `job` before the queue sees it (empty: it does
/// not), with the field it is about in `field`.
std::string refusal(const ls::Job& job, std::string& field) {
  std::error_code ec;
  if (!ls::valid_job_id(job.id)) {
    field = "job_id";
    return "job id '" + job.id + "' is not 1-64 characters of [A-Za-z0-9_.-]";
  }
  if (job.bundle_path.empty()) {
    field = "bundle_path";
    return "no bundle given";
  }
  if (job.job_dir.empty() || !std::filesystem::is_directory(job.job_dir, ec)) {
    field = "job_dir";
    return "job directory '" + job.job_dir + "' does not exist";
  }
  if (!(job.rate >= 0 && job.rate <= 1000)) {
    field = "rate";
    return "rate must be in [0, 1000] (0: as fast as possible)";
  }
  return {};
}

}  // namespace

int main(int argc, char** argv) {
  // Outlive run_service(): the waitset refers to the replier's condition.
  struct State {
    std::unique_ptr<ls::JobRunner> runner;
    std::unique_ptr<StartJobReplier> start_job;
    std::string reply_message, reply_field;
  } st;

  return pbd::common::run_service(argc, argv, "learning", [&st](pbd::common::ServiceContext& ctx) {
    const auto& cfg = ctx.config();
    std::string spotter_file, grasp_file;
    pbd::learning::SpotterModel spotter = load_spotter(cfg, spotter_file);
    std::optional<pbd::learning::GraspRecognizer> grasps = load_grasps(cfg, grasp_file);
    std::unique_ptr<pbd::store::ModelStore> store = open_model_store(cfg);
    ctx.log().info("spotter {} ({} primitives); grasp recogniser {}; store {}", spotter_file,
                   spotter.primitives.size(), grasp_file, store->describe());
    const ls::RunnerSettings settings = runner_settings(cfg);
    st.runner =
        std::make_unique<ls::JobRunner>(ctx.participant(), ctx.log_ptr(), std::move(spotter),
                                        std::move(grasps), std::move(store), settings);
    const std::filesystem::path jobs_dir = cfg.get_string("jobs.dir");
    st.runner->recover(jobs_dir);
    st.runner->start();

    st.start_job =
        std::make_unique<StartJobReplier>(ctx.participant(), pbd::common::kStartJobService);
    ctx.watch_count("start_job replies written before the requester's reader was matched", [&st] {
      return st.start_job ? st.start_job->unmatched_replies() : 0;
    });  // (reset by the drain)
    ctx.on_condition(st.start_job->condition(), [&st, &ctx] {
      st.start_job->serve([&](const pbd_msgs_srv_dds__StartJob_Request_& req,
                              pbd_msgs_srv_dds__StartJob_Response_& rep) {
        ls::Job job = job_of(req);
        st.reply_field.clear();
        st.reply_message = refusal(job, st.reply_field);
        if (st.reply_message.empty())
          st.reply_message = st.runner->submit(std::move(job), st.reply_field);
        rep.status = st.reply_message.empty() ? 0 : 1;
        if (!st.reply_message.empty()) ctx.log().warn("start_job refused: {}", st.reply_message);
        rep.message = const_cast<char*>(st.reply_message.c_str());
        rep.field = const_cast<char*>(st.reply_field.c_str());
      });
    });
    // Its DDS entities go while the participant is still there.
    ctx.on_drain([&st] {
      st.runner->stop();
      st.start_job.reset();
      st.runner.reset();
    });
  });
}
