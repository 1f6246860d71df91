// Every cluster measured and classed in parallel, pieces of one pothole or one crack joined, the
// points labelled.
#include "clusters.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <span>
#include <vector>

namespace pave::detail {

namespace {

// Clusters that meet across a hole in the cloud (cells without any point, enclosed by it: a
// pothole's dark floor or occluded wall, where the sensor saw nothing) are one: no data is no
// evidence of intact road between them. Holes larger than maxHole (m²) do not join.
std::vector<int> joinAcrossHoles(const DepthRaster& R, std::span<const std::uint32_t> candidates,
                                 std::span<const int> labels, int clusters, double maxHole) {
  std::vector<int> parent(static_cast<std::size_t>(clusters));
  for (int c = 0; c < clusters; ++c) parent[static_cast<std::size_t>(c)] = c;
  const auto root = [&](int a) {
    while (parent[static_cast<std::size_t>(a)] != a)
      a = parent[static_cast<std::size_t>(a)] =
          parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(a)])];
    return a;
  };
  std::vector<int> cellLabel(R.cells(), -1);
  for (std::size_t j = 0; j < candidates.size(); ++j)
    if (labels[j] >= 0) cellLabel[R.cellOf[candidates[j]]] = labels[j];
  const auto hole = [&](std::int64_t i, std::int64_t j) {
    return i >= 0 && j >= 0 && i < R.cols && j < R.rows && R.empty[R.index(i, j)] &&
           !R.exterior[R.index(i, j)];
  };
  std::vector<std::uint8_t> seen(R.cells(), 0);
  const auto maxCells = static_cast<std::size_t>(maxHole / (R.cell * R.cell));
  std::vector<std::uint32_t> todo, region;
  std::vector<int> touching;
  for (std::size_t k = 0; k < R.cells(); ++k) {
    if (cellLabel[k] < 0) continue;
    const std::int64_t ci = static_cast<std::int64_t>(k) % R.cols, cj = static_cast<std::int64_t>(k) / R.cols;
    for (std::int64_t dj = -1; dj <= 1; ++dj)
      for (std::int64_t di = -1; di <= 1; ++di) {
        if (!hole(ci + di, cj + dj) || seen[R.index(ci + di, cj + dj)]) continue;
        // The hole's region (4-connected), and the clusters around it.
        todo.assign(1, static_cast<std::uint32_t>(R.index(ci + di, cj + dj)));
        seen[todo[0]] = 1;
        region.clear();
        touching.clear();
        while (!todo.empty()) {
          const std::uint32_t h = todo.back();
          todo.pop_back();
          region.push_back(h);
          const std::int64_t i = h % R.cols, j = h / R.cols;
          for (std::int64_t b = -1; b <= 1; ++b)
            for (std::int64_t a = -1; a <= 1; ++a) {
              const std::int64_t x = i + a, y = j + b;
              if (x < 0 || y < 0 || x >= R.cols || y >= R.rows) continue;
              const std::size_t q = R.index(x, y);
              if (cellLabel[q] >= 0) touching.push_back(cellLabel[q]);
              if ((a == 0 || b == 0) && hole(x, y) && !seen[q])
                seen[q] = 1, todo.push_back(static_cast<std::uint32_t>(q));
            }
        }
        if (region.size() > maxCells) continue;
        for (const int t : touching) parent[static_cast<std::size_t>(root(t))] = root(touching.front());
      }
  }
  std::vector<int> out(labels.size());
  for (std::size_t j = 0; j < labels.size(); ++j) out[j] = labels[j] >= 0 ? root(labels[j]) : kNoise;
  return out;
}

