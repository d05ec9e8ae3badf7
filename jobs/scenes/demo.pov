// demo.pov -- the built-in engine's showcase: diffuse, mirror and glass spheres on a floor,
// lit by two point lights. Renders in a few seconds at 320x240, 16 spp; POV-Ray renders the
// same file (the built-in engine reads a subset of its language, see adapters/builtin/SUBSET.md).
#version 3.7;
#include "colors.inc"

global_settings { assumed_gamma 1.0 max_trace_level 8 }

camera {
  location <0, 2.2, -7>
  look_at  <0, 0.8, 0>
  right    x*image_width/image_height
  angle    48
}

light_source { <-6, 9, -6> color rgb <1.25, 1.15, 1.0> }
light_source { < 7, 5, -3> color rgb <0.35, 0.4, 0.55> }

background { color rgb <0.16, 0.2, 0.32> }

#declare Matte = finish { ambient 0 diffuse 0.8 phong 0.3 phong_size 60 };

// The floor: a warm grey, slightly reflective.
plane { y, 0
  pigment { color rgb <0.75, 0.72, 0.68> }
  finish { ambient 0 diffuse 0.8 reflection 0.08 }
}

// Diffuse spheres in a loose arc.
sphere { <-2.6, 0.6, 1.2>, 0.6 pigment { Firebrick } finish { Matte } }
sphere { <-1.2, 0.45, -1.4>, 0.45 pigment { Gold } finish { Matte } }
sphere { < 2.7, 0.55, 1.4>, 0.55 pigment { ForestGreen } finish { Matte } }
sphere { < 1.5, 0.35, -1.6>, 0.35 pigment { CadetBlue } finish { Matte } }

// A mirror.
sphere { <-0.9, 1.0, 1.6>, 1.0
  pigment { White }
  finish { ambient 0 diffuse 0 reflection 0.9 phong 1 phong_size 200 }
}

// Glass: filter lets tinted light through, ior bends it.
sphere { <1.1, 0.8, 0.1>, 0.8
  pigment { color rgbf <0.95, 0.98, 1.0, 0.95> }
  finish { ambient 0 diffuse 0.05 phong 1 phong_size 300 }
  interior { ior 1.5 }
}

// A small box and a tilted triangle, to show the other shapes.
box { <-0.5, 0, -0.5>, <0.5, 0.5, 0.5>
  rotate y*30
  translate <0.1, 0, -2.4>
  pigment { MediumOrchid }
  finish { Matte }
}
triangle { <2.4, 0, 3.5>, <4.2, 0, 2.6>, <3.4, 2.0, 3.2>
  pigment { Orange }
  finish { Matte }
}
