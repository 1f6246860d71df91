#include "pave/io.hpp"
#include "pave/report.hpp"

#include <nlohmann/json.hpp>

#include <fstream>

namespace pave {

namespace {

nlohmann::json matrixJson(const RigidTransform& T) {
  nlohmann::json m = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) {
    nlohmann::json row = nlohmann::json::array();
    for (int c = 0; c < 4; ++c) row.push_back(T.matrix()(r, c));
    m.push_back(row);
  }
  return m;
}

} // namespace

std::string sectionFile(const std::string& output, std::size_t k) {
  if (k == 0) return output;
  const std::filesystem::path p(output);
  return (p.parent_path() / (p.stem().string() + "-" + std::to_string(k + 1) + p.extension().string()))
      .string();
}

void writePoses(const std::filesystem::path& file, const std::vector<std::string>& frameFiles,
                const std::vector<std::string>& sectionFiles, const Stitched& s) {
  nlohmann::json j;
  j["schema"] = "pavecloud.poses/1";
  nlohmann::json frames = nlohmann::json::array();
  for (std::size_t i = 0; i < s.poses.size(); ++i) {
    nlohmann::json f;
    f["file"] = i < frameFiles.size() ? frameFiles[i] : "";
    f["transform"] = matrixJson(s.poses[i]);
    f["section"] = s.sectionOf[i];
    f["tilt_deg"] = s.levelling[i].tilt * 180.0 / 3.14159265358979323846;
    if (i > 0) {
      const PairRegistration& p = s.pairs[i];
      f["registered"] = p.registered;
      if (!p.registered) f["reason"] = p.reason;
      if (p.coarse != CoarseMethod::None) f["coarse"] = std::string(coarseMethodName(p.coarse));
      if (p.coarse == CoarseMethod::Correlation) f["correlation"] = p.correlation;
      f["matches"] = p.matches;
      f["inliers"] = p.inliers;
      f["coarse_rms_m"] = p.coarseRms;
      f["icp_rms_m"] = p.icpRms;
      f["overlap"] = p.overlap;
    }
    frames.push_back(f);
  }
  j["frames"] = frames;
  nlohmann::json sections = nlohmann::json::array();
  for (std::size_t k = 0; k < s.sections.size(); ++k)
    sections.push_back({{"file", k < sectionFiles.size() ? sectionFiles[k] : ""},
                        {"frames", s.sections[k].frames},
                        {"points", s.sections[k].cloud.size()}});
  j["sections"] = sections;
  j["timing_s"] = {{"level", s.times.level}, {"raster", s.times.raster}, {"features", s.times.features},
                   {"match", s.times.match}, {"ransac", s.times.ransac}, {"correlation", s.times.correlation},
                   {"icp", s.times.icp},     {"merge", s.times.merge},   {"total", s.times.total()}};
  j["notes"] = s.notes;
  const std::string text = j.dump(2) + "\n";
  writeAtomically(file, [&](std::ostream& out) { out << text; });
}

PosesFile readPosesFile(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw Error("poses", file.string(), {}, "cannot open");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    throw Error("poses", file.string(), "byte " + std::to_string(e.byte), "not JSON");
  }
  if (!j.contains("frames") || !j["frames"].is_array())
    throw Error("poses", file.string(), {}, "no \"frames\" array");
  PosesFile out;
  const nlohmann::json& frames = j["frames"];
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const auto& m = frames[i]["transform"];
    const std::string place = "frames[" + std::to_string(i) + "].transform";
    if (!m.is_array() || m.size() != 4) throw Error("poses", file.string(), place, "not a 4 × 4 matrix");
    RigidTransform T = RigidTransform::Identity();
    for (int r = 0; r < 4; ++r) {
      if (!m[r].is_array() || m[r].size() != 4)
        throw Error("poses", file.string(), place, "not a 4 × 4 matrix");
      for (int c = 0; c < 4; ++c) {
        if (!m[r][c].is_number()) throw Error("poses", file.string(), place, "not a number");
        T.matrix()(r, c) = m[r][c].get<double>();
      }
    }
    out.transforms.push_back(T);
  }
  bool haveSections = true;
  for (const auto& f : frames)
    haveSections = haveSections && f.contains("section") && f["section"].is_number_integer();
  int section = 0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const auto& f = frames[i];
    std::string name = f.contains("file") && f["file"].is_string() ? f["file"].get<std::string>() : "";
    if (!name.empty() && std::filesystem::path(name).is_relative() && !std::filesystem::exists(name) &&
        std::filesystem::exists(file.parent_path() / name))
      name = (file.parent_path() / name).string();
    out.files.push_back(name);
    if (haveSections) {
      out.sectionOf.push_back(f["section"].get<int>());
    } else {
      if (i > 0 && f.contains("registered") && f["registered"].is_boolean() && !f["registered"].get<bool>())
        ++section;
      out.sectionOf.push_back(section);
    }
  }
  return out;
}

std::vector<RigidTransform> readPoses(const std::filesystem::path& file) {
  return readPosesFile(file).transforms;
}

} // namespace pave
