// Wavelet module: the 1D DWT against committed PyWavelets output (tests/data/wavelet_reference.txt,
// made by tests/data/make_wavelet_reference.py), and the 2D texture features against PyWavelets
// and against the brute-force definition of Figure 4.
#include "paths.hpp"
#include "pave/wavelet.hpp"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace {

using Reference = std::map<std::string, std::vector<double>>;

const Reference& reference() {
  static const Reference ref = [] {
    Reference r;
    std::ifstream in(std::string(PAVE_TEST_DATA) + "/wavelet_reference.txt");
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      std::istringstream fields(line);
      std::string key;
      std::size_t count = 0;
      fields >> key >> count;
      std::vector<double>& v = r[key];
      v.resize(count);
      for (double& x : v) fields >> x;
      if (!fields) ADD_FAILURE() << "reference record " << key << " is short";
    }
    return r;
  }();
  return ref;
}

const std::vector<double>& refValues(const std::string& key) {
  const auto it = reference().find(key);
  if (it == reference().end()) {
    ADD_FAILURE() << "no reference record " << key;
    static const std::vector<double> none;
    return none;
  }
  return it->second;
}

void expectNear(const std::vector<double>& actual, const std::vector<double>& expected, double tol,
                const std::string& what) {
  ASSERT_EQ(actual.size(), expected.size()) << what;
  double worst = 0;
  std::size_t at = 0;
  for (std::size_t i = 0; i < actual.size(); ++i)
    if (std::abs(actual[i] - expected[i]) > worst) worst = std::abs(actual[i] - expected[i]), at = i;
  EXPECT_LE(worst, tol) << what << " differs most at " << at;
}

pave::Mode modeOf(const std::string& name) {
  return name == "periodization" ? pave::Mode::Periodization : pave::Mode::Symmetric;
}

std::vector<std::string> split(const std::string& key) {
  std::vector<std::string> parts;
  std::istringstream s(key);
  for (std::string p; std::getline(s, p, '/');) parts.push_back(p);
  return parts;
}

pave::HeightGrid randomGrid(int rows, int cols, unsigned seed) {
  pave::HeightGrid g(0, 0, 0.001, rows, cols);
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0.0f, 0.0005f);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) g.at(r, c) = 0.00002f * static_cast<float>(c) + noise(rng); // m
  return g;
}

// Figure 4 by its definition: per-row MRA, per-column MRA of every row band, component (i, j) to
// level max(i, j); levels[k − 1] is a row-major image.
std::vector<std::vector<double>> bruteForceLevels(const pave::HeightGrid& g, const std::string& name, int L,
                                                  pave::Mode mode) {
  const pave::Wavelet w = pave::waveletByName(name);
  const std::size_t rows = static_cast<std::size_t>(g.rows), cols = static_cast<std::size_t>(g.cols);
  std::vector<std::vector<double>> rowBands(static_cast<std::size_t>(L + 1),
                                            std::vector<double>(rows * cols));
  for (std::size_t r = 0; r < rows; ++r) {
    const std::vector<double> row(g.z.begin() + static_cast<std::ptrdiff_t>(r * cols),
                                  g.z.begin() + static_cast<std::ptrdiff_t>((r + 1) * cols));
    const auto bands = pave::mra(row, w, L, mode);
    for (std::size_t i = 0; i <= static_cast<std::size_t>(L); ++i)
      for (std::size_t c = 0; c < cols; ++c) rowBands[i][r * cols + c] = bands[i][c];
  }
  std::vector<std::vector<double>> levels(static_cast<std::size_t>(L + 1),
                                          std::vector<double>(rows * cols, 0.0));
  for (std::size_t i = 0; i <= static_cast<std::size_t>(L); ++i)
    for (std::size_t c = 0; c < cols; ++c) {
      std::vector<double> column(rows);
      for (std::size_t r = 0; r < rows; ++r) column[r] = rowBands[i][r * cols + c];
      const auto bands = pave::mra(column, w, L, mode);
      for (std::size_t j = 0; j <= static_cast<std::size_t>(L); ++j)
        for (std::size_t r = 0; r < rows; ++r) levels[std::max(i, j)][r * cols + c] += bands[j][r];
    }
  return levels;
}

