// Per-pixel cost from a report: each bucket's CPU seconds (its wall seconds where the engine
// measured none) spread over its pixels and its share of the samples. The master orders buckets
// by it (the cost-ordered schedules); the simulator derives other bucket sizes and resolutions
// from it.
#pragma once

#include "adapters/engine.h"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <vector>

namespace dispatcher {

class CostMap {
public:
  // From a report's JSON (`where` names it in errors). Throws Error.
  static CostMap from_report(const nlohmann::json& report, const std::string& where);
  // Reads and parses a report file. Throws Error.
  static nlohmann::json read_report(const std::filesystem::path& path);

  // Seconds at speed 1 for `b` of a job `width` x `height`: the mean cost of the recorded
  // pixels under it (a pixel costs at any resolution what it cost at the recorded one) times
  // its pixels, times its samples over the recorded ones.
  double cost(const Bucket& b, int width, int height) const;
  double total() const { return at(width_, height_); }
  int width() const { return width_; }
  int height() const { return height_; }
  int spp() const { return spp_; }

private:
  double at(int x, int y) const { return sat_[size_t(y) * (width_ + 1) + x]; }
  int width_ = 0, height_ = 0, spp_ = 1;
  std::vector<double> sat_;  // summed-area table, (width+1) x (height+1)
};

}  // namespace dispatcher
