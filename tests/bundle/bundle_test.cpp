// Demonstration bundles (bundle/bundle.hpp): writer -> reader round trip,
// every bad-input case of issue 9 as a BundleError naming the problem, safe
// tar unpacking, the playback order, the bundled data. Rendered
// demonstrations are tested in tests/sim/demonstration/.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <tuple>
#include <typeinfo>

#include <nlohmann/json.hpp>

#include "json_mutations.hpp"
#include "pbd/api/error.hpp"
#include "pbd/bundle/bundle.hpp"
#include "pbd/sim/demonstration/demonstration.hpp"
#include "pbd/sim/devices/tracker.hpp"
#include "sample_bundle.hpp"

namespace pbd::sim {
namespace {

using namespace pbd::bundle;

namespace fs = std::filesystem;

fs::path fresh_dir(const std::string& name) {
  const fs::path d =
      fs::path(::testing::TempDir()) / ("pbd_bundle_test_" + std::to_string(::getpid())) / name;
  fs::remove_all(d);
  return d;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void spit(const fs::path& p, const std::string& data) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << data;
}

// Replaces the first occurrence of `from` in file `p`.
void replace_in(const fs::path& p, const std::string& from, const std::string& to) {
  std::string s = slurp(p);
  const auto at = s.find(from);
  ASSERT_NE(at, std::string::npos) << from;
  s.replace(at, from.size(), to);
  spit(p, s);
}

// A small synthetic bundle: 40 glove samples per hand, a tracker stream, 4
// noise-image pairs of 32x24.
BundleStreams small_streams() { return test::sample_streams(40, 20, 7); }
api::ImageRgb8 noise_image(std::uint64_t seed) { return test::noise_image(32, 24, seed); }

fs::path write_small(const std::string& name) {
  const fs::path d = fresh_dir(name);
  test::write_sample_bundle(d, 4, 32, 24, 40, 20);
  return d;
}

// The message of the BundleError that `f` throws ("" if none).
template <class F>
std::string bundle_error(F&& f) {
  try {
    f();
  } catch (const BundleError& e) {
    return e.what();
  }
  return "";
}

void expect_near(double a, double b, const std::string& what) {
  EXPECT_LE(std::abs(a - b), 1e-8 * std::max(1.0, std::abs(b))) << what;
}

TEST(BundleTest, WriterReaderRoundTripKeepsStreamsAndFrames) {
  const fs::path d = write_small("round_trip");
  const BundleStreams want = small_streams();
  const BundleReader r(d);
  const auto& got = r.streams();
  const auto& mf = r.manifest();
  EXPECT_EQ(mf.name, "round_trip");
  EXPECT_EQ(mf.devices.image_width, 32);
  ASSERT_TRUE(mf.devices.tracker_rate_hz.has_value());
  EXPECT_EQ(*mf.devices.tracker_rate_hz, 15);
  EXPECT_NEAR((mf.world_to_table.translation() - world_to_table().translation()).norm(), 0, 1e-12);
  EXPECT_NEAR(mf.calibration.left.fx, head_stereo_rig(32, 24).left.fx, 1e-9);
  EXPECT_EQ(mf.glove_samples[0], 40u);
  EXPECT_EQ(mf.tracker_samples[1], 20u);
  for (std::size_t h = 0; h < 2; ++h) {
    ASSERT_EQ(got.glove[h].size(), want.glove[h].size());
    for (std::size_t i = 0; i < want.glove[h].size(); ++i) {
      const auto& a = got.glove[h][i];
      const auto& b = want.glove[h][i];
      expect_near(a.stamp_s, b.stamp_s, "stamp");
      for (int j = 0; j < api::kGloveJoints; ++j) expect_near(a.joints[j], b.joints[j], "joint");
      for (int k = 0; k < 3; ++k) {
        expect_near(a.position[k], b.position[k], "position");
        expect_near(a.euler[k], b.euler[k], "euler");
      }
    }
    ASSERT_TRUE(got.tracker.has_value());
    ASSERT_EQ((*got.tracker)[h].size(), (*want.tracker)[h].size());
    for (std::size_t i = 0; i < (*want.tracker)[h].size(); ++i) {
      const auto& a = (*got.tracker)[h][i];
      const auto& b = (*want.tracker)[h][i];
      expect_near(a.stamp_s, b.stamp_s, "tracker stamp");
      for (int k = 0; k < 3; ++k) {
        expect_near(a.reference_position[k], b.reference_position[k], "ref");
        expect_near(a.reference_euler[k], b.reference_euler[k], "euler");
        for (std::size_t t = 0; t < 3; ++t) expect_near(a.tips[t][k], b.tips[t][k], "tip");
      }
    }
  }
  ASSERT_EQ(r.frame_count(), 4u);
  api::ImageRgb8 left, right;
  const std::uint8_t* buffer = nullptr;
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_NEAR(r.frame_stamp(i), static_cast<double>(i) / 3.0, 1e-8);
    r.read_frame(i, left, right);
    if (i == 0) buffer = left.data.data();
    EXPECT_EQ(left.data.data(), buffer) << "the image buffer is reused";
    EXPECT_EQ(left.data, noise_image(2 * i).data) << "left " << i;
    EXPECT_EQ(right.data, noise_image(2 * i + 1).data) << "right " << i;
  }
  // The manifest text is what the reader keeps for publishing.
  EXPECT_EQ(mf.json, slurp(d / "manifest.json"));
}

TEST(BundleTest, TarRoundTripAndValidation) {
  const fs::path d = write_small("tar_src");
  const fs::path tar = fresh_dir("tar_file");
  fs::create_directories(tar);
  write_bundle_tar(d, tar / "b.tar");
  const fs::path root = unpack_bundle_tar(tar / "b.tar", fresh_dir("tar_dest"), 10'000'000);
  const BundleManifest mf = validate_bundle(root, true);
  EXPECT_EQ(mf.frames, 4u);
  EXPECT_EQ(slurp(root / "glove_right.csv"), slurp(d / "glove_right.csv"));
  EXPECT_EQ(slurp(root / "frames/left/000003.png"), slurp(d / "frames/left/000003.png"));
}

TEST(BundleTest, UnknownFormatVersionIsNamed) {
  const fs::path d = write_small("version");
  replace_in(d / "manifest.json", "\"format_version\": 1", "\"format_version\": 7");
  EXPECT_EQ(bundle_error([&] { BundleReader r(d); }),
            "manifest.json: format_version 7 is not supported (1)");
  EXPECT_EQ(bundle_error([&] { validate_bundle(d); }),
            "manifest.json: format_version 7 is not supported (1)");
}

TEST(BundleTest, MalformedManifestIsNamed) {
  const fs::path d = write_small("malformed");
  std::string m = slurp(d / "manifest.json");
  spit(d / "manifest.json", m.substr(0, m.size() / 2));
  const std::string e = bundle_error([&] { validate_bundle(d); });
  EXPECT_EQ(e.rfind("manifest.json: malformed JSON", 0), 0u) << e;

  const fs::path d2 = write_small("missing_field");
  replace_in(d2 / "manifest.json", "\"stereo_fps\"", "\"stereo_fps_x\"");
  EXPECT_EQ(bundle_error([&] { validate_bundle(d2); }),
            "manifest.json: devices.stereo_fps is missing");

  const fs::path d3 = write_small("bad_count");
  replace_in(d3 / "manifest.json", "\"frames\": 4", "\"frames\": 5");
  EXPECT_EQ(bundle_error([&] { validate_bundle(d3); }),
            "manifest.json: counts.frames 5 but frames/index.csv lists 4 frames");

  const fs::path d6 = write_small("duration");
  {
    // The last sample is the right glove's 40th, at 39 / 30 + 0.001 s.
    std::string m = slurp(d6 / "manifest.json");
    const auto at = m.find("\"duration_s\": ") + 14;
    m.replace(at, m.find_first_of(",\n", at) - at, "0.5");
    spit(d6 / "manifest.json", m);
  }
  EXPECT_EQ(bundle_error([&] { validate_bundle(d6); }),
            "manifest.json: duration_s 0.500000 is before the last sample's stamp 1.301000");

  const fs::path d4 = write_small("escape");
  replace_in(d4 / "manifest.json", "\"glove_left.csv\"", "\"../glove_left.csv\"");
  EXPECT_EQ(bundle_error([&] { validate_bundle(d4); }),
            "manifest.json: files.glove.left '../glove_left.csv' is not a plain relative path "
            "inside the bundle");

  const fs::path d5 = write_small("no_manifest");
  fs::remove(d5 / "manifest.json");
  EXPECT_EQ(bundle_error([&] { validate_bundle(d5); }), "manifest.json: missing or unreadable");
}

// Seeded mutations of a valid manifest: validated, or refused with a
// BundleError naming the file at fault; never another exception (which the
// gateway would answer 500 instead of 400).
TEST(BundleTest, MutatedManifestsAreReadOrRefusedByName) {
  const fs::path d = write_small("mutated");
  test::JsonMutations mutations(nlohmann::json::parse(slurp(d / "manifest.json")), 1214);
  int refused_manifest = 0;
  const auto out = test::read_mutations<BundleError>(
      mutations, 600,
      [&](const std::string& input) {
        spit(d / "manifest.json", input);
        (void)validate_bundle(d);
        BundleReader r(d);
      },
      [&](const BundleError& e, int trial) {
        // Mostly the manifest itself; a mangled file name is the named file that is missing.
        EXPECT_FALSE(e.file().empty()) << "trial " << trial << ": " << e.what();
        if (e.file() == "manifest.json") ++refused_manifest;
      });
  EXPECT_GT(out.accepted, 10);
  EXPECT_GT(out.refused, 300);
  EXPECT_GT(refused_manifest, 250) << "of " << out.refused << " refused";
}

// Seeded damage to an uploaded archive and its CSV streams (bytes changed,
// cut short): unpacked and validated with its frames decoded, or refused with
// a BundleError; never another exception, and a refused unpack leaves nothing.
TEST(BundleTest, DamagedArchivesAreReadOrRefused) {
  const fs::path d = write_small("damaged_src");
  const fs::path tar = fresh_dir("damaged_tar");
  fs::create_directories(tar);
  write_bundle_tar(d, tar / "b.tar");
  const std::string good = slurp(tar / "b.tar");
  std::mt19937_64 rng(1216);
  int accepted = 0, refused = 0;
  for (int trial = 0; trial < 150; ++trial) {
    std::string t = good;
    if (trial % 3 == 0) {
      t.resize(std::uniform_int_distribution<std::size_t>(0, good.size() - 1)(rng));
    } else {  // a few bytes changed: headers, CSV text or PNG data, where they land
      const int n = trial % 3 == 1 ? 1 : 8;
      for (int k = 0; k < n; ++k)
        t[std::uniform_int_distribution<std::size_t>(0, t.size() - 1)(rng)] =
            static_cast<char>(std::uniform_int_distribution<int>(0, 255)(rng));
    }
    spit(tar / "damaged.tar", t);
    const fs::path dest = fresh_dir("damaged_dest");
    bool unpacked = false;
    try {
      const fs::path root = unpack_bundle_tar(tar / "damaged.tar", dest, 10'000'000);
      unpacked = true;
      (void)validate_bundle(root, true);
      ++accepted;
    } catch (const BundleError& e) {
      EXPECT_FALSE(e.file().empty()) << "trial " << trial << ": " << e.what();
      if (!unpacked) {
        EXPECT_FALSE(fs::exists(dest)) << "trial " << trial << ": " << e.what();
      }
      ++refused;
    } catch (const std::exception& e) {
      ADD_FAILURE() << "trial " << trial << " threw " << typeid(e).name() << ": " << e.what();
    }
  }
  std::printf("%d accepted, %d refused\n", accepted, refused);
  EXPECT_GT(refused, 50);
}

TEST(BundleTest, BadCsvRowIsNamedWithItsLine) {
  const fs::path d = write_small("csv");
  // Line 33 = sample 31 (line 1 is the header): keep 17 of its 25 values.
  std::istringstream in(slurp(d / "glove_right.csv"));
  std::string out, line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (n == 33) {
      std::size_t at = 0;
      for (int k = 0; k < 17; ++k) at = line.find(',', at) + 1;
      line = line.substr(0, at - 1);
    }
    out += line + "\n";
  }
  spit(d / "glove_right.csv", out);
  EXPECT_EQ(bundle_error([&] { validate_bundle(d); }),
            "glove_right.csv line 33: 17 values, expected 25");

