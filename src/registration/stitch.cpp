// Frames → sections: level, rasterise, describe, register each frame onto its predecessor,
// compose, merge.
#include "pave/stitch.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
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

namespace {

struct Frame {
  Levelling levelling;
  PointCloud cloud; // levelled
  Raster raster;
  HeightGrid bands; // correlationBands of its texture features (these are dropped once described)
  FrameFeatures features;
  FpfhFrame fpfh;              // RegistrationMethod::Fpfh
  std::optional<CoverRim> rim; // StitchParams::coverRims
};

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

double cornerDisplacement(const RigidTransform& a, const RigidTransform& b, const HeightGrid& g) {
  double worst = 0;
  for (double x : {g.x0, g.x0 + g.cols * g.cell})
    for (double y : {g.y0, g.y0 + g.rows * g.cell})
      worst = std::max(worst, (a * Eigen::Vector3d(x, y, 0) - b * Eigen::Vector3d(x, y, 0)).norm());
  return worst;
}

PairRegistration judge(PairRegistration out, const IcpResult& icp, const RigidTransform& coarse,
                       const Frame& source, const StitchParams& p);

struct IcpStart {
  RigidTransform coarse, start; // the coarse estimate ICP is judged against, and where it starts
};

// Every hypothesis; or, when they are more than refineHypotheses, the best distinct fits of a screen
// by ICP at the pyramid's coarsest level, with `fine` left holding the finer levels.
std::vector<IcpStart> icpStarts(const std::vector<RigidTransform>& hypotheses, const Frame& source,
                                const Frame& target, const StitchParams& p, IcpParams& fine) {
  std::vector<IcpStart> starts;
  if (static_cast<int>(hypotheses.size()) <= p.refineHypotheses || p.icp.pyramid.size() < 2) {
    for (const RigidTransform& h : hypotheses) starts.push_back({h, h});
    return starts;
  }
  IcpParams screen = p.icp;
  screen.pyramid = {p.icp.pyramid.front()};
  screen.iterations = std::min(p.icp.iterations, p.screenIterations);
  fine.pyramid.erase(fine.pyramid.begin());
  std::vector<std::pair<IcpResult, RigidTransform>> screened;
  for (const RigidTransform& h : hypotheses)
    screened.emplace_back(icpPointToPlane(source.raster.grid, target.raster.grid, h, screen), h);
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
    if (found == starts.end() && static_cast<int>(starts.size()) < p.refineHypotheses)
      starts.push_back({h, icp.transform});
    else if (found != starts.end() &&
             cornerDisplacement(h, found->start, g) < cornerDisplacement(found->coarse, found->start, g))
      found->coarse = h;
  }
  if (starts.empty()) starts.push_back({screened.front().second, screened.front().first.transform});
  return starts;
}

