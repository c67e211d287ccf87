// Tracking and triangulation on a small virtual-speaker session, against its
// ground truth (which the tracker never sees).
#include "capture/session_tracking.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/strings.h"
#include "core/trajectory_io.h"
#include "samples/session_generator.h"
#include "tests/temp_path.h"

namespace facework {
namespace {
namespace fs = std::filesystem;

const fs::path& Generated() {
  static const fs::path dir = [] {
    const fs::path d = TempPath("tracking");
    fs::remove_all(d);
    SessionSynthOptions o;
    o.num_utterances = 1;
    o.rig.num_cameras = 3;
    o.board_poses = 4;  // the true calibration is used here
    o.seed = 23;
    o.utterance.min_words = 2;
    o.utterance.max_words = 3;
    GenerateSession(d, o, NullJob());
    return d;
  }();
  return dir;
}

Calibration TrueCalibration() { return ReadCalibration(Generated() / "ground_truth" / "calibration.json"); }

std::vector<Trajectory> TrueProjections(const Session& session) {
  std::vector<Trajectory> truth;
  for (const SessionCamera& c : session.cameras) {
    truth.push_back(ReadTrajectory(Generated() / "ground_truth" / "projections" / (c.id + ".ftraj")));
  }
  return truth;
}

// Labelled samples of the frames from `first` on against the true
// projections: within 2 px of their bead (right), or nearer to another bead
// of its colour, within 2 px of it (an identity error); and the samples of
// beads at least half visible.
struct LabelCounts {
  int64_t labelled = 0, wrong = 0, right = 0, visible = 0;
};
LabelCounts CountLabels(const Session& session, const SessionTracks& tracks, int64_t first) {
  const std::vector<Trajectory> truth = TrueProjections(session);
  const int num_beads = static_cast<int>(session.beads.size());
  LabelCounts n;
  for (size_t c = 0; c < truth.size(); ++c) {
    for (int64_t f = first; f < truth[c].num_frames(); ++f) {
      for (int b = 0; b < num_beads; ++b) {
        n.visible += truth[c].value(f, 3 * b + 2) >= 0.5;
        if (!tracks.tracks[c].IsValid(f, 3 * b)) continue;
        ++n.labelled;
        const Eigen::Vector2d p(tracks.tracks[c].value(f, 3 * b), tracks.tracks[c].value(f, 3 * b + 1));
        const Eigen::Vector2d own(truth[c].value(f, 3 * b), truth[c].value(f, 3 * b + 1));
        if ((p - own).norm() <= 2.0) {
          ++n.right;
          continue;
        }
        for (int k = 0; k < num_beads; ++k) {
          const Eigen::Vector2d other(truth[c].value(f, 3 * k), truth[c].value(f, 3 * k + 1));
          if (k != b && session.beads[k].colour == session.beads[b].colour && (p - other).norm() < (p - own).norm() &&
              (p - other).norm() <= 2.0) {
            ++n.wrong;
            break;
          }
        }
      }
    }
  }
  return n;
}

TEST(SessionTrackingTest, LabelsWithoutIdentityErrorsAndTriangulatesToTheTruth) {
  const Session session = LoadSession(Generated());
  TrackSessionOptions options;
  options.threads = 2;
  const SessionTracks tracks = TrackSession(session, TrueCalibration(), options);
  EXPECT_EQ(tracks.first_labelled_frame, 0);
  const LabelCounts n = CountLabels(session, tracks, 0);
  const int num_beads = static_cast<int>(session.beads.size());
  EXPECT_LE(n.wrong, n.labelled / 1000) << n.wrong << " identity errors in " << n.labelled;
  EXPECT_GT(n.right, 0.85 * n.visible);

  const MarkerSet points = TriangulateTracks(session, TrueCalibration(), tracks.tracks, {}, 2);
  const Trajectory world = ReadTrajectory(Generated() / "ground_truth" / "beads_world.ftraj");
  std::vector<double> errors, reprojection;
  for (int64_t f = 0; f < points.num_frames(); ++f) {
    for (int b = 0; b < num_beads; ++b) {
      if (!points.IsValid(f, b)) continue;
      const Eigen::Vector3d x(world.value(f, 3 * b), world.value(f, 3 * b + 1), world.value(f, 3 * b + 2));
      errors.push_back((points.Position(f, b) - x).norm());
      EXPECT_GE(__builtin_popcount(points.camera_mask(f, b)), 2);
      reprojection.push_back(points.reprojection_px(f, b));
    }
  }
  // Every triangulated bead has its reprojection RMS over the cameras used;
  // with the true calibration it is the detections' error, a few tenths.
  std::sort(reprojection.begin(), reprojection.end());
  ASSERT_FALSE(reprojection.empty());
  EXPECT_GE(reprojection.front(), 0.0);
  EXPECT_LT(reprojection[reprojection.size() / 2], 0.5);
  EXPECT_TRUE(std::isfinite(reprojection.back()));
  ASSERT_GT(errors.size(), 0.8 * points.num_frames() * num_beads);
  std::sort(errors.begin(), errors.end());
  EXPECT_LT(errors[errors.size() / 2], 0.25e-3);

  // Written and read back, the tracks triangulate the same.
  const fs::path folder = Generated() / "derived" / "tracks";
  WriteSessionTracks(session, tracks, folder);
  EXPECT_TRUE(fs::exists(folder / "events.csv"));
  const MarkerSet again = TriangulateTracks(session, TrueCalibration(), ReadSessionTracks(session, folder), {}, 1);
  EXPECT_EQ(again.positions.flag_matrix(), points.positions.flag_matrix());
  WriteMarkerSetBinary(points, Generated() / "derived" / "beads_3d");
  const MarkerSet read = ReadMarkerSetBinary(Generated() / "derived" / "beads_3d");
  EXPECT_EQ(read.positions, points.positions);
  EXPECT_EQ(read.camera_mask, points.camera_mask);
  EXPECT_TRUE(read.reprojection_px.cwiseEqual(points.reprojection_px).count() +
                  (read.reprojection_px.array().isNaN() && points.reprojection_px.array().isNaN()).count() ==
              points.reprojection_px.size());
  // A quality file of earlier versions (residual and cameras only) reads,
  // the reprojection unknown.
  std::vector<std::string> names;
  for (const std::string& label : points.labels) {
    names.push_back(label + ".residual_m");
    names.push_back(label + ".cameras");
  }
  Trajectory old_quality(points.positions.time_base(), names, points.num_frames());
  WriteTrajectoryBinary(old_quality, Generated() / "derived" / "beads_3d_quality.ftraj");
  const MarkerSet old = ReadMarkerSetBinary(Generated() / "derived" / "beads_3d");
  EXPECT_EQ(old.positions, points.positions);
  EXPECT_TRUE(old.reprojection_px.array().isNaN().all());
}

TEST(SessionTrackingTest, SameResultForAnyThreadCountAndInRoiMode) {
  const Session session = LoadSession(Generated());
  TrackSessionOptions one, two;
  one.threads = 1;
  two.threads = 2;
  two.batch_frames = 7;
  const SessionTracks a = TrackSession(session, TrueCalibration(), one);
  const SessionTracks b = TrackSession(session, TrueCalibration(), two);
  for (size_t c = 0; c < a.tracks.size(); ++c) EXPECT_TRUE(a.tracks[c] == b.tracks[c]) << "camera " << c;
  TrackSessionOptions roi = two;
  roi.roi = true;
  const SessionTracks r = TrackSession(session, TrueCalibration(), roi);
  // Windows find what the full frame finds around the predictions.
  EXPECT_GT(r.labelled_observations, 0.98 * a.labelled_observations);
}

// The mean error of wholly visible labelled beads per bin of their true
// phase on the 2-px grid, per axis, less its mean over the bins: the largest
// |deviation| over bins and axes.
double WorstPhaseBias(const Session& session, const SessionTracks& tracks, const std::vector<Trajectory>& truth) {
  constexpr int kBins = 8;
  double worst = 0;
  for (int axis = 0; axis < 2; ++axis) {
    std::vector<double> sum(kBins, 0.0);
    std::vector<int> count(kBins, 0);
    for (size_t c = 0; c < truth.size(); ++c) {
      for (int64_t f = 0; f < truth[c].num_frames(); ++f) {
        for (size_t b = 0; b < session.beads.size(); ++b) {
          const int u = 3 * static_cast<int>(b);
          if (!tracks.tracks[c].IsValid(f, u) || truth[c].value(f, u + 2) < 0.99) continue;
          const double t = truth[c].value(f, u + axis), e = tracks.tracks[c].value(f, u + axis) - t;
          if (std::abs(e) > 1.0) continue;
          const int bin = std::min(kBins - 1, static_cast<int>((t - 2 * std::floor(t / 2)) / 2 * kBins));
          sum[bin] += e;
          ++count[bin];
        }
      }
    }
    // Less the mean over all bins: a constant offset is not a phase bias.
    double total = 0;
    int n = 0;
    for (int k = 0; k < kBins; ++k) total += sum[k], n += count[k];
    for (int k = 0; k < kBins; ++k) {
      worst = std::max(worst, std::abs(sum[k] / std::max(count[k], 1) - total / std::max(n, 1)));
    }
  }
  return worst;
}

TEST(SessionTrackingTest, RemovesTheSubpixelPhaseBiasOfTheCentres) {
  const Session session = LoadSession(Generated());
  const std::vector<Trajectory> truth = TrueProjections(session);
  TrackSessionOptions on, off;
  on.threads = off.threads = 2;
  off.subpixel_phase.enabled = false;
  std::vector<std::vector<std::vector<BeadDetection>>> seen;
  const SessionTracks corrected = TrackSession(session, TrueCalibration(), on, NullJob(),
                                               [&](int64_t f, const std::vector<std::vector<BeadDetection>>& found) {
                                                 EXPECT_EQ(f, static_cast<int64_t>(seen.size()));
                                                 seen.push_back(found);
                                               });
  const SessionTracks raw = TrackSession(session, TrueCalibration(), off);
  ASSERT_EQ(corrected.phase_corrections.size(), session.cameras.size());
  for (size_t c = 0; c < session.cameras.size(); ++c) {
    ASSERT_EQ(corrected.phase_corrections[c].size(), session.palette.size());
    for (const SubpixelPhaseEstimate& e : corrected.phase_corrections[c]) {
      // This short session has too few centres per colour: most colours
      // take their camera's correction.
      EXPECT_TRUE(e.applied) << e.signal_px << " px against noise " << e.noise_px << " px";
      EXPECT_TRUE(e.source == "colour" || e.source == "camera") << e.source;
    }
    for (const SubpixelPhaseEstimate& e : raw.phase_corrections[c]) EXPECT_TRUE(e.correction.identity());
  }
  // Labelling is done before the correction, so the same observations.
  EXPECT_EQ(corrected.labelled_observations, raw.labelled_observations);
  const double before = WorstPhaseBias(session, raw, truth), after = WorstPhaseBias(session, corrected, truth);
  EXPECT_LT(after, 0.5 * before) << before << " px -> " << after << " px";
  // The detections handed on are the raw ones; corrected, they are the tracks'.
  ASSERT_EQ(static_cast<int64_t>(seen.size()), corrected.tracks[0].num_frames());
  int64_t found_in_detections = 0, labelled = 0, moved = 0;
  for (size_t c = 0; c < session.cameras.size(); ++c) {
    for (size_t f = 0; f < seen.size(); ++f) {
      for (size_t b = 0; b < session.beads.size(); ++b) {
        const int u = 3 * static_cast<int>(b);
        if (!corrected.tracks[c].IsValid(static_cast<int64_t>(f), u)) continue;
        ++labelled;
        const Eigen::Vector2d p(corrected.tracks[c].value(static_cast<int64_t>(f), u),
                                corrected.tracks[c].value(static_cast<int64_t>(f), u + 1));
        for (const BeadDetection& d : seen[f][c]) {
          if (corrected.CorrectedCentre(static_cast<int>(c), d) == p) {
            ++found_in_detections;
            moved += d.centre_px != p;
            break;
          }
        }
      }
    }
  }
  EXPECT_EQ(found_in_detections, labelled);
  EXPECT_GT(moved, labelled / 2);
}

// A virtual user's clicks on frame 4 (beads well visible and apart, 1 px off
// their centres): the labelling starts there and goes both ways, without
// identity errors.
TEST(SessionTrackingTest, StartsFromAFrameLabelledByHand) {
  const Session session = LoadSession(Generated());
  const std::vector<Trajectory> truth = TrueProjections(session);
  const int num_beads = static_cast<int>(session.beads.size());
  constexpr int64_t kFrame = 4;
  TrackSessionOptions options;
  options.threads = 2;
  options.hand_labels = ParseHandLabels(SimulatedHandLabelsCsv(session, truth, kFrame, 5), "hand.csv", session);
  ASSERT_GT(options.hand_labels->labels.size(), session.beads.size());
  const SessionTracks tracks = TrackSession(session, TrueCalibration(), options);
  // Labelled backwards to frame 0 as well.
  EXPECT_EQ(tracks.first_labelled_frame, 0);
  for (size_t c = 0; c < truth.size(); ++c) {
    for (int64_t f = 0; f < kFrame; ++f) {
      int labelled_here = 0;
      for (int b = 0; b < num_beads; ++b) labelled_here += tracks.tracks[c].IsValid(f, 3 * b);
      EXPECT_GT(labelled_here, num_beads / 2) << "camera " << c << " frame " << f;
    }
  }
  const LabelCounts n = CountLabels(session, tracks, 0);
  EXPECT_LE(n.wrong, n.labelled / 1000) << n.wrong << " identity errors in " << n.labelled;
  EXPECT_GT(n.right, 0.85 * n.visible);
  // The same on one thread.
  TrackSessionOptions one = options;
  one.threads = 1;
  const SessionTracks again = TrackSession(session, TrueCalibration(), one);
  for (size_t c = 0; c < truth.size(); ++c) EXPECT_EQ(again.tracks[c], tracks.tracks[c]) << "camera " << c;
  EXPECT_EQ(again.events.size(), tracks.events.size());

  // A click where no bead of its colour is; labels of a frame past the end.
  options.hand_labels = ParseHandLabels(StrCat("frame,camera,bead,u,v\n", kFrame, ",", session.cameras[0].id, ",",
                                               session.beads[0].id, ",2,2\n"),
                                        "hand.csv", session);
  try {
    TrackSession(session, TrueCalibration(), options);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()).rfind("hand.csv:2: bead " + session.beads[0].id, 0), 0u) << e.what();
    EXPECT_NE(std::string(e.what()).find("detected within 4 px"), std::string::npos) << e.what();
  }
  for (HandLabel& label : options.hand_labels->labels) label.frame = truth[0].num_frames();
  try {
    TrackSession(session, TrueCalibration(), options);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("hand.csv:2: a label of frame"), std::string::npos) << e.what();
  }
  // No temporary folder for the detections the backward pass reads.
  const char* tmpdir = std::getenv("TMPDIR");
  const std::string saved = tmpdir ? tmpdir : "";
  ::setenv("TMPDIR", "/nonexistent/facework", 1);
  options.hand_labels = ParseHandLabels(SimulatedHandLabelsCsv(session, truth, kFrame, 5), "hand.csv", session);
  std::string message;
  try {
    TrackSession(session, TrueCalibration(), options);
  } catch (const Error& e) {
    message = e.what();
  }
  tmpdir ? ::setenv("TMPDIR", saved.c_str(), 1) : ::unsetenv("TMPDIR");
  EXPECT_NE(message.find("no temporary folder for the detections"), std::string::npos) << message;
}