  const fs::path d2 = write_small("csv_nan");
  replace_in(d2 / "tracker_left.csv", "\n0,", "\n0,abc");
  const std::string e2 = bundle_error([&] { validate_bundle(d2); });
  EXPECT_EQ(e2.rfind("tracker_left.csv line 2: value 2 'abc", 0), 0u) << e2;

  const fs::path d3 = write_small("csv_back");
  std::string g = slurp(d3 / "glove_left.csv");
  const auto l3 = g.find('\n', g.find('\n', g.find('\n') + 1) + 1) + 1;  // start of line 4
  g.replace(l3, g.find(',', l3) - l3, "0.01");                           // before line 3's 1/30
  spit(d3 / "glove_left.csv", g);
  const std::string e3 = bundle_error([&] { validate_bundle(d3); });
  EXPECT_EQ(e3.rfind("glove_left.csv line 4: stamp_s 0.010000 goes back in time", 0), 0u) << e3;
}

TEST(BundleTest, TruncatedFilesAreNamed) {
  const fs::path d = write_small("trunc_csv");
  std::string g = slurp(d / "glove_left.csv");
  spit(d / "glove_left.csv", g.substr(0, g.size() - 10));
  const std::string e = bundle_error([&] { validate_bundle(d); });
  EXPECT_EQ(e, "glove_left.csv line 41: truncated file (last line has no newline)") << e;

  const fs::path d2 = write_small("trunc_png");
  const std::string png = slurp(d2 / "frames/left/000002.png");
  spit(d2 / "frames/left/000002.png", png.substr(0, png.size() / 2));
  // The cheap check reads headers only; a full decode finds the cut.
  EXPECT_NO_THROW(validate_bundle(d2));
  const std::string e2 = bundle_error([&] { validate_bundle(d2, true); });
  EXPECT_EQ(e2.rfind("frames/left/000002.png: truncated or corrupt PNG", 0), 0u) << e2;
  const BundleReader r(d2);
  api::ImageRgb8 left, right;
  r.read_frame(1, left, right);
  EXPECT_EQ(bundle_error([&] { r.read_frame(2, left, right); }), e2);

  const fs::path d3 = write_small("trunc_header");
  spit(d3 / "frames/right/000001.png", png.substr(0, 20));
  EXPECT_EQ(bundle_error([&] { validate_bundle(d3); }),
            "frames/right/000001.png: truncated PNG (no IHDR chunk)");
  spit(d3 / "frames/right/000001.png", "not a png at all, really not");
  EXPECT_EQ(bundle_error([&] { validate_bundle(d3); }),
            "frames/right/000001.png: not a PNG (bad signature)");
}

