// semnav-eval train-signs: trains the HOG + linear SVM door-sign detector (paper §3.2) on image
// patches labelled by simulator ground truth, writes the model (DIR/sign_detector.yml;
// `--out config` refreshes the shipped config/sign_detector.yml) and train-signs.json, and
// reports precision/recall on HELD-OUT images of another world and seed.
//   training: the office (built in), seeds --seed.., tours of the corridors (every sign), the lab
//             around its tables and the meeting room with the camera sweeping left/right
//             (sinusoid, many view angles) and looking left and right (--quick: one corridor tour)
//   held-out: sim/worlds/signs_hall.json (other rooms, names, plate sizes and heights, a walker),
//             seed --seed + 1000, the look-left/look-right tour of `semnav-eval signs`
// Positives: every detectable sign (>= 90 % visible, inside the image, <= 60 deg off its normal,
// >= 26 px tall) in every frame cropped as a window (box + 10 % margin), plus three jittered
// copies (shift/scale, one widened as a more oblique view). Negatives:
// random windows of the detector's shapes away from every sign, then two rounds of hard negatives
// (detections on training frames away from every sign). The operating point is the lowest
// threshold with detection precision >= 0.98 on the training frames (else the best F1); the
// decision is shifted so it is 0.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>

#include "eval/experiment.h"
#include "eval/scripted_driver.h"
#include "eval/sign_tour.h"
#include "semnav/core/signs/sign_detector.h"
#include "semnav/core/signs/sign_reader.h"
#include "semnav/sim/simulator.h"
#include "semnav/sim/world.h"

