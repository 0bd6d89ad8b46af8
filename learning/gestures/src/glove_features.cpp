#include "pbd/learning/gestures/glove_features.hpp"

#include <Eigen/Geometry>
#include <cmath>

namespace pbd::learning {

Eigen::Matrix3d glove_rotation(const Eigen::Vector3d& e) {
  return (Eigen::AngleAxisd(e(2), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(e(1), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(e(0), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

GloveFeatureExtractor::GloveFeatureExtractor(api::Hand hand, double max_gap_s)
    : mirror_(hand == api::Hand::kLeft), max_gap_s_(max_gap_s) {}

FeatureStatus GloveFeatureExtractor::push(const api::GloveSample& s, GloveFeature& out) {
  if (!std::isfinite(s.stamp_s) || !s.joints.allFinite() || !s.position.allFinite() ||
      !s.euler.allFinite() || (have_prev_ && s.stamp_s <= prev_stamp_)) {
    ++rejected_;
    return FeatureStatus::kRejected;
  }
  const Eigen::Matrix3d r = glove_rotation(s.euler);
  if (have_prev_ && s.stamp_s - prev_stamp_ > max_gap_s_) {
    ++resets_;
    have_prev_ = false;
  }
  if (!have_prev_) {
    have_prev_ = true;
    have_prev_base_ = false;
    remember(s, r);
    return FeatureStatus::kWarmup;
  }
  const double dt = s.stamp_s - prev_stamp_;
  Eigen::Matrix<double, 24, 1> base;
  base.head<18>() = s.joints;
  // Velocity of the hand in the previous hand frame: translation and the
  // rotation vector of the relative rotation, per second.
  base.segment<3>(18) = prev_rotation_.transpose() * (s.position - prev_position_) / dt;
  const Eigen::AngleAxisd rel(prev_rotation_.transpose() * r);
  base.segment<3>(21) = rel.axis() * rel.angle() / dt;
  if (mirror_) {
    base(18) = -base(18);
    base(22) = -base(22);
    base(23) = -base(23);
  }
  out.head<24>() = base;
  out.tail<24>() =
      have_prev_base_ ? ((base - prev_base_) / dt).eval() : Eigen::Matrix<double, 24, 1>::Zero();
  prev_base_ = base;
  have_prev_base_ = true;
  remember(s, r);
  return FeatureStatus::kFeature;
}

void GloveFeatureExtractor::remember(const api::GloveSample& s, const Eigen::Matrix3d& r) {
  prev_stamp_ = s.stamp_s;
  prev_position_ = s.position;
  prev_rotation_ = r;
}

}  // namespace pbd::learning
