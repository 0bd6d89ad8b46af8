#include "object_library.hpp"

#include <algorithm>
#include <map>
#include <optional>

#include "pbd/perception/objects/object_localisation.hpp"
#include "pbd/perception/scene/evaluation.hpp"
#include "pbd/perception/scene/pipeline.hpp"
#include "pbd/sim/stereo/stereo_renderer.hpp"
#include "pbd/sim/stereo/stereo_scene.hpp"

namespace pbd::perception_service {

perception::ObjectLibrary render_object_library(const api::StereoRig& rig,
                                                const api::ObjectCatalog& catalog,
                                                const RenderedLibraryOptions& o,
                                                const std::vector<std::string>& exclude) {
  const sim::StereoRenderer renderer(rig, catalog);
  sim::SceneSamplerOptions sampler;
  sampler.occluder_probability = 0;
  perception::PipelineOptions po;
  po.depth = o.attention.depth;
  po.table = o.attention.table;
  po.update_map = false;
  perception::StereoPipeline pipeline(rig, po);
  const perception::TemplateMatcher matcher(catalog.objects, o.attention.templates);
  std::vector<std::string> names;
  for (const auto& t : catalog.objects) names.push_back(t.name);
  perception::ObjectLocalisationOptions fit;
  fit.max_template_points = o.attention.max_template_points;
  fit.min_height_m = o.attention.table.min_height_m;
  std::map<std::string, int> shaped;  // views with a shape histogram, per label
  std::vector<api::ImageRgb8> images;
  std::vector<perception::TrainingView> views;
  images.reserve(static_cast<std::size_t>(std::max(0, o.scenes)));
  for (int i = 0; i < o.scenes; ++i) {
    const std::uint64_t seed = o.first_seed + static_cast<std::uint64_t>(i);
    const auto scene = sim::sample_scene(catalog, seed, sampler);
    auto frame = renderer.render(scene, seed);
    std::optional<api::Result<perception::FrameResult, perception::FrameError>> stereo;
    for (std::size_t k = 0; k < scene.objects.size(); ++k) {
      const auto id = static_cast<std::uint16_t>(sim::kFirstObjectId + k);
      if (std::count(frame.ids.data.begin(), frame.ids.data.end(), id) < o.min_pixels) continue;
      perception::TrainingView v{images.size(),
                                 perception::label_mask(frame.ids, id),
                                 catalog.objects[scene.objects[k].model].name,
                                 {},
                                 {}};
      if (shaped[v.label] < o.shape_views_per_label) {
        if (!stereo) stereo = pipeline.process(frame.left, frame.right);
        if (*stereo) {
          v.shape_histogram = perception::mask_shape_histogram(
              matcher, v.mask, stereo->value().scene, stereo->value().cloud, rig, fit);
          if (!v.shape_histogram.empty()) v.shape_templates = names, ++shaped[v.label];
        }
      }
      views.push_back(std::move(v));
    }
    images.push_back(std::move(frame.left));
  }
  std::vector<const api::ImageRgb8*> ptrs;
  for (const auto& im : images) ptrs.push_back(&im);
  return perception::train_object_library(ptrs, views, o.library, exclude);
}

}  // namespace pbd::perception_service