// ICP from each coarse hypothesis (or from the best of a screen, StitchParams::refineHypotheses);
// the best usable fit is judged, against the best fit that ends elsewhere when there is one
// (StitchParams::distinctRatio). alwaysDistinct: a fit above acceptIcpRms must be distinct too,
// where the hypotheses are many (dense correlation's peaks) and so are the chances of a smooth
// surface laid flat on another at a wrong place (0.28 mm over a 14 % overlap).
PairRegistration refineBest(PairRegistration out, const std::vector<RigidTransform>& hypotheses,
                            const Frame& source, const Frame& target, const StitchParams& p,
                            StageTimes& times, bool alwaysDistinct = false) {
  const Stopwatch t;
  struct Fit {
    IcpResult icp;
    RigidTransform coarse;
  };
  IcpParams fine = p.icp;
  const std::vector<IcpStart> starts = icpStarts(hypotheses, source, target, p, fine);
  std::vector<Fit> usable;
  std::optional<Fit> first; // judged when no fit is usable, for its reason
  for (const auto& [h, start] : starts) {
    const IcpResult icp = icpPointToPlane(source.raster.grid, target.raster.grid, start, fine);
    if (!first) first = Fit{icp, h};
    if (icp.overlap < p.minOverlap) continue;
    usable.push_back({icp, h});
    if (icp.rms <= p.acceptIcpRms && judge(out, icp, h, source, p).registered) break;
  }
  times.icp += t.seconds();
  if (usable.empty()) return first ? judge(out, first->icp, first->coarse, source, p) : out;
  const auto best = std::min_element(usable.begin(), usable.end(),
                                     [](const Fit& a, const Fit& b) { return a.icp.rms < b.icp.rms; });
  // Fits from several starts may reach the best one's optimum: its coarse estimate is the nearest of
  // theirs, as in the screen.
  double runnerUp = std::numeric_limits<double>::infinity();
  const HeightGrid& g = source.raster.grid;
  for (const Fit& f : usable)
    if (cornerDisplacement(f.icp.transform, best->icp.transform, g) > p.distinctDistance)
      runnerUp = std::min(runnerUp, f.icp.rms);
    else if (cornerDisplacement(f.coarse, best->icp.transform, g) <
             cornerDisplacement(best->coarse, best->icp.transform, g))
      best->coarse = f.coarse;
  PairRegistration judged = judge(out, best->icp, best->coarse, source, p);
  const bool distinct = best->icp.rms <= p.distinctRatio * runnerUp;
  if (judged.registered && (distinct || !alwaysDistinct || best->icp.rms <= p.acceptIcpRms)) return judged;
  if (distinct && best->icp.rms <= p.maxDistinctIcpRms) {
    StitchParams relaxed = p;
    relaxed.maxIcpRms = p.maxDistinctIcpRms;
    return judge(out, best->icp, best->coarse, source, relaxed);
  }
  if (std::isfinite(runnerUp) && best->icp.rms <= p.maxDistinctIcpRms) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "%sambiguous: %.2f mm RMS here, %.2f mm at a fit elsewhere",
                  judged.registered ? "" : "; ", 1e3 * best->icp.rms, 1e3 * runnerUp);
    judged.reason = judged.registered ? buf : judged.reason + buf;
    judged.registered = false;
  }
  return judged;
}

PairRegistration byFeatures(const Frame& source, const Frame& target, const StitchParams& p,
                            StageTimes& times) {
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
  std::vector<RigidTransform> hypotheses;
  for (const RigidEstimate& e : consensus) hypotheses.push_back(e.transform);
  return refineBest(out, hypotheses, source, target, p, times);
}

PairRegistration byCorrelation(const Frame& source, const Frame& target, const StitchParams& p,
                               StageTimes& times) {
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
  std::vector<RigidTransform> hypotheses;
  for (const CorrelationPeak& q : peaks) hypotheses.push_back(q.transform);
  return refineBest(out, hypotheses, source, target, p, times, true);
}

// Where both frames see a cover's rim, tried first: over the cover's rib lattice, feature matching
// and correlation find fits a period apart that the surfaces cannot tell apart. The rims' centres
// fix the shift, and the turns within ±CorrelationParams::maxYaw about them are the hypotheses;
// with the shift anchored, the best fit of the screen alone is refined, and must stay on the rim.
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
  out = refineBest(out, hypotheses, source, target, anchored, times);
  const double offset = rimMisfit(out.toPrevious, source, target).norm();
  if (out.registered && offset > p.rimTolerance) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "ICP left the cover rim by %.0f mm", 1e3 * offset);
    out.reason = buf;
    out.registered = false;
  }
  return out;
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
  return refineBest(out, {e.transform}, source, target, p, times);
}

