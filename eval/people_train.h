// Shared by `semnav-eval train-detectors` and `semnav-eval legs`: fitting a weighted-distance
// feature model (people::FeatureModel) to labelled segment features. (Real laser bags: legs.cpp.)
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "semnav/core/people/laser_detectors.h"
#include "semnav/core/status.h"

namespace semnav::eval {

struct FeatureSample {
  std::vector<double> f;
  bool positive = false;
};

// Means/variances of the positives (weight = 1/variance), threshold maximizing F1 over all
// samples; *report gets counts, means, std devs, threshold, precision/recall/F1. With
// full_covariance the model also gets precision = inverse of the positives' covariance (ridge:
// + 1e-3 * its diagonal) and scores are squared Mahalanobis distances.
people::FeatureModel FitFeatureModel(const std::vector<FeatureSample>& samples,
                                     const std::vector<std::string>& names, nlohmann::json* report,
                                     bool full_covariance = false);
// A placeholder model over `names` (for collecting candidate features before training).
people::FeatureModel PlaceholderModel(const std::vector<std::string>& names);

// Leg model features: the paper's three (width, circularity, inscribed angle mean/std) plus
// extras that separate legs from clutter (circle radius, line-fit residual, spread, beam
// footprint). mean_range is not used: its distribution is a property of the world, not of legs.
inline const std::vector<std::string> kSimLegFeatures = {
    "width", "circularity", "ia_mean", "ia_std", "radius", "linearity", "spread", "angular_width"};

}  // namespace semnav::eval
