// Frame i onto frame i − 1: the coarse stages (cover rims, feature matches, dense correlation, the
// FPFH baseline), ICP from their hypotheses, and the judgement of the fit.
#include "registration/pair.hpp"

#include "pave/geometry.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>

namespace pave {

std::string_view coarseMethodName(CoarseMethod m) {
  switch (m) {
  case CoarseMethod::None: return "";
  case CoarseMethod::CoverRim: return "cover rim";
  case CoarseMethod::Features: return "features";
  case CoarseMethod::Correlation: return "correlation";
  case CoarseMethod::Fpfh: return "fpfh";
  }
  return "";
}

namespace stitch {
namespace {

// Both frames' rims, when they see one of the same radius.
bool sameRim(const Frame& source, const Frame& target, const StitchParams& p) {
  return source.rim && target.rim && std::abs(source.rim->radius - target.rim->radius) <= p.rimTolerance;
}

// Where a motion takes the source's rim centre, less the target's (xy, m).
Eigen::Vector2d rimMisfit(const RigidTransform& T, const Frame& source, const Frame& target) {
  const Eigen::Vector2d c = source.rim->centre;
  return (T * Eigen::Vector3d(c.x(), c.y(), 0)).head<2>() - target.rim->centre;
}

// T moved in xy so that it lays the source's rim centre on the target's.
RigidTransform ontoRim(RigidTransform T, const Frame& source, const Frame& target) {
  T.translation().head<2>() -= rimMisfit(T, source, target);
  return T;
}

// The largest displacement of a frame corner between two motions (m).
double cornerDisplacement(const RigidTransform& a, const RigidTransform& b, const HeightGrid& g,
                          bool inPlane = false) {
  double worst = 0;
  for (double x : {g.x0, g.x0 + g.cols * g.cell})
    for (double y : {g.y0, g.y0 + g.rows * g.cell}) {
      const Eigen::Vector3d d = a * Eigen::Vector3d(x, y, 0) - b * Eigen::Vector3d(x, y, 0);
      worst = std::max(worst, inPlane ? d.head<2>().norm() : d.norm());
    }
  return worst;
}

// The same of a fit from its coarse estimate, in the plane: the rims and the dense correlation
// estimate a turn about z and a shift, and leave the height and the tilt to ICP; and frames
// levelled on planes that a rut tilts differ by more than 20 mm at a corner (a tined pair of a
// variety sweep: ICP 1 mm from the correlation's peak in the plane, 27 mm from it in space).
double offCoarse(const RigidTransform& fit, const RigidTransform& coarse, const HeightGrid& g) {
  return cornerDisplacement(fit, coarse, g, true);
}

// The pair's RMS limits (m): StitchParams' multiples of its noise floor.
struct Limits {
  double floor, maxRms, acceptRms, maxDistinctRms;
};

Limits limitsOf(const Frame& source, const Frame& target, const StitchParams& p) {
  const double floor = std::max(p.minNoiseFloor, std::sqrt(0.5 * (source.noiseFloor * source.noiseFloor +
                                                                  target.noiseFloor * target.noiseFloor)));
  return {floor, p.maxIcpRms * floor, p.acceptIcpRms * floor, p.maxDistinctIcpRms * floor};
}

// Where ICP stops for a pair of this noise floor: when an update moves no sample by more than
// StitchParams' icpConvergence floors, and never before `least` (its params' own convergence).
double convergenceAt(double floor, double least, const StitchParams& p) {
  return std::max(least, p.icpConvergence * floor);
}

// ICP for this pair.
IcpParams icpFor(const Limits& limits, const StitchParams& p) {
  IcpParams icp = p.icp;
  icp.convergence = convergenceAt(limits.floor, p.icp.convergence, p);
  return icp;
}

// Accepts or refuses a refined motion (RMS up to maxRms, m), with the reason.
PairRegistration judge(PairRegistration out, const IcpResult& icp, const RigidTransform& coarse,
                       const Frame& source, const Frame& target, const StitchParams& p, double maxRms) {
  out.icpRms = icp.rms;
  out.overlap = icp.overlap;
  out.toPrevious = icp.transform;
  if (icp.overlap < p.minOverlap) {
    out.reason = fmt::format("overlap {:.0f} % is below {:.0f} %", 100 * icp.overlap, 100 * p.minOverlap);
    return out;
  }
  if (!(icp.agreement >= p.minAgreement)) {
    out.reason =
        fmt::format("surfaces disagree after ICP: {:.0f} % of the overlap within {:.0f} mm (need {:.0f} %)",
                    100 * icp.agreement, 1e3 * p.icp.maxDistance, 100 * p.minAgreement);
    return out;
  }
  if (!(icp.rms <= maxRms)) {
    out.reason =
        fmt::format("surfaces disagree after ICP: {:.2f} mm RMS (limit {:.2f} mm, {:.1f} noise floors)",
                    1e3 * icp.rms, 1e3 * maxRms, maxRms / out.noiseFloor);
    return out;
  }
  if (p.method != RegistrationMethod::Icp &&
      offCoarse(icp.transform, coarse, source.raster.grid) > p.maxCoarseToFine) {
    // Far from the estimate, the fit must explain the band images at least as well as it did.
    const double atFit = bandCorrelation(source.bands, target.bands, icp.transform),
                 atCoarse = bandCorrelation(source.bands, target.bands, coarse);
    if (!(atFit >= atCoarse)) {
      out.reason = fmt::format("ICP left the coarse estimate by more than {:.0f} mm, to where the band "
                               "images correlate {:.2f} (at the estimate {:.2f})",
                               1e3 * p.maxCoarseToFine, atFit, atCoarse);
      return out;
    }
  }
  out.registered = true;
  return out;
}

// `h` raised and tilted onto the target's surface: the differences of height between the target
// and the moved source, at the pyramid's coarsest level, fitted by a plane (from their median, then
// least squares over those within 3 robust σ of it, pave::rejectionBand, twice). The dense
// correlation estimates a turn about z and a shift, and frames levelled on planes that a rut tilts
// lie 20 mm and more apart in height, beyond ICP's reach (IcpParams::maxDistance at that level): a
// grating pair of a variety sweep, its correlation peak 4 mm off in the plane, went 1.5 m astray.
RigidTransform settled(const RigidTransform& h, const Frame& source, const Frame& target,
                       const StitchParams& p) {
  const int f = p.icp.pyramid.empty() ? 1 : *std::max_element(p.icp.pyramid.begin(), p.icp.pyramid.end());
  const HeightGrid *s = source.pyramid.level(f), *t = target.pyramid.level(f);
  if (!s || !t) return h;
  std::vector<Eigen::Vector3d> d; // target x, y and the height difference there
  for (int r = 0; r < s->rows; ++r)
    for (int c = 0; c < s->cols; ++c) {
      if (!s->filled(r, c)) continue;
      const Eigen::Vector2d xy = s->cellCentre(r, c);
      const Eigen::Vector3d q = h * Eigen::Vector3d(xy.x(), xy.y(), s->at(r, c));
      double z = 0;
      if (t->bilinear(q.x(), q.y(), z)) d.emplace_back(q.x(), q.y(), z - q.z());
    }
  if (d.size() < 16) return h;
  std::vector<double> residual(d.size());
  for (std::size_t i = 0; i < d.size(); ++i) residual[i] = d[i].z();
  Eigen::Vector3d plane(upperMedian(residual), 0, 0); // a + b x + c y
  for (int pass = 0; pass < 2; ++pass) {
    const auto off = [&](const Eigen::Vector3d& e) {
      return e.z() - plane.dot(Eigen::Vector3d(1, e.x(), e.y()));
    };
    for (std::size_t i = 0; i < d.size(); ++i) residual[i] = std::abs(off(d[i]));
    const double band = rejectionBand(residual, 3.0, 0.0);
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::Zero();
    for (const Eigen::Vector3d& e : d)
      if (std::abs(off(e)) <= band) {
        const Eigen::Vector3d j(1, e.x(), e.y());
        A += j * j.transpose();
        b += j * e.z();
      }
    const Eigen::Vector3d next = A.ldlt().solve(b);
    if (!next.allFinite()) break;
    plane = next;
  }
  // z + a + b x + c y is z after a small turn ω = (c, −b, 0) about the origin and a rise a.
  const Eigen::Vector3d omega(plane.z(), -plane.y(), 0);
  RigidTransform lift = RigidTransform::Identity();
  if (omega.norm() > 0) lift.rotate(Eigen::AngleAxisd(omega.norm(), omega.normalized()));
  lift.pretranslate(Eigen::Vector3d(0, 0, plane.x()));
  return lift * h;
}

// A move of a fit (in the target's coordinates) that the fit must beat, and how it reads.
struct Probe {
  RigidTransform move;
  std::string what; // "3 mm along x"
};

// `out` refused, with `leaves` and the RMS of both, when its fit does not leave at most `ratio` of the
// RMS at a probe's move of it, unrefined: the surfaces do not fix the motion that far.
PairRegistration distinctFromProbes(PairRegistration out, const std::vector<Probe>& probes, double ratio,
                                    std::string_view leaves, const Frame& source, const Frame& target,
                                    const StitchParams& p) {
  IcpParams residual = p.icp; // the RMS where a motion puts the frame, without moving it
  residual.pyramid = {1};
  residual.iterations = 1;
  for (const Probe& probe : probes) {
    const double rms =
        icpPointToPlane(source.pyramid, target.pyramid, probe.move * out.toPrevious, residual).rms;
    if (!(out.icpRms <= ratio * rms)) {
      out.reason = fmt::format("{}: {:.2f} mm RMS here, {:.2f} mm {}", leaves, 1e3 * out.icpRms, 1e3 * rms,
                               probe.what);
      out.registered = false;
      break;
    }
  }
  return out;
}

struct IcpStart {
  RigidTransform coarse, start; // the coarse estimate ICP is judged against, and where it starts
  double screenRms = 0;         // m, the screen's (0: not screened)
};

// Every hypothesis; or, when they are more than refineHypotheses, the distinct fits of a screen by
// ICP at the pyramid's coarsest level, best first, with `fine` left holding the finer levels.
// `settle`: ICP starts from the hypotheses settled (the dense correlation's, turns about z and shifts;
// the rims' are kept as they are, which leaves the scenarios' manhole pairs 2 µm closer).
std::vector<IcpStart> icpStarts(const std::vector<RigidTransform>& hypotheses, const Frame& source,
                                const Frame& target, const StitchParams& p, IcpParams& fine, bool settle) {
  const auto lift = [&](const RigidTransform& h) { return settle ? settled(h, source, target, p) : h; };
  std::vector<IcpStart> starts;
  if (static_cast<int>(hypotheses.size()) <= p.refineHypotheses || p.icp.pyramid.size() < 2) {
    for (const RigidTransform& h : hypotheses) starts.push_back({h, lift(h), 0.0});
    return starts;
  }
  IcpParams screen = fine;
  screen.pyramid = {fine.pyramid.front()};
  screen.iterations = std::min(fine.iterations, p.screenIterations);
  fine.pyramid.erase(fine.pyramid.begin());
  std::vector<std::pair<IcpResult, RigidTransform>> screened;
  for (const RigidTransform& h : hypotheses)
    screened.emplace_back(icpPointToPlane(source.pyramid, target.pyramid, lift(h), screen), h);
  std::stable_sort(screened.begin(), screened.end(),
                   [](const auto& a, const auto& b) { return a.first.rms < b.first.rms; });
  // Screened fits within a cell of a better one have found the same optimum; its coarse estimate
  // is the hypothesis nearest to it (ICP may not wander far from its estimate).
  const HeightGrid& g = source.raster.grid;
  const double same = screen.pyramid.front() * g.cell;
  for (const auto& [icp, h] : screened) {
    if (icp.overlap < p.minOverlap) continue;
    const RigidTransform& fit = icp.transform; // clang 14 cannot capture a structured binding
    const auto found = std::find_if(starts.begin(), starts.end(), [&](const IcpStart& s) {
      return cornerDisplacement(s.start, fit, g) <= same;
    });
    if (found == starts.end())
      starts.push_back({h, icp.transform, icp.rms});
    else if (found != starts.end() &&
             offCoarse(found->start, h, g) < offCoarse(found->start, found->coarse, g))
      found->coarse = h;
  }
  if (starts.empty())
    starts.push_back({screened.front().second, screened.front().first.transform, screened.front().first.rms});
  return starts;
}

// What tells a coarse estimate's optimum from the others a pattern may repeat.
enum class Evidence {
  Consensus,   // a RANSAC consensus of matched features: a fit is taken up to maxIcpRms; above it,
               // its distinctness is for the dense correlation's many fits to show (two consensus
               // sets over a rib lattice are not all its periods)
  Correlation, // one of many correlation peaks: above acceptIcpRms only when distinct too, the
               // screen's fits being refined until one that is as good is found or none is left
  Landmark,    // both cover rims: the rims tell a rib lattice's periods apart, up to maxDistinctIcpRms
};

// ICP from each coarse hypothesis (or from the best refineHypotheses of a screen, and for
// Evidence::Correlation from the rest of it while the best fit so far must be distinct); the best
// usable fit is judged, against the best fit that ends elsewhere when there is one
// (StitchParams::distinctRatio). Over a cover's rib lattice the periods' fits tie, and the runner-up
// may screen fifth or later; among many peaks, a smooth surface laid flat on another at a wrong place
// can fit within 0.3 mm (over a 14 % overlap).
PairRegistration refineBest(PairRegistration out, const std::vector<RigidTransform>& hypotheses,
                            const Frame& source, const Frame& target, const StitchParams& p,
                            StageTimes& times, Evidence evidence) {
  const Stopwatch t;
  struct Fit {
    IcpResult icp;
    RigidTransform coarse;
  };
  const Limits limits = limitsOf(source, target, p);
  out.noiseFloor = limits.floor;
  IcpParams fine = icpFor(limits, p);
  const std::vector<IcpStart> starts =
      icpStarts(hypotheses, source, target, p, fine, evidence == Evidence::Correlation);
  std::vector<Fit> usable;
  std::optional<Fit> first; // judged when no fit is usable, for its reason
  double bestRms = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < starts.size(); ++k) {
    const auto& [h, start, screenRms] = starts[k];
    // Past refineHypotheses, only starts that screened about as well as the best may tie with it.
    const bool undecided = bestRms > limits.acceptRms && bestRms <= limits.maxDistinctRms &&
                           screenRms * p.distinctRatio <= starts.front().screenRms;
    if (static_cast<int>(k) >= p.refineHypotheses && !(evidence == Evidence::Correlation && undecided)) break;
    const IcpResult icp = icpPointToPlane(source.pyramid, target.pyramid, start, fine);
    if (!first) first = Fit{icp, h};
    if (icp.overlap < p.minOverlap) continue;
    usable.push_back({icp, h});
    bestRms = std::min(bestRms, icp.rms);
    if (icp.rms <= limits.acceptRms && judge(out, icp, h, source, target, p, limits.maxRms).registered) break;
  }
  times.icp += t.seconds();
  if (usable.empty())
    return first ? judge(out, first->icp, first->coarse, source, target, p, limits.maxRms) : out;
  const auto best = std::min_element(usable.begin(), usable.end(),
                                     [](const Fit& a, const Fit& b) { return a.icp.rms < b.icp.rms; });
  // Fits from several starts may reach the best one's optimum: its coarse estimate is the nearest of
  // theirs, as in the screen.
  double runnerUp = std::numeric_limits<double>::infinity();
  const HeightGrid& g = source.raster.grid;
  for (const Fit& f : usable)
    if (cornerDisplacement(f.icp.transform, best->icp.transform, g) > p.distinctDistance)
      runnerUp = std::min(runnerUp, f.icp.rms);
    else if (offCoarse(best->icp.transform, f.coarse, g) < offCoarse(best->icp.transform, best->coarse, g))
      best->coarse = f.coarse;
  if (evidence == Evidence::Landmark)
    return judge(out, best->icp, best->coarse, source, target, p, limits.maxDistinctRms);
  PairRegistration judged = judge(out, best->icp, best->coarse, source, target, p, limits.maxRms);
  // Distinct: better by distinctRatio than a fit found elsewhere (none found proves nothing).
  const bool distinct = std::isfinite(runnerUp) && best->icp.rms <= p.distinctRatio * runnerUp;
  if (judged.registered && (distinct || evidence == Evidence::Consensus || best->icp.rms <= limits.acceptRms))
    return judged;
  if (distinct && best->icp.rms <= limits.maxDistinctRms && evidence != Evidence::Consensus)
    return judge(out, best->icp, best->coarse, source, target, p, limits.maxDistinctRms);
  if (evidence == Evidence::Correlation && std::isfinite(runnerUp) &&
      best->icp.rms <= limits.maxDistinctRms) {
    const std::string ambiguous = fmt::format("ambiguous: {:.2f} mm RMS here, {:.2f} mm at a fit elsewhere",
                                              1e3 * best->icp.rms, 1e3 * runnerUp);
    judged.reason = judged.registered ? ambiguous : judged.reason + "; " + ambiguous;
    judged.registered = false;
  }
  return judged;
}

// `hypotheses`: the consensus motions, for the dense correlation to weigh when their fits are refused.
PairRegistration byFeatures(const Frame& source, const Frame& target, const StitchParams& p,
                            StageTimes& times, std::vector<RigidTransform>& hypotheses) {
  PairRegistration out;
  out.coarse = CoarseMethod::Features;
  Stopwatch t;
  const std::vector<Match> matches = matchFeatures(source.features, target.features, p.match);
  times.match += t.seconds();
  out.matches = matches.size();
  t.restart();
  std::vector<Eigen::Vector3d> s, d;
  for (const Match& m : matches) {
    s.push_back(source.features.point[static_cast<std::size_t>(m.source)]);
    d.push_back(target.features.point[static_cast<std::size_t>(m.target)]);
  }
  // Repetitive texture (a manhole cover's pattern) can give a second consistent set: take the
  // best consensus and the best among the remaining matches, refine both, keep the better fit.
  std::vector<RigidEstimate> consensus{ransacRigid(s, d, p.ransac)};
  if (consensus[0].found) {
    std::vector<char> used(s.size(), 0);
    for (int i : consensus[0].inliers) used[static_cast<std::size_t>(i)] = 1;
    std::vector<Eigen::Vector3d> rs, rd;
    for (std::size_t i = 0; i < s.size(); ++i)
      if (!used[i]) {
        rs.push_back(s[i]);
        rd.push_back(d[i]);
      }
    RigidEstimate second = ransacRigid(rs, rd, p.ransac);
    if (second.found) consensus.push_back(std::move(second));
  }
  times.ransac += t.seconds();
  out.inliers = consensus[0].inliers.size();
  out.coarseRms = consensus[0].rms;
  if (!consensus[0].found) {
    out.reason = std::to_string(consensus[0].inliers.size()) + " consistent of " +
                 std::to_string(matches.size()) + " feature matches (need " +
                 std::to_string(p.ransac.minInliers) + ")";
    return out;
  }
  for (const RigidEstimate& e : consensus) hypotheses.push_back(e.transform);
  return refineBest(out, hypotheses, source, target, p, times, Evidence::Consensus);
}

// `hypotheses`: other coarse motions (the feature consensus), screened with the peaks.
PairRegistration byCorrelation(const Frame& source, const Frame& target, const StitchParams& p,
                               StageTimes& times, std::vector<RigidTransform> hypotheses) {
  PairRegistration out;
  out.coarse = CoarseMethod::Correlation;
  const Stopwatch t;
  const std::vector<CorrelationPeak> peaks = correlateFrames(source.bands, target.bands, p.correlation);
  times.correlation += t.seconds();
  if (peaks.empty()) {
    out.reason =
        "no shift overlaps " + std::to_string(static_cast<int>(100 * p.correlation.minOverlap)) + " %";
    return out;
  }
  out.correlation = peaks[0].score;
  // Only peaks that stand out of chance: over a plain surface every shift fits as well as the right
  // one, and the highest of a million chance peaks is a place like any other.
  const double needed = peaks[0].chance + p.correlation.minSignificance;
  for (const CorrelationPeak& q : peaks)
    if (q.significance >= needed) hypotheses.push_back(q.transform);
  if (hypotheses.empty()) {
    out.reason = fmt::format("no correlation peak stands out of chance: {:.1f} σ at best, where chance "
                             "alone reaches {:.1f} σ (need {:.1f})",
                             peaks[0].significance, peaks[0].chance, needed);
    return out;
  }
  PairRegistration fit = refineBest(out, hypotheses, source, target, p, times, Evidence::Correlation);
  if (!fit.registered) return fit;
  // A blunt peak along one-dimensional texture (tining) may leave ICP in one of the shallow optima a
  // few millimetres apart that the faint texture between the grooves gives: a tined pair of a variety
  // sweep was placed 8 mm off at 0.28 mm RMS, as good 3 mm on. A fit must be at least as good as
  // itself shifted shiftProbe along x and along y: right fits are optima there, if not distinct ones.
  std::vector<Probe> shifts;
  for (int axis = 0; axis < 2; ++axis)
    for (double d : {-p.shiftProbe, p.shiftProbe}) {
      Eigen::Vector3d v = Eigen::Vector3d::Zero();
      v[axis] = d;
      shifts.push_back({RigidTransform(Eigen::Translation3d(v)),
                        fmt::format("{:+.0f} mm along {}", 1e3 * d, axis == 0 ? 'x' : 'y')});
    }
  const Stopwatch probing;
  fit =
      distinctFromProbes(std::move(fit), shifts, 1.0, "the surfaces leave the shift open", source, target, p);
  times.icp += probing.seconds();
  return fit;
}

// Where both frames see a cover's rim, tried first: over the cover's rib lattice, feature matching
// and correlation find fits a period apart that the surfaces cannot tell apart. The rims' centres
// fix the shift, and the turns within ±CorrelationParams::maxYaw about them are the hypotheses;
// with the shift anchored, the best fit of the screen alone is refined, and must stay on the rim. The
// rim fixes the shift, not the turn: a round cover without a pattern fits at any turn about it (5°
// off on a variety sweep, at 0.13 mm RMS), so the fit must be distinct from itself turned by
// rimTurnProbe either way, unrefined.
PairRegistration byRims(const Frame& source, const Frame& target, const StitchParams& p, StageTimes& times) {
  PairRegistration out;
  out.coarse = CoarseMethod::CoverRim;
  const CorrelationParams& c = p.correlation;
  std::vector<RigidTransform> hypotheses;
  const int turns = static_cast<int>(std::floor(c.maxYaw / c.yawStep));
  for (int k = -turns; k <= turns; ++k)
    hypotheses.push_back(
        ontoRim(RigidTransform(Eigen::AngleAxisd(k * c.yawStep, Eigen::Vector3d::UnitZ())), source, target));
  StitchParams anchored = p;
  anchored.refineHypotheses = 1;
  out = refineBest(out, hypotheses, source, target, anchored, times, Evidence::Landmark);
  const double offset = rimMisfit(out.toPrevious, source, target).norm();
  if (out.registered && offset > p.rimTolerance) {
    out.reason = fmt::format("ICP left the cover rim by {:.0f} mm", 1e3 * offset);
    out.registered = false;
  }
  if (!out.registered) return out;
  const Eigen::Vector2d rc = target.rim->centre;
  std::vector<Probe> probes;
  for (double turn : {-p.rimTurnProbe, p.rimTurnProbe})
    probes.push_back(
        {Eigen::Translation3d(rc.x(), rc.y(), 0) * Eigen::AngleAxisd(turn, Eigen::Vector3d::UnitZ()) *
             Eigen::Translation3d(-rc.x(), -rc.y(), 0),
         fmt::format("turned {:.0f}° about it", turn * 180 / std::numbers::pi)});
  return distinctFromProbes(std::move(out), probes, p.distinctRatio, "the rim leaves the turn open", source,
                            target, p);
}

PairRegistration byFpfh(const Frame& source, const Frame& target, const StitchParams& p, StageTimes& times) {
  PairRegistration out;
  out.coarse = CoarseMethod::Fpfh;
  Stopwatch t;
  const RigidEstimate e = registerFpfh(source.fpfh, target.fpfh, p.fpfh);
  times.ransac += t.seconds();
  out.inliers = e.inliers.size();
  out.coarseRms = e.rms;
  if (!e.found) {
    out.reason = "FPFH: " + std::to_string(e.inliers.size()) + " consistent feature matches (need " +
                 std::to_string(p.fpfh.ransac.minInliers) + ")";
    return out;
  }
  return refineBest(out, {e.transform}, source, target, p, times, Evidence::Consensus);
}

// The wavelet method's fit: from both cover rims where the frames see one, else from the matched
// features, else from the dense correlation.
PairRegistration byWavelets(const Frame& source, const Frame& target, const StitchParams& p,
                            StageTimes& times) {
  std::string rims;
  if (sameRim(source, target, p)) {
    PairRegistration r = byRims(source, target, p, times);
    if (r.registered) return r;
    rims = "; cover rims: " + r.reason;
  }
  std::vector<RigidTransform> consensus;
  PairRegistration out = byFeatures(source, target, p, times, consensus);
  if (out.registered) return out;
  out.reason += rims;
  if (!p.denseFallback) return out;
  PairRegistration dense = byCorrelation(source, target, p, times, std::move(consensus));
  if (dense.registered) return dense;
  out.reason = "too little texture or overlap: " + out.reason + "; dense correlation: " + dense.reason;
  return out;
}

// A registered fit refined on the frames' own points (StitchParams::refineOnPoints); the fit itself
// where they give too few samples, or where the refinement leaves it by more than distinctDistance
// at a frame corner: a refinement slides a fraction of a millimetre, not to another fit.
RigidTransform refinedOnPoints(const PairRegistration& fit, const Frame& source, const Frame& target,
                               const StitchParams& p) {
  if (source.points.empty() || target.points.empty()) return fit.toPrevious;
  PointIcpParams refine = p.pointIcp;
  refine.maxDistance = p.pointIcpTrim * fit.noiseFloor;
  refine.plane.maxRoughness = p.pointIcpRoughness * fit.noiseFloor;
  refine.convergence = convergenceAt(fit.noiseFloor, refine.convergence, p);
  const IcpResult points = icpOnPoints(source.points, target.points, fit.toPrevious, refine);
  if (points.samples < 6 ||
      cornerDisplacement(points.transform, fit.toPrevious, source.raster.grid) > p.distinctDistance)
    return fit.toPrevious;
  return points.transform;
}

} // namespace

PairRegistration registerPair(const Frame& source, const Frame& target, const StitchParams& p,
                              StageTimes& times) {
  if (p.method == RegistrationMethod::Icp) {
    const Stopwatch t;
    const Limits limits = limitsOf(source, target, p);
    const IcpResult icp =
        icpPointToPlane(source.pyramid, target.pyramid, RigidTransform::Identity(), icpFor(limits, p));
    times.icp += t.seconds();
    PairRegistration out;
    out.noiseFloor = limits.floor;
    return judge(out, icp, RigidTransform::Identity(), source, target, p, limits.maxRms);
  }
  if (p.method == RegistrationMethod::Fpfh) return byFpfh(source, target, p, times);
  PairRegistration fit = byWavelets(source, target, p, times);
  if (fit.registered && p.refineOnPoints) {
    const Stopwatch t;
    fit.toPrevious = refinedOnPoints(fit, source, target, p);
    times.icp += t.seconds();
  }
  return fit;
}

} // namespace stitch
} // namespace pave
