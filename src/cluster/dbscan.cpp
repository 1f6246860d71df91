// DBSCAN on a grid of cells of side eps/√d (d = 2 or 3), so that any two points of one cell are
// within eps (Gunawan 2013; Wang, Gu & Shun, SIGMOD 2020), in three parallel passes, each a pure
// function of the points, so that the result is the same on any thread count:
//   1. core points: a cell of at least minPts points is all core; elsewhere a point counts its
//      neighbours in the cells within 2 (counting stops at minPts);
//   2. clusters: the cells holding core points are joined when two of their core points are within
//      eps, by a lock-free union–find over cells (pairs already joined are not searched);
//   3. border points: the lowest-numbered cluster among the core points within eps.
// Clusters are numbered by their first core point in input order, and a border point takes the
// lowest-numbered adjacent cluster: that is scikit-learn's labelling exactly, as sklearn expands
// whole clusters one after another from the first unvisited core point, so the first cluster to
// reach a border point is the lowest-numbered one (structured-light paper §2.3.2 steps 2–8 alike).
#include "pave/cluster.hpp"

#include "cluster/cell_grid.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <type_traits>

namespace pave {

namespace {

template <int D> double distance2(const detail::CellGrid& g, std::uint32_t s, std::uint32_t t) {
  const double dx = g.xs()[s] - g.xs()[t], dy = g.ys()[s] - g.ys()[t];
  if constexpr (D == 3) {
    const double dz = g.zs()[s] - g.zs()[t];
    return dx * dx + dy * dy + dz * dz;
  } else {
    return dx * dx + dy * dy;
  }
}

// Points t in [from, to) within eps of p (eps2 = eps²).
template <int D>
std::uint64_t countWithin(const detail::CellGrid& g, std::uint32_t p, std::uint32_t from, std::uint32_t to,
                          double eps2) {
  const double px = g.xs()[p], py = g.ys()[p], pz = D == 3 ? g.zs()[p] : 0.0;
  const double *xs = g.xs(), *ys = g.ys(), *zs = g.zs();
  std::uint64_t count = 0;
  for (std::size_t t = from; t < to; ++t) {
    const double dx = xs[t] - px, dy = ys[t] - py, dz = D == 3 ? zs[t] - pz : 0.0;
    count += dx * dx + dy * dy + dz * dz <= eps2;
  }
  return count;
}

// Union–find whose roots are the least index of their set; parent[v] ≤ v always, so concurrent
// path halving and hooking by compare-and-swap (ECL-CC, Jaiganesh & Burtscher 2018) cannot make a
// cycle, and the final sets do not depend on the order of the unions.
class ConcurrentForest {
public:
  explicit ConcurrentForest(std::size_t n) : parent_(n) {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 8192), [&](const auto& r) {
      for (std::size_t i = r.begin(); i != r.end(); ++i)
        parent_[i].store(static_cast<std::uint32_t>(i), std::memory_order_relaxed);
    });
  }

  std::uint32_t find(std::uint32_t v) {
    std::uint32_t par = parent_[v].load(std::memory_order_relaxed);
    if (par == v) return v;
    std::uint32_t prev = v, next;
    while (par > (next = parent_[par].load(std::memory_order_relaxed))) {
      parent_[prev].store(next, std::memory_order_relaxed);
      prev = par;
      par = next;
    }
    return par;
  }

  void unite(std::uint32_t a, std::uint32_t b) {
    std::uint32_t ra = find(a), rb = find(b);
    while (ra != rb) {
      if (ra < rb) std::swap(ra, rb);
      std::uint32_t expected = ra;
      if (parent_[ra].compare_exchange_strong(expected, rb, std::memory_order_relaxed)) return;
      ra = find(expected);
      rb = find(rb);
    }
  }

private:
  std::vector<std::atomic<std::uint32_t>> parent_;
};

// What the three passes share: the grid, eps² and minPts.
struct Pass {
  const detail::CellGrid& grid;
  double eps2 = 0;
  std::uint32_t minPts = 0;
  std::uint32_t cells = 0;
  // Cells up to two away hold every neighbour, as eps / cell = √d < 2.
  static constexpr int kReach = 2;

  std::uint32_t start(std::uint32_t k) const { return grid.cellStart(k); }
};

