// `dispatcher compare` end to end: the real binary under mpirun, the real povray, blender and
// chromium, on tiny scenes the tests write (64x48, few samples).
#include "adapters/process/process.h"
#include "harness.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <regex>

using namespace e2e;
using nlohmann::json;

namespace {

const fs::path kMakeScene = kSource / "jobs/blender/make_scene.py";

bool have(const char* program) { return !dispatcher::find_on_path(program).empty(); }

const char* kScene = R"(
camera { location <0, 1.5, -4> look_at <0, 0.5, 0> }
light_source { <3, 5, -3> color rgb 1 }
plane { y, 0 pigment { checker color rgb 0.8 color rgb 0.2 } }
sphere { <0, 0.8, 0>, 0.8 pigment { color rgb <0.9, 0.2, 0.2> } finish { phong 0.6 } }
sphere { <1.4, 0.4, 0.5>, 0.4 pigment { color rgb <0.2, 0.4, 0.9> } }
)";

struct Compare : DispatcherTest {
  // dispatcher compare ARGS..., under mpirun with `np` ranks (0: no mpirun).
  Result compare(int np, const std::vector<std::string>& args) {
    std::vector<std::string> argv = np ? mpirun(np) : std::vector<std::string>{};
    argv.push_back(kBinary.string());
    argv.push_back("compare");
    argv.insert(argv.end(), args.begin(), args.end());
    return run(argv, dir);
  }
  json rows(const fs::path& out) {
    json doc = json::parse(slurp(out / "compare.json"));
    return doc["rows"];
  }
  static const json* find(const json& rows, const std::string& id) {
    for (auto& r : rows)
      if (r["id"] == id) return &r;
    return nullptr;
  }
  static double max_difference(const Image& a, const Image& b) {
    if (a.pixels.size() != b.pixels.size()) return 1e30;
    double most = 0;
    for (size_t i = 0; i < a.pixels.size(); ++i)
      most = std::max(most, double(std::abs(a.pixels[i] - b.pixels[i])));
    return most;
  }
};

}  // namespace

TEST_F(Compare, PovSceneThroughBuiltinAndPovrayOnThreeRanks) {
  if (!have("povray")) FAIL() << "povray is not installed (scripts/setup installs it)";
  write("s.pov", kScene);
  Result r = compare(3, {"s.pov", "--engines", "builtin,povray,blender", "--sweep",
                         "builtin.spp=1,4,16", "--sweep", "povray.antialias=off,0.3,0.1", "--width",
                         "64", "--height", "48", "-o", "out"});
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  for (auto f : {"compare.csv", "compare.json", "index.html", "plot.png", "sheet.png"})
    EXPECT_TRUE(fs::is_regular_file(dir / "out" / f)) << f;
  EXPECT_TRUE(read_image(dir / "out/plot.png").ok());
  EXPECT_TRUE(read_image(dir / "out/sheet.png").ok());

  json all = rows(dir / "out");
  ASSERT_EQ(all.size(), 7u);  // three of each engine, and Blender's refusal
  int csv_lines = 0;
  for (char c : slurp(dir / "out/compare.csv")) csv_lines += c == '\n';
  EXPECT_EQ(csv_lines, 8);  // header and the same rows
  for (auto& row : all) {
    if (row["engine"] == "blender") {
      EXPECT_FALSE(row["ok"]);
      EXPECT_NE(row["error"].get<std::string>().find(".blend"), std::string::npos);
      continue;
    }
    EXPECT_TRUE(row["ok"]) << row.dump();
    EXPECT_TRUE(fs::is_regular_file(dir / "out" / row["image"].get<std::string>()));
    EXPECT_GT(row["wall_seconds"].get<double>(), 0);
    EXPECT_GT(row["cpu_seconds"].get<double>(), 0);
    EXPECT_FALSE(row["own"].is_null()) << row.dump();
  }
  // The built-in engine's sweep is one render with its prefixes; its error falls with samples
  // (a noise margin of 20 %: 4 samples must beat 1 sample by more than that).
  const json* s1 = find(all, "builtin_spp-1");
  const json* s4 = find(all, "builtin_spp-4");
  const json* s16 = find(all, "builtin_spp-16");
  ASSERT_TRUE(s1 && s4 && s16);
  EXPECT_TRUE((*s1)["prefix"] && (*s1)["derived_time"]);
  EXPECT_TRUE((*s16)["own_reference"]);
  EXPECT_TRUE((*s16)["common_reference"]);  // the first engine's own reference by default
  const double e1 = (*s1)["own"]["rmse"], e4 = (*s4)["own"]["rmse"];
  EXPECT_GT(e1, 0);
  EXPECT_LT(e4, 0.8 * e1);
  EXPECT_EQ((*s16)["own"]["rmse"].get<double>(), 0.0);
  EXPECT_LE((*s1)["wall_seconds"].get<double>(), (*s16)["wall_seconds"].get<double>());
  // POV-Ray's reference is its lowest anti-aliasing threshold; no anti-aliasing is worse.
  const json* off = find(all, "povray_antialias-off");
  const json* aa = find(all, "povray_antialias-0.1");
  ASSERT_TRUE(off && aa);
  EXPECT_TRUE((*aa)["own_reference"]);
  EXPECT_GT((*off)["own"]["rmse"].get<double>(), 0);
  EXPECT_FALSE((*off)["common"].is_null());
  // The summary is printed at the end.
  EXPECT_NE(r.out.find("builtin: "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("povray: "), std::string::npos) << r.out;
}

TEST_F(Compare, PageLoadsInChromiumWithEveryImage) {
  if (!have("chromium")) FAIL() << "chromium is not installed (scripts/setup installs it)";
  write("s.pov", kScene);
  Result r = compare(0, {"s.pov", "--engines", "builtin", "--sweep", "builtin.spp=1,2,8", "--width",
                         "48", "--height", "32", "-o", "out"});
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const std::string html = slurp(dir / "out/index.html");
  EXPECT_EQ(html.find("http://"), std::string::npos);  // nothing from the network
  EXPECT_EQ(html.find("https://"), std::string::npos);
  EXPECT_NE(html.find("<svg id=\"plot\""), std::string::npos);
  // Three images and three heat maps, all inline.
  const int expected = 6;
  Result page =
      run({"chromium", "--headless", "--no-sandbox", "--disable-gpu",
           "--user-data-dir=" + (dir / "chromium").string(), "--virtual-time-budget=10000",
           "--dump-dom", "file://" + (dir / "out/index.html").string()},
          dir);
  ASSERT_EQ(page.code, 0) << page.err;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(page.out, m,
                                std::regex("id=\"page-check\" data-images=\"(\\d+)\" "
                                           "data-loaded=\"(\\d+)\" data-errors=\"(\\d+)\"")))
      << page.out.substr(page.out.size() > 2000 ? page.out.size() - 2000 : 0);
  EXPECT_EQ(std::stoi(m[1]), expected);
  EXPECT_EQ(std::stoi(m[2]), expected);
  EXPECT_EQ(std::stoi(m[3]), 0);
}

