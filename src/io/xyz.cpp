// XYZ / TXT / CSV: three or more numeric columns separated by whitespace, commas or semicolons,
// an optional header line naming the columns, '#' or '//' comment lines.
#include "pave/io.hpp"

#include "detail.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <istream>
#include <ostream>

namespace pave {

namespace {

bool isSeparator(char c) { return c == ' ' || c == '\t' || c == ',' || c == ';' || c == '\r'; }

// Splits a line into tokens; returns false when the line is blank.
bool tokenize(std::string_view line, std::vector<std::string_view>& tokens) {
  tokens.clear();
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && isSeparator(line[i])) ++i;
    const std::size_t start = i;
    while (i < line.size() && !isSeparator(line[i])) ++i;
    if (i > start) tokens.push_back(line.substr(start, i - start));
  }
  return !tokens.empty();
}

bool parseNumber(std::string_view token, double& value) {
  const char* first = token.data();
  const char* last = first + token.size();
  if (first != last && *first == '+') ++first;
  const auto [ptr, ec] = std::from_chars(first, last, value);
  return ec == std::errc() && ptr == last;
}

std::string lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(), [](unsigned char c) { return std::tolower(c); });
  return out;
}

struct Parser {
  const std::string& name;
  const ReadOptions& options;
  PointCloud cloud;
  std::vector<std::string> header;   // column names, empty when there is no header
  int xyz[3] = {0, 1, 2};            // column of x, y, z
  std::vector<int> attributeColumns; // column of each attribute, in cloud.attributes order
  std::size_t columns = 0;           // columns every data line must have (0 until the first line)
  std::vector<std::string_view> tokens;
  std::vector<double> values;

  void setColumns(std::size_t n, std::uint64_t line) {
    if (n < 3) throw Error("xyz", name, io::linePlace(line), "expected at least 3 numeric columns (x y z)");
    columns = n;
    if (!header.empty()) {
      if (header.size() != n)
        throw Error("xyz", name, io::linePlace(line),
                    "header names " + std::to_string(header.size()) + " columns but the data have " +
                        std::to_string(n));
      const char* axes[3] = {"x", "y", "z"};
      for (int k = 0; k < 3; ++k) {
        auto it = std::find(header.begin(), header.end(), axes[k]);
        if (it != header.end()) xyz[k] = static_cast<int>(it - header.begin());
      }
      if (xyz[0] == xyz[1] || xyz[0] == xyz[2] || xyz[1] == xyz[2])
        throw Error("xyz", name, io::linePlace(line), "header names x, y or z twice");
    }
    for (std::size_t c = 0; c < n; ++c) {
      if (static_cast<int>(c) == xyz[0] || static_cast<int>(c) == xyz[1] || static_cast<int>(c) == xyz[2])
        continue;
      std::string attr = header.empty() ? "column" + std::to_string(c + 1) : header[c];
      cloud.attributes.push_back({std::move(attr), ScalarType::Float64, {}});
      attributeColumns.push_back(static_cast<int>(c));
    }
  }

  void line(std::string_view text, std::uint64_t lineNo) {
    if (!tokenize(text, tokens)) return;
    if (tokens[0].starts_with("#") || tokens[0].starts_with("//")) {
      // A "//X Y Z" comment before any data is a header (CloudCompare writes them).
      if (columns == 0 && header.empty() && tokens[0].starts_with("//")) {
        tokens[0].remove_prefix(2);
        if (tokens[0].empty()) tokens.erase(tokens.begin());
        if (!tokens.empty()) takeHeader(lineNo);
      }
      return;
    }
    values.resize(tokens.size());
    bool numeric = true;
    for (std::size_t i = 0; i < tokens.size() && numeric; ++i) numeric = parseNumber(tokens[i], values[i]);
    if (!numeric) {
      if (columns == 0 && header.empty()) return takeHeader(lineNo);
      throw Error("xyz", name, io::linePlace(lineNo), "not a number: '" + std::string(tokens[0]) + "...'");
    }
    if (columns == 0) setColumns(tokens.size(), lineNo);
    if (tokens.size() != columns)
      throw Error("xyz", name, io::linePlace(lineNo),
                  "expected " + std::to_string(columns) + " columns, found " + std::to_string(tokens.size()));
    const double wx = values[xyz[0]], wy = values[xyz[1]], wz = values[xyz[2]];
    if (const io::Invalid kind = io::invalidPoint(wx, wy, wz); kind != io::Invalid::None) {
      const std::uint64_t index = cloud.inputPoints();
      if (options.strict)
        throw Error("xyz", name, io::linePlace(lineNo),
                    io::invalidMessage("point " + std::to_string(index), kind));
      return io::recordDropped(cloud.dropped, index, {wx, wy, wz}, kind);
    }
    if (cloud.empty()) cloud.origin = suggestedOrigin({wx, wy, wz});
    cloud.push_back(wx, wy, wz);
    for (std::size_t a = 0; a < attributeColumns.size(); ++a)
      cloud.attributes[a].values.push_back(values[attributeColumns[a]]);
  }