// The rows of a hand-labels CSV whose bead is (keep) or is not (!keep) one
// of `beads`, without the header.
std::string ClickRows(const std::string& csv, const std::vector<std::string>& beads, bool keep) {
  std::string rows;
  for (const std::string& line : Split(csv, '\n')) {
    const std::vector<std::string> fields = Split(line, ',');
    if (fields.size() != 5 || fields[0] == "frame") continue;
    if ((std::find(beads.begin(), beads.end(), fields[2]) != beads.end()) == keep) rows += line + "\n";
  }
  return rows;
}

// Two beads of one colour with each other's places in the chart, left out of
// the clicks on frame kFirst: the labelling from those clicks swaps them.
// Clicked on frames kLater and kLast as well (those two only), they are right
// in every frame, and labelled as often as from the right chart: before
// kFirst and until kLater from the backward pass, after it from the
// corrected forward pass; the same on one thread and in ROI mode.
TEST(SessionTrackingTest, LaterFramesLabelledByHandCorrectTheLabelling) {
  Session session = LoadSession(Generated());
  const std::vector<Trajectory> truth = TrueProjections(session);
  constexpr int64_t kFirst = 4, kLater = 12, kLast = 20;
  const std::string first = SimulatedHandLabelsCsv(session, truth, kFirst, 5);
  const std::string later = SimulatedHandLabelsCsv(session, truth, kLater, 6);
  const std::string last = SimulatedHandLabelsCsv(session, truth, kLast, 7);
  // Two beads of one colour clicked in all three frames in two cameras or
  // more, at least 2 cm apart.
  int a = -1, b = -1;
  for (int i = 0; i < static_cast<int>(session.beads.size()) && b < 0; ++i) {
    const std::vector<std::string> one = {session.beads[i].id};
    const auto clicks = [&](const std::string& csv) { return Split(ClickRows(csv, one, true), '\n').size() - 1; };
    if (clicks(first) < 2 || clicks(later) < 2 || clicks(last) < 2) continue;
    if (a < 0) {
      a = i;
    } else if (session.beads[i].colour == session.beads[a].colour &&
               (Eigen::Map<const Eigen::Vector3d>(session.beads[i].nominal_m->data()) -
                Eigen::Map<const Eigen::Vector3d>(session.beads[a].nominal_m->data()))
                       .norm() > 0.02) {
      b = i;
    }
  }
  ASSERT_GE(b, 0);
  // The pair's labels from the right chart, for comparison.
  const SessionTracks right_chart = TrackSession(session, TrueCalibration(), {});
  std::swap(session.beads[a].nominal_m, session.beads[b].nominal_m);
  const std::vector<std::string> pair = {session.beads[a].id, session.beads[b].id};
  const std::string header = "frame,camera,bead,u,v\n";
  // Wrong labels of the pair in frames [from, to).
  const auto wrong_of_pair = [&](const SessionTracks& tracks, int64_t from, int64_t to) {
    int64_t wrong = 0;
    for (size_t c = 0; c < truth.size(); ++c) {
      for (int64_t f = from; f < to; ++f) {
        for (const auto& [bead, other] : {std::pair<int, int>{a, b}, {b, a}}) {
          if (!tracks.tracks[c].IsValid(f, 3 * bead)) continue;
          const Eigen::Vector2d p(tracks.tracks[c].value(f, 3 * bead), tracks.tracks[c].value(f, 3 * bead + 1));
          wrong += (p - Eigen::Vector2d(truth[c].value(f, 3 * other), truth[c].value(f, 3 * other + 1))).norm() < 2;
        }
      }
    }
    return wrong;
  };
  const int64_t frames = truth[0].num_frames();
  TrackSessionOptions options;
  options.threads = 2;
  options.hand_labels = ParseHandLabels(header + ClickRows(first, pair, false), "hand.csv", session);
  const SessionTracks once = TrackSession(session, TrueCalibration(), options);
  EXPECT_GT(wrong_of_pair(once, 0, kLater), 0) << "the swapped chart places should swap the pair";

  options.hand_labels = ParseHandLabels(
      header + ClickRows(first, pair, false) + ClickRows(later, pair, true) + ClickRows(last, pair, true), "hand.csv",
      session);
  const SessionTracks twice = TrackSession(session, TrueCalibration(), options);
  EXPECT_EQ(twice.first_labelled_frame, 0);
  EXPECT_EQ(wrong_of_pair(twice, 0, frames), 0);
  // As many of the pair's samples labelled as from the right chart.
  int64_t labelled = 0, labelled_right_chart = 0;
  for (const int bead : {a, b}) {
    for (size_t c = 0; c < truth.size(); ++c) {
      for (int64_t f = 0; f < frames; ++f) {
        labelled += twice.tracks[c].IsValid(f, 3 * bead);
        labelled_right_chart += right_chart.tracks[c].IsValid(f, 3 * bead);
      }
    }
  }
  EXPECT_GE(labelled, 0.97 * static_cast<double>(labelled_right_chart));
  const LabelCounts n = CountLabels(session, twice, 0);
  EXPECT_LE(n.wrong, n.labelled / 1000) << n.wrong << " identity errors in " << n.labelled;
  TrackSessionOptions one = options;
  one.threads = 1;
  const SessionTracks again = TrackSession(session, TrueCalibration(), one);
  for (size_t c = 0; c < truth.size(); ++c) EXPECT_EQ(again.tracks[c], twice.tracks[c]) << "camera " << c;
  ASSERT_EQ(again.events.size(), twice.events.size());
  for (size_t i = 0; i < again.events.size(); ++i) {
    EXPECT_EQ(again.events[i].kind, twice.events[i].kind);
    EXPECT_EQ(again.events[i].frame, twice.events[i].frame);
    EXPECT_EQ(again.events[i].camera, twice.events[i].camera);
    EXPECT_EQ(again.events[i].bead, twice.events[i].bead);
  }
  TrackSessionOptions roi = options;
  roi.roi = true;
  const SessionTracks in_windows = TrackSession(session, TrueCalibration(), roi);
  EXPECT_EQ(wrong_of_pair(in_windows, 0, frames), 0);
  const LabelCounts r = CountLabels(session, in_windows, 0);
  EXPECT_LE(r.wrong, r.labelled / 1000) << r.wrong << " identity errors in " << r.labelled << " (ROI)";
}

TEST(SessionTrackingTest, BadInputIsNamed) {
  Session session = LoadSession(Generated());
  // A camera the calibration lacks.
  Calibration partial = TrueCalibration();
  partial.cameras.pop_back();
  try {
    TrackSession(session, partial, {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no camera \"" + session.cameras.back().id + "\""), std::string::npos)
        << e.what();
  }
  // Cameras of different lengths.
  Session shorter = session;
  shorter.cameras[1].footage.num_frames -= 3;
  try {
    TrackSession(shorter, TrueCalibration(), {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("different frame counts"), std::string::npos) << e.what();
  }
  TrackSessionOptions truncate;
  truncate.truncate_to_shortest = true;
  EXPECT_EQ(TrackSession(shorter, TrueCalibration(), truncate).tracks[0].num_frames(),
            shorter.cameras[1].footage.num_frames);
  // A bead without a chart position.
  Session no_chart = session;
  no_chart.beads[4].nominal_m.reset();
  try {
    TrackSession(no_chart, TrueCalibration(), {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/beads/4"), std::string::npos) << e.what();
  }
  // Missing tracks.
  EXPECT_THROW(ReadSessionTracks(session, Generated() / "nowhere"), Error);
}

}  // namespace
}  // namespace facework