PairRegistration registerPair(const Frame& source, const Frame& target, const StitchParams& p,
                              StageTimes& times) {
  if (p.method == RegistrationMethod::Icp) {
    const Stopwatch t;
    const IcpResult icp =
        icpPointToPlane(source.raster.grid, target.raster.grid, RigidTransform::Identity(), p.icp);
    times.icp += t.seconds();
    return judge(PairRegistration{}, icp, RigidTransform::Identity(), source, p);
  }
  if (p.method == RegistrationMethod::Fpfh) return byFpfh(source, target, p, times);
  std::string rims;
  if (sameRim(source, target, p)) {
    PairRegistration r = byRims(source, target, p, times);
    if (r.registered) return r;
    rims = "; cover rims: " + r.reason;
  }
  PairRegistration out = byFeatures(source, target, p, times);
  if (out.registered) return out;
  out.reason += rims;
  if (!p.denseFallback) return out;
  PairRegistration dense = byCorrelation(source, target, p, times);
  if (dense.registered) return dense;
  out.reason = "too little texture or overlap: " + out.reason + "; dense correlation: " + dense.reason;
  return out;
}

// Accepts or refuses a refined motion, with the reason.
PairRegistration judge(PairRegistration out, const IcpResult& icp, const RigidTransform& coarse,
                       const Frame& source, const StitchParams& p) {
  out.icpRms = icp.rms;
  out.overlap = icp.overlap;
  out.toPrevious = icp.transform;
  char buf[160];
  if (icp.overlap < p.minOverlap) {
    std::snprintf(buf, sizeof buf, "overlap %.0f %% is below %.0f %%", 100 * icp.overlap, 100 * p.minOverlap);
    out.reason = buf;
  } else if (!(icp.rms <= p.maxIcpRms)) {
    std::snprintf(buf, sizeof buf, "surfaces disagree after ICP: %.2f mm RMS (limit %.2f mm)", 1e3 * icp.rms,
                  1e3 * p.maxIcpRms);
    out.reason = buf;
  } else if (p.method != RegistrationMethod::Icp &&
             cornerDisplacement(icp.transform, coarse, source.raster.grid) > p.maxCoarseToFine) {
    std::snprintf(buf, sizeof buf, "ICP left the coarse estimate by more than %.0f mm",
                  1e3 * p.maxCoarseToFine);
    out.reason = buf;
  } else {
    out.registered = true;
  }
  return out;
}

