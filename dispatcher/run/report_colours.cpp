// The ranks' colours, shared by the report and the live page.
#include "dispatcher/run/report.h"

#include <fmt/format.h>

#include <cmath>

namespace dispatcher {

void rank_colour(int rank, float rgb[3]) {
  if (rank < 0) {  // no rank rendered it (a bucket resumed from the journal): grey
    rgb[0] = rgb[1] = rgb[2] = 0.5f;
    return;
  }
  double hue = std::fmod(rank * 0.618033988749895, 1.0) * 6.0;
  double s = 0.75, v = 0.95;
  int i = int(hue);
  double f = hue - i, p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  double r[6] = {v, q, p, p, t, v}, g[6] = {t, v, v, q, p, p}, b[6] = {p, p, t, v, v, q};
  rgb[0] = float(r[i % 6]), rgb[1] = float(g[i % 6]), rgb[2] = float(b[i % 6]);
}

std::string rank_colour_hex(int rank) {
  float c[3];
  rank_colour(rank, c);
  return fmt::format("#{:02x}{:02x}{:02x}", int(c[0] * 255 + 0.5f), int(c[1] * 255 + 0.5f),
                     int(c[2] * 255 + 0.5f));
}

}  // namespace dispatcher