std::vector<double> plane(const pave::TextureFeatures& f, int k) {
  const auto p = f.plane(k);
  return {p.begin(), p.end()};
}

double energy(std::span<const float> v) {
  double e = 0;
  for (float x : v) e += static_cast<double>(x) * x;
  return e;
}

// ---------------------------------------------------------------- filters

TEST(Wavelet, DaubechiesFiltersMatchPyWavelets) {
  for (int order = 1; order <= 10; ++order) {
    const pave::Wavelet w = pave::daubechies(order);
    const std::string key = "filter/db" + std::to_string(order) + "/";
    EXPECT_EQ(w.length(), 2 * order);
    expectNear(w.decLo, refValues(key + "dec_lo"), 1e-16, key + "dec_lo");
    if (order == 2 || order == 4 || order == 6) {
      expectNear(w.decHi, refValues(key + "dec_hi"), 1e-16, key + "dec_hi");
      expectNear(w.recLo, refValues(key + "rec_lo"), 1e-16, key + "rec_lo");
      expectNear(w.recHi, refValues(key + "rec_hi"), 1e-16, key + "rec_hi");
    }
  }
  EXPECT_EQ(pave::waveletByName("haar").decLo, pave::daubechies(1).decLo);
  EXPECT_EQ(pave::waveletByName("db4").name, "db4");
}

TEST(Wavelet, DaubechiesFiltersAreOrthonormal) {
  for (int order = 1; order <= 10; ++order) {
    const auto& h = pave::daubechies(order).recLo;
    double sum = 0;
    for (double v : h) sum += v;
    EXPECT_NEAR(sum, std::numbers::sqrt2, 1e-14) << "db" << order;
    for (std::size_t shift = 0; shift < h.size(); shift += 2) {
      double dot = 0;
      for (std::size_t j = 0; j + shift < h.size(); ++j) dot += h[j] * h[j + shift];
      EXPECT_NEAR(dot, shift == 0 ? 1.0 : 0.0, 1e-14) << "db" << order << " shift " << shift;
    }
  }
}

TEST(Wavelet, UnknownWaveletNamesThrow) {
  EXPECT_THROW(pave::waveletByName("db11"), pave::Error);
  EXPECT_THROW(pave::waveletByName("db4x"), pave::Error);
  EXPECT_THROW(pave::waveletByName("sym4"), pave::Error);
  EXPECT_THROW(pave::daubechies(0), pave::Error);
}

// ---------------------------------------------------------------- 1D

TEST(Wavelet, DwtMaxLevelMatchesPyWavelets) {
  const auto& t = refValues("dwt_max_level");
  ASSERT_FALSE(t.empty());
  for (std::size_t i = 0; i + 2 < t.size(); i += 3)
    EXPECT_EQ(pave::dwtMaxLevel(static_cast<std::size_t>(t[i]), static_cast<int>(t[i + 1])),
              static_cast<int>(t[i + 2]))
        << "n " << t[i] << " filter " << t[i + 1];
}

