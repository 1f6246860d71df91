// Per-point segmentation scores (structured-light paper §3.3.1): a confusion matrix over the
// classes of either labelling, and precision, recall, F1 and IoU of each class against the rest.
#include "pave/eval.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace pave {

namespace {

ClassScore scoreOf(int cls, std::size_t tp, std::size_t fp, std::size_t fn) {
  ClassScore s;
  s.cls = cls;
  s.truePositives = tp;
  s.falsePositives = fp;
  s.falseNegatives = fn;
  s.truth = tp + fn;
  s.predicted = tp + fp;
  const auto ratio = [](std::size_t a, std::size_t b) {
    return b ? static_cast<double>(a) / static_cast<double>(b) : NAN;
  };
  s.precision = ratio(tp, tp + fp);
  s.recall = ratio(tp, tp + fn);
  s.f1 = ratio(2 * tp, 2 * tp + fp + fn);
  s.iou = ratio(tp, tp + fp + fn);
  return s;
}

} // namespace

SegmentationScores segmentationScores(std::span<const int> predicted, std::span<const int> truth,
                                      const SegmentationEvalParams& params) {
  if (predicted.size() != truth.size())
    throw Error("eval", {}, {},
                std::to_string(predicted.size()) + " labels for " + std::to_string(truth.size()) +
                    " true labels: the two must hold the same points in the same order");
  SegmentationScores out;
  out.points = truth.size();
  std::vector<int> values(truth.begin(), truth.end());
  values.insert(values.end(), predicted.begin(), predicted.end());
  std::sort(values.begin(), values.end());
  values.erase(std::unique(values.begin(), values.end()), values.end());
  const std::size_t c = values.size();
  const auto index = [&](int v) {
    return static_cast<std::size_t>(std::lower_bound(values.begin(), values.end(), v) - values.begin());
  };
  out.confusion.assign(c, std::vector<std::size_t>(c, 0));
  // Labels are a handful of small integers: a direct table for −8…55, the search otherwise.
  constexpr int kLow = -8, kHigh = 56;
  std::vector<std::size_t> direct(kHigh - kLow, 0);
  for (int v = kLow; v < kHigh; ++v)
    direct[static_cast<std::size_t>(v - kLow)] =
        std::binary_search(values.begin(), values.end(), v) ? index(v) : 0;
  const auto slot = [&](int v) {
    return v >= kLow && v < kHigh ? direct[static_cast<std::size_t>(v - kLow)] : index(v);
  };
  for (std::size_t i = 0; i < truth.size(); ++i) ++out.confusion[slot(truth[i])][slot(predicted[i])];

  double f1Sum = 0;
  int present = 0;
  for (std::size_t k = 0; k < c; ++k) {
    std::size_t tp = out.confusion[k][k], fp = 0, fn = 0;
    for (std::size_t j = 0; j < c; ++j) {
      if (j == k) continue;
      fp += out.confusion[j][k];
      fn += out.confusion[k][j];
    }
    out.correct += tp;
    out.classes.push_back(scoreOf(values[k], tp, fp, fn));
    if (tp + fn > 0) {
      f1Sum += out.classes.back().f1;
      ++present;
    }
  }
  out.accuracy = out.points ? static_cast<double>(out.correct) / static_cast<double>(out.points) : NAN;
  out.macroF1 = present ? f1Sum / present : NAN;
  const auto it = std::find_if(out.classes.begin(), out.classes.end(),
                               [&](const ClassScore& s) { return s.cls == params.positive; });
  out.positive = it != out.classes.end() ? *it : scoreOf(params.positive, 0, 0, 0);
  return out;
}

std::vector<int> labelsOf(const PointCloud& labels, std::string_view name) {
  const Attribute* a = labels.attribute(name);
  if (!a) throw Error("eval", {}, {}, "the labels have no \"" + std::string(name) + "\" attribute");
  std::vector<int> out(a->values.size());
  for (std::size_t i = 0; i < out.size(); ++i) {
    const double v = a->values[i];
    if (!(std::abs(v) < 2e9) || v != std::round(v))
      throw Error("eval", {}, "point " + std::to_string(i),
                  "\"" + std::string(name) + "\" is " + std::to_string(v) + ", not an integer class");
    out[i] = static_cast<int>(v);
  }
  return out;
}

} // namespace pave
