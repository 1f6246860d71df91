// Keypoints, descriptors and feature-space matching (§2.2.1–2.2.2).
#include "pave/registration.hpp"

#include <nanoflann.hpp>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace pave {

std::string_view similarityName(Similarity s) {
  switch (s) {
  case Similarity::Euclidean: return "euclidean";
  case Similarity::Manhattan: return "manhattan";
  case Similarity::Cosine: return "cosine";
  case Similarity::Correlation: return "correlation";
  }
  return "unknown";
}

double featureDistance(std::span<const float> a, std::span<const float> b, Similarity s) {
  const std::size_t n = std::min(a.size(), b.size());
  double d = 0;
  switch (s) {
  case Similarity::Euclidean:
    for (std::size_t i = 0; i < n; ++i) d += (a[i] - b[i]) * double(a[i] - b[i]);
    return std::sqrt(d);
  case Similarity::Manhattan:
    for (std::size_t i = 0; i < n; ++i) d += std::abs(double(a[i]) - b[i]);
    return d;
  case Similarity::Cosine:
  case Similarity::Correlation: {
    double ma = 0, mb = 0;
    if (s == Similarity::Correlation && n > 0) {
      ma = std::accumulate(a.begin(), a.begin() + n, 0.0) / n;
      mb = std::accumulate(b.begin(), b.begin() + n, 0.0) / n;
    }
    double ab = 0, aa = 0, bb = 0;
    for (std::size_t i = 0; i < n; ++i) {
      ab += (a[i] - ma) * (b[i] - mb);
      aa += (a[i] - ma) * (a[i] - ma);
      bb += (b[i] - mb) * (b[i] - mb);
    }
    return aa > 0 && bb > 0 ? 1.0 - ab / std::sqrt(aa * bb) : 1.0;
  }
  }
  return 0;
}

namespace {

// Detail-band energy of each cell, over the finest `levels`, summed over a (2w+1)² window by a
// summed-area table.
std::vector<double> localEnergy(const TextureFeatures& f, int levels, int w) {
  const int R = f.rows, C = f.cols;
  const auto width = static_cast<std::size_t>(C);
  std::vector<double> sat(static_cast<std::size_t>(R + 1) * (width + 1), 0.0);
  std::vector<double> cell(width);
  for (int r = 0; r < R; ++r) {
    std::fill(cell.begin(), cell.end(), 0.0);
    for (int k = 0; k < levels; ++k) { // plane by plane, along the row
      const float* v = f.values.data() + (static_cast<std::size_t>(k) * R + r) * width;
      for (std::size_t c = 0; c < width; ++c) cell[c] += double(v[c]) * v[c];
    }
    double rowSum = 0;
    const double* above = sat.data() + static_cast<std::size_t>(r) * (width + 1) + 1;
    double* here = sat.data() + static_cast<std::size_t>(r + 1) * (width + 1) + 1;
    for (std::size_t c = 0; c < width; ++c) here[c] = above[c] + (rowSum += cell[c]);
  }
  std::vector<double> e(static_cast<std::size_t>(R) * width, 0.0);
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < C; ++c) {
      const int r0 = std::max(0, r - w), r1 = std::min(R, r + w + 1), c0 = std::max(0, c - w),
                c1 = std::min(C, c + w + 1);
      const auto at = [&](int rr, int cc) { return sat[static_cast<std::size_t>(rr) * (width + 1) + cc]; };
      e[static_cast<std::size_t>(r) * width + c] = at(r1, c1) - at(r0, c1) - at(r1, c0) + at(r0, c0);
    }
  return e;
}

void normalise(std::span<float> v, Similarity s) {
  if (s == Similarity::Correlation) {
    const double m = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
    for (float& x : v) x = static_cast<float>(x - m);
  }
  if (s == Similarity::Cosine || s == Similarity::Correlation) {
    double n = 0;
    for (float x : v) n += double(x) * x;
    n = std::sqrt(n);
    if (n > 0)
      for (float& x : v) x = static_cast<float>(x / n);
  }
}

// Up to this many dimensions a k-d tree (nanoflann) finds the nearest descriptors; beyond it, one
// matrix product does (L2 measures; Manhattan always uses the tree).
constexpr std::size_t kTreeDims = 16;

// nanoflann's dataset concept over a row-major descriptor matrix.
struct DescriptorSet {
  const std::vector<float>* data;
  std::size_t dims;
  std::size_t kdtree_get_point_count() const { return data->size() / dims; }
  float kdtree_get_pt(std::size_t i, std::size_t d) const { return (*data)[i * dims + d]; }
  template <class B> bool kdtree_get_bbox(B&) const { return false; }
};

