// Scores against ground truth (`pavecloud eval`).
//
// Registration (structured-light paper §3.2, Table 2): how well a stitched sweep's estimated poses
// agree with the true ones, by the paper's two metrics on every adjacent pair of frames:
// - P-P, point-to-point: for a point p of frame i in the overlap with frame i − 1,
//   ‖ E_{i−1}⁻¹ E_i p − G_{i−1}⁻¹ G_i p ‖, E the estimated and G the true poses. It depends on the
//   relative motion only, so each side may live in its own coordinate system (section, lane). The
//   paper measures it at marked control points; here every overlap point is a control point.
// - P-Pl, point-to-plane: "the deviation of a registered point from the fitted surface plane of the
//   corresponding reference frame": the distance of E_{i−1}⁻¹ E_i p to the least-squares plane of
//   the k nearest points of frame i − 1 itself (a k-d tree over its raw points). Even with the true
//   motion it is not zero (range noise, texture within the plane's neighbourhood, spikes): that floor
//   is reported beside it.
// and, free of the gauge of any one frame, a section-level error: every point of a section's frames
// placed by the estimated poses, the whole section aligned to the truth by Kabsch (no scale), then the
// remaining point error.
//
// The overlap of a pair is taken from the truth: the points of frame i that, placed by the true
// motion, have a point of frame i − 1 within `overlapRadius`. So every method is scored on the same
// points, and spikes (centimetres off the surface) fall out of it by themselves. Frames i − 1 and i in
// different sections are "not registered" (their poses are in different coordinate systems); their
// errors are NaN.
//
// Units: metres and radians. Poses map a frame's raw input coordinates (PointCloud world
// coordinates, as read from its file) into the section (estimated) or the lane (truth), as in
// POSES.json of CONTRACT.md. Thread-safety: pure functions (TBB inside; the results do not depend on
// the thread count).
#pragma once

#include "pave/core.hpp"

#include <cmath>
#include <cstddef>
#include <span>
#include <vector>

namespace pave {

// ---------------------------------------------------------------------------------------------
// Registration

struct EstimatedPoses {
  std::vector<RigidTransform> poses; // per frame: raw frame coordinates → its section's coordinates
  std::vector<int> sectionOf;        // per frame: its section; empty: all frames in one section
};

struct RegistrationEvalParams {
  double overlapRadius = 0.003; // m, frame i's point is in the overlap when frame i − 1 has a point this near
  int planeNeighbours = 12; // 3..64 points of the reference frame per local plane (≈ 2 mm radius at 1.2 mm)
  std::size_t maxPoints = 20000;  // frame i's points evaluated per pair, a regular subsample (0: all)
  double successDistance = 0.002; // m, a registered pair succeeds when its mean P-P is at most this
};

// One adjacent pair: frame i onto frame i − 1.
struct PairError {
  int frame = 0;                   // i
  bool registered = false;         // frames i − 1 and i in the same section
  bool success = false;            // registered and pointToPoint ≤ successDistance
  std::size_t points = 0;          // frame i's points evaluated: its overlap, subsampled
  double overlap = 0;              // fraction of frame i's sampled points in the overlap
  double pointToPoint = NAN;       // m, mean P-P over the evaluated points
  double pointToPointMax = NAN;    // m, largest P-P of the evaluated points
  double pointToPlane = NAN;       // m, mean P-Pl
  double pointToPlaneMedian = NAN; // m, median P-Pl
  double pointToPlaneTruth = NAN;  // m, mean P-Pl with the true motion: the floor of the data
  double rotationError = NAN;      // rad, angle of (G_{i−1}⁻¹ G_i)⁻¹ E_{i−1}⁻¹ E_i
};

// One section, aligned to the truth as a whole.
struct SectionError {
  int section = 0;         // its value in EstimatedPoses::sectionOf
  std::vector<int> frames; // its frames
  std::size_t points = 0;  // points used (each frame subsampled as for the pairs)
  double mean = 0;         // m, mean ‖K E p − G p‖ after the best rigid K (0 for a one-frame section)
  double max = 0;          // m
};

struct RegistrationSummary {
  std::size_t pairs = 0, registered = 0, succeeded = 0; // adjacent pairs; registered; successful
  double registeredFraction = NAN;                      // registered / pairs (NaN without pairs)
  double successFraction = NAN;                         // succeeded / pairs
  double meanPointToPoint = NAN;                        // m, mean over the registered pairs of their mean P-P
  double meanPointToPlane = NAN;                        // m, the same for P-Pl
  double meanPointToPlaneTruth = NAN;                   // m, the same for the P-Pl floor (over all pairs)
  double maxPointToPoint = NAN;                         // m, largest point P-P over the registered pairs
  int worstPair = -1;             // frame i of the registered pair with the largest mean P-P
  double worstPointToPoint = NAN; // m, that pair's mean P-P
  double sectionMean = NAN;       // m, section-level error, mean over the points of sections of ≥ 2 frames
  double sectionMax = NAN;        // m, section-level error, largest
};

struct RegistrationErrors {
  std::vector<PairError> pairs; // pairs[k]: frame k + 1 onto frame k
  std::vector<SectionError> sections;
  RegistrationSummary summary;
};

// Throws pave::Error when the counts of frames, poses, sections and truths differ or a frame is empty.
RegistrationErrors registrationErrors(const std::vector<PointCloud>& frames, const EstimatedPoses& estimated,
                                      const std::vector<RigidTransform>& truth,
                                      const RegistrationEvalParams& params = {});

// The P-Pl kernel: for each query (world coordinates of `reference`), its distance to the
// least-squares plane (PCA) of its `neighbours` nearest points of `reference` (k-d tree, nanoflann).
// NaN for every query when the reference has fewer than 3 points.
std::vector<double> localPlaneDistances(const PointCloud& reference, std::span<const Eigen::Vector3d> queries,
                                        int neighbours = 12);

} // namespace pave

