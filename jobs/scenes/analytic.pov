// analytic.pov -- a scene whose image is known in closed form, for testing the built-in
// engine (tests/builtin_render_test.cpp) and for comparing engines.
//
// One Lambertian sphere (ambient 0, diffuse 1, pigment = albedo) under one point light, on
// black. Nothing else is in view, so every pixel that sees the sphere has exactly the
// direct term: with the built-in engine's light convention (adapters/builtin/SUBSET.md)
//     L = albedo * I * max(0, cos theta)
// where theta is the angle between the surface normal and the direction to the light (no
// 1/r^2 falloff, as in POV-Ray). The tests hard-code the numbers below; keep them in step.
#version 3.7;

global_settings { assumed_gamma 1.0 }

camera {
  location <0, 0, -5>
  look_at  <0, 0, 0>
  right    x*image_width/image_height
  angle    30
}

// I = <1, 0.9, 0.8> at <6, 8, -10>
light_source { <6, 8, -10> color rgb <1, 0.9, 0.8> }

background { color rgb 0 }

// albedo <0.8, 0.6, 0.4>, unit sphere at the origin
sphere { <0, 0, 0>, 1
  pigment { color rgb <0.8, 0.6, 0.4> }
  finish { ambient 0 diffuse 1 phong 0 reflection 0 }
}
