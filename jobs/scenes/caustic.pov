// caustic.pov -- a glass sphere on a floor under one point light: the sphere focuses the
// light into a bright caustic inside its shadow. The built-in engine's path model draws the
// caustic from a photon map ([builtin] photons); POV-Ray without photons shows only a
// tinted shadow there.
#version 3.7;

global_settings { assumed_gamma 1.0 max_trace_level 10 }

camera {
  location <0, 3.2, -4.2>
  look_at  <0, 0.5, 0.4>
  right    x*image_width/image_height
  angle    46
}

light_source { <-2.5, 5, 1.8> color rgb <1.0, 0.96, 0.9> }

background { color rgb <0.02, 0.02, 0.03> }

plane { y, 0
  pigment { color rgb <0.8, 0.78, 0.74> }
  finish { ambient 0 diffuse 0.8 }
}

// A back wall, so that the light reflected by the glass has somewhere to land.
plane { z, 3
  pigment { color rgb <0.55, 0.6, 0.7> }
  finish { ambient 0 diffuse 0.8 }
}

sphere { <0, 0.8, 0.4>, 0.8
  pigment { color rgbt <1, 1, 1, 1> }
  finish { ambient 0 diffuse 0 phong 0.8 phong_size 200 }
  interior { ior 1.5 }
}

// A small matte sphere beside it, for scale and an ordinary shadow.
sphere { <1.5, 0.35, -0.2>, 0.35
  pigment { color rgb <0.7, 0.2, 0.15> }
  finish { ambient 0 diffuse 0.8 }
}