// One section from frames [first, last] with their motions into the section frame.
Section mergeSection(const std::vector<Frame>& frames, const std::vector<RigidTransform>& toSection,
                     int first, int last, double cell) {
  Section s;
  Bounds box;
  std::vector<Eigen::Vector2d> centre;
  for (int i = first; i <= last; ++i) {
    s.frames.push_back(i);
    const HeightGrid& g = frames[static_cast<std::size_t>(i)].raster.grid;
    for (double x : {g.x0, g.x0 + g.cols * g.cell})
      for (double y : {g.y0, g.y0 + g.rows * g.cell}) {
        const Eigen::Vector3d q = toSection[static_cast<std::size_t>(i)] * Eigen::Vector3d(x, y, 0);
        box.min = box.min.cwiseMin(q);
        box.max = box.max.cwiseMax(q);
      }
    centre.push_back((toSection[static_cast<std::size_t>(i)] *
                      Eigen::Vector3d(g.x0 + 0.5 * g.cols * g.cell, g.y0 + 0.5 * g.rows * g.cell, 0))
                         .head<2>());
  }
  const int cols = static_cast<int>(std::ceil((box.max.x() - box.min.x()) / cell));
  const int rows = static_cast<int>(std::ceil((box.max.y() - box.min.y()) / cell));
  s.grid = HeightGrid(box.min.x(), box.min.y(), cell, rows, cols);
  // Each cell from one frame only: of the frames that cover it, the one whose centre is nearest
  // (overlaps are merged, not double-counted, and seams fall midway between frame centres). A frame
  // visits only the cells of its own footprint's bounding box.
  std::vector<std::int8_t> owner(s.grid.z.size(), -1);
  std::vector<float> ownerDist(s.grid.z.size(), std::numeric_limits<float>::infinity());
  for (int k = 0; k <= last - first; ++k) {
    const HeightGrid& g = frames[static_cast<std::size_t>(first + k)].raster.grid;
    const RigidTransform& A = toSection[static_cast<std::size_t>(first + k)];
    const RigidTransform B = A.inverse();
    Eigen::AlignedBox2d foot;
    for (double x : {g.x0, g.x0 + g.cols * g.cell})
      for (double y : {g.y0, g.y0 + g.rows * g.cell}) foot.extend((A * Eigen::Vector3d(x, y, 0)).head<2>());
    const int c0 = std::max(0, static_cast<int>((foot.min().x() - s.grid.x0) / cell) - 1),
              c1 = std::min(cols, static_cast<int>((foot.max().x() - s.grid.x0) / cell) + 2),
              r0 = std::max(0, static_cast<int>((foot.min().y() - s.grid.y0) / cell) - 1),
              r1 = std::min(rows, static_cast<int>((foot.max().y() - s.grid.y0) / cell) + 2);
    const Eigen::Vector2d mid = centre[static_cast<std::size_t>(k)];
    tbb::parallel_for(r0, r1, [&](int r) {
      double h = 0; // warm start from the row's previous cell
      for (int c = c0; c < c1; ++c) {
        const Eigen::Vector2d xy = s.grid.cellCentre(r, c);
        const std::size_t i = static_cast<std::size_t>(r) * cols + c;
        const float d = static_cast<float>((xy - mid).squaredNorm());
        if (d >= ownerDist[i]) continue;
        // The frame height whose section point lies over (x, y), by fixed-point steps: frames
        // differ by ~1° of tilt, so a height error e moves the footprint by e·sin 1° and each step
        // shrinks the error ~50-fold on slopes up to 0.3; two steps from a neighbour's height reach µm.
        double z = 0;
        bool ok = true;
        for (int it = 0; it < 2 && ok; ++it) {
          const Eigen::Vector3d local = B * Eigen::Vector3d(xy.x(), xy.y(), h);
          ok = g.bilinear(local.x(), local.y(), z);
          if (ok) h = (A * Eigen::Vector3d(local.x(), local.y(), z)).z();
        }
        if (!ok) {
          h = 0;
          continue;
        }
        ownerDist[i] = d;
        owner[i] = static_cast<std::int8_t>(k);
        s.grid.z[i] = static_cast<float>(h);
      }
    });
  }
  // The points of each cell's owner, in frame order and each frame's point order.
  std::vector<std::size_t> offset(static_cast<std::size_t>(last - first + 2), 0);
  std::vector<std::vector<char>> keep(static_cast<std::size_t>(last - first + 1));
  for (int k = 0; k <= last - first; ++k) {
    const Frame& f = frames[static_cast<std::size_t>(first + k)];
    const RigidTransform& A = toSection[static_cast<std::size_t>(first + k)];
    std::vector<char>& kept = keep[static_cast<std::size_t>(k)];
    kept.assign(f.cloud.size(), 0);
    tbb::parallel_for(std::size_t{0}, f.cloud.size(), [&](std::size_t i) {
      if (f.raster.pointCell[i] < 0) return; // an outlier spike
      const Eigen::Vector3d q = A * f.cloud.world(i);
      const auto rc = s.grid.cellOf(q.x(), q.y());
      kept[i] = rc && owner[static_cast<std::size_t>(rc->first) * cols + rc->second] == k;
    });
    offset[static_cast<std::size_t>(k) + 1] =
        offset[static_cast<std::size_t>(k)] +
        static_cast<std::size_t>(std::count(kept.begin(), kept.end(), 1));
  }
  s.cloud.resize(offset.back());
  s.frameOfPoint.values.resize(offset.back());
  s.pointOfFrame.values.resize(offset.back());
  for (int k = 0; k <= last - first; ++k) {
    const Frame& f = frames[static_cast<std::size_t>(first + k)];
    const RigidTransform A =
        Eigen::Translation3d(-s.cloud.origin) * toSection[static_cast<std::size_t>(first + k)];
    const std::vector<char>& kept = keep[static_cast<std::size_t>(k)];
    std::size_t j = offset[static_cast<std::size_t>(k)];
    for (std::size_t i = 0; i < f.cloud.size(); ++i) {
      if (!kept[i]) continue;
      const Eigen::Vector3d q = A * f.cloud.world(i);
      s.cloud.x[j] = q.x();
      s.cloud.y[j] = q.y();
      s.cloud.z[j] = q.z();
      s.frameOfPoint.values[j] = first + k;
      s.pointOfFrame.values[j++] = static_cast<double>(inputIndex(f.cloud, i)); // in the file read
    }
  }
  s.cloud.coordinateType = ScalarType::Float32;
  s.cloud.attributes.push_back(s.frameOfPoint);
  s.cloud.attributes.push_back(s.pointOfFrame);
  return s;
}

} // namespace

