#pragma once

// GET /v1/scene: the scene pbd-perception published last.

#include "http_context.hpp"

namespace pbd::gateway {

/// The scene route's handler.
class SceneRoutes {
 public:
  /// `ctx` must outlive this.
  explicit SceneRoutes(HttpContext& ctx) : ctx_(ctx) {}

  /// GET /v1/scene: {"scene", "revision", "received_at"} from the scene
  /// board; 404 before pbd-perception published one.
  void get_scene(const httplib::Request& req, httplib::Response& res);

 private:
  HttpContext& ctx_;
};

}  // namespace pbd::gateway
