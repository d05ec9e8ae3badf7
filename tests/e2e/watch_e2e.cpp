// Watching a render: the live page (--serve) opened in headless Chromium while a real run under
// mpirun is under way, its /status, and <output>.report.html after it. The run is held in the
// middle by a stand-in `povray` that renders the first buckets and then waits for the test's
// word, so the page is looked at mid-run whatever the machine's load.
#include "daemon.h"
#include "harness.h"

#include <nlohmann/json.hpp>

#include <httplib.h>

#include <regex>
#include <set>

namespace e2e {
namespace {
using nlohmann::json;

const char* kScene = R"(
camera { location <0, 1.5, -4> look_at <0, 0.5, 0> }
light_source { <3, 5, -3> color rgb 1 }
plane { y, 0 pigment { checker color rgb 0.8 color rgb 0.2 } }
sphere { <0, 0.8, 0>, 0.8 pigment { color rgb <0.9, 0.2, 0.2> } finish { phong 0.6 } }
)";

struct Page {
  int images = -1, loaded = -1, errors = -1, updates = -1, frames = -1;
  std::string console;  // what the page wrote to the console (nothing, for a clean page)
  std::string dom;
};

struct Watch : DispatcherTest {
  // Opens `url` in headless Chromium and reads back what the page's own checks found.
  Page open(const std::string& url) {
    Result r = run({"chromium", "--headless", "--no-sandbox", "--disable-gpu",
                    "--user-data-dir=" + (dir / "chromium").string(), "--enable-logging=stderr",
                    "--v=0", "--virtual-time-budget=4000", "--dump-dom", url},
                   dir);
    EXPECT_EQ(r.code, 0) << r.err;
    Page p;
    p.dom = r.out;
    std::smatch m;
    if (std::regex_search(r.out, m,
                          std::regex("data-images=\"(\\d+)\" data-loaded=\"(\\d+)\" "
                                     "data-errors=\"(\\d+)\"")))
      p.images = std::stoi(m[1]), p.loaded = std::stoi(m[2]), p.errors = std::stoi(m[3]);
    if (std::regex_search(r.out, m, std::regex("data-updates=\"(\\d+)\" data-frames=\"(\\d+)\"")))
      p.updates = std::stoi(m[1]), p.frames = std::stoi(m[2]);
    std::istringstream lines(r.err);
    for (std::string line; std::getline(lines, line);)
      if (line.find(":CONSOLE") != std::string::npos) p.console += line + "\n";
    return p;
  }

