#include "semnav/core/localization/scan_agreement.h"

#include <cmath>
#include <cstdio>
#include <limits>

#include "semnav/core/scan_points.h"

namespace semnav::localization {

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

// Squared distance transform of one row or column (Felzenszwalb & Huttenlocher, "Distance
// Transforms of Sampled Functions", 2012): d[q] = min_p (q - p)^2 + f[p], in cell units.
void Transform1d(const std::vector<float>& f, std::vector<float>* d, std::vector<int>* v,
                 std::vector<double>* z) {
  constexpr double kInfD = std::numeric_limits<double>::infinity();
  const int n = static_cast<int>(f.size());
  int k = -1;
  for (int q = 0; q < n; ++q) {
    if (!std::isfinite(f[q])) continue;
    double s = -kInfD;
    while (k >= 0) {
      const int p = (*v)[k];
      s = ((f[q] + double(q) * q) - (f[p] + double(p) * p)) / (2.0 * (q - p));
      if (s > (*z)[k]) break;
      --k;
    }
    ++k;
    (*v)[k] = q;
    (*z)[k] = k == 0 ? -kInfD : s;
    (*z)[k + 1] = kInfD;
  }
  for (int q = 0, j = 0; q < n; ++q) {
    if (k < 0) {
      (*d)[q] = kInf;
      continue;
    }
    while ((*z)[j + 1] < q) ++j;
    const int p = (*v)[j];
    (*d)[q] = static_cast<float>((q - p) * (q - p)) + f[p];
  }
}

}  // namespace

Status ScanAgreementOptions::Validate() const {
  const auto bad = [](const std::string& m) { return MakeError(ErrorCode::kInvalidArgument, m); };
  if (!(tolerance > 0) || !std::isfinite(tolerance))
    return bad("scan agreement tolerance must be a finite distance > 0 m");
  if (occupied_threshold < 1 || occupied_threshold > 100)
    return bad("scan agreement occupied_threshold must be in 1..100");
  if (min_beams == 0) return bad("scan agreement min_beams must be > 0");
  if (window == 0) return bad("scan agreement window must be > 0 scans");
  if (min_valid_scans == 0 || min_valid_scans > window)
    return bad("scan agreement min_valid_scans must be in 1..window");
  if (!(agree_above > 0 && agree_above <= 1))
    return bad("scan agreement agree_above must be a fraction in (0, 1]");
  if (!(disagree_below >= 0 && disagree_below <= agree_above))
    return bad("scan agreement disagree_below must be a fraction in [0, agree_above]");
  return OkStatus();
}

const char* AgreementStateName(AgreementState state) {
  switch (state) {
    case AgreementState::kAgreeing:
      return "agreeing";
    case AgreementState::kDisagreeing:
      return "disagreeing";
    case AgreementState::kUnknown:
      break;
  }
  return "unknown";
}

std::vector<float> OccupiedDistanceField(const OccupancyGrid& map, int occupied_threshold) {
  const int w = map.width, h = map.height;
  std::vector<float> sq(static_cast<std::size_t>(w) * h, kInf);
  for (std::size_t i = 0; i < sq.size(); ++i)
    if (map.cells[i] >= occupied_threshold) sq[i] = 0.0f;
  const int n = std::max(w, h);
  std::vector<float> f(n), d(n);
  std::vector<double> z(n + 1);
  std::vector<int> v(n);
  // Columns, then rows: `lines` lines of `length` cells, cell k of line l at l * across + k *
  // along.
  const auto pass = [&](int lines, int length, std::size_t across, std::size_t along) {
    f.resize(length);
    d.resize(length);
    for (int l = 0; l < lines; ++l) {
      for (int k = 0; k < length; ++k) f[k] = sq[l * across + k * along];
      Transform1d(f, &d, &v, &z);
      for (int k = 0; k < length; ++k) sq[l * across + k * along] = d[k];
    }
  };
  pass(w, h, 1, static_cast<std::size_t>(w));
  pass(h, w, static_cast<std::size_t>(w), 1);
  const float res = static_cast<float>(map.resolution);
  for (float& x : sq) x = std::isfinite(x) ? std::sqrt(x) * res : kInf;
  return sq;
}