TEST(Wavelet, WavedecMatchesPyWaveletsInBothModes) {
  int checked = 0;
  for (const auto& [key, values] : reference()) {
    const auto parts = split(key); // wavedec/n64/db4/symmetric/L3/a
    if (parts.size() != 6 || parts[0] != "wavedec" || parts[5] != "a") continue;
    const int L = std::stoi(parts[4].substr(1));
    const auto& x = refValues("signal/" + parts[1]);
    const pave::Wavelet w = pave::waveletByName(parts[2]);
    const pave::Mode mode = modeOf(parts[3]);
    // Max-level records were made with level=None, so dwtMaxLevel must pick the same L.
    const auto d = pave::wavedec(x, w, L, mode);
    ASSERT_EQ(d.levels(), L) << key;
    const std::string base = key.substr(0, key.size() - 1);
    expectNear(d.approx, values, 1e-10, key);
    for (int k = 1; k <= L; ++k)
      expectNear(d.details[static_cast<std::size_t>(k - 1)], refValues(base + "d" + std::to_string(k)), 1e-10,
                 base + "d" + std::to_string(k));
    ++checked;
  }
  EXPECT_GE(checked, 14);
  EXPECT_EQ(pave::wavedec(refValues("signal/n257"), pave::daubechies(4)).levels(), 5); // kMaxLevel
}

TEST(Wavelet, WaverecReconstructsEverySignalPerfectly) {
  for (const char* name : {"signal/n64", "signal/n100", "signal/n257"}) {
    const auto& x = refValues(name);
    for (int order = 1; order <= 10; ++order) {
      const pave::Wavelet w = pave::daubechies(order);
      for (const pave::Mode mode : {pave::Mode::Symmetric, pave::Mode::Periodization})
        for (int L = 0; L <= pave::dwtMaxLevel(x.size(), w.length()) + 2; ++L)
          expectNear(pave::waverec(pave::wavedec(x, w, L, mode), w), x, 1e-10,
                     std::string(name) + " " + w.name + " " + std::string(pave::modeName(mode)) + " L" +
                         std::to_string(L));
    }
  }
}

TEST(Wavelet, WaverecKeepsPyWaveletsLengthWhenTheSignalLengthIsUnknown) {
  for (const pave::Mode mode : {pave::Mode::Symmetric, pave::Mode::Periodization}) {
    auto d = pave::wavedec(refValues("signal/n257"), pave::daubechies(4), 5, mode);
    d.signalLength = 0;
    EXPECT_EQ(pave::waverec(d, pave::daubechies(4)).size(), 258u); // len(pywt.waverec(...)) for n = 257
  }
}

TEST(Wavelet, WaverecRejectsBandsOfAnotherDecomposition) {
  auto d = pave::wavedec(refValues("signal/n100"), pave::daubechies(4), 3);
  d.details[0].resize(10);
  EXPECT_THROW(pave::waverec(d, pave::daubechies(4)), pave::Error);
  EXPECT_THROW(pave::wavedec(std::vector<double>{}, pave::daubechies(4)), pave::Error);
  EXPECT_THROW(pave::wavedec(refValues("signal/n100"), pave::daubechies(4), -2), pave::Error);
}

TEST(Wavelet, MraMatchesPyWaveletsAndSumsToSignal) {
  const auto& x = refValues("signal/n64");
  for (const char* modeName : {"symmetric", "periodization"}) {
    const auto bands = pave::mra(x, pave::daubechies(4), 3, modeOf(modeName));
    ASSERT_EQ(bands.size(), 4u);
    const std::string key = std::string("mra/n64/db4/") + modeName + "/L3/";
    for (int k = 1; k <= 3; ++k)
      expectNear(bands[static_cast<std::size_t>(k - 1)], refValues(key + "d" + std::to_string(k)), 1e-10,
                 key + "d" + std::to_string(k));
    expectNear(bands[3], refValues(key + "a"), 1e-10, key + "a");
    std::vector<double> sum(x.size(), 0.0);
    for (const auto& b : bands)
      for (std::size_t i = 0; i < x.size(); ++i) sum[i] += b[i];
    expectNear(sum, x, 1e-12, key + " sum");
  }
}