TEST(BundleTest, MissingFrameIsNamed) {
  const fs::path d = write_small("missing_frame");
  fs::remove(d / "frames/right/000002.png");
  EXPECT_EQ(bundle_error([&] { BundleReader r(d); }),
            "frames/right/000002.png: missing frame (listed in frames/index.csv)");
}

// --- tar archives built by hand (ustar), to make entries no writer would.

std::string ustar_entry(const std::string& name, char type, const std::string& data,
                        const std::string& link = "") {
  std::string h(512, '\0');
  const auto put = [&](std::size_t at, std::size_t len, const std::string& v) {
    h.replace(at, std::min(len, v.size()), v.substr(0, len));
  };
  char num[16];
  put(0, 100, name);
  put(100, 8, "0000644");
  put(108, 8, "0000000");
  put(116, 8, "0000000");
  std::snprintf(num, sizeof num, "%011o", static_cast<unsigned>(data.size()));
  put(124, 12, num);
  put(136, 12, "00000000000");
  h[156] = type;
  put(157, 100, link);
  put(257, 6, std::string("ustar\0", 6));
  put(263, 2, "00");
  h.replace(148, 8, "        ");
  unsigned sum = 0;
  for (unsigned char c : h) sum += c;
  std::snprintf(num, sizeof num, "%06o", sum);
  h.replace(148, 7, std::string(num, 6) + '\0');
  std::string out = h + data;
  out.resize((out.size() + 511) / 512 * 512, '\0');
  return out;
}

