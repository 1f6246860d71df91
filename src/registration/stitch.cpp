// Frames → sections: level, rasterise, describe, register each frame onto its predecessor
// (pair.cpp), compose, merge.
#include "registration/pair.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace pave {

using stitch::Frame;

namespace {

// The frames [first, last] of one section, with their motions into the section frame.
struct SectionFrames {
  const std::vector<Frame>& frames;
  const std::vector<RigidTransform>& toSection;
  int first, last;

  int count() const { return last - first + 1; }
  const Frame& frame(int k) const { return frames[static_cast<std::size_t>(first + k)]; }
  const RigidTransform& motion(int k) const { return toSection[static_cast<std::size_t>(first + k)]; }
};

// A frame's grid in the section frame: the bounding box of its corners, and its centre.
struct Footprint {
  Eigen::AlignedBox2d box;
  Eigen::Vector2d centre;
};

Footprint frameFootprint(const HeightGrid& g, const RigidTransform& toSection) {
  Footprint f;
  for (double x : {g.x0, g.x0 + g.cols * g.cell})
    for (double y : {g.y0, g.y0 + g.rows * g.cell})
      f.box.extend((toSection * Eigen::Vector3d(x, y, 0)).head<2>());
  f.centre =
      (toSection * Eigen::Vector3d(g.x0 + 0.5 * g.cols * g.cell, g.y0 + 0.5 * g.rows * g.cell, 0)).head<2>();
  return f;
}

// Which frame each section cell is taken from (its index in the section, −1: none), and the
// squared distance of the cell from that frame's centre.
struct CellOwners {
  std::vector<std::int8_t> frame;
  std::vector<float> distance2;
};

// Frame k takes the cells it is nearest the centre of, with its height there. It visits only the
// cells of its footprint's bounding box.
void claimCells(Section& s, CellOwners& owners, const SectionFrames& in, int k, const Footprint& foot) {
  const HeightGrid& g = in.frame(k).raster.grid;
  const RigidTransform& A = in.motion(k);
  const RigidTransform B = A.inverse();
  const int rows = s.grid.rows, cols = s.grid.cols;
  const double cell = s.grid.cell;
  const int c0 = std::max(0, static_cast<int>((foot.box.min().x() - s.grid.x0) / cell) - 1),
            c1 = std::min(cols, static_cast<int>((foot.box.max().x() - s.grid.x0) / cell) + 2),
            r0 = std::max(0, static_cast<int>((foot.box.min().y() - s.grid.y0) / cell) - 1),
            r1 = std::min(rows, static_cast<int>((foot.box.max().y() - s.grid.y0) / cell) + 2);
  const Eigen::Vector2d mid = foot.centre;
  tbb::parallel_for(r0, r1, [&](int r) {
    double h = 0; // warm start from the row's previous cell
    for (int c = c0; c < c1; ++c) {
      const Eigen::Vector2d xy = s.grid.cellCentre(r, c);
      const std::size_t i = static_cast<std::size_t>(r) * cols + c;
      const float d = static_cast<float>((xy - mid).squaredNorm());
      if (d >= owners.distance2[i]) continue;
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
      owners.distance2[i] = d;
      owners.frame[i] = static_cast<std::int8_t>(k);
      s.grid.z[i] = static_cast<float>(h);
    }
  });
}

// Each frame's points that fall in a cell it owns, and where they start in the section's cloud
// (frame order).
struct OwnedPoints {
  std::vector<std::vector<char>> kept; // per frame, per point
  std::vector<std::size_t> offset;     // per frame, and the total last
};

OwnedPoints ownedPoints(const Section& s, const CellOwners& owners, const SectionFrames& in) {
  OwnedPoints out;
  out.offset.assign(static_cast<std::size_t>(in.count() + 1), 0);
  out.kept.resize(static_cast<std::size_t>(in.count()));
  for (int k = 0; k < in.count(); ++k) {
    const Frame& f = in.frame(k);
    const RigidTransform& A = in.motion(k);
    std::vector<char>& kept = out.kept[static_cast<std::size_t>(k)];
    kept.assign(f.cloud.size(), 0);
    tbb::parallel_for(std::size_t{0}, f.cloud.size(), [&](std::size_t i) {
      if (f.raster.pointCell[i] < 0) return; // an outlier spike
      const Eigen::Vector3d q = A * f.cloud.world(i);
      const auto rc = s.grid.cellOf(q.x(), q.y());
      kept[i] = rc && owners.frame[static_cast<std::size_t>(rc->first) * s.grid.cols + rc->second] == k;
    });
    out.offset[static_cast<std::size_t>(k) + 1] =
        out.offset[static_cast<std::size_t>(k)] +
        static_cast<std::size_t>(std::count(kept.begin(), kept.end(), 1));
  }
  return out;
}

// The section's cloud: the owned points in frame order and each frame's point order, with the frame
// and the index in the file read of each.
void gatherPoints(Section& s, const OwnedPoints& owned, const SectionFrames& in) {
  s.cloud.resize(owned.offset.back());
  s.frameOfPoint.values.resize(owned.offset.back());
  s.pointOfFrame.values.resize(owned.offset.back());
  for (int k = 0; k < in.count(); ++k) {
    const Frame& f = in.frame(k);
    const RigidTransform A = Eigen::Translation3d(-s.cloud.origin) * in.motion(k);
    const std::vector<char>& kept = owned.kept[static_cast<std::size_t>(k)];
    std::size_t j = owned.offset[static_cast<std::size_t>(k)];
    for (std::size_t i = 0; i < f.cloud.size(); ++i) {
      if (!kept[i]) continue;
      const Eigen::Vector3d q = A * f.cloud.world(i);
      s.cloud.x[j] = q.x();
      s.cloud.y[j] = q.y();
      s.cloud.z[j] = q.z();
      s.frameOfPoint.values[j] = in.first + k;
      s.pointOfFrame.values[j++] = static_cast<double>(inputIndex(f.cloud, i)); // in the file read
    }
  }
  s.cloud.coordinateType = ScalarType::Float32;
  s.cloud.attributes.push_back(s.frameOfPoint);
  s.cloud.attributes.push_back(s.pointOfFrame);
}

// One section from frames [first, last] with their motions into the section frame.
Section mergeSection(const std::vector<Frame>& frames, const std::vector<RigidTransform>& toSection,
                     int first, int last, double cell) {
  const SectionFrames in{frames, toSection, first, last};
  Section s;
  Eigen::AlignedBox2d box;
  std::vector<Footprint> feet;
  for (int k = 0; k < in.count(); ++k) {
    s.frames.push_back(first + k);
    feet.push_back(frameFootprint(in.frame(k).raster.grid, in.motion(k)));
    box.extend(feet.back().box);
  }
  const int cols = static_cast<int>(std::ceil((box.max().x() - box.min().x()) / cell));
  const int rows = static_cast<int>(std::ceil((box.max().y() - box.min().y()) / cell));
  s.grid = HeightGrid(box.min().x(), box.min().y(), cell, rows, cols);
  // Each cell from one frame only: of the frames that cover it, the one whose centre is nearest
  // (overlaps are merged, not double-counted, and seams fall midway between frame centres).
  CellOwners owners{std::vector<std::int8_t>(s.grid.z.size(), -1),
                    std::vector<float>(s.grid.z.size(), std::numeric_limits<float>::infinity())};
  for (int k = 0; k < in.count(); ++k) claimCells(s, owners, in, k, feet[static_cast<std::size_t>(k)]);
  gatherPoints(s, ownedPoints(s, owners, in), in);
  return s;
}

// The preparation of a frame for its registration, in three steps that stitchFrames runs as stages
// over all frames and SweepStitcher one after the other as each frame arrives.
void levelFrame(Frame& f, const PointCloud& input, const StitchParams& p) {
  f.levelling = levelPlane(input, p.level);
  f.cloud = levelled(input, f.levelling);
}

void rasterizeFrame(Frame& f, const StitchParams& p) {
  f.raster = rasterize(f.cloud, p.raster);
  f.noiseFloor = noiseFloor(f.raster.grid, p.icp.maxSlope);
}

// Returns the wavelet's note about the levels the grid allows.
std::string describeForRegistration(Frame& f, const StitchParams& p) {
  if (p.method == RegistrationMethod::Fpfh) f.fpfh = describeFpfh(f.cloud, p.fpfh);
  if (p.method != RegistrationMethod::Wavelet) return {};
  HeightGrid filled = f.raster.grid;
  for (float& z : filled.z)
    if (std::isnan(z)) z = 0; // residual holes: level ground, after levelling
  const TextureFeatures texture = textureFeatures(filled, p.texture);
  f.features = describeFrame(f.raster.grid, texture, p.match);
  if (p.denseFallback) f.bands = correlationBands(f.raster.grid, texture, p.correlation);
  if (p.coverRims) f.rim = findCoverRim(f.raster.grid, p.rim);
  return texture.note;
}

// Composes the registered pairs into sections (a new one where a pair is not registered) and merges
// them.
void assemble(Stitched& out, const std::vector<Frame>& frames, const StitchParams& p) {
  const Stopwatch t;
  const std::size_t n = frames.size();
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
  out.times.merge += t.seconds();
}

constexpr std::size_t kMaxFrames = 127; // a section's cell owners are 8-bit

} // namespace

