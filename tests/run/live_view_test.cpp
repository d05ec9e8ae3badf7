// The live view (--serve) without mpirun: the real master over virtual ranks publishes its
// snapshots; the server answers over loopback.
#include "dispatcher/run/live_view.h"

#include "dispatcher/run/live_server.h"
#include "dispatcher/run/master.h"
#include "dispatcher/simulate/simulated_link.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include <httplib.h>

#include <filesystem>

using namespace dispatcher;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

// A flat colour per bucket, from its id.
Tile flat_tile(const Bucket& b) {
  Tile t;
  for (long long i = 0; i < b.rect.area(); ++i)
    for (int k = 0; k < 3; ++k) t.pixels.push_back(float((b.id * 7 + k * 3) % 10) / 10.f);
  return t;
}

struct Watched : ::testing::Test {
  fs::path dir = fs::temp_directory_path() / ("live_view_test_" + std::to_string(getpid()));
  Job job;
  Partition part;
  void SetUp() override {
    fs::create_directories(dir);
    job.width = 40, job.height = 24, job.spp = 4, job.bucket_size = 8;
    job.output = dir / "out.png";
    part = partition(job, Capabilities{});
  }
  void TearDown() override { fs::remove_all(dir); }
  RunReport run(LiveView& live, SimulatedLink::Render render) {
    VirtualClock clock;
    std::vector<SimulatedRank> ranks(3);
    for (int i = 0; i < 3; ++i)
      ranks[i].rank = i + 1, ranks[i].host = "node" + std::to_string(i + 1);
    SimulatedLink link(
        ranks, {}, [](const Bucket&) { return 0.1; }, clock, render);
    MasterOptions options;
    options.progress = false;
    options.live = &live;
    return run_master(job, part, link, clock, options);
  }
  // Decodes a PNG from memory.
  std::vector<unsigned char> decode(const std::string& png, int& w, int& h) {
    OIIO::Filesystem::IOMemReader mem(png.data(), png.size());
    auto in = OIIO::ImageInput::open("x.png", nullptr, &mem);
    EXPECT_TRUE(in);
    if (!in) return {};
    w = in->spec().width, h = in->spec().height;
    std::vector<unsigned char> px(size_t(w) * h * 3);
    in->read_image(0, 0, 0, 3, OIIO::TypeDesc::UINT8, px.data());
    return px;
  }
};

}  // namespace

TEST_F(Watched, TheLastSnapshotHasEveryBucketDoneAndEveryRank) {
  LiveView live(job, part, 4);
  EXPECT_EQ(json::parse(live.status_json())["phase"], "starting");  // nothing published yet
  bool failed_once = false;
  auto r = run(live, [&](const Bucket& b, int) {
    if (b.id == 3 && !failed_once) {
      failed_once = true;
      throw Error("engine crashed");
    }
    return flat_tile(b);
  });
  const json s = json::parse(live.status_json());
  EXPECT_EQ(s["phase"], "done");
  EXPECT_EQ(s["progress"]["buckets"], part.buckets.size());
  EXPECT_EQ(s["progress"]["done"], part.buckets.size());
  EXPECT_EQ(s["progress"]["rendered"], part.buckets.size());
  EXPECT_EQ(s["progress"]["failures"], 1);
  EXPECT_EQ(s["eta_seconds"], 0.0);
  ASSERT_EQ(s["buckets"].size(), part.buckets.size());
  for (auto& b : s["buckets"]) {
    EXPECT_EQ(b["state"], b["id"] == 3 ? "retried" : "done") << b.dump();
    EXPECT_EQ(b["rank"], r.buckets[b["id"].get<int>()].rank);
  }
  ASSERT_EQ(s["ranks"].size(), 3u);
  int buckets = 0;
  for (auto& rank : s["ranks"]) {
    EXPECT_EQ(rank["host"], "node" + std::to_string(rank["rank"].get<int>()));
    EXPECT_EQ(rank["state"], "idle");
    EXPECT_TRUE(rank["current"].is_null());
    EXPECT_EQ(rank["colour"].get<std::string>().size(), 7u);
    buckets += rank["buckets"].get<int>();
  }
  EXPECT_EQ(buckets, int(part.buckets.size()));
  ASSERT_EQ(s["frames"].size(), 1u);
  EXPECT_TRUE(s["frames"][0]["written"]);
  EXPECT_EQ(s["outputs"].size(), 1u);
}

