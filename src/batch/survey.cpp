// One sweep's survey: stitch, detect in every section, the report sets (`pavecloud survey`, and a
// batch's sweep units).
#include "pave/batch.hpp"

namespace pave {

namespace {

// Section k (from 0) goes to DIR/section.ply with its reports in DIR, or to DIR/section-(k+1).ply
// with its reports in DIR/section-(k+1)/.
std::filesystem::path reportDir(const std::filesystem::path& dir, std::size_t k) {
  return k == 0 ? dir : dir / std::filesystem::path(sectionFile("section", k));
}

} // namespace

SurveyParams::SurveyParams() { detect.method = DetectMethod::RansacDbscan; }

SweepSurvey surveySweep(std::vector<PointCloud>&& frames, const std::vector<std::string>& frameFiles,
                        const std::filesystem::path& dir, const SurveyParams& params,
                        const std::function<void(double, const std::string&)>& progress) {
  namespace fs = std::filesystem;
  const auto show = [&](double f, const std::string& what) {
    if (progress) progress(f, what);
  };
  show(0.1, "stitching " + std::to_string(frames.size()) + " frames");
  const Stitched s = stitchFrames(std::move(frames), params.stitch);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw Error("survey", dir.string(), {}, "cannot create the directory: " + ec.message());
  SweepSurvey out;
  out.pairs = s.pairs;
  const std::string first = (dir / "section.ply").string();
  for (std::size_t k = 0; k < s.sections.size(); ++k) {
    out.sectionFiles.push_back(sectionFile(first, k));
    out.reportDirs.push_back(reportDir(dir, k));
  }
  show(0.5, "writing the section");
  for (std::size_t k = 0; k < s.sections.size(); ++k)
    writePly(s.sections[k].cloud, out.sectionFiles[k], {.coordinates = ScalarType::Float32});
  writePoses(dir / "poses.json", frameFiles, out.sectionFiles, s);
  out.files = s.sections.size() + 1;
  const double share = 0.45 / static_cast<double>(s.sections.size());
  for (std::size_t k = 0; k < s.sections.size(); ++k) {
    const double base = 0.55 + share * static_cast<double>(k);
    show(base, "detecting in " + fs::path(out.sectionFiles[k]).stem().string());
    Detection d;
    try {
      d = detectDistresses(s.sections[k].cloud, params.detect);
    } catch (const Error& e) {
      throw Error(e.stage(), out.sectionFiles[k], e.place(), e.message());
    }
    out.distresses.insert(out.distresses.end(), d.segmentation.distresses.begin(),
                          d.segmentation.distresses.end());
    out.sectionLengths.push_back(laneLength(d));
    show(base + 0.4 * share, "making the reports");
    ReportSetParams report = params.report;
    report.interval = params.detect.summary.interval;
    out.files +=
        writeReportSet(out.reportDirs[k], s.sections[k].cloud, d, out.sectionFiles[k], report,
                       [&](std::size_t done, std::size_t total) {
                         show(base + share * (0.5 + 0.5 * double(done) / double(total)), "writing reports");
                       })
            .size();
  }
  return out;
}

} // namespace pave
