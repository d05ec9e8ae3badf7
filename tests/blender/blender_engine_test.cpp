// The Blender engine in-process (no MPI): options, capabilities, the command line it starts
// Blender with, and, with the real `blender`, buckets, restarts after a crash, timeouts and
// start-up errors.
#include "adapters/blender/blender_engine.h"

#include "adapters/blender/blender_process.h"

#include <gtest/gtest.h>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <fstream>
#include <thread>

using namespace dispatcher;
using namespace dispatcher::blender;
namespace fs = std::filesystem;

namespace {

const fs::path kSource = DISPATCHER_SOURCE_DIR;

// Runs make_scene.py; the scene is 64x48, 8 samples, frames 1-3 unless `args` say otherwise.
void make_scene(const fs::path& blend, std::vector<std::string> args = {}) {
  std::vector<std::string> argv{
      "blender",  "-b",           "--factory-startup",
      "-noaudio", "--python",     (kSource / "jobs/blender/make_scene.py").string(),
      "--",       blend.string(), "--samples",
      "8"};
  argv.insert(argv.end(), args.begin(), args.end());
  std::vector<char*> p;
  for (auto& a : argv) p.push_back(a.data());
  p.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  ASSERT_EQ(posix_spawnp(&pid, "blender", &fa, nullptr, p.data(), environ), 0);
  posix_spawn_file_actions_destroy(&fa);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "make_scene.py failed";
  ASSERT_TRUE(fs::exists(blend));
}

EngineJob job_for(const fs::path& blend) {
  EngineJob job;
  job.scene = blend;
  job.width = 64, job.height = 48;
  job.spp = 8;
  job.threads = 1;
  job.frames = {1, 2, 3};
  for (auto& spec : options()) job.options.values[spec.key] = spec.default_value;
  return job;
}

Bucket bucket(int x0, int y0, int x1, int y1, int frame = 1) {
  Bucket b;
  b.frame = frame;
  b.rect = {x0, y0, x1, y1};
  b.sample_begin = 0, b.sample_end = 8;
  return b;
}

bool alive(pid_t pid) { return pid > 0 && ::kill(pid, 0) == 0; }

}  // namespace

TEST(BlenderOptions, DeclaresTheBlenderTable) {
  std::vector<std::string> keys;
  for (auto& s : options()) keys.push_back(s.key);
  for (auto* k : {"samples", "scene", "camera", "view_layer", "device", "color_management"})
    EXPECT_NE(std::find(keys.begin(), keys.end(), k), keys.end()) << k;
  auto device =
      std::find_if(options().begin(), options().end(), [](auto& s) { return s.key == "device"; });
  EXPECT_EQ(std::get<std::string>(device->default_value), "CPU");
}

TEST(BlenderCapabilities, AnyPixelEdgeRgbaAndSampleRangesOfTheJobsSpp) {
  BlenderEngine engine;
  EngineJob job = job_for("x.blend");
  Capabilities c = engine.capabilities(job);
  EXPECT_TRUE(c.sample_ranges);
  EXPECT_EQ(c.block_grid, 0);
  EXPECT_EQ(c.channels, 4);
  job.options.values["samples"] = 8LL;  // the same as spp
  EXPECT_TRUE(engine.capabilities(job).sample_ranges);
  job.options.values["samples"] = 64LL;  // cannot be cut into the job's sample ranges
  EXPECT_FALSE(engine.capabilities(job).sample_ranges);
}

TEST(BlenderInstall, MissingFromPathIsAnError) {
  std::string old = std::getenv("PATH") ? std::getenv("PATH") : "";
  setenv("PATH", "/nonexistent", 1);
  try {
    check_installed();
    ADD_FAILURE() << "no error without blender on PATH";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("PATH"), std::string::npos) << e.what();
  }
  setenv("PATH", old.c_str(), 1);
  EXPECT_NO_THROW(check_installed());
}

TEST(BlenderLaunch, ScriptsStayOffUnlessTrustedAndArgumentsComeInOrder) {
  Launch l{"shot.blend", "worker.py", "/tmp", 3, false};
  auto a = blender_arguments(l, 3);
  auto at = [&](const std::string& s) { return std::find(a.begin(), a.end(), s) - a.begin(); };
  EXPECT_EQ(a.front(), "blender");
  EXPECT_LT(at("-b"), at("shot.blend"));
  EXPECT_LT(at("-Y"), at("shot.blend"));
  EXPECT_EQ(at("-y"), long(a.size()));
  EXPECT_LT(at("--python-exit-code"), at("--python"));  // must be set before the script runs
  EXPECT_LT(at("shot.blend"), at("--python"));          // arguments apply in order
  EXPECT_EQ(a[at("-t") + 1], "3");
  EXPECT_EQ(a[at("--") + 1], "--fd");
  l.trust_scene = true;
  a = blender_arguments(l, 3);
  EXPECT_NE(at("-y"), long(a.size()));
  EXPECT_EQ(at("-Y"), long(a.size()));
}