Result<ScanAgreement> ScanAgreement::Create(const OccupancyGrid& map,
                                            const ScanAgreementOptions& options) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  if (!(map.resolution > 0) || !std::isfinite(map.resolution) || !map.origin.allFinite() ||
      map.width <= 0 || map.height <= 0 ||
      map.cells.size() != static_cast<std::size_t>(map.width) * map.height)
    return MakeError(ErrorCode::kInvalidArgument,
                     "scan agreement needs a non-empty, consistent occupancy map");
  return ScanAgreement(map, options);
}

ScanAgreement::ScanAgreement(const OccupancyGrid& map, const ScanAgreementOptions& options)
    : options_(options),
      map_(map),
      distance_(OccupiedDistanceField(map, options.occupied_threshold)) {}

ScanScore ScanAgreement::Score(const LaserScan& scan, const Pose2& base_pose) const {
  std::vector<Eigen::Vector2d> points;
  points.reserve(scan.ranges.size());
  AppendScanPoints(scan, base_pose, &points);
  ScanScore score;
  for (const auto& p : points) {
    const Eigen::Vector2i cell = map_.CellOf(p);
    if (!map_.InBounds(cell.x(), cell.y())) continue;  // the map does not say
    const std::size_t i = static_cast<std::size_t>(cell.y()) * map_.width + cell.x();
    const bool near_occupied = distance_[i] <= options_.tolerance;
    // An end point in unknown space far from any wall: the map does not say either.
    if (!near_occupied && map_.cells[i] == OccupancyGrid::kUnknown) continue;
    ++score.beams;
    if (near_occupied) ++score.agreeing;
  }
  return score;
}

AgreementState ScanAgreement::Add(const LaserScan& scan, const Pose2& base_pose) {
  window_.push_back(Score(scan, base_pose));
  while (window_.size() > options_.window) window_.pop_front();
  valid_scans_ = pooled_beams_ = 0;
  std::size_t agreeing = 0;
  for (const ScanScore& s : window_) {
    if (s.beams < options_.min_beams) continue;
    ++valid_scans_;
    pooled_beams_ += s.beams;
    agreeing += s.agreeing;
  }
  fraction_ = pooled_beams_ > 0 ? static_cast<double>(agreeing) / pooled_beams_ : 0.0;
  if (valid_scans_ < options_.min_valid_scans) {
    // Too few beams the map can judge (e.g. in open space): no verdict, whatever it was.
    state_ = AgreementState::kUnknown;
  } else if (state_ == AgreementState::kAgreeing) {
    if (fraction_ < options_.disagree_below) state_ = AgreementState::kDisagreeing;
  } else {
    state_ = fraction_ >= options_.agree_above ? AgreementState::kAgreeing
                                               : AgreementState::kDisagreeing;
  }
  return state_;
}

void ScanAgreement::Reset() {
  window_.clear();
  state_ = AgreementState::kUnknown;
  fraction_ = 0.0;
  valid_scans_ = pooled_beams_ = 0;
}

std::string ScanAgreement::reason() const {
  char text[256];
  if (state_ == AgreementState::kUnknown) {
    std::snprintf(text, sizeof text,
                  "%zu of the last %zu scans had at least %zu beam end points on the map (%zu "
                  "needed for a verdict)",
                  valid_scans_, window_.size(), options_.min_beams, options_.min_valid_scans);
  } else {
    std::snprintf(text, sizeof text,
                  "%.0f%% of %zu beam end points within %.2f m of an occupied map cell (agreeing "
                  "from %.0f%%, disagreeing below %.0f%%)",
                  100.0 * fraction_, pooled_beams_, options_.tolerance,
                  100.0 * options_.agree_above, 100.0 * options_.disagree_below);
  }
  return text;
}

}  // namespace semnav::localization
