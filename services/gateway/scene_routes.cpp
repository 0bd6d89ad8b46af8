#include "scene_routes.hpp"

namespace pbd::gateway {

void SceneRoutes::get_scene(const httplib::Request&, httplib::Response& res) {
  const auto scene = ctx_.backends.scene->get("current");
  if (!scene) throw HttpError{404, "not_found", "pbd-perception has published no scene yet", ""};
  send_json(res, 200, scene->doc);
}

}  // namespace pbd::gateway
