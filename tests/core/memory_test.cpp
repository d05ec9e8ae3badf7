// Memory sizes as users write them and as messages show them.
#include "dispatcher/core/memory.h"

#include <gtest/gtest.h>

#include <vector>

using namespace dispatcher;

TEST(Memory, SizesTakeKMGTSuffixesInPowersOf1024) {
  EXPECT_EQ(parse_byte_size("0"), 0u);
  EXPECT_EQ(parse_byte_size("1048576"), 1048576u);
  EXPECT_EQ(parse_byte_size("64K"), 64u << 10);
  EXPECT_EQ(parse_byte_size("64k"), 64u << 10);
  EXPECT_EQ(parse_byte_size("512M"), 512u << 20);
  EXPECT_EQ(parse_byte_size("512MB"), 512u << 20);
  EXPECT_EQ(parse_byte_size("512MiB"), 512u << 20);
  EXPECT_EQ(parse_byte_size("2G"), std::uint64_t(2) << 30);
  EXPECT_EQ(parse_byte_size("1.5G"), std::uint64_t(3) << 29);
  EXPECT_EQ(parse_byte_size("3T"), std::uint64_t(3) << 40);
}

TEST(Memory, AnythingElseIsNoSize) {
  for (const char* bad : {"", "M", "-5M", "12X", "12 M", "5MM", "1.5", ".5G", "5.G", "0x10", "1e9",
                          "512Mb ", "99999999999T"})
    EXPECT_FALSE(parse_byte_size(bad).has_value()) << bad;
}

TEST(Memory, SizesAreShownInTheLargestWholeUnit) {
  EXPECT_EQ(format_bytes(0), "0 bytes");
  EXPECT_EQ(format_bytes(1023), "1023 bytes");
  EXPECT_EQ(format_bytes(900 << 10), "900 KiB");
  EXPECT_EQ(format_bytes(512u << 20), "512 MiB");
  EXPECT_EQ(format_bytes(std::uint64_t(3) << 29), "1.5 GiB");
  EXPECT_EQ(out_of_memory(512u << 20), "out of memory (limit 512 MiB)");
}

TEST(Memory, ThisProcesssPeakCountsWhatItTouched) {
  const std::uint64_t before = peak_rss_bytes();
  EXPECT_GT(before, 0u);
  std::vector<char> held(before + (64 << 20), 'x');  // more than the peak so far, touched
  EXPECT_GE(peak_rss_bytes(), held.size());
}
