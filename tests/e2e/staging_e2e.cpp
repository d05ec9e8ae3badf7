// Hosts without a shared file system: scripts/cluster --hide gives every host but the first an
// empty folder where the scenes are, so the ranks there cannot read them. The dispatcher sends
// those hosts the scene and every file it reads (--stage, automatic here), and the frame is
// bit-identical to one process's; a second run finds every file already there (by hash).
// With --no-stage the job is refused with the rank, its host and the way out.
#include "cluster.h"
#include "harness.h"

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <regex>

using namespace e2e;
using nlohmann::json;

namespace {

const char* kScene = R"(#include "colors.inc"
#include "parts/floor.inc"
camera { location <0, 2, -6> look_at <0, 0.6, 0> angle 50 }
light_source { <4, 6, -5> color White }
object { Floor }
sphere { <-1.2, 0.8, 0> 0.8 pigment { image_map { png "tex.png" } scale 1.6 translate <-2, 0, 0> } }
box { <0.9, 0, -1.2> <2.0, 1.1, -0.1> rotate y*25 pigment { color rgb <0.2, 0.4, 1> } }
)";

const char* kFloor =
    R"(#declare Floor = plane { y, 0 pigment { checker color rgb 0.9 color rgb 0.2 scale 0.7 } };
)";

// A .blend whose floor wears an external image, referenced relative to the file (//tex.png).
const char* kMakeBlend = R"(import sys, bpy
out, tex = sys.argv[sys.argv.index("--") + 1:]
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.render.engine = "CYCLES"
scene.cycles.samples = 4
scene.render.resolution_x, scene.render.resolution_y = 64, 48
scene.render.image_settings.file_format = "OPEN_EXR"
bpy.ops.wm.save_as_mainfile(filepath=out)
bpy.ops.mesh.primitive_plane_add(size=6)
material = bpy.data.materials.new("textured")
material.use_nodes = True
image = material.node_tree.nodes.new("ShaderNodeTexImage")
image.image = bpy.data.images.load(tex)
image.image.filepath = "//" + tex.rsplit("/", 1)[1]
bsdf = material.node_tree.nodes["Principled BSDF"]
material.node_tree.links.new(image.outputs["Color"], bsdf.inputs["Base Color"])
bpy.context.object.data.materials.append(material)
bpy.ops.object.camera_add(location=(0, -5, 4), rotation=(0.9, 0, 0))
scene.camera = bpy.context.object
bpy.ops.object.light_add(type="SUN", location=(0, 0, 5))
bpy.ops.wm.save_as_mainfile(filepath=out)
)";

void write_texture(const fs::path& p) {
  std::vector<unsigned char> px;
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 16; ++x)
      for (int c = 0; c < 3; ++c)
        px.push_back(static_cast<unsigned char>((x * 37 + y * 11 + c * 80) % 256));
  auto out = OIIO::ImageOutput::create(p.string());
  ASSERT_TRUE(out);
  ASSERT_TRUE(out->open(p.string(), OIIO::ImageSpec(16, 16, 3, OIIO::TypeDesc::UINT8)));
  ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, px.data()));
  out->close();
}

struct Staging : DispatcherTest {
  Hosts hosts;
  fs::path scenes, tmp;

  void SetUp() override {
    DispatcherTest::SetUp();
    scenes = dir / "scenes";
    tmp = dir / "tmp";  // the ranks' TMPDIR: the staging store starts empty in every test
    fs::create_directories(scenes / "parts");
    fs::create_directories(tmp);
    ASSERT_TRUE(hosts.up(3, ::testing::UnitTest::GetInstance()->current_test_info()->name(), dir,
                         true, scenes));
    std::printf("%s", hosts.up_log.c_str());
    write("scenes/scene.pov", kScene);
    write("scenes/parts/floor.inc", kFloor);
    write_texture(scenes / "tex.png");
  }
  void TearDown() override {
    EXPECT_TRUE(hosts.down(dir));
    DispatcherTest::TearDown();
  }

  Result render_on_cluster(const std::vector<std::string>& args) {
    const std::vector<std::string> argv =
        hosts.mpirun(3) +
        std::vector<std::string>{"-x", "TMPDIR=" + tmp.string(), kBinary.string(), "render"};
    return run(argv + args, dir);
  }

  // "staged F file(s), B bytes, to H host(s) in S s: X bytes sent, K file(s) already there"
  struct Staged {
    int files = 0, hosts = 0, kept = 0;
    long long bytes = 0, sent = 0;
    double seconds = 0;
  };
  static std::optional<Staged> staged(const std::string& err) {
    static const std::regex line(
        R"(staged (\d+) file\(s\), (\d+) bytes, to (\d+) host\(s\) in ([0-9.]+) s: (\d+) bytes sent, (\d+) file)");
    std::smatch m;
    if (!std::regex_search(err, m, line)) return std::nullopt;
    return Staged{std::stoi(m[1]),  std::stoi(m[3]),  std::stoi(m[6]),
                  std::stoll(m[2]), std::stoll(m[5]), std::stod(m[4])};
  }