TEST(Wavelet, MraPutsASinusoidInItsOctave) {
  // Detail level k passes periods of about 2^k to 2^(k+1) samples: a period of 12 is level 3.
  std::vector<double> x(512);
  for (std::size_t t = 0; t < x.size(); ++t)
    x[t] = std::sin(2 * std::numbers::pi * static_cast<double>(t) / 12.0);
  const auto bands = pave::mra(x, pave::daubechies(4), 6);
  std::vector<double> e(bands.size(), 0.0);
  for (std::size_t k = 0; k < bands.size(); ++k)
    for (std::size_t t = 64; t < 448; ++t) e[k] += bands[k][t] * bands[k][t]; // away from the ends
  double total = 0;
  for (double v : e) total += v;
  EXPECT_GT(e[2] / total, 0.8) << "level 3";
  for (std::size_t k : {0u, 4u, 5u, 6u}) EXPECT_LT(e[k] / total, 0.02) << "level " << k + 1;
}

// ---------------------------------------------------------------- 2D texture features

TEST(Wavelet, TextureFeaturesMatchPyWaveletsBruteForce) {
  const auto& shape = refValues("texture/g14x18/shape");
  const auto& z = refValues("texture/g14x18/grid");
  ASSERT_EQ(shape.size(), 2u);
  pave::HeightGrid g(0, 0, 0.001, static_cast<int>(shape[0]), static_cast<int>(shape[1]));
  ASSERT_EQ(z.size(), g.z.size());
  for (std::size_t i = 0; i < z.size(); ++i) g.z[i] = static_cast<float>(z[i]); // exact: multiples of 1/256
  for (const char* wavelet : {"db2", "db4"}) {
    pave::TextureParams p;
    p.wavelet = wavelet;
    p.levels = 2;
    p.pastMaxLevel = true; // db4 allows one level on 14 × 18
    const auto f = pave::textureFeatures(g, p);
    ASSERT_EQ(f.levels, 2);
    const std::string key = std::string("texture/g14x18/") + wavelet + "/symmetric/L2/level";
    for (int k = 1; k <= 3; ++k)
      expectNear(plane(f, k - 1), refValues(key + std::to_string(k)), 2e-6, key + std::to_string(k));
  }
}

TEST(Wavelet, TextureFeaturesEqualTheBruteForceDefinition) {
  const pave::HeightGrid g = randomGrid(37, 61, 7); // odd sizes, rows != cols
  for (const pave::Mode mode : {pave::Mode::Symmetric, pave::Mode::Periodization})
    for (const int L : {2, 4}) {
      pave::TextureParams p;
      p.levels = L;
      p.mode = mode;
      p.pastMaxLevel = true;
      const auto f = pave::textureFeatures(g, p);
      ASSERT_EQ(f.features(), L + 1);
      const auto expected = bruteForceLevels(g, "db4", L, mode);
      for (int k = 0; k <= L; ++k)
        expectNear(plane(f, k), expected[static_cast<std::size_t>(k)], 1e-8,
                   std::string(pave::modeName(mode)) + " L" + std::to_string(L) + " level " +
                       std::to_string(k + 1));
    }
}

TEST(Wavelet, TextureLevelsSumToTheGrid) {
  const pave::HeightGrid g = randomGrid(96, 130, 11);
  const auto f = pave::textureFeatures(g, {.wavelet = "db4", .levels = 3});
  ASSERT_EQ(f.levels, 3);
  double worst = 0;
  for (int r = 0; r < g.rows; ++r)
    for (int c = 0; c < g.cols; ++c) {
      double sum = 0;
      for (float v : f.cell(r, c)) sum += v;
      worst = std::max(worst, std::abs(sum - g.at(r, c)));
    }
  EXPECT_LT(worst, 1e-8); // m; float round-off of the per-level values
}