Stitched stitchFrames(const std::vector<PointCloud>& input, const StitchParams& p) {
  if (input.empty()) throw Error("stitch", {}, {}, "no frames");
  if (input.size() > kMaxFrames) throw Error("stitch", {}, {}, "at most 127 frames a sweep");
  Stitched out;
  const std::size_t n = input.size();
  std::vector<Frame> frames(n);
  Stopwatch t;
  tbb::parallel_for(std::size_t{0}, n, [&](std::size_t i) { levelFrame(frames[i], input[i], p); });
  out.times.level = t.seconds();
  t.restart();
  tbb::parallel_for(std::size_t{0}, n, [&](std::size_t i) { rasterizeFrame(frames[i], p); });
  out.times.raster = t.seconds();
  t.restart();
  std::string note;
  tbb::parallel_for(std::size_t{0}, n, [&](std::size_t i) {
    std::string ni = describeForRegistration(frames[i], p);
    if (i == 0) note = std::move(ni);
  });
  out.times.features = t.seconds();
  if (!note.empty()) out.notes.push_back("wavelet: " + note);
  out.pairs.resize(n);
  for (std::size_t i = 1; i < n; ++i)
    out.pairs[i] = stitch::registerPair(frames[i], frames[i - 1], p, out.times);
  assemble(out, frames, p);
  return out;
}