TEST(BlenderLaunch, FindsItsWorkerScript) {
  fs::path script = worker_script();
  ASSERT_FALSE(script.empty());
  EXPECT_TRUE(fs::is_regular_file(script));
}

// With the real Blender, on a scene generated on first use (once per process).
class BlenderRun : public ::testing::Test {
protected:
  static fs::path dir;
  static void SetUpTestSuite() {
    dir = fs::temp_directory_path() / ("blender_engine_test_" + std::to_string(getpid()));
    fs::create_directories(dir);
  }
  static void TearDownTestSuite() { fs::remove_all(dir); }
  static fs::path scene() {
    if (!fs::exists(dir / "scene.blend")) make_scene(dir / "scene.blend");
    return dir / "scene.blend";
  }
};
fs::path BlenderRun::dir;

TEST_F(BlenderRun, RendersBucketsWithOneBlender) {
  BlenderEngine engine;
  engine.prepare(job_for(scene()));
  EXPECT_EQ(engine.starts(), 1);
  Tile a = engine.render(bucket(0, 0, 16, 16));
  ASSERT_EQ(a.channels, 4);
  ASSERT_EQ(a.pixels.size(), 16u * 16 * 4);
  EXPECT_EQ(a.encoding, Encoding::Linear);
  double sum = 0;
  for (size_t i = 0; i < a.pixels.size(); i += 4) {
    sum += a.pixels[i] + a.pixels[i + 1] + a.pixels[i + 2];
    EXPECT_EQ(a.pixels[i + 3], 1.f);  // no film transparency: opaque
  }
  EXPECT_GT(sum, 0);
  Tile b = engine.render(bucket(37, 11, 64, 48, 3));  // an unaligned one, on another frame
  EXPECT_EQ(b.pixels.size(), 27u * 37 * 4);
  EXPECT_EQ(engine.starts(), 1);
}

TEST_F(BlenderRun, ReadsTheScenesFrameRange) {
  make_scene(dir / "range.blend", {"--frames", "4-9"});
  BlenderEngine engine;
  EXPECT_EQ(engine.scene_defaults(job_for(dir / "range.blend"), false).frames,
            (std::vector<int>{4, 5, 6, 7, 8, 9}));
}

TEST_F(BlenderRun, ReadsWhatTheFileSaysAboutItsRenderAndKeepsThatBlender) {
  make_scene(dir / "own.blend", {"--width",      "101",      "--height",        "77",
                                 "--percentage", "63",       "--frame-current", "2",
                                 "--format",     "PNG",      "--color-depth",   "16",
                                 "--view",       "Standard", "--look",          "High Contrast",
                                 "--exposure",   "0.5",      "--gamma",         "1.25",
                                 "--cameras",    "2"});
  BlenderEngine engine;
  EngineJob job = job_for(dir / "own.blend");
  engine.start_early(job);
  SceneDefaults d = engine.scene_defaults(job, /*prepare_follows=*/true);
  EXPECT_EQ(d.width, 63);   // 101 x 63 %, rounded down as Blender does
  EXPECT_EQ(d.height, 48);  // 77 x 63 %
  EXPECT_EQ(d.property["width"], "render.resolution 101x77 at 63 %");
  EXPECT_EQ(d.spp, 8);
  EXPECT_EQ(d.frame, 2);
  EXPECT_EQ(d.frames, (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(d.bit_depth, 16);
  ASSERT_TRUE(d.display);
  EXPECT_EQ(d.display->display, "sRGB");
  EXPECT_EQ(d.display->view, "Standard");
  EXPECT_EQ(d.display->look, "High Contrast");
  EXPECT_FLOAT_EQ(d.display->exposure, 0.5f);
  EXPECT_FLOAT_EQ(d.display->gamma, 1.25f);
  EXPECT_FLOAT_EQ(d.display->dither, 1.f);  // Blender's default for a new file
  EXPECT_TRUE(fs::exists(d.display->config)) << d.display->config;
  EXPECT_TRUE(d.display_refusal.empty());
  bool camera_noted = false;
  for (auto& n : d.notes)
    camera_noted |= n.find("camera 'Camera.1' (the scene's)") != std::string::npos;
  EXPECT_TRUE(camera_noted);
  // The Blender that answered renders: one start.
  job.width = 63, job.height = 48;
  engine.prepare(job);
  EXPECT_EQ(engine.starts(), 1);
  EXPECT_EQ(engine.render(bucket(0, 0, 8, 8)).pixels.size(), 8u * 8 * 4);

  job.options.values["color_management"] = std::string("srgb");
  BlenderEngine plain;
  EXPECT_FALSE(plain.scene_defaults(job, false).display);
}

TEST_F(BlenderRun, ABadCameraOrViewLayerIsAnErrorWhenTheFileIsRead) {
  BlenderEngine engine;
  EngineJob job = job_for(scene());
  job.options.values["camera"] = std::string("Nope");
  try {
    engine.scene_defaults(job, false);
    ADD_FAILURE() << "a missing camera went unnoticed";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("[blender] camera: the file has no camera object 'Nope' "
                                         "(cameras: 'Camera')"),
              std::string::npos)
        << e.what();
  }
  job.options.values["camera"] = std::string();
  job.options.values["view_layer"] = std::string("Nope");
  try {
    engine.scene_defaults(job, false);
    ADD_FAILURE() << "a missing view layer went unnoticed";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("has no view layer 'Nope' (it has 'ViewLayer')"),
              std::string::npos)
        << e.what();
  }
}