TEST_F(Compare, AnEngineThatRefusesTheSceneGetsItsRow) {
  if (!have("povray")) FAIL() << "povray is not installed (scripts/setup installs it)";
  write("sweep.pov",
        std::string(kScene) +
            "sphere_sweep { linear_spline 2, <-1.5, 0, 0>, 0.3, <-1, 1, 0>, 0.3 pigment { rgb 1 } "
            "}\n");
  Result r = compare(0, {"sweep.pov", "--engines", "builtin,povray", "--sweep", "builtin.spp=1,4",
                         "--width", "32", "--height", "24", "-o", "out"});
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  json all = rows(dir / "out");
  ASSERT_EQ(all.size(), 2u);
  EXPECT_FALSE(all[0]["ok"]);
  EXPECT_NE(all[0]["error"].get<std::string>().find("sweep.pov:"), std::string::npos)
      << all[0].dump();
  EXPECT_NE(all[0]["error"].get<std::string>().find("outside the built-in engine's subset"),
            std::string::npos);
  EXPECT_TRUE(all[1]["ok"]) << all[1].dump();
  EXPECT_NE(r.out.find("builtin: not rendered"), std::string::npos) << r.out;
}

TEST_F(Compare, AFatalErrorOnABucketEndsThatRunOnEveryRank) {
  if (!have("povray")) FAIL() << "povray is not installed (scripts/setup installs it)";
  // POV-Ray fails on its first bucket (a parse error is fatal), the built-in engine at prepare;
  // each becomes its row and the ranks go on to the next run.
  write("broken.pov", std::string(kScene) + "sphere { <0, 1, 0>, 0.5 pigment { rgb 1 }\n");
  Result r = compare(3, {"broken.pov", "--engines", "povray,builtin", "--width", "32", "--height",
                         "24", "-o", "out"});
  EXPECT_EQ(r.code, 1) << r.out << r.err;  // nothing rendered
  json all = rows(dir / "out");
  ASSERT_EQ(all.size(), 2u);
  for (auto& row : all) {
    EXPECT_FALSE(row["ok"]);
    EXPECT_NE(row["error"].get<std::string>().find("broken.pov"), std::string::npos) << row.dump();
  }
}

TEST_F(Compare, AMissingProgramIsARowAndTheOthersGoOn) {
  write("s.pov", kScene);
  fs::create_directories(dir / "empty-bin");
  Result r = run({kBinary.string(), "compare", "s.pov", "--engines", "povray,builtin", "--sweep",
                  "builtin.spp=1,2", "--width", "32", "--height", "24", "-o", "out"},
                 dir, {{"PATH", (dir / "empty-bin").string()}});
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  json all = rows(dir / "out");
  ASSERT_EQ(all.size(), 3u);
  EXPECT_EQ(all[0]["engine"], "povray");
  EXPECT_FALSE(all[0]["ok"]);
  EXPECT_NE(all[0]["error"].get<std::string>().find("povray program is not on PATH"),
            std::string::npos)
      << all[0].dump();
  EXPECT_TRUE(all[1]["ok"]);
  EXPECT_TRUE(all[2]["ok"]);
}

