// pbd-eval: trains pbd's recognisers on simulated training subjects and
// reports on held-out subjects. This file is the command line; each
// command's work is in the file named beside it (--help lists every option):
//
//   pbd-eval gestures [--seed N] [--reps 3] [--minutes 2] [--continuous 60] [--latency 30]
//            [--save-models F] ...                                       (gestures_eval.cpp)
//   pbd-eval tasks [--seed N] [--demos 3] [--task-reps 2] [--models F]   (tasks_eval.cpp)
//   pbd-eval grasps [--seed N] [--train-per-grasp 30] [--test-per-grasp 100] [--clusters 50]
//            [--save-model F]                                            (grasps_eval.cpp)
//   pbd-eval session-grasps [--grasps F] [--spotter F] [--first-seed 1001] [--demos 10]
//                                                                        (session_grasps_eval.cpp)
//   pbd-eval stereo [--scenes 20] [--first-seed 1000] [--width 280 --height 200]
//            [--matcher range-sgm|sgbm|bm|opencv-default] ...            (stereo_eval.cpp)
//   pbd-eval objects [--train-scenes 40] [--test-scenes 40] [--first-seed 9000] [--colours 10]
//            [--pictures DIR] [--no-shape] [--shape-weight W] [--print-failures]
//                                                                        (objects_eval.cpp)
//   pbd-eval photos [--annotations F] [--dir /usr/share/doc/opencv-doc/examples/data]
//            [--pictures DIR]                                            (photos_eval.cpp)
//   pbd-eval bundle --task pour|table --out DIR [--seed 901] [--fps 5] [--tar]
//                                                                        (bundle_cmd.cpp)
//   pbd-eval calibration [--dir /usr/share/doc/opencv-doc/examples/data] [--out calib.yml]
//                                                                        (stereo_eval.cpp)
//
// gestures: glove simulator; training subjects give isolated demonstrations
// of each Table 2 gesture plus continuous motion of both hands; held-out
// subjects' continuous recordings are spotted by the streaming decoder.
// Prints per-gesture precision, recall and F1, boundary errors, false
// alarms per minute of non-gesture motion, two-hand hand-overs, and
// decoding speed.
//
// tasks: the spotter trained as for gestures (and on scripted tasks of the
// training subjects); held-out subjects perform the scripted table setting
// (Ekvall & Kragic Table I) and pour (Ogawara et al. §6.1); rough model, APs,
// objects from a simulated camera at each AP, abstraction. Prints action
// precision/recall and the share of abstract steps and whole tasks
// recovered, from spotted and from true gestures, and for each subject's
// demonstrations of a task merged.
//
// stereo: the stereo renderer's held-out scenes (seeds 1000 on; tests and
// tuning use lower seeds) through depth, table segmentation and the octomap;
// prints bad-pixel rate, depth error, per-object IoU, occupied-voxel
// agreement and timings. calibration: stereo calibration from real
// chessboard photographs (Debian's opencv-doc set by default).
//
// grasps: the tracker simulator's demonstrations of seven human grasps
// (three robot grasps); Ekvall & Kragic's protocol: 30 training
// demonstrations per robot grasp; held-out subjects never seen in training.
// Prints the robot-grasp confusion matrix and error rate with the known
// grasp segment and with the segmentation of eq. 5-6 at the moment the
// object moves, and the error of the found grasp start; --save-model writes
// the trained recogniser (data/models/grasp.json, what pbd-learning uses).
// session-grasps: that file through the session learner pbd-learning runs,
// on simulated pour and table-setting demonstrations with their tracker
// streams (glove and tracker subjects held out).

#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>

#include "bundle_cmd.hpp"
#include "gestures_eval.hpp"
#include "grasps_eval.hpp"
#include "objects_eval.hpp"
#include "photos_eval.hpp"
#include "session_grasps_eval.hpp"
#include "stereo_eval.hpp"
#include "tasks_eval.hpp"