template <class Metric>
using Tree = nanoflann::KDTreeSingleIndexAdaptor<Metric, DescriptorSet, -1, std::uint32_t>;

// For each query row its nearest and second-nearest rows of `base`; distances in the metric's units.
template <class Metric>
void nearestTwo(const std::vector<float>& base, const std::vector<float>& query, std::size_t dims,
                std::vector<std::uint32_t>& nn, std::vector<float>& d1, std::vector<float>& d2) {
  const DescriptorSet set{&base, dims};
  Tree<Metric> tree(static_cast<int>(dims), set, nanoflann::KDTreeSingleIndexAdaptorParams(16));
  const std::size_t n = query.size() / dims;
  nn.assign(n, 0);
  d1.assign(n, INFINITY);
  d2.assign(n, INFINITY);
  tbb::parallel_for(std::size_t{0}, n, [&](std::size_t i) {
    std::uint32_t idx[2];
    float dist[2];
    const auto found = tree.knnSearch(&query[i * dims], 2, idx, dist);
    if (found >= 1) {
      nn[i] = idx[0];
      d1[i] = dist[0];
    }
    if (found >= 2) d2[i] = dist[1];
  });
}

// Nearest and second-nearest rows of `base` for every row of `query`, and the nearest row of
// `query` for every row of `base`, by one matrix product: in the tens of dimensions of the
// neighbourhood descriptor a k-d tree visits nearly every leaf, and ‖a − b‖² = ‖a‖² + ‖b‖² − 2 a·b
// for all pairs at once is several times faster. Squared distances.
void nearestByProduct(const std::vector<float>& base, const std::vector<float>& query, std::size_t dims,
                      std::vector<std::uint32_t>& nn, std::vector<float>& d1, std::vector<float>& d2,
                      std::vector<std::uint32_t>& back) {
  using Rows = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const auto nb = static_cast<Eigen::Index>(base.size() / dims),
             nq = static_cast<Eigen::Index>(query.size() / dims);
  const Eigen::Map<const Rows> B(base.data(), nb, static_cast<Eigen::Index>(dims)),
      Q(query.data(), nq, static_cast<Eigen::Index>(dims));
  const Rows dot = Q * B.transpose();
  const Eigen::VectorXf qq = Q.rowwise().squaredNorm(), bb = B.rowwise().squaredNorm();
  nn.assign(static_cast<std::size_t>(nq), 0);
  d1.assign(static_cast<std::size_t>(nq), INFINITY);
  d2.assign(static_cast<std::size_t>(nq), INFINITY);
  back.assign(static_cast<std::size_t>(nb), 0);
  std::vector<float> backBest(static_cast<std::size_t>(nb), INFINITY);
  for (Eigen::Index i = 0; i < nq; ++i)
    for (Eigen::Index j = 0; j < nb; ++j) {
      const float d = std::max(0.0f, qq[i] + bb[j] - 2 * dot(i, j));
      const auto I = static_cast<std::size_t>(i), J = static_cast<std::size_t>(j);
      if (d < d1[I]) {
        d2[I] = d1[I];
        d1[I] = d;
        nn[I] = static_cast<std::uint32_t>(j);
      } else if (d < d2[I]) {
        d2[I] = d;
      }
      if (d < backBest[J]) {
        backBest[J] = d;
        back[J] = static_cast<std::uint32_t>(i);
      }
    }
}

