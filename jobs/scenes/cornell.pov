// cornell.pov -- the Cornell box: white, red and green walls lit only by an emitting panel
// under the ceiling (finish emission), a tall box and a short one. All light is emitted by a
// shape, so the path model samples the panel and weighs it against the diffuse bounces
// with multiple importance sampling.
#version 3.7;

global_settings { assumed_gamma 1.0 }

camera {
  location <0, 1, -3.4>
  look_at  <0, 1, 0>
  right    x*image_width/image_height
  angle    40
}

background { color rgb 0 }

#declare Wall = finish { ambient 0 diffuse 0.8 };
#declare White = pigment { color rgb <0.73, 0.73, 0.73> };

box { <-1, -0.01, -1>, <1, 0, 1> pigment { White } finish { Wall } }         // floor
box { <-1, 2, -1>, <1, 2.01, 1> pigment { White } finish { Wall } }          // ceiling
box { <-1, 0, 1>, <1, 2, 1.01> pigment { White } finish { Wall } }           // back
box { <-1.01, 0, -1>, <-1, 2, 1> pigment { color rgb <0.63, 0.07, 0.05> } finish { Wall } }
box { <1, 0, -1>, <1.01, 2, 1> pigment { color rgb <0.12, 0.45, 0.09> } finish { Wall } }

// The lamp: a thin emitting panel just below the ceiling.
box { <-0.3, 1.98, -0.3>, <0.3, 1.995, 0.3>
  pigment { color rgb 1 }
  finish { ambient 0 diffuse 0 emission 20 }
}

// A tall box and a short one, turned in opposite directions.
box { <-0.3, 0, -0.3>, <0.3, 1.2, 0.3> rotate y*18 translate <-0.35, 0, 0.35>
  pigment { White } finish { Wall } }
box { <-0.3, 0, -0.3>, <0.3, 0.6, 0.3> rotate y*-17 translate <0.35, 0, -0.3>
  pigment { White } finish { Wall } }
