// The plan of `dispatcher compare`: sweep keys, their spellings and errors, prefix sweeps.
#include "dispatcher/compare/compare_plan.h"

#include <gtest/gtest.h>

#include <fstream>

using namespace dispatcher;
namespace fs = std::filesystem;

namespace {

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

const std::vector<std::string> kAll{"builtin", "povray", "blender"};

struct ComparePlan : ::testing::Test {
  fs::path dir, scene;
  void SetUp() override {
    dir = fs::temp_directory_path() / ("compare_plan_" + std::to_string(getpid()));
    fs::create_directories(dir);
    scene = dir / "s.pov";
    std::ofstream(scene)
        << "camera { location <0,1,-3> look_at 0 }\nsphere { 0, 1 pigment { rgb 1 } }\n";
  }
  void TearDown() override { fs::remove_all(dir); }
  CompareOptions options(std::vector<std::string> engines, std::vector<std::string> sweeps) {
    CompareOptions o;
    o.input = scene;
    o.engines = engines;
    o.sweeps = sweeps;
    o.dir = dir / "out";
    return o;
  }
  std::map<std::string, fs::path> inputs() { return {{"builtin", scene}, {"povray", scene}}; }
};

}  // namespace

TEST(CompareSweep, SampleKeysInEitherSpelling) {
  for (auto text :
       {"builtin.spp=1,4", "builtin.samples=1,4", "blender.samples=1,4", "blender.spp=1,4"}) {
    SweepAxis a = parse_sweep(text, kAll);
    EXPECT_EQ(a.setting_key, "spp") << text;
    EXPECT_TRUE(a.samples) << text;
    EXPECT_EQ(a.values, (std::vector<std::string>{"1", "4"})) << text;
  }
}

TEST(CompareSweep, EngineKeysAndJobKeys) {
  SweepAxis aa = parse_sweep("povray.antialias=off,0.3,0.1", kAll);
  EXPECT_EQ(aa.setting_key, "povray.antialias");
  EXPECT_FALSE(aa.samples);
  EXPECT_EQ(aa.values.size(), 3u);
  EXPECT_EQ(parse_sweep("builtin.max-depth=2,8", kAll).setting_key, "builtin.max_depth");
  EXPECT_EQ(parse_sweep("povray.width=32,64", kAll).setting_key, "width");
}

TEST(CompareSweep, ErrorsSayWhatWasWrong) {
  EXPECT_NE(
      error_of([] { parse_sweep("spp=1,4", kAll); }).find("name the engine, e.g. builtin.spp"),
      std::string::npos);
  EXPECT_NE(
      error_of([] { parse_sweep("povray.antialas=0.3", kAll); }).find("did you mean 'antialias'"),
      std::string::npos);
  EXPECT_NE(error_of([] { parse_sweep("bultin.spp=1", kAll); }).find("did you mean 'builtin'"),
            std::string::npos);
  EXPECT_NE(error_of([] {
              parse_sweep("povray.antialias=0.3", {"builtin"});
            }).find("add it to --engines"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_sweep("builtin.output=a.png", kAll); }).find("cannot be swept"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_sweep("builtin.spp", kAll); }).find("expected ENGINE.KEY=V1,V2"),
            std::string::npos);
  EXPECT_NE(error_of([] { parse_sweep("builtin.spp=,", kAll); }).find("no values"),
            std::string::npos);
}

TEST_F(ComparePlan, SampleSweepOfTheBuiltinEngineIsOneRenderWithPrefixes) {
  auto plan = make_plan(options({"builtin"}, {"builtin.spp=16,1,4"}), {}, inputs());
  ASSERT_EQ(plan.size(), 1u);
  EXPECT_EQ(plan[0].prefix_samples, (std::vector<int>{1, 4, 16}));
  EXPECT_EQ(plan[0].spp, 16);
}

TEST_F(ComparePlan, SweepsOfOneEngineGiveEveryCombination) {
  auto plan =
      make_plan(options({"builtin", "povray"}, {"povray.antialias=off,0.3", "povray.quality=5,9",
                                                "builtin.max_depth=2,4", "builtin.spp=1,2"}),
                {}, inputs());
  int povray = 0, builtin = 0;
  for (auto& p : plan) {
    if (p.engine == "povray") {
      ++povray;
      EXPECT_TRUE(p.prefix_samples.empty());
    } else {
      ++builtin;
      EXPECT_EQ(p.prefix_samples, (std::vector<int>{1, 2}));
    }
  }
  EXPECT_EQ(povray, 4);
  EXPECT_EQ(builtin, 2);  // one prefix render per max_depth
}

TEST_F(ComparePlan, BadValuesAreCaughtBeforeAnythingRenders) {
  std::string e =
      error_of([&] { make_plan(options({"povray"}, {"povray.antialias=0.3,x"}), {}, inputs()); });
  EXPECT_NE(e.find("--sweep povray.antialias=0.3,x"), std::string::npos) << e;
  EXPECT_NE(e.find("'x'"), std::string::npos) << e;
  e = error_of([&] { make_plan(options({"builtin"}, {"builtin.spp=1,0"}), {}, inputs()); });
  EXPECT_NE(e.find("positive number of samples, got '0'"), std::string::npos) << e;
  EXPECT_NE(error_of([&] {
              make_plan(options({"builtin"}, {"builtin.spp=1", "builtin.samples=2"}), {}, inputs());
            }).find("swept twice"),
            std::string::npos);
}

TEST_F(ComparePlan, AnEngineThatCannotTakeTheSceneKeepsItsPlaceWithTheReason) {
  auto plan = make_plan(options({"builtin", "blender"}, {"blender.samples=1,4"}),
                        {{"blender", "no Blender form of a .pov"}}, inputs());
  ASSERT_EQ(plan.size(), 2u);
  EXPECT_EQ(plan[1].engine, "blender");
  EXPECT_EQ(plan[1].refusal, "no Blender form of a .pov");
}

TEST_F(ComparePlan, ReferenceIsAnExtraRender) {
  auto o = options({"builtin", "povray"}, {"builtin.spp=1,4"});
  o.reference = "builtin:spp=64,max_depth=12";
  auto plan = make_plan(o, {}, inputs());
  ASSERT_EQ(plan.size(), 3u);
  EXPECT_TRUE(plan.back().common_reference);
  EXPECT_EQ(plan.back().spp, 64);
  o.reference = "builtin:spp=0";
  EXPECT_NE(
      error_of([&] { make_plan(o, {}, inputs()); }).find("expected a positive number of samples"),
      std::string::npos);
  o.reference = "blender:samples=64";
  EXPECT_NE(error_of([&] { make_plan(o, {}, inputs()); }).find("add it to --engines"),
            std::string::npos);
}

TEST(CompareSplit, TrimsAndSkipsEmptyItems) {
  EXPECT_EQ(split_list(" builtin, povray,,blender "),
            (std::vector<std::string>{"builtin", "povray", "blender"}));
  EXPECT_TRUE(split_list("").empty());
}
