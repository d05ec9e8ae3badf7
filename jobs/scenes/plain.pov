// plain.pov -- a scene that needs none of the path model's optional transport: matte
// spheres on a matte floor, point lights, a pinhole camera, no glass, mirrors, emitters or
// area lights. scripts/bench-features renders it to show that such a scene costs no more
// than with a build that lacks those features.
#version 3.7;

global_settings { assumed_gamma 1.0 }

camera {
  location <0, 4, -12>
  look_at  <0, 0.5, 1>
  right    x*image_width/image_height
  angle    50
}

light_source { <-10, 14, -9> color rgb <1.0, 0.96, 0.9> }
light_source { < 12, 8, -5>  color rgb <0.35, 0.4, 0.5> }

background { color rgb <0.25, 0.3, 0.4> }

plane { y, 0
  pigment { color rgb <0.6, 0.6, 0.62> }
  finish { ambient 0 diffuse 0.7 }
}

#declare I = 0;
#while (I < 64)
  #declare X = mod(I, 8) - 3.5;
  #declare Z = div(I, 8) - 2;
  sphere { <X * 1.3 + 0.3 * sin(I * 2.1), 0.45, Z * 1.3 + 0.3 * cos(I * 1.7)>, 0.45
    pigment { color rgb <0.3 + 0.6 * mod(I * 0.37, 1), 0.3 + 0.5 * mod(I * 0.61, 1), 0.4> }
    finish { ambient 0 diffuse 0.8 phong 0.3 phong_size 60 }
  }
  #declare I = I + 1;
#end
