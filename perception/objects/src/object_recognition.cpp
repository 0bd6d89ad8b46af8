#include "pbd/perception/objects/object_recognition.hpp"

#include <algorithm>
#include <string>

#include "pbd/perception/error/error.hpp"

namespace pbd::perception {
namespace {

void check(const RecognitionOptions& o) {
  if (!(o.max_distance >= 0))
    throw PerceptionError(ErrorCode::kBadOption, "max_distance", std::to_string(o.max_distance),
                          "must be >= 0");
  if (!(o.min_margin >= 1))
    throw PerceptionError(ErrorCode::kBadOption, "min_margin", std::to_string(o.min_margin),
                          "must be >= 1");
  if (!(o.hue_weight >= 0) || !(o.cch_weight >= 0) || !(o.shape_weight >= 0)) {
    throw PerceptionError(ErrorCode::kBadOption, "hue_weight, cch_weight, shape_weight",
                          std::to_string(o.hue_weight) + ", " + std::to_string(o.cch_weight) +
                              ", " + std::to_string(o.shape_weight),
                          "weights must be >= 0");
  }
  if (!(o.shape_scale_m > 0))
    throw PerceptionError(ErrorCode::kBadOption, "shape_scale_m", std::to_string(o.shape_scale_m),
                          "must be > 0");
}

void check_shapes(const api::ObjectModel& a, const api::ObjectModel& b) {
  if (!a.shape_histogram.empty() && !b.shape_histogram.empty() &&
      a.shape_histogram.size() != b.shape_histogram.size()) {
    throw PerceptionError(ErrorCode::kBadOption, "shape_histogram",
                          std::to_string(a.shape_histogram.size()) + " vs " +
                              std::to_string(b.shape_histogram.size()),
                          "shape histograms over different templates");
  }
}

}  // namespace

api::ObjectModel describe_region(const api::ImageRgb8& image, const api::ImageGray8& mask,
                                 const std::vector<Eigen::Vector3d>& palette,
                                 const DescribeOptions& options) {
  api::ObjectModel m;
  try {
    m.hue_histogram = hue_histogram(image, mask, options.hue);
  } catch (const PerceptionError& e) {
    if (e.code() != ErrorCode::kNoSaturatedPixels) throw;
    m.hue_histogram.fill(0.0);
  }
  m.cch = region_cch(image, mask, palette, options.max_distance_px);
  return m;
}

double model_distance(const api::ObjectModel& a, const api::ObjectModel& b,
                      const RecognitionOptions& options) {
  if (a.cch.counts.size() != b.cch.counts.size()) {
    throw PerceptionError(
        ErrorCode::kBadOption, "cch.counts",
        std::to_string(a.cch.counts.size()) + " vs " + std::to_string(b.cch.counts.size()),
        "CCHs of different palettes");
  }
  double hue = 0;
  for (int i = 0; i < api::kHueBins; ++i) {
    const double d =
        a.hue_histogram[static_cast<std::size_t>(i)] - b.hue_histogram[static_cast<std::size_t>(i)];
    hue += d * d;
  }
  hue /= api::kHueBins;
  double cch = 0;
  for (std::size_t i = 0; i < a.cch.counts.size(); ++i) {
    const double d = a.cch.counts[i] - b.cch.counts[i];
    cch += d * d;
  }
  cch /= api::kHueBins;  // same normaliser as the hue term, whatever the palette size
  check_shapes(a, b);
  double shape = 0;
  if (!a.shape_histogram.empty() && !b.shape_histogram.empty()) {
    // Likelihoods in units of the matcher's cap: bins in [0, 1] like the hue bins.
    for (std::size_t i = 0; i < a.shape_histogram.size(); ++i) {
      const double d = (a.shape_histogram[i] - b.shape_histogram[i]) / options.shape_scale_m;
      shape += d * d;
    }
    shape /= static_cast<double>(a.shape_histogram.size());
  }
  return options.shape_weight * shape + options.hue_weight * hue + options.cch_weight * cch;
}

ObjectRecogniser::ObjectRecogniser(RecognitionOptions options) : options_(options) {
  check(options_);
}

void ObjectRecogniser::set_options(const RecognitionOptions& options) {
  check(options);
  options_ = options;
}

void ObjectRecogniser::add_view(const api::ObjectModel& model) {
  if (model.label.empty())
    throw PerceptionError(ErrorCode::kBadOption, "label", "", "a training view needs a label");
  auto it = std::find_if(models_.begin(), models_.end(),
                         [&](const api::ObjectModel& m) { return m.label == model.label; });
  if (it == models_.end()) {
    models_.push_back(model);
    views_.push_back(1);
    shape_views_.push_back(model.shape_histogram.empty() ? 0 : 1);
    return;
  }
  auto& m = *it;
  if (m.cch.counts.size() != model.cch.counts.size()) {
    throw PerceptionError(ErrorCode::kBadOption, "cch.counts",
                          std::to_string(model.cch.counts.size()), "CCH of a different palette");
  }
  check_shapes(m, model);
  const auto k = static_cast<std::size_t>(it - models_.begin());
  if (!model.shape_histogram.empty()) {
    // The mean over the views that have a shape histogram (a view with too
    // few depth points has none).
    int& ns = shape_views_[k];
    if (ns++ == 0) {
      m.shape_histogram = model.shape_histogram;
      m.shape_templates = model.shape_templates;
    } else {
      for (std::size_t i = 0; i < m.shape_histogram.size(); ++i)
        m.shape_histogram[i] += (model.shape_histogram[i] - m.shape_histogram[i]) / ns;
    }
  }
  int& n = views_[k];
  ++n;
  const double w = 1.0 / n;
  for (int i = 0; i < api::kHueBins; ++i) {
    auto& h = m.hue_histogram[static_cast<std::size_t>(i)];
    h += w * (model.hue_histogram[static_cast<std::size_t>(i)] - h);
  }
  for (std::size_t i = 0; i < m.cch.counts.size(); ++i)
    m.cch.counts[i] += w * (model.cch.counts[i] - m.cch.counts[i]);
}

Recognition ObjectRecogniser::recognise(const api::ObjectModel& candidate) const {
  if (models_.empty())
    throw PerceptionError(ErrorCode::kBadOption, "models", "0", "no object model stored");
  Recognition r;
  for (const auto& m : models_)
    r.ranked.push_back({m.label, model_distance(candidate, m, options_)});
  std::sort(r.ranked.begin(), r.ranked.end(),
            [](const Match& a, const Match& b) { return a.distance < b.distance; });
  const double best = r.ranked.front().distance;
  const bool close = best <= options_.max_distance;
  const bool clear = r.ranked.size() < 2 || r.ranked[1].distance >= options_.min_margin * best;
  r.label = close && clear ? r.ranked.front().label : kUnknownLabel;
  return r;
}

}  // namespace pbd::perception
