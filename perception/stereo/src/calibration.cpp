#include "pbd/perception/stereo/calibration.hpp"

#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "cv_image.hpp"
#include "pbd/perception/error/error.hpp"

namespace pbd::perception {

namespace {

cv::Mat grey_of(const api::Image<std::uint8_t>& im) {
  cv::Mat m = detail::view(im);
  if (im.channels == 1) return m;
  cv::Mat g;
  cv::cvtColor(m, g, cv::COLOR_RGB2GRAY);
  return g;
}

std::vector<cv::Point3f> board_points(const ChessboardSpec& b) {
  std::vector<cv::Point3f> p;
  for (int j = 0; j < b.rows; ++j) {
    for (int i = 0; i < b.cols; ++i)
      p.emplace_back(static_cast<float>(i * b.square_m), static_cast<float>(j * b.square_m), 0.f);
  }
  return p;
}

std::optional<std::vector<cv::Point2f>> corners_cv(const cv::Mat& grey, const ChessboardSpec& b) {
  std::vector<cv::Point2f> c;
  const cv::Size size(b.cols, b.rows);
  if (!cv::findChessboardCorners(grey, size, c,
                                 cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
    return std::nullopt;
  }
  // Refinement window: about a third of a square, at least 3 px, at most 11.
  double sq = 1e9;
  for (int j = 0; j < b.rows; ++j) {
    for (int i = 0; i + 1 < b.cols; ++i) {
      const auto k = static_cast<std::size_t>(j) * static_cast<std::size_t>(b.cols) +
                     static_cast<std::size_t>(i);
      sq = std::min(sq, cv::norm(c[k + 1] - c[k]));
    }
  }
  const int win = std::clamp(static_cast<int>(sq / 3), 3, 11);
  cv::cornerSubPix(grey, c, cv::Size(win, win), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 0.001));
  return c;
}

void check_board(const ChessboardSpec& b) {
  if (b.cols < 3 || b.rows < 3 || b.cols == b.rows) {
    throw PerceptionError(ErrorCode::kBadOption, "board.cols",
                          std::to_string(b.cols) + "x" + std::to_string(b.rows),
                          "need at least 3x3 inner corners, and cols != rows so that the board's "
                          "orientation is unique");
  }
  if (!(b.square_m > 0))
    throw PerceptionError(ErrorCode::kBadOption, "board.square_m", std::to_string(b.square_m),
                          "must be positive");
}

template <class M>
cv::Mat to_cv(const M& m) {
  cv::Mat out;
  cv::eigen2cv(Eigen::MatrixXd(m), out);
  return out;
}

void rectify(StereoCalibration& c) {
  cv::Mat r1, r2, p1, p2, Q;
  cv::stereoRectify(to_cv(c.K1), to_cv(c.D1), to_cv(c.K2), to_cv(c.D2), cv::Size(c.width, c.height),
                    to_cv(c.R), to_cv(c.T), r1, r2, p1, p2, Q, cv::CALIB_ZERO_DISPARITY, 0);
  cv::cv2eigen(r1, c.R1);
  cv::cv2eigen(r2, c.R2);
  cv::cv2eigen(p1, c.P1);
  cv::cv2eigen(p2, c.P2);
  cv::cv2eigen(Q, c.Q);
}

}  // namespace

api::StereoRig StereoCalibration::rectified_rig(const Eigen::Isometry3d& table_from_left) const {
  api::PinholeCamera cam;
  cam.width = width;
  cam.height = height;
  cam.fx = P1(0, 0);
  cam.fy = P1(1, 1);
  cam.cx = P1(0, 2);
  cam.cy = P1(1, 2);
  Eigen::Isometry3d left_from_rect = Eigen::Isometry3d::Identity();
  left_from_rect.linear() = R1.transpose();
  return api::StereoRig::rectified(cam, -P2(0, 3) / P2(0, 0), table_from_left * left_from_rect);
}

std::optional<std::vector<Eigen::Vector2f>> find_chessboard(const api::Image<std::uint8_t>& image,
                                                            const ChessboardSpec& board) {
  detail::check_image(image, "image");
  check_board(board);
  const auto c = corners_cv(grey_of(image), board);
  if (!c) return std::nullopt;
  std::vector<Eigen::Vector2f> out;
  out.reserve(c->size());
  for (const auto& p : *c) out.emplace_back(p.x, p.y);
  return out;
}

StereoCalibration calibrate_stereo(
    const std::vector<std::pair<api::Image<std::uint8_t>, api::Image<std::uint8_t>>>& pairs,
    const ChessboardSpec& board) {
  check_board(board);
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> left, right;
  int w = 0, h = 0;
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const std::string f = "pairs[" + std::to_string(i) + "]";
    detail::check_image(pairs[i].first, f + ".left");
    detail::check_image(pairs[i].second, f + ".right");
    for (const auto* im : {&pairs[i].first, &pairs[i].second}) {
      if (w == 0) {
        w = im->width;
        h = im->height;
      } else if (im->width != w || im->height != h) {
        throw PerceptionError(
            ErrorCode::kImageSize, f + (im == &pairs[i].first ? ".left" : ".right"),
            std::to_string(im->width) + "x" + std::to_string(im->height),
            "differs from the first image's " + std::to_string(w) + "x" + std::to_string(h));
      }
    }
    const auto cl = corners_cv(grey_of(pairs[i].first), board);
    if (!cl) continue;
    const auto cr = corners_cv(grey_of(pairs[i].second), board);
    if (!cr) continue;
    object.push_back(board_points(board));
    left.push_back(*cl);
    right.push_back(*cr);
  }
  if (object.size() < 3) {
    throw PerceptionError(ErrorCode::kBadOption, "pairs",
                          std::to_string(object.size()) + " of " + std::to_string(pairs.size()),
                          "the chessboard was found in both images of fewer than 3 pairs");
  }
  const cv::Size size(w, h);
  cv::Mat k1, d1, k2, d2, R, T, E, F;
  std::vector<cv::Mat> rv, tv;
  const int flags = cv::CALIB_FIX_K3;
  cv::calibrateCamera(object, left, size, k1, d1, rv, tv, flags);
  cv::calibrateCamera(object, right, size, k2, d2, rv, tv, flags);
  StereoCalibration c;
  c.rms_px = cv::stereoCalibrate(
      object, left, right, k1, d1, k2, d2, size, R, T, E, F,
      cv::CALIB_USE_INTRINSIC_GUESS | cv::CALIB_FIX_K3,
      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-6));
  c.width = w;
  c.height = h;
  cv::cv2eigen(k1, c.K1);
  cv::cv2eigen(k2, c.K2);
  const cv::Mat d1_row = d1.reshape(1, 1), d2_row = d2.reshape(1, 1);
  for (int k = 0; k < 5; ++k) {
    c.D1[k] = k < d1_row.cols ? d1_row.at<double>(0, k) : 0.0;
    c.D2[k] = k < d2_row.cols ? d2_row.at<double>(0, k) : 0.0;
  }
  cv::cv2eigen(R, c.R);
  cv::cv2eigen(T, c.T);
  c.pairs_used = static_cast<int>(object.size());
  rectify(c);
  return c;
}

