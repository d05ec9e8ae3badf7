// <output>.report.html: one self-contained page per job, made from the report's JSON: the
// image, every image the report lists under "images" (complexity map, node map, and whatever
// else is added there), the per-rank table, the features the scene switched on, notes, retries
// and failures. Images are inlined as data: URIs; nothing comes from the network.
#pragma once

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

namespace dispatcher {

// The page's HTML. Throws Error when an image the report names exists but cannot be read.
std::string report_page(const nlohmann::json& report);

// Writes <base>.report.html (atomically) and returns its path. Throws Error.
std::filesystem::path write_report_page(const nlohmann::json& report,
                                        const std::filesystem::path& base);

// Shared by the live page and this one: the look of both.
extern const char* const kPageStyle;

}  // namespace dispatcher
