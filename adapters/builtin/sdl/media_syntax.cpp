// Media syntax: media { } (in an interior, or at the top level for the atmosphere) and its
// density { } patterns, with POV-Ray 3.7's defaults and checks.
#include "adapters/builtin/sdl/keywords.h"
#include "adapters/builtin/sdl/parser.h"
#include "adapters/builtin/sdl/parser_internal.h"

namespace dispatcher::builtin {

using namespace parser_internal;

namespace {

constexpr int kScatteringTypes = 5;
constexpr int kHenyeyGreenstein = 5;

}  // namespace

void Parser::parse_media(MediaSpec& m, const Token& keyword) {
  expect_symbol("{", keyword);
  // Scenes before 3.5 sampled with method 1 over 10 intervals of one sample each.
  if (version_ < 3.5 - 1e-9) {
    m.method = 1;
    m.intervals = 10;
    m.min_samples = m.max_samples = 1;
  }
  auto positive_int = [&](const Token& at, double v, int least, const char* what) {
    if (!(v >= least)) fail(at, what);
    return clamp_to_int(v, least, 1 << 20);
  };
  bool first = true;
  for (;;) {
    const Token t = next();
    if (t.kind == TokenKind::End) unterminated(keyword);
    if (t.is("}")) return;
    const Token at = peek();
    Transform tr;
    if (const Value* v = find_of_kind(t, Value::Kind::Media); v && first) {
      m = v->media;
    } else if (t.is("intervals")) {
      m.intervals = positive_int(at, parse_float(), 1, "'intervals' must be at least 1");
    } else if (t.is("samples")) {
      m.min_samples = positive_int(at, parse_float(), 1, "'samples' must be at least 1");
      m.max_samples = m.min_samples;
      skip_comma();
      if (starts_expression(peek())) {
        const Token most = peek();
        m.max_samples = clamp_to_int(parse_float(), 0, 1 << 20);
        if (m.max_samples < m.min_samples)
          fail(most, "the most samples in 'samples' must not be fewer than the least");
      }
    } else if (t.is("method")) {
      const double v = parse_float();
      if (v != 1 && v != 2 && v != 3) fail(at, "'method' must be 1, 2 or 3");
      m.method = static_cast<int>(v);
    } else if (t.is("jitter")) {
      m.jitter = parse_float();
    } else if (t.is("aa_threshold")) {
      m.aa_threshold = parse_float();
      if (!(m.aa_threshold > 0)) fail(at, "'aa_threshold' in media must be greater than 0");
    } else if (t.is("aa_level")) {
      m.aa_level = positive_int(at, parse_float(), 1, "'aa_level' in media must be at least 1");
    } else if (t.is("confidence")) {
      m.confidence = parse_float();
      if (!(m.confidence >= 0 && m.confidence < 1))
        fail(at, "'confidence' must be at least 0 and less than 1");
    } else if (t.is("variance")) {
      m.variance = parse_float();
    } else if (t.is("ratio")) {
      m.ratio = parse_float();
    } else if (t.is("absorption")) {
      m.absorption = parse_color();
    } else if (t.is("emission")) {
      m.emission = parse_color();
    } else if (t.is("scattering")) {
      expect_symbol("{", t);
      const Token type_at = peek();
      const double type = parse_float();
      if (type != 1 && type != 2 && type != 3 && type != 4 && type != kScatteringTypes)
        fail(type_at,
             "the scattering type must be 1 (isotropic), 2 (Mie hazy), 3 (Mie murky), 4 "
             "(Rayleigh) or 5 (Henyey-Greenstein)");
      m.scattering_type = static_cast<int>(type);
      skip_comma();
      m.scattering = parse_color();
      for (;;) {
        const Token s = next();
        if (s.is("}")) break;
        if (s.is("eccentricity")) {
          if (m.scattering_type != kHenyeyGreenstein)
            fail(s, "'eccentricity' needs scattering type 5 (Henyey-Greenstein)");
          m.eccentricity = parse_float();
        } else if (s.is("extinction")) {
          m.extinction = parse_float();
        } else {
          unexpected(s, "in 'scattering'");
        }
      }
    } else if (t.is("density")) {
      Pigment d;
      parse_density(d, t);
      m.density.push_back(std::move(d));
    } else if (t.is("collect")) {
      fail(t, "'collect' (media photons)" + std::string(outside_subset()));
    } else if (parse_transform_item(t, tr)) {
      m.transform_by(tr);
    } else {
      unexpected(t, "in 'media'");
    }
    first = false;
  }
}

void Parser::parse_density(Pigment& d, const Token& keyword) {
  expect_symbol("{", keyword);
  if (const Value* v = find_of_kind(peek(), Value::Kind::Density)) {
    next();
    d = v->pigment;
  }
  const bool outer = in_density_;
  in_density_ = true;
  parse_pigment_items(d, keyword, "}");
  in_density_ = outer;
}

}  // namespace dispatcher::builtin
