// HOG + SVM sign detector (paper §3.2) on synthetic plates: training separates plates from wall
// clutter, detection localizes plates at several scales, the model file round-trips.
#include "semnav/core/signs/sign_detector.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <random>

namespace semnav::signs {
namespace {

GrayImage Wall(int w, int h, std::mt19937* rng) {
  GrayImage im{w, h, std::vector<std::uint8_t>(static_cast<size_t>(w) * h)};
  std::uniform_real_distribution<double> base(150, 210), tilt(-0.08, 0.08);
  std::normal_distribution<double> noise(0, 2.0);
  const double b = base(*rng), tx = tilt(*rng), ty = tilt(*rng);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u)
      im.pixels[static_cast<size_t>(v) * w + u] =
          static_cast<std::uint8_t>(std::clamp(b + tx * u + ty * v + noise(*rng), 0.0, 255.0));
  return im;
}

void Fill(GrayImage* im, int x0, int y0, int x1, int y1, int value) {
  for (int v = std::max(0, y0); v < std::min(im->height, y1); ++v)
    for (int u = std::max(0, x0); u < std::min(im->width, x1); ++u)
      im->pixels[static_cast<size_t>(v) * im->width + u] = static_cast<std::uint8_t>(value);
}

// A plate: light background, dark frame, a row of three large "digits" and two lines of small
// "letters" (dark bars), like the simulator's signs.
void DrawPlate(GrayImage* im, const PixelBox& b, std::mt19937* rng) {
  const int bt = std::max(1, b.height / 22);
  Fill(im, b.x, b.y, b.x + b.width, b.y + b.height, 45);
  Fill(im, b.x + bt, b.y + bt, b.x + b.width - bt, b.y + b.height - bt, 240);
  std::uniform_int_distribution<int> pick(0, 2);
  const int dh = b.height * 28 / 100, dw = std::max(2, b.width / 9);
  for (int i = 0; i < 3; ++i) {
    const int x = b.x + b.width / 2 - (3 * dw + 2 * dw / 3) / 2 + i * (dw + dw / 3);
    const int y = b.y + b.height * 13 / 100;
    const int stroke = std::max(1, dw / 4);
    Fill(im, x, y, x + dw, y + stroke, 25);
    Fill(im, x + dw - stroke, y, x + dw, y + dh, 25);
    if (pick(*rng)) Fill(im, x, y + dh / 2, x + dw, y + dh / 2 + stroke, 25);
    Fill(im, x, y + dh - stroke, x + dw, y + dh, 25);
  }
  for (int line = 0; line < 2; ++line) {
    const int y = b.y + b.height * (50 + 24 * line) / 100, lh = b.height * 16 / 100;
    int x = b.x + b.width / 8;
    while (x < b.x + b.width * 7 / 8) {
      const int cw = std::max(1, b.width / 18 + pick(*rng) - 1);
      Fill(im, x, y, x + std::max(1, cw / 3), y + lh, 25);
      Fill(im, x, y + lh - std::max(1, cw / 4), x + cw, y + lh, 25);
      x += cw + std::max(1, b.width / 40);
    }
  }
}

// Wall clutter: a door-frame edge, a plain bright panel, a dark box.
void DrawClutter(GrayImage* im, std::mt19937* rng) {
  std::uniform_int_distribution<int> ux(0, im->width - 1), uy(0, im->height - 1), sz(15, 90);
  for (int i = 0; i < 3; ++i) {
    const int x = ux(*rng), y = uy(*rng), s = sz(*rng);
    switch (i) {
      case 0:
        Fill(im, x, 0, x + s / 4, im->height, 120);
        break;
      case 1:
        Fill(im, x, y, x + s, y + s * 2 / 3, 235);
        break;
      default:
        Fill(im, x, y, x + s, y + s / 2, 70);
        break;
    }
  }
}

struct Data {
  std::vector<GrayImage> pos, neg;
};

Data MakeTrainingData(const HogLayout& layout, int n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  Data d;
  std::uniform_int_distribution<int> height(24, 90), jitter(-2, 2);
  for (int i = 0; i < n; ++i) {
    GrayImage im = Wall(320, 240, &rng);
    DrawClutter(&im, &rng);
    const int h = height(rng), w = h * 5 / 3;
    const PixelBox b{100 + jitter(rng) * 5, 60 + jitter(rng) * 5, w, h};
    DrawPlate(&im, b, &rng);
    d.pos.push_back(
        CropWindow(im.View(), {b.x + jitter(rng), b.y + jitter(rng), b.width, b.height}, layout));
    // Negatives: windows away from the plate.
    std::uniform_int_distribution<int> nh(20, 100), nx(0, 300), ny(0, 220);
    for (int k = 0; k < 4; ++k) {
      const int hh = nh(rng);
      const PixelBox c{nx(rng), ny(rng), hh * 5 / 3, hh};
      if (IntersectionOverUnion(c, b) > 0.05) continue;
      d.neg.push_back(CropWindow(im.View(), c, layout));
    }
  }
  return d;
}

// Trained once for all tests (a few seconds).
const SignDetector& TrainedDetector() {
  static const SignDetector det = [] {
    SignTrainOptions o;
    const Data d = MakeTrainingData(o.layout, 150, 11);
    auto r = SignDetector::Train(d.pos, d.neg, o);
    EXPECT_TRUE(r.has_value()) << (r ? "" : r.error().message);
    return std::move(*r);
  }();
  return det;
}

TEST(SignDetector, TrainingSeparatesPlatesFromClutterOnHeldOutPatches) {
  const SignDetector& det = TrainedDetector();
  const Data test = MakeTrainingData(det.layout(), 60, 99);
  int tp = 0, tn = 0;
  for (const auto& p : test.pos) tp += det.Score(p) > 0;
  for (const auto& n : test.neg) tn += det.Score(n) <= 0;
  EXPECT_GE(tp, static_cast<int>(0.9 * test.pos.size()));
  EXPECT_GE(tn, static_cast<int>(0.95 * test.neg.size()));
}

// A cluttered wall with two plates, `small` and `large`.
constexpr PixelBox kSmallPlate{40, 40, 50, 30}, kLargePlate{240, 120, 150, 90};
GrayImage TwoPlates(std::mt19937* rng) {
  GrayImage im = Wall(480, 320, rng);
  DrawClutter(&im, rng);
  DrawPlate(&im, kSmallPlate, rng);
  DrawPlate(&im, kLargePlate, rng);
  return im;
}

TEST(SignDetector, DetectsPlatesAtTwoScalesAndNothingOnClutter) {
  const SignDetector& det = TrainedDetector();
  std::mt19937 rng(5);
  const GrayImage im = TwoPlates(&rng);
  const PixelBox small = kSmallPlate, large = kLargePlate;
  auto found = det.Detect(im.View());
  ASSERT_TRUE(found.has_value()) << found.error().message;
  bool got_small = false, got_large = false;
  for (const auto& d : *found) {
    got_small |= IntersectionOverUnion(d.box, small) >= 0.5;
    got_large |= IntersectionOverUnion(d.box, large) >= 0.5;
    EXPECT_TRUE(IntersectionOverUnion(d.box, small) >= 0.3 ||
                IntersectionOverUnion(d.box, large) >= 0.3)
        << "false positive at " << d.box.x << "," << d.box.y << " " << d.box.width << "x"
        << d.box.height << " score " << d.score;
  }
  EXPECT_TRUE(got_small);
  EXPECT_TRUE(got_large);
  for (size_t i = 1; i < found->size(); ++i) EXPECT_GE((*found)[i - 1].score, (*found)[i].score);

  GrayImage empty = Wall(480, 320, &rng);
  DrawClutter(&empty, &rng);
  auto none = det.Detect(empty.View());
  ASSERT_TRUE(none.has_value());
  EXPECT_TRUE(none->empty());
}

// A filter only skips windows: accepting all gives the unfiltered result, accepting the windows
// near one plate finds that plate with the same score and nothing else, rejecting all nothing.
TEST(SignDetector, FilteredSearchScoresTheAcceptedWindowsAsTheFullSearch) {
  const SignDetector& det = TrainedDetector();
  std::mt19937 rng(5);
  const GrayImage im = TwoPlates(&rng);
  const PixelBox large = kLargePlate;
  SignDetectorOptions o;
  o.svm_threshold = -0.5;  // weak windows too, so that many are compared
  auto full = det.Detect(im.View(), o);
  ASSERT_TRUE(full.has_value());
  ASSERT_GE(full->size(), 2u);
  int calls = 0;
  auto all = det.Detect(im.View(), o, [&](const PixelBox&) { return ++calls, true; });
  ASSERT_TRUE(all.has_value());
  EXPECT_GT(calls, 1000);
  ASSERT_EQ(all->size(), full->size());
  for (size_t i = 0; i < full->size(); ++i) {
    EXPECT_EQ((*all)[i].box.x, (*full)[i].box.x);
    EXPECT_EQ((*all)[i].box.y, (*full)[i].box.y);
    EXPECT_EQ((*all)[i].box.width, (*full)[i].box.width);
    EXPECT_DOUBLE_EQ((*all)[i].score, (*full)[i].score);
  }
  // Near the large plate: its detection, the same score, nothing at the small one.
  const auto near_large = [&](const PixelBox& b) { return IntersectionOverUnion(b, large) > 0.2; };
  auto some = det.Detect(im.View(), o, near_large);
  ASSERT_TRUE(some.has_value());
  ASSERT_FALSE(some->empty());
  const auto best_full = std::find_if(full->begin(), full->end(), [&](const SignDetection& d) {
    return IntersectionOverUnion(d.box, large) >= 0.5;
  });
  ASSERT_NE(best_full, full->end());
  EXPECT_DOUBLE_EQ(some->front().score, best_full->score);
  for (const auto& d : *some) EXPECT_TRUE(near_large(d.box));
  auto none = det.Detect(im.View(), o, [](const PixelBox&) { return false; });
  ASSERT_TRUE(none.has_value());
  EXPECT_TRUE(none->empty());
}

TEST(SignDetector, ModelFileRoundTripsAndShiftsItsDecision) {
  const SignDetector& det = TrainedDetector();
  const auto path = std::filesystem::temp_directory_path() / "semnav_sign_detector_test.yml";
  ASSERT_TRUE(det.Save(path.string()).has_value());
  // One weight vector (1008 floats) and the layout: no uncompressed support vectors.
  EXPECT_LT(std::filesystem::file_size(path), 64u * 1024u);
  auto back = SignDetector::Load(path.string());
  ASSERT_TRUE(back.has_value()) << back.error().message;
  const Data test = MakeTrainingData(det.layout(), 10, 4);
  for (const auto& p : test.pos) EXPECT_NEAR(back->Score(p), det.Score(p), 1e-5);
  for (const auto& n : test.neg) EXPECT_NEAR(back->Score(n), det.Score(n), 1e-5);
  EXPECT_EQ(back->layout().window_width, det.layout().window_width);
  // A shifted model keeps its shift through the file.
  back->ShiftDecision(0.5);
  EXPECT_NEAR(back->Score(test.pos[0]), det.Score(test.pos[0]) - 0.5, 1e-4);
  ASSERT_TRUE(back->Save(path.string()).has_value());
  auto shifted = SignDetector::Load(path.string());
  ASSERT_TRUE(shifted.has_value());
  EXPECT_NEAR(shifted->Score(test.pos[0]), det.Score(test.pos[0]) - 0.5, 1e-4);
  std::filesystem::remove(path);
}

TEST(SignDetector, LoadErrorsAreReturned) {
  EXPECT_EQ(SignDetector::Load("/nonexistent/sign_detector.yml").error().code, ErrorCode::kIo);
  const auto path = std::filesystem::temp_directory_path() / "semnav_sign_detector_bad.yml";
  std::ofstream(path) << "%YAML:1.0\n---\nsomething_else: 3\n";
  EXPECT_EQ(SignDetector::Load(path.string()).error().code, ErrorCode::kCorrupt);
  std::ofstream(path, std::ios::trunc) << "not yaml at all {{{";
  EXPECT_EQ(SignDetector::Load(path.string()).error().code, ErrorCode::kCorrupt);
  std::filesystem::remove(path);
}

TEST(SignDetector, OptionsAreValidated) {
  EXPECT_TRUE(SignDetectorOptions{}.Validate().has_value());
  SignDetectorOptions o;
  o.scale_step = 1.0;
  EXPECT_FALSE(o.Validate().has_value());
  o = {};
  o.aspect_squeezes.clear();
  EXPECT_FALSE(o.Validate().has_value());
  o = {};
  o.min_sign_height = 200;
  EXPECT_FALSE(o.Validate().has_value());
  SignTrainOptions t;
  EXPECT_TRUE(t.Validate().has_value());
  t.layout.window_width = 60;  // not tiled by 16 px blocks at 8 px strides
  EXPECT_FALSE(t.Validate().has_value());
  EXPECT_FALSE(SignDetector::Train({}, {}, SignTrainOptions{}).has_value());
}

TEST(SignBoxes, WindowAndSignBoxesAreInverse) {
  HogLayout l;
  const PixelBox b{30, 40, 100, 60};
  const PixelBox w = WindowOfSign(b, l);
  EXPECT_EQ(w.width, 120);
  EXPECT_EQ(w.height, 72);
  const PixelBox back = SignOfWindow(w, l);
  EXPECT_EQ(back.x, b.x);
  EXPECT_EQ(back.y, b.y);
  EXPECT_EQ(back.width, b.width);
  EXPECT_EQ(back.height, b.height);
  EXPECT_NEAR(IntersectionOverUnion({0, 0, 10, 10}, {5, 0, 10, 10}), 50.0 / 150.0, 1e-12);
  EXPECT_EQ(IntersectionOverUnion({0, 0, 10, 10}, {20, 0, 10, 10}), 0.0);
  const PixelBox c = Clip({-5, -5, 20, 20}, 10, 10);
  EXPECT_EQ(c.x, 0);
  EXPECT_EQ(c.width, 10);
}

}  // namespace
}  // namespace semnav::signs
