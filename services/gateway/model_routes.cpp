#include "model_routes.hpp"

#include <algorithm>
#include <cstdlib>
#include <optional>
#include <set>

#include "pbd/api/model_json.hpp"

namespace pbd::gateway {

using nlohmann::json;

namespace {

json summary_json(const store::ModelSummary& s) {
  return {{"id", s.id},
          {"version", s.version},
          {"name", s.name},
          {"demonstration_id", s.demonstration_id},
          {"created_at", api::format_utc(s.created_at)},
          {"actions", s.actions},
          {"links", {{"self", "/v1/models/" + s.id + "?version=" + std::to_string(s.version)}}}};
}

/// The store filter of GET /v1/models from its query; an unknown or bad
/// parameter is a 400 naming it.
store::ModelFilter model_filter(const httplib::Request& req) {
  static const std::set<std::string> kKnown = {"action",        "object",        "hand",
                                               "created_after", "demonstration", "all_versions",
                                               "limit",         "offset"};
  for (const auto& [k, v] : req.params) {
    if (kKnown.count(k) == 0) {
      throw HttpError{400, "bad_request",
                      "unknown query parameter '" + k +
                          "'; known: action, object, hand, created_after, demonstration, "
                          "all_versions, limit, offset",
                      k};
    }
  }
  store::ModelFilter f;
  f.limit = 100;
  const auto param = [&](const char* k) -> std::optional<std::string> {
    if (!req.has_param(k)) return std::nullopt;
    return req.get_param_value(k);
  };
  if (auto v = param("action")) {
    f.action_symbol = api::action_symbol_from_string(*v);
    if (!f.action_symbol) {
      throw HttpError{400, "bad_request",
                      "action '" + *v +
                          "' is not one of power_grasp, precision_grasp, release, pour, hand_over",
                      "action"};
    }
  }
  if (auto v = param("object")) f.object_label = *v;
  if (auto v = param("hand")) {
    if (*v == "left")
      f.hand = api::ActionHand::kLeft;
    else if (*v == "right")
      f.hand = api::ActionHand::kRight;
    else if (*v == "both")
      f.hand = api::ActionHand::kBoth;
    else
      throw HttpError{400, "bad_request", "hand '" + *v + "' is not one of left, right, both",
                      "hand"};
  }
  if (auto v = param("created_after")) f.created_after = api::parse_utc(*v, "created_after");
  if (auto v = param("demonstration")) f.demonstration = *v;
  if (auto v = param("all_versions")) {
    if (*v != "true" && *v != "false")
      throw HttpError{400, "bad_request", "all_versions must be true or false", "all_versions"};
    f.all_versions = *v == "true";
  }
  const auto count = [&](const char* k, std::size_t lo, std::size_t hi, std::size_t& out) {
    if (auto v = param(k)) {
      char* end = nullptr;
      const long long n = std::strtoll(v->c_str(), &end, 10);
      if (v->empty() || *end != '\0' || n < static_cast<long long>(lo) ||
          n > static_cast<long long>(hi)) {
        throw HttpError{400, "bad_request",
                        std::string(k) + " must be an integer in [" + std::to_string(lo) + ", " +
                            std::to_string(hi) + "], not '" + *v + "'",
                        k};
      }
      out = static_cast<std::size_t>(n);
    }
  };
  count("limit", 1, 1000, f.limit);
  count("offset", 0, 1'000'000'000, f.offset);
  return f;
}

std::optional<int> version_param(const httplib::Request& req) {
  if (!req.has_param("version")) return std::nullopt;
  const std::string v = req.get_param_value("version");
  char* end = nullptr;
  const long n = std::strtol(v.c_str(), &end, 10);
  if (v.empty() || *end != '\0' || n < 1 || n > 1'000'000'000) {
    throw HttpError{400, "bad_request", "version must be a positive integer, not '" + v + "'",
                    "version"};
  }
  return static_cast<int>(n);
}

}  // namespace

void ModelRoutes::list_models(const httplib::Request& req, httplib::Response& res) {
  const store::ModelFilter f = model_filter(req);
  json models = json::array();
  for (const auto& s : ctx_.model_store()->list(f)) models.push_back(summary_json(s));
  send_json(res, 200, {{"models", models}, {"limit", f.limit}, {"offset", f.offset}});
}

std::vector<int> ModelRoutes::stored_versions(const HttpContext::StoreConnection& conn,
                                              const std::string& id) {
  auto& cache = versions_cache_[ctx_.store_slot()];
  // Both before the query: a change in between moves them again.
  const std::uint64_t job_changes =
      ctx_.backends.jobs != nullptr ? ctx_.backends.jobs->changes() : 0;
  const auto token = conn.store->change_token();
  if (token) {
    std::lock_guard lock(cache.mu);
    if (auto it = cache.by_id.find(id); it != cache.by_id.end() && it->second.token == *token &&
                                        it->second.connection == conn.serial &&
                                        it->second.job_changes == job_changes) {
      return it->second.versions;
    }
  }
  store::ModelFilter f;
  f.id = id;
  f.all_versions = true;
  std::vector<int> versions;
  for (const auto& r : conn.store->list(f)) versions.push_back(r.version);
  std::sort(versions.begin(), versions.end());
  if (token) {
    std::lock_guard lock(cache.mu);
    if (cache.by_id.size() > 10000) cache.by_id.clear();
    cache.by_id[id] = {conn.serial, *token, job_changes, versions};
  }
  return versions;
}

void ModelRoutes::get_model(const httplib::Request& req, httplib::Response& res) {
  const std::string id = req.matches[1];
  for (const auto& [k, v] : req.params) {
    if (k != "version")
      throw HttpError{400, "bad_request", "unknown query parameter '" + k + "'; known: version", k};
  }
  const auto version = version_param(req);
  const auto conn = ctx_.store_connection();
  const auto versions = stored_versions(conn, id);
  if (versions.empty()) throw HttpError{404, "not_found", "no model '" + id + "'", "id"};
  int found = versions.back();
  if (version) {
    if (!std::binary_search(versions.begin(), versions.end(), *version)) {
      throw HttpError{404, "not_found",
                      "model '" + id + "' has no version " + std::to_string(*version), "version"};
    }
    found = *version;
  }
  const auto key = std::make_pair(id, found);
  std::shared_ptr<const std::string> text;
  {
    std::lock_guard lock(cache_mu_);
    if (auto it = model_cache_.find(key); it != model_cache_.end()) text = it->second;
  }
  if (!text) {
    auto got = conn.store->get(id, found);
    if (!got) {
      const auto& e = got.error();  // deleted between the two calls
      throw HttpError{404, "not_found", e.message, e.field.empty() ? "id" : e.field};
    }
    text = std::make_shared<const std::string>(api::to_json(got.value()).dump());
    std::lock_guard lock(cache_mu_);
    if (model_cache_bytes_ + text->size() > kModelCacheBytes) {
      model_cache_.clear();
      model_cache_bytes_ = 0;
    }
    if (model_cache_.emplace(key, text).second) model_cache_bytes_ += text->size();
  }
  res.status = 200;
  res.set_content(*text, "application/json");
}

void ModelRoutes::model_versions(const httplib::Request& req, httplib::Response& res) {
  const std::string id = req.matches[1];
  store::ModelFilter f;
  f.id = id;
  f.all_versions = true;
  json versions = json::array();
  for (const auto& s : ctx_.model_store()->list(f)) versions.push_back(summary_json(s));
  if (versions.empty()) throw HttpError{404, "not_found", "no model '" + id + "'", "id"};
  send_json(res, 200, {{"id", id}, {"versions", versions}});
}

}  // namespace pbd::gateway
