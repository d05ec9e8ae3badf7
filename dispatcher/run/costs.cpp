#include "dispatcher/run/costs.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>

namespace dispatcher {
using nlohmann::json;

json CostMap::read_report(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(path.string() + ": cannot read the report");
  try {
    return json::parse(in);
  } catch (const json::exception& e) {
    throw Error(fmt::format("{}: not a report: {}", path.string(), e.what()));
  }
}

CostMap CostMap::from_report(const json& report, const std::string& where) {
  CostMap m;
  try {
    const json& job = report.at("job");
    m.width_ = job.at("width"), m.height_ = job.at("height"), m.spp_ = job.at("spp");
    if (m.width_ < 1 || m.height_ < 1 || m.spp_ < 1)
      throw Error(where + ": a report whose job has no pixels or no samples");
    std::vector<double> pixel(size_t(m.width_) * m.height_, 0.0);
    for (const json& b : report.at("buckets")) {
      const auto r = b.at("rect").get<std::vector<int>>();
      const double cpu = b.value("cpu_seconds", 0.0), wall = b.at("seconds").get<double>();
      const double cost = cpu > 0 ? cpu : wall;
      if (r.size() != 4 || r[2] <= r[0] || r[3] <= r[1] || r[0] < 0 || r[1] < 0 ||
          r[2] > m.width_ || r[3] > m.height_)
        throw Error(fmt::format("{}: bucket {}: a rectangle that is not inside the frame", where,
                                b.value("id", -1)));
      const double area = double(r[2] - r[0]) * (r[3] - r[1]);
      for (int y = r[1]; y < r[3]; ++y)
        for (int x = r[0]; x < r[2]; ++x) pixel[size_t(y) * m.width_ + x] += cost / area;
    }
    m.sat_.assign(size_t(m.width_ + 1) * (m.height_ + 1), 0.0);
    for (int y = 0; y < m.height_; ++y) {
      double row = 0;
      for (int x = 0; x < m.width_; ++x) {
        row += pixel[size_t(y) * m.width_ + x];
        m.sat_[size_t(y + 1) * (m.width_ + 1) + x + 1] =
            m.sat_[size_t(y) * (m.width_ + 1) + x + 1] + row;
      }
    }
  } catch (const json::exception& e) {
    throw Error(fmt::format("{}: a report without the buckets' costs: {}", where, e.what()));
  }
  return m;
}

double CostMap::cost(const Bucket& b, int width, int height) const {
  // The recorded pixels under the bucket (at least one), their mean cost per pixel times the
  // bucket's pixels and its share of the recorded samples.
  const double sx = double(width_) / width, sy = double(height_) / height;
  auto lo = [](int v, double s, int top) { return std::clamp(int(std::floor(v * s)), 0, top - 1); };
  auto hi = [](int v, double s, int low, int top) {
    return std::clamp(int(std::ceil(v * s)), low + 1, top);
  };
  const int x0 = lo(b.rect.x0, sx, width_), y0 = lo(b.rect.y0, sy, height_);
  const int x1 = hi(b.rect.x1, sx, x0, width_), y1 = hi(b.rect.y1, sy, y0, height_);
  const double recorded = at(x1, y1) - at(x0, y1) - at(x1, y0) + at(x0, y0);
  const double per_pixel = recorded / (double(x1 - x0) * (y1 - y0));
  return per_pixel * double(b.rect.area()) * double(b.samples()) / double(spp_);
}

}  // namespace dispatcher
