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
// (detections on training frames away from every sign). The operating point is the threshold
// with the best detection F1 on the training frames; the decision is shifted so it is 0.
// The full run (not --quick) at seed 1 must write the shipped config/sign_detector.yml byte for
// byte: the tours, the draws (one seeded std::mt19937) and OpenCV's HOG and linear SVM are
// deterministic.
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

#ifndef SEMNAV_SOURCE_DIR
#define SEMNAV_SOURCE_DIR "."
#endif

namespace semnav::eval {
namespace {

constexpr const char* kShippedSignModel = SEMNAV_SOURCE_DIR "/config/sign_detector.yml";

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

// The training patches and frames of step 1.
struct Training {
  std::vector<GrayImage> pos, neg;
  std::vector<TrainFrame> frames;
  nlohmann::json tours_json = nlohmann::json::array();
  long detectable = 0;
  size_t random_negatives = 0;
};

// The training draws: one generator and its distributions, in the order they are drawn.
struct Sampler {
  std::mt19937 rng;
  std::uniform_real_distribution<double> jitter, scale, squeeze, oblique, logh;
};

struct TrainTour {
  const char* name;
  std::vector<Eigen::Vector2d> loop;
  double duration;
  bool sweep;
};

// The office tours -- the corridors with a sweeping camera (many view angles) and with the
// look-left/look-right camera (the mapping tour's), the lab around its tables and the meeting
// room (clutter for the negatives).
std::vector<TrainTour> TrainTours(bool quick) {
  std::vector<TrainTour> tours = {
      {"corridors, sweeping camera", OfficeSignLoop(quick), quick ? 70.0 : 200.0, true}};
  if (!quick) {
    tours.push_back({"corridors, looking left and right", OfficeSignLoop(false), 200.0, false});
    tours.push_back({"lab 214 tables (slam loop)", SlamLoop(), 100.0, true});
    tours.push_back({"meeting room (smoke loop)", SmokeLoop(), 60.0, true});
  }
  return tours;
}

// Positives: the sign's window and three jittered copies.
void AddPositives(const signs::GrayView& view, const PixelBox& b, const signs::HogLayout& layout,
                  Sampler* sm, std::vector<GrayImage>* pos) {
  auto& rng = sm->rng;
  pos->push_back(signs::CropWindow(view, b, layout));
  // Jittered copies: shifted / scaled boxes (the detector's localization), and a box
  // widened around the plate so it fills less of the window (a more oblique view).
  for (int j = 0; j < 3; ++j) {
    const double f = sm->scale(rng), wide = j == 2 ? 1.0 / sm->oblique(rng) : 1.0;
    const double w = b.width * f * wide, h = b.height * f;
    const double cx = b.x + 0.5 * b.width + sm->jitter(rng) * b.width;
    const double cy = b.y + 0.5 * b.height + sm->jitter(rng) * b.height;
    const PixelBox jb{static_cast<int>(std::lround(cx - 0.5 * w)),
                      static_cast<int>(std::lround(cy - 0.5 * h)), static_cast<int>(std::lround(w)),
                      static_cast<int>(std::lround(h))};
    pos->push_back(signs::CropWindow(view, jb, layout));
  }
}

// Negatives: up to 8 random windows of the detector's shapes away from every sign in view.
void AddRandomNegatives(const signs::GrayView& view, const CameraIntrinsics& k,
                        const std::vector<sim::SignInView>& in_view, const signs::HogLayout& layout,
                        Sampler* sm, std::vector<GrayImage>* neg) {
  auto& rng = sm->rng;
  for (int n = 0, tries = 0; n < 8 && tries < 50; ++tries) {
    const int h = static_cast<int>(std::lround(std::exp(sm->logh(rng))));
    const int w = static_cast<int>(std::lround(h * 5.0 / 3.0 * sm->squeeze(rng)));
    if (w >= k.width || h >= k.height) continue;
    std::uniform_int_distribution<int> ux(0, k.width - w), uy(0, k.height - h);
    const PixelBox b{ux(rng), uy(rng), w, h};
    if (NearSign(signs::WindowOfSign(b, layout), in_view)) continue;
    neg->push_back(signs::CropWindow(view, b, layout));
    ++n;
  }
}

// 1. Training frames from the office tours. Positives from every frame, negatives and the
// frames kept for mining and the operating point from every `keep`-th.
Status CollectTraining(const EvalContext& ctx, const sim::World& office, double min_h,
                       const signs::SignDetectorOptions& det_opt, const signs::HogLayout& layout,
                       Training* tr) {
  const std::vector<TrainTour> tours = TrainTours(ctx.quick);
  const int keep = ctx.quick ? 6 : 4;
  Sampler sm{std::mt19937(static_cast<std::uint32_t>(ctx.seed * 7919 + 17)),
             std::uniform_real_distribution<double>(-0.04, 0.04),
             std::uniform_real_distribution<double>(0.95, 1.05),
             std::uniform_real_distribution<double>(0.65, 1.0),
             std::uniform_real_distribution<double>(0.7, 1.0),
             std::uniform_real_distribution<double>(std::log(det_opt.min_sign_height),
                                                    std::log(det_opt.max_sign_height))};
  for (size_t i = 0; i < tours.size(); ++i) {
    SignTourOptions tour;
    tour.seed = ctx.seed + i;
    tour.duration = tours[i].duration;
    tour.sweep = tours[i].sweep;
    if (tour.sweep) tour.pan_half_period = 3.0;
    const size_t before = tr->frames.size();
    long n_frames = 0, n_detectable = 0;
    auto st = RunSignTour(
        office, tours[i].loop, tour, nullptr,
        [&](const sim::Simulator& sim, const RgbdFrame& f,
            const std::optional<LaserScan>&) -> Status {
          const auto view = signs::ViewOf(f);
          const auto in_view = sim.SignsInView();
          for (const auto& s : in_view) {
            if (!Detectable(s, f.intrinsics, min_h)) continue;
            ++n_detectable;
            AddPositives(view, BoxOf(s), layout, &sm, &tr->pos);
          }
          if (n_frames++ % keep != 0) return OkStatus();
          tr->frames.push_back(
              {{f.intrinsics.width, f.intrinsics.height, f.gray}, f.intrinsics, in_view});
          AddRandomNegatives(view, f.intrinsics, in_view, layout, &sm, &tr->neg);
          return OkStatus();
        });
    if (!st) return std::unexpected(st.error());
    tr->detectable += n_detectable;
    tr->tours_json.push_back({{"tour", tours[i].name},
                              {"seed", tour.seed},
                              {"duration_s", tour.duration},
                              {"frames", n_frames},
                              {"frames_kept", tr->frames.size() - before},
                              {"detectable_signs", n_detectable}});
  }
  tr->random_negatives = tr->neg.size();
  return {};
}

// 2. Train, then hard negatives from detections away from every sign (two rounds).
Result<SignDetector> TrainWithHardNegatives(Training* tr, const signs::SignTrainOptions& train_opt,
                                            const signs::SignDetectorOptions& det_opt,
                                            std::vector<long>* hard_per_round) {
  const signs::HogLayout& layout = train_opt.layout;
  auto trained = SignDetector::Train(tr->pos, tr->neg, train_opt);
  if (!trained) return std::unexpected(trained.error());
  SignDetector det = std::move(*trained);
  signs::SignDetectorOptions mine = det_opt;
  mine.svm_threshold = -0.5;
  mine.max_detections = 30;
  const auto& frames = tr->frames;
  for (int round = 0; round < 2; ++round) {
    long added = 0;
    for (size_t i = round; i < frames.size(); i += 2) {
      auto found = det.Detect(frames[i].gray.View(), mine);
      if (!found) return std::unexpected(found.error());
      for (const auto& d : *found) {
        if (NearSign(signs::WindowOfSign(d.box, layout), frames[i].signs)) continue;
        tr->neg.push_back(signs::CropWindow(frames[i].gray.View(), d.box, layout));
        ++added;
      }
    }
    hard_per_round->push_back(added);
    auto re = SignDetector::Train(tr->pos, tr->neg, train_opt);
    if (!re) return std::unexpected(re.error());
    det = std::move(*re);
  }
  return det;
}

struct OperatingPoint {
  nlohmann::json sweep = nlohmann::json::array();
  double threshold = NAN;
  DetectionCounts train_pr;
};

// 3. Operating point on the training frames; shifts det's decision so it is 0.
Result<OperatingPoint> ChooseOperatingPoint(const std::vector<TrainFrame>& frames,
                                            const signs::SignDetectorOptions& det_opt, double min_h,
                                            SignDetector* det) {
  std::vector<const TrainFrame*> all_frames;
  std::vector<std::vector<SignDetection>> cand;
  signs::SignDetectorOptions low = det_opt;
  low.svm_threshold = -1.0;
  for (const auto& tf : frames) {
    auto found = det->Detect(tf.gray.View(), low);
    if (!found) return std::unexpected(found.error());
    all_frames.push_back(&tf);
    cand.push_back(std::move(*found));
  }
  // The threshold with the best F1 (the lowest of equals). Not the lowest threshold reaching a
  // precision target: these frames hold ~90 detectable signs, so a target of 0.98 allows one
  // false positive, and one strong false positive moved that threshold from 0.00 to 1.30
  // (training recall 0.92 -> 0.14, held-out recall 0.08) when the simulated tours changed.
  OperatingPoint op;
  double best_f1 = -1.0, best_t = 0.0;
  for (double t = -1.0; t <= 1.5 + 1e-9; t += 0.05) {
    const DetectionCounts c = Score(cand, all_frames, t, min_h);
    const double p = c.precision(), r = c.recall(), f1 = p + r > 0 ? 2 * p * r / (p + r) : 0.0;
    op.sweep.push_back({{"threshold", t}, {"precision", p}, {"recall", r}, {"f1", f1}});
    if (f1 > best_f1 + 1e-12) best_f1 = f1, best_t = t;
  }
  det->ShiftDecision(best_t);
  op.threshold = best_t;
  op.train_pr = Score(cand, all_frames, best_t, min_h);
  return op;
}

// What the held-out tour measures.
struct HeldOut {
  SignTourOptions tour;
  DetectionCounts pr;
  long frames = 0, read_ok = 0, read_tried = 0;
  double detect_ms = 0;
  std::map<std::string, std::pair<long, long>> per_sign;  // text -> (found, detectable)
  std::string example_png;
  nlohmann::json false_positives = nlohmann::json::array();
};

// OCR of each true detection, as the SignObserver crops it.
void ReadMatched(const signs::GrayView& view, const std::vector<SignDetection>& found,
                 const std::vector<int>& match, const std::vector<sim::SignInView>& truth,
                 signs::SignReader& reader, HeldOut* ho) {
  for (size_t d = 0; d < found.size(); ++d) {
    if (match[d] < 0) continue;
    ho->per_sign[TruthText(truth[match[d]])].first++;
    const PixelBox b = found[d].box;
    const int mx = b.width * 15 / 100, my = b.height * 15 / 100;  // as the SignObserver
    const GrayImage patch =
        signs::Crop(view, {b.x - mx, b.y - my, b.width + 2 * mx, b.height + 2 * my});
    auto r = reader.Read(patch.View());
    ++ho->read_tried;
    ho->read_ok += r && r->text == TruthText(truth[match[d]]);
  }
}

// The first held-out frame with a false positive, truth green and detections red.
void WriteFpExample(const EvalContext& ctx, const RgbdFrame& f,
                    const std::vector<sim::SignInView>& truth,
                    const std::vector<SignDetection>& found, HeldOut* ho) {
  cv::Mat img(f.intrinsics.height, f.intrinsics.width, CV_8U,
              const_cast<std::uint8_t*>(f.gray.data()));
  cv::Mat color;
  cv::cvtColor(img, color, cv::COLOR_GRAY2BGR);
  for (const auto& t : truth)
    cv::rectangle(color, cv::Rect(t.u0, t.v0, t.u1 - t.u0 + 1, t.v1 - t.v0 + 1), {0, 200, 0}, 1);
  for (const auto& d : found)
    cv::rectangle(color, cv::Rect(d.box.x, d.box.y, d.box.width, d.box.height), {0, 0, 255}, 2);
  ho->example_png = (std::filesystem::path(ctx.out_dir) / "train_signs_heldout_fp.png").string();
  cv::imwrite(ho->example_png, color);
}

// 4. Held-out: the hall, another seed, the mapping tour's look-left/look-right camera.
Status RunHeldOut(const EvalContext& ctx, const sim::World& hall, const SignDetector& model,
                  const signs::SignDetectorOptions& det_opt, double min_h, HeldOut* ho) {
  ho->tour.seed = ctx.seed + 1000;
  ho->tour.frame_stride = ctx.quick ? 4 : 2;
  ho->tour.duration = ctx.quick ? 50.0 : 95.0;
  auto reader = signs::SignReader::Create();
  if (!reader) return std::unexpected(reader.error());
  return RunSignTour(
      hall, HallSignLoop(), ho->tour, nullptr,
      [&](const sim::Simulator& sim, const RgbdFrame& f,
          const std::optional<LaserScan>&) -> Status {
        ++ho->frames;
        const auto view = signs::ViewOf(f);
        const auto t0 = std::chrono::steady_clock::now();
        auto found = model.Detect(view, det_opt);
        ho->detect_ms +=
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count();
        if (!found) return std::unexpected(found.error());
        const auto truth = sim.SignsInView();
        const auto match = ScoreDetections(*found, truth, f.intrinsics, min_h, &ho->pr);
        for (size_t i = 0; i < truth.size(); ++i)
          if (Detectable(truth[i], f.intrinsics, min_h)) ho->per_sign[TruthText(truth[i])].second++;
        ReadMatched(view, *found, match, truth, *reader, ho);
        for (size_t d = 0; d < found->size(); ++d)
          if (match[d] < 0 && ho->false_positives.size() < 30) {
            const auto& b = (*found)[d].box;
            ho->false_positives.push_back({{"frame", ho->frames - 1},
                                           {"box", {b.x, b.y, b.width, b.height}},
                                           {"score", (*found)[d].score}});
          }
        const bool has_fp = std::find(match.begin(), match.end(), -1) != match.end();
        if (ho->example_png.empty() && has_fp) WriteFpExample(ctx, f, truth, *found, ho);
        return OkStatus();
      });
}

nlohmann::json PrJson(const DetectionCounts& c) {
  return nlohmann::json{{"true_positives", c.tp},      {"false_positives", c.fp},
                        {"detectable_signs", c.truth}, {"ignored", c.ignored},
                        {"precision", c.precision()},  {"recall", c.recall()}};
}

// The training part of train-signs.json.
nlohmann::json TrainingJson(const Training& tr, const signs::SignTrainOptions& train_opt,
                            const std::vector<long>& hard_per_round, const OperatingPoint& op) {
  const signs::HogLayout& layout = train_opt.layout;
  return {{"world", "office (sim/worlds/office.json)"},
          {"tours", tr.tours_json},
          {"frames", tr.frames.size()},
          {"detectable_signs", tr.detectable},
          {"positives", tr.pos.size()},
          {"random_negatives", tr.random_negatives},
          {"hard_negatives_per_round", hard_per_round},
          {"negatives", tr.neg.size()},
          {"svm_c", train_opt.svm_c},
          {"hog",
           {{"window", {layout.window_width, layout.window_height}},
            {"block", layout.block_size},
            {"block_stride", layout.block_stride},
            {"cell", layout.cell_size},
            {"bins", layout.bins},
            {"box_margin", layout.box_margin}}},
          {"threshold_sweep", op.sweep},
          {"operating_threshold", op.threshold},
          {"detection", PrJson(op.train_pr)}};
}

// The held-out part of train-signs.json.
nlohmann::json HeldOutJson(const HeldOut& ho) {
  nlohmann::json signs_json = nlohmann::json::object();
  for (const auto& [text, n] : ho.per_sign)
    signs_json[text] = {{"found", n.first},
                        {"detectable", n.second},
                        {"recall", n.second ? static_cast<double>(n.first) / n.second : 1.0}};
  return {{"world", "sim/worlds/signs_hall.json"},
          {"seed", ho.tour.seed},
          {"duration_s", ho.tour.duration},
          {"frames", ho.frames},
          {"detection", PrJson(ho.pr)},
          {"per_sign", signs_json},
          {"unmatched_detections", ho.false_positives},
          {"ocr_exact_match_on_true_detections",
           ho.read_tried ? static_cast<double>(ho.read_ok) / ho.read_tried : 0.0},
          {"ocr_reads", ho.read_tried},
          {"detect_ms_per_frame", ho.frames ? ho.detect_ms / ho.frames : 0.0}};
}

// The printed table and the held-out checks.
void ReportTable(const Training& tr, const OperatingPoint& op, const HeldOut& ho,
                 const std::string& model_path, ExperimentResult* res) {
  res->table = {{"training frames / detectable signs",
                 std::to_string(tr.frames.size()) + " / " + std::to_string(tr.detectable)},
                {"patches (pos / neg)",
                 std::to_string(tr.pos.size()) + " / " + std::to_string(tr.neg.size())},
                {"operating threshold (shifted to 0)", FixedPoint(op.threshold, 2)},
                {"training precision / recall",
                 FixedPoint(op.train_pr.precision()) + " / " + FixedPoint(op.train_pr.recall())},
                {"held-out frames", std::to_string(ho.frames)},
                {"held-out precision / recall",
                 FixedPoint(ho.pr.precision()) + " / " + FixedPoint(ho.pr.recall())},
                {"held-out OCR exact match (true detections)",
                 FixedPoint(ho.read_tried ? static_cast<double>(ho.read_ok) / ho.read_tried : 0.0)},
                {"detect ms per frame", FixedPoint(ho.frames ? ho.detect_ms / ho.frames : 0.0, 1)},
                {"model", model_path}};
  res->checks.push_back(
      {"held-out precision >= 0.9", ho.pr.precision() >= 0.9, FixedPoint(ho.pr.precision())});
  res->checks.push_back(
      {"held-out recall >= 0.8", ho.pr.recall() >= 0.8, FixedPoint(ho.pr.recall())});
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

  Training tr;
  if (auto st = CollectTraining(ctx, *office, min_h, det_opt, train_opt.layout, &tr); !st)
    return std::unexpected(st.error());
  if (tr.pos.empty())
    return MakeError(ErrorCode::kFailedPrecondition, "the training tour saw no sign");

  std::vector<long> hard_per_round;
  auto det = TrainWithHardNegatives(&tr, train_opt, det_opt, &hard_per_round);
  if (!det) return std::unexpected(det.error());
  auto op = ChooseOperatingPoint(tr.frames, det_opt, min_h, &*det);
  if (!op) return std::unexpected(op.error());

  std::filesystem::create_directories(ctx.out_dir);
  const std::string model_path =
      (std::filesystem::path(ctx.out_dir) / "sign_detector.yml").string();
  const std::string shipped = ReadFileBytes(kShippedSignModel);  // before `--out config` writes
  if (auto s = det->Save(model_path); !s) return std::unexpected(s.error());
  auto loaded = SignDetector::Load(model_path);  // held-out uses exactly the file's contents
  if (!loaded) return std::unexpected(loaded.error());

  HeldOut ho;
  if (auto st = RunHeldOut(ctx, *hall, *loaded, det_opt, min_h, &ho); !st)
    return std::unexpected(st.error());

  ExperimentResult res;
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  res.json = {
      {"experiment", "train-signs"}, {"seed", ctx.seed},
      {"quick", ctx.quick},          {"training", TrainingJson(tr, train_opt, hard_per_round, *op)},
      {"held_out", HeldOutJson(ho)}, {"match_iou", 0.5},
      {"model_file", model_path},    {"wall_time_s", wall}};
  if (!ho.example_png.empty()) res.plots.push_back(ho.example_png);
  ReportTable(tr, *op, ho, model_path, &res);
  if (!ctx.quick && ctx.seed == 1)  // the shipped model's run
    res.checks.push_back(ShippedFileCheck("sign_detector.yml", shipped, ReadFileBytes(model_path),
                                          "semnav-eval train-signs --out config"));
  return res;
}

}  // namespace semnav::eval
