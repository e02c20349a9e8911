// HOG + linear SVM door-sign detector (paper §3.2), on OpenCV's objdetect (HOGDescriptor) and
// ml (SVM) modules.
#include "semnav/core/signs/sign_detector.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/ml.hpp>
#include <opencv2/objdetect.hpp>

namespace semnav::signs {
namespace {

constexpr int kFormatVersion = 1;

std::unexpected<Error> Invalid(const std::string& m) {
  return MakeError(ErrorCode::kInvalidArgument, m);
}

cv::Mat MatOf(const GrayView& v) {
  return cv::Mat(v.height, v.width, CV_8U, const_cast<std::uint8_t*>(v.pixels));
}

cv::HOGDescriptor MakeHog(const HogLayout& l) {
  return cv::HOGDescriptor(
      cv::Size(l.window_width, l.window_height), cv::Size(l.block_size, l.block_size),
      cv::Size(l.block_stride, l.block_stride), cv::Size(l.cell_size, l.cell_size), l.bins);
}

// Resizes to exactly w x h (area averaging when shrinking).
cv::Mat ResizeTo(const cv::Mat& m, int w, int h) {
  if (m.cols == w && m.rows == h) return m;
  cv::Mat out;
  const bool shrink = m.cols > w && m.rows > h;
  cv::resize(m, out, cv::Size(w, h), 0, 0, shrink ? cv::INTER_AREA : cv::INTER_LINEAR);
  return out;
}

// A copy of a trained linear SVM without its uncompressed support vectors: OpenCV keeps them for
// getUncompressedSupportVectors() and writes them to the model file (95 % of it, megabytes),
// while prediction uses the one compressed vector. Round trip through an in-memory YAML with that
// block cut out.
cv::Ptr<cv::ml::SVM> WithoutUncompressedVectors(const cv::Ptr<cv::ml::SVM>& svm) {
  cv::FileStorage out(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  out << "svm"
      << "{";
  svm->write(out);
  out << "}";
  std::string yaml = out.releaseAndGetString();
  const size_t a = yaml.find("uncompressed_sv_total:");
  const size_t b = yaml.find("decision_functions:");
  if (a == std::string::npos || b == std::string::npos || b < a) return svm;
  const size_t line = yaml.rfind('\n', a);
  const size_t line_b = yaml.rfind('\n', b);
  yaml.erase(line + 1, line_b - line);
  cv::FileStorage in(yaml, cv::FileStorage::READ | cv::FileStorage::MEMORY);
  cv::Ptr<cv::ml::SVM> copy = cv::ml::SVM::create();
  copy->read(in["svm"]);
  return copy->isTrained() ? copy : svm;
}

}  // namespace

Status HogLayout::Validate() const {
  if (!(cell_size >= 2 && block_size >= cell_size && block_size % cell_size == 0))
    return Invalid("hog: block_size must be a multiple of cell_size >= 2");
  if (!(block_stride > 0 && block_stride % cell_size == 0))
    return Invalid("hog: block_stride must be a positive multiple of cell_size");
  if (!(window_width >= block_size && window_height >= block_size &&
        (window_width - block_size) % block_stride == 0 &&
        (window_height - block_size) % block_stride == 0 && window_width <= 512 &&
        window_height <= 512))
    return Invalid("hog: the window must tile with blocks at block_stride (<= 512 px)");
  if (!(bins >= 2 && bins <= 36)) return Invalid("hog: bins must be in [2, 36]");
  if (!(box_margin >= 0 && box_margin <= 1)) return Invalid("hog: box_margin must be in [0, 1]");
  return OkStatus();
}

int HogLayout::DescriptorSize() const {
  const int bx = (window_width - block_size) / block_stride + 1;
  const int by = (window_height - block_size) / block_stride + 1;
  const int cells = (block_size / cell_size) * (block_size / cell_size);
  return bx * by * cells * bins;
}

Status SignDetectorOptions::Validate() const {
  if (!(window_stride > 0)) return Invalid("window_stride must be > 0");
  if (!(min_sign_height >= 4 && max_sign_height >= min_sign_height))
    return Invalid("need 4 <= min_sign_height <= max_sign_height");
  if (!(scale_step > 1.01 && scale_step <= 4)) return Invalid("scale_step must be in (1.01, 4]");
  if (aspect_squeezes.empty()) return Invalid("aspect_squeezes must not be empty");
  for (double s : aspect_squeezes)
    if (!(s >= 0.2 && s <= 5)) return Invalid("aspect_squeezes must be in [0.2, 5]");
  if (!std::isfinite(svm_threshold)) return Invalid("svm_threshold must be finite");
  if (!(nms_overlap >= 0 && nms_overlap <= 1)) return Invalid("nms_overlap must be in [0, 1]");
  if (max_detections < 1) return Invalid("max_detections must be >= 1");
  return OkStatus();
}

Status SignTrainOptions::Validate() const {
  if (auto s = layout.Validate(); !s) return s;
  if (!(svm_c > 0 && std::isfinite(svm_c))) return Invalid("svm_c must be > 0");
  if (max_iterations < 1) return Invalid("max_iterations must be >= 1");
  if (!(positive_weight > 0 && std::isfinite(positive_weight)))
    return Invalid("positive_weight must be > 0");
  return OkStatus();
}

PixelBox WindowOfSign(const PixelBox& b, const HogLayout& l) {
  const double mx = l.box_margin * b.width, my = l.box_margin * b.height;
  return {static_cast<int>(std::lround(b.x - mx)), static_cast<int>(std::lround(b.y - my)),
          static_cast<int>(std::lround(b.width + 2 * mx)),
          static_cast<int>(std::lround(b.height + 2 * my))};
}

PixelBox SignOfWindow(const PixelBox& w, const HogLayout& l) {
  const double k = 1.0 + 2.0 * l.box_margin;
  const double sw = w.width / k, sh = w.height / k;
  return {static_cast<int>(std::lround(w.x + l.box_margin * sw)),
          static_cast<int>(std::lround(w.y + l.box_margin * sh)), static_cast<int>(std::lround(sw)),
          static_cast<int>(std::lround(sh))};
}

GrayImage CropWindow(const GrayView& image, const PixelBox& sign_box, const HogLayout& l) {
  GrayImage out;
  if (!image.Valid() || sign_box.width <= 0 || sign_box.height <= 0) return out;
  const PixelBox w = WindowOfSign(sign_box, l);
  const cv::Mat src = MatOf(image);
  // Border pixels replicate (cv::copyMakeBorder semantics) for windows leaving the image.
  const int left = std::max(0, -w.x), top = std::max(0, -w.y);
  const int right = std::max(0, w.x + w.width - image.width);
  const int bottom = std::max(0, w.y + w.height - image.height);
  const PixelBox in = Clip(w, image.width, image.height);
  if (in.width <= 0 || in.height <= 0) return out;
  cv::Mat roi = src(cv::Rect(in.x, in.y, in.width, in.height));
  cv::Mat padded;
  cv::copyMakeBorder(roi, padded, top, bottom, left, right, cv::BORDER_REPLICATE);
  const cv::Mat win = ResizeTo(padded, l.window_width, l.window_height);
  out.width = win.cols;
  out.height = win.rows;
  out.pixels.assign(win.datastart, win.dataend);
  if (!win.isContinuous()) {
    out.pixels.clear();
    for (int r = 0; r < win.rows; ++r)
      out.pixels.insert(out.pixels.end(), win.ptr(r), win.ptr(r) + win.cols);
  }
  return out;
}

struct SignDetector::Impl {
  HogLayout layout;
  cv::Ptr<cv::ml::SVM> svm;
  double sign = 1.0;   // +-1: OpenCV's raw two-class decision sign depends on the class order
  double shift = 0.0;  // subtracted from the decision value
  cv::HOGDescriptor hog;
  std::vector<float> detector;  // w (descriptor size) + bias, for HOGDescriptor::detect

