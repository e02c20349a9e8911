// The object separation test's expected outcome by numerical integration
// (pointing_prediction.h).
#include "eval/pointing_prediction.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

namespace semnav::eval::pointing_prediction {
namespace {

constexpr double kDeg = M_PI / 180.0;

Status Invalid(const std::string& m) { return MakeError(ErrorCode::kInvalidArgument, m); }

bool Finite(double v) { return std::isfinite(v); }

// One angle's density on the grid cells (probability per cell), one row per spread node.
std::vector<std::vector<double>> CellMasses(const std::vector<double>& centres, double step,
                                            double mu, double sigma, double tracker, double f,
                                            double s, const std::vector<double>& z) {
  const double h2 = std::max(0.0, sigma * sigma - tracker * tracker);
  std::vector<std::vector<double>> out(z.size(), std::vector<double>(centres.size()));
  for (size_t k = 0; k < z.size(); ++k) {
    const double spread = std::exp(-s * s + s * z[k]);
    const double var = f * h2 + (1.0 - f) * h2 * spread * spread + tracker * tracker;
    const double sd = std::sqrt(var);
    for (size_t i = 0; i < centres.size(); ++i) {
      const double u = (centres[i] - mu) / sd;
      out[k][i] = std::exp(-0.5 * u * u) / (sd * std::sqrt(2.0 * M_PI)) * step;
    }
  }
  return out;
}

// Cell centres covering [lo, hi] with a step at most `step`; the actual step in *used.
std::vector<double> Cells(double lo, double hi, double step, double* used) {
  const int n = std::max(1, static_cast<int>(std::ceil((hi - lo) / step)));
  *used = (hi - lo) / n;
  std::vector<double> c(n);
  for (int i = 0; i < n; ++i) c[i] = lo + (i + 0.5) * *used;
  return c;
}

// The pmf of X ~ Bin(n, p), x = 0..n.
std::vector<double> BinomialPmf(int n, double p) {
  std::vector<double> f(n + 1, 0.0);
  if (p <= 0 || p >= 1) {
    f[p <= 0 ? 0 : n] = 1.0;
    return f;
  }
  for (int x = 0; x <= n; ++x)
    f[x] = std::exp(std::lgamma(n + 1.0) - std::lgamma(x + 1.0) - std::lgamma(n - x + 1.0) +
                    x * std::log(p) + (n - x) * std::log1p(-p));
  return f;
}

// P(K <= x), x = 0..sum n, for K the sum of the groups at p_low (high = false) or p_high.
std::vector<double> SumCdf(const std::vector<BinomialGroup>& groups, bool high) {
  std::vector<double> f = {1.0};
  for (const BinomialGroup& g : groups) {
    const std::vector<double> b =
        BinomialPmf(g.n, std::clamp(high ? std::max(g.p_low, g.p_high) : g.p_low, 0.0, 1.0));
    std::vector<double> c(f.size() + g.n, 0.0);
    for (size_t i = 0; i < f.size(); ++i)
      for (int x = 0; x <= g.n; ++x) c[i + x] += f[i] * b[x];
    f = std::move(c);
  }
  double s = 0;
  for (double& x : f) x = std::min(1.0, s += x);
  f.back() = 1.0;
  return f;
}

}  // namespace

Status RayPopulation::Validate() const {
  for (double v : {mu_theta, mu_psi, sigma_theta, sigma_psi, tracker_sigma_theta, tracker_sigma_psi,
                   between_user_fraction, spread_log_sigma})
    if (!Finite(v)) return Invalid("ray population: values must be finite");
  if (!(sigma_theta > 0 && sigma_psi > 0)) return Invalid("ray population: sigma must be > 0");
  if (!(tracker_sigma_theta >= 0 && tracker_sigma_psi >= 0))
    return Invalid("ray population: tracker sigma must be >= 0");
  if (!(between_user_fraction >= 0 && between_user_fraction <= 1))
    return Invalid("ray population: between_user_fraction must be in [0, 1]");
  if (!(spread_log_sigma >= 0 && spread_log_sigma < 2))
    return Invalid("ray population: spread_log_sigma must be in [0, 2)");
  return OkStatus();
}

const char* CovarianceName(Covariance c) {
  return c == Covariance::kVariance ? "variance" : "paper_literal";
}

double EffectiveSigma(double sigma, Covariance c) {
  // Literal: D^2 = (d / 1 deg)^2 / (sigma / 1 deg) = (d / (sqrt(sigma / 1 deg) deg))^2.
  return c == Covariance::kVariance ? sigma : std::sqrt(sigma / kDeg) * kDeg;
}

Status Rule::Validate() const {
  if (auto s = stats.Validate(); !s) return s;
  if (auto s = other_stats.Validate(); !s) return s;
  if (!(d_thresh > 0 && Finite(d_thresh))) return Invalid("rule: d_thresh must be > 0");
  if (!(ambiguity_ratio > 0 && ambiguity_ratio <= 1))
    return Invalid("rule: ambiguity_ratio must be in (0, 1]");
  return OkStatus();
}

Status PredictionOptions::Validate() const {
  if (!(grid_step > 0 && grid_step <= 1.0 * kDeg))
    return Invalid("prediction: grid_step must be in (0, 1 deg]");
  if (!(spread_nodes >= 1 && spread_nodes <= 201))
    return Invalid("prediction: spread_nodes must be in [1, 201]");
  if (!(hand_distance_sd >= 0 && hand_distance_sd <= 0.1))
    return Invalid("prediction: hand_distance_sd must be in [0, 0.1] m");
  if (!(sigma_margin >= 0 && sigma_margin < 0.5))
    return Invalid("prediction: sigma_margin must be in [0, 0.5)");
  return OkStatus();
}

void NormalNodes(int n, double half_width, std::vector<double>* z, std::vector<double>* w) {
  z->resize(n), w->resize(n);
  double sum = 0;
  for (int k = 0; k < n; ++k) {
    (*z)[k] = -half_width + (k + 0.5) * 2.0 * half_width / n;
    (*w)[k] = std::exp(-0.5 * (*z)[k] * (*z)[k]);
    sum += (*w)[k];
  }
  for (double& x : *w) x /= sum;
}

bool OtherAngles(const Eigen::Vector3d& hand, const Eigen::Vector3d& intended, double theta,
                 double psi, const Eigen::Vector3d& point, double* theta_o, double* psi_o) {
  // The ray with yaw phi and pitch lambda has the frame z = (cl cp, cl sp, sl),
  // x = z x up / |.| = (sp, -cp, 0), y = z x x = (sl cp, sl sp, -cl). The intended can's unit
  // direction u must equal v_x x + v_y y + v_z z with v = normalize(tan theta, tan psi, 1):
  // vertically u_z = v_z sl - v_y cl; horizontally u_h = a (cp, sp) - v_x (-sp, cp) with
  // a = v_y sl + v_z cl, so a = sqrt(|u_h|^2 - v_x^2), lambda = atan2(u_z, a) - atan2(-v_y, v_z)
  // and phi = atan2(u_y, u_x) - atan2(-v_x, a).
  const Eigen::Vector3d u = (intended - hand).normalized();
  const Eigen::Vector3d v = Eigen::Vector3d(std::tan(theta), std::tan(psi), 1.0).normalized();
  const double a2 = u.x() * u.x() + u.y() * u.y() - v.x() * v.x();
  if (!(a2 > 1e-12)) return false;
  const double a = std::sqrt(a2);
  const double lambda = std::atan2(u.z(), a) - std::atan2(-v.y(), v.z());
  const double phi = std::atan2(u.y(), u.x()) - std::atan2(-v.x(), a);
  const double cl = std::cos(lambda), sl = std::sin(lambda);
  const double cp = std::cos(phi), sp = std::sin(phi);
  if (!(cl > 1e-6)) return false;
  const Eigen::Vector3d x(sp, -cp, 0.0), y(sl * cp, sl * sp, -cl), z(cl * cp, cl * sp, sl);
  const Eigen::Vector3d q = point - hand;
  *theta_o = std::atan2(q.dot(x), q.dot(z));
  *psi_o = std::atan2(q.dot(y), q.dot(z));
  return true;
}

Outcome Decide(double d_intended, double d_other, const Rule& rule) {
  const bool in_i = d_intended <= rule.d_thresh, in_o = d_other <= rule.d_thresh;
  if (!in_i) return Outcome::kOther;  // none within, or only the other can
  if (!in_o) return Outcome::kIntended;
  const double lo = std::min(d_intended, d_other), hi = std::max(d_intended, d_other);
  const double ratio = hi > 0 ? lo / hi : 1.0;
  if (ratio > rule.ambiguity_ratio) return Outcome::kAmbiguous;
  return d_intended < d_other ? Outcome::kIntended : Outcome::kOther;
}

Result<Prediction> Predict(const RayPopulation& pop, const Rule& rule, const Scene& scene,
                           const PredictionOptions& o) {
  if (auto s = pop.Validate(); !s) return std::unexpected(s.error());
  if (auto s = rule.Validate(); !s) return std::unexpected(s.error());
  if (auto s = o.Validate(); !s) return std::unexpected(s.error());
  const double dist = (scene.intended - scene.hand).norm();
  if (!(dist > 5 * o.hand_distance_sd && dist > 0.05))
    return std::unexpected(Invalid("prediction: the hand must be well away from the can").error());

  // The intended can's D <= d_thresh ellipse, bounded by its box: the only region where the
  // rule can choose it or flag the gesture ambiguous.
  const double T = rule.d_thresh;
  const double st = EffectiveSigma(rule.stats.sigma_theta, rule.covariance);
  const double sp = EffectiveSigma(rule.stats.sigma_psi, rule.covariance);
  const double sto = EffectiveSigma(rule.other_stats.sigma_theta, rule.covariance);
  const double spo = EffectiveSigma(rule.other_stats.sigma_psi, rule.covariance);
  double step_t = 0, step_p = 0;
  const std::vector<double> th =
      Cells(rule.stats.mu_theta - T * st, rule.stats.mu_theta + T * st, o.grid_step, &step_t);
  const std::vector<double> ps =
      Cells(rule.stats.mu_psi - T * sp, rule.stats.mu_psi + T * sp, o.grid_step, &step_p);

  // Per cell inside the ellipse: the intended can's D and the other can's angular offset.
  // The hand's distance: nodes and weights (3-point Gauss-Hermite), as scales of the offset.
  std::vector<std::pair<double, double>> hand_nodes = {{1.0, 1.0}};
  if (o.hand_distance_sd > 0) {
    const double h = std::sqrt(3.0) * o.hand_distance_sd;
    hand_nodes = {{dist / (dist - h), 1.0 / 6}, {1.0, 2.0 / 3}, {dist / (dist + h), 1.0 / 6}};
  }
  struct Cell {
    int i, j;
    double ambiguous = 0, correct = 0;  // weights over the hand nodes
  };
  std::vector<Cell> cells;
  for (size_t i = 0; i < th.size(); ++i)
    for (size_t j = 0; j < ps.size(); ++j) {
      const double ct = (th[i] - rule.stats.mu_theta) / st;
      const double cp = (ps[j] - rule.stats.mu_psi) / sp;
      const double d = std::sqrt(ct * ct + cp * cp);
      if (d > T) continue;
      double to = 0, po = 0;
      if (!OtherAngles(scene.hand, scene.intended, th[i], ps[j], scene.other, &to, &po))
        return std::unexpected(Invalid("prediction: no ray sees the intended can at a grid "
                                       "angle (the scene is not a pointing scene)")
                                   .error());
      Cell c{static_cast<int>(i), static_cast<int>(j)};
      for (const auto& [s, hw] : hand_nodes) {
        const double ot = th[i] + s * (to - th[i]) - rule.other_stats.mu_theta;
        const double op = ps[j] + s * (po - ps[j]) - rule.other_stats.mu_psi;
        const Outcome out =
            Decide(d, std::sqrt(ot * ot / (sto * sto) + op * op / (spo * spo)), rule);
        c.ambiguous += out == Outcome::kAmbiguous ? hw : 0.0;
        c.correct += out == Outcome::kIntended ? hw : 0.0;
      }
      cells.push_back(c);
    }

  std::vector<double> z, w;
  NormalNodes(pop.spread_log_sigma > 0 ? o.spread_nodes : 1, 5.0, &z, &w);
  if (pop.spread_log_sigma == 0) z = {0.0}, w = {1.0};

  auto integrate = [&](double scale) {
    const auto mt =
        CellMasses(th, step_t, pop.mu_theta, scale * pop.sigma_theta, pop.tracker_sigma_theta,
                   pop.between_user_fraction, pop.spread_log_sigma, z);
    const auto mp = CellMasses(ps, step_p, pop.mu_psi, scale * pop.sigma_psi, pop.tracker_sigma_psi,
                               pop.between_user_fraction, pop.spread_log_sigma, z);
    Probabilities p;
    for (const Cell& c : cells) {
      double mass = 0;
      for (size_t k = 0; k < z.size(); ++k) mass += w[k] * mt[k][c.i] * mp[k][c.j];
      p.intended_within += mass;
      p.ambiguous += c.ambiguous * mass;
      p.correct += c.correct * mass;
    }
    return p;
  };

  Prediction pred;
  pred.nominal = integrate(1.0);
  pred.low = pred.high = pred.nominal;
  if (o.sigma_margin > 0) {
    for (double scale : {1.0 - o.sigma_margin, 1.0 + o.sigma_margin}) {
      const Probabilities q = integrate(scale);
      pred.low.ambiguous = std::min(pred.low.ambiguous, q.ambiguous);
      pred.low.correct = std::min(pred.low.correct, q.correct);
      pred.low.intended_within = std::min(pred.low.intended_within, q.intended_within);
      pred.high.ambiguous = std::max(pred.high.ambiguous, q.ambiguous);
      pred.high.correct = std::max(pred.high.correct, q.correct);
      pred.high.intended_within = std::max(pred.high.intended_within, q.intended_within);
    }
  }
  return pred;
}

bool BinomialAccepts(int k, const std::vector<BinomialGroup>& groups, double alpha, int* lo,
                     int* hi) {
  const std::vector<double> c_low = SumCdf(groups, false), c_high = SumCdf(groups, true);
  const int n = static_cast<int>(c_low.size()) - 1;
  int klo = 0, khi = n;
  while (klo < n && c_low[klo] < alpha / 2) ++klo;
  while (khi > 0 && 1.0 - c_high[khi - 1] < alpha / 2) --khi;  // P(K >= khi) at p_high
  if (lo) *lo = klo;
  if (hi) *hi = khi;
  return k >= klo && k <= khi;
}

}  // namespace semnav::eval::pointing_prediction
