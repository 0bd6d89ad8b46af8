#pragma once

// The plans: POST /v1/tasks (a stored or inline task model and a scene,
// checked here and planned by pbd-motion) and GET /v1/plans/{id}.

#include <nlohmann/json.hpp>

#include "http_context.hpp"

namespace pbd::gateway {

/// The task and plan routes' handlers.
class PlanRoutes {
 public:
  /// `ctx` must outlive this.
  explicit PlanRoutes(HttpContext& ctx) : ctx_(ctx) {}

  /// POST /v1/tasks: answers 201 with the planned PlanResource, or the
  /// error pbd-motion's reply (or its absence) stands for.
  void post_task(const httplib::Request& req, httplib::Response& res);
  /// GET /v1/plans/{id}: the plan board's latest document, with links.
  void get_plan(const httplib::Request& req, httplib::Response& res);

 private:
  /// The TaskRequest for pbd-motion from a POST /v1/tasks body; throws
  /// HttpError naming the field that is wrong.
  nlohmann::json task_request(const nlohmann::json& body);
  /// The model part of task_request(): a stored model's id (and version),
  /// checked against the store, or an inline task model.
  void add_model(const nlohmann::json& body, nlohmann::json& request);
  /// Asks pbd-motion to plan `request` under a new plan id; keeps the plan
  /// board up to date and answers 201, or throws HttpError.
  void plan(const nlohmann::json& request, httplib::Response& res);

  HttpContext& ctx_;
};

}  // namespace pbd::gateway
