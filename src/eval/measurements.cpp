// Measurement accuracy against field data (UAV paper §4): RMSE (eq. 4) and the paired t-test.
#include "pave/eval.hpp"

#include <cmath>
#include <limits>
#include <string>

namespace pave {

namespace {

// The continued fraction of the incomplete beta function (modified Lentz's method).
double betaFraction(double a, double b, double x) {
  constexpr double tiny = 1e-300, eps = 1e-15;
  const double qab = a + b, qap = a + 1, qam = a - 1;
  double c = 1, d = 1 - qab * x / qap;
  if (std::abs(d) < tiny) d = tiny;
  d = 1 / d;
  double h = d;
  for (int m = 1; m <= 10000; ++m) {
    const double m2 = 2.0 * m;
    double aa = m * (b - m) * x / ((qam + m2) * (a + m2));
    d = 1 + aa * d;
    d = std::abs(d) < tiny ? tiny : d;
    c = 1 + aa / c;
    c = std::abs(c) < tiny ? tiny : c;
    d = 1 / d;
    h *= d * c;
    aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
    d = 1 + aa * d;
    d = std::abs(d) < tiny ? tiny : d;
    c = 1 + aa / c;
    c = std::abs(c) < tiny ? tiny : c;
    d = 1 / d;
    const double del = d * c;
    h *= del;
    if (std::abs(del - 1) < eps) break;
  }
  return h;
}

// The regularised incomplete beta function I_x(a, b).
double incompleteBeta(double a, double b, double x) {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  const double front =
      std::exp(std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log1p(-x));
  return x < (a + 1) / (a + b + 2) ? front * betaFraction(a, b, x) / a
                                   : 1 - front * betaFraction(b, a, 1 - x) / b;
}

void sameSize(std::span<const double> a, std::span<const double> b) {
  if (a.size() != b.size())
    throw Error("eval", {}, {}, "model and field hold different numbers of measurements");
}

} // namespace

double studentTCdf(double t, double dof) {
  if (!(dof > 0)) return std::numeric_limits<double>::quiet_NaN();
  if (std::isinf(t)) return t > 0 ? 1.0 : 0.0;
  if (std::isnan(t)) return t;
  const double tail = 0.5 * incompleteBeta(dof / 2, 0.5, dof / (dof + t * t)); // P(T > |t|)
  return t > 0 ? 1 - tail : tail;
}

double studentTQuantile(double p, double dof) {
  if (!(p > 0 && p < 1) || !(dof > 0)) return std::numeric_limits<double>::quiet_NaN();
  double lo = -1, hi = 1;
  while (studentTCdf(lo, dof) > p) lo *= 2;
  while (studentTCdf(hi, dof) < p) hi *= 2;
  for (int it = 0; it < 200 && hi - lo > 1e-13 * std::max(1.0, std::abs(hi)); ++it) {
    const double mid = (lo + hi) / 2;
    (studentTCdf(mid, dof) < p ? lo : hi) = mid;
  }
  return (lo + hi) / 2;
}

PairedTTest pairedTTest(std::span<const double> model, std::span<const double> field, double alpha) {
  sameSize(model, field);
  if (!(alpha > 0 && alpha < 1)) throw Error("eval", {}, {}, "the significance level must be in (0, 1)");
  PairedTTest r;
  r.n = model.size();
  if (r.n < 2) return r;
  double mean = 0;
  for (std::size_t i = 0; i < r.n; ++i) mean += model[i] - field[i];
  mean /= static_cast<double>(r.n);
  double ss = 0;
  for (std::size_t i = 0; i < r.n; ++i) ss += (model[i] - field[i] - mean) * (model[i] - field[i] - mean);
  r.meanDifference = mean;
  r.sdDifference = std::sqrt(ss / static_cast<double>(r.n - 1));
  r.dof = static_cast<double>(r.n - 1);
  const double se = r.sdDifference / std::sqrt(static_cast<double>(r.n));
  r.t = se > 0 ? mean / se : (mean == 0 ? 0.0 : std::copysign(INFINITY, mean));
  r.pValue = 2 * studentTCdf(-std::abs(r.t), r.dof);
  r.critical = studentTQuantile(1 - alpha / 2, r.dof);
  r.reject = std::abs(r.t) >= r.critical;
  return r;
}

double rmse(std::span<const double> model, std::span<const double> field) {
  sameSize(model, field);
  if (model.empty()) return std::numeric_limits<double>::quiet_NaN();
  double s = 0;
  for (std::size_t i = 0; i < model.size(); ++i) s += (model[i] - field[i]) * (model[i] - field[i]);
  return std::sqrt(s / static_cast<double>(model.size()));
}

std::vector<MeasurementAccuracy> measurementAccuracy(std::span<const MeasurementPair> pairs, double alpha) {
  std::vector<MeasurementAccuracy> out;
  std::vector<std::vector<double>> model, field;
  for (const MeasurementPair& m : pairs) {
    if (!std::isfinite(m.model) || !std::isfinite(m.field)) continue;
    std::size_t k = 0;
    while (k < out.size() && out[k].quantity != m.quantity) ++k;
    if (k == out.size()) {
      MeasurementAccuracy a;
      a.quantity = m.quantity;
      out.push_back(a);
      model.emplace_back();
      field.emplace_back();
    }
    model[k].push_back(m.model);
    field[k].push_back(m.field);
  }
  for (std::size_t k = 0; k < out.size(); ++k) {
    out[k].n = model[k].size();
    out[k].rmse = rmse(model[k], field[k]);
    double a = 0;
    for (std::size_t i = 0; i < model[k].size(); ++i) a += std::abs(model[k][i] - field[k][i]);
    out[k].meanAbsolute = a / static_cast<double>(model[k].size());
    out[k].test = pairedTTest(model[k], field[k], alpha);
  }
  return out;
}

} // namespace pave