TEST_F(BlenderRun, RestartsOnceAfterACrashThenGivesUp) {
  BlenderEngine engine;
  engine.prepare(job_for(scene()));
  // Dead between buckets: the next bucket simply gets a new Blender.
  pid_t pid = engine.blender_pid();
  ::kill(pid, SIGKILL);
  siginfo_t info;
  waitid(P_PID, pid, &info, WEXITED | WNOWAIT);  // gone (the engine reaps it)
  Tile t = engine.render(bucket(0, 0, 8, 8));
  EXPECT_EQ(t.pixels.size(), 8u * 8 * 4);
  EXPECT_EQ(engine.starts(), 2);

  // Dead in the middle of a (long) bucket: that bucket fails, with how Blender ended.
  Bucket slow = bucket(0, 0, 64, 48);
  slow.sample_end = 100000;
  std::thread killer([pid = engine.blender_pid()] {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    ::kill(pid, SIGKILL);
  });
  try {
    engine.render(slow);
    ADD_FAILURE() << "a killed Blender rendered a bucket";
  } catch (const FatalError& e) {
    ADD_FAILURE() << "the bucket of a crash must stay retryable: " << e.what();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("signal 9"), std::string::npos) << e.what();
  }
  killer.join();
  // Restarted once already: a third Blender is not started, the job must stop.
  EXPECT_THROW(engine.render(bucket(0, 0, 8, 8)), FatalError);
  EXPECT_EQ(engine.starts(), 2);
}

TEST_F(BlenderRun, BucketTimeoutKillsAHungBlender) {
  BlenderEngine engine;
  EngineJob job = job_for(scene());
  job.bucket_timeout = 1;
  engine.prepare(job);
  pid_t pid = engine.blender_pid();
  ::kill(pid, SIGSTOP);  // hung
  auto t0 = std::chrono::steady_clock::now();
  try {
    engine.render(bucket(0, 0, 8, 8));
    ADD_FAILURE() << "a stopped Blender rendered a bucket";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bucket_timeout"), std::string::npos) << e.what();
  }
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5));
  EXPECT_FALSE(alive(pid));
  Tile t = engine.render(bucket(0, 0, 8, 8));  // a new Blender takes over
  EXPECT_EQ(t.pixels.size(), 8u * 8 * 4);
  EXPECT_EQ(engine.starts(), 2);
}

TEST_F(BlenderRun, SaysOnceWhichWholeFrameEffectsAreOffForBuckets) {
  make_scene(dir / "denoised.blend", {"--adaptive", "--denoise"});
  BlenderEngine engine;
  engine.prepare(job_for(dir / "denoised.blend"));
  auto notes = engine.notes();
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_NE(notes[0].find("adaptive sampling"), std::string::npos) << notes[0];
  EXPECT_NE(notes[0].find("denoising"), std::string::npos) << notes[0];
}

TEST_F(BlenderRun, StartUpErrorsQuoteBlender) {
  BlenderEngine engine;
  EngineJob job = job_for(scene());
  job.options.values["view_layer"] = std::string("Nope");
  try {
    engine.prepare(job);
    ADD_FAILURE() << "an unknown view layer was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("view_layer"), std::string::npos) << e.what();
  }

  make_scene(dir / "nocam.blend", {"--no-camera"});
  try {
    BlenderEngine again;
    again.prepare(job_for(dir / "nocam.blend"));
    ADD_FAILURE() << "a scene without camera was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("Error: "), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("camera"), std::string::npos) << e.what();
  }
}

TEST_F(BlenderRun, APythonExceptionInTheWorkerIsReportedWithItsMessage) {
  fs::path script = dir / "broken_worker.py";
  std::ofstream(script) << "raise RuntimeError('the worker is broken')\n";
  BlenderProcess p(Launch{scene(), script, dir, 1, false});
  try {
    p.request({{"op", "info"}});
    ADD_FAILURE() << "a broken worker answered";
  } catch (const BlenderGone& e) {
    std::string what = e.what();
    EXPECT_NE(what.find("Python exception"), std::string::npos) << what;
    EXPECT_NE(what.find("RuntimeError: the worker is broken"), std::string::npos) << what;
  }
}