TEST(Wavelet, TextureOfAProductSinusoidLandsInItsLevel) {
  // sin(2πx/12)·sin(2πy/12) is component (3, 3): level 3. Measured away from the borders.
  pave::HeightGrid g(0, 0, 0.001, 128, 160);
  for (int r = 0; r < g.rows; ++r)
    for (int c = 0; c < g.cols; ++c)
      g.at(r, c) = static_cast<float>(0.001 * std::sin(2 * std::numbers::pi * c / 12.0) *
                                      std::sin(2 * std::numbers::pi * r / 12.0));
  const auto f = pave::textureFeatures(g, {.levels = 4});
  ASSERT_EQ(f.levels, 4);
  std::vector<double> e(5, 0.0);
  for (int k = 0; k < 5; ++k)
    for (int r = 32; r < 96; ++r)
      for (int c = 32; c < 128; ++c) e[static_cast<std::size_t>(k)] += std::pow(f.at(r, c, k), 2);
  const double total = e[0] + e[1] + e[2] + e[3] + e[4];
  EXPECT_GT(e[2] / total, 0.8);
  EXPECT_LT(e[0] / total, 0.02);
  EXPECT_LT(e[4] / total, 0.02);
}

TEST(Wavelet, TextureConstantAlongOneAxisIsResidual) {
  // Figure 4's grouping: component (3, L+1) of a corrugation constant along y is level L+1.
  pave::HeightGrid g(0, 0, 0.001, 64, 96);
  for (int r = 0; r < g.rows; ++r)
    for (int c = 0; c < g.cols; ++c)
      g.at(r, c) = static_cast<float>(0.001 * std::sin(2 * std::numbers::pi * c / 12.0));
  const auto f = pave::textureFeatures(g, {.levels = 3});
  ASSERT_EQ(f.levels, 3);
  EXPECT_GT(energy(f.plane(3)), 1e6 * (energy(f.plane(0)) + energy(f.plane(1)) + energy(f.plane(2))));
}

TEST(Wavelet, SmallGridGetsFewerLevelsAndANote) {
  const pave::HeightGrid g = randomGrid(40, 56, 3);
  const auto f = pave::textureFeatures(g); // db4, 8 levels asked
  EXPECT_EQ(f.requestedLevels, 8);
  EXPECT_EQ(f.maxLevelRows, 2); // floor(log2(40 / 7))
  EXPECT_EQ(f.maxLevelCols, 3); // floor(log2(56 / 7))
  EXPECT_EQ(f.levels, 2);
  EXPECT_EQ(f.features(), 3);
  EXPECT_EQ(f.values.size(), 3u * 40 * 56);
  EXPECT_NE(f.note.find("8 requested"), std::string::npos) << f.note;

  const auto past = pave::textureFeatures(g, {.levels = 4, .pastMaxLevel = true});
  EXPECT_EQ(past.levels, 4);
  EXPECT_NE(past.note.find("levels 3..4"), std::string::npos) << past.note;

  EXPECT_TRUE(pave::textureFeatures(randomGrid(64, 64, 3), {.levels = 3}).note.empty());
  const auto none = pave::textureFeatures(randomGrid(5, 9, 3)); // shorter than the filter
  EXPECT_EQ(none.levels, 0);
  EXPECT_EQ(none.features(), 1);
}

TEST(Wavelet, TextureRejectsEmptyCellsAndBadParams) {
  pave::HeightGrid g = randomGrid(32, 32, 5);
  g.at(4, 7) = std::numeric_limits<float>::quiet_NaN();
  try {
    pave::textureFeatures(g);
    FAIL() << "no error for an empty cell";
  } catch (const pave::Error& e) {
    EXPECT_EQ(e.place(), "cell (4, 7)");
    EXPECT_NE(std::string(e.what()).find("1 of 1024 cells are empty"), std::string::npos) << e.what();
  }
  g.at(4, 7) = 0;
  EXPECT_THROW(pave::textureFeatures(g, {.wavelet = "coif2"}), pave::Error);
  EXPECT_THROW(pave::textureFeatures(g, {.levels = -1}), pave::Error);
  EXPECT_TRUE(pave::textureFeatures(pave::HeightGrid{}).values.empty());
}

