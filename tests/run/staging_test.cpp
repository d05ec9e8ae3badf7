#include "dispatcher/run/staging.h"

#include "dispatcher/core/errors.h"

#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <fstream>
#include <sstream>

namespace fs = std::filesystem;
using namespace dispatcher;

namespace {

struct StagingStore : ::testing::Test {
  fs::path dir;
  void SetUp() override {
    dir = fs::temp_directory_path() / ("staging_test_" + std::to_string(getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir / "scene" / "parts");
  }
  void TearDown() override { fs::remove_all(dir); }
  void write(const fs::path& p, const std::string& text) {
    std::ofstream(p, std::ios::binary) << text;
  }
  static std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  static std::vector<std::uint8_t> bytes(const std::string& s) { return {s.begin(), s.end()}; }
};

}  // namespace

TEST_F(StagingStore, AManifestRoundTripsAndItsIdFollowsTheContents) {
  write(dir / "scene" / "a.pov", "#include \"parts/b.inc\"\n");
  write(dir / "scene" / "parts" / "b.inc", "#declare B = 1;\n");
  const Manifest m = make_manifest({dir / "scene" / "a.pov", dir / "scene" / "parts" / "b.inc",
                                    dir / "scene" / "a.pov"});  // the repeat is dropped
  ASSERT_EQ(m.files.size(), 2u);
  EXPECT_EQ(m.files[0].size, 23u);
  const Manifest back = Manifest::decode(m.encode());
  ASSERT_EQ(back.files.size(), 2u);
  EXPECT_EQ(back.files[1].path, m.files[1].path);
  EXPECT_EQ(back.files[1].hash, m.files[1].hash);
  EXPECT_EQ(back.id(), m.id());
  write(dir / "scene" / "parts" / "b.inc", "#declare B = 2;\n");
  EXPECT_NE(make_manifest({dir / "scene" / "a.pov", dir / "scene" / "parts" / "b.inc"}).id(),
            m.id());
  EXPECT_THROW(Manifest::decode("[1, 2"), Error);
  EXPECT_THROW(make_manifest({dir / "missing.pov"}), Error);
}

// Found by fuzzing (tests/fuzz/wire_fuzz.cpp): an entry of fewer than three fields was read
// past its end. A damaged list is an error saying which entry, never a crash.
TEST(StagingManifest, ADamagedListIsAnErrorNotACrash) {
  auto error = [](const std::string& text) {
    try {
      Manifest::decode(text);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error(R"([["/scenes@/demo.povbcdef"],["/scenes/a.inc",26,"42"]])"),
            "staging: a damaged list of files (entry 1 is not [path, size, hash])");
  EXPECT_EQ(error(R"([["/scenes/d",431,"0123456789a`cf"],[""]])"),
            "staging: a damaged list of files (entry 2 is not [path, size, hash])");
  EXPECT_EQ(error(R"({"a": 1})"), "staging: a damaged list of files (not a list)");
  EXPECT_EQ(error(R"([["/a", -1, "42"]])"),
            "staging: a damaged list of files (entry 1 is not [path, size, hash])");
}

// A host keeps what it has by hash, takes only matching bytes, and the copy mirrors the
// original paths so that relative references between the files hold.
TEST_F(StagingStore, KeepsWhatItHasAndMirrorsThePaths) {
  write(dir / "scene" / "a.pov", "scene");
  write(dir / "scene" / "parts" / "b.inc", "include");
  const Manifest m = make_manifest({dir / "scene" / "a.pov", dir / "scene" / "parts" / "b.inc"});
  const StageStore store(dir / "store");
  struct stat st {};
  ASSERT_EQ(::stat((dir / "store").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0700u);
  EXPECT_EQ(store.missing(m), (std::vector<std::size_t>{0, 1}));
  EXPECT_THROW(store.put(m.files[0], bytes("SCENE")), Error);  // not the bytes hashed
  store.put(m.files[0], bytes("scene"));
  EXPECT_EQ(store.missing(m), (std::vector<std::size_t>{1}));
  store.put(m.files[1], bytes("include"));
  EXPECT_TRUE(store.missing(m).empty());
  store.link(m);
  store.link(m);  // again: nothing changes
  const fs::path a = store.staged(m, m.files[0].path), b = store.staged(m, m.files[1].path);
  EXPECT_EQ(slurp(a), "scene");
  EXPECT_EQ(b.parent_path().parent_path(), a.parent_path());
  EXPECT_EQ(slurp(a.parent_path() / "parts" / "b.inc"), "include");

  // A damaged object is sent again.
  write(dir / "store" / "objects" / (std::to_string(m.files[1].size) + "-" + m.files[1].hash),
        "incluDe");
  EXPECT_EQ(store.missing(m), (std::vector<std::size_t>{1}));
}