// Pass 1: core points (sorted positions).
template <int D> std::vector<std::uint8_t> corePoints(const Pass& p) {
  const auto start = [&](std::uint32_t k) { return p.start(k); };
  const std::uint32_t minPts = p.minPts;
  std::vector<std::uint8_t> core(p.grid.size(), 0);
  // A cell of minPts points or more is all core: its points are within eps of each other.
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, p.cells, 4096), [&](const auto& r) {
    for (std::uint32_t k = r.begin(); k != r.end(); ++k)
      if (start(k + 1) - start(k) >= minPts)
        std::fill(core.begin() + start(k), core.begin() + start(k + 1), 1);
  });
  const auto sparse = [&](std::uint32_t k) { return start(k + 1) - start(k) < minPts; };
  p.grid.forEachCell(Pass::kReach, detail::CellGrid::Half::Both, sparse,
                     [&](const detail::CellNeighbourhood& nb) {
                       const std::uint32_t own = start(nb.cell), ownEnd = start(nb.cell + 1);
                       const std::uint32_t inCell = ownEnd - own;
                       for (std::uint32_t s = own; s != ownEnd; ++s) {
                         std::uint64_t count = inCell;
                         for (int r = 0; r < nb.count && count < minPts; ++r) {
                           const std::uint32_t first = start(nb.runs[r].begin), last = start(nb.runs[r].end);
                           if (first < own)
                             count += countWithin<D>(p.grid, s, first, std::min(last, own), p.eps2);
                           if (last > ownEnd)
                             count += countWithin<D>(p.grid, s, std::max(first, ownEnd), last, p.eps2);
                         }
                         core[s] = count >= minPts;
                       }
                     });
  return core;
}

// Per cell: it holds a core point.
std::vector<std::uint8_t> coreCellsOf(const Pass& p, const std::vector<std::uint8_t>& core) {
  std::vector<std::uint8_t> coreCell(p.cells, 0);
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, p.cells, 4096), [&](const auto& r) {
    for (std::uint32_t k = r.begin(); k != r.end(); ++k)
      coreCell[k] =
          std::any_of(core.begin() + p.start(k), core.begin() + p.start(k + 1), [](auto c) { return c; });
  });
  return coreCell;
}

// Pass 2: clusters of cells, each pair of core cells tried once (k2 > k), unless already joined.
// Adjacent cells first: they hold most of the links, so that by the second round nearly every pair
// two cells apart is already joined and needs no search.
template <int D>
void joinCoreCells(const Pass& p, const std::vector<std::uint8_t>& core,
                   const std::vector<std::uint8_t>& coreCell, ConcurrentForest& forest) {
  const auto start = [&](std::uint32_t k) { return p.start(k); };
  const auto corePairWithin = [&](std::uint32_t k, std::uint32_t k2) {
    for (std::uint32_t s = start(k); s != start(k + 1); ++s)
      if (core[s])
        for (std::uint32_t t = start(k2); t != start(k2 + 1); ++t)
          if (core[t] && distance2<D>(p.grid, s, t) <= p.eps2) return true;
    return false;
  };
  for (const int reach : {1, Pass::kReach})
    p.grid.forEachCell(
        reach, detail::CellGrid::Half::Forward, [&](std::uint32_t k) { return coreCell[k] != 0; },
        [&](const detail::CellNeighbourhood& nb) {
          const std::uint32_t k = nb.cell;
          std::uint32_t root = forest.find(k);
          for (int r = 0; r < nb.count; ++r)
            for (std::uint32_t k2 = std::max(nb.runs[r].begin, k + 1); k2 < nb.runs[r].end; ++k2)
              if (coreCell[k2] && forest.find(k2) != root && corePairWithin(k, k2)) {
                forest.unite(k, k2);
                root = forest.find(k);
              }
        });
}

// The clusters numbered by their first core point in input order (a cell's points are in input
// order, so its first core point is its least): per cell its cluster (kNoise without a core point),
// and the count.
std::pair<std::vector<int>, int> numberClusters(const Pass& p, const std::vector<std::uint8_t>& core,
                                                const std::vector<std::uint8_t>& coreCell,
                                                ConcurrentForest& forest) {
  const std::uint32_t cells = p.cells;
  constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> rootOf(cells, kNone), firstCore(cells, kNone);
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, cells, 4096), [&](const auto& r) {
    for (std::uint32_t k = r.begin(); k != r.end(); ++k)
      if (coreCell[k]) rootOf[k] = forest.find(k);
  });
  std::vector<std::uint32_t> roots;
  for (std::uint32_t k = 0; k < cells; ++k) {
    if (!coreCell[k]) continue;
    if (rootOf[k] == k) roots.push_back(k);
    std::uint32_t s = p.start(k);
    while (!core[s]) ++s;
    firstCore[rootOf[k]] = std::min(firstCore[rootOf[k]], p.grid.order()[s]);
  }
  std::sort(roots.begin(), roots.end(), [&](auto a, auto b) { return firstCore[a] < firstCore[b]; });
  std::vector<int> clusterOfRoot(cells, kNoise), clusterOfCell(cells, kNoise);
  for (std::size_t c = 0; c < roots.size(); ++c) clusterOfRoot[roots[c]] = static_cast<int>(c);
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, cells, 4096), [&](const auto& r) {
    for (std::uint32_t k = r.begin(); k != r.end(); ++k)
      if (coreCell[k]) clusterOfCell[k] = clusterOfRoot[rootOf[k]];
  });
  return {std::move(clusterOfCell), static_cast<int>(roots.size())};
}