  void takeHeader(std::uint64_t lineNo) {
    for (auto t : tokens) {
      std::string n = lower(t);
      if (n.size() >= 2 && n.front() == '"' && n.back() == '"') n = n.substr(1, n.size() - 2);
      if (n.empty()) throw Error("xyz", name, io::linePlace(lineNo), "empty column name in header");
      header.push_back(std::move(n));
    }
  }
};

} // namespace

PointCloud readXyz(std::istream& in, const std::string& name, std::uint64_t size,
                   const ReadOptions& options) {
  Parser parser{name, options, {}, {}, {0, 1, 2}, {}, 0, {}, {}};
  parser.cloud.coordinateType = ScalarType::Float64;
  // Blocks of up to 4 MiB; a small file gets a small buffer. The cloud grows with the text, so the
  // file itself bounds the memory.
  const std::size_t block =
      static_cast<std::size_t>(std::clamp<std::uint64_t>(size + 1, 4096, std::uint64_t{1} << 22));
  constexpr std::size_t maxLine = std::size_t{1} << 20;
  std::string buffer;
  std::uint64_t lineNo = 1;
  for (;;) {
    const std::size_t kept = buffer.size();
    buffer.resize(kept + block);
    in.read(buffer.data() + kept, static_cast<std::streamsize>(block));
    const auto got = static_cast<std::size_t>(in.gcount());
    buffer.resize(kept + got);
    const bool end = got == 0;
    std::size_t start = 0;
    for (;;) {
      const std::size_t nl = buffer.find('\n', start);
      if (nl == std::string::npos) break;
      parser.line(std::string_view(buffer).substr(start, nl - start), lineNo++);
      start = nl + 1;
    }
    buffer.erase(0, start);
    if (buffer.size() > maxLine) throw Error("xyz", name, io::linePlace(lineNo), "line longer than 1 MiB");
    if (end) {
      if (buffer.find('\0') != std::string::npos)
        throw Error("xyz", name, io::linePlace(lineNo), "binary data in a text file");
      parser.line(buffer, lineNo);
      break;
    }
  }
  if (parser.columns == 0 && parser.cloud.empty() && parser.header.empty())
    throw Error("xyz", name, {}, "no data lines");
  return std::move(parser.cloud);
}

void writeXyz(const PointCloud& cloud, std::ostream& out) {
  std::string text = "x y z";
  for (const auto& a : cloud.attributes) text += ' ' + a.name;
  text += '\n';
  char number[32];
  auto put = [&](double v) {
    const auto r = std::to_chars(number, number + sizeof number, v);
    text.append(number, r.ptr);
  };
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d p = cloud.world(i);
    put(p.x());
    text += ' ';
    put(p.y());
    text += ' ';
    put(p.z());
    for (const auto& a : cloud.attributes) {
      text += ' ';
      put(a.values[i]);
    }
    text += '\n';
    if (text.size() > (std::size_t{1} << 20)) {
      out.write(text.data(), static_cast<std::streamsize>(text.size()));
      text.clear();
    }
  }
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
}

void writeXyz(const PointCloud& cloud, const std::filesystem::path& file) {
  writeAtomically(file, [&](std::ostream& out) { writeXyz(cloud, out); });
}

} // namespace pave
