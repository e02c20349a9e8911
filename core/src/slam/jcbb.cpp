#include "semnav/core/slam/jcbb.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <numeric>

namespace semnav::slam {
namespace {

// Acklam's rational approximation of the standard normal quantile.
double NormalQuantile(double p) {
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                             1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01, -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                             3.754408661907416e+00};
  const double plow = 0.02425;
  if (p <= 0.0) return -INFINITY;
  if (p >= 1.0) return INFINITY;
  if (p < plow) {
    const double q = std::sqrt(-2 * std::log(p));
    return (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
           ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  if (p > 1 - plow) return -NormalQuantile(1 - p);
  const double q = p - 0.5, r = q * q;
  return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
         (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
}

struct Pair {
  int meas;
  int cand;
};

class Search {
 public:
  Search(const std::vector<JcbbMeasurement>& m, const JcbbCovariance& cov, const JcbbOptions& o,
         std::vector<std::vector<int>> order)
      : m_(m), cov_(cov), opt_(o), order_(std::move(order)) {
    current_.assign(m.size(), -1);
    best_.assign(m.size(), -1);
  }

  void Run() { Recurse(0, 0, 0.0); }

  std::vector<int> best_;
  int best_pairings_ = 0;
  double best_nis_ = 0.0;
  int nodes_ = 0;
  bool truncated_ = false;

  // NIS of the pairings in `current_` (all set entries); +inf if S is not positive definite.
  double JointNis(int* dof_out) const {
    std::vector<Pair> pairs;
    int dim = 0, dof = 0;
    for (size_t i = 0; i < current_.size(); ++i)
      if (current_[i] >= 0) {
        pairs.push_back({static_cast<int>(i), current_[i]});
        dim += static_cast<int>(m_[i].R.rows());
        dof += m_[i].dof > 0 ? m_[i].dof : static_cast<int>(m_[i].R.rows());
      }
    *dof_out = dof;
    if (pairs.empty()) return 0.0;
    const int px = static_cast<int>(cov_.pose.rows());
    Eigen::VectorXd nu(dim);
    Eigen::MatrixXd hx(dim, px);
    Eigen::MatrixXd s = Eigen::MatrixXd::Zero(dim, dim);
    std::vector<int> off(pairs.size());
    int o = 0;
    for (size_t k = 0; k < pairs.size(); ++k) {
      const auto& mm = m_[pairs[k].meas];
      const auto& c = mm.candidates[pairs[k].cand];
      const int r = static_cast<int>(mm.R.rows());
      off[k] = o;
      nu.segment(o, r) = c.innovation;
      hx.middleRows(o, r) = c.H_pose;
      s.block(o, o, r, r) += mm.R;
      if (c.extra_cov.size() == r * r) s.block(o, o, r, r) += c.extra_cov;
      o += r;
    }
    s += hx * cov_.pose * hx.transpose();
    for (size_t a = 0; a < pairs.size(); ++a) {
      const auto& ca = m_[pairs[a].meas].candidates[pairs[a].cand];
      const int ra = static_cast<int>(ca.innovation.size());
      Eigen::MatrixXd pxl;
      if (cov_.pose_landmark) pxl = cov_.pose_landmark(ca.landmark);
      if (pxl.rows() == px && pxl.cols() == ca.H_landmark.cols()) {
        // Cross terms with every pairing's pose Jacobian.
        const Eigen::MatrixXd t = hx * pxl * ca.H_landmark.transpose();  // dim x ra
        s.middleCols(off[a], ra) += t;
        s.middleRows(off[a], ra) += t.transpose();
      }
      for (size_t b = a; b < pairs.size(); ++b) {
        const auto& cb = m_[pairs[b].meas].candidates[pairs[b].cand];
        Eigen::MatrixXd pll;
        if (ca.landmark == cb.landmark) pll = cov_.landmark(ca.landmark);
        else if (cov_.landmark_landmark) pll = cov_.landmark_landmark(ca.landmark, cb.landmark);
        if (pll.rows() != ca.H_landmark.cols() || pll.cols() != cb.H_landmark.cols()) continue;
        const Eigen::MatrixXd t = ca.H_landmark * pll * cb.H_landmark.transpose();
        const int rb = static_cast<int>(cb.innovation.size());
        s.block(off[a], off[b], ra, rb) += t;
        if (b != a) s.block(off[b], off[a], rb, ra) += t.transpose();
      }
    }
    Eigen::LDLT<Eigen::MatrixXd> ldlt(s);
    if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return INFINITY;
    const double nis = nu.dot(ldlt.solve(nu));
    return std::isfinite(nis) && nis >= 0.0 ? nis : INFINITY;
  }

 private:
  double Threshold(int dof) const { return ChiSquareQuantile(opt_.confidence, dof); }

  void Recurse(size_t i, int pairings, double nis) {
    if (truncated_) return;
    if (++nodes_ > opt_.max_nodes) {
      truncated_ = true;
      return;
    }
    if (i == m_.size()) {
      if (pairings > best_pairings_ || (pairings == best_pairings_ && pairings > 0 && nis < best_nis_)) {
        best_ = current_;
        best_pairings_ = pairings;
        best_nis_ = nis;
      }
      return;
    }
    for (int c : order_[i]) {
      const int lm = m_[i].candidates[c].landmark;
      if (!opt_.allow_shared_landmark) {
        bool used = false;
        for (size_t k = 0; k < i; ++k)
          if (current_[k] >= 0 && m_[k].candidates[current_[k]].landmark == lm) used = true;
        if (used) continue;
      }
      current_[i] = c;
      int dof = 0;
      const double joint = JointNis(&dof);
      if (joint < Threshold(dof)) Recurse(i + 1, pairings + 1, joint);
      current_[i] = -1;
      if (truncated_) return;
    }
    // The "new landmark" branch, only if it can still beat the best.
    if (pairings + static_cast<int>(m_.size() - i - 1) > best_pairings_)
      Recurse(i + 1, pairings, nis);
  }

  const std::vector<JcbbMeasurement>& m_;
  const JcbbCovariance& cov_;
  const JcbbOptions& opt_;
  std::vector<std::vector<int>> order_;  // individually compatible candidates, best first
  std::vector<int> current_;
};

}  // namespace

Status JcbbOptions::Validate() const {
  if (!(confidence > 0.5 && confidence < 1.0))
    return MakeError(ErrorCode::kInvalidArgument, "jcbb confidence must be in (0.5, 1)");
  if (max_nodes < 1) return MakeError(ErrorCode::kInvalidArgument, "jcbb max_nodes must be >= 1");
  return OkStatus();
}

double ChiSquareQuantile(double p, int dof) {
  if (dof <= 0) return 0.0;
  if (dof == 1) {
    const double z = NormalQuantile(0.5 * (1.0 + p));
    return z * z;
  }
  if (dof == 2) return -2.0 * std::log(1.0 - p);
  const double k = dof, z = NormalQuantile(p);
  const double t = 1.0 - 2.0 / (9.0 * k) + z * std::sqrt(2.0 / (9.0 * k));
  return k * t * t * t;
}

Result<JcbbResult> RunJcbb(const std::vector<JcbbMeasurement>& measurements,
                           const JcbbCovariance& covariance, const JcbbOptions& options) {
  if (auto s = options.Validate(); !s) return std::unexpected(s.error());
  const int px = static_cast<int>(covariance.pose.rows());
  if (px == 0 || covariance.pose.cols() != px || !covariance.landmark)
    return MakeError(ErrorCode::kInvalidArgument, "jcbb: pose covariance and landmark provider required");
  JcbbResult result;
  result.assignment.assign(measurements.size(), -1);
  // Validate shapes and apply the individual gate.
  std::vector<std::vector<int>> order(measurements.size());
  for (size_t i = 0; i < measurements.size(); ++i) {
    const auto& m = measurements[i];
    const auto r = m.R.rows();
    if (r == 0 || m.R.cols() != r || !m.R.allFinite())
      return MakeError(ErrorCode::kInvalidArgument, "jcbb: bad measurement covariance");
    std::vector<std::pair<double, int>> ok;
    for (size_t c = 0; c < m.candidates.size(); ++c) {
      const auto& cand = m.candidates[c];
      if (cand.innovation.size() != r || cand.H_pose.rows() != r || cand.H_pose.cols() != px ||
          cand.H_landmark.rows() != r)
        return MakeError(ErrorCode::kInvalidArgument, "jcbb: candidate shape mismatch");
      if (!cand.innovation.allFinite() || !cand.H_pose.allFinite() || !cand.H_landmark.allFinite())
        continue;
      const Eigen::MatrixXd pl = covariance.landmark(cand.landmark);
      if (pl.rows() != cand.H_landmark.cols() || pl.cols() != pl.rows() || !pl.allFinite()) continue;
      Eigen::MatrixXd s = m.R + cand.H_pose * covariance.pose * cand.H_pose.transpose() +
                          cand.H_landmark * pl * cand.H_landmark.transpose();
      if (covariance.pose_landmark) {
        const Eigen::MatrixXd pxl = covariance.pose_landmark(cand.landmark);
        if (pxl.rows() == px && pxl.cols() == pl.rows()) {
          const Eigen::MatrixXd t = cand.H_pose * pxl * cand.H_landmark.transpose();
          s += t + t.transpose();
        }
      }
      if (cand.extra_cov.size() == r * r) s += cand.extra_cov;
      Eigen::LDLT<Eigen::MatrixXd> ldlt(s);
      if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) continue;
      const double nis = cand.innovation.dot(ldlt.solve(cand.innovation));
      const int dof = m.dof > 0 ? m.dof : static_cast<int>(r);
      if (std::isfinite(nis) && nis < ChiSquareQuantile(options.confidence, dof))
        ok.push_back({nis, static_cast<int>(c)});
    }
    std::sort(ok.begin(), ok.end());
    for (auto& [nis, c] : ok) order[i].push_back(c);
    result.individually_compatible += static_cast<int>(ok.size());
  }
  Search search(measurements, covariance, options, std::move(order));
  search.Run();
  result.assignment = search.best_;
  result.pairings = search.best_pairings_;
  result.joint_nis = search.best_nis_;
  result.nodes = search.nodes_;
  result.truncated = search.truncated_;
  return result;
}

}  // namespace semnav::slam
