#include "pbd/perception/scene/pipeline.hpp"

#include <numeric>

namespace pbd::perception {

StereoPipeline::StereoPipeline(const api::StereoRig& rig, const PipelineOptions& options)
    : rig_(rig),
      options_(options),
      depth_(rig, options.depth),
      segmenter_(options.table),
      map_(options.map) {}

api::Result<FrameResult, FrameError> StereoPipeline::process(
    const api::Image<std::uint8_t>& left, const api::Image<std::uint8_t>& right) {
  using R = api::Result<FrameResult, FrameError>;
  FrameResult out;
  try {
    depth_.compute(left, right, out.depth);
    if (left.channels == 3) {
      depth_to_cloud(out.depth.depth, left, rig_, out.cloud, options_.depth.max_range_m);
    } else {  // grey cameras: grey colour
      api::ImageRgb8 rgb(left.width, left.height, 3);
      for (std::size_t i = 0; i < left.data.size(); ++i)
        rgb.data[3 * i] = rgb.data[3 * i + 1] = rgb.data[3 * i + 2] = left.data[i];
      depth_to_cloud(out.depth.depth, rgb, rig_, out.cloud, options_.depth.max_range_m);
    }
    out.scene = segmenter_.segment(out.cloud);
    if (options_.update_map) map_.insert(out.cloud);
  } catch (const PerceptionError& e) {
    ++errors_[static_cast<std::size_t>(e.code())];
    return R::fail(FrameError{e.code(), e.field(), e.what()});
  }
  ++ok_;
  return R::ok(std::move(out));
}

std::uint64_t StereoPipeline::frames_failed() const noexcept {
  return std::accumulate(errors_.begin(), errors_.end(), std::uint64_t{0});
}

}  // namespace pbd::perception