// A pothole takes in the clusters within two cells of its footprint that reach half its depth (a
// wall DBSCAN split off, a piece beyond a thin ridge): one hole. Returns, per cluster, the cluster
// it goes into (or −1).
std::vector<int> potholeFragments(const DepthRaster& R, const std::vector<std::vector<std::uint32_t>>& groups,
                                  const std::vector<Distress>& measured, const PotholeFilter& rules) {
  const std::size_t k = groups.size();
  std::vector<int> cellLabel(R.cells(), -1);
  for (std::size_t c = 0; c < k; ++c)
    for (const std::uint32_t i : groups[c]) cellLabel[R.cellOf[i]] = static_cast<int>(c);
  std::vector<int> into(k, -1);
  for (std::size_t c = 0; c < k; ++c) {
    if (measured[c].cls != DistressClass::Pothole || into[c] >= 0) continue;
    const double deep = std::max(rules.minDepth, 0.5 * measured[c].maxDepth);
    for (const std::uint32_t i : groups[c]) {
      const std::int64_t ci = R.cellOf[i] % R.cols, cj = R.cellOf[i] / R.cols;
      for (std::int64_t dj = -2; dj <= 2; ++dj)
        for (std::int64_t di = -2; di <= 2; ++di) {
          const std::int64_t a = ci + di, b = cj + dj;
          if (a < 0 || b < 0 || a >= R.cols || b >= R.rows) continue;
          const int o = cellLabel[R.index(a, b)];
          if (o < 0 || static_cast<std::size_t>(o) == c) continue;
          const auto u = static_cast<std::size_t>(o);
          if (into[u] < 0 && measured[u].cls != DistressClass::Pothole && measured[u].maxDepth >= deep)
            into[u] = static_cast<int>(c);
        }
    }
  }
  return into;
}

// The clusters as they are measured: each one's points (ascending) and its measures, by index.
struct ClusterSet {
  const DistressScene& scene;
  const MeasureParams& params;
  std::vector<std::vector<std::uint32_t>> groups;
  std::vector<Distress> measured;

  std::size_t size() const { return groups.size(); }
  // The clusters with which[c] (and points left) measured again, in parallel.
  void measure(const std::vector<std::uint8_t>& which) {
    tbb::parallel_for(std::size_t{0}, size(), [&](std::size_t c) {
      if (groups[c].empty() || !which[c]) return;
      measured[c] = measureDistress(scene, groups[c], params);
      measured[c].cluster = static_cast<int>(c);
    });
  }
};

// Pieces of one pothole joined (potholeFragments), measured again.
void joinPotholePieces(ClusterSet& set) {
  const std::size_t k = set.size();
  const std::vector<int> into =
      potholeFragments(*set.scene.raster, set.groups, set.measured, set.params.pothole);
  std::vector<std::uint8_t> again(k, 0);
  for (std::size_t c = 0; c < k; ++c)
    if (into[c] >= 0) {
      auto& g = set.groups[static_cast<std::size_t>(into[c])];
      g.insert(g.end(), set.groups[c].begin(), set.groups[c].end());
      set.groups[c].clear();
      again[static_cast<std::size_t>(into[c])] = 1;
    }
  for (std::size_t c = 0; c < k; ++c)
    if (again[c]) std::sort(set.groups[c].begin(), set.groups[c].end());
  set.measure(again);
}

// Each pothole keeps its own points: the hole and its walls, not the shallower ground DBSCAN joined
// to it (ravelled, settled).
void keepPotholesOwnPoints(ClusterSet& set) {
  std::vector<std::uint8_t> again(set.size(), 0);
  for (std::size_t c = 0; c < set.size(); ++c) {
    if (set.groups[c].empty() || set.measured[c].cls != DistressClass::Pothole) continue;
    std::vector<std::uint32_t> own = potholePoints(set.scene, set.groups[c], set.measured[c]);
    if (own.size() < set.groups[c].size() && !own.empty()) set.groups[c] = std::move(own), again[c] = 1;
  }
  set.measure(again);
}

