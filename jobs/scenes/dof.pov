// dof.pov -- a row of spheres receding from the camera, seen through a thin lens focused on
// the third: the nearer and farther ones blur (camera aperture and focal_point).
#version 3.7;

global_settings { assumed_gamma 1.0 }

camera {
  location <0, 1.1, -5>
  look_at  <0, 0.5, 2>
  right    x*image_width/image_height
  angle    40
  aperture 0.35
  focal_point <-0.3, 0.5, 0.7>
}

light_source { <-5, 8, -6> color rgb <1.0, 0.97, 0.92> }
light_source { <6, 4, -3> color rgb <0.25, 0.3, 0.4> shadowless }

background { color rgb <0.3, 0.4, 0.6> }

plane { y, 0
  pigment { checker color rgb <0.75, 0.75, 0.72> color rgb <0.25, 0.25, 0.27> scale 0.5 }
  finish { ambient 0 diffuse 0.8 }
}

#declare Matte = finish { ambient 0 diffuse 0.8 phong 0.4 phong_size 80 };
sphere { <-1.6, 0.5, -2.6>, 0.5 pigment { color rgb <0.8, 0.2, 0.15> } finish { Matte } }
sphere { <-0.9, 0.5, -0.9>, 0.5 pigment { color rgb <0.9, 0.6, 0.1> } finish { Matte } }
sphere { <-0.3, 0.5,  0.7>, 0.5 pigment { color rgb <0.2, 0.7, 0.25> } finish { Matte } }
sphere { < 0.4, 0.5,  2.4>, 0.5 pigment { color rgb <0.15, 0.35, 0.8> } finish { Matte } }
sphere { < 1.1, 0.5,  4.1>, 0.5 pigment { color rgb <0.6, 0.2, 0.7> } finish { Matte } }
