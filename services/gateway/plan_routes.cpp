#include "plan_routes.hpp"

#include <limits>
#include <optional>

#include "pbd/api/error.hpp"
#include "pbd/api/model_json.hpp"

namespace pbd::gateway {

using nlohmann::json;

namespace {

json with_plan_links(json plan) {
  plan["links"] = {{"self", "/v1/plans/" + plan.at("id").get<std::string>()}};
  return plan;
}

/// Reads a JSON request body (bounded by gateway.body_limit_bytes before
/// routing); a syntax error is a 400 on "body".
json json_body(const httplib::Request& req) {
  const std::string type = req.get_header_value("Content-Type");
  if (type.rfind("application/json", 0) != 0) {
    throw HttpError{415, "unsupported_media_type",
                    "send 'Content-Type: application/json', not '" + type + "'", "Content-Type"};
  }
  try {
    return json::parse(req.body);
  } catch (const json::parse_error& e) {
    throw HttpError{400, "bad_request", std::string("the body is not JSON: ") + e.what(), "body"};
  }
}

/// The scene part of a TaskRequest: "current" or a scene description.
json request_scene(const json& body) {
  if (!body.contains("scene"))
    throw HttpError{400, "bad_request", "scene is missing: \"current\" or a scene description",
                    "scene"};
  const auto& scene = body.at("scene");
  if (scene.is_string()) {
    if (scene != "current")
      throw HttpError{400, "bad_request", "scene must be \"current\" or a scene description",
                      "scene"};
    return "current";
  }
  try {
    return api::to_json(api::scene_from_json(scene, "scene"));
  } catch (const api::InputError& e) {
    throw HttpError{400, "bad_scene", e.what(), e.field().empty() ? "scene" : e.field()};
  }
}

}  // namespace

void PlanRoutes::add_model(const json& body, json& request) {
  if (!body.contains("model_id")) {
    if (body.contains("version"))
      throw HttpError{400, "bad_request", "version goes with model_id only", "version"};
    try {
      request["model"] = api::to_json(api::task_model_from_json(body.at("model")));
    } catch (const api::InputError& e) {
      // A whole-document error of the model ("(document)") is the field "model".
      const api::InputError in_request = e.prefixed("model");
      throw HttpError{400, "bad_model", in_request.what(), in_request.field()};
    }
    return;
  }
  const auto& id = body.at("model_id");
  if (!id.is_string() || id.get<std::string>().empty()) {
    throw HttpError{400, "bad_request", "model_id must be a non-empty string", "model_id"};
  }
  std::optional<int> version;
  if (body.contains("version")) {
    const auto& v = body.at("version");
    // get<int>() of a larger integer would wrap: the range is checked first.
    if (!v.is_number_integer() || v.get<long long>() < 1 ||
        v.get<long long>() > std::numeric_limits<int>::max()) {
      throw HttpError{400, "bad_request", "version must be a positive integer", "version"};
    }
    version = v.get<int>();
  }
  // The gateway reads the same store motion does: an unknown model is
  // told here, without a round trip.
  auto got = ctx_.model_store()->get(id.get<std::string>(), version);
  if (!got) {
    throw HttpError{400, "unknown_model", got.error().message,
                    got.error().field == "version" ? "version" : "model_id"};
  }
  request["model_id"] = id;
  if (version) request["version"] = *version;
}

json PlanRoutes::task_request(const json& body) {
  if (!body.is_object())
    throw HttpError{400, "bad_request", "the body must be a JSON object", "body"};
  for (const auto& [k, v] : body.items()) {
    if (k != "model_id" && k != "version" && k != "model" && k != "scene") {
      throw HttpError{400, "bad_request",
                      "unknown field '" + k + "'; known: model_id, version, model, scene", k};
    }
  }
  if (body.contains("model_id") == body.contains("model")) {
    throw HttpError{400, "bad_request",
                    "give exactly one of model_id (a stored model) and model (a task model)",
                    "model_id"};
  }
  json request;
  add_model(body, request);
  request["scene"] = request_scene(body);
  return request;
}

void PlanRoutes::post_task(const httplib::Request& req, httplib::Response& res) {
  plan(task_request(json_body(req)), res);
}

void PlanRoutes::plan(const json& request, httplib::Response& res) {
  Board& plans = *ctx_.backends.plans;
  const std::string plan_id = new_id("plan");
  plans.put(plan_id, {{"id", plan_id},
                      {"state", "planning"},
                      {"plan", nullptr},
                      {"error", nullptr},
                      {"request", request},
                      {"updated_at", now_utc()}});
  const auto out = ctx_.backends.plan_task(plan_id, request.dump(), ctx_.settings.plan_timeout);
  const auto fail = [&](int status, const std::string& code, const std::string& message,
                        const std::string& field) {
    plans.put(plan_id, {{"id", plan_id},
                        {"state", "failed"},
                        {"plan", nullptr},
                        {"error", error_body(code, message, field).at("error")},
                        {"request", request},
                        {"updated_at", now_utc()}});
    throw HttpError{status, code, message, field};
  };
  switch (out.kind) {
    case CallOutcome::Kind::kOk: {
      json plan = json::parse(out.body, nullptr, false);
      if (plan.is_discarded())
        fail(502, "upstream_error", "pbd-motion answered a plan that is not JSON", "");
      json resource = {{"id", plan_id},    {"state", "planned"}, {"plan", plan},
                       {"error", nullptr}, {"request", request}, {"updated_at", now_utc()}};
      plans.put(plan_id, resource);
      res.set_header("Location", "/v1/plans/" + plan_id);
      send_json(res, 201, with_plan_links(resource));
      return;
    }
    case CallOutcome::Kind::kRejected:
      fail(422, "bad_task", out.message, out.field);
      return;
    case CallOutcome::Kind::kInternal:
      fail(502, "upstream_error", "pbd-motion failed: " + out.message, out.field);
      return;
    case CallOutcome::Kind::kUnavailable:
      fail(503, "unavailable", "pbd-motion is not running: " + out.message, "");
      return;
    case CallOutcome::Kind::kTimeout:
      fail(504, "timeout", out.message, "");
      return;
  }
}

void PlanRoutes::get_plan(const httplib::Request& req, httplib::Response& res) {
  const std::string id = req.matches[1];
  const auto plan = ctx_.backends.plans->get(id);
  if (!plan) throw HttpError{404, "not_found", "no plan '" + id + "'", "id"};
  send_json(res, 200, with_plan_links(plan->doc));
}

}  // namespace pbd::gateway
