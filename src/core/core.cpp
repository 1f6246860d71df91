#include "pave/core.hpp"

#include <algorithm>

namespace pave {

namespace {
std::string joinMessage(const std::string& stage, const std::string& file, const std::string& place,
                        const std::string& message) {
  std::string out;
  for (const std::string* part : {&stage, &file, &place, &message}) {
    if (part->empty()) continue;
    if (!out.empty()) out += ": ";
    out += *part;
  }
  return out;
}
} // namespace

Error::Error(std::string stage, std::string file, std::string place, std::string message)
    : std::runtime_error(joinMessage(stage, file, place, message)), stage_(std::move(stage)),
      file_(std::move(file)), place_(std::move(place)), message_(std::move(message)) {}

std::string_view scalarTypeName(ScalarType t) {
  switch (t) {
  case ScalarType::Int8: return "int8";
  case ScalarType::UInt8: return "uint8";
  case ScalarType::Int16: return "int16";
  case ScalarType::UInt16: return "uint16";
  case ScalarType::Int32: return "int32";
  case ScalarType::UInt32: return "uint32";
  case ScalarType::Int64: return "int64";
  case ScalarType::UInt64: return "uint64";
  case ScalarType::Float32: return "float32";
  case ScalarType::Float64: return "float64";
  }
  return "unknown";
}

std::size_t scalarTypeSize(ScalarType t) {
  switch (t) {
  case ScalarType::Int8:
  case ScalarType::UInt8: return 1;
  case ScalarType::Int16:
  case ScalarType::UInt16: return 2;
  case ScalarType::Int32:
  case ScalarType::UInt32:
  case ScalarType::Float32: return 4;
  case ScalarType::Int64:
  case ScalarType::UInt64:
  case ScalarType::Float64: return 8;
  }
  return 0;
}

bool isIntegral(ScalarType t) { return t != ScalarType::Float32 && t != ScalarType::Float64; }

void PointCloud::reserve(std::size_t n) {
  x.reserve(n);
  y.reserve(n);
  z.reserve(n);
  for (auto& a : attributes) a.values.reserve(n);
}

void PointCloud::resize(std::size_t n) {
  x.resize(n);
  y.resize(n);
  z.resize(n);
  for (auto& a : attributes) a.values.resize(n);
}

void PointCloud::push_back(double wx, double wy, double wz) {
  x.push_back(wx - origin.x());
  y.push_back(wy - origin.y());
  z.push_back(wz - origin.z());
}

const Attribute* PointCloud::attribute(std::string_view name) const {
  auto it =
      std::find_if(attributes.begin(), attributes.end(), [&](const Attribute& a) { return a.name == name; });
  return it == attributes.end() ? nullptr : &*it;
}

Attribute* PointCloud::attribute(std::string_view name) {
  return const_cast<Attribute*>(static_cast<const PointCloud*>(this)->attribute(name));
}

Attribute& PointCloud::addAttribute(std::string name, ScalarType type, double fill) {
  if (Attribute* a = attribute(name)) return *a;
  attributes.push_back({std::move(name), type, std::vector<double>(size(), fill)});
  return attributes.back();
}

void PointCloud::setOrigin(const Eigen::Vector3d& newOrigin) {
  const Eigen::Vector3d d = origin - newOrigin;
  for (std::size_t i = 0; i < size(); ++i) {
    x[i] += d.x();
    y[i] += d.y();
    z[i] += d.z();
  }
  origin = newOrigin;
}

void PointCloud::validate(std::string_view file) const {
  if (y.size() != x.size() || z.size() != x.size())
    throw Error("cloud", std::string(file), {}, "coordinate arrays differ in length");
  for (const auto& a : attributes)
    if (a.values.size() != x.size())
      throw Error("cloud", std::string(file), {},
                  "attribute '" + a.name + "' has " + std::to_string(a.values.size()) + " values for " +
                      std::to_string(x.size()) + " points");
  for (std::size_t i = 0; i < size(); ++i)
    if (!std::isfinite(x[i]) || !std::isfinite(y[i]) || !std::isfinite(z[i]))
      throw Error("cloud", std::string(file), "point " + std::to_string(i), "coordinate is NaN or infinite");
}

Bounds bounds(const PointCloud& cloud) {
  Bounds b;
  if (cloud.empty()) return b;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    lo = lo.cwiseMin(cloud.local(i));
    hi = hi.cwiseMax(cloud.local(i));
  }
  b.min = cloud.origin + lo;
  b.max = cloud.origin + hi;
  return b;
}

HeightGrid::HeightGrid(double x0_, double y0_, double cell_, int rows_, int cols_)
    : x0(x0_), y0(y0_), cell(cell_), rows(rows_), cols(cols_),
      z(static_cast<std::size_t>(rows_) * static_cast<std::size_t>(cols_),
        std::numeric_limits<float>::quiet_NaN()) {
  if (rows_ < 0 || cols_ < 0 || !(cell_ > 0)) throw Error("grid", {}, {}, "invalid grid size or cell");
}

Eigen::Vector3d suggestedOrigin(const Eigen::Vector3d& first) {
  Eigen::Vector3d o = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k)
    if (std::isfinite(first[k]) && std::abs(first[k]) >= 1e4) o[k] = std::floor(first[k] / 1000.0) * 1000.0;
  return o;
}

std::uint64_t inputIndex(const PointCloud& cloud, std::size_t kept) {
  // The d-th dropped point has index[d] − d kept points before it, a non-decreasing count.
  const std::vector<std::uint64_t>& index = cloud.dropped.index;
  std::size_t lo = 0, hi = index.size();
  while (lo < hi) {
    const std::size_t mid = lo + (hi - lo) / 2;
    if (index[mid] - mid <= kept)
      lo = mid + 1;
    else
      hi = mid;
  }
  return kept + lo;
}

PointCloud transformed(const PointCloud& cloud, const Eigen::Affine3d& T) {
  PointCloud out = cloud;
  const Eigen::Matrix3d R = T.linear();
  const Eigen::Vector3d shift = R * cloud.origin + T.translation() - cloud.origin;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d p = R * cloud.local(i) + shift;
    out.x[i] = p.x();
    out.y[i] = p.y();
    out.z[i] = p.z();
  }
  return out;
}

std::string_view distressClassName(DistressClass c) {
  switch (c) {
  case DistressClass::NotRoad: return "not_road";
  case DistressClass::Intact: return "intact";
  case DistressClass::Rut: return "rut";
  case DistressClass::Pothole: return "pothole";
  case DistressClass::Crack: return "crack";
  }
  return "unknown";
}

} // namespace pave