void save_calibration(const StereoCalibration& c, const std::string& path) {
  cv::FileStorage fs;
  try {
    fs.open(path, cv::FileStorage::WRITE);
  } catch (const cv::Exception& e) {
    throw PerceptionError(ErrorCode::kIo, "path", path, std::string("cannot write: ") + e.what());
  }
  if (!fs.isOpened())
    throw PerceptionError(ErrorCode::kIo, "path", path, "cannot write the calibration file");
  fs << "format"
     << "pbd.stereo_calibration"
     << "version" << 1;
  fs << "image_width" << c.width << "image_height" << c.height;
  fs << "K1" << to_cv(c.K1) << "D1" << to_cv(c.D1) << "K2" << to_cv(c.K2) << "D2" << to_cv(c.D2);
  fs << "R" << to_cv(c.R) << "T" << to_cv(c.T);
  fs << "R1" << to_cv(c.R1) << "R2" << to_cv(c.R2) << "P1" << to_cv(c.P1) << "P2" << to_cv(c.P2)
     << "Q" << to_cv(c.Q);
  fs << "rms_px" << c.rms_px << "pairs_used" << c.pairs_used;
  fs.release();
}

namespace {

template <class M>
void read_matrix(const cv::FileStorage& fs, const std::string& path, const char* key, M& out,
                 bool required = true) {
  const cv::FileNode n = fs[key];
  if (n.empty()) {
    if (!required) return;
    throw PerceptionError(ErrorCode::kCalibrationMissing, key, path,
                          "missing in the calibration file");
  }
  cv::Mat m;
  n >> m;
  constexpr auto kValues = static_cast<std::size_t>(M::RowsAtCompileTime) *
                           static_cast<std::size_t>(M::ColsAtCompileTime);
  if (m.total() != kValues || (m.rows != M::RowsAtCompileTime && m.cols != M::RowsAtCompileTime)) {
    throw PerceptionError(ErrorCode::kCalibrationInconsistent, key,
                          std::to_string(m.rows) + "x" + std::to_string(m.cols),
                          "must be " + std::to_string(M::RowsAtCompileTime) + "x" +
                              std::to_string(M::ColsAtCompileTime));
  }
  m.convertTo(m, CV_64F);
  if (M::ColsAtCompileTime == 1) m = m.reshape(1, static_cast<int>(m.total()));
  cv::cv2eigen(m, out);
  if (!out.allFinite())
    throw PerceptionError(ErrorCode::kCalibrationInconsistent, key, "non-finite",
                          "values must be finite");
}

}  // namespace

