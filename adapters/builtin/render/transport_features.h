// What the path model switches on for a scene. The engine reads the scene before rendering
// and turns on only what it uses, so that a plain scene pays for nothing it lacks. A build
// with -DBUILTIN_FULL_TRANSPORT=OFF compiles the integrator without any of them (the
// branches vanish under `if constexpr`), which is what scripts/bench-features compares with.
#pragma once

#include <string>
#include <vector>

namespace dispatcher::builtin {

#ifdef BUILTIN_STRIPPED_TRANSPORT
constexpr bool kFullTransport = false;
#else
constexpr bool kFullTransport = true;
#endif

struct TransportFeatures {
  bool lens = false;              // thin lens: the camera's aperture > 0
  bool area_lights = false;       // points sampled on area lights
  bool shadow_rays = false;       // some light casts shadows (is not shadowless)
  bool transmission = false;      // some material lets light through
  bool emitter_sampling = false;  // emitting shapes sampled by area, with MIS
  bool photon_map = false;        // caustics from a photon map
  bool clamp = false;             // firefly clamp on each sample
  bool microfacet = false;        // rough (GGX) reflection or refraction
  bool pixel_filter = false;      // samples placed by a Blackman-Harris filter, not a box

  // The report's names of the features that are on.
  std::vector<std::string> names() const {
    std::vector<std::string> n;
    if (lens) n.push_back("transport_lens");
    if (area_lights) n.push_back("transport_area_light_sampling");
    if (shadow_rays) n.push_back("transport_shadow_rays");
    if (transmission) n.push_back("transport_transmission");
    if (emitter_sampling) n.push_back("transport_emitter_mis");
    if (photon_map) n.push_back("transport_photon_map");
    if (clamp) n.push_back("transport_clamp");
    if (microfacet) n.push_back("transport_microfacet");
    if (pixel_filter) n.push_back("transport_pixel_filter");
    return n;
  }
};

}  // namespace dispatcher::builtin