// =============================================================================================
// Segmentation (structured-light paper §3.3.1, Table 3; issue 5 item 6) — appended block.
//
// Per-point precision, recall and F1 of a labelling against the truth, point by point (the same
// points in the same order, e.g. a LABELS.ply of `pavecloud detect` and the truth labels of the
// same cloud): "precision reflects the proportion of correctly segmented rutting points among all
// the points predicted as rutting, … recall … among all the ground-truth rutting points", F1 their
// harmonic mean. Classes are the integer values of CONTRACT.md (−1 not road, 0 intact road, 1 rut,
// 2 pothole, 3 crack; any other integer is scored as a class of its own). Thread-safety: pure
// functions.

#include <string_view>

namespace pave {

// One class scored against the rest.
struct ClassScore {
  int cls = 0;                    // the class value
  std::size_t truePositives = 0;  // points of the class in both
  std::size_t falsePositives = 0; // given the class, another in the truth
  std::size_t falseNegatives = 0; // of the class in the truth, given another
  std::size_t truth = 0;          // points of the class in the truth (TP + FN)
  std::size_t predicted = 0;      // points given the class (TP + FP)
  double precision = NAN;         // TP / (TP + FP); NaN when nothing was given the class
  double recall = NAN;            // TP / (TP + FN); NaN when the truth has none
  double f1 = NAN;                // 2 TP / (2 TP + FP + FN); NaN when neither has any
  double iou = NAN;               // TP / (TP + FP + FN), the Jaccard index; NaN when neither has any
};

struct SegmentationEvalParams {
  int positive = 1; // the class of interest, scored against all the others (1: rut)
};

struct SegmentationScores {
  std::size_t points = 0;          // compared
  std::size_t correct = 0;         // points given their true class
  double accuracy = NAN;           // correct / points
  ClassScore positive;             // SegmentationEvalParams::positive against the rest (§3.3.1)
  std::vector<ClassScore> classes; // every class in the truth or the labelling, ascending by value
  // confusion[t][p]: points of true class classes[t].cls given class classes[p].cls.
  std::vector<std::vector<std::size_t>> confusion;
  double macroF1 = NAN; // mean F1 over the classes present in the truth
};

// Throws pave::Error when the two have different lengths.
SegmentationScores segmentationScores(std::span<const int> predicted, std::span<const int> truth,
                                      const SegmentationEvalParams& params = {});

// The integer labels of a labels cloud (LABELS.ply): its attribute `name` rounded to int. Throws
// pave::Error when the cloud has no such attribute or a value is not an integer.
std::vector<int> labelsOf(const PointCloud& labels, std::string_view name = "class");

} // namespace pave

// =============================================================================================
// Measurement accuracy (UAV paper §4, eqs. 3–4, Tables 6–9; issue 6 item 7) — appended block.
//
// Measurements of the method (perimeter, diameter or length, depth, …) against field measurements
// of the same distresses: RMSE (eq. 4) and the paired t-test of H0 "the mean difference is zero"
// at a significance level α (two-sided, Tables 7–9). Student's t distribution is computed here
// (regularised incomplete beta function by its continued fraction), not taken from a library.
// Units: those of the values. Thread-safety: pure functions.

#include <string>

namespace pave {

double studentTCdf(double t, double dof);      // P(T ≤ t) for dof > 0 degrees of freedom
double studentTQuantile(double p, double dof); // the t with P(T ≤ t) = p, for 0 < p < 1

struct PairedTTest {
  std::size_t n = 0;           // pairs
  double meanDifference = NAN; // mean of model − field
  double sdDifference = NAN;   // sample standard deviation of the differences (n − 1)
  double t = NAN;              // meanDifference / (sdDifference / √n)
  double dof = NAN;            // n − 1
  double pValue = NAN;         // two-sided
  double critical = NAN;       // t_{α/2, dof}
  bool reject = false;         // |t| ≥ critical: H0 rejected (the paper's "1")
};
// NaN fields and no rejection for fewer than 2 pairs. Throws pave::Error on a size mismatch or α ∉ (0, 1).
PairedTTest pairedTTest(std::span<const double> model, std::span<const double> field, double alpha = 0.05);

// eq. (4): √(Σ (model − field)² / N); NaN for no pairs. Throws pave::Error on a size mismatch.
double rmse(std::span<const double> model, std::span<const double> field);

// One measured quantity of one distress, by the method and in the field.
struct MeasurementPair {
  std::string quantity; // "perimeter", "diameter", "length", "depth", …
  int id = 0;           // the distress (report id)
  double model = NAN, field = NAN;
};

struct MeasurementAccuracy {
  std::string quantity;
  std::size_t n = 0;
  double rmse = NAN;         // eq. (4)
  double meanAbsolute = NAN; // mean of eq. (3), |model − field|
  PairedTTest test;
};
// Per quantity, in the order each first appears.
std::vector<MeasurementAccuracy> measurementAccuracy(std::span<const MeasurementPair> pairs,
                                                     double alpha = 0.05);

} // namespace pave