  // The hidden hosts render from a staged copy, bit-identical to one process; run again, every
  // file is already there and nothing is sent.
  void expect_staged_like_one_process(const std::vector<std::string>& job, const std::string& ext,
                                      int at_least_files) {
    Result one = render(0, job + std::vector<std::string>{"-o", "one." + ext});
    ASSERT_EQ(one.code, 0) << one.err;
    Result many = render_on_cluster(job + std::vector<std::string>{"-o", "cluster." + ext});
    ASSERT_EQ(many.code, 0) << many.out << many.err;
    auto first = staged(many.err);
    ASSERT_TRUE(first) << many.err;
    EXPECT_EQ(first->hosts, 2);
    EXPECT_GE(first->files, at_least_files);
    EXPECT_EQ(first->sent, 2 * first->bytes) << "each host is sent every file once";
    Image a = read_image(dir / ("one." + ext)), b = read_image(dir / ("cluster." + ext));
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_TRUE(a.pixels == b.pixels) << "the staged render differs from one process's";
    json rep = json::parse(slurp(dir / ("cluster." + ext + ".report.json")));
    std::set<std::string> names;
    for (auto& w : rep["workers"]) names.insert(w["host"].get<std::string>());
    EXPECT_EQ(names, (std::set<std::string>{"node2", "node3"})) << rep["workers"].dump();

    Result again = render_on_cluster(job + std::vector<std::string>{"-o", "again." + ext});
    ASSERT_EQ(again.code, 0) << again.err;
    auto second = staged(again.err);
    ASSERT_TRUE(second) << again.err;
    EXPECT_EQ(second->sent, 0);
    EXPECT_EQ(second->kept, 2 * second->files);
    EXPECT_TRUE(read_image(dir / ("again." + ext)).pixels == a.pixels);
    std::printf(
        "staging %s: %d file(s), %lld bytes, to %d hosts: %lld bytes sent in %.3f s; "
        "again: %lld bytes sent, %d kept, in %.3f s\n",
        ext.c_str(), first->files, first->bytes, first->hosts, first->sent, first->seconds,
        second->sent, second->kept, second->seconds);
  }
};

}  // namespace

TEST_F(Staging, BuiltinSceneWithIncludesAndImageMap) {
  expect_staged_like_one_process({(scenes / "scene.pov").string(), "--width", "64", "--height",
                                  "48", "--spp", "4", "--bucket-size", "16", "--threads", "1"},
                                 "exr", 3);
}

TEST_F(Staging, PovraySceneFoundByPovrayItself) {
  expect_staged_like_one_process({(scenes / "scene.pov").string(), "--engine", "povray", "--width",
                                  "64", "--height", "48", "--threads", "1"},
                                 "png", 3);
}

TEST_F(Staging, BlendWithExternalImage) {
  write("make_blend.py", kMakeBlend);
  Result made = run({"blender", "-b", "--factory-startup", "-noaudio", "--python",
                     (dir / "make_blend.py").string(), "--", (scenes / "tex.blend").string(),
                     (scenes / "tex.png").string()},
                    dir);
  ASSERT_EQ(made.code, 0) << made.out << made.err;
  expect_staged_like_one_process(
      {(scenes / "tex.blend").string(), "--bucket-size", "16", "--threads", "1"}, "exr", 2);
}

// A job file beside the scene: it is staged too, and its relative scene path holds.
TEST_F(Staging, JobFileBesideTheScene) {
  write("scenes/job.toml", "scene = \"scene.pov\"\nwidth = 48\nheight = 32\nspp = 2\n");
  Result one = render(0, {(scenes / "job.toml").string(), "-o", "one.exr"});
  ASSERT_EQ(one.code, 0) << one.err;
  Result many = render_on_cluster({(scenes / "job.toml").string(), "-o", "cluster.exr"});
  ASSERT_EQ(many.code, 0) << many.err;
  auto s = staged(many.err);
  ASSERT_TRUE(s) << many.err;
  EXPECT_EQ(s->files, 4);  // job.toml, scene.pov, parts/floor.inc, tex.png
  EXPECT_TRUE(read_image(dir / "one.exr").pixels == read_image(dir / "cluster.exr").pixels);
}

// --no-stage: the rank that cannot read the scene is named, with its host and the way out.
TEST_F(Staging, NoStageNamesTheRankAndHost) {
  Result r = render_on_cluster({(scenes / "scene.pov").string(), "--width", "32", "--height", "24",
                                "--no-stage", "-o", "out.exr"});
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("rank 1 on host node2 cannot read " + (scenes / "scene.pov").string() +
                       "; use --stage or a shared file system"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(dir / "out.exr"));
}
