// Path tracing with next-event estimation. POV-Ray's lights are points, which no ray can hit,
// so every vertex that has a diffuse or phong term sends one shadow ray per light; emission
// (POV-Ray's ambient) and the background are gathered where paths land.
#pragma once

#include <cstdint>

#include "adapters/builtin/sampling.h"
#include "adapters/builtin/world.h"

namespace dispatcher::builtin {

// Random dimensions of one sample: 0-1 the position in the pixel, 2-3 the lens, then
// kDimensionsPerBounce for each vertex of the path.
constexpr std::uint32_t kFirstBounceDimension = 4;
constexpr std::uint32_t kDimensionsPerBounce = 5;  // lobe, direction (2), Fresnel, roulette
// Points on area lights: 2 per light (at most 32 lights) and vertex, far from the others.
constexpr std::uint32_t kAreaLightDimension = 1u << 20;

// Radiance arriving along `ray`. max_depth bounds the path's vertices (1: direct light only).
Color path_radiance(const World& world, Ray ray, const PixelSampler& sampler, int max_depth);

// One sample of pixel (x, y): box filter (uniform jitter in the pixel), camera ray, path.
Color render_sample(const World& world, int x, int y, int sample, std::uint64_t seed,
                    int max_depth);

}  // namespace dispatcher::builtin