  Status Build() {
    hog = MakeHog(layout);
    if (static_cast<int>(hog.getDescriptorSize()) != layout.DescriptorSize())
      return MakeError(ErrorCode::kInternal, "unexpected HOG descriptor size");
    const cv::Mat sv = svm->getSupportVectors();
    cv::Mat alpha, svidx;
    const double rho = svm->getDecisionFunction(0, alpha, svidx);
    if (sv.rows != 1 || sv.cols != layout.DescriptorSize() || sv.type() != CV_32F)
      return MakeError(ErrorCode::kCorrupt, "the SVM is not a linear SVM over this HOG layout");
    // A linear SVM keeps one compressed support vector w: f(x) = alpha * w.x - rho.
    const double a = alpha.type() == CV_64F ? alpha.at<double>(0) : alpha.at<float>(0);
    detector.resize(sv.cols + 1);
    for (int i = 0; i < sv.cols; ++i)
      detector[i] = static_cast<float>(sign * a * sv.at<float>(0, i));
    detector[sv.cols] = static_cast<float>(sign * -rho - shift);
    hog.setSVMDetector(detector);
    return OkStatus();
  }

  double Decision(const std::vector<float>& d) const {
    double s = detector.back();
    for (size_t i = 0; i + 1 < detector.size(); ++i) s += static_cast<double>(detector[i]) * d[i];
    return s;
  }