// Pass 3: the labels; border points take the lowest-numbered adjacent cluster.
template <int D>
void labelPoints(const Pass& p, const std::vector<std::uint8_t>& core,
                 const std::vector<std::uint8_t>& coreCell, const std::vector<int>& clusterOfCell,
                 Clusters& out) {
  const auto start = [&](std::uint32_t k) { return p.start(k); };
  const auto& order = p.grid.order();
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, p.cells, 4096), [&](const auto& r) {
    for (std::uint32_t k = r.begin(); k != r.end(); ++k)
      for (std::uint32_t s = start(k); s != start(k + 1); ++s)
        if (core[s]) {
          out.labels[order[s]] = clusterOfCell[k];
          out.roles[order[s]] = PointRole::Core;
        }
  });
  const auto hasNonCore = [&](std::uint32_t k) {
    return !std::all_of(core.begin() + start(k), core.begin() + start(k + 1), [](auto c) { return c; });
  };
  p.grid.forEachCell(Pass::kReach, detail::CellGrid::Half::Both, hasNonCore,
                     [&](const detail::CellNeighbourhood& nb) {
                       for (std::uint32_t s = start(nb.cell); s != start(nb.cell + 1); ++s) {
                         if (core[s]) continue;
                         int label = std::numeric_limits<int>::max();
                         for (int r = 0; r < nb.count; ++r)
                           for (std::uint32_t k2 = nb.runs[r].begin; k2 != nb.runs[r].end; ++k2) {
                             if (!coreCell[k2] || clusterOfCell[k2] >= label) continue;
                             for (std::uint32_t t = start(k2); t != start(k2 + 1); ++t)
                               if (core[t] && distance2<D>(p.grid, s, t) <= p.eps2) {
                                 label = clusterOfCell[k2];
                                 break;
                               }
                           }
                         if (label != std::numeric_limits<int>::max()) {
                           out.labels[order[s]] = label;
                           out.roles[order[s]] = PointRole::Border;
                         }
                       }
                     });
}

template <int D> Clusters dbscanOnGrid(const detail::CellGrid& grid, const DbscanParams& params) {
  const Pass pass{.grid = grid,
                  .eps2 = params.eps * params.eps,
                  .minPts = static_cast<std::uint32_t>(params.minPts),
                  .cells = static_cast<std::uint32_t>(grid.cells())};
  const std::vector<std::uint8_t> core = corePoints<D>(pass);
  const std::vector<std::uint8_t> coreCell = coreCellsOf(pass, core);
  ConcurrentForest forest(pass.cells);
  joinCoreCells<D>(pass, core, coreCell, forest);
  const auto [clusterOfCell, count] = numberClusters(pass, core, coreCell, forest);

  const std::size_t n = grid.size();
  Clusters out;
  out.labels.assign(n, kNoise);
  out.roles.assign(n, PointRole::Noise);
  out.count = count;
  labelPoints<D>(pass, core, coreCell, clusterOfCell, out);
  for (std::size_t i = 0; i < n; ++i) {
    out.cores += out.roles[i] == PointRole::Core;
    out.noise += out.roles[i] == PointRole::Noise;
  }
  return out;
}

} // namespace

PointsView pointsView(const PointCloud& cloud) { return {cloud.x, cloud.y, cloud.z}; }

PointsView pointsView(const Eigen::Matrix<double, Eigen::Dynamic, 3>& points) {
  const auto n = static_cast<std::size_t>(points.rows());
  return {{points.col(0).data(), n}, {points.col(1).data(), n}, {points.col(2).data(), n}};
}

PointsView pointsView(const Eigen::Matrix<double, Eigen::Dynamic, 2>& points) {
  const auto n = static_cast<std::size_t>(points.rows());
  return {{points.col(0).data(), n}, {points.col(1).data(), n}, {}};
}

Clusters dbscan(const PointsView& points, const DbscanParams& params) {
  if (!(params.eps > 0) || !std::isfinite(params.eps))
    throw Error("dbscan", {}, {},
                "eps must be a positive number of metres, not " + std::to_string(params.eps));
  if (params.minPts < 1)
    throw Error("dbscan", {}, {}, "minPts must be at least 1, not " + std::to_string(params.minPts));
  // A hair under eps/√d, so that rounding in the cell of a point never puts two points more than
  // eps apart in one cell (for extents up to the grid's 2³¹ cells).
  const double cell = params.eps / std::sqrt(double(points.dimensions())) * (1 - 1e-5);
  const detail::CellGrid grid(points, cell);
  return grid.dimensions() == 3 ? dbscanOnGrid<3>(grid, params) : dbscanOnGrid<2>(grid, params);
}

} // namespace pave
