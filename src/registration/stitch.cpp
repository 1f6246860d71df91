// Frames → sections: level, rasterise, describe, register each frame onto its predecessor
// (pair.cpp), compose, merge.
#include "registration/pair.hpp"

#include <tbb/parallel_for.h>
#include <tbb/task_group.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>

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

// Which frame each section cell is taken from (its index in the section, −1: none).
using CellOwners = std::vector<std::int8_t>;

// A frame's footprint in section cells: [c0, c1) × [r0, r1).
struct CellBox {
  int c0, c1, r0, r1;
};

CellBox cellBox(const HeightGrid& section, const Footprint& foot) {
  const double cell = section.cell;
  return {std::max(0, static_cast<int>((foot.box.min().x() - section.x0) / cell) - 1),
          std::min(section.cols, static_cast<int>((foot.box.max().x() - section.x0) / cell) + 2),
          std::max(0, static_cast<int>((foot.box.min().y() - section.y0) / cell) - 1),
          std::min(section.rows, static_cast<int>((foot.box.max().y() - section.y0) / cell) + 2)};
}

// Frame k's surface under the section cells: its grid, and its motion into the section, in the
// pieces the fixed point below needs.
struct FrameSurface {
  const HeightGrid* grid;
  Eigen::Matrix3d back; // section → frame, its rotation
  Eigen::Vector3d backShift;
  Eigen::Vector3d up; // the section z of a frame point is up · p + upShift
  double upShift;
  FrameSurface(const HeightGrid& g, const RigidTransform& A)
      : grid(&g), back(A.linear().transpose()), backShift(-(A.linear().transpose() * A.translation())),
        up(A.linear().row(2).transpose()), upShift(A.translation().z()) {}

  // The section height of the surface over section point (x, y), from a guess h, by fixed-point
  // steps: frames differ by ~1° of tilt, so a height error e moves the footprint by e·sin 1° and
  // each step shrinks the error ~50-fold on slopes up to 0.3. Two steps from a guess 10 mm off
  // reach 4 µm; one from the height of the frame's own surface a cell away (at most 0.3 mm off)
  // reaches 6 µm, and 0.2 µm where the slope is under 0.01.
  bool height(const Eigen::Vector2d& xy, double& h, int steps) const {
    const Eigen::Vector3d flat = back.leftCols<2>() * xy + backShift;
    for (int it = 0; it < steps; ++it) {
      const Eigen::Vector3d local = flat + h * back.col(2);
      double z = 0;
      if (!grid->bilinear(local.x(), local.y(), z)) return false;
      h = up.x() * local.x() + up.y() * local.y() + up.z() * z + upShift;
    }
    return true;
  }
};