fs::path make_tar(const std::string& name, const std::string& entries) {
  const fs::path d = fresh_dir(name);
  fs::create_directories(d);
  spit(d / "b.tar", entries + std::string(1024, '\0'));
  return d / "b.tar";
}

TEST(BundleTest, TarWithDotDotPathIsRefusedAndNothingEscapes) {
  const fs::path tar = make_tar(
      "dotdot", ustar_entry("manifest.json", '0', "{}") + ustar_entry("../evil.txt", '0', "x"));
  const fs::path dest = fresh_dir("dotdot_dest");
  const std::string e = bundle_error([&] { unpack_bundle_tar(tar, dest, 1'000'000); });
  EXPECT_EQ(e, "../evil.txt: path with '..' in the archive (refused: it could escape the bundle)");
  EXPECT_FALSE(fs::exists(dest.parent_path() / "evil.txt"));
  EXPECT_FALSE(fs::exists(dest)) << "what was unpacked is removed";

  const fs::path tar2 = make_tar("abs", ustar_entry("/tmp/pbd_evil.txt", '0', "x"));
  EXPECT_EQ(bundle_error([&] { unpack_bundle_tar(tar2, fresh_dir("abs_dest"), 1'000'000); }),
            "/tmp/pbd_evil.txt: absolute path in the archive (refused)");
}

