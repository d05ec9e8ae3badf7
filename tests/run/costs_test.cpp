#include "dispatcher/run/costs.h"

#include <gtest/gtest.h>

using namespace dispatcher;
using nlohmann::json;

namespace {
// A 4 x 2 frame at 8 spp: the left half cost 1 s, the right half 3 s.
json report() {
  return {{"job", {{"width", 4}, {"height", 2}, {"spp", 8}}},
          {"buckets",
           {{{"id", 0}, {"rect", {0, 0, 2, 2}}, {"seconds", 9.0}, {"cpu_seconds", 1.0}},
            {{"id", 1}, {"rect", {2, 0, 4, 2}}, {"seconds", 3.0}}}}};
}
Bucket bucket(int x0, int y0, int x1, int y1, int s0 = 0, int s1 = 8) {
  Bucket b;
  b.rect = {x0, y0, x1, y1};
  b.sample_begin = s0, b.sample_end = s1;
  return b;
}
}  // namespace

TEST(CostMap, ABucketCostsItsPixelsAndItsShareOfTheSamples) {
  const CostMap m = CostMap::from_report(report(), "r.json");
  EXPECT_DOUBLE_EQ(m.total(), 4.0);  // CPU seconds where there are some, else the wall's
  EXPECT_DOUBLE_EQ(m.cost(bucket(0, 0, 4, 2), 4, 2), 4.0);
  EXPECT_DOUBLE_EQ(m.cost(bucket(1, 0, 3, 1), 4, 2), 0.25 + 0.75);
  EXPECT_DOUBLE_EQ(m.cost(bucket(0, 0, 4, 2, 0, 2), 4, 2), 1.0);
}

TEST(CostMap, AnotherResolutionCostsPerPixelWhatTheRecordedOneDid) {
  const CostMap m = CostMap::from_report(report(), "r.json");
  EXPECT_DOUBLE_EQ(m.cost(bucket(0, 0, 40, 20), 40, 20), 400.0);  // 100 x the pixels
  EXPECT_DOUBLE_EQ(m.cost(bucket(20, 0, 40, 20), 40, 20), 300.0);
  EXPECT_DOUBLE_EQ(m.cost(bucket(0, 0, 1, 1), 40, 20), 0.25);  // under one recorded pixel
}

TEST(CostMap, AReportWithoutBucketsOrWithABadRectangleIsRefusedByName) {
  json bad = report();
  bad["buckets"][1]["rect"] = {2, 0, 5, 2};
  try {
    CostMap::from_report(bad, "r.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("r.json: bucket 1"), std::string::npos) << e.what();
  }
  bad.erase("buckets");
  EXPECT_THROW(CostMap::from_report(bad, "r.json"), Error);
}
