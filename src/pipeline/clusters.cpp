// Every cluster measured and classed in parallel, pieces of one pothole or one crack joined, the
// points labelled.
#include "clusters.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>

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

} // namespace

void measureClusters(const DistressScene& scene, std::span<const std::uint32_t> candidates,
                     std::span<const int> rawLabels, int clusters, const MeasureParams& params,
                     RutSegmentation& seg) {
  const DepthRaster& R = *scene.raster;
  const std::vector<int> labels = joinAcrossHoles(R, candidates, rawLabels, clusters, params.maxHole);
  const auto k = static_cast<std::size_t>(clusters);
  std::vector<std::vector<std::uint32_t>> groups(k);
  for (std::size_t j = 0; j < candidates.size(); ++j)
    if (labels[j] >= 0) groups[static_cast<std::size_t>(labels[j])].push_back(candidates[j]);
  std::vector<Distress> measured(k);
  const auto measureAll = [&](const std::vector<std::uint8_t>& which) {
    tbb::parallel_for(std::size_t{0}, k, [&](std::size_t c) {
      if (groups[c].empty() || !which[c]) return;
      measured[c] = measureDistress(scene, groups[c], params);
      measured[c].cluster = static_cast<int>(c);
    });
  };
  measureAll(std::vector<std::uint8_t>(k, 1));

  // Pieces of one pothole joined, measured again; then each pothole keeps its own points: the hole
  // and its walls, not the shallower ground DBSCAN joined to it (ravelled, settled).
  {
    const std::vector<int> into = potholeFragments(R, groups, measured, params.pothole);
    std::vector<std::uint8_t> again(k, 0);
    for (std::size_t c = 0; c < k; ++c)
      if (into[c] >= 0) {
        auto& g = groups[static_cast<std::size_t>(into[c])];
        g.insert(g.end(), groups[c].begin(), groups[c].end());
        groups[c].clear();
        again[static_cast<std::size_t>(into[c])] = 1;
      }
    for (std::size_t c = 0; c < k; ++c)
      if (again[c]) std::sort(groups[c].begin(), groups[c].end());
    measureAll(again);
    std::fill(again.begin(), again.end(), 0);
    for (std::size_t c = 0; c < k; ++c) {
      if (groups[c].empty() || measured[c].cls != DistressClass::Pothole) continue;
      std::vector<std::uint32_t> own = potholePoints(scene, groups[c], measured[c]);
      if (own.size() < groups[c].size() && !own.empty()) groups[c] = std::move(own), again[c] = 1;
    }
    measureAll(again);
    // Each rut to where it ends, at the extent depth.
    std::fill(again.begin(), again.end(), 0);
    for (std::size_t c = 0; c < k; ++c) {
      if (groups[c].empty() || measured[c].cls != DistressClass::Rut) continue;
      std::vector<std::uint32_t> own = rutPoints(scene, groups[c], params.rut.extentReach);
      if (own.size() > groups[c].size()) groups[c] = std::move(own), again[c] = 1;
    }
    // Its points grow to the extent depth; its length stays where its middle's depth ends (rutLength),
    // which the few centimetres of taper the growth reaches at its ends would lengthen.
    std::vector<double> length(k);
    for (std::size_t c = 0; c < k; ++c) length[c] = measured[c].length;
    measureAll(again);
    for (std::size_t c = 0; c < k; ++c)
      if (again[c] && measured[c].cls == DistressClass::Rut) {
        Distress& d = measured[c];
        d.length = std::min(d.length, length[c]);
        d.width = d.length > 0 ? d.area / d.length : 0.0;
      }
  }

  // Crack pieces: each chain is measured as one crack, reported where its first piece was.
  std::vector<int> chainOf(k, -1);
  const std::vector<std::vector<std::size_t>> chains = crackChains(measured, scene, params.crack);
  std::vector<Distress> linked(chains.size());
  std::vector<std::vector<std::uint32_t>> linkedMembers(chains.size());
  for (std::size_t q = 0; q < chains.size(); ++q) {
    std::vector<Distress> pieces;
    for (const std::size_t c : chains[q]) {
      chainOf[c] = static_cast<int>(q);
      pieces.push_back(measured[c]);
      linkedMembers[q].insert(linkedMembers[q].end(), groups[c].begin(), groups[c].end());
    }
    std::sort(linkedMembers[q].begin(), linkedMembers[q].end());
    linked[q] = linkCrack(scene, pieces, linkedMembers[q], params);
  }
  std::vector<std::uint8_t> reported(chains.size(), 0);
  int id = 0;
  // A distress is reported (numbered, its points labelled) or, classed intact, kept as rejected.
  const auto report = [&](Distress& d, std::span<const std::uint32_t> pts) {
    if (d.cls == DistressClass::Intact) {
      seg.rejected.push_back(std::move(d));
      return;
    }
    d.id = ++id;
    for (const std::uint32_t i : pts) seg.pointClass[i] = d.cls, seg.pointDistress[i] = d.id;
    seg.distresses.push_back(std::move(d));
  };
  for (std::size_t c = 0; c < k; ++c) {
    if (groups[c].empty()) continue;
    if (chainOf[c] < 0) {
      report(measured[c], groups[c]);
      continue;
    }
    const auto q = static_cast<std::size_t>(chainOf[c]);
    if (!reported[q]) reported[q] = 1, report(linked[q], linkedMembers[q]);
  }
}

} // namespace pave::detail
