// The render-ready form of a Scene: flat primitive arrays in BVH order, materials mapped from
// POV-Ray finishes, lights, camera. Built once per frame; read-only while rendering, so any
// number of threads may trace in it.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "adapters/builtin/bvh.h"
#include "adapters/builtin/camera.h"
#include "adapters/builtin/scene.h"
#include "adapters/builtin/shapes.h"

namespace dispatcher::builtin {

// How a POV-Ray texture scatters light (SUBSET.md, "Materials", explains the mapping).
// diffuse + mirror + transmission <= 1 per channel, so no path gains energy.
struct Material {
  Color emission;      // pigment * (ambient * ambient_light + emission), times opacity
  Color diffuse;       // Lambertian reflectance
  Color phong;         // highlight weight; the highlight has the light's colour
  double phong_size = 40;
  Color mirror;        // perfect specular reflection
  Color transmission;  // light passing the surface: refracted when ior != 1
  double ior = 1;
  // Probabilities of continuing a path by the diffuse, mirror, transmission lobe.
  double p_diffuse = 0, p_mirror = 0, p_transmission = 0;
  bool has_direct() const { return !diffuse.is_black() || !phong.is_black(); }
};

struct Light {
  Vec3 position;
  Color color;
  double fade_distance = 0, fade_power = 0;
  bool shadowless = false;
  // POV-Ray's fade: 2 / (1 + (d / fade_distance)^fade_power), off unless both are > 0.
  double attenuation(double d) const {
    if (fade_distance > 0 && fade_power > 0) {
      return 2 / (1 + std::pow(d / fade_distance, fade_power));
    }
    return 1;
  }
};

struct Hit {
  double t = 0;
  const Primitive* primitive = nullptr;
  Vec3 point, normal;  // normal: outward, unit length
};

// Distance to move a ray origin off a surface at p so it does not hit that surface again.
inline double ray_offset(Vec3 p) { return 1e-7 * (1 + max_abs(p)); }

class World {
public:
  // Throws dispatcher::Error (degenerate camera).
  World(const Scene& scene, int width, int height);

  bool intersect(const Ray& ray, double tmax, Hit& hit) const;
  // Fraction of a light's power that reaches `from` (already offset off its surface) from
  // `to`: 0 or 1 for opaque occluders; filter/transmit surfaces let light through, tinted,
  // without refraction (POV-Ray's shadows); no_shadow objects are skipped.
  Color visibility(Vec3 from, Vec3 to) const;

  const Camera& camera() const { return camera_; }
  const std::vector<Light>& lights() const { return lights_; }
  const Material& material(const Primitive& p) const { return materials_[p.material]; }
  Color background() const { return background_; }
  int max_trace_level() const { return max_trace_level_; }  // 0: not set by the scene
  const std::vector<std::string>& features() const { return features_; }
  std::size_t primitive_count() const { return primitives_.size() + planes_.size(); }

private:
  void add_object(const ObjectNode& o, const Transform& parent, const Texture* texture,
                  const Interior* interior, bool no_shadow);
  std::uint32_t material_for(const Texture* texture, const Interior* interior);
  Color linear(Color c) const;

  Camera camera_;
  std::vector<Light> lights_;
  std::vector<Material> materials_;
  std::map<std::pair<const void*, const void*>, std::uint32_t> material_index_;  // by source
  std::vector<Primitive> primitives_;  // bounded, in BVH leaf order
  std::vector<Primitive> planes_;      // infinite: tested one by one
  std::vector<Transform> transforms_;
  BVH bvh_;
  Color background_;
  double gamma_ = 1;
  Color ambient_light_{1};
  int max_trace_level_ = 0;
  bool opaque_shadows_ = true;  // no filter/transmit/no_shadow: any hit blocks the light
  std::vector<std::string> features_;
};

}  // namespace dispatcher::builtin
