// The classic model: POV-Ray 3.7's own illumination, term for term (its trace.cpp read as a
// specification, not copied): ambient and emission, diffuse with brilliance, Phong and
// specular highlights with metallic tint, reflection (variable, Fresnel, exponent), refraction
// with ior and the ray's list of interiors, hard shadows through filtering and transmitting
// surfaces (faked caustics included), area lights with POV-Ray's adaptive corner
// subdivision, spotlights and light fading; no global illumination. Rays stop at
// max_trace_level or when their weight falls below adc_bailout, as in POV-Ray.
//
// Sample 0 of a pixel goes through its centre, which is where POV-Ray's one ray per pixel goes
// without anti-aliasing; further samples spread over the pixel. The only random numbers are
// area light jitter and lens positions, drawn from the pixel sampler, so every sample is still
// a pure function of (pixel, sample index, seed).
#pragma once

#include "adapters/builtin/render/world.h"

#include <cstdint>

namespace dispatcher::builtin {

// Linear light of sample `sample` of pixel (x, y) (the film encodes it, as for the path model).
// With `as_written`, the traced value clipped to [0, 1] instead: what POV-Ray writes to an
// 8/16-bit file for a scene without gamma handling (World::gamma_correction() false).
Color classic_sample(const World& world, int x, int y, int sample, std::uint64_t seed,
                     int max_trace_level, bool as_written = false);

// The trace level the classic model uses for a world: the scene's max_trace_level, or
// POV-Ray's default of 5.
int classic_trace_level(const World& world);

}  // namespace dispatcher::builtin