TEST(BundleTest, TarWithLinksIsRefused) {
  const fs::path tar = make_tar("symlink", ustar_entry("frames", '2', "", "/etc"));
  EXPECT_EQ(bundle_error([&] { unpack_bundle_tar(tar, fresh_dir("symlink_dest"), 1'000'000); }),
            "frames: symbolic link in the archive (refused)");
  const fs::path tar2 =
      make_tar("hardlink", ustar_entry("a", '0', "x") + ustar_entry("b", '1', "", "a"));
  EXPECT_EQ(bundle_error([&] { unpack_bundle_tar(tar2, fresh_dir("hardlink_dest"), 1'000'000); }),
            "b: hard link in the archive (refused)");
}

TEST(BundleTest, TarOverTheLimitIsRefused) {
  const fs::path d = write_small("limit_src");
  const fs::path tar = fresh_dir("limit_tar");
  fs::create_directories(tar);
  write_bundle_tar(d, tar / "b.tar");
  std::uintmax_t total = 0;
  for (const auto& e : fs::recursive_directory_iterator(d))
    total += e.is_regular_file() ? e.file_size() : 0;
  const fs::path dest = fresh_dir("limit_dest");
  const std::string e = bundle_error([&] { unpack_bundle_tar(tar / "b.tar", dest, total - 1); });
  EXPECT_NE(
      e.find("archive unpacks to more than the limit of " + std::to_string(total - 1) + " bytes"),
      std::string::npos)
      << e;
  EXPECT_FALSE(fs::exists(dest));
  EXPECT_NO_THROW(unpack_bundle_tar(tar / "b.tar", dest, total));

  // A truncated archive is named too.
  const std::string t = slurp(tar / "b.tar");
  spit(tar / "cut.tar", t.substr(0, 3000));
  const std::string e2 =
      bundle_error([&] { unpack_bundle_tar(tar / "cut.tar", fresh_dir("cut_dest"), 10'000'000); });
  EXPECT_NE(e2.find("truncated or corrupt archive"), std::string::npos) << e2;
}

}  // namespace
}  // namespace pbd::sim

