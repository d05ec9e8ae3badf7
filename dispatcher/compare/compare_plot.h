// The pictures of `compare`'s report: the time-against-error plot (log-log, wall seconds against
// RMSE to each engine's own reference, one curve per engine, the Pareto front ringed, the target
// dashed) as inline SVG and as a PNG, and the contact sheet of every image above its heat map.
#pragma once

#include "dispatcher/compare/compare_report.h"

#include <filesystem>
#include <string>

namespace dispatcher {

std::string plot_svg(const CompareResult& result);
// Both draw their labels with `font` (a TrueType file) and throw Error when it is missing,
// when the PNG cannot be written or an image read back.
void write_plot_png(const CompareResult& result, const std::filesystem::path& path,
                    const std::filesystem::path& font);
void write_sheet_png(const CompareResult& result, const std::filesystem::path& dir,
                     const std::filesystem::path& path, const std::filesystem::path& font);

}  // namespace dispatcher
