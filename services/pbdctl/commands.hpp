#pragma once

// pbdctl's commands (main.cpp reads the command line and calls one): each
// makes its calls through client.hpp and prints a table for people, or the
// gateway's JSON with --json; each returns the exit code or throws Failure.

#include <filesystem>
#include <string>

#include "client.hpp"

namespace pbd::pbdctl {

/// `pbdctl health`: every service's state; kNotOk unless all are up.
int health(const Options& o);

/// `pbdctl submit`: uploads a bundle directory (tarred here) or .tar and,
/// unless `no_wait`, follows the job to its end; kNotOk when it failed.
int submit(const Options& o, const std::filesystem::path& input, double rate, bool rate_given,
           bool no_wait);

/// `pbdctl jobs show ID`.
int jobs_show(const Options& o, const std::string& id);

/// The filters of `pbdctl models list` (empty, 0 or -1: not given).
struct ListFilters {
  std::string action, object, hand, created_after, demonstration;  ///< query values
  bool all_versions = false;  ///< every version, not only the latest
  int limit = 0;              ///< at most this many
  int offset = -1;            ///< skip this many
};

/// `pbdctl models list`.
int models_list(const Options& o, const ListFilters& f);

/// `pbdctl models show ID [--version N]` (0: the latest): the hand
/// actions as a table and the task in words.
int models_show(const Options& o, const std::string& id, int version);

/// `pbdctl models versions ID`.
int models_versions(const Options& o, const std::string& id);

/// `pbdctl task run`: a stored model (`model_id`, `version` 0 for the
/// latest) or a model file, in `scene` ("current" or a scene file).
int task_run(const Options& o, const std::string& model_id, int version,
             const std::string& model_file, const std::string& scene);

/// `pbdctl plan show ID`.
int plan_show(const Options& o, const std::string& id);

}  // namespace pbd::pbdctl
