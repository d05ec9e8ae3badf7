// <output>.report.html from a report's JSON: every listed image inlined, the tables filled.
#include "dispatcher/run/report_page.h"

#include "dispatcher/run/film.h"
#include "dispatcher/run/report.h"

#include <gtest/gtest.h>

#include <filesystem>

using namespace dispatcher;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

struct ReportPage : ::testing::Test {
  fs::path dir = fs::temp_directory_path() / ("report_page_test_" + std::to_string(getpid()));
  void SetUp() override { fs::create_directories(dir); }
  void TearDown() override { fs::remove_all(dir); }
  fs::path image(const std::string& name) {
    write_image(dir / name, 4, 2, 3, std::vector<float>(24, 0.5f), 8);
    return dir / name;
  }
  json report() {
    return {{"job",
             {{"output", (dir / "f.png").string()},
              {"scene", "s.pov"},
              {"engine", "builtin"},
              {"width", 4},
              {"height", 2},
              {"spp", 4},
              {"frames", {1}},
              {"bucket", "tiles"}}},
            {"ranks", 3},
            {"wall_seconds", 2.0},
            {"master_cpu_share", 0.01},
            {"outputs", {image("f.png").string(), image("g.exr").string()}},
            {"images",
             {{"complexity", image("f.png.complexity.png").string()},
              {"timeline", image("f.png.timeline.png").string()},
              {"buckets_per_rank", (dir / "not-written.png").string()}}},
            {"features", {"transport_lens"}},
            {"notes", {"denoising <off>"}},
            {"workers",
             {{{"rank", 1},
               {"host", "node1"},
               {"buckets", 5},
               {"busy_seconds", 1.0},
               {"peak_rss_bytes", 48 << 20},
               {"engine_peak_rss_bytes", (3 << 29) + (1 << 28)}},
              {{"rank", 2}, {"host", "node2"}, {"buckets", 0}}}},
            {"buckets", {{{"id", 0}, {"attempts", 2}}, {{"id", 1}, {"attempts", 1}}}},
            {"failures",
             {{{"bucket", 0},
               {"frame", 1},
               {"rank", 2},
               {"host", "node2"},
               {"at", 0.5},
               {"error", "engine crashed"}}}},
            {"blocklisted",
             {{{"rank", 2},
               {"host", "node2"},
               {"at", 0.6},
               {"held", {0}},
               {"reason", "3 failed buckets"}}}},
            {"lost_ranks", json::array()}};
  }
};

int count(const std::string& s, const std::string& what) {
  int n = 0;
  for (size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + 1)) ++n;
  return n;
}

}  // namespace

TEST_F(ReportPage, EveryListedImageIsInlinedAndEveryTableFilled) {
  const std::string page = report_page(report());
  // Two frames (the EXR converted to PNG) and the two listed images that exist.
  EXPECT_EQ(count(page, "<img "), 4);
  EXPECT_EQ(count(page, "src=\"data:image/png;base64,"), 4);
  EXPECT_NE(page.find("complexity map: render time per pixel"), std::string::npos);
  EXPECT_NE(page.find("timeline: one row per rank"), std::string::npos);
  EXPECT_EQ(page.find("buckets per node"), std::string::npos);  // listed, but not there
  EXPECT_EQ(page.find("http://"), std::string::npos);
  EXPECT_EQ(page.find("https://"), std::string::npos);
  EXPECT_NE(page.find("<td class=l>node1</td>"), std::string::npos);
  // The rank's peak resident memory and its engine processes'.
  EXPECT_NE(page.find("<th>peak RSS</th><th>engine peak RSS</th>"), std::string::npos);
  EXPECT_NE(page.find("<td>48 MiB</td><td>1.8 GiB</td>"), std::string::npos) << page;
  EXPECT_NE(page.find("blocklisted: 3 failed buckets"), std::string::npos);
  EXPECT_NE(page.find("<li>transport_lens</li>"), std::string::npos);
  EXPECT_NE(page.find("<li>denoising &lt;off&gt;</li>"), std::string::npos);
  EXPECT_NE(page.find("<li>1 bucket(s) needed more than one attempt</li>"), std::string::npos);
  EXPECT_NE(page.find("engine crashed"), std::string::npos);
  EXPECT_NE(page.find("id=\"page-check\""), std::string::npos);
}

TEST_F(ReportPage, IsWrittenBesideTheReport) {
  const fs::path path = write_report_page(report(), dir / "f.png");
  EXPECT_EQ(path, dir / "f.png.report.html");
  EXPECT_TRUE(fs::exists(path));
}

// Buckets resumed from a journal have no rank: they are drawn grey, and every rank's colour is
// a real one.
TEST(RankColour, NoRankIsGreyAndEveryRankAColour) {
  float c[3];
  dispatcher::rank_colour(-1, c);
  EXPECT_EQ(c[0], 0.5f);
  EXPECT_EQ(c[1], 0.5f);
  EXPECT_EQ(c[2], 0.5f);
  EXPECT_EQ(dispatcher::rank_colour_hex(-1), "#808080");
  for (int r = 0; r < 10000; ++r) {
    dispatcher::rank_colour(r, c);
    for (float v : c) {
      EXPECT_GE(v, 0.f);
      EXPECT_LE(v, 1.f);
    }
  }
}
