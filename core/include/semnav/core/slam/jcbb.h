// Joint Compatibility Branch and Bound data association (Neira & Tardos, IEEE T-RA 2001), as
// used by the paper's SLAM (§3.1) over all landmark measurements of one keyframe. Eigen only.
//
// Each measurement i has candidate landmarks j with innovation nu_ij = h_j(x) - z_i (already in
// the minimal measurement space, e.g. P (h - z) for planes) and its Jacobians H_x (pose) and H_l
// (landmark). The joint innovation of a hypothesis H = {(i, j_i)} has covariance
//   S_H = H_x P_xx H_x^T + H_x P_xl H_l^T + H_l P_lx H_x^T + H_l P_ll H_l^T + blockdiag(R_i + E_ij)
// (pose-landmark and landmark-landmark cross covariances where the provider knows them, zero
// otherwise; E_ij an optional extra covariance per pairing, e.g. drift since the landmark was
// last updated). H is jointly compatible when nu_H^T S_H^-1 nu_H < chi2_{dof}(confidence).
// The search maximizes the number of pairings, ties broken by the smaller joint NIS.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <vector>

#include "semnav/core/status.h"

namespace semnav::slam {

struct JcbbOptions {
  double confidence = 0.99;     // probability of the chi-square gates (individual and joint)
  int max_nodes = 50000;        // bound on interpretation-tree nodes (time bound); best so far
  // Two measurements of one keyframe may pair with the same landmark (a surface split by an
  // occluder); their landmark terms are then fully correlated in S_H.
  bool allow_shared_landmark = true;
  Status Validate() const;
};

struct JcbbCandidate {
  int landmark = -1;            // landmark id
  Eigen::VectorXd innovation;   // h(x, l) - z, dimension m
  Eigen::MatrixXd H_pose;       // m x pose_dim
  Eigen::MatrixXd H_landmark;   // m x landmark_dim
  Eigen::MatrixXd extra_cov;    // m x m added to this pairing's block (may be empty)
};

struct JcbbMeasurement {
  Eigen::MatrixXd R;                     // m x m measurement covariance (minimal space)
  int dof = 0;                           // chi-square degrees of freedom (0: innovation size)
  std::vector<JcbbCandidate> candidates;
};

// Marginal covariances of the current pose and the landmarks (ids as in the candidates).
struct JcbbCovariance {
  Eigen::MatrixXd pose;                                          // pose_dim x pose_dim
  std::function<Eigen::MatrixXd(int landmark)> landmark;         // landmark_dim^2
  std::function<Eigen::MatrixXd(int landmark)> pose_landmark;    // optional, empty = zero
  std::function<Eigen::MatrixXd(int a, int b)> landmark_landmark;  // optional, a != b
};

struct JcbbResult {
  std::vector<int> assignment;  // per measurement: index into its candidates, or -1 (new)
  int pairings = 0;
  double joint_nis = 0.0;       // nu_H^T S_H^-1 nu_H of the chosen hypothesis
  int nodes = 0;                // interpretation-tree nodes visited
  bool truncated = false;       // max_nodes reached
  int individually_compatible = 0;  // candidate pairings passing the individual gate
};

// Chi-square quantile chi2_dof(p) (Wilson-Hilferty with an Acklam normal quantile; relative
// error < 1% for dof >= 1, p in [0.5, 0.9999]).
double ChiSquareQuantile(double p, int dof);

Result<JcbbResult> RunJcbb(const std::vector<JcbbMeasurement>& measurements,
                           const JcbbCovariance& covariance, const JcbbOptions& options);

}  // namespace semnav::slam