// Mutual / ratio-tested nearest neighbours under one measure; returns, per source keypoint, its
// accepted target (or −1) and the distance.
std::vector<std::pair<int, float>> matchUnder(const FrameFeatures& src, const FrameFeatures& tgt,
                                              Similarity s, const MatchParams& p) {
  const std::size_t dims = static_cast<std::size_t>(src.dims);
  std::vector<float> a = src.descriptor, b = tgt.descriptor;
  for (std::size_t i = 0; i < src.size(); ++i) normalise({a.data() + i * dims, dims}, s);
  for (std::size_t i = 0; i < tgt.size(); ++i) normalise({b.data() + i * dims, dims}, s);
  std::vector<std::uint32_t> fwd, back;
  std::vector<float> f1, f2, b1, b2;
  if (s == Similarity::Manhattan) {
    nearestTwo<nanoflann::L1_Adaptor<float, DescriptorSet, float>>(b, a, dims, fwd, f1, f2);
    if (p.mutual) nearestTwo<nanoflann::L1_Adaptor<float, DescriptorSet, float>>(a, b, dims, back, b1, b2);
  } else if (dims > kTreeDims) {
    nearestByProduct(b, a, dims, fwd, f1, f2, back);
  } else {
    nearestTwo<nanoflann::L2_Adaptor<float, DescriptorSet, float>>(b, a, dims, fwd, f1, f2);
    if (p.mutual) nearestTwo<nanoflann::L2_Adaptor<float, DescriptorSet, float>>(a, b, dims, back, b1, b2);
  }
  // L2_Adaptor reports squared distances: compare the ratio on true distances.
  const bool squared = s != Similarity::Manhattan;
  std::vector<std::pair<int, float>> out(src.size(), {-1, 0.0f});
  for (std::size_t i = 0; i < src.size(); ++i) {
    if (!std::isfinite(f1[i])) continue;
    const double d1 = squared ? std::sqrt(f1[i]) : f1[i], d2 = squared ? std::sqrt(f2[i]) : f2[i];
    if (p.ratio < 1 && !(d1 <= p.ratio * d2)) continue;
    if (p.mutual && back[fwd[i]] != i) continue;
    out[i] = {static_cast<int>(fwd[i]), static_cast<float>(featureDistance(src.at(i), tgt.at(fwd[i]), s))};
  }
  return out;
}

// out[i] = max of in[j] over |j − i| ≤ s (within [0, n)), for each of `lanes` signals side by side:
// element i of lane l at i · stride + l. Van Herk and Gil–Werman's three passes, O(1) per element
// whatever s: in blocks of 2s + 1 from 0, a window that holds a block's end spans two blocks and is
// the block-suffix maximum at its start with the block-prefix maximum at its end; the windows the
// array's ends clip are taken directly. The lanes are the inner loop (a grid's columns at once).
void windowMax(const double* in, double* out, int n, std::size_t stride, std::size_t lanes, int s) {
  const auto row = [stride](int i) { return static_cast<std::size_t>(i) * stride; };
  const auto at = [lanes](int i) { return static_cast<std::size_t>(i) * lanes; };
  const int w = 2 * s + 1;
  std::vector<double> prefix(static_cast<std::size_t>(n) * lanes), suffix(prefix.size());
  for (int i = 0; i < n; ++i)
    for (std::size_t l = 0; l < lanes; ++l)
      prefix[at(i) + l] = i % w == 0 ? in[row(i) + l] : std::max(prefix[at(i - 1) + l], in[row(i) + l]);
  for (int i = n - 1; i >= 0; --i)
    for (std::size_t l = 0; l < lanes; ++l)
      suffix[at(i) + l] =
          (i + 1) % w == 0 || i == n - 1 ? in[row(i) + l] : std::max(suffix[at(i + 1) + l], in[row(i) + l]);
  for (int i = 0; i < n; ++i) {
    const int a = i - s, b = i + s;
    for (std::size_t l = 0; l < lanes; ++l) {
      if (a >= 0 && b < n) {
        out[row(i) + l] = std::max(suffix[at(a) + l], prefix[at(b) + l]);
        continue;
      }
      double m = -std::numeric_limits<double>::infinity();
      for (int j = std::max(0, a); j <= std::min(n - 1, b); ++j) m = std::max(m, in[row(j) + l]);
      out[row(i) + l] = m;
    }
  }
}

} // namespace

