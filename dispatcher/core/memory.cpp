#include "dispatcher/core/memory.h"

#include <fmt/format.h>

#include <sys/resource.h>

#include <cctype>
#include <charconv>
#include <cmath>

namespace dispatcher {

std::optional<std::uint64_t> parse_byte_size(const std::string& text) {
  // The number: digits, optionally a fraction.
  size_t i = 0;
  while (i < text.size() && (std::isdigit(static_cast<unsigned char>(text[i])) || text[i] == '.'))
    ++i;
  const std::string number = text.substr(0, i);
  if (number.empty() || number.front() == '.' || number.back() == '.') return std::nullopt;
  double value = 0;
  auto [end, ec] = std::from_chars(number.data(), number.data() + number.size(), value);
  if (ec != std::errc() || end != number.data() + number.size()) return std::nullopt;
  // The unit: K, M, G or T, then nothing, "B" or "iB".
  std::string unit;
  for (char c : text.substr(i)) unit += char(std::toupper(static_cast<unsigned char>(c)));
  double scale = 1;
  if (!unit.empty()) {
    const std::string prefixes = "KMGT";
    const auto p = prefixes.find(unit.front());
    if (p == std::string::npos) return std::nullopt;
    const std::string rest = unit.substr(1);
    if (!rest.empty() && rest != "B" && rest != "IB") return std::nullopt;
    scale = std::pow(1024.0, double(p + 1));
  } else if (number.find('.') != std::string::npos) {
    return std::nullopt;  // a fraction of a byte
  }
  const double bytes = std::round(value * scale);
  if (!std::isfinite(bytes) || bytes >= 18e18) return std::nullopt;
  return std::uint64_t(bytes);
}

std::string format_bytes(std::uint64_t bytes) {
  static const char* const units[] = {"KiB", "MiB", "GiB", "TiB"};
  if (bytes < 1024) return fmt::format("{} bytes", bytes);
  double v = double(bytes);
  int u = -1;
  while (v >= 1024 && u < 3) v /= 1024, ++u;
  if (v == std::floor(v)) return fmt::format("{} {}", std::uint64_t(v), units[u]);
  return fmt::format("{:.1f} {}", v, units[u]);
}

std::string out_of_memory(std::uint64_t limit) {
  return fmt::format("out of memory (limit {})", format_bytes(limit));
}

std::uint64_t peak_rss_bytes() {
  rusage self{};
  getrusage(RUSAGE_SELF, &self);
  return std::uint64_t(self.ru_maxrss) * 1024;  // Linux counts kilobytes
}

}  // namespace dispatcher
