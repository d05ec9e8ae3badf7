// Writes the seed corpora scripts/fuzz cannot copy from elsewhere into DIR: wire/ holds a
// message of every kind (and a staging list of files), journal/ a small real journal.
#include "dispatcher/run/journal.h"
#include "dispatcher/run/staging.h"
#include "dispatcher/run/wire.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

using namespace dispatcher;
namespace fs = std::filesystem;

namespace {

void write(const fs::path& p, const std::vector<std::uint8_t>& bytes) {
  std::ofstream(p, std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
}

Message result(int id, int x0) {
  Message m(Message::Kind::Result);
  m.tile.bucket = {id, 1, {x0, 0, x0 + 2, 2}, 0, 4};
  m.tile.channels = 3;
  m.tile.pixels.assign(2 * 2 * 3, 0.25f);
  m.tile.seconds = 0.5, m.tile.cpu_seconds = 0.4, m.start = 1, m.end = 1.5;
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: fuzz_seeds DIR\n");
    return 2;
  }
  const fs::path dir = argv[1];
  fs::create_directories(dir / "wire");
  fs::create_directories(dir / "journal");
  const Bucket b{3, 1, {0, 0, 16, 16}, 0, 8};
  write(dir / "wire/order-bucket", encode(Order::render(b)));
  write(dir / "wire/order-revoke", encode(Order::revoke(3)));
  write(dir / "wire/order-stop", encode(Order::stop(true)));
  Message hello(Message::Kind::Hello);
  hello.hello = {true, "", "node1", 8, 0.5, {"depth_of_field"}, {"a note"}};
  write(dir / "wire/message-hello", encode(hello));
  write(dir / "wire/message-result", encode(result(3, 0)));
  Message failed(Message::Kind::Failed);
  failed.bucket = 3, failed.error = "engine crashed", failed.start = 1, failed.end = 2;
  write(dir / "wire/message-failed", encode(failed));
  Message bye(Message::Kind::Bye);
  bye.bye = {2, 10.5, 0.7};
  write(dir / "wire/message-bye", encode(bye));
  write(dir / "wire/message-heartbeat", encode(Message(Message::Kind::Heartbeat)));
  const std::string manifest =
      Manifest{{{"/scenes/demo.pov", 431, "0123456789abcdef"}, {"/scenes/a.inc", 12, "42"}}}
          .encode();
  write(dir / "wire/manifest", {manifest.begin(), manifest.end()});
  {  // a journal as the master writes it: its header, two buckets, a frame written
    const nlohmann::json identity = {{"engine", "builtin"},
                                     {"files", {{"scene.pov", "0123456789abcdef"}}},
                                     {"settings", {{"width", 4}, {"height", 2}, {"spp", 4}}}};
    Journal journal(dir / "journal/out.png.journal", identity, 0);
    journal.append(result(0, 0));
    journal.append(result(1, 2));
    journal.frame_written(1);
    journal.sync();
  }
  return 0;
}
