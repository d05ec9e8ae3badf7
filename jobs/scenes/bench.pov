// bench.pov -- a moderately complex scene for timing the built-in engine: 400 spheres (every
// fifth a mirror, a few of glass) on a reflective floor, two point lights. The grid is made
// with #while and positions jittered by a deterministic pseudo-random function, so POV-Ray
// and the built-in engine see exactly the same scene.
#version 3.7;
#include "colors.inc"

global_settings { assumed_gamma 1.0 }

camera {
  location <0, 6, -17>
  look_at  <0, 0.5, 1>
  right    x*image_width/image_height
  angle    55
}

light_source { <-12, 16, -10> color rgb <1.0, 0.96, 0.9> }
light_source { < 14, 10, -6>  color rgb <0.45, 0.5, 0.6> }

background { color rgb <0.05, 0.07, 0.12> }

plane { y, 0
  pigment { color rgb <0.6, 0.6, 0.62> }
  finish { ambient 0 diffuse 0.7 reflection 0.15 }
}

// A hash-like value in [0, 1) from an integer, the same in every POV-Ray-compatible parser.
#declare Count = 20;
#declare I = 0;
#while (I < Count)
  #declare J = 0;
  #while (J < Count)
    #declare K = I * Count + J;
    #declare R1 = mod(abs(sin(K * 12.9898) * 43758.5453), 1);
    #declare R2 = mod(abs(sin(K * 78.233) * 12543.1234), 1);
    #declare R3 = mod(abs(sin(K * 39.425) * 24634.6345), 1);
    #declare Radius = 0.18 + 0.22 * R3;
    #declare P = <(I - (Count - 1) / 2) * 0.95 + (R1 - 0.5) * 0.4, Radius,
                  (J - (Count - 1) / 2) * 0.95 + (R2 - 0.5) * 0.4>;
    #if (mod(K, 5) = 0)
      sphere { P, Radius
        pigment { color rgb <0.9, 0.9, 0.92> }
        finish { ambient 0 diffuse 0.1 reflection 0.85 phong 0.8 phong_size 120 }
      }
    #elseif (mod(K, 23) = 7)
      sphere { P, Radius
        pigment { color rgbf <0.9, 0.95, 1.0, 0.92> }
        finish { ambient 0 diffuse 0.05 phong 0.9 phong_size 200 }
        interior { ior 1.5 }
      }
    #else
      sphere { P, Radius
        pigment { color rgb <0.25 + 0.7 * R1, 0.25 + 0.6 * R2, 0.25 + 0.7 * R3> }
        finish { ambient 0 diffuse 0.8 phong 0.2 phong_size 40 }
      }
    #end
    #declare J = J + 1;
  #end
  #declare I = I + 1;
#end