Stitched stitchFrames(const std::vector<PointCloud>& input, const StitchParams& p) {
  if (input.empty()) throw Error("stitch", {}, {}, "no frames");
  if (input.size() > 127) throw Error("stitch", {}, {}, "at most 127 frames a sweep");
  Stitched out;
  const std::size_t n = input.size();
  std::vector<Frame> frames(n);
  Stopwatch t;
  tbb::parallel_for(std::size_t{0}, n, [&](std::size_t i) {
    frames[i].levelling = levelPlane(input[i], p.level);
    frames[i].cloud = levelled(input[i], frames[i].levelling);
  });
  out.times.level = t.seconds();
  t.restart();
  tbb::parallel_for(std::size_t{0}, n,
                    [&](std::size_t i) { frames[i].raster = rasterize(frames[i].cloud, p.raster); });
  out.times.raster = t.seconds();
  t.restart();
  std::string note; // the wavelet's, about the levels a grid allows
  tbb::parallel_for(std::size_t{0}, n, [&](std::size_t i) {
    if (p.method == RegistrationMethod::Fpfh) frames[i].fpfh = describeFpfh(frames[i].cloud, p.fpfh);
    if (p.method != RegistrationMethod::Wavelet) return;
    HeightGrid filled = frames[i].raster.grid;
    for (float& z : filled.z)
      if (std::isnan(z)) z = 0; // residual holes: level ground, after levelling
    const TextureFeatures texture = textureFeatures(filled, p.texture);
    if (i == 0) note = texture.note;
    frames[i].features = describeFrame(frames[i].raster.grid, texture, p.match);
    if (p.denseFallback) frames[i].bands = correlationBands(frames[i].raster.grid, texture, p.correlation);
    if (p.coverRims) frames[i].rim = findCoverRim(frames[i].raster.grid, p.rim);
  });
  out.times.features = t.seconds();
  if (!note.empty()) out.notes.push_back("wavelet: " + note);

  out.pairs.resize(n);
  for (std::size_t i = 1; i < n; ++i) out.pairs[i] = registerPair(frames[i], frames[i - 1], p, out.times);

  t.restart();
  std::vector<RigidTransform> toSection(n, RigidTransform::Identity());
  out.sectionOf.assign(n, 0);
  int first = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (i > 0 && out.pairs[i].registered) {
      toSection[i] = toSection[i - 1] * out.pairs[i].toPrevious;
      out.sectionOf[i] = out.sectionOf[i - 1];
    } else if (i > 0) {
      out.sections.push_back(mergeSection(frames, toSection, first, static_cast<int>(i) - 1, p.raster.cell));
      first = static_cast<int>(i);
      out.sectionOf[i] = out.sectionOf[i - 1] + 1;
    }
  }
  out.sections.push_back(mergeSection(frames, toSection, first, static_cast<int>(n) - 1, p.raster.cell));
  for (std::size_t i = 0; i < n; ++i) {
    out.poses.push_back(toSection[i] * frames[i].levelling.transform);
    out.levelling.push_back(frames[i].levelling);
  }
  out.times.merge = t.seconds();
  return out;
}

} // namespace pave