TEST(Wavelet, TextureDoesNotDependOnThreadCount) {
  const pave::HeightGrid g = randomGrid(150, 333, 9);
  const auto many = pave::textureFeatures(g, {.levels = 4});
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  const auto single = pave::textureFeatures(g, {.levels = 4});
  EXPECT_EQ(many.values, single.values);
}

// A pavement-like surface: value noise at 2..32 cells with amplitude growing with scale, a rut
// along y, a tilt and a bump; heights in m on 1 mm cells.
pave::HeightGrid pavementGrid(int rows, int cols, unsigned seed) {
  pave::HeightGrid g(0, 0, 0.001, rows, cols);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<double> z(g.z.size(), 0.0);
  for (int scale = 2; scale <= 32; scale *= 2) {
    const int lr = rows / scale + 2, lc = cols / scale + 2;
    std::vector<double> lattice(static_cast<std::size_t>(lr * lc));
    for (double& v : lattice) v = u(rng);
    const double amplitude = 0.0001 * std::pow(scale, 0.7);
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) {
        const double fr = static_cast<double>(r) / scale, fc = static_cast<double>(c) / scale;
        const int r0 = static_cast<int>(fr), c0 = static_cast<int>(fc);
        const double ar = fr - r0, ac = fc - c0;
        auto at = [&](int i, int j) { return lattice[static_cast<std::size_t>(i * lc + j)]; };
        z[static_cast<std::size_t>(r * cols + c)] +=
            amplitude * ((1 - ar) * ((1 - ac) * at(r0, c0) + ac * at(r0, c0 + 1)) +
                         ar * ((1 - ac) * at(r0 + 1, c0) + ac * at(r0 + 1, c0 + 1)));
      }
  }
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const double x = g.cellCentre(r, c).x(), y = g.cellCentre(r, c).y();
      const double surface = z[static_cast<std::size_t>(r * cols + c)] -
                             0.01 * std::exp(-std::pow((x - 0.2) / 0.05, 2)) + 0.01 * x + 0.004 * y +
                             0.003 * std::exp(-(std::pow(x - 0.25, 2) + std::pow(y - 0.2, 2)) / 0.003);
      g.at(r, c) = static_cast<float>(surface);
    }
  return g;
}

TEST(Wavelet, SymmetricModeKeepsFeaturesNearFrameBordersCloserToTheTruth) {
  // The features of a frame cut from a larger surface against those of the same cells in the
  // whole surface (the truth): detail levels 2..4 at 4..8 cells from the frame's border, where
  // the boundary mode matters (level 1 is alike in both modes; see TextureParams::mode).
  const pave::HeightGrid whole = pavementGrid(320, 320, 17);
  const int r0 = 96, c0 = 80, rows = 160, cols = 192, L = 4;
  pave::HeightGrid frame(0, 0, 0.001, rows, cols);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) frame.at(r, c) = whole.at(r0 + r, c0 + c);
  auto borderError = [&](pave::Mode mode) {
    const auto truth = pave::textureFeatures(whole, {.levels = L, .mode = mode});
    const auto f = pave::textureFeatures(frame, {.levels = L, .mode = mode});
    double err = 0, sig = 0;
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) {
        const int d = std::min({r, c, rows - 1 - r, cols - 1 - c});
        if (d < 4 || d >= 8) continue;
        for (int k = 1; k < L; ++k) {
          err += std::pow(f.at(r, c, k) - truth.at(r0 + r, c0 + c, k), 2);
          sig += std::pow(truth.at(r0 + r, c0 + c, k), 2);
        }
      }
    return std::sqrt(err / sig);
  };
  const double symmetric = borderError(pave::Mode::Symmetric);
  const double periodization = borderError(pave::Mode::Periodization);
  EXPECT_LT(symmetric, 0.8 * periodization)
      << "relative rms error: symmetric " << symmetric << ", periodization " << periodization;
  EXPECT_GT(symmetric, 0.01); // the border does matter
}

} // namespace
