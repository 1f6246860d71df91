// MANIFEST (CONTRACT.md, Batch): the survey units of a batch.
#include "pave/batch.hpp"

#include <nlohmann/json.hpp>

#include <fstream>
#include <set>
#include <sstream>

namespace pave {

namespace {

[[noreturn]] void bad(const std::filesystem::path& file, const std::string& place, const std::string& why) {
  throw Error("batch", file.string(), place, why);
}

// A unit's id names its folder: a plain name, no separator, not . or .., not hidden.
bool plainName(const std::string& id) {
  if (id.empty() || id == "." || id == ".." || id.front() == '.') return false;
  for (const char c : id)
    if (c == '/' || c == '\\' || static_cast<unsigned char>(c) < 0x20) return false;
  return true;
}

std::filesystem::path resolve(const std::filesystem::path& base, const std::string& path) {
  const std::filesystem::path p(path);
  return p.is_absolute() ? p : (base / p).lexically_normal();
}

} // namespace

Manifest readManifest(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) bad(file, {}, "cannot open the manifest");
  std::stringstream text;
  text << in.rdbuf();
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text.str());
  } catch (const nlohmann::json::parse_error& e) {
    bad(file, "byte " + std::to_string(e.byte), "not JSON");
  }
  if (!j.is_object() || !j.contains("units") || !j["units"].is_array())
    bad(file, "units", "a manifest is an object with an array \"units\"");
  Manifest m;
  m.file = file;
  const std::filesystem::path base = file.parent_path();
  std::set<std::string> ids;
  for (std::size_t k = 0; k < j["units"].size(); ++k) {
    const nlohmann::json& u = j["units"][k];
    const std::string place = "units[" + std::to_string(k) + "]";
    if (!u.is_object()) bad(file, place, "a unit is an object");
    BatchUnit unit;
    if (!u.contains("id") || !u["id"].is_string()) bad(file, place + ".id", "a unit has a string id");
    unit.id = u["id"].get<std::string>();
    if (!plainName(unit.id)) bad(file, place + ".id", "\"" + unit.id + "\" is no folder name");
    if (!ids.insert(unit.id).second)
      bad(file, place + ".id", "\"" + unit.id + "\" is a second unit of that id");
    const bool frames = u.contains("frames"), cloud = u.contains("cloud");
    if (frames == cloud) bad(file, place, "a unit has \"frames\" (a sweep) or \"cloud\", one of them");
    if (frames) {
      if (!u["frames"].is_array() || u["frames"].empty())
        bad(file, place + ".frames", "frames is a list of files, in sweep order");
      for (std::size_t f = 0; f < u["frames"].size(); ++f) {
        if (!u["frames"][f].is_string())
          bad(file, place + ".frames[" + std::to_string(f) + "]", "a frame is a file name");
        unit.frames.push_back(resolve(base, u["frames"][f].get<std::string>()));
      }
    } else {
      if (!u["cloud"].is_string()) bad(file, place + ".cloud", "cloud is a file name");
      unit.cloud = resolve(base, u["cloud"].get<std::string>());
    }
    if (u.contains("chainage_m")) {
      if (!u["chainage_m"].is_number()) bad(file, place + ".chainage_m", "chainage_m is a number (m)");
      unit.chainage = u["chainage_m"].get<double>();
    }
    if (u.contains("lane")) {
      if (!u["lane"].is_string()) bad(file, place + ".lane", "lane is a string");
      unit.lane = u["lane"].get<std::string>();
    }
    nlohmann::json extra = nlohmann::json::object();
    for (const auto& [key, value] : u.items())
      if (key != "id" && key != "frames" && key != "cloud" && key != "chainage_m" && key != "lane")
        extra[key] = value;
    unit.extra = extra.dump();
    m.units.push_back(std::move(unit));
  }
  return m;
}

} // namespace pave