StereoCalibration load_calibration(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) {
    throw PerceptionError(ErrorCode::kCalibrationMissing, "path", path,
                          "no calibration file there");
  }
  cv::FileStorage fs;
  try {
    fs.open(path, cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw PerceptionError(ErrorCode::kCalibrationMissing, "path", path,
                          std::string("not a calibration file: ") + e.what());
  }
  if (!fs.isOpened())
    throw PerceptionError(ErrorCode::kCalibrationMissing, "path", path,
                          "cannot read the calibration file");
  StereoCalibration c;
  for (const char* key : {"image_width", "image_height"}) {
    if (fs[key].empty())
      throw PerceptionError(ErrorCode::kCalibrationMissing, key, path,
                            "missing in the calibration file");
  }
  fs["image_width"] >> c.width;
  fs["image_height"] >> c.height;
  if (c.width <= 0 || c.height <= 0) {
    throw PerceptionError(ErrorCode::kCalibrationInconsistent, "image_width",
                          std::to_string(c.width) + "x" + std::to_string(c.height),
                          "image size must be positive");
  }
  read_matrix(fs, path, "K1", c.K1);
  read_matrix(fs, path, "D1", c.D1);
  read_matrix(fs, path, "K2", c.K2);
  read_matrix(fs, path, "D2", c.D2);
  read_matrix(fs, path, "R", c.R);
  read_matrix(fs, path, "T", c.T);
  if (!fs["rms_px"].empty()) fs["rms_px"] >> c.rms_px;
  if (!fs["pairs_used"].empty()) fs["pairs_used"] >> c.pairs_used;
  for (const auto& [key, K] :
       {std::pair<const char*, const Eigen::Matrix3d*>{"K1", &c.K1}, {"K2", &c.K2}}) {
    if (!((*K)(0, 0) > 0) || !((*K)(1, 1) > 0) || std::abs((*K)(2, 2) - 1) > 1e-9) {
      throw PerceptionError(ErrorCode::kCalibrationInconsistent, key, std::to_string((*K)(0, 0)),
                            "focal lengths must be positive and K(2,2) = 1");
    }
  }
  if (!(c.R.transpose() * c.R).isIdentity(1e-6) || c.R.determinant() < 0) {
    throw PerceptionError(ErrorCode::kCalibrationInconsistent, "R",
                          "det " + std::to_string(c.R.determinant()), "must be a rotation");
  }
  if (!(c.T.norm() > 0))
    throw PerceptionError(ErrorCode::kCalibrationInconsistent, "T", "0",
                          "the cameras must be apart");
  if (fs["P1"].empty() || fs["P2"].empty() || fs["R1"].empty() || fs["R2"].empty()) {
    rectify(c);  // a file with the raw calibration only (as OpenCV's samples write it)
  } else {
    read_matrix(fs, path, "R1", c.R1);
    read_matrix(fs, path, "R2", c.R2);
    read_matrix(fs, path, "P1", c.P1);
    read_matrix(fs, path, "P2", c.P2);
    read_matrix(fs, path, "Q", c.Q, false);
    if (std::abs(c.P1(1, 1) - c.P2(1, 1)) > 1e-6 * c.P1(1, 1) ||
        std::abs(c.P1(1, 2) - c.P2(1, 2)) > 1e-6 ||
        std::abs(c.P2(1, 3)) > 1e-9 * std::abs(c.P2(0, 3)) + 1e-12 || !(std::abs(c.P2(0, 3)) > 0)) {
      throw PerceptionError(ErrorCode::kCalibrationInconsistent, "P2", "",
                            "P1 and P2 are not a horizontally rectified pair");
    }
  }
  return c;
}