FrameFeatures describeFrame(const HeightGrid& grid, const TextureFeatures& f, const MatchParams& p) {
  if (f.rows != grid.rows || f.cols != grid.cols)
    throw Error("registration", {}, {}, "texture features and height grid differ in size");
  FrameFeatures out;
  if (f.rows == 0 || f.levels < 1) return out;
  const int R = f.rows, C = f.cols;
  const int margin = (p.descriptor == Descriptor::Neighbourhood ? p.patchRadius : 0) + p.border;
  // Keypoints where the texture that the descriptor describes is strongest.
  const int levels = std::min(f.levels, std::max(1, p.detailLevels));
  const std::vector<double> energy =
      localEnergy(f, p.descriptor == Descriptor::Cell ? f.levels : levels, p.energyWindow);

  // Keypoints: cells that are the energy maximum within the suppression radius, strongest first.
  std::vector<std::pair<double, int>> candidates;
  const int s = std::max(1, p.suppression);
  // The largest energy within the suppression square, by a separable running maximum.
  std::vector<double> rowMax(energy.size()), localMax(energy.size());
  const auto width = static_cast<std::size_t>(C);
  for (int r = 0; r < R; ++r)
    windowMax(energy.data() + static_cast<std::size_t>(r) * width,
              rowMax.data() + static_cast<std::size_t>(r) * width, C, 1, 1, s);
  constexpr std::size_t kStrip = 64; // columns side by side down the grid, their passes in cache
  for (std::size_t c0 = 0; c0 < width; c0 += kStrip)
    windowMax(rowMax.data() + c0, localMax.data() + c0, R, width, std::min(kStrip, width - c0), s);
  for (int r = margin; r < R - margin; ++r)
    for (int c = margin; c < C - margin; ++c) {
      const double e = energy[static_cast<std::size_t>(r) * C + c];
      if (e > 0 && e >= localMax[static_cast<std::size_t>(r) * C + c] && grid.filled(r, c))
        candidates.emplace_back(e, r * C + c);
    }
  const std::size_t keep =
      std::min<std::size_t>(candidates.size(), static_cast<std::size_t>(std::max(0, p.keypoints)));
  std::partial_sort(candidates.begin(), candidates.begin() + static_cast<std::ptrdiff_t>(keep),
                    candidates.end(), [](const auto& a, const auto& b) {
                      return a.first > b.first || (a.first == b.first && a.second < b.second);
                    });
  candidates.resize(keep);

  const int blocks = std::max(1, p.patchBlocks);
  out.dims = p.descriptor == Descriptor::Cell ? f.features() : blocks * blocks * levels;
  out.descriptor.assign(keep * static_cast<std::size_t>(out.dims), 0.0f);
  const int size = 2 * p.patchRadius + 1; // a neighbourhood patch's side, cells
  std::vector<int> firstColumn(static_cast<std::size_t>(blocks) + 1, size); // of each block's columns
  for (int dc = size - 1; dc >= 0; --dc) firstColumn[static_cast<std::size_t>(dc * blocks / size)] = dc;
  for (std::size_t b = static_cast<std::size_t>(blocks); b-- > 0;) // a block without columns: empty
    firstColumn[b] = std::min(firstColumn[b], firstColumn[b + 1]);
  for (std::size_t i = 0; i < keep; ++i) {
    const int r = candidates[i].second / C, c = candidates[i].second % C;
    out.row.push_back(r);
    out.col.push_back(c);
    const Eigen::Vector2d xy = grid.cellCentre(r, c);
    out.point.emplace_back(xy.x(), xy.y(), grid.at(r, c));
    float* d = out.descriptor.data() + i * static_cast<std::size_t>(out.dims);
    if (p.descriptor == Descriptor::Cell) {
      for (int k = 0; k < f.features(); ++k) d[k] = f.at(r, c, k);
      continue;
    }
    // Block means of each detail level over the patch: texture around the cell, not at it. Level by
    // level (each is a plane of its own) and row by row, each block's run of columns summed at
    // once: every block sums its cells in row order, as cell by cell.
    for (int k = 0; k < levels; ++k)
      for (int dr = 0; dr < size; ++dr) {
        const float* row = f.values.data() +
                           (static_cast<std::size_t>(k) * R + (r - p.patchRadius + dr)) * C +
                           (c - p.patchRadius);
        float* blockRow = d + (dr * blocks / size) * blocks * levels + k;
        for (int bc = 0; bc < blocks; ++bc) {
          float sum = blockRow[bc * levels];
          for (int dc = firstColumn[static_cast<std::size_t>(bc)];
               dc < firstColumn[static_cast<std::size_t>(bc) + 1]; ++dc)
            sum += row[dc];
          blockRow[bc * levels] = sum;
        }
      }
  }
  return out;
}

std::vector<Match> matchFeatures(const FrameFeatures& source, const FrameFeatures& target,
                                 const MatchParams& p) {
  std::vector<Match> out;
  if (source.size() < 2 || target.size() < 2 || source.dims != target.dims || p.similarity.empty())
    return out;
  std::vector<std::vector<std::pair<int, float>>> per;
  for (Similarity s : p.similarity) per.push_back(matchUnder(source, target, s, p));
  for (std::size_t i = 0; i < source.size(); ++i) {
    const int t = per[0][i].first;
    if (t < 0) continue;
    bool agreed = true;
    for (std::size_t m = 1; m < per.size() && agreed; ++m) agreed = per[m][i].first == t;
    if (agreed) out.push_back({static_cast<int>(i), t, per[0][i].second});
  }
  return out;
}

} // namespace pave