namespace {

namespace eval = pbd::eval;

/// `pbd-eval grasps`: the evaluation's options and the two flags that
/// turn recogniser options off.
struct GraspsCommand {
  eval::GraspsEvalOptions options;
  bool per_human = false;
  bool metres = false;
};

CLI::App* add_grasps_command(CLI::App& app, GraspsCommand& c) {
  auto* g = app.add_subcommand("grasps",
                               "grasp recognition from the fingertip tracker (Ekvall & Kragic)");
  g->add_option("--seed", c.options.seed, "simulation seed");
  g->add_option("--train-per-grasp", c.options.train_per_grasp,
                "training demonstrations per robot grasp")
      ->check(CLI::Range(3, 10000));
  g->add_option("--test-per-grasp", c.options.test_per_grasp,
                "held-out demonstrations per robot grasp")
      ->check(CLI::Range(1, 100000));
  g->add_option("--clusters", c.options.recognizer.clusters, "L, posture clusters (paper: 50)")
      ->check(CLI::Range(2, 1000));
  g->add_flag("--metres", c.metres,
              "fingertip features in metres, as the paper, not divided by the hand size");
  g->add_flag("--per-human-grasp", c.per_human,
              "one HMM per human grasp instead of one per robot grasp (as the paper trains)");
  g->add_option("--save-model", c.options.save_path,
                "write the trained recogniser to this file (pbd.hmm JSON with the posture "
                "clusters; pbd-learning's "
                "learning.grasp_file)");
  return g;
}

/// `pbd-eval gestures`: the evaluation's options and --raw-boundaries.
struct GesturesCommand {
  eval::GestureEvalOptions options;
  bool raw_boundaries = false;
};

/// The spotter training options `pbd-eval gestures` takes beyond the
/// common ones.
void add_spotter_training_options(CLI::App* ge, eval::GestureEvalOptions& o) {
  auto& net = o.network;
  auto& tr = o.training;
  ge->add_option("--gesture-log-prior", net.gesture_log_prior,
                 "log weight of entering a gesture (< 0 penalises)");
  ge->add_option("--garbage-log-prior", net.garbage_log_prior, "log weight of entering gb");
  ge->add_option("--iterations", tr.embedded_iterations, "embedded Baum-Welch iterations")
      ->check(CLI::Range(0, 100));
  ge->add_option("--components", tr.gesture_components, "Gaussians per gesture state")
      ->check(CLI::Range(1, 16));
  ge->add_option("--garbage-chains", tr.garbage_chains, "parallel chains of gb")
      ->check(CLI::Range(1, 64));
  ge->add_option("--garbage-states", tr.garbage_states, "states per gb chain")
      ->check(CLI::Range(1, 16));
  ge->add_option("--garbage-components", tr.garbage_components, "Gaussians per gb state")
      ->check(CLI::Range(1, 64));
  ge->add_option("--pause-components", tr.pause_components, "Gaussians of sp")
      ->check(CLI::Range(1, 64));
  ge->add_option("--silence-components", tr.silence_components, "Gaussians per sil state")
      ->check(CLI::Range(1, 64));
}

CLI::App* add_gestures_command(CLI::App& app, GesturesCommand& c) {
  auto& o = c.options;
  auto* ge =
      app.add_subcommand("gestures", "gesture spotting from the data gloves (Ogawara et al.)");
  ge->add_option("--seed", o.seed, "simulation seed");
  ge->add_option("--train-subjects", o.train_subjects, "training subjects (4 more are held out)")
      ->check(CLI::Range(1, 1000));
  ge->add_option("--reps", o.reps,
                 "isolated training demonstrations per gesture and training subject")
      ->check(CLI::Range(1, 100));
  ge->add_option("--minutes", o.minutes, "held-out recording length per subject")
      ->check(CLI::Range(0.2, 600.0));
  ge->add_option("--continuous", o.continuous_s,
                 "seconds of continuous training motion per training subject")
      ->check(CLI::Range(0.0, 3600.0));
  ge->add_option(
      "--save-models", o.save_path,
      "write the trained spotter (primitives and network options) to this file (pbd.hmm JSON)");
  ge->add_option("--latency", o.latency, "frames between a gesture's end and its decision")
      ->check(CLI::Range(0, 100000));
  ge->add_flag("--raw-boundaries", c.raw_boundaries,
               "report the decoded boundaries without the correction fit on training");
  add_spotter_training_options(ge, o);
  return ge;
}

CLI::App* add_tasks_command(CLI::App& app, eval::TasksEvalOptions& o) {
  auto& sp = o.spotter;
  auto* ta = app.add_subcommand(
      "tasks", "task models and abstraction from scripted demonstrations (both papers)");
  ta->add_option("--seed", sp.seed, "simulation seed");
  ta->add_option("--train-subjects", sp.train_subjects,
                 "spotter training subjects (4 more are held out)")
      ->check(CLI::Range(1, 1000));
  ta->add_option("--reps", sp.reps,
                 "isolated spotter training demonstrations per gesture and subject")
      ->check(CLI::Range(1, 100));
  ta->add_option("--continuous", sp.continuous_s,
                 "seconds of continuous spotter training motion per subject")
      ->check(CLI::Range(0.0, 3600.0));
  ta->add_option("--task-reps", o.task_reps,
                 "scripted demonstrations of each task per training subject for the spotter")
      ->check(CLI::Range(0, 100));
  ta->add_option("--demos", o.demos, "demonstrations of each task per held-out subject")
      ->check(CLI::Range(1, 100));
  ta->add_option("--latency", sp.latency, "spotter decision lag, frames")
      ->check(CLI::Range(0, 100000));
  ta->add_option(
        "--min-pour-turn", o.min_pour_turn_rad,
        "a spotted pour that turns the wrist less than this is a power grasp, rad (0: no check)")
      ->check(CLI::Range(0.0, 3.2));
  ta->add_option("--models", o.models,
                 "the spotter from this file (--save-models) instead of training");
  ta->add_option(
      "--save-models", sp.save_path,
      "write the trained spotter (primitives and network options) to this file (pbd.hmm JSON)");
  return ta;
}

/// `pbd-eval stereo`: the evaluation's options and --no-occluder.
struct StereoCommand {
  eval::StereoEvalOptions options;
  bool no_occluder = false;
};

CLI::App* add_stereo_command(CLI::App& app, StereoCommand& c) {
  auto& stereo = c.options;
  auto* st = app.add_subcommand(
      "stereo", "stereo depth, table segmentation and octomap on held-out rendered scenes");
  st->add_option("--scenes", stereo.scenes, "held-out scenes")->check(CLI::Range(1, 100000));
  st->add_option("--first-seed", stereo.first_seed,
                 "seed of the first held-out scene (tests and tuning use seeds below 1000)");
  st->add_option("--width", stereo.width, "image width")->check(CLI::Range(64, 4096));
  st->add_option("--height", stereo.height, "image height")->check(CLI::Range(48, 4096));
  st->add_option("--matcher", stereo.matcher, "range-sgm (default), sgbm, bm or opencv-default");
  st->add_option("--table", stereo.table, "ransac or known");
  st->add_option("--resolution", stereo.resolution_m, "octomap resolution, m")
      ->check(CLI::Range(0.002, 0.1));
  st->add_flag("--no-occluder", c.no_occluder, "no hand and arm over the table");
  return st;
}

/// `pbd-eval calibration`'s options.
struct CalibrationCommand {
  std::string dir = "/usr/share/doc/opencv-doc/examples/data";
  std::string out;
};

CLI::App* add_calibration_command(CLI::App& app, CalibrationCommand& c) {
  auto* ca = app.add_subcommand(
      "calibration",
      "stereo calibration from real chessboard photographs (leftNN.jpg, rightNN.jpg)");
  ca->add_option("--dir", c.dir, "folder of the photographs (Debian's opencv-doc by default)");
  ca->add_option("--out", c.out, "write the calibration here (OpenCV FileStorage, .yml or .xml)");
  return ca;
}

CLI::App* add_objects_command(CLI::App& app, eval::ObjectEvalOptions& objects) {
  auto* ob = app.add_subcommand(
      "objects",
      "object recognition (shape + hue + CCH) and CCH localisation on held-out rendered scenes");
  ob->add_option("--train-scenes", objects.train_scenes, "training scenes (seeds 5000 on)")
      ->check(CLI::Range(1, 10000));
  ob->add_option("--test-scenes", objects.test_scenes, "held-out scenes")
      ->check(CLI::Range(1, 100000));
  ob->add_option("--first-seed", objects.test_first_seed,
                 "seed of the first held-out scene (training 5000 on, validation 7000 on)");
  ob->add_option("--colours", objects.colours, "k-means palette size")->check(CLI::Range(1, 16));
  ob->add_option("--vote-tie", objects.localisation.vote_tie,
                 "regions within this fraction of the strongest vote compete on colour")
      ->check(CLI::Range(0.0, 0.99));
  ob->add_option(
      "--window-scales", objects.window_scales,
      "whole-image localisation: search windows of the object's size times each of these");
  ob->add_option("--pictures", objects.pictures_dir,
                 "write PNG pictures of the first held-out views to this folder");
  ob->add_flag("!--no-shape", objects.shape, "recognise by hue + CCH alone (no shape histogram)");
  ob->add_option("--shape-weight", objects.distance.shape_weight,
                 "weight of the shape histogram's mean square distance")
      ->check(CLI::Range(0.0, 100.0));
  ob->add_flag("--print-failures", objects.print_failures,
               "print every misrecognised view and every one placed over 20 mm off");
  return ob;
}

CLI::App* add_photos_command(CLI::App& app, eval::PhotoEvalOptions& photos) {
  auto* ph = app.add_subcommand("photos",
                                "CCH localisation and colour recognition on real colour "
                                "photographs (opencv-doc's graffiti and Aloe pairs)");
  ph->add_option("--annotations", photos.annotations,
                 "annotation file (default: data/photos/opencv_samples.json)");
  ph->add_option("--dir", photos.images_dir,
                 "folder of the photographs (Debian's opencv-doc by default)");
  ph->add_option("--colours", photos.colours, "k-means palette size")->check(CLI::Range(1, 16));
  ph->add_option("--scales", photos.scales,
                 "search windows: the model box's size times each of these");
  ph->add_option("--grow-fraction", photos.grow_fraction, "region-growing threshold")
      ->check(CLI::Range(0.01, 1.0));
  ph->add_option("--step", photos.step, "scan step")->check(CLI::Range(1, 64));
  ph->add_option(
      "--pictures", photos.pictures_dir,
      "write PNG pictures (vote matrices, model boxes, true scene regions) to this folder");
  return ph;
}

// Declares the commands in the order --help lists them, parses, runs the
// one given. Each command's options are declared by its add_*_command.
int run(int argc, char** argv) {
  CLI::App app("pbd-eval: train on simulated training subjects, report on held-out subjects");
  app.require_subcommand(1);
  GraspsCommand grasps;
  auto* g = add_grasps_command(app, grasps);
  eval::SessionGraspsOptions session_grasps;
  auto* sg = eval::add_session_grasps_command(app, session_grasps);
  GesturesCommand gestures;
  auto* ge = add_gestures_command(app, gestures);
  eval::TasksEvalOptions tasks;
  auto* ta = add_tasks_command(app, tasks);
  StereoCommand stereo;
  auto* st = add_stereo_command(app, stereo);
  CalibrationCommand calibration;
  auto* ca = add_calibration_command(app, calibration);
  eval::ObjectEvalOptions objects;
  auto* ob = add_objects_command(app, objects);
  eval::PhotoEvalOptions photos;
  auto* ph = add_photos_command(app, photos);
  eval::BundleCmdOptions bundle;
  auto* bu = eval::add_bundle_command(app, bundle);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 3;
  }
  try {
    grasps.options.recognizer.model_per_robot_grasp = !grasps.per_human;
    grasps.options.recognizer.normalise_hand_size = !grasps.metres;
    if (g->parsed()) return eval::eval_grasps(grasps.options);
    if (sg->parsed()) return eval::eval_session_grasps(session_grasps);
    if (ta->parsed()) return eval::eval_tasks(tasks);
    stereo.options.occluder = !stereo.no_occluder;
    if (st->parsed()) return eval::eval_stereo(stereo.options);
    if (ca->parsed()) return eval::eval_calibration(calibration.dir, calibration.out);
    if (ob->parsed()) return eval::eval_objects(objects);
    if (ph->parsed()) return eval::eval_photos(photos);
    if (bu->parsed()) return eval::run_bundle(bundle);
    if (ge->parsed()) {
      gestures.options.correct_boundaries = !gestures.raw_boundaries;
      return eval::eval_gestures(gestures.options);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pbd-eval: %s\n", e.what());
    return 1;
  }
  return 3;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pbd-eval: %s\n", e.what());
    return 1;
  }
}