struct Rectifier::Impl {
  StereoCalibration c;
  cv::Mat map1l, map2l, map1r, map2r;
};

Rectifier::Rectifier(const StereoCalibration& c) : impl_(std::make_unique<Impl>()) {
  if (c.width <= 0 || c.height <= 0) {
    throw PerceptionError(ErrorCode::kCalibrationInconsistent, "width",
                          std::to_string(c.width) + "x" + std::to_string(c.height),
                          "image size must be positive");
  }
  impl_->c = c;
  const cv::Size size(c.width, c.height);
  cv::initUndistortRectifyMap(to_cv(c.K1), to_cv(c.D1), to_cv(c.R1), to_cv(c.P1), size, CV_16SC2,
                              impl_->map1l, impl_->map2l);
  cv::initUndistortRectifyMap(to_cv(c.K2), to_cv(c.D2), to_cv(c.R2), to_cv(c.P2), size, CV_16SC2,
                              impl_->map1r, impl_->map2r);
}

Rectifier::~Rectifier() = default;
Rectifier::Rectifier(Rectifier&&) noexcept = default;
Rectifier& Rectifier::operator=(Rectifier&&) noexcept = default;

void Rectifier::rectify(const api::Image<std::uint8_t>& left, const api::Image<std::uint8_t>& right,
                        api::Image<std::uint8_t>& left_out,
                        api::Image<std::uint8_t>& right_out) const {
  detail::check_pair(left, right, "left", "right");
  if (left.width != impl_->c.width || left.height != impl_->c.height) {
    throw PerceptionError(
        ErrorCode::kImageSize, "left",
        std::to_string(left.width) + "x" + std::to_string(left.height),
        "calibrated for " + std::to_string(impl_->c.width) + "x" + std::to_string(impl_->c.height));
  }
  for (auto [in, out, m1, m2] : {std::tuple{&left, &left_out, &impl_->map1l, &impl_->map2l},
                                 std::tuple{&right, &right_out, &impl_->map1r, &impl_->map2r}}) {
    *out = api::Image<std::uint8_t>(in->width, in->height, in->channels);
    cv::Mat dst = detail::view(*out);
    cv::remap(detail::view(*in), dst, *m1, *m2, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  }
}

Eigen::Vector2d Rectifier::rectify_left_point(const Eigen::Vector2d& raw) const {
  std::vector<cv::Point2d> in{{raw.x(), raw.y()}}, out;
  cv::undistortPoints(in, out, to_cv(impl_->c.K1), to_cv(impl_->c.D1), to_cv(impl_->c.R1),
                      to_cv(impl_->c.P1));
  return {out[0].x, out[0].y};
}

Eigen::Vector2d Rectifier::rectify_right_point(const Eigen::Vector2d& raw) const {
  std::vector<cv::Point2d> in{{raw.x(), raw.y()}}, out;
  cv::undistortPoints(in, out, to_cv(impl_->c.K2), to_cv(impl_->c.D2), to_cv(impl_->c.R2),
                      to_cv(impl_->c.P2));
  return {out[0].x, out[0].y};
}

api::Image<std::uint8_t> read_image(const std::string& path, bool grey) {
  if (!std::filesystem::is_regular_file(path))
    throw PerceptionError(ErrorCode::kIo, "path", path, "no image file there");
  cv::Mat m = cv::imread(path, grey ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR);
  if (m.empty()) throw PerceptionError(ErrorCode::kIo, "path", path, "cannot read the image");
  if (!grey) cv::cvtColor(m, m, cv::COLOR_BGR2RGB);
  api::Image<std::uint8_t> out;
  detail::copy_to(m, out);
  return out;
}

void write_image(const api::Image<std::uint8_t>& image, const std::string& path) {
  detail::check_image(image, "image");
  cv::Mat m = detail::view(image);
  cv::Mat bgr;
  if (image.channels == 3) {
    cv::cvtColor(m, bgr, cv::COLOR_RGB2BGR);
  } else {
    bgr = m;
  }
  bool ok = false;
  try {
    ok = cv::imwrite(path, bgr);
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok) throw PerceptionError(ErrorCode::kIo, "path", path, "cannot write the image");
}

}  // namespace pbd::perception