// Each cell from one frame only: of the frames with data over it, the one whose centre is nearest
// (the earlier on a tie), with its height there. Each cell is visited once, its nearest frames
// tried first.
void claimCells(Section& s, CellOwners& owners, const SectionFrames& in, const std::vector<Footprint>& feet) {
  const int n = in.count(), cols = s.grid.cols;
  std::vector<CellBox> boxes;
  std::vector<FrameSurface> surfaces;
  for (int k = 0; k < n; ++k) {
    boxes.push_back(cellBox(s.grid, feet[static_cast<std::size_t>(k)]));
    surfaces.emplace_back(in.frame(k).raster.grid, in.motion(k));
  }
  tbb::parallel_for(0, s.grid.rows, [&](int r) {
    std::vector<int> rowFrames; // the frames whose box holds row r, by their first column
    for (int k = 0; k < n; ++k)
      if (r >= boxes[static_cast<std::size_t>(k)].r0 && r < boxes[static_cast<std::size_t>(k)].r1)
        rowFrames.push_back(k);
    std::stable_sort(rowFrames.begin(), rowFrames.end(), [&](int a, int b) {
      return boxes[static_cast<std::size_t>(a)].c0 < boxes[static_cast<std::size_t>(b)].c0;
    });
    // The frames whose box holds column c, as c sweeps along the row: a long sweep's row crosses
    // every frame's box, and only two or three hold a cell.
    std::vector<int> open;
    std::size_t opened = 0;
    std::vector<std::pair<float, int>> near; // (squared distance to the centre, frame)
    double h = 0;                            // warm start from the row's previous cell
    int of = -1;                             // the frame whose surface h is on (−1: none)
    for (int c = 0; c < cols; ++c) {
      for (; opened < rowFrames.size() && boxes[static_cast<std::size_t>(rowFrames[opened])].c0 <= c;
           ++opened)
        open.push_back(rowFrames[opened]);
      std::erase_if(open, [&](int k) { return boxes[static_cast<std::size_t>(k)].c1 <= c; });
      const Eigen::Vector2d xy = s.grid.cellCentre(r, c);
      near.clear();
      for (int k : open)
        near.emplace_back(static_cast<float>((xy - feet[static_cast<std::size_t>(k)].centre).squaredNorm()),
                          k);
      std::sort(near.begin(), near.end());
      bool found = false;
      for (const auto& [d, k] : near) {
        double z = h;
        if (!surfaces[static_cast<std::size_t>(k)].height(xy, z, k == of ? 1 : 2)) continue;
        const std::size_t i = static_cast<std::size_t>(r) * cols + c;
        owners[i] = static_cast<std::int8_t>(k);
        s.grid.z[i] = static_cast<float>(z);
        h = z;
        of = k;
        found = true;
        break;
      }
      if (!found) h = 0, of = -1;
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
      kept[i] = rc && owners[static_cast<std::size_t>(rc->first) * s.grid.cols + rc->second] == k;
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
  tbb::parallel_for(0, in.count(), [&](int k) { // each frame's points to their own range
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
  });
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
  CellOwners owners(s.grid.z.size(), -1);
  claimCells(s, owners, in, feet);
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
  f.pyramid = GridPyramid(f.raster.grid, p.icp.pyramid);
  if (p.method == RegistrationMethod::Wavelet && p.refineOnPoints) f.points = CellPoints(f.cloud, f.raster);
}

// Drops what only the frame's registrations read (its pyramid, descriptors, band images, rim and
// points): the merge reads its levelled cloud and raster.
void keepForMerge(Frame& f) {
  f.pyramid = {};
  f.bands = {};
  f.features = {};
  f.fpfh = {};
  f.rim.reset();
  f.points = {};
}

// Returns the wavelet's note about the levels the grid allows.
std::string describeForRegistration(Frame& f, const StitchParams& p) {
  if (p.method == RegistrationMethod::Fpfh) f.fpfh = describeFpfh(f.cloud, p.fpfh);
  if (p.method != RegistrationMethod::Wavelet) return {};
  HeightGrid filled = f.raster.grid;
  for (float& z : filled.z)
    if (std::isnan(z)) z = 0; // residual holes: level ground, after levelling
  // Only the levels the registration reads: a neighbourhood descriptor and the band images use the
  // finest few, and each level costs a full-size reconstruction along each axis (a level's values
  // do not depend on how many are decomposed past it).
  TextureParams decomposed = p.texture;
  if (p.match.descriptor == Descriptor::Neighbourhood)
    decomposed.levels = std::min(decomposed.levels, std::max(p.match.detailLevels, p.correlation.lastLevel));
  const TextureFeatures texture = textureFeatures(filled, decomposed);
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

// Adds each frame's preparation stages and each pair's registration stages to `to`.
void addStages(StageTimes& to, const std::vector<StageTimes>& frames, const std::vector<StageTimes>& pairs) {
  for (const StageTimes& t : frames) {
    to.level += t.level;
    to.raster += t.raster;
    to.features += t.features;
  }
  for (const StageTimes& t : pairs) {
    to.match += t.match;
    to.ransac += t.ransac;
    to.correlation += t.correlation;
    to.icp += t.icp;
  }
}

constexpr std::size_t kMaxFrames = 127; // a section's cell owners are 8-bit

} // namespace

struct SweepStitcher::State {
  StitchParams params;
  // Sized or reserved to kMaxFrames, never moved: the tasks in flight hold references to their
  // elements.
  std::vector<PointCloud> copies;       // the frames the stitch owns, each until it is levelled
  std::vector<const PointCloud*> input; // each frame's: its copy, or stitchFrames' own
  std::vector<Frame> frames;
  std::vector<StageTimes> frameTimes, pairTimes; // the preparation's, the registration's
  std::vector<std::string> notes;                // the wavelet's, per frame
  std::unique_ptr<std::atomic<bool>[]> registered { new std::atomic<bool>[kMaxFrames] {} }; // pair i done
  std::size_t reported = 1; // pairs [1, reported) have been returned by add
  Stitched out;             // pairs (reserved too)
  std::mutex launching;
  std::vector<char> prepared; // frame i (under launching)
  // Frame i is prepared in preparing[i % window]: a frame waits for the one `window` before, taking
  // part in the work meanwhile (a thread waiting on a task group runs tasks), so that a camera faster
  // than the stitch does not pile its frames up here.
  std::size_t window;
  std::unique_ptr<tbb::task_group[]> preparing;
  tbb::task_group registering;

  State(StitchParams p, std::size_t w)
      : params(std::move(p)), window(std::max<std::size_t>(1, w)), preparing(new tbb::task_group[window]) {
    reset();
  }
  ~State() { // a stitcher dropped mid-sweep (a bad frame): its tasks end first
    for (std::size_t k = 0; k <= window; ++k) {
      tbb::task_group& g = k < window ? preparing[k] : registering;
      g.cancel();
      try {
        g.wait();
      } catch (...) {
      }
    }
  }
  State(const State&) = delete;
  State& operator=(const State&) = delete;
  void reset() {
    copies.clear();
    copies.resize(kMaxFrames);
    input.clear();
    input.reserve(kMaxFrames);
    frames.clear();
    frames.reserve(kMaxFrames);
    frameTimes.assign(kMaxFrames, {});
    pairTimes.assign(kMaxFrames, {});
    notes.assign(kMaxFrames, {});
    prepared.assign(kMaxFrames, 0);
    for (std::size_t i = 0; i < kMaxFrames; ++i) registered[i].store(false);
    reported = 1;
    out = {};
    out.pairs.reserve(kMaxFrames);
  }

  // Frame i levelled, rasterised and described; then the registrations it completes start.
  void prepare(std::size_t i) {
    Frame& f = frames[i];
    StageTimes& t = frameTimes[i];
    Stopwatch w;
    levelFrame(f, *input[i], params);
    t.level = w.seconds();
    copies[i] = {};
    w.restart();
    rasterizeFrame(f, params);
    t.raster = w.seconds();
    w.restart();
    notes[i] = describeForRegistration(f, params);
    t.features = w.seconds();
    // Each pair starts once both its frames are prepared: by whichever of the two is prepared last.
    const std::lock_guard lock(launching);
    prepared[i] = 1;
    if (i > 0 && prepared[i - 1]) launch(i);
    if (i + 1 < kMaxFrames && prepared[i + 1]) launch(i + 1);
  }

  // Pair i: frame i onto frame i − 1. A frame whose pairs are both registered keeps only what the
  // merge reads.
  void launch(std::size_t i) {
    registering.run([this, i] {
      out.pairs[i] = stitch::registerPair(frames[i], frames[i - 1], params, pairTimes[i]);
      const std::lock_guard lock(launching);
      registered[i].store(true, std::memory_order_release);
      if (i == 1 || registered[i - 1].load()) keepForMerge(frames[i - 1]);
      if (i + 1 < kMaxFrames && registered[i + 1].load()) keepForMerge(frames[i]);
    });
  }

  // Starts the next frame's preparation, from `frame` (which must outlive it), or from `owned` when
  // `frame` is null (dropped once the frame is levelled).
  void start(const PointCloud* frame, PointCloud&& owned = {}) {
    if (frames.size() >= kMaxFrames) throw Error("stitch", {}, {}, "at most 127 frames a sweep");
    const std::size_t i = frames.size();
    tbb::task_group& group = preparing[i % window];
    group.wait(); // the frame `window` before; what its preparation threw
    if (!frame) {
      copies[i] = std::move(owned);
      frame = &copies[i];
    }
    input.push_back(frame);
    frames.emplace_back();
    out.pairs.emplace_back();
    group.run([this, i] { prepare(i); });
  }

  // Waits for every preparation and registration; throws what one of them threw.
  void settle() {
    for (std::size_t k = 0; k < window; ++k) preparing[k].wait();
    registering.wait();
  }

  // The sections, their stages as each frame and pair took them, summed, and the merge.
  Stitched finish() {
    if (frames.empty()) throw Error("stitch", {}, {}, "no frames");
    settle();
    Stitched s = std::move(out);
    addStages(s.times, frameTimes, pairTimes);
    if (!notes[0].empty()) s.notes.push_back("wavelet: " + notes[0]);
    assemble(s, frames, params);
    reset();
    return s;
  }
};

namespace {

// Every frame prepared side by side, each pair registered as soon as both its frames are: the frames'
// own and the pairs' own stage times are scaled to the wall time they took together, so that the
// stages add up to the stitch's. `start(s, i)` starts frame i.
template <class Start> Stitched stitchAll(std::size_t n, const StitchParams& p, const Start& start) {
  if (n == 0) throw Error("stitch", {}, {}, "no frames");
  if (n > kMaxFrames) throw Error("stitch", {}, {}, "at most 127 frames a sweep");
  const Stopwatch t;
  SweepStitcher::State s(p, n);
  for (std::size_t i = 0; i < n; ++i) start(s, i);
  s.settle();
  const double wall = t.seconds();
  Stitched out = s.finish();
  StageTimes& st = out.times;
  const double busy = st.total() - st.merge;
  for (double* v : {&st.level, &st.raster, &st.features, &st.match, &st.ransac, &st.correlation, &st.icp})
    *v *= busy > 0 ? wall / busy : 0;
  return out;
}

} // namespace

Stitched stitchFrames(const std::vector<PointCloud>& frames, const StitchParams& p) {
  return stitchAll(frames.size(), p, [&](SweepStitcher::State& s, std::size_t i) { s.start(&frames[i]); });
}

Stitched stitchFrames(std::vector<PointCloud>&& frames, const StitchParams& p) {
  Stitched out = stitchAll(frames.size(), p, [&](SweepStitcher::State& s, std::size_t i) {
    s.start(nullptr, std::move(frames[i]));
  });
  frames.clear();
  return out;
}

SweepStitcher::SweepStitcher(StitchParams params) : state_(std::make_unique<State>(std::move(params), 2)) {}
SweepStitcher::~SweepStitcher() = default;
SweepStitcher::SweepStitcher(SweepStitcher&&) noexcept = default;
SweepStitcher& SweepStitcher::operator=(SweepStitcher&&) noexcept = default;

std::vector<std::pair<std::size_t, PairRegistration>> SweepStitcher::add(PointCloud frame) {
  State& s = *state_;
  s.start(nullptr, std::move(frame));
  std::vector<std::pair<std::size_t, PairRegistration>> done;
  for (; s.reported < s.frames.size() && s.registered[s.reported].load(std::memory_order_acquire);
       ++s.reported)
    done.emplace_back(s.reported, s.out.pairs[s.reported]);
  return done;
}

Stitched SweepStitcher::finish() { return state_->finish(); }

} // namespace pave
