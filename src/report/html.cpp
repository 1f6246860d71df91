// The self-contained HTML report: the run, the pictures as data URIs, the tables; no network.
#include "frame.hpp"
#include "pave/report.hpp"

#include <fmt/format.h>

#include <cmath>

namespace pave {

namespace {

std::string base64(const std::string& bytes) {
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    const std::size_t n = std::min<std::size_t>(3, bytes.size() - i);
    std::uint32_t v = 0;
    for (std::size_t k = 0; k < 3; ++k) v = v << 8 | (k < n ? static_cast<unsigned char>(bytes[i + k]) : 0u);
    for (std::size_t k = 0; k < 4; ++k) out += k <= n ? kAlphabet[(v >> (18 - 6 * k)) & 63] : '=';
  }
  return out;
}

std::string escape(std::string_view s) {
  std::string out;
  for (char c : s) switch (c) {
    case '&': out += "&amp;"; break;
    case '<': out += "&lt;"; break;
    case '>': out += "&gt;"; break;
    case '"': out += "&quot;"; break;
    default: out += c;
    }
  return out;
}

// A number with `digits` decimals after scaling (1e3: m → mm); "–" when not measured.
std::string num(double v, int digits, double scale = 1) {
  if (!std::isfinite(v)) return "&ndash;";
  return fmt::format("{:.{}f}", v * scale, digits);
}

std::string td(const std::string& s) { return "<td>" + s + "</td>"; }

std::string figure(const std::string& png, const std::string& alt, const std::string& caption) {
  return "<figure><img alt=\"" + escape(alt) + "\" src=\"data:image/png;base64," + base64(png) +
         "\"><figcaption>" + caption + "</figcaption></figure>\n";
}

constexpr const char* kStyle = R"(body{font-family:sans-serif;margin:2em;color:#222;max-width:1250px}
h1{font-size:1.6em}h2{font-size:1.25em;margin-top:1.6em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;font-size:.9em}td,th{border:1px solid #ccc;padding:3px 7px;text-align:right}
th{background:#f0f0f0}td:first-child,th:first-child{text-align:left}.meta td{text-align:left}
.sev-high{background:#f8c9c9}.sev-moderate{background:#fbe3b8}.sev-low{background:#fdf6d0}
figure{margin:1em 0}img{max-width:100%;border:1px solid #ddd}figcaption{font-size:.9em;color:#555}
#page-check{font-size:.8em;color:#777})";

// Collects script errors from the start, and says at load whether every picture decoded.
constexpr const char* kCheckHead =
    R"(<script>window.paveErrors=[];window.addEventListener('error',function(e){window.paveErrors.push(String(e.message||e.type));},true);</script>)";
constexpr const char* kCheckBody = R"(<script>window.addEventListener('load',function(){
var imgs=document.images,ok=0;for(var i=0;i<imgs.length;i++){if(imgs[i].complete&&imgs[i].naturalWidth>0)ok++;}
var p=document.getElementById('page-check');p.setAttribute('data-images',imgs.length);p.setAttribute('data-images-ok',ok);
p.setAttribute('data-errors',window.paveErrors.length);
p.textContent='Page check: '+ok+' of '+imgs.length+' pictures shown, '+window.paveErrors.length+' script errors.';});</script>)";

// The run: input, CRS, method, orientation, reference surface, counts and time.
std::string runTable(const PointCloud& input, const Detection& d, const std::string& inputName) {
  const RutSegmentation& s = d.segmentation;
  const std::string crs = input.crs.epsg      ? "EPSG:" + std::to_string(input.crs.epsg)
                          : input.crs.known() ? "WKT (see REPORT.json)"
                                              : "none (local coordinates)";
  std::string h = "<h1>Pavement distress report</h1>\n<table class=\"meta\">";
  const auto meta = [&](const char* key, const std::string& value) {
    h += "<tr><th>" + std::string(key) + "</th><td>" + value + "</td></tr>";
  };
  meta("input", escape(inputName));
  meta("points", std::to_string(input.size()));
  meta("CRS", escape(crs));
  meta("method", escape(std::string(detectMethodName(d.method))));
  meta("orientation", escape(d.orientationNote));
  meta("reference surface", s.reference.inliers == 0
                                ? std::string("none for the whole cloud (each distress against its own)")
                                : std::string(surfaceModelName(s.reference.model)) + ", residual RMS " +
                                      num(s.reference.residualRms, 2, 1e3) + " mm");
  meta("distresses", std::to_string(s.distresses.size()));
  meta("time", num(d.timings.total(), 2) + " s");
  h += "</table>\n";
  return h;
}

// One row a distress, its severity as the row's class.
std::string distressTable(const Detection& d) {
  const RutSegmentation& s = d.segmentation;
  std::string h =
      "<h2>Distresses</h2>\n<table id=\"distresses\"><tr><th>id</th><th>class</th><th>severity</th>"
      "<th>max depth, mm</th><th>mean depth, mm</th><th>area, m&sup2;</th><th>length, m</th><th>width, m</th>"
      "<th>perimeter, m</th><th>diameter, m</th><th>volume, L</th><th>along the lane, m</th><th>centroid "
      "x</th>"
      "<th>centroid y</th></tr>\n";
  for (std::size_t k = 0; k < s.distresses.size(); ++k) {
    const Distress& x = s.distresses[k];
    const std::string severity(severityName(report::severityOf(d, k)));
    const Eigen::Vector3d c = report::toInput(d, x.centroid);
    h += "<tr id=\"distress-" + std::to_string(x.id) + "\" class=\"sev-" + severity + "\">" +
         td(std::to_string(x.id)) + td(std::string(distressClassName(x.cls))) + td(severity) +
         td(num(x.maxDepth, 1, 1e3)) + td(num(x.meanDepth, 1, 1e3)) + td(num(x.area, 4)) +
         td(num(x.length, 3)) + td(num(x.width, 3)) + td(num(x.perimeter, 3)) + td(num(x.diameter, 3)) +
         td(num(x.volume, 3, 1e3)) + td(num(lanePosition(d, x), 2)) + td(num(c.x(), 3)) + td(num(c.y(), 3)) +
         "</tr>\n";
  }
  if (s.distresses.empty()) h += "<tr><td colspan=\"14\">no distress found</td></tr>\n";
  h += "</table>\n";
  return h;
}

// Rut depth, potholes and cracks by interval along the lane.
std::string intervalTable(std::span<const IntervalSummary> intervals,
                          const std::string& heading = "Rut depth along the lane",
                          const std::string& id = "intervals") {
  std::string h =
      "<h2>" + escape(heading) + "</h2>\n<table id=\"" + escape(id) +
      "\"><tr><th>from, m</th><th>to, m</th>"
      "<th>profiles</th><th>left: mean / max straightedge, mm</th><th>left: mean / max wire, mm</th>"
      "<th>left severity</th><th>right: mean / max straightedge, mm</th><th>right: mean / max wire, mm</th>"
      "<th>right severity</th><th>potholes</th><th>pothole area, m&sup2;</th><th>cracks</th>"
      "<th>crack length, m</th><th>low / moderate / high</th></tr>\n";
  const auto side = [](const WheelPathSummary& w) {
    return td(num(w.meanStraightedge, 1, 1e3) + " / " + num(w.maxStraightedge, 1, 1e3)) +
           td(num(w.meanWire, 1, 1e3) + " / " + num(w.maxWire, 1, 1e3)) +
           td(w.severity ? std::string(severityName(*w.severity)) : "&ndash;");
  };
  for (const IntervalSummary& i : intervals)
    h += "<tr>" + td(num(i.rutDepth.begin, 1)) + td(num(i.rutDepth.end, 1)) +
         td(std::to_string(i.rutDepth.profiles)) + side(i.rutDepth.left) + side(i.rutDepth.right) +
         td(std::to_string(i.potholes)) + td(num(i.potholeArea, 4)) + td(std::to_string(i.cracks)) +
         td(num(i.crackLength, 3)) +
         td(std::to_string(i.low) + " / " + std::to_string(i.moderate) + " / " + std::to_string(i.high)) +
         "</tr>\n";
  h += "</table>\n";
  return h;
}

// Every transverse profile's straightedge and wire rut depths, folded.
std::string profileTable(const Detection& d) {
  std::string h = "<details><summary>Every transverse profile (" + std::to_string(d.profiles.size()) +
                  ")</summary>\n<table id=\"profiles\"><tr><th>position, m</th><th>straightedge left, mm</th>"
                  "<th>straightedge right, mm</th><th>wire left, mm</th><th>wire right, mm</th></tr>\n";
  for (const ProfileRuts& p : d.profiles)
    h += "<tr>" + td(num(p.position, 2)) + td(num(p.straightedge.left.depth, 1, 1e3)) +
         td(num(p.straightedge.right.depth, 1, 1e3)) + td(num(p.wire.left.depth, 1, 1e3)) +
         td(num(p.wire.right.depth, 1, 1e3)) + "</tr>\n";
  h += "</table></details>\n";
  return h;
}

std::string head(const std::string& title) {
  return "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
         "<meta name=\"viewport\" content=\"width=device-width\">"
         "<title>" +
         escape(title) + "</title><style>" + kStyle + "</style>" + kCheckHead + "</head><body>\n";
}

std::string tail() {
  return std::string("<p id=\"page-check\">Page check did not run (scripts off).</p>\n") + kCheckBody +
         "\n</body></html>\n";
}

} // namespace

std::string runSetHtml(const RunSetPage& page) {
  std::string h = head(page.title) + "<h1>" + escape(page.title) + "</h1>\n<table class=\"meta\">\n";
  for (const auto& [name, value] : page.meta)
    h += "<tr><th>" + escape(name) + "</th><td>" + escape(value) + "</td></tr>\n";
  h += "</table>\n<h2>Distresses by class and severity</h2>\n<table id=\"tallies\"><tr><th>class</th>"
       "<th>severity</th><th>count</th><th>length, m</th><th>area, m&sup2;</th></tr>\n";
  for (const RunSetPage::Tally& t : page.tallies)
    h += "<tr class=\"sev-" + escape(t.severity) + "\">" + td(escape(t.cls)) + td(escape(t.severity)) +
         td(std::to_string(t.count)) + td(num(t.length, 2)) + td(num(t.area, 3)) + "</tr>\n";
  h += "</table>\n<h2>Units</h2>\n<table id=\"units\"><tr><th>unit</th><th>status</th><th>what</th></tr>\n";
  for (const RunSetPage::Run& r : page.runs)
    h += "<tr id=\"unit-" + escape(r.id) + "\">" +
         td(r.link.empty() ? escape(r.id) : "<a href=\"" + escape(r.link) + "\">" + escape(r.id) + "</a>") +
         td(escape(r.status)) + "<td style=\"text-align:left\">" + escape(r.detail) + "</td></tr>\n";
  h += "</table>\n";
  for (std::size_t k = 0; k < page.lanes.size(); ++k)
    h += intervalTable(page.lanes[k].second,
                       "Along the chainage" +
                           (page.lanes[k].first.empty() ? std::string() : ", lane " + page.lanes[k].first),
                       "intervals-" + std::to_string(k + 1));
  return h + tail();
}

std::string reportHtml(const PointCloud& input, const Detection& d, const std::string& inputName,
                       std::span<const IntervalSummary> intervals, const ReportPictures& pictures) {
  std::string h = head("pavecloud report: " + inputName);
  h += runTable(input, d, inputName);
  h += distressTable(d);
  h += "<h2>Maps</h2>\n";
  h += figure(pictures.heightMap, "height map with distress outlines",
              "Height, hill shaded, with each distress outlined and numbered (orange: rut, red: pothole, "
              "blue: crack). North up.");
  h += figure(pictures.depthMap, "depth below the reference surface",
              "Depth below the reference surface; grey: less than 1 mm below it, or above it.");
  h += intervalTable(intervals);
  h += figure(pictures.profiles, "transverse profiles",
              "Transverse profiles (heights exaggerated): the wire line over the highest points and, in each "
              "wheel path, the straightedge and the rut depth under it.");
  h += profileTable(d);
  return h + tail();
}

} // namespace pave