  static std::string tail(const std::string& s) {
    return s.substr(s.size() > 3000 ? s.size() - 3000 : 0);
  }
};

TEST_F(Watch, TheLivePageDuringARunAndTheReportPageAfterIt) {
  write("scene.pov", kScene);
  // Three engine runs go through; every later one waits for the file `go`.
  fs::create_directories(dir / "calls");
  write("bin/povray",
        "#!/bin/sh\nn=$(ls " + (dir / "calls").string() + " | wc -l)\ntouch " +
            (dir / "calls").string() + "/$$\nif [ \"$n\" -ge 3 ]; then\n  while [ ! -e " +
            (dir / "go").string() + " ]; do sleep 0.1; done\nfi\nexec /usr/bin/povray \"$@\"\n");
  chmod((dir / "bin/povray").c_str(), 0755);
  const std::string path = (dir / "bin").string() + ":" + std::getenv("PATH");

  Daemon job;
  // `env` sets PATH for mpirun and the ranks it starts.
  ASSERT_TRUE(job.start(
      std::vector<std::string>{"env", "PATH=" + path} + mpirun(3) +
          std::vector<std::string>{kBinary.string(), "render", "scene.pov", "--engine", "povray",
                                   "--set", "povray.sandbox=false", "--width", "128", "--height",
                                   "64", "--bucket-size", "32", "-o", "out.png", "--serve", "0"},
      dir, dir / "job.log"));
  // The master says where it serves (port 0: a free one).
  int port = 0;
  const std::regex where("watch the render at http://127\\.0\\.0\\.1:(\\d+)/");
  for (auto until = std::chrono::steady_clock::now() + std::chrono::minutes(2);
       !port && job.running() && std::chrono::steady_clock::now() < until;
       std::this_thread::sleep_for(std::chrono::milliseconds(100))) {
    std::smatch m;
    const std::string log = job.log();
    if (std::regex_search(log, m, where)) port = std::stoi(m[1]);
  }
  ASSERT_GT(port, 0) << job.log();
  const std::string url = "http://127.0.0.1:" + std::to_string(port) + "/";

  // /status, until the first buckets are in and the others wait on the stand-in engine.
  httplib::Client client("127.0.0.1", port);
  json status;
  for (auto until = std::chrono::steady_clock::now() + std::chrono::minutes(3);
       std::chrono::steady_clock::now() < until;
       std::this_thread::sleep_for(std::chrono::milliseconds(200))) {
    auto res = client.Get("/status");
    ASSERT_TRUE(res) << job.log();
    status = json::parse(res->body);
    if (status["phase"] == "rendering" && status["progress"]["done"].get<int>() >= 1 &&
        fs::exists(dir / "calls") &&
        std::distance(fs::directory_iterator(dir / "calls"), fs::directory_iterator{}) >= 4)
      break;
  }
  ASSERT_EQ(status["phase"], "rendering") << status.dump(1) << job.log();
  EXPECT_EQ(status["job"]["width"], 128);
  EXPECT_EQ(status["job"]["mpi_ranks"], 3);
  EXPECT_EQ(status["progress"]["buckets"], 8);
  ASSERT_EQ(status["buckets"].size(), 8u);
  std::set<std::string> states;
  for (auto& b : status["buckets"]) states.insert(b["state"].get<std::string>());
  EXPECT_TRUE(states.count("done")) << status.dump(1);
  EXPECT_TRUE(states.count("rendering")) << status.dump(1);
  ASSERT_EQ(status["ranks"].size(), 2u);
  for (auto& r : status["ranks"]) {
    EXPECT_FALSE(r["host"].get<std::string>().empty());
    EXPECT_EQ(r["state"], "rendering") << r.dump();
  }
  ASSERT_EQ(status["frames"].size(), 1u);
  EXPECT_FALSE(status["frames"][0]["written"]);
  // Read-only.
  auto post = client.Post("/status", "{}", "application/json");
  ASSERT_TRUE(post);
  EXPECT_EQ(post->status, 405);

  // The live page in Chromium, mid-run: its frame preview loaded, several updates, no errors.
  Page live = open(url);
  EXPECT_EQ(live.images, 1) << tail(live.dom);
  EXPECT_EQ(live.loaded, 1) << tail(live.dom);
  EXPECT_EQ(live.errors, 0) << tail(live.dom);
  EXPECT_GE(live.updates, 2) << tail(live.dom);
  EXPECT_GE(live.frames, 1) << tail(live.dom);
  EXPECT_EQ(live.console, "");
  EXPECT_NE(live.dom.find("<td class=\"l\">rendering</td>"), std::string::npos) << tail(live.dom);

  // Let it finish: the image, the report and its page; the server is gone with the job.
  write("go", "");
  ASSERT_EQ(job.wait(std::chrono::minutes(3)), 0) << job.log();
  EXPECT_FALSE(client.Get("/status"));
  ASSERT_TRUE(fs::exists(dir / "out.png")) << job.log();
  EXPECT_NE(job.log().find("page: out.png.report.html"), std::string::npos) << job.log();

  const std::string html = slurp(dir / "out.png.report.html");
  EXPECT_EQ(html.find("http://"), std::string::npos);  // nothing from the network
  EXPECT_EQ(html.find("https://"), std::string::npos);
  Page report = open("file://" + (dir / "out.png.report.html").string());
  // The image, the complexity and node maps, the timeline and the buckets-per-rank chart.
  EXPECT_EQ(report.images, 5) << tail(report.dom);
  EXPECT_EQ(report.loaded, 5) << tail(report.dom);
  EXPECT_EQ(report.errors, 0) << tail(report.dom);
  EXPECT_EQ(report.console, "");
}

}  // namespace
}  // namespace e2e
