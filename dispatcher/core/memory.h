// Memory sizes as users write them ("512M") and as messages show them ("512 MiB"), and the
// peak resident memory of this process.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace dispatcher {

// "512M", "2G", "64k", "1.5G", "1048576" (bytes), with K, M, G or T (powers of 1024, either
// case, optionally followed by "B" or "iB"). Nothing when the text is not such a size.
std::optional<std::uint64_t> parse_byte_size(const std::string& text);

// "512 MiB", "1.5 GiB", "900 KiB", "12 bytes": exact multiples show no decimals.
std::string format_bytes(std::uint64_t bytes);

// "out of memory (limit 512 MiB)": how every engine says it went over the memory limit.
std::string out_of_memory(std::uint64_t limit);

// The largest resident set this process has had so far (getrusage), in bytes.
std::uint64_t peak_rss_bytes();

}  // namespace dispatcher