namespace pbd::sim {
namespace {

using namespace pbd::bundle;

TEST(BundleTest, PlaybackOrderMergesStreamsByDeviceTime) {
  BundleStreams s;
  const auto glove = [](double t) {
    api::GloveSample g;
    g.joints.setZero();
    g.position.setZero();
    g.euler.setZero();
    g.stamp_s = t;
    return g;
  };
  s.glove[0] = {glove(0.0), glove(0.5), glove(1.0)};
  s.glove[1] = {glove(0.25), glove(0.5)};
  s.tracker.emplace();
  api::TrackerSample t;
  t.reference_position.setZero();
  t.reference_euler.setZero();
  for (auto& tip : t.tips) tip.setZero();
  t.stamp_s = 0.5;
  (*s.tracker)[1].push_back(t);
  const std::vector<double> frames = {0.0, 0.5, 0.75};
  const auto order = playback_order(s, frames);
  ASSERT_EQ(order.size(), 9u);
  std::vector<std::string> got;
  for (const auto& i : order) {
    got.push_back(std::to_string(static_cast<int>(i.kind)) +
                  (i.hand == api::Hand::kLeft ? "L" : "R") + std::to_string(i.index) + "@" +
                  std::to_string(i.stamp_s).substr(0, 4));
  }
  // At equal stamps: glove before tracker before stereo, left before right.
  EXPECT_EQ(got,
            (std::vector<std::string>{"0L0@0.00", "2L0@0.00", "0R0@0.25", "0L1@0.50", "0R1@0.50",
                                      "1R0@0.50", "2L1@0.50", "2L2@0.75", "0L2@1.00"}));
}

}  // namespace
}  // namespace pbd::sim

namespace pbd::sim {
namespace {

using namespace pbd::bundle;

// GNU tar's archives ("./" entries, a top directory) unpack too: what a
// user makes with `tar -cf demo.tar -C data/bundles/pour .`.
TEST(BundleTest, TarToolArchivesUnpack) {
  if (std::system("tar --version > /dev/null 2>&1") != 0) GTEST_SKIP() << "no tar tool";
  const fs::path d = write_small("tool_src");
  const fs::path t = fresh_dir("tool_tar");
  fs::create_directories(t);
  ASSERT_EQ(
      std::system(("tar -C " + d.string() + " -cf " + (t / "dot.tar").string() + " .").c_str()), 0);
  ASSERT_EQ(std::system(("tar -C " + d.parent_path().string() + " -czf " +
                         (t / "top.tar.gz").string() + " tool_src")
                            .c_str()),
            0);
  const fs::path dot_dest = fresh_dir("tool_dot");
  const fs::path a = unpack_bundle_tar(t / "dot.tar", dot_dest, 10'000'000);
  EXPECT_EQ(a, dot_dest) << "manifest at the top: the destination";
  EXPECT_EQ(validate_bundle(a).frames, 4u);
  const fs::path b = unpack_bundle_tar(t / "top.tar.gz", fresh_dir("tool_top"), 10'000'000);
  EXPECT_EQ(b.filename(), "tool_src") << "one top-level directory: the bundle root inside it";
  EXPECT_EQ(validate_bundle(b, true).frames, 4u);
}

// The bundled demonstrations of data/bundles/ are valid bundles of their tasks.
TEST(BundleTest, DataBundlesAreValid) {
  for (const auto& [dir, task, objects] :
       {std::tuple<std::string, std::string, int>{"pour", "pour", 2},
        std::tuple<std::string, std::string, int>{"table-setting", "table_setting", 5}}) {
    SCOPED_TRACE(dir);
    const fs::path d = fs::path(PBD_DATA_DIR) / "bundles" / dir;
    const BundleManifest mf = validate_bundle(d, true);
    EXPECT_EQ(mf.task, task);
    EXPECT_TRUE(mf.has_truth);
    EXPECT_GT(mf.frames, 10u);
    EXPECT_GT(mf.glove_samples[0], 100u);
    EXPECT_GT(mf.glove_samples[1], 100u);
    const auto truth = mf.json.find("\"truth\"");
    ASSERT_NE(truth, std::string::npos);
    int labels = 0;
    for (auto at = mf.json.find("\"label\"", truth); at != std::string::npos;
         at = mf.json.find("\"label\"", at + 1))
      ++labels;
    EXPECT_EQ(labels, objects);
  }
}

}  // namespace
}  // namespace pbd::sim
