#include "pbd/sim/demonstration/demonstration.hpp"

// Frames of a performed task script, and bundles written from them.

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "pbd/api/error.hpp"
#include "pbd/api/objects.hpp"
#include "pbd/api/scene.hpp"
#include "pbd/api/task_model.hpp"
#include "pbd/sim/stereo/stereo_scene.hpp"

namespace pbd::sim {

using namespace pbd::bundle;  // this file writes bundles

namespace {

using nlohmann::json;

Eigen::Matrix3d glove_rotation(const Eigen::Vector3d& e) {
  return (Eigen::AngleAxisd(e.z(), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(e.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(e.x(), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

// A hand pose at time t from one glove stream (linear between samples,
// clamped at the ends).
struct HandPose {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // world
  Eigen::Vector3d euler = Eigen::Vector3d::Zero();
};

HandPose pose_at(const std::vector<api::GloveSample>& s, double t) {
  HandPose p;
  if (s.empty()) return p;
  const auto it = std::lower_bound(
      s.begin(), s.end(), t, [](const api::GloveSample& a, double v) { return a.stamp_s < v; });
  if (it == s.begin()) return {s.front().position, s.front().euler};
  if (it == s.end()) return {s.back().position, s.back().euler};
  const auto& b = *it;
  const auto& a = *(it - 1);
  const double span = b.stamp_s - a.stamp_s;
  const double k = span > 0 ? (t - a.stamp_s) / span : 0;
  return {a.position + k * (b.position - a.position), a.euler + k * (b.euler - a.euler)};
}

// One interval an object spends in a hand.
struct Hold {
  double from_s;
  double to_s;
  api::Hand hand;
};

}  // namespace

struct DemonstrationRenderer::Impl {
  TaskRecording rec;
  DemonstrationRenderOptions options;
  api::StereoRig rig;
  std::vector<std::size_t> model;        // catalogue index per script object
  std::vector<std::vector<Hold>> holds;  // per script object
  std::size_t frames = 0;
  std::unique_ptr<StereoRenderer> renderer;
  Eigen::Isometry3d w2t = world_to_table();
  std::optional<std::array<std::vector<api::TrackerSample>, 2>> tracker;
  struct TrackedGrasp {
    std::size_t object;
    api::Hand hand;
    FollowedGrasp grasp;
    double object_moves_s;
  };
  std::vector<TrackedGrasp> tracked;

  void simulate_tracker(const DemonstrationRenderOptions& options, double end_s);
};

// The tracker's grasps of each hand from the glove truth: each hold of an
// object closes with the hand's last closing primitive ("cls" of a power
// grasp or pour, "prc" of a precision grasp) before the lift and after the
// hand's previous hold ended, and opens with its first "opn" after the
// release gesture starts.
void DemonstrationRenderer::Impl::simulate_tracker(const DemonstrationRenderOptions& options,
                                                   double end_s) {
  Impl& m = *this;
  const auto& segs = m.rec.glove.segments;
  std::array<std::vector<FollowedGrasp>, 2> per_hand;
  for (std::size_t o = 0; o < m.holds.size(); ++o) {
    for (const auto& h : m.holds[o]) {
      FollowedGrasp g;
      g.closing_s = h.from_s - 0.5;
      g.closed_s = h.from_s;
      double previous_s = -1;  // the end of this hand's previous hold
      for (const auto& other : m.holds) {
        for (const auto& p : other) {
          if (p.hand == h.hand && p.to_s <= h.from_s) previous_s = std::max(previous_s, p.to_s);
        }
      }
      for (const auto& sg : segs) {
        if (sg.hand == h.hand &&
            (sg.primitive == Primitive::kCls || sg.primitive == Primitive::kPrc) &&
            sg.start_s >= previous_s && sg.end_s <= h.from_s + 0.05) {
          g.closing_s = sg.start_s;
          g.closed_s = sg.end_s;
        }
      }
      g.open_s = std::min(h.to_s, end_s);
      g.opened_s = g.open_s + 0.4;
      for (auto it = segs.rbegin(); it != segs.rend(); ++it) {
        if (it->hand == h.hand && it->primitive == Primitive::kOpn &&
            it->start_s >= h.to_s - 0.05) {
          g.open_s = it->start_s;
          g.opened_s = it->end_s;
        }
      }
      g.reach_s = g.closing_s - 1.0;
      // The gesture that took it: the script step of this hold.
      api::Gesture gesture = api::Gesture::kPowerGrasp;
      std::size_t k = 0;
      for (const auto& st : m.rec.script.steps) {
        if (st.object != static_cast<int>(o) || st.gesture == api::Gesture::kRelease) continue;
        if (k++ == static_cast<std::size_t>(&h - m.holds[o].data())) gesture = st.gesture;
      }
      g.grasp = human_grasp_for(m.rec.script.objects[o].label, gesture);
      per_hand[static_cast<std::size_t>(h.hand)].push_back(g);
      m.tracked.push_back({o, h.hand, g, h.from_s});
    }
  }
  const auto subject = make_subjects(4, options.tracker_seed)[0];
  TrackerSimulator sim(options.tracker_seed + 1);
  m.tracker.emplace();
  for (std::size_t h = 0; h < 2; ++h) {
    auto& g = per_hand[h];
    std::sort(g.begin(), g.end(), [](const FollowedGrasp& a, const FollowedGrasp& b) {
      return a.closing_s < b.closing_s;
    });
    for (std::size_t i = 1; i < g.size(); ++i)
      g[i].reach_s = std::max(g[i].reach_s, g[i - 1].opened_s);
    (*m.tracker)[h] = sim.follow(subject, m.rec.glove.samples[h], g, end_s);
  }
}

api::HumanGrasp human_grasp_for(const std::string& label, api::Gesture gesture) {
  if (label == "orange") return api::HumanGrasp::kPowerSphere;
  if (gesture == api::Gesture::kPrecisionGrasp) return api::HumanGrasp::kTripod;
  if (label == "soda" || label == "bottle") return api::HumanGrasp::kMediumWrap;
  return api::HumanGrasp::kLargeWrap;
}

DemonstrationRenderer::DemonstrationRenderer(const TaskRecording& recording,
                                             const DemonstrationRenderOptions& options)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  if (!(options.fps > 0) || !std::isfinite(options.fps)) {
    throw api::InputError("fps", std::to_string(options.fps), "must be positive");
  }
  m.rec = recording;
  m.options = options;
  m.rig = head_stereo_rig(options.width, options.height);
  if (options.camera_pose)
    m.rig = api::StereoRig::rectified(m.rig.left, kHeadBaselineM, *options.camera_pose);
  api::ObjectCatalog catalog = api::load_object_catalog(
      options.catalog_path.empty() ? api::default_object_catalog_path() : options.catalog_path);
  for (std::size_t o = 0; o < recording.script.objects.size(); ++o) {
    m.model.push_back(catalog.index_of(recording.script.objects[o].label));
  }
  // The k-th held stretch of an object belongs to the k-th step that takes it.
  m.holds.resize(recording.objects.size());
  for (std::size_t o = 0; o < recording.objects.size(); ++o) {
    std::vector<api::Hand> takers;
    for (const auto& st : recording.script.steps) {
      if (st.object == static_cast<int>(o) && st.gesture != api::Gesture::kRelease)
        takers.push_back(st.hand);
    }
    std::size_t k = 0;
    const auto& track = recording.objects[o];
    for (std::size_t i = 0; i < track.size(); ++i) {
      if (track[i].position) continue;
      const double to = i + 1 < track.size() ? track[i + 1].from_s : 1e300;
      m.holds[o].push_back(
          {track[i].from_s, to, k < takers.size() ? takers[k] : api::Hand::kRight});
      ++k;
    }
  }
  double end = recording.glove.duration_s;
  for (const auto& s : recording.glove.samples) {
    if (!s.empty()) end = std::max(end, s.back().stamp_s);
  }
  m.frames = static_cast<std::size_t>(std::floor(end * options.fps)) + 1;
  if (options.tracker) m.simulate_tracker(options, end);
  RenderOptions ro;
  ro.noise = options.noise;
  ro.add_noise = options.noise.sigma > 0;
  ro.supersample = options.supersample;
  ro.texture_detail = options.texture_detail;
  m.renderer = std::make_unique<StereoRenderer>(m.rig, std::move(catalog), ro);
}

DemonstrationRenderer::~DemonstrationRenderer() = default;
DemonstrationRenderer::DemonstrationRenderer(DemonstrationRenderer&&) noexcept = default;
DemonstrationRenderer& DemonstrationRenderer::operator=(DemonstrationRenderer&&) noexcept = default;

std::size_t DemonstrationRenderer::frame_count() const noexcept { return impl_->frames; }
double DemonstrationRenderer::frame_stamp(std::size_t i) const noexcept {
  return static_cast<double>(i) / impl_->options.fps;
}
const api::StereoRig& DemonstrationRenderer::rig() const noexcept { return impl_->rig; }

Scene DemonstrationRenderer::scene_at(double t) const {
  const Impl& m = *impl_;
  Scene scene;
  std::array<bool, 2> holding{false, false};
  for (std::size_t o = 0; o < m.rec.objects.size(); ++o) {
    PlacedObject p;
    p.model = m.model[o];
    std::optional<Eigen::Vector3d> at;
    for (const auto& st : m.rec.objects[o]) {
      if (st.from_s <= t) at = st.position;
    }
    if (at) {
      p.pose.translation() = *at;
    } else {
      // Held: rigidly attached to the hand from the moment it was lifted.
      const Hold* hold = nullptr;
      for (const auto& h : m.holds[o]) {
        if (h.from_s <= t && t < h.to_s) hold = &h;
      }
      const api::Hand hand = hold != nullptr ? hold->hand : api::Hand::kRight;
      holding[static_cast<std::size_t>(hand)] = true;
      const auto& stream = m.rec.glove.samples[static_cast<std::size_t>(hand)];
      const HandPose now = pose_at(stream, t);
      const HandPose lift = pose_at(stream, hold != nullptr ? hold->from_s : t);
      const Eigen::Vector3d hand_now = m.w2t * now.position;
      const Eigen::Vector3d hand_lift = m.w2t * lift.position;
      // At the lift the base is where perform() put the hand relative to it.
      const Eigen::Vector3d base_lift = hand_lift + Eigen::Vector3d(0, 0.02, -kGripHeight);
      const Eigen::Matrix3d rel =
          glove_rotation(now.euler) * glove_rotation(lift.euler).transpose();
      p.pose.linear() = rel;
      p.pose.translation() = hand_now + rel * (base_lift - hand_lift);
      // Never below the table top (the hand may dip while closing).
      p.pose.translation().z() = std::max(p.pose.translation().z(), 0.0);
    }
    scene.objects.push_back(p);
  }
  // One hand-and-arm occluder: the hand that moved most over the last
  // second (a holding hand wins a tie), its forearm coming in from its side.
  double best = -1;
  int chosen = 1;
  for (int h = 0; h < 2; ++h) {
    const auto& stream = m.rec.glove.samples[static_cast<std::size_t>(h)];
    const double moved = (pose_at(stream, t).position - pose_at(stream, t - 1.0).position).norm() +
                         (holding[static_cast<std::size_t>(h)] ? 1e-3 : 0);
    if (moved > best) {
      best = moved;
      chosen = h;
    }
  }
  const Eigen::Vector3d hand =
      m.w2t * pose_at(m.rec.glove.samples[static_cast<std::size_t>(chosen)], t).position;
  Occluder occ;
  // Above and on the demonstrator's side of the grip point, so that a held
  // object stays visible under the palm.
  occ.hand = hand + Eigen::Vector3d(0, -0.05, 0.06);
  occ.elbow = occ.hand + Eigen::Vector3d(chosen == 0 ? -0.3 : 0.3, -0.12, 0.15);
  scene.occluder = occ;
  return scene;
}

void DemonstrationRenderer::render(std::size_t i, StereoFrame& out) const {
  impl_->renderer->render(scene_at(frame_stamp(i)), impl_->options.noise_seed + i, out);
}

BundleInfo DemonstrationRenderer::info(const std::string& name, const std::string& task) const {
  const Impl& m = *impl_;
  BundleInfo b;
  b.name = name;
  b.task = task;
  b.devices.glove_rate_hz = 30;
  if (m.tracker) b.devices.tracker_rate_hz = TrackerSimOptions{}.rate_hz;
  b.devices.stereo_fps = m.options.fps;
  b.devices.image_width = m.options.width;
  b.devices.image_height = m.options.height;
  b.calibration = m.rig;
  b.world_to_table = m.w2t;
  const auto vec = [](const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); };
  json truth;
  truth["subject"] = m.rec.glove.subject;
  truth["script"] = m.rec.script.name;
  for (std::size_t o = 0; o < m.rec.script.objects.size(); ++o) {
    const auto& so = m.rec.script.objects[o];
    json track = json::array();
    for (const auto& st : m.rec.objects[o]) {
      track.push_back(
          {{"from_s", st.from_s}, {"position", st.position ? vec(*st.position) : json(nullptr)}});
    }
    truth["objects"].push_back({{"label", so.label},
                                {"position", vec(so.position)},
                                {"dimensions", vec(so.dimensions)},
                                {"hue_bin", so.hue_bin},
                                {"track", track}});
  }
  for (const auto& st : m.rec.script.steps) {
    json s = {{"hand", api::to_string(st.hand)},
              {"gesture", api::to_string(st.gesture)},
              {"object", st.object}};
    if (st.gesture == api::Gesture::kRelease) s["place"] = vec(st.place);
    truth["steps"].push_back(s);
  }
  for (const auto& g : m.rec.glove.gestures) {
    truth["gestures"].push_back({{"hand", api::to_string(g.hand)},
                                 {"gesture", api::to_string(g.gesture)},
                                 {"start_s", g.start_s},
                                 {"end_s", g.end_s}});
  }
  for (const auto& t : m.tracked) {
    truth["tracker_grasps"].push_back(
        {{"hand", api::to_string(t.hand)},
         {"object", m.rec.script.objects[t.object].label},
         {"human_grasp", api::to_string(t.grasp.grasp)},
         {"robot_grasp", api::to_string(robot_grasp_for(t.grasp.grasp))},
         {"closing_s", t.grasp.closing_s},
         {"closed_s", t.grasp.closed_s},
         {"object_moves_s", t.object_moves_s},
         {"open_s", t.grasp.open_s}});
  }
  for (const auto& e : m.rec.script.expected) {
    json s = {{"kind", api::to_string(e.kind)},
              {"object", e.object},
              {"relation", api::to_string(e.relation)},
              {"reference", e.reference}};
    if (e.grasp) s["grasp"] = api::to_string(*e.grasp);
    truth["expected"].push_back(s);
  }
  b.truth_json = truth.dump();
  return b;
}

BundleStreams DemonstrationRenderer::streams() const {
  BundleStreams s;
  s.glove = impl_->rec.glove.samples;
  s.tracker = impl_->tracker;
  return s;
}

Eigen::Isometry3d wide_camera_pose() {
  const Eigen::Vector3d left(-kHeadBaselineM / 2, -0.75, 0.7);
  return level_camera_pose(left,
                           Eigen::Vector3d(0, -0.05, 0) - Eigen::Vector3d(0, left.y(), left.z()));
}

BundleManifest write_demonstration_bundle(const std::filesystem::path& dir,
                                          const TaskRecording& recording, const std::string& name,
                                          const std::string& task,
                                          const DemonstrationRenderOptions& options) {
  const DemonstrationRenderer r(recording, options);
  BundleWriter w(dir, r.info(name, task));
  StereoFrame frame;
  for (std::size_t i = 0; i < r.frame_count(); ++i) {
    r.render(i, frame);
    w.add_frame(r.frame_stamp(i), frame.left, frame.right);
  }
  return w.finish(r.streams());
}

TaskRecording simulate_demonstration(const std::string& task, std::uint64_t seed) {
  std::mt19937_64 rng(seed + 2);
  TaskScript script;
  if (task == "pour") {
    script = pour_script(rng);
  } else if (task == "table" || task == "table_setting") {
    script = table_setting_script(rng);
  } else {
    throw api::InputError("task", task, "unknown task (pour, table)");
  }
  const auto subjects = make_glove_subjects(4, seed);
  GloveSimulator simulator(seed + 1);
  return perform(simulator, subjects[0], script);
}

}  // namespace pbd::sim