// Each rut to where it ends, at the extent depth. Its points grow to the extent depth; its length
// stays where its middle's depth ends (rutLength), which the few centimetres of taper the growth
// reaches at its ends would lengthen.
void growRuts(ClusterSet& set) {
  const std::size_t k = set.size();
  std::vector<std::uint8_t> again(k, 0);
  for (std::size_t c = 0; c < k; ++c) {
    if (set.groups[c].empty() || set.measured[c].cls != DistressClass::Rut) continue;
    std::vector<std::uint32_t> own = rutPoints(set.scene, set.groups[c], set.params.rut.extentReach);
    if (own.size() > set.groups[c].size()) set.groups[c] = std::move(own), again[c] = 1;
  }
  std::vector<double> length(k);
  for (std::size_t c = 0; c < k; ++c) length[c] = set.measured[c].length;
  set.measure(again);
  for (std::size_t c = 0; c < k; ++c)
    if (again[c] && set.measured[c].cls == DistressClass::Rut) {
      Distress& d = set.measured[c];
      d.length = std::min(d.length, length[c]);
      d.width = d.length > 0 ? d.area / d.length : 0.0;
    }
}

// Crack pieces: each chain measured as one crack (linkCrack).
struct LinkedCracks {
  std::vector<int> chainOf;                        // per cluster: its chain, or −1
  std::vector<Distress> cracks;                    // per chain
  std::vector<std::vector<std::uint32_t>> members; // per chain: its pieces' points, ascending
};

LinkedCracks linkCracks(const ClusterSet& set) {
  const std::vector<std::vector<std::size_t>> chains = crackChains(set.measured, set.scene, set.params.crack);
  LinkedCracks out{.chainOf = std::vector<int>(set.size(), -1),
                   .cracks = std::vector<Distress>(chains.size()),
                   .members = std::vector<std::vector<std::uint32_t>>(chains.size())};
  for (std::size_t q = 0; q < chains.size(); ++q) {
    std::vector<Distress> pieces;
    for (const std::size_t c : chains[q]) {
      out.chainOf[c] = static_cast<int>(q);
      pieces.push_back(set.measured[c]);
      out.members[q].insert(out.members[q].end(), set.groups[c].begin(), set.groups[c].end());
    }
    std::sort(out.members[q].begin(), out.members[q].end());
    out.cracks[q] = linkCrack(set.scene, pieces, out.members[q], set.params);
  }
  return out;
}

// In cluster order, each distress is reported (numbered, its points labelled) or, classed intact,
// kept as rejected; a linked crack where its first piece was.
void reportAll(ClusterSet& set, LinkedCracks& linked, RutSegmentation& seg) {
  std::vector<std::uint8_t> reported(linked.cracks.size(), 0);
  int id = 0;
  const auto report = [&](Distress& d, std::span<const std::uint32_t> pts) {
    if (d.cls == DistressClass::Intact) {
      seg.rejected.push_back(std::move(d));
      return;
    }
    d.id = ++id;
    for (const std::uint32_t i : pts) seg.pointClass[i] = d.cls, seg.pointDistress[i] = d.id;
    seg.distresses.push_back(std::move(d));
  };
  for (std::size_t c = 0; c < set.size(); ++c) {
    if (set.groups[c].empty()) continue;
    if (linked.chainOf[c] < 0) {
      report(set.measured[c], set.groups[c]);
      continue;
    }
    const auto q = static_cast<std::size_t>(linked.chainOf[c]);
    if (!reported[q]) reported[q] = 1, report(linked.cracks[q], linked.members[q]);
  }
}

} // namespace

void measureClusters(const DistressScene& scene, std::span<const std::uint32_t> candidates,
                     std::span<const int> rawLabels, int clusters, const MeasureParams& params,
                     RutSegmentation& seg) {
  const std::vector<int> labels =
      joinAcrossHoles(*scene.raster, candidates, rawLabels, clusters, params.maxHole);
  const auto k = static_cast<std::size_t>(clusters);
  ClusterSet set{.scene = scene,
                 .params = params,
                 .groups = std::vector<std::vector<std::uint32_t>>(k),
                 .measured = std::vector<Distress>(k)};
  for (std::size_t j = 0; j < candidates.size(); ++j)
    if (labels[j] >= 0) set.groups[static_cast<std::size_t>(labels[j])].push_back(candidates[j]);
  set.measure(std::vector<std::uint8_t>(k, 1));
  joinPotholePieces(set);
  keepPotholesOwnPoints(set);
  growRuts(set);
  LinkedCracks linked = linkCracks(set);
  reportAll(set, linked, seg);
}

} // namespace pave::detail
