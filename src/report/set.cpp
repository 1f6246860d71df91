// The whole report set: every file made in memory, then each written atomically.
#include "pave/io.hpp"
#include "pave/report.hpp"

#include <algorithm>

namespace pave {

namespace {

constexpr const char* kLabels = "labels.ply";

} // namespace

std::vector<std::string> reportSetFiles(const ReportSetParams& p) {
  std::vector<std::string> files{"report.json"};
  if (p.labels) files.push_back(kLabels);
  for (const char* f :
       {"distresses.csv", "profiles.csv", "intervals.csv", "distresses.geojson", "distresses.gpkg",
        "height.tif", "depth.tif", "height.png", "depth.png", "profiles.png", "report.html"})
    files.push_back(f);
  return files;
}

std::vector<std::filesystem::path>
writeReportSet(const std::filesystem::path& dir, const PointCloud& input, const Detection& d,
               const std::string& inputName, const ReportSetParams& p,
               const std::function<void(std::size_t, std::size_t)>& progress) {
  const std::vector<IntervalSummary> intervals = intervalSummaries(d, p.interval);
  const ReportGrids grids = reportGrids(input, d);
  // A levelled camera frame is not in the input's CRS (it has none): the rasters carry none either.
  const Crs crs = grids.levelled ? Crs{} : input.crs;
  const ReportPictures pictures{heightMapPng(grids, d), depthMapPng(grids, d), profilesPng(d)};
  std::vector<std::pair<std::string, std::string>> files{
      {"report.json", reportJson(input, d, inputName)},
      {"distresses.csv", distressesCsv(d)},
      {"profiles.csv", profilesCsv(d)},
      {"intervals.csv", intervalsCsv(intervals)},
      {"distresses.geojson", distressesGeoJson(input, d)},
      {"distresses.gpkg", distressesGeoPackage(input, d)},
      {"height.tif", gridGeoTiff(grids.height, crs, "height, m")},
      {"depth.tif", gridGeoTiff(grids.depth, crs, "depth below the reference surface, m (positive down)")},
      {"height.png", pictures.heightMap},
      {"depth.png", pictures.depthMap},
      {"profiles.png", pictures.profiles},
      {"report.html", reportHtml(input, d, inputName, intervals, pictures)}};
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw Error("report", dir.string(), {}, "cannot create the directory: " + ec.message());
  const std::vector<std::string> names = reportSetFiles(p);
  std::vector<std::filesystem::path> written;
  for (const std::string& name : names) {
    const std::filesystem::path file = dir / name;
    if (name == kLabels) {
      writeLabels(file, input, d);
    } else {
      const auto it =
          std::find_if(files.begin(), files.end(), [&](const auto& f) { return f.first == name; });
      writeAtomically(file, [&](std::ostream& out) {
        out.write(it->second.data(), static_cast<std::streamsize>(it->second.size()));
      });
    }
    written.push_back(file);
    if (progress) progress(written.size(), names.size());
  }
  return written;
}

} // namespace pave