  std::vector<float> Describe(const cv::Mat& patch) const {
    std::vector<float> d;
    hog.compute(ResizeTo(patch, layout.window_width, layout.window_height), d);
    return d;
  }
};

SignDetector::SignDetector(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SignDetector::SignDetector(SignDetector&&) noexcept = default;
SignDetector& SignDetector::operator=(SignDetector&&) noexcept = default;
SignDetector::~SignDetector() = default;

const HogLayout& SignDetector::layout() const { return impl_->layout; }

Result<SignDetector> SignDetector::Train(const std::vector<GrayImage>& positives,
                                         const std::vector<GrayImage>& negatives,
                                         const SignTrainOptions& options) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  if (positives.empty() || negatives.empty())
    return Invalid("training needs positive and negative patches");
  auto impl = std::make_unique<Impl>();
  impl->layout = options.layout;
  impl->hog = MakeHog(options.layout);
  const int dim = options.layout.DescriptorSize();
  const int n = static_cast<int>(positives.size() + negatives.size());
  cv::Mat samples(n, dim, CV_32F), labels(n, 1, CV_32S);
  int row = 0;
  for (const auto* set : {&positives, &negatives}) {
    for (const GrayImage& p : *set) {
      if (p.width <= 0 || p.height <= 0 ||
          p.pixels.size() != static_cast<size_t>(p.width) * p.height)
        return Invalid("training patch " + std::to_string(row) + " is malformed");
      const std::vector<float> d = impl->Describe(MatOf(p.View()));
      std::copy(d.begin(), d.end(), samples.ptr<float>(row));
      labels.at<int>(row) = set == &positives ? 1 : -1;
      ++row;
    }
  }
  impl->svm = cv::ml::SVM::create();
  impl->svm->setType(cv::ml::SVM::C_SVC);
  impl->svm->setKernel(cv::ml::SVM::LINEAR);
  impl->svm->setC(options.svm_c);
  impl->svm->setTermCriteria(cv::TermCriteria(cv::TermCriteria::MAX_ITER + cv::TermCriteria::EPS,
                                              options.max_iterations, 1e-6));
  if (options.positive_weight != 1.0) {
    cv::Mat w = (cv::Mat_<double>(2, 1) << 1.0, options.positive_weight);  // labels -1, +1
    impl->svm->setClassWeights(w);
  }
  if (!impl->svm->train(samples, cv::ml::ROW_SAMPLE, labels))
    return MakeError(ErrorCode::kInternal, "SVM training failed");
  impl->svm = WithoutUncompressedVectors(impl->svm);
  if (auto s = impl->Build(); !s) return std::unexpected(s.error());
  // Orient the decision so positives score above negatives (see Impl::sign).
  double pos = 0, neg = 0;
  for (int r = 0; r < n; ++r) {
    const float* d = samples.ptr<float>(r);
    const double v = impl->Decision(std::vector<float>(d, d + dim));
    (labels.at<int>(r) > 0 ? pos : neg) += v;
  }
  if (pos / positives.size() < neg / negatives.size()) {
    impl->sign = -1.0;
    if (auto s = impl->Build(); !s) return std::unexpected(s.error());
  }
  return SignDetector(std::move(impl));
}

Status SignDetector::Save(const std::string& path) const {
  try {
    cv::FileStorage fs(path, cv::FileStorage::WRITE);
    if (!fs.isOpened()) return MakeError(ErrorCode::kIo, "cannot write " + path);
    const HogLayout& l = impl_->layout;
    fs << "semnav_sign_detector" << kFormatVersion;
    fs << "window_width" << l.window_width << "window_height" << l.window_height;
    fs << "block_size" << l.block_size << "block_stride" << l.block_stride;
    fs << "cell_size" << l.cell_size << "bins" << l.bins << "box_margin" << l.box_margin;
    fs << "decision_sign" << impl_->sign << "decision_shift" << impl_->shift;
    fs << "svm"
       << "{";
    impl_->svm->write(fs);
    fs << "}";
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kIo, "cannot write " + path + ": " + e.what());
  }
  return OkStatus();
}

Result<SignDetector> SignDetector::Load(const std::string& path) {
  if (!std::filesystem::is_regular_file(path))
    return MakeError(ErrorCode::kIo, "cannot read sign detector model " + path);
  auto impl = std::make_unique<Impl>();
  try {
    cv::FileStorage fs(path, cv::FileStorage::READ);
    if (!fs.isOpened()) return MakeError(ErrorCode::kIo, "cannot read " + path);
    if (fs["semnav_sign_detector"].empty() ||
        static_cast<int>(fs["semnav_sign_detector"]) != kFormatVersion)
      return MakeError(ErrorCode::kCorrupt, path + " is not a semnav sign detector (version 1)");
    HogLayout& l = impl->layout;
    fs["window_width"] >> l.window_width;
    fs["window_height"] >> l.window_height;
    fs["block_size"] >> l.block_size;
    fs["block_stride"] >> l.block_stride;
    fs["cell_size"] >> l.cell_size;
    fs["bins"] >> l.bins;
    fs["box_margin"] >> l.box_margin;
    fs["decision_sign"] >> impl->sign;
    fs["decision_shift"] >> impl->shift;
    if (auto s = l.Validate(); !s)
      return MakeError(ErrorCode::kCorrupt, path + ": " + s.error().message);
    if (std::abs(impl->sign) != 1.0 || !std::isfinite(impl->shift))
      return MakeError(ErrorCode::kCorrupt, path + ": bad decision_sign / decision_shift");
    impl->svm = cv::ml::SVM::create();
    impl->svm->read(fs["svm"]);
    if (!impl->svm->isTrained()) return MakeError(ErrorCode::kCorrupt, path + ": no trained SVM");
  } catch (const cv::Exception& e) {
    return MakeError(ErrorCode::kCorrupt, "cannot parse " + path + ": " + e.what());
  }
  if (auto s = impl->Build(); !s)
    return MakeError(ErrorCode::kCorrupt, path + ": " + s.error().message);
  return SignDetector(std::move(impl));
}

void SignDetector::ShiftDecision(double offset) {
  impl_->shift += offset;
  (void)impl_->Build();  // cannot fail: the SVM and layout were checked when built
}

double SignDetector::Score(const GrayImage& patch) const {
  if (patch.width <= 0 || patch.height <= 0) return -INFINITY;
  return impl_->Decision(impl_->Describe(MatOf(patch.View())));
}

Result<std::vector<SignDetection>> SignDetector::Detect(const GrayView& image,
                                                        const SignDetectorOptions& o) const {
  return Detect(image, o, nullptr);
}

Result<std::vector<SignDetection>> SignDetector::Detect(const GrayView& image,
                                                        const SignDetectorOptions& o,
                                                        const SignBoxFilter& filter) const {
  if (auto s = o.Validate(); !s) return std::unexpected(s.error());
  if (!image.Valid()) return Invalid("sign detection needs an image");
  const HogLayout& l = impl_->layout;
  const cv::Mat src = MatOf(image);
  // Sign height h in the image <-> level scale f = window_height / ((1 + 2 margin) h).
  const double k = 1.0 + 2.0 * l.box_margin;
  const double f_max = l.window_height / (k * o.min_sign_height);
  const double f_min = l.window_height / (k * o.max_sign_height);
  std::vector<SignDetection> all;
  for (double squeeze : o.aspect_squeezes) {
    for (double f = f_max; f >= f_min * (1 - 1e-9); f /= o.scale_step) {
      const int lw = static_cast<int>(std::lround(image.width * f * squeeze));
      const int lh = static_cast<int>(std::lround(image.height * f));
      if (lw < l.window_width || lh < l.window_height) continue;
      const double sx = static_cast<double>(lw) / image.width,
                   sy = static_cast<double>(lh) / image.height;
      // The sign box (image px) of the level's window at (x, y).
      const auto sign_box = [&](int x, int y) {
        const PixelBox win{static_cast<int>(std::lround(x / sx)),
                           static_cast<int>(std::lround(y / sy)),
                           static_cast<int>(std::lround(l.window_width / sx)),
                           static_cast<int>(std::lround(l.window_height / sy))};
        return Clip(SignOfWindow(win, l), image.width, image.height);
      };
      // The filtered search: of the windows the unfiltered one visits (HOGDescriptor::detect
      // with no padding: x, y = 0, stride, ... while the window fits), those the filter accepts.
      // HOG scores them on the level's region spanning them (a view: gradients at its edge see
      // the pixels beyond it, so every window scores as in the whole level; OpenCV caches block
      // histograms only in a search without explicit locations).
      int x0 = lw, y0 = lh, x1 = -1, y1 = -1;
      std::vector<char> accepted;
      const int nx = (lw - l.window_width) / o.window_stride + 1;
      const int ny = (lh - l.window_height) / o.window_stride + 1;
      if (filter) {
        accepted.assign(static_cast<size_t>(nx) * ny, 0);
        for (int j = 0; j < ny; ++j)
          for (int i = 0; i < nx; ++i) {
            const int x = i * o.window_stride, y = j * o.window_stride;
            if (!filter(sign_box(x, y))) continue;
            accepted[static_cast<size_t>(j) * nx + i] = 1;
            x0 = std::min(x0, x), y0 = std::min(y0, y);
            x1 = std::max(x1, x + l.window_width), y1 = std::max(y1, y + l.window_height);
          }
        if (x1 < 0) continue;
      } else {
        x0 = y0 = 0, x1 = lw, y1 = lh;
      }
      const cv::Mat level = ResizeTo(src, lw, lh);
      std::vector<cv::Point> locs;
      std::vector<double> weights;
      impl_->hog.detect(level(cv::Rect(x0, y0, x1 - x0, y1 - y0)), locs, weights, o.svm_threshold,
                        cv::Size(o.window_stride, o.window_stride), cv::Size(0, 0));
      for (size_t i = 0; i < locs.size(); ++i) {
        const int x = locs[i].x + x0, y = locs[i].y + y0;
        if (filter &&
            !accepted[static_cast<size_t>(y / o.window_stride) * nx + x / o.window_stride])
          continue;
        const PixelBox box = sign_box(x, y);
        if (box.width > 0 && box.height > 0) all.push_back({box, weights[i]});
      }
    }
  }
  // Greedy non-maximum suppression, strongest first; a box mostly inside a kept one goes too.
  std::stable_sort(all.begin(), all.end(), [](const SignDetection& a, const SignDetection& b) {
    return a.score > b.score;
  });
  std::vector<SignDetection> kept;
  for (const auto& d : all) {
    bool suppressed = false;
    for (const auto& q : kept) {
      const PixelBox a = d.box, b = q.box;
      const int iw = std::min(a.x + a.width, b.x + b.width) - std::max(a.x, b.x);
      const int ih = std::min(a.y + a.height, b.y + b.height) - std::max(a.y, b.y);
      const double inter = iw > 0 && ih > 0 ? static_cast<double>(iw) * ih : 0.0;
      if (IntersectionOverUnion(a, b) > o.nms_overlap ||
          inter > 0.7 * std::min(a.Area(), b.Area())) {
        suppressed = true;
        break;
      }
    }
    if (!suppressed) kept.push_back(d);
    if (static_cast<int>(kept.size()) >= o.max_detections) break;
  }
  return kept;
}

}  // namespace semnav::signs