struct SweepStitcher::State {
  StitchParams params;
  std::vector<Frame> frames;
  Stitched out; // pairs, notes and times so far
};

SweepStitcher::SweepStitcher(StitchParams params) : state_(std::make_unique<State>()) {
  state_->params = std::move(params);
}
SweepStitcher::~SweepStitcher() = default;
SweepStitcher::SweepStitcher(SweepStitcher&&) noexcept = default;
SweepStitcher& SweepStitcher::operator=(SweepStitcher&&) noexcept = default;

const PairRegistration& SweepStitcher::add(const PointCloud& input) {
  State& s = *state_;
  if (s.frames.size() >= kMaxFrames) throw Error("stitch", {}, {}, "at most 127 frames a sweep");
  const StitchParams& p = s.params;
  Frame& f = s.frames.emplace_back();
  Stopwatch t;
  levelFrame(f, input, p);
  s.out.times.level += t.seconds();
  t.restart();
  rasterizeFrame(f, p);
  s.out.times.raster += t.seconds();
  t.restart();
  const std::string note = describeForRegistration(f, p);
  s.out.times.features += t.seconds();
  if (s.frames.size() == 1 && !note.empty()) s.out.notes.push_back("wavelet: " + note);
  s.out.pairs.emplace_back();
  const std::size_t i = s.frames.size() - 1;
  if (i > 0) s.out.pairs[i] = stitch::registerPair(s.frames[i], s.frames[i - 1], p, s.out.times);
  return s.out.pairs[i];
}

Stitched SweepStitcher::finish() {
  State& s = *state_;
  if (s.frames.empty()) throw Error("stitch", {}, {}, "no frames");
  Stitched out = std::move(s.out);
  assemble(out, s.frames, s.params);
  s.frames.clear();
  s.out = {};
  return out;
}

} // namespace pave