TEST_F(Watched, ThePreviewIsTheFrameAsItFillsIn) {
  LiveView live(job, part, 4);
  run(live, [](const Bucket& b, int) { return flat_tile(b); });
  int w = 0, h = 0;
  const auto px = decode(live.frame_png(1), w, h);
  ASSERT_EQ(w, job.width);
  ASSERT_EQ(h, job.height);
  // The written image, read back as 8-bit sRGB, is what the preview shows.
  auto in = OIIO::ImageInput::open(job.output.string());
  ASSERT_TRUE(in);
  std::vector<unsigned char> file(px.size());
  in->read_image(0, 0, 0, 3, OIIO::TypeDesc::UINT8, file.data());
  EXPECT_EQ(px, file);
  EXPECT_TRUE(live.frame_png(2).empty());  // no such frame
}

TEST_F(Watched, SampleRangesShowAsTheirRunningMeanAndLargeFramesAreBoxedDown) {
  job.bucket = BucketKind::Samples, job.bucket_size = 2, job.width = 64, job.height = 32;
  Capabilities caps;
  caps.sample_ranges = true;
  part = partition(job, caps);
  ASSERT_EQ(part.buckets.size(), 2u);
  LiveView live(job, part, 2, 16);  // previews of at most 16 px
  // Samples [0, 2) give 0.2, [2, 4) give 0.6: the mean of all four is 0.4.
  auto tile = [&](const Bucket& b) {
    Tile t;
    t.bucket = b;
    t.pixels.assign(size_t(b.rect.area()) * 3, b.sample_begin == 0 ? 0.2f : 0.6f);
    return t;
  };
  live.add_tile(tile(part.buckets[1]));
  LiveStatus s;
  s.states = {BucketState::Rendering, BucketState::Done};
  s.ranks = {1, 2}, s.attempts = {1, 1};
  ASSERT_TRUE(live.publish(s, 0));
  int w = 0, h = 0;
  auto px = decode(live.frame_png(1), w, h);
  EXPECT_EQ(w, 16);
  EXPECT_EQ(h, 8);
  EXPECT_EQ(px[0], std::lround(255 * srgb_encode(0.6f)));
  live.add_tile(tile(part.buckets[0]));
  EXPECT_FALSE(live.due(0.1));  // a few snapshots a second, no more
  EXPECT_TRUE(live.due(0.3));
  ASSERT_TRUE(live.publish(s, 0.3));
  px = decode(live.frame_png(1), w, h);
  EXPECT_EQ(px[0], std::lround(255 * srgb_encode(0.4f)));
  const json status = json::parse(live.status_json());
  EXPECT_EQ(status["buckets"][0]["state"], "rendering");
  EXPECT_EQ(status["preview"]["scale"], 4);
}

TEST_F(Watched, TheServerAnswersReadOnlyOverLoopback) {
  LiveView live(job, part, 4);
  run(live, [](const Bucket& b, int) { return flat_tile(b); });
  LiveServer server(live, "127.0.0.1", 0);
  ASSERT_GT(server.port(), 0);
  EXPECT_EQ(server.url(), "http://127.0.0.1:" + std::to_string(server.port()) + "/");
  httplib::Client client("127.0.0.1", server.port());
  auto page = client.Get("/");
  ASSERT_TRUE(page);
  EXPECT_EQ(page->status, 200);
  EXPECT_NE(page->body.find("id=\"page-check\""), std::string::npos);
  EXPECT_EQ(page->body.find("http://"), std::string::npos);  // nothing from the network
  EXPECT_EQ(page->body.find("https://"), std::string::npos);
  auto status = client.Get("/status");
  ASSERT_TRUE(status);
  EXPECT_EQ(status->get_header_value("Content-Type"), "application/json");
  EXPECT_EQ(json::parse(status->body)["phase"], "done");
  auto frame = client.Get("/frame.png?frame=1");
  ASSERT_TRUE(frame);
  EXPECT_EQ(frame->status, 200);
  EXPECT_EQ(frame->body.substr(1, 3), "PNG");
  EXPECT_EQ(client.Get("/frame.png?frame=7")->status, 404);
  EXPECT_EQ(client.Get("/frame.png?frame=x")->status, 404);
  // Nothing changes anything.
  auto refused = [](const httplib::Result& res) { return res && res->status == 405; };
  EXPECT_TRUE(refused(client.Post("/status", "", "text/plain")));
  EXPECT_TRUE(refused(client.Put("/", "", "text/plain")));
  EXPECT_TRUE(refused(client.Delete("/status")));
  EXPECT_EQ(client.Get("/status")->body, status->body);
}

TEST_F(Watched, ATakenPortIsAClearError) {
  LiveView live(job, part, 4);
  LiveServer first(live, "127.0.0.1", 0);
  try {
    LiveServer second(live, "127.0.0.1", first.port());
    FAIL() << "bound twice";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("key 'serve': cannot listen on 127.0.0.1:" +
                                         std::to_string(first.port())),
              std::string::npos)
        << e.what();
  }
}