namespace semnav::eval {
namespace {

using signs::GrayImage;
using signs::PixelBox;
using signs::SignDetection;
using signs::SignDetector;

struct TrainFrame {
  GrayImage gray;
  CameraIntrinsics k;
  std::vector<sim::SignInView> signs;
};

// True if the window overlaps any sign in view (detectable or not).
bool NearSign(const PixelBox& w, const std::vector<sim::SignInView>& signs) {
  for (const auto& s : signs) {
    const PixelBox b = BoxOf(s);
    const int iw = std::min(w.x + w.width, b.x + b.width) - std::max(w.x, b.x);
    const int ih = std::min(w.y + w.height, b.y + b.height) - std::max(w.y, b.y);
    if (iw > 0 && ih > 0 && static_cast<double>(iw) * ih > 0.1 * b.Area()) return true;
  }
  return false;
}

// Detection P/R on frames at `threshold` (detections below it dropped after NMS).
DetectionCounts Score(const std::vector<std::vector<SignDetection>>& dets,
                      const std::vector<const TrainFrame*>& frames, double threshold,
                      double min_h) {
  DetectionCounts c;
  for (size_t f = 0; f < frames.size(); ++f) {
    std::vector<SignDetection> kept;
    for (const auto& d : dets[f])
      if (d.score > threshold) kept.push_back(d);
    ScoreDetections(kept, frames[f]->signs, frames[f]->k, min_h, &c);
  }
  return c;
}

}  // namespace

Result<ExperimentResult> RunTrainSigns(const EvalContext& ctx) {
  const auto wall0 = std::chrono::steady_clock::now();
  auto office = sim::ParseWorld(sim::DefaultWorldJson());
  if (!office) return std::unexpected(office.error());
  auto hall = LoadHallWorld();
  if (!hall) return std::unexpected(hall.error());
  signs::SignTrainOptions train_opt;
  signs::SignDetectorOptions det_opt;
  const double min_h = det_opt.min_sign_height;
  const signs::HogLayout& layout = train_opt.layout;

  // 1. Training frames: office tours -- the corridors with a sweeping camera (many view angles)
  // and with the look-left/look-right camera (the mapping tour's), the lab around its tables and
  // the meeting room (clutter for the negatives). Positives from every frame, negatives and the
  // frames kept for mining and the operating point from every `keep`-th.
  struct TrainTour {
    const char* name;
    std::vector<Eigen::Vector2d> loop;
    double duration;
    bool sweep;
  };
  std::vector<TrainTour> tours = {
      {"corridors, sweeping camera", OfficeSignLoop(ctx.quick), ctx.quick ? 70.0 : 200.0, true}};
  if (!ctx.quick) {
    tours.push_back({"corridors, looking left and right", OfficeSignLoop(false), 200.0, false});
    tours.push_back({"lab 214 tables (slam loop)", SlamLoop(), 100.0, true});
    tours.push_back({"meeting room (smoke loop)", SmokeLoop(), 60.0, true});
  }
  const int keep = ctx.quick ? 6 : 4;
  std::mt19937 rng(static_cast<std::uint32_t>(ctx.seed * 7919 + 17));
  std::vector<GrayImage> pos, neg;
  long detectable = 0;
  std::uniform_real_distribution<double> jitter(-0.04, 0.04), scale(0.95, 1.05), squeeze(0.65, 1.0),
      oblique(0.7, 1.0), logh(std::log(det_opt.min_sign_height), std::log(det_opt.max_sign_height));
  std::vector<TrainFrame> frames;
  nlohmann::json tours_json = nlohmann::json::array();
  for (size_t i = 0; i < tours.size(); ++i) {
    SignTourOptions tour;
    tour.seed = ctx.seed + i;
    tour.duration = tours[i].duration;
    tour.sweep = tours[i].sweep;
    if (tour.sweep) tour.pan_half_period = 3.0;
    const size_t before = frames.size();
    long n_frames = 0, n_detectable = 0;
    auto st = RunSignTour(
        *office, tours[i].loop, tour, nullptr,
        [&](const sim::Simulator& sim, const RgbdFrame& f,
            const std::optional<LaserScan>&) -> Status {
          const auto view = signs::ViewOf(f);
          const auto in_view = sim.SignsInView();
          for (const auto& s : in_view) {
            if (!Detectable(s, f.intrinsics, min_h)) continue;
            ++n_detectable;
            const PixelBox b = BoxOf(s);
            pos.push_back(signs::CropWindow(view, b, layout));
            // Jittered copies: shifted / scaled boxes (the detector's localization), and a box
            // widened around the plate so it fills less of the window (a more oblique view).
            for (int j = 0; j < 3; ++j) {
              const double f = scale(rng), wide = j == 2 ? 1.0 / oblique(rng) : 1.0;
              const double w = b.width * f * wide, h = b.height * f;
              const double cx = b.x + 0.5 * b.width + jitter(rng) * b.width;
              const double cy = b.y + 0.5 * b.height + jitter(rng) * b.height;
              const PixelBox jb{static_cast<int>(std::lround(cx - 0.5 * w)),
                                static_cast<int>(std::lround(cy - 0.5 * h)),
                                static_cast<int>(std::lround(w)), static_cast<int>(std::lround(h))};
              pos.push_back(signs::CropWindow(view, jb, layout));
            }
          }
          if (n_frames++ % keep != 0) return OkStatus();
          frames.push_back(
              {{f.intrinsics.width, f.intrinsics.height, f.gray}, f.intrinsics, in_view});
          for (int n = 0, tries = 0; n < 8 && tries < 50; ++tries) {
            const int h = static_cast<int>(std::lround(std::exp(logh(rng))));
            const int w = static_cast<int>(std::lround(h * 5.0 / 3.0 * squeeze(rng)));
            if (w >= f.intrinsics.width || h >= f.intrinsics.height) continue;
            std::uniform_int_distribution<int> ux(0, f.intrinsics.width - w),
                uy(0, f.intrinsics.height - h);
            const PixelBox b{ux(rng), uy(rng), w, h};
            if (NearSign(signs::WindowOfSign(b, layout), in_view)) continue;
            neg.push_back(signs::CropWindow(view, b, layout));
            ++n;
          }
          return OkStatus();
        });
    if (!st) return std::unexpected(st.error());
    detectable += n_detectable;
    tours_json.push_back({{"tour", tours[i].name},
                          {"seed", tour.seed},
                          {"duration_s", tour.duration},
                          {"frames", n_frames},
                          {"frames_kept", frames.size() - before},
                          {"detectable_signs", n_detectable}});
  }
  const size_t random_negatives = neg.size();
  if (pos.empty())
    return MakeError(ErrorCode::kFailedPrecondition, "the training tour saw no sign");

  // 2. Train, then hard negatives from detections away from every sign (two rounds).
  auto trained = SignDetector::Train(pos, neg, train_opt);
  if (!trained) return std::unexpected(trained.error());
  SignDetector det = std::move(*trained);
  signs::SignDetectorOptions mine = det_opt;
  mine.svm_threshold = -0.5;
  mine.max_detections = 30;
  std::vector<long> hard_per_round;
  for (int round = 0; round < 2; ++round) {
    long added = 0;
    for (size_t i = round; i < frames.size(); i += 2) {
      auto found = det.Detect(frames[i].gray.View(), mine);
      if (!found) return std::unexpected(found.error());
      for (const auto& d : *found) {
        if (NearSign(signs::WindowOfSign(d.box, layout), frames[i].signs)) continue;
        neg.push_back(signs::CropWindow(frames[i].gray.View(), d.box, layout));
        ++added;
      }
    }
    hard_per_round.push_back(added);
    auto re = SignDetector::Train(pos, neg, train_opt);
    if (!re) return std::unexpected(re.error());
    det = std::move(*re);
  }

  // 3. Operating point: best detection F1 on the training frames.
  std::vector<const TrainFrame*> all_frames;
  std::vector<std::vector<SignDetection>> cand;
  signs::SignDetectorOptions low = det_opt;
  low.svm_threshold = -1.0;
  for (const auto& tf : frames) {
    auto found = det.Detect(tf.gray.View(), low);
    if (!found) return std::unexpected(found.error());
    all_frames.push_back(&tf);
    cand.push_back(std::move(*found));
  }
  // The lowest threshold whose training precision reaches kTargetPrecision: a sign is seen in
  // many frames, so a missed frame costs little, while a false sign costs a wrong landmark (the
  // reader rejects most, not all). Without one, the best F1.
  constexpr double kTargetPrecision = 0.98;
  double best_f1 = -1.0, f1_t = 0.0, best_t = NAN;
  nlohmann::json sweep = nlohmann::json::array();
  for (double t = -1.0; t <= 1.5 + 1e-9; t += 0.05) {
    const DetectionCounts c = Score(cand, all_frames, t, min_h);
    const double p = c.precision(), r = c.recall(), f1 = p + r > 0 ? 2 * p * r / (p + r) : 0.0;
    sweep.push_back({{"threshold", t}, {"precision", p}, {"recall", r}, {"f1", f1}});
    if (f1 > best_f1 + 1e-12) best_f1 = f1, f1_t = t;
    if (std::isnan(best_t) && p >= kTargetPrecision && r > 0) best_t = t;
  }
  if (std::isnan(best_t)) best_t = f1_t;
  det.ShiftDecision(best_t);
  const DetectionCounts train_pr = Score(cand, all_frames, best_t, min_h);

  std::filesystem::create_directories(ctx.out_dir);
  const std::string model_path =
      (std::filesystem::path(ctx.out_dir) / "sign_detector.yml").string();
  if (auto s = det.Save(model_path); !s) return std::unexpected(s.error());
  auto loaded = SignDetector::Load(model_path);  // held-out uses exactly the file's contents
  if (!loaded) return std::unexpected(loaded.error());

  // 4. Held-out: the hall, another seed, the mapping tour's look-left/look-right camera.
  SignTourOptions held;
  held.seed = ctx.seed + 1000;
  held.frame_stride = ctx.quick ? 4 : 2;
  held.duration = ctx.quick ? 50.0 : 95.0;
  auto reader = signs::SignReader::Create();
  if (!reader) return std::unexpected(reader.error());
  DetectionCounts held_pr;
  long held_frames = 0, read_ok = 0, read_tried = 0;
  double detect_ms = 0;
  std::map<std::string, std::pair<long, long>> per_sign;  // text -> (found, detectable)
  std::string example_png;
  nlohmann::json false_positives = nlohmann::json::array();
  auto st = RunSignTour(
      *hall, HallSignLoop(), held, nullptr,
      [&](const sim::Simulator& sim, const RgbdFrame& f,
          const std::optional<LaserScan>&) -> Status {
        ++held_frames;
        const auto view = signs::ViewOf(f);
        const auto t0 = std::chrono::steady_clock::now();
        auto found = loaded->Detect(view, det_opt);
        detect_ms +=
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count();
        if (!found) return std::unexpected(found.error());
        const auto truth = sim.SignsInView();
        const auto match = ScoreDetections(*found, truth, f.intrinsics, min_h, &held_pr);
        for (size_t i = 0; i < truth.size(); ++i)
          if (Detectable(truth[i], f.intrinsics, min_h)) per_sign[TruthText(truth[i])].second++;
        for (size_t d = 0; d < found->size(); ++d) {
          if (match[d] < 0) continue;
          per_sign[TruthText(truth[match[d]])].first++;
          const PixelBox b = (*found)[d].box;
          const int mx = b.width * 15 / 100, my = b.height * 15 / 100;  // as the SignObserver
          const GrayImage patch =
              signs::Crop(view, {b.x - mx, b.y - my, b.width + 2 * mx, b.height + 2 * my});
          auto r = reader->Read(patch.View());
          ++read_tried;
          read_ok += r && r->text == TruthText(truth[match[d]]);
        }
        for (size_t d = 0; d < found->size(); ++d)
          if (match[d] < 0 && false_positives.size() < 30) {
            const auto& b = (*found)[d].box;
            false_positives.push_back({{"frame", held_frames - 1},
                                       {"box", {b.x, b.y, b.width, b.height}},
                                       {"score", (*found)[d].score}});
          }
        const bool has_fp = std::find(match.begin(), match.end(), -1) != match.end();
        if (example_png.empty() && has_fp) {
          cv::Mat img(f.intrinsics.height, f.intrinsics.width, CV_8U,
                      const_cast<std::uint8_t*>(f.gray.data()));
          cv::Mat color;
          cv::cvtColor(img, color, cv::COLOR_GRAY2BGR);
          for (const auto& t : truth)
            cv::rectangle(color, cv::Rect(t.u0, t.v0, t.u1 - t.u0 + 1, t.v1 - t.v0 + 1),
                          {0, 200, 0}, 1);
          for (const auto& d : *found)
            cv::rectangle(color, cv::Rect(d.box.x, d.box.y, d.box.width, d.box.height), {0, 0, 255},
                          2);
          example_png =
              (std::filesystem::path(ctx.out_dir) / "train_signs_heldout_fp.png").string();
          cv::imwrite(example_png, color);
        }
        return OkStatus();
      });
  if (!st) return std::unexpected(st.error());

  ExperimentResult res;
  nlohmann::json signs_json = nlohmann::json::object();
  for (const auto& [text, n] : per_sign)
    signs_json[text] = {{"found", n.first},
                        {"detectable", n.second},
                        {"recall", n.second ? static_cast<double>(n.first) / n.second : 1.0}};
  auto pr_json = [](const DetectionCounts& c) {
    return nlohmann::json{{"true_positives", c.tp},      {"false_positives", c.fp},
                          {"detectable_signs", c.truth}, {"ignored", c.ignored},
                          {"precision", c.precision()},  {"recall", c.recall()}};
  };
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  res.json = {{"experiment", "train-signs"},
              {"seed", ctx.seed},
              {"quick", ctx.quick},
              {"training",
               {{"world", "office (sim/worlds/office.json)"},
                {"tours", tours_json},
                {"frames", frames.size()},
                {"detectable_signs", detectable},
                {"positives", pos.size()},
                {"random_negatives", random_negatives},
                {"hard_negatives_per_round", hard_per_round},
                {"negatives", neg.size()},
                {"svm_c", train_opt.svm_c},
                {"hog",
                 {{"window", {layout.window_width, layout.window_height}},
                  {"block", layout.block_size},
                  {"block_stride", layout.block_stride},
                  {"cell", layout.cell_size},
                  {"bins", layout.bins},
                  {"box_margin", layout.box_margin}}},
                {"threshold_sweep", sweep},
                {"operating_threshold", best_t},
                {"detection", pr_json(train_pr)}}},
              {"held_out",
               {{"world", "sim/worlds/signs_hall.json"},
                {"seed", held.seed},
                {"duration_s", held.duration},
                {"frames", held_frames},
                {"detection", pr_json(held_pr)},
                {"per_sign", signs_json},
                {"unmatched_detections", false_positives},
                {"ocr_exact_match_on_true_detections",
                 read_tried ? static_cast<double>(read_ok) / read_tried : 0.0},
                {"ocr_reads", read_tried},
                {"detect_ms_per_frame", held_frames ? detect_ms / held_frames : 0.0}}},
              {"match_iou", 0.5},
              {"model_file", model_path},
              {"wall_time_s", wall}};
  if (!example_png.empty()) res.plots.push_back(example_png);
  res.table = {
      {"training frames / detectable signs",
       std::to_string(frames.size()) + " / " + std::to_string(detectable)},
      {"patches (pos / neg)", std::to_string(pos.size()) + " / " + std::to_string(neg.size())},
      {"operating threshold (shifted to 0)", FixedPoint(best_t, 2)},
      {"training precision / recall",
       FixedPoint(train_pr.precision()) + " / " + FixedPoint(train_pr.recall())},
      {"held-out frames", std::to_string(held_frames)},
      {"held-out precision / recall",
       FixedPoint(held_pr.precision()) + " / " + FixedPoint(held_pr.recall())},
      {"held-out OCR exact match (true detections)",
       FixedPoint(read_tried ? static_cast<double>(read_ok) / read_tried : 0.0)},
      {"detect ms per frame", FixedPoint(held_frames ? detect_ms / held_frames : 0.0, 1)},
      {"model", model_path}};
  res.checks.push_back(
      {"held-out precision >= 0.9", held_pr.precision() >= 0.9, FixedPoint(held_pr.precision())});
  res.checks.push_back(
      {"held-out recall >= 0.8", held_pr.recall() >= 0.8, FixedPoint(held_pr.recall())});
  return res;
}

}  // namespace semnav::eval
