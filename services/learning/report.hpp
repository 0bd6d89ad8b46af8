#pragma once

// The job report: <job_dir>/report.html, one self-contained page a person
// reads (served by the gateway at GET /v1/jobs/{id}/report): the learned
// task in words (Ekvall & Kragic Table I style), the hand actions with
// their attribute priorities (Ogawara et al. Table 1), the objects with
// their hue and shape histograms, and each attention point with the
// pictures pbd-perception wrote for it (frame, mask, hue, CCH, shape, vote
// matrix, the octomap at that moment). The gateway adds the plans made from
// the model when it serves the page (services/gateway/plan_report.hpp). No
// DDS here.

#include <map>
#include <string>
#include <vector>

#include "job.hpp"
#include "pbd/api/task_model.hpp"
#include "pbd/learning/session/session.hpp"

namespace pbd::learning_service {

/// Writes <job.job_dir>/report.html atomically. `pictures` are the files
/// perception listed per AP index (absolute, or relative to job_dir);
/// `notes` what it said about an AP where it had no object. Throws
/// std::runtime_error naming the file when it cannot be written.
void write_report(const Job& job, const api::TaskModel& model,
                  const std::vector<learning::AttentionRequest>& aps,
                  const std::map<int, std::vector<std::string>>& pictures,
                  const std::map<int, std::string>& notes);

}  // namespace pbd::learning_service
