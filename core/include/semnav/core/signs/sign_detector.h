// Door-sign detector (Cosgun & Christensen 2018, §3.2): "a Support Vector Machine (SVM)
// classifier, trained on Histogram of Oriented Gradient (HOG) features". A linear SVM
// (cv::ml::SVM) scores HOG descriptors (cv::HOGDescriptor, Dalal-Triggs layout) of a fixed-size
// window slid over an image pyramid; windows scoring above the threshold are kept and
// non-maximum suppression leaves one box per sign.
//
// A window covers the sign's box grown by `box_margin` of its size on every side (the plate's
// outline and some wall around it), resized to window_width x window_height; a detection's box is
// the window shrunk back by that margin. The model file (`semnav-eval train-signs` writes it;
// config/sign_detector.yml ships) holds the HOG layout, the margin and the SVM (cv::ml::SVM
// write/read, YAML). Its decision function is shifted so that 0 is the trained operating point.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "semnav/core/signs/gray_image.h"
#include "semnav/core/status.h"

namespace semnav::signs {

// The HOG window layout (part of a trained model).
struct HogLayout {
  int window_width = 64;    // px, multiple of cell_size
  int window_height = 40;   // px (the plates are 5:3)
  int block_size = 16;      // px, 2 x 2 cells
  int block_stride = 8;     // px
  int cell_size = 8;        // px
  int bins = 9;             // unsigned orientation bins
  double box_margin = 0.1;  // fraction of the sign box added on each side to make the window

  Status Validate() const;
  int DescriptorSize() const;
};

struct SignDetectorOptions {
  int window_stride = 8;  // px at each pyramid level (a multiple of the block stride)
  // Sign box heights searched (px; the plate's height does not shrink with the view angle):
  // 26 px is a 0.15 m plate ~3.3 m away (about what the reader still reads), 160 px ~0.55 m.
  double min_sign_height = 26.0;
  double max_sign_height = 160.0;
  double scale_step = 1.15;  // ratio between pyramid levels (> 1)
  // Horizontal squeezes of the image searched at every level: a plate seen at angle a from its
  // normal is cos(a) narrower; 1.0 and 0.65 cover ~0-60 degrees with one window shape.
  std::vector<double> aspect_squeezes = {1.0, 0.65};
  double svm_threshold = 0.0;  // decision value a window must exceed (0 = trained point)
  double nms_overlap = 0.3;    // IoU above which the weaker of two detections is dropped
  int max_detections = 10;     // per image, strongest first

  Status Validate() const;
};

struct SignDetection {
  PixelBox box;        // px, the sign (window shrunk by the margin), clipped to the image
  double score = 0.0;  // SVM decision value
};

struct SignTrainOptions {
  HogLayout layout;
  double svm_c = 0.01;           // soft-margin C of the linear SVM
  int max_iterations = 20000;    // SVM solver iterations
  double positive_weight = 1.0;  // class weight of the positives (negatives 1)

  Status Validate() const;
};

// The window patch of a sign box: the box grown by layout.box_margin on every side, resized to
// the window (pixels outside the image replicate the border). Empty for an empty box.
GrayImage CropWindow(const GrayView& image, const PixelBox& sign_box, const HogLayout& layout);
// The window box (image pixels) of a sign box, and back.
PixelBox WindowOfSign(const PixelBox& sign_box, const HogLayout& layout);
PixelBox SignOfWindow(const PixelBox& window, const HogLayout& layout);

class SignDetector {
 public:
  // Trains a linear SVM on window patches (CropWindow of the labelled boxes; any size, resized
  // to the window). kInvalidArgument without both classes or with invalid options.
  static Result<SignDetector> Train(const std::vector<GrayImage>& positives,
                                    const std::vector<GrayImage>& negatives,
                                    const SignTrainOptions& options);
  // kIo if the file cannot be read, kCorrupt if it is not a sign-detector model.
  static Result<SignDetector> Load(const std::string& path);
  Status Save(const std::string& path) const;

  SignDetector(SignDetector&&) noexcept;
  SignDetector& operator=(SignDetector&&) noexcept;
  ~SignDetector();

  // Detections over the pyramid, strongest first, after non-maximum suppression.
  // kInvalidArgument for invalid options or an invalid image.
  Result<std::vector<SignDetection>> Detect(const GrayView& image,
                                            const SignDetectorOptions& options = {}) const;
  // Which windows are worth scoring: called with the sign box (image px) of each window of the
  // pyramid before it is scored; false skips it, and a level none of whose windows pass is not
  // built at all. The windows scored are a subset of the unfiltered search's, scored alike (a
  // filter that accepts all gives Detect's result). E.g. SignObserver's depth gate.
  using SignBoxFilter = std::function<bool(const PixelBox& sign_box)>;
  Result<std::vector<SignDetection>> Detect(const GrayView& image,
                                            const SignDetectorOptions& options,
                                            const SignBoxFilter& filter) const;
  // SVM decision value of one patch (resized to the window).
  double Score(const GrayImage& patch) const;
  // Shifts the decision function by -offset (a window scoring s now scores s - offset), e.g. to
  // move the operating point to a threshold picked on validation data.
  void ShiftDecision(double offset);
  const HogLayout& layout() const;

 private:
  struct Impl;
  explicit SignDetector(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace semnav::signs
