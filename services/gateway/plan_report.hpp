#pragma once

// The plans section the gateway adds to a job's report when it serves it:
// every plan pbd-motion made from the job's learned model (as the gateway
// has them, GET /v1/plans/{id}), with its binding, the motions of each
// action, the attributes dropped and why, and the execution check with a
// picture. The report itself is written by pbd-learning before any plan
// exists; plans come later, from other requests. No HTTP or DDS here.

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace pbd::gateway {

/// Plan documents (the Plan resource of api/openapi.yaml: {id, state,
/// plan, error, ...}) whose plan was made from model `model_id` version
/// `version`, oldest id first.
[[nodiscard]] std::vector<nlohmann::json> plans_of_model(
    const std::vector<nlohmann::json>& plan_docs, const std::string& model_id, int version);

/// An HTML section ("<h2>Plans …</h2>" and one block per plan) for
/// `plans` (Plan resources as from plans_of_model()); says so when there
/// is none. Every text from the documents is escaped.
[[nodiscard]] std::string plans_section_html(const std::vector<nlohmann::json>& plans);

/// `page` with `section` inserted before its last "</body>" (appended when
/// there is none).
[[nodiscard]] std::string insert_before_body_end(std::string page, const std::string& section);

}  // namespace pbd::gateway