TEST_F(Compare, BuiltinPrefixImagesEqualSeparateRenders) {
  write("s.pov", kScene);
  Result r = compare(0, {"s.pov", "--engines", "builtin", "--sweep", "builtin.spp=1,2,4,8",
                         "--width", "40", "--height", "30", "-o", "out"});
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  for (int k : {1, 2, 4, 8}) {
    const std::string name = "k" + std::to_string(k) + ".exr";
    Result one = render(0, {"s.pov", "--spp", std::to_string(k), "--width", "40", "--height", "30",
                            "-o", name, "--no-report"});
    ASSERT_EQ(one.code, 0) << one.err;
    Image separate = read_image(dir / name);
    Image prefix = read_image(dir / "out/images" / ("builtin_spp-" + std::to_string(k) + ".exr"));
    ASSERT_TRUE(separate.ok() && prefix.ok());
    EXPECT_LE(max_difference(separate, prefix), 1e-6) << k << " samples";
  }
}

TEST_F(Compare, BlendThroughBlenderAndThroughItsPovExport) {
  if (!have("povray") || !have("blender"))
    FAIL() << "povray or blender is not installed (scripts/setup installs it)";
  Result made =
      run({"blender", "-b", "--factory-startup", "-noaudio", "--python", kMakeScene.string(), "--",
           (dir / "scene.blend").string(), "--width", "64", "--height", "48", "--frames", "1"},
          dir);
  ASSERT_EQ(made.code, 0) << made.out << made.err;
  Result r = compare(
      2, {"scene.blend", "--engines", "blender,povray,builtin", "--sweep", "blender.samples=1,4,16",
          "--sweep", "povray.antialias=off", "--width", "64", "--height", "48", "-o", "out"});
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_TRUE(fs::is_regular_file(dir / "out/scene.pov"));  // kept for the user
  json doc = json::parse(slurp(dir / "out/compare.json"));
  EXPECT_EQ(doc["exported_pov"], "scene.pov");
  json all = doc["rows"];
  const json* b1 = find(all, "blender_samples-1");
  const json* b4 = find(all, "blender_samples-4");
  const json* b16 = find(all, "blender_samples-16");
  ASSERT_TRUE(b1 && b4 && b16) << all.dump(1);
  EXPECT_TRUE((*b16)["own_reference"]);
  EXPECT_LT((*b4)["own"]["rmse"].get<double>(), 0.8 * (*b1)["own"]["rmse"].get<double>());
  const json* p = find(all, "povray_antialias-off");
  ASSERT_TRUE(p);
  EXPECT_TRUE((*p)["ok"]) << p->dump();
  EXPECT_FALSE((*p)["common"].is_null());  // against Blender's reference
  // The built-in engine renders the export too (all three engines).
  const json* builtin = nullptr;
  for (auto& row : all)
    if (row["engine"] == "builtin") builtin = &row;
  ASSERT_TRUE(builtin);
  EXPECT_TRUE((*builtin)["ok"]) << builtin->dump();
  EXPECT_FALSE((*builtin)["common"].is_null());  // against Blender's reference

  // Blender's prefixes against separate renders at each count: measured, printed, and held to
  // float rounding (Cycles' sample_offset continues the same sample sequence).
  for (int k : {1, 4, 16}) {
    const std::string name = "b" + std::to_string(k) + ".exr";
    Result one = render(0, {"scene.blend", "--spp", std::to_string(k), "--width", "64", "--height",
                            "48", "-o", name, "--no-report"});
    ASSERT_EQ(one.code, 0) << one.err;
    Image separate = read_image(dir / name);
    Image prefix =
        read_image(dir / "out/images" / ("blender_samples-" + std::to_string(k) + ".exr"));
    ASSERT_TRUE(separate.ok() && prefix.ok());
    double most = 0, relative = 0;
    for (size_t i = 0; i < separate.pixels.size(); ++i) {
      double d = std::abs(separate.pixels[i] - prefix.pixels[i]);
      most = std::max(most, d);
      relative = std::max(relative, d / std::max(1.0, double(std::abs(separate.pixels[i]))));
    }
    std::printf(
        "blender prefix of %d samples against a separate render: max difference %.3g "
        "(relative %.3g)\n",
        k, most, relative);
    EXPECT_LE(relative, 1e-5) << k << " samples";
  }
}

TEST_F(Compare, BadSweepIsAnErrorBeforeAnythingRenders) {
  write("s.pov", kScene);
  Result r = compare(0, {"s.pov", "--engines", "builtin,povray", "--sweep",
                         "povray.antialias=off,fast", "-o", "out"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--sweep povray.antialias=off,fast"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("'fast'"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "out/compare.csv"));
  r = compare(0, {"s.pov", "--engines", "builtin", "--sweep", "builtin.sp=1,4", "-o", "out"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("did you mean 'spp'"), std::string::npos) << r.err;
  r = compare(0, {"s.pov", "--engines", "builtin,povary", "-o", "out"});
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("did you mean 'povray'"), std::string::npos) << r.err;
}
