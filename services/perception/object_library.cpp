#include "object_library.hpp"

#include <algorithm>

#include "pbd/perception/evaluation.hpp"
#include "pbd/sim/stereo_renderer.hpp"
#include "pbd/sim/stereo_scene.hpp"

namespace pbd::perception_service {

perception::ObjectLibrary render_object_library(const api::StereoRig& rig, const api::ObjectCatalog& catalog,
                                                const RenderedLibraryOptions& o, const std::vector<std::string>& exclude) {
  const sim::StereoRenderer renderer(rig, catalog);
  sim::SceneSamplerOptions sampler;
  sampler.occluder_probability = 0;
  std::vector<api::ImageRgb8> images;
  std::vector<perception::TrainingView> views;
  images.reserve(static_cast<std::size_t>(std::max(0, o.scenes)));
  for (int i = 0; i < o.scenes; ++i) {
    const std::uint64_t seed = o.first_seed + static_cast<std::uint64_t>(i);
    const auto scene = sim::sample_scene(catalog, seed, sampler);
    auto frame = renderer.render(scene, seed);
    for (std::size_t k = 0; k < scene.objects.size(); ++k) {
      const auto id = static_cast<std::uint16_t>(sim::kFirstObjectId + k);
      if (std::count(frame.ids.data.begin(), frame.ids.data.end(), id) < o.min_pixels) continue;
      views.push_back({images.size(), perception::label_mask(frame.ids, id), catalog.objects[scene.objects[k].model].name});
    }
    images.push_back(std::move(frame.left));
  }
  std::vector<const api::ImageRgb8*> ptrs;
  for (const auto& im : images) ptrs.push_back(&im);
  return perception::train_object_library(ptrs, views, o.library, exclude);
}

}  // namespace pbd::perception_service
