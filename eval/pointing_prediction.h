// The expected outcome of the object separation test (Cosgun & Christensen §5.2, Fig. 10) for
// users drawn from a pointing population, by numerical integration over the pointing error, not
// by sampling: what the paper's decision rule (§4.2) must do at each separation if the users'
// errors are those of Table 2 (docs/experiments.md, "Pointing", has the derivation).
//
// For one ray (elbow-hand or head-hand) of one gesture at the intended can:
//  - e = (theta, psi), the angles at which the estimator sees the intended can (gravity-aligned
//    hand frame), is distributed like the population's measured error: per angle
//    e ~ mu + b + k w + t with the user's bias b ~ N(0, f h^2), the gesture's spread
//    w ~ N(0, (1 - f) h^2) scaled by the user's spread factor k (log k ~ N(-s^2, s^2)), and the
//    skeleton tracker's noise t ~ N(0, tr^2); h^2 = sigma^2 - tr^2 (sim/pointing_user.h: the
//    simulator draws its users this way, so that the total sd is Table 2's sigma). Given k the
//    two angles are independent normals; the density of e is their mixture over k.
//  - The ray is fixed by e: it is the direction from the hand along which the intended can has
//    the angles e. The other can's angles e_o follow from the scene geometry (closed form).
//  - The decision rule, restated here from the paper (not core's code): D = Mahalanobis distance
//    of the corrected angles with each can's statistics row; candidates with D > D_thresh
//    are dropped; both within -> ambiguous if min(D) / max(D) > ambiguity_ratio, else the lower;
//    one within -> that one.
// P(ambiguous) and P(intended chosen) are integrals of the density of e over the regions of the
// (theta, psi) plane where the rule gives that outcome; both regions lie inside the intended can's
// D <= D_thresh ellipse, so a midpoint grid over that ellipse's bounding box is exact up to the
// grid step. The hand's distance to the cans varies between gestures; the other can's angular
// offset scales with 1 / distance, so the integral is also taken over that distance
// (3-point Gauss-Hermite about the nominal hand).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "semnav/core/gesture/pointing.h"
#include "semnav/core/status.h"

namespace semnav::eval::pointing_prediction {

// The measured-error distribution of one ray for the population (sim::PointingPopulation).
struct RayPopulation {
  double mu_theta = 0.0, mu_psi = 0.0;                        // rad, population mean
  double sigma_theta = 0.0, sigma_psi = 0.0;                  // rad, pooled total sd (Table 2)
  double tracker_sigma_theta = 0.0, tracker_sigma_psi = 0.0;  // rad, the tracker's part
  double between_user_fraction = 0.5;                         // f, share of h^2 across users
  double spread_log_sigma = 0.25;                             // s, sd of log(spread factor)
  Status Validate() const;
};

// How the covariance S is built from the statistics' sigmas.
enum class Covariance {
  kVariance,      // S = diag(sigma_theta^2, sigma_psi^2): the estimator's (pointing.h)
  kPaperLiteral,  // S = diag(sigma_theta, sigma_psi), sigmas and angles in degrees (the paper's
                  // formula read literally): an effective sd of sqrt(sigma / 1 deg) degrees
};
const char* CovarianceName(Covariance c);  // "variance" / "paper_literal"
// The sd per angle that the covariance convention amounts to (rad).
double EffectiveSigma(double sigma, Covariance c);

// The decision rule of the estimator being predicted.
struct Rule {
  // The statistics rows the estimator applies (the closest target category of each can).
  gesture::AngleErrorStats stats;        // to the intended can
  gesture::AngleErrorStats other_stats;  // to the other can
  Covariance covariance = Covariance::kVariance;
  double d_thresh = 2.0;         // Mahalanobis
  double ambiguity_ratio = 0.7;  // least / second-least D above this: ambiguous
  Status Validate() const;
};

// Where the hand and the cans are (m, one frame with z up).
struct Scene {
  Eigen::Vector3d hand{0, 0, 0};      // the nominal pointing hand (both rays start there)
  Eigen::Vector3d intended{0, 0, 0};  // the can pointed at (its centre)
  Eigen::Vector3d other{0, 0, 0};
};

struct PredictionOptions {
  // Grid step over (theta, psi) (rad). 0.15 deg against effective sigmas of 2.3-9.3 deg: a
  // third of it (0.05 deg) changes no probability of `semnav-eval pointing` by more than 0.001
  // (prediction.grid_step_deg=0.05).
  double grid_step = 0.15 * M_PI / 180.0;  // rad
  // Quadrature nodes over log k (midpoint rule on +-5 sd); 11 and 21 agree to 1e-7 there.
  int spread_nodes = 11;
  // Standard deviation of the hand's distance to the cans between gestures (m); 0: a fixed hand.
  double hand_distance_sd = 0.0;  // m
  // Relative uncertainty of the population's total sigma: the probabilities are also computed
  // with every total sigma scaled by (1 -+ sigma_margin), which bounds the modelling error.
  double sigma_margin = 0.0;
  Status Validate() const;
};

// The angles (rad, gravity-aligned hand frame: x horizontal to the right of the ray, y = z x x,
// theta = atan2(x, z), psi = atan2(y, z)) at which `point` is seen from the ray that starts at
// `hand` and sees `intended` at (theta, psi). False when no such ray exists.
bool OtherAngles(const Eigen::Vector3d& hand, const Eigen::Vector3d& intended, double theta,
                 double psi, const Eigen::Vector3d& point, double* theta_o, double* psi_o);

struct Probabilities {
  double ambiguous = 0.0;        // both cans within D_thresh and their ratio above the ratio
  double correct = 0.0;          // the intended can chosen (kTarget)
  double intended_within = 0.0;  // the intended can within D_thresh (any decision)
};

struct Prediction {
  Probabilities nominal;
  // The extremes over total sigma x (1 - sigma_margin), x 1, x (1 + sigma_margin).
  Probabilities low, high;
};

Result<Prediction> Predict(const RayPopulation& population, const Rule& rule, const Scene& scene,
                           const PredictionOptions& options = {});

// The rule's decision for the distances of the intended and the other can: kOther covers both
// "none within D_thresh" and "the other can chosen".
enum class Outcome { kOther, kIntended, kAmbiguous };
Outcome Decide(double d_intended, double d_other, const Rule& rule);

// Midpoint nodes z on [-half_width, half_width] (in sd) and normalized weights of a standard
// normal: a quadrature for expectations over a normal variable.
void NormalNodes(int n, double half_width, std::vector<double>* z, std::vector<double>* w);

// Binomial acceptance. A group of n independent trials, each a success with one probability in
// [p_low, p_high]; the total k of independent groups is consistent with them at two-sided level
// alpha when P(K <= k) >= alpha / 2 with every group at p_low and P(K >= k) >= alpha / 2 with
// every group at p_high (K a sum of binomials; one group: the Clopper-Pearson interval of k meets
// [p_low, p_high]). lo / hi receive the accepted range of k.
struct BinomialGroup {
  int n = 0;
  double p_low = 0.0, p_high = 0.0;
};
bool BinomialAccepts(int k, const std::vector<BinomialGroup>& groups, double alpha,
                     int* lo = nullptr, int* hi = nullptr);

}  // namespace semnav::eval::pointing_prediction
