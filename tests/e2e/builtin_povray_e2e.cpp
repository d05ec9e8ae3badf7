// The built-in engine's classic model against the real POV-Ray: the agreement corpus.
//
// Each scene is rendered by `povray -A` (one ray per pixel, no anti-aliasing) and by the
// dispatcher with `--engine builtin --set builtin.model=classic --spp 1`; the two 8-bit PNGs
// must agree to RMSE <= 1/255 with at most 0.5 % of pixels off by more than 4/255. The test
// prints a table (scene, RMSE, pixels over 4/255, worst pixel, time of each engine). A last
// case exports a .blend that Blender generates through its bundled render_povray add-on and
// holds the export to the same tolerances.
#include "harness.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>

using namespace e2e;

namespace {

constexpr int kWidth = 128, kHeight = 96;
constexpr double kMaxRmse = 1.0;             // in 8-bit steps: 1/255
constexpr double kMaxOverFraction = 0.005;   // of pixels off by more than 4/255
constexpr double kUvMaxRmse = 2.0;           // UvMappingMatchesPovray: measured 1.078/255 (one
                                             // pixel on a checker edge)
constexpr double kMediaMaxRmse = 0.5;        // MediaMatchPovray: measured 0.000/255
constexpr double kRandomMediaMaxRmse = 3.0;  // and with method 1: measured 1.493/255
constexpr double kPatternsMaxRmse = 1.0;  // PatternsAndTextureMapsMatchPovray: measured 0.000/255
                                          // (the same image)

struct Scene {
  const char* name;
  const char* covers;
  const char* text;
};

// Written by hand for this test: every object type, CSG, each finish term, reflection,
// refraction, shadows, area lights, spotlights, meshes, includes, macros, loops. Objects do
// not share surfaces (coincident faces are ambiguous in any ray tracer).
const Scene kScenes[] = {
    {"basic", "sphere, plane, box, point lights, phong, hard shadows",
     R"(#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { location <0, 2, -6> look_at <0, 0.6, 0> angle 50 right x*image_width/image_height }
light_source { <4, 6, -5> color rgb 1 }
light_source { <-5, 3, -2> color rgb 0.4 }
plane { y, 0 pigment { color rgb <0.8, 0.7, 0.6> } }
sphere { <-1.3, 0.8, 0> 0.8 pigment { rgb <1,0.2,0.2> } finish { phong 0.8 } }
box { <0.9, 0, -1.2> <2.0, 1.1, -0.1> rotate y*25 pigment { color rgb <0.2, 0.4, 1> } }
)"},
    {"finishes",
     "ambient, ambient_light, emission, diffuse, brilliance, specular, roughness, metallic, "
     "albedo, shadowless",
     R"(#version 3.7;
global_settings { assumed_gamma 1.0 ambient_light rgb <0.9,1,1.1> }
camera { location <0, 1.5, -7> look_at <0, 0.8, 0> angle 55 right x*image_width/image_height }
light_source { <5, 8, -6> color rgb <1, 0.95, 0.9> }
light_source { <-6, 4, -3> color rgb <0.3, 0.35, 0.5> shadowless }
background { rgb <0.1, 0.12, 0.2> }
plane { y, 0 pigment { rgb 0.7 } finish { ambient 0.05 diffuse 0.7 diffuse 0.8 } }
sphere { <-2.4, 0.7, 0> 0.7 pigment { rgb <0.9,0.3,0.2> } finish { ambient 0.2 diffuse 0.5 brilliance 3 } }
sphere { <-0.8, 0.7, 0> 0.7 pigment { rgb <0.2,0.8,0.3> } finish { specular 0.9 roughness 0.02 } }
sphere { <0.8, 0.7, 0> 0.7 pigment { rgb <0.3,0.3,0.9> } finish { phong 1 phong_size 120 metallic } }
sphere { <2.4, 0.7, 0> 0.7 pigment { rgb <0.9,0.8,0.2> } finish { emission 0.3 diffuse 0.4 specular 0.6 metallic 0.7 } }
sphere { <0, 2.2, 1.5> 0.5 pigment { rgb 0.8 } finish { diffuse albedo 0.6 brilliance 2 phong albedo 0.5 } }
)"},
    {"mirror",
     "reflection: plain, variable (falloff), metallic, exponent; checker; max_trace_level",
     R"(#version 3.7;
global_settings { assumed_gamma 1.0 max_trace_level 6 }
camera { location <0, 2, -6> look_at <0, 0.8, 0> angle 50 right x*image_width/image_height }
light_source { <3, 7, -5> color rgb 1 }
background { rgb <0.3, 0.4, 0.6> }
plane { y, 0 pigment { checker rgb 0.9 rgb 0.2 } finish { reflection 0.25 } }
sphere { <-1.1, 1, 0.5> 1 pigment { rgb 0.1 } finish { ambient 0 diffuse 0.1 reflection 0.85 phong 1 phong_size 200 } }
sphere { <1.2, 0.7, -0.3> 0.7 pigment { rgb <1,0.5,0.1> } finish { reflection { 0.05, 0.8 falloff 2 } } }
sphere { <0.4, 0.35, -1.6> 0.35 pigment { rgb <0.2,0.9,0.4> } finish { reflection { rgb <0.8,0.6,0.2> metallic 0.8 exponent 0.7 } } }
box { <-3, 0, 2> <3, 2.5, 2.2> pigment { rgb <0.6, 0.6, 0.65> } finish { reflection 0.5 } }
)"},
    {"glass",
     "refraction with ior, filter, transmit, caustics, fresnel reflection, conserve_energy, TIR",
     R"(#version 3.7;
global_settings { assumed_gamma 1.0 max_trace_level 10 }
camera { location <0, 1.8, -6> look_at <0, 0.7, 0> angle 45 right x*image_width/image_height }
light_source { <4, 7, -4> color rgb 1 }
light_source { <-4, 5, -5> color rgb 0.3 }
background { rgb <0.5, 0.6, 0.8> }
plane { y, 0 pigment { checker rgb <0.9,0.9,0.8> rgb <0.3,0.1,0.1> scale 0.5 } }
sphere { <-1.2, 0.9, 0> 0.9 pigment { rgbf <0.95, 0.98, 1, 0.9> } finish { ambient 0 diffuse 0.05 phong 1 phong_size 300 reflection 0.05 } interior { ior 1.5 } }
sphere { <1.2, 0.7, 0.3> 0.7 pigment { rgbt <1, 0.6, 0.6, 0.7> } finish { ambient 0.05 diffuse 0.2 } }
box { <-0.3, 0.02, -1.8> <0.5, 1.2, -1.4> pigment { rgbf <0.4, 1, 0.5, 0.8> } interior { ior 1.33 caustics 0.5 } }
sphere { <1.0, 0.3, -1.2> 0.3 pigment { rgbf <1,1,1,1> } interior { ior 2.4 } finish { reflection { 0, 1 fresnel } conserve_energy } }
)"},
    {"arealight", "area_light (adaptive), circular, orient",
     R"(#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { location <0, 3, -6> look_at <0, 0.5, 0> angle 50 right x*image_width/image_height }
light_source { <2, 6, -3> color rgb 1 area_light <2, 0, 0>, <0, 0, 2>, 5, 5 adaptive 1 }
light_source { <-4, 3, -4> color rgb 0.3 area_light <1, 0, 0>, <0, 1, 0>, 3, 3 circular orient }
plane { y, 0 pigment { rgb 0.8 } }
sphere { <-0.8, 0.7, 0> 0.7 pigment { rgb <1,0.4,0.3> } }
box { <0.5, 0.01, -0.5> <1.5, 1.2, 0.5> rotate y*20 pigment { rgb <0.3,0.5,1> } }
)"},
    {"jitter",
     "area_light with jitter (random positions: noise differs from POV-Ray, within tolerance)",
     R"(#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { location <0, 3, -6> look_at <0, 0.5, 0> angle 50 right x*image_width/image_height }
light_source { <2, 6, -3> color rgb 1 area_light <1.5, 0, 0>, <0, 0, 1.5>, 9, 9 adaptive 2 jitter }
light_source { <-4, 3, -4> color rgb 0.3 area_light <1, 0, 0>, <0, 1, 0>, 3, 3 circular orient }
plane { y, 0 pigment { rgb 0.8 } }
sphere { <-0.8, 0.7, 0> 0.7 pigment { rgb <1,0.4,0.3> } }
box { <0.5, 0.01, -0.5> <1.5, 1.2, 0.5> rotate y*20 pigment { rgb <0.3,0.5,1> } }
)"},
    {"spot", "spotlight radius/falloff/tightness, fade_distance/fade_power, no_shadow",
     R"(#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { location <0, 3, -7> look_at <0, 0.5, 0> angle 55 right x*image_width/image_height }
light_source { <0, 6, -1> color rgb <1.5, 1.4, 1.2> spotlight point_at <0, 0, 0.5> radius 15 falloff 25 tightness 5 }
light_source { <-5, 5, -5> color rgb 0.8 spotlight point_at <-1, 0, 0> radius 8 falloff 12 }
light_source { <5, 2, -3> color rgb <0.4,0.5,0.9> fade_distance 3 fade_power 2 }
light_source { <3, 4, 2> color rgb 0.6 fade_distance 0 fade_power 1 shadowless }
plane { y, 0 pigment { rgb 0.9 } finish { ambient 0.02 } }
sphere { <0, 0.8, 0.5> 0.8 pigment { rgb <0.9,0.9,0.3> } finish { phong 0.6 } }
sphere { <-1.5, 0.4, -0.8> 0.4 pigment { rgb <0.3,0.9,0.9> } no_shadow }
)"},
    {"shapes", "cylinder (open), cone, disc with hole, torus, triangle, smooth_triangle",
     R"(#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { location <0, 4, -8> look_at <0, 0.8, 0> angle 50 right x*image_width/image_height }
light_source { <5, 8, -6> color rgb 1 }
light_source { <-6, 6, -2> color rgb 0.35 }
background { rgb <0.15, 0.15, 0.2> }
plane { y, 0 pigment { rgb <0.6, 0.65, 0.6> } }
cylinder { <-3, 0.01, 0>, <-3, 1.5, 0>, 0.5 pigment { rgb <0.9, 0.4, 0.3> } finish { phong 0.5 } }
cylinder { <-1.7, 0.5, -1.5>, <-0.7, 1.3, -1.2>, 0.3 open pigment { rgb <0.9, 0.9, 0.4> } }
cone { <-1, 0.01, 1>, 0.8, <-1, 1.8, 1>, 0.1 pigment { rgb <0.4, 0.9, 0.4> } finish { specular 0.5 } }
cone { <0.6, 0.2, -1.5>, 0.0, <0.9, 1.2, -1.2>, 0.4 pigment { rgb <0.4, 0.5, 1> } }
disc { <1.2, 1.0, 1.5>, <0.3, 0.2, -1>, 0.9, 0.3 pigment { rgb <1, 0.5, 0.9> } }
torus { 0.8, 0.25 rotate x*30 translate <2.6, 1.2, 0> pigment { rgb <0.9, 0.6, 0.2> } finish { phong 0.8 phong_size 60 } }
triangle { <-3.5, 0.01, 2>, <-2.5, 0.01, 2.5>, <-3, 2, 2.3> pigment { rgb <0.5, 0.3, 0.8> } }
smooth_triangle { <2, 0.01, -2>, <0, 1, -0.3>, <3.2, 0.01, -1.8>, <0.5, 1, 0>, <2.6, 1.2, -1.9>, <0, 0, -1> pigment { rgb 0.9 } }
)"},
    {"csg", "difference, intersection, merge, union, inverse, CSG with a plane",
     R"(#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { location <0, 3.5, -7> look_at <0, 0.8, 0> angle 50 right x*image_width/image_height }
light_source { <4, 8, -6> color rgb 1 }
light_source { <-5, 4, -4> color rgb 0.3 }
plane { y, 0 pigment { checker rgb 0.85 rgb 0.55 } }
difference {
  box { <-1, 0, -1>, <1, 2, 1> }
  sphere { <0, 1, 0>, 1.3 }
  cylinder { <0, 1, -2>, <0, 1, 2>, 0.4 }
  pigment { rgb <0.9, 0.5, 0.3> } finish { phong 0.5 }
  translate <-2.3, 0.01, 0.5>
}
intersection {
  sphere { <0, 1, 0>, 1 }
  box { <-0.75, 0.25, -0.75>, <0.75, 1.75, 0.75> }
  pigment { rgb <0.3, 0.7, 0.9> }
  rotate y*30 translate <0, 0.01, 0.5>
}
merge {
  sphere { <-0.4, 0.7, 0>, 0.6 }
  sphere { <0.4, 0.7, 0>, 0.6 }
  pigment { rgbf <0.9, 1, 0.9, 0.8> } interior { ior 1.3 }
  translate <2.3, 0, -0.3>
}
union {
  torus { 0.5, 0.15 translate y*0.2 }
  cone { <0, 0.2, 0>, 0.4, <0, 1.2, 0>, 0 }
  pigment { rgb <0.8, 0.8, 0.3> }
  translate <0.8, 0, -2>
}
sphere { <-0.9, 0.35, -2.2>, 0.35 inverse inverse pigment { rgb <0.6, 0.3, 0.9> } }
intersection { plane { x, 0 } sphere { 0, 0.5 } pigment { rgb <1, 0.2, 0.5> } translate <2.5, 0.5, -2> }
)"},
    {"clipped", "clipped_by (a sphere, a box, a CSG; transforms before and after), bounded_by",
     R"(#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { location <0, 4, -6> look_at <0, 0.6, 0> angle 50 right x*image_width/image_height }
light_source { <4, 8, -6> color rgb 1 }
light_source { <-5, 6, -4> color rgb 0.4 }
plane { y, 0 pigment { checker rgb 0.85 rgb 0.55 } }
// A bowl: the sphere's upper half clipped away, open, its inside seen from above.
sphere { <0, 1, 0>, 1 clipped_by { plane { y, 1 } } pigment { rgb <0.9, 0.5, 0.3> }
         finish { phong 0.4 } translate <-2, 0.01, 0.5> }
// A box with its corners clipped off by a sphere, turned after the clip (which turns too).
box { -0.8, 0.8 clipped_by { sphere { 0, 1 } } pigment { rgb <0.3, 0.7, 0.9> }
      rotate y*30 translate <0.2, 0.82, 0.9> }
// Moved before the clip, whose box is where it was given; clipped by its bound.
cylinder { <0, 0, 0>, <0, 1.5, 0>, 0.6 translate <2, 0.01, 0>
           bounded_by { box { <1.3, -0.1, -0.8>, <2.7, 1, 0.8> } } clipped_by { bounded_by }
           pigment { rgb <0.8, 0.8, 0.3> } }
difference {
  sphere { 0, 0.5 } sphere { <0, 0, -0.3>, 0.35 }
  clipped_by { plane { x, 0.2 } }
  pigment { rgb <0.6, 0.3, 0.9> } translate <0.5, 0.5, -2.2>
}
)"},
    {"mesh",
     "mesh with per-triangle textures, mesh2 with normals and texture_list, object instancing",
     R"(#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { location <0, 3, -5> look_at <0, 0.6, 0> angle 50 right x*image_width/image_height }
light_source { <3, 6, -4> color rgb 1 }
light_source { <-4, 2, -3> color rgb 0.3 }
plane { y, 0 pigment { rgb 0.7 } }
#declare Red = texture { pigment { rgb <0.9, 0.2, 0.2> } finish { phong 0.4 } }
#declare Green = texture { pigment { rgb <0.2, 0.9, 0.2> } }
#declare Pyramid = mesh {
  triangle { <-1, 0, -1>, <1, 0, -1>, <0, 1.5, 0> texture { Red } }
  triangle { <1, 0, -1>, <1, 0, 1>, <0, 1.5, 0> }
  triangle { <1, 0, 1>, <-1, 0, 1>, <0, 1.5, 0> texture { Green } }
  triangle { <-1, 0, 1>, <-1, 0, -1>, <0, 1.5, 0> }
  pigment { rgb <0.3, 0.4, 1> }
}
object { Pyramid rotate y*25 translate <-1.5, 0.01, 0.5> }
mesh2 {
  vertex_vectors { 6, <0,0,0>, <1,0,0>, <1,1,0>, <0,1,0>, <0.5,0.5,-0.6>, <0.5,1.4,-0.2> }
  normal_vectors { 6, <-0.5,-0.5,-1>, <0.5,-0.5,-1>, <0.5,0.5,-1>, <-0.5,0.5,-1>, <0,0,-1>, <0,1,-1> }
  texture_list { 2, texture { pigment { rgb <1, 0.8, 0.2> } finish { specular 0.6 } }, texture { pigment { rgb <0.3, 0.9, 0.9> } } }
  face_indices { 6, <0,1,4>, 0, <1,2,4>, 1, <2,3,4>, 0, <3,0,4>, 1, <2,3,5>, 0, <5,1,2> 1 }
  normal_indices { 6, <0,1,4>, <1,2,4>, <2,3,4>, <3,0,4>, <2,3,5>, <5,1,2> }
  scale 1.4 rotate <10, -20, 0> translate <0.6, 0.3, 0>
}
)"},
    {"sky", "sky_sphere with layered gradients, gradient color_map, checker of pigments",
     R"(#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { location <0, 1.2, -5> look_at <0, 1.5, 0> angle 70 right x*image_width/image_height }
light_source { <3, 6, -4> color rgb 1 }
sky_sphere {
  pigment { gradient y color_map { [0.0 rgb <0.9, 0.9, 1>] [0.3 rgb <0.4, 0.6, 1>] [1.0 rgb <0.05, 0.1, 0.5>] } }
  pigment { gradient x color_map { [0 rgbt <1,1,1,1>] [0.5 rgbt <1,0.8,0.6,0.7>] [1 rgbt <1,1,1,1>] } scale 2 }
}
plane { y, 0 pigment { gradient x color_map { [0 rgb <0.8,0.2,0.2>] [0.5 rgb <0.9,0.9,0.3>] [1 rgb <0.8,0.2,0.2>] } scale 1.5 rotate y*30 } }
sphere { <0, 1, 0>, 1 pigment { checker pigment { gradient y color_map { [0 rgb 0] [1 rgb 1] } scale 0.5 } pigment { rgb <0.2,0.5,1> } scale 0.4 } finish { reflection 0.3 } }
)"},
    {"imagemap", "image_map (PNG through OpenImageIO), interpolate 2",
     R"(#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { location <0, 0, -3> look_at <0, 0, 0> angle 45 right x*image_width/image_height }
light_source { <0, 0, -10> color rgb 1 }
box { <0,0,0>, <1,1,0.1> pigment { image_map { png "tex.png" } } finish { ambient 0.3 diffuse 0.7 } translate <-1.1, -0.5, 0> }
box { <0,0,0>, <1,1,0.1> pigment { image_map { png "tex.png" interpolate 2 } scale 0.5 } finish { ambient 0.3 diffuse 0.7 } translate <0.1, -0.5, 0> }
)"},
    {"language",
     "#include, #macro with parameters and recursion, #while, #for, #switch, colors.inc macros",
     R"(#version 3.7;
#include "colors.inc"
#include "lang_parts.inc"
global_settings { assumed_gamma 1.0 }
camera { location <0, 4, -9> look_at <0, 1, 0> angle 50 right x*image_width/image_height }
light_source { <5, 9, -7> color White }
light_source { <-6, 5, -5> color Gray40 }
plane { y, 0 pigment { color CH2RGB(200) * 0.6 } }
#macro Ring(N, Radius, Y)
  #local I = 0;
  #while (I < N)
    #local A = I * 360 / N;
    sphere { vrotate(<Radius, Y, 0>, <0, A, 0>), 0.25
      #switch (mod(I, 3))
        #case (0) pigment { Red } #break
        #case (1) pigment { Green } #break
        #else pigment { Blue }
      #end
    }
    #local I = I + 1;
  #end
#end
Ring(9, 3, 0.25)
#for (K, 0, 2)
  object { Column(<-1.5 + K * 1.5, 0, 0.5>, 1 + K * 0.5, 0.2) }
#end
#macro Tower(N, P)
  sphere { P, 0.2 pigment { Orange } }
  #if (N > 1) Tower(N - 1, P + y * 0.38) #end
#end
Tower(4, <-0.2, 0.2, -2.2>)
#declare S = 0;
#for (V, 10, 1, -3) #declare S = S + V; #end
#if (S = 22) sphere { <2.2, 0.3, -2.2>, 0.3 pigment { HuntersGreen } } #end
)"},
    {"ortho", "orthographic camera, matrix, transform { } with inverse",
     R"(#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { orthographic location <0, 5, -5> look_at <0, 0.5, 0> right 8*x up 6*y }
light_source { <3, 8, -2> color rgb 1 }
plane { y, 0 pigment { checker rgb 0.9 rgb 0.4 } }
#declare T = transform { rotate <0, 45, 0> scale <1, 0.5, 1> translate <1.5, 0.3, 0> }
box { -0.5, 0.5 transform T pigment { rgb <0.9, 0.3, 0.3> } }
sphere { 0, 0.6 matrix <1, 0, 0, 0.4, 1, 0, 0, 0, 1, -1.5, 0.6, 0> pigment { rgb <0.3, 0.9, 0.4> } }
torus { 0.6, 0.2 transform { T inverse } translate <0, 0, 1.5> pigment { rgb <0.3, 0.4, 0.9> } }
)"},
    {"legacy", "no #version: POV-Ray 3.6 opacity and no gamma handling",
     R"(// No #version and no assumed_gamma: POV-Ray 3.7 writes traced values without gamma handling
// and uses POV-Ray 3.6's opacity.
camera { location <0, 2, -5> look_at <0, 0.7, 0> angle 50 }
light_source { <3, 6, -4> color rgb 1 }
background { rgb <0.3, 0.4, 0.5> }
plane { y, 0 pigment { rgb <0.6, 0.6, 0.5> } }
sphere { <-0.9, 0.8, 0>, 0.8 pigment { rgbf <0.8, 0.3, 0.3, 0.5> } finish { phong 0.7 } }
sphere { <0.9, 0.6, 0>, 0.6 pigment { rgb <0.2, 0.5, 0.9> } finish { reflection 0.3 } }
)"},
    {"gamma22", "assumed_gamma 2.2, srgb colours",
     R"(#version 3.7;
global_settings { assumed_gamma 2.2 }
camera { location <0, 2, -5> look_at <0, 0.7, 0> angle 50 }
light_source { <3, 6, -4> color rgb 1 }
light_source { <-3, 3, -4> color srgb <0.5, 0.4, 0.3> }
background { rgb <0.3, 0.4, 0.5> }
plane { y, 0 pigment { srgb <0.6, 0.6, 0.5> } }
sphere { <-0.9, 0.8, 0>, 0.8 pigment { rgbt <0.8, 0.3, 0.3, 0.4> } finish { phong 0.7 } }
sphere { <0.9, 0.6, 0>, 0.6 pigment { rgb <0.2, 0.5, 0.9> } finish { specular 0.5 } }
)"},
    {"srgb", "srgb, srgbf",
     R"(#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { location <0, 2, -5> look_at <0, 0.7, 0> angle 50 }
light_source { <3, 6, -4> color srgb <1, 0.9, 0.8> }
background { srgb <0.3, 0.4, 0.5> }
plane { y, 0 pigment { srgb <0.6, 0.6, 0.5> } }
sphere { <0, 0.8, 0>, 0.8 pigment { srgbf <0.8, 0.3, 0.3, 0.3> } interior { ior 1.2 } }
)"},
    {"includes", "textures.inc, metals.inc, glass.inc (interior fade)",
     R"(#version 3.7;
#include "colors.inc"
#include "textures.inc"
#include "metals.inc"
#include "glass.inc"
global_settings { assumed_gamma 1.0 max_trace_level 8 }
camera { location <0, 2.2, -6> look_at <0, 0.7, 0> angle 45 right x*image_width/image_height }
light_source { <4, 7, -5> color White }
light_source { <-5, 4, -3> color Gray30 }
background { color MidnightBlue }
plane { y, 0 pigment { checker color Wheat color Tan } }
sphere { <-1.6, 0.7, 0>, 0.7 texture { T_Chrome_4C } }
sphere { <0, 0.7, 0.3>, 0.7 texture { T_Gold_3B } }
sphere { <1.6, 0.7, 0>, 0.7 texture { Glass } interior { I_Glass1 } }
box { <-0.4, 0.01, -1.9>, <0.4, 0.5, -1.3> texture { T_Copper_2A } }
)"},
    {"fog",
     "fog: constant and ground fog together, filter and transmit, up rotated; no fog "
     "inside a refracting sphere, fog inside a hollow one",
     R"(#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { location <0, 1.5, -6> look_at <0, 0.8, 0> angle 55 right x*image_width/image_height }
light_source { <4, 7, -5> color rgb 1 }
background { rgb <0.2, 0.3, 0.6> }
fog { distance 12 color rgbf <0.8, 0.8, 0.9, 0.3> }
fog { fog_type 2 distance 3 color rgbt <0.9, 0.7, 0.6, 0.1> fog_offset 0.3 fog_alt 0.5 up <0, 1, 0.1> rotate z*5 }
plane { y, 0 pigment { checker rgb 1 rgb 0.3 } }
sphere { <-1.5, 0.8, 0>, 0.8 pigment { rgb <1, 0.3, 0.2> } finish { phong 0.8 reflection 0.3 } }
sphere { <1.2, 0.8, 2>, 0.8 pigment { rgbf <0.7, 1, 0.7, 0.8> } interior { ior 1.4 } }
sphere { <0.3, 0.5, -1.5>, 0.5 pigment { rgbt <0.3, 0.3, 1, 0.6> } hollow }
)"},
    {"fisheye", "fisheye camera of 200 degrees (black outside its circle), look_at",
     R"(#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { fisheye angle 200 location <0, 1.5, -4> look_at <0.5, 1, 0> }
#include "camera_parts.inc"
)"},
    {"spherical", "spherical camera: horizontal and vertical angles",
     R"(#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { spherical angle 300, 140 location <0, 1.5, -4> look_at <0.5, 1, 0> }
#include "camera_parts.inc"
)"},
    {"cylinder", "cylinder camera 3 (axis up, orthogonal along it)",
     R"(#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { cylinder 3 angle 120 location <0, 1.5, -4> look_at <0.5, 1, 0> }
#include "camera_parts.inc"
)"},
    {"layers",
     "layered textures: declared, on a declared object, reflecting layers, patterned and "
     "transparent layers over each other, shadows through layers",
     R"(#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { location <0, 2.2, -7> look_at <0, 0.7, 0> angle 50 right x*image_width/image_height }
light_source { <4, 7, -5> color rgb 1 }
light_source { <-5, 4, -3> color rgb 0.35 }
background { rgb <0.15, 0.2, 0.3> }
// Stripes over checks over a plain base: each upper layer transmits where its map says.
#declare T_Base = texture { pigment { rgb <0.8, 0.7, 0.5> } finish { diffuse 0.7 } }
#declare T_Layers =
  texture { T_Base }
  texture { pigment { checker rgbt <0.1, 0.3, 0.9, 0.4> rgbt <1, 1, 1, 1> scale 0.5 } finish { phong 0.6 } }
  texture { pigment { gradient x color_map { [0 rgbt <1,0,0,0.2>] [0.3 rgbt <1,0,0,0.2>] [0.3 rgbt 1] [1 rgbt 1] } scale 0.4 } }
plane { y, 0 texture { T_Layers } }
// A declared object given another texture: the new one goes on top.
#declare Ball = sphere { 0, 0.8 texture { pigment { rgb <0.2, 0.8, 0.3> } finish { specular 0.6 } } }
object { Ball translate <-1.8, 0.8, 0>
  texture { pigment { gradient y color_map { [0 rgbf <1, 1, 0, 0.9>] [0.5 rgbt <0, 0, 1, 0>] [1 rgbf <1, 1, 0, 0.9>] } scale 0.5 } } }
// A reflecting top layer with a matte layer under it: both reflect and light by their finish.
sphere { <0.2, 0.8, 0.3>, 0.8
  texture { pigment { rgb <0.9, 0.3, 0.2> } finish { diffuse 0.8 } }
  texture { pigment { rgbt <1, 1, 1, 0.6> } finish { reflection 0.3 phong 0.9 phong_size 80 ambient 0 diffuse 0.2 } } }
// Transparent layers over a transparent base: the light and the view pass all three.
box { <1.3, 0.05, -1.2> <2.5, 1.4, -0.2>
  texture { pigment { rgbf <0.3, 0.9, 0.9, 0.7> } }
  texture { pigment { rgbt <1, 0.2, 0.2, 0.5> } finish { ambient 0.05 } }
  texture { pigment { checker rgbt <1,1,0,0.3> rgbt 1 scale 0.3 } }
  interior { ior 1 } }
)"},
};

// What the camera scenes look at (each names only its camera): objects all around, some
// behind, so wide projections see them.
const char* kCameraPartsInc = R"(light_source { <4, 7, -5> color rgb 1 }
background { rgb <0.2, 0.3, 0.6> }
plane { y, 0 pigment { rgb 0.6 } }
sphere { <-1.5, 1, 0>, 1 pigment { rgb <1, 0.3, 0.2> } finish { phong 0.8 } }
box { <1, 0, -1>, <2, 2, 0> pigment { checker rgb <0.2, 0.5, 1> rgb 1 scale 0.25 } }
sphere { <0, 3, -5>, 0.7 pigment { rgb <0.3, 1, 0.3> } }
sphere { <4, 1, -4>, 0.7 pigment { rgb <1, 1, 0.3> } }
)";

const char* kLangPartsInc =
    R"(#declare Gold = texture { pigment { rgb <0.9, 0.7, 0.2> } finish { phong 0.6 specular 0.3 } }
#macro Column(P, H, R)
  union {
    cylinder { P, P + y*H, R }
    sphere { P + y*H, R * 1.2 }
    texture { Gold }
  }
#end
)";

struct Comparison {
  bool ok = false;
  std::string error;
  double rmse = 0;  // 8-bit steps
  double over = 0;  // fraction of pixels with a channel off by more than 4
  int worst = 0, worst_x = 0, worst_y = 0;
};

Comparison compare(const fs::path& a, const fs::path& b) {
  Comparison c;
  const Image x = read_image(a), y = read_image(b);
  if (!x.ok() || !y.ok()) {
    c.error = "cannot read " + (x.ok() ? b : a).string();
    return c;
  }
  if (x.width != y.width || x.height != y.height) {
    c.error = "sizes differ";
    return c;
  }
  double se = 0;
  long over = 0, n = 0;
  for (int j = 0; j < x.height; ++j) {
    for (int i = 0; i < x.width; ++i) {
      int m = 0;
      for (int k = 0; k < 3; ++k) {
        auto v = [&](const Image& im) {
          const int ch = std::min(k, im.channels - 1);
          return static_cast<int>(std::lround(
              im.pixels[(static_cast<size_t>(j) * im.width + i) * im.channels + ch] * 255));
        };
        const int d = std::abs(v(x) - v(y));
        se += double(d) * d;
        ++n;
        m = std::max(m, d);
      }
      if (m > 4) ++over;
      if (m > c.worst) {
        c.worst = m;
        c.worst_x = i;
        c.worst_y = j;
      }
    }
  }
  c.rmse = std::sqrt(se / n);
  c.over = double(over) / (double(x.width) * x.height);
  c.ok = true;
  return c;
}

struct Agreement : DispatcherTest {
  struct Timed {
    Result result;
    double seconds = 0;
  };
  template <class F>
  static Timed timed(F&& f) {
    const auto t0 = std::chrono::steady_clock::now();
    Timed t{f(), 0};
    t.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return t;
  }
  Timed povray(const std::string& scene, const std::string& out, int w, int h) {
    if (!fs::exists(dir / "none.ini")) write("none.ini", "");
    return timed([&] {
      return run({"povray", "-D", "-V", "+I" + scene, "+O" + out, "+W" + std::to_string(w),
                  "+H" + std::to_string(h), "-A", "+FN8", "+L/usr/share/povray-3.7/include"},
                 dir, {{"POVINI", (dir / "none.ini").string()}});
    });
  }
  // NAME.pov rendered w x h by povray and by the built-in engine, and how far apart the two
  // images are: c.ok false, with the reason in c.error, when a render fails.
  Comparison side_by_side(const std::string& name, int w, int h) {
    const Timed p = povray(name + ".pov", name + ".povray.png", w, h);
    Comparison failed;
    failed.error = name + ": povray failed: " + p.result.err;
    if (p.result.code != 0) return failed;
    const Timed b = builtin(name + ".pov", name + ".builtin.png", w, h);
    failed.error = name + ": the built-in engine failed: " + b.result.err;
    if (b.result.code != 0) return failed;
    return compare(dir / (name + ".povray.png"), dir / (name + ".builtin.png"));
  }
  // For each item, the scene scene_of(item) rendered w x h by both engines: its RMSE printed
  // beside the item and held to `bound`.
  template <class SceneOf>
  void each_within(const std::string& prefix, const std::vector<std::string>& items,
                   SceneOf&& scene_of, int w, int h, double bound) {
    int i = 0;
    for (const std::string& item : items) {
      const std::string name = prefix + std::to_string(i++);
      write(name + ".pov", scene_of(item));
      const Comparison c = side_by_side(name, w, h);
      ASSERT_TRUE(c.ok) << item << ": " << c.error;
      std::printf("%-90s RMSE %.3f/255\n", item.c_str(), c.rmse);
      EXPECT_LE(c.rmse, bound) << item;
    }
  }
  Timed builtin(const std::string& scene, const std::string& out, int w, int h, int np = 0) {
    return timed([&] {
      return render(np, {scene, "--engine", "builtin", "--set", "builtin.model=classic", "--spp",
                         "1", "-o", out, "--width", std::to_string(w), "--height",
                         std::to_string(h), "--no-report", "--threads", np ? "1" : "2"});
    });
  }
};

bool have(const char* program) {
  const std::string cmd = std::string("command -v ") + program + " >/dev/null 2>&1";
  return std::system(cmd.c_str()) == 0;
}

void write_test_texture(const fs::path& p) {
  // An 8x8 PNG with distinct, non-grey texels, so nearest and bilinear lookups show.
  std::vector<unsigned char> px;
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x) {
      px.push_back(static_cast<unsigned char>((x * 37 + y * 11) % 256));
      px.push_back(static_cast<unsigned char>((x * 19 + y * 53) % 256));
      px.push_back((x + y) % 2 ? 128 : 32);
    }
  auto out = OIIO::ImageOutput::create(p.string());
  ASSERT_TRUE(out);
  OIIO::ImageSpec spec(8, 8, 3, OIIO::TypeDesc::UINT8);
  ASSERT_TRUE(out->open(p.string(), spec));
  ASSERT_TRUE(out->write_image(OIIO::TypeDesc::UINT8, px.data()));
  out->close();
}

}  // namespace

TEST_F(Agreement, ClassicModelMatchesPovrayOnTheCorpus) {
  if (!have("povray")) FAIL() << "povray is not installed (scripts/setup installs it)";
  write("lang_parts.inc", kLangPartsInc);
  write("camera_parts.inc", kCameraPartsInc);
  write_test_texture(dir / "tex.png");
  std::printf("\n%-10s %8s %9s %7s %11s %9s %9s  %s\n", "scene", "RMSE", ">4/255", "worst", "at",
              "povray s", "builtin s", "covers");
  int passed = 0;
  for (const Scene& s : kScenes) {
    const std::string pov = std::string(s.name) + ".pov";
    write(pov, s.text);
    const Timed p = povray(pov, std::string(s.name) + ".povray.png", kWidth, kHeight);
    ASSERT_EQ(p.result.code, 0) << s.name << ": povray failed: " << p.result.err;
    const Timed b = builtin(pov, std::string(s.name) + ".builtin.png", kWidth, kHeight);
    ASSERT_EQ(b.result.code, 0) << s.name << ": builtin failed: " << b.result.err;
    const Comparison c = compare(dir / (std::string(s.name) + ".povray.png"),
                                 dir / (std::string(s.name) + ".builtin.png"));
    ASSERT_TRUE(c.ok) << s.name << ": " << c.error;
    char at[32];
    std::snprintf(at, sizeof at, "(%d,%d)", c.worst_x, c.worst_y);
    std::printf("%-10s %6.3f/255 %8.3f%% %7d %11s %9.2f %9.2f  %s\n", s.name, c.rmse, 100 * c.over,
                c.worst, at, p.seconds, b.seconds, s.covers);
    EXPECT_LE(c.rmse, kMaxRmse) << s.name;
    EXPECT_LE(c.over, kMaxOverFraction) << s.name;
    if (c.rmse <= kMaxRmse && c.over <= kMaxOverFraction) ++passed;
  }
  std::printf("%d of %zu scenes within RMSE <= 1/255 and <= 0.5%% of pixels over 4/255\n", passed,
              std::size(kScenes));
  std::fflush(stdout);
}

// POV-Ray's own example scenes (package povray-examples): a fixed selection from the corpus
// that scripts/pov-corpus measures, at a small size, each held to the bound that script
// measured for it (RMSE in 8-bit steps against `povray -A`). Closed-form scenes agree to
// within rounding; scenes with noise patterns (our own noise, not POV-Ray's tables) or
// jittered area lights get the looser bound their differences need.
struct Example {
  const char* path;  // under /usr/share/doc/povray/examples
  double max_rmse;
  const char* why;
};
const Example kExamples[] = {
    {"advanced/sombrero.pov", 1.0,
     "measured 0.000: a grid of spheres from nested #while loops, exact"},
    {"lights/arealit2.pov", 1.0, "measured 0.313: area lights, exact but for rounding"},
    {"advanced/bwstripe.pov", 3.0,
     "measured 2.122: a gradient pigment behind a transmitting sphere"},
    {"textures/patterns/leopard.pov", 1.0,
     "measured 0.000: leopard pigments and normals (POV-Ray's slope estimate), reflecting"},
    {"textures/patterns/onion.pov", 1.0,
     "measured 0.000: onion pigments and normals, their one-sided creases where the value "
     "wraps, reflecting"},
    {"objects/quartic/piriform.pov", 1.0, "measured 0.000: a quartic surface, exact"},
    {"objects/quartic/helix.pov", 1.0, "measured 0.000: quartics in CSG, exact"},
    {"objects/ttf1.pov", 1.0, "measured 0.098: text, its curves flattened into straight pieces"},
    {"textures/pigments/transmitfx.pov", 3.5,
     "measured 2.453: an orthographic camera sized by its look_at distance, exact; small text, "
     "whose flattened curves move edge pixels"},
    {"incdemo/woods/wood_2.pov", 12.0,
     "measured 9.597: layered wood textures, their turbulence on our own noise"},
    {"objects/blob.pov", 1.0, "measured 0.000: a blob of three components (old syntax), exact"},
    {"objects/blob1a.pov", 1.0, "measured 0.000: a blob of cylinders and a negative sphere, exact"},
    {"objects/blob1c.pov", 1.0, "measured 0.000: a blob of spheres and cylinders, exact"},
    {"advanced/crater/crater.pov", 1.0,
     "measured 0.000: a smooth height field from a 16-bit grey PNG, exact"},
    {"objects/csg/hfclip.pov", 11.0,
     "measured 8.378: a height field clipped by a cylinder and clipping one (exact with a "
     "plain pigment); its wood pigment's turbulence on our own noise"},
    {"objects/polygon.pov", 1.0,
     "measured 0.008: polygons with holes, exact but for one pixel one step apart"},
    {"templates/Basic_Scenes/Squared_XZ_righthand_y_up.pov", 1.0,
     "measured 0.008: a checker of two textures, exact"},
    {"textures/patterns/fractals3.pov", 1.0, "measured 0.000: mandel pigments, exact"},
    {"textures/patterns/mandel.pov", 1.0, "measured 0.000: a mandel pigment and a mandel normal"},
    {"objects/quartic/hyptorus.pov", 1.0,
     "measured 0.000: a quartic that leaves its bounded_by sphere, cut at its outline"},
    {"objects/quartic/witch.pov", 1.0,
     "measured 0.121: a quartic with a radial normal (POV-Ray's slope estimate)"},
    {"incdemo/circletext.pov", 5.0,
     "measured 4.066: text placed by max_extent; the edges of small flattened glyphs"},
    {"interior/media/media1.pov", 1.0,
     "measured 0.000: spotlights through scattering media, dimmed on their way, exact"},
    {"interior/media/hollow1.pov", 1.0,
     "measured 0.000: fog inside a hollow sphere, a light dimmed by it (media_attenuation)"},
    {"textures/pigments/mappr2.pov", 1.0,
     "measured 0.000: cylindrical and torus image maps (map_type 2 and 5), exact"},
    {"textures/pigments/interp.pov", 1.0,
     "measured 0.000: spherical image maps, bilinear and by normalised distance, exact"},
    {"advanced/mtmand.pov", 2.5,
     "measured 1.329 to 1.357: a bump map by normalised distance on a sphere, its planet's "
     "mandel pigment"},
    {"lights/parallel_lights.pov", 1.0, "measured 0.000: a parallel light's shadows, exact"},
    {"advanced/infinitybox.pov", 1.5, "measured 0.375: mirrors seen through an interior_texture"},
    {"textures/patterns/quilted.pov", 1.0,
     "measured 0.000: quilted pigments and POV-Ray's own quilted normal, exact"},
    {"textures/patterns/quilt2.pov", 1.0,
     "measured 0.520: quilted normals of nine control points (bump size 5), reflecting; a few "
     "pixels on the cubes' edges, where the normal turns over"},
    {"textures/patterns/brick.pov", 1.0,
     "measured 0.000: brick pigments and normals, box faces on the joints' edges"},
    {"textures/patterns/gradient.pov", 1.0,
     "measured 0.000: steep gradient normals whose reflections POV-Ray mirrors back up"},
    {"textures/normals/slopemap.pov", 1.0, "measured 0.000: slope_maps on an onion normal"},
    {"interior/iortest.pov", 1.0,
     "measured 0.000: glass boxes standing on a plane, their bottoms in it (the plane shows)"},
    {"objects/isosurfaces.pov", 8.0,
     "measured 6.371: twelve isosurfaces, exact but the one displaced by f_noise3d (our own "
     "noise)"},
};

TEST_F(Agreement, PovRaysOwnExampleScenesAgreeWithinTheirBounds) {
  if (!have("povray")) FAIL() << "povray is not installed (scripts/setup installs it)";
  const fs::path root = "/usr/share/doc/povray/examples";
  if (!fs::exists(dir / "none.ini")) write("none.ini", "");
  std::printf("\n%-44s %10s %10s  %s\n", "example", "RMSE", "bound", "why");
  for (const Example& e : kExamples) {
    const fs::path scene = root / e.path;
    ASSERT_TRUE(fs::exists(scene)) << scene << " (package povray-examples)";
    const std::string name = fs::path(e.path).stem().string();
    const Result p = run(
        {"povray", "-D", "-V", "+I" + scene.string(), "+O" + name + ".povray.png", "+W80", "+H60",
         "-A", "+FN8", "+L" + scene.parent_path().string(), "+L/usr/share/povray-3.7/include"},
        dir, {{"POVINI", (dir / "none.ini").string()}});
    ASSERT_EQ(p.code, 0) << e.path << ": povray failed: " << p.err;
    const Timed b = builtin(scene.string(), name + ".builtin.png", 80, 60);
    ASSERT_EQ(b.result.code, 0) << e.path << ": " << b.result.err;
    const Comparison c = compare(dir / (name + ".povray.png"), dir / (name + ".builtin.png"));
    ASSERT_TRUE(c.ok) << e.path << ": " << c.error;
    std::printf("%-44s %6.3f/255 %6.3f/255  %s\n", e.path, c.rmse, e.max_rmse, e.why);
    EXPECT_LE(c.rmse, e.max_rmse) << e.path;
  }
  std::fflush(stdout);
}

// Isosurfaces: a declared function called with a parameter in a box that clips it (the
// container's faces seen), functions.inc's f_torus in a sphere container, f_rounded_box in a
// difference (max_trace 4, so the cut's far side is found), on a plane with a function
// pigment. POV-Ray stops its search at `accuracy` (0.001) and shades from there, which leaves
// a faint speckle of self-shadowing on the rounded box's flat faces; the engine bisects each
// crossing to full precision, so those pixels differ: measured RMSE 0.656/255, 0.82 % of
// pixels over 4/255.
constexpr double kIsoMaxRmse = 1.0;
constexpr double kIsoMaxOverFraction = 0.015;

TEST_F(Agreement, IsosurfacesMatchPovray) {
  if (!have("povray")) FAIL() << "povray is not installed (scripts/setup installs it)";
  write("iso.pov", R"(#version 3.7;
global_settings { assumed_gamma 1.0 }
#include "functions.inc"
camera { location <0, 2.5, -6> look_at <0, 0.4, 0> angle 50 right x*image_width/image_height }
light_source { <4, 6, -5> color rgb 1 }
light_source { <-5, 3, -2> color rgb 0.4 }
plane { y, -0.6 pigment { function { abs(x) + abs(z) } color_map { [0 rgb <0.8, 0.7, 0.6>] [1 rgb <0.4, 0.4, 0.5>] } } }
#declare Ball = function(a, b, c, r) { sqrt(a*a + b*b + c*c) - r }
isosurface { function { Ball(x, y, z, 1.2) } contained_by { box { -1, 1 } }
  pigment { rgb <1, 0.3, 0.2> } finish { phong 0.6 } scale 0.6 rotate y*30 translate <-1.6, 0, 0> }
isosurface { function { f_torus(x, y, z, 0.7, 0.25) } max_gradient 1.1 contained_by { sphere { 0, 1 } }
  pigment { rgb <0.2, 0.5, 1> } finish { specular 0.5 } rotate x*-50 translate <0, 0.3, 0.3> }
difference {
  isosurface { function { f_rounded_box(x, y, z, 0.2, 0.6, 0.6, 0.6) } max_trace 4 }
  sphere { <0, 0, -0.6>, 0.45 }
  pigment { rgb <0.3, 0.9, 0.4> } rotate y*-35 translate <1.6, 0, 0>
}
)");
  const Comparison c = side_by_side("iso", kWidth, kHeight);
  ASSERT_TRUE(c.ok) << c.error;
  std::printf("isosurfaces against povray: RMSE %.3f/255, %.3f%% of pixels over 4/255\n", c.rmse,
              100 * c.over);
  EXPECT_LE(c.rmse, kIsoMaxRmse);
  EXPECT_LE(c.over, kIsoMaxOverFraction);
}

// bicubic_patch: POV-Ray's flatness 0 splits each patch into 2^u_steps x 2^v_steps pieces of
// two smooth triangles, as the built-in engine does; a checker in space and a uv-mapped one.
// Measured: RMSE 0.000/255 at 64x48; the bound leaves room for a rounding in the shading.
TEST_F(Agreement, BicubicPatchesMatchPovray) {
  constexpr double kPatchMaxRmse = 0.5;
  if (!have("povray")) FAIL() << "povray is not installed (scripts/setup installs it)";
  write("patch.pov", R"(#version 3.7;
global_settings { assumed_gamma 1.0 }
background { rgb <0.1, 0.12, 0.2> }
camera { location <0, 2, -6> look_at <0, 0.2, 0> angle 45 right x*image_width/image_height }
light_source { <4, 6, -5> color rgb 1 } light_source { <-5, 3, -2> color rgb 0.4 }
bicubic_patch { type 1 flatness 0 u_steps 4 v_steps 4
  <0,0,2>, <1,0,0>, <2,0,0>, <3,0,-2>, <0,1,0>, <1,1,0>, <2,1,0>, <3,1,0>,
  <0,2,0>, <1,2,0>, <2,2,0>, <3,2,0>, <0,3,2>, <1,3,0>, <2,3,0>, <3,3,-2>
  pigment { checker rgb <1, 0.2, 0.1> rgb 1 scale 0.5 } finish { phong 0.5 }
  translate <-1.5, -1.5, 0> scale 0.6 rotate <60, -30, 0> translate <-1.1, 0.2, 0>
}
bicubic_patch { type 0 u_steps 3 v_steps 3
  uv_vectors <0,0>, <1,0>, <1,1>, <0,1>
  <0,0,0>, <1,0,1>, <2,0,1>, <3,0,0>, <0,1,1>, <1,1,2>, <2,1,2>, <3,1,1>,
  <0,2,1>, <1,2,2>, <2,2,2>, <3,2,1>, <0,3,0>, <1,3,1>, <2,3,1>, <3,3,0>
  texture { uv_mapping pigment { checker rgb <0.2, 0.4, 1> rgb 0.9 scale 0.25 } }
  translate <-1.5, -1.5, -1> scale 0.5 rotate <-70, 20, 0> translate <1.2, 0.2, 0>
}
)");
  const Comparison c = side_by_side("patch", 64, 48);
  EXPECT_TRUE(c.ok && c.rmse <= kPatchMaxRmse) << c.error << " RMSE " << c.rmse << "/255";
}

// uv_mapping: an image (interpolated) on a mesh2 quad by its uv_vectors and uv_indices, a
// checker on a sphere by POV-Ray's longitude and latitude, an image once on a mesh triangle;
// the objects are moved after their uv-mapped textures, which stay on their surfaces.
TEST_F(Agreement, UvMappingMatchesPovray) {
  if (!have("povray")) FAIL() << "povray is not installed (scripts/setup installs it)";
  write_test_texture(dir / "tex.png");
  write("uv.pov", R"(#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { location <0, 0.5, -4.5> look_at <0, 0, 0> angle 50 right x*image_width/image_height }
light_source { <-3, 4, -6> color rgb 1 }
background { rgb <0.1, 0.1, 0.15> }
mesh2 {
  vertex_vectors { 4, <-1,-1,0>, <1,-1,0>, <1,1,0>, <-1,1,0> }
  uv_vectors { 4, <0,0>, <1,0>, <1,1>, <0,1> }
  face_indices { 2, <0,1,2>, <0,2,3> }
  uv_indices { 2, <0,1,2>, <0,2,3> }
  texture { uv_mapping pigment { image_map { png "tex.png" interpolate 2 } } finish { ambient 0.3 diffuse 0.7 } }
  rotate y*20 scale 0.8 translate <-1.3, 0.3, 0>
}
sphere { <0, 0, 0>, 0.9
  uv_mapping pigment { checker rgb <1, 0.5, 0.1> rgb <0.1, 0.2, 0.8> scale <0.125, 0.25, 1> }
  finish { ambient 0.2 diffuse 0.8 }
  rotate <-20, 30, 0> translate <1.1, 0.1, 0>
}
mesh { triangle { <-0.6, -1.6, -0.5>, <0.6, -1.6, -0.5>, <0, -0.6, -0.5> uv_vectors <0, 0>, <2, 0>, <0, 2> }
  texture { pigment { uv_mapping image_map { png "tex.png" once } } finish { ambient 0.4 diffuse 0.6 } }
}
)");
  const Comparison c = side_by_side("uv", kWidth, kHeight);
  ASSERT_TRUE(c.ok) << c.error;
  std::printf("uv_mapping against povray: RMSE %.3f/255, %.3f%% of pixels over 4/255\n", c.rmse,
              100 * c.over);
  EXPECT_LE(c.rmse, kUvMaxRmse);
}

// A spotlit Henyey-Greenstein atmosphere (MediaMatchPovray).
const char* const kMediaBeam = R"(#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { location <0, 2, -8> look_at <0, 1, 0> angle 50 }
media { scattering { 5, rgb <0.04, 0.05, 0.06> eccentricity 0.4 } absorption 0.01 intervals 2 samples 3 }
light_source { <0, 6, 0> rgb <1.5, 1.4, 1.2> spotlight point_at <0, 0, 0> radius 15 falloff 22 tightness 2 media_attenuation on }
light_source { <-5, 5, -5> rgb 0.3 media_interaction off }
box { <-6, -0.01, -9>, <6, 8, 6> pigment { rgb 0.8 } finish { ambient 0.1 diffuse 0.6 } hollow }
sphere { <0, 2, 0>, 0.7 pigment { rgb <1, 0.3, 0.2> } finish { phong 0.5 } }
sphere { <2, 1, -1>, 0.8 pigment { rgbf <0.9, 1, 0.9, 0.8> } interior { ior 1.3 } hollow })";

// Participating media in the classic model, by POV-Ray 3.7.0's integration (no jitter, so
// both sides sample the same points): a Henyey-Greenstein atmosphere lit by a spotlight
// (its lit interval), with a sphere's shadow in the beam and the beam dimmed on its way
// (media_attenuation), a fill light that lights no media, seen through a hollow glass sphere;
// two media in one sphere, emitting, absorbing and Rayleigh-scattering, their densities a
// colour_map and a density_map, seen directly, reflected in a floor and refracted by glass.
// Measured RMSE 0.000/255 for both (the same image).
TEST_F(Agreement, MediaMatchPovray) {
  if (!have("povray")) FAIL() << "povray is not installed (scripts/setup installs it)";
  const std::string beam = kMediaBeam;
  write("beam.pov", beam);
  write("media.pov", R"(#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { location <0, 1, -6> look_at <0, 0.5, 0> angle 45 }
background { rgb <0.1, 0.15, 0.3> }
light_source { <4, 6, -5> rgb 1 }
plane { y, -1 pigment { checker rgb 0.9 rgb 0.3 } finish { reflection 0.3 } }
sphere { 0, 1 pigment { rgbt 1 } finish { ambient 0 diffuse 0 } hollow
  interior { media { emission <0.6, 0.3, 0.1> absorption <0.2, 0.5, 1> density { spherical color_map { [0 rgb 0] [0.5 rgb <1, 0.6, 0.3>] [1 rgb 1] } } }
             media { scattering { 4, rgb 0.3 } density { gradient y density_map { [0.3 rgb 0] [0.7 boxed scale 0.5 ] } } } }
  translate <-1, 0.2, 0> }
sphere { <1.2, 0.3, 0.5>, 0.8 pigment { rgbf <1, 1, 1, 0.9> } finish { reflection 0.1 } interior { ior 1.4 } })");
  for (const char* name : {"beam", "media"}) {
    const Comparison c = side_by_side(name, kWidth, kHeight);
    ASSERT_TRUE(c.ok) << c.error;
    std::printf("%s against povray: RMSE %.3f/255, %.3f%% of pixels over 4/255\n", name, c.rmse,
                100 * c.over);
    EXPECT_LE(c.rmse, kMediaMaxRmse) << name;
  }
  // The beam sampled at random (method 1: 5 intervals of 3 samples), which both sides draw
  // from their own random numbers: they agree in the mean, measured RMSE 1.49/255.
  std::string text = beam;
  text.replace(text.find("intervals 2 samples 3"), 21, "intervals 5 samples 3 method 1");
  write("random.pov", text);
  const Comparison c = side_by_side("random", kWidth, kHeight);
  ASSERT_TRUE(c.ok) << c.error;
  std::printf("random against povray: RMSE %.3f/255\n", c.rmse);
  EXPECT_LE(c.rmse, kRandomMediaMaxRmse);
}

// POV-Ray's closed-form patterns are exact: each one, seen flat on a plane through a
// black-to-white map (ambient only), is the same image as povray's. A mirrored radial, a
// spiral1 turned by a quarter of its arms, an unnormalised gradient and a checker that
// switched 1e-4 early were each found this way.
TEST_F(Agreement, ClosedFormPatternsAreTheSameImage) {
  if (!have("povray")) FAIL() << "povray is not installed (scripts/setup installs it)";
  const char* const patterns[] = {
      "radial",
      "radial frequency 3 rotate x*-90",
      "spiral1 3",
      "spiral1 2 ramp_wave",
      "gradient 2*x",
      "gradient <1, 2, 3> triangle_wave",
      "leopard",
      "onion frequency 2",
      "spherical",
      "cylindrical rotate x*30",
      "planar",
      "boxed scale 0.5",
      "marble",
      "wood",
      "gradient x sine_wave",
      "gradient y scallop_wave frequency 3 phase 0.2",
      "gradient x poly_wave 2.5",
  };
  // The RMSE of the built-in engine's image of `text` from povray's, both w x h.
  auto rmse = [&](const std::string& name, const std::string& text, int w, int h) {
    write(name + ".pov", "global_settings { assumed_gamma 1.0 }\n" + text);
    const Comparison c = side_by_side(name, w, h);
    EXPECT_TRUE(c.ok) << text << ": " << c.error;
    return c.ok ? c.rmse : 255.0;
  };
  int i = 0;
  for (const char* pattern : patterns) {
    const double e = rmse("pattern" + std::to_string(i++),
                          "camera { orthographic location <0, 0, -9.7> look_at <0, 0, 0.3> up "
                          "y*4 right x*4 }\nplane { z, 0.3 pigment { " +
                              std::string(pattern) +
                              " color_map { [0 rgb 0] [1 rgb 1] } } finish { ambient 1 diffuse "
                              "0 } }\n",
                          64, 64);
    std::printf("%-48s RMSE %.3f/255\n", pattern, e);
    EXPECT_LE(e, 0.5) << pattern;
  }
  // The checker's cells switch where POV-Ray's do: exactly at the integers, seen through a
  // scale of 10000 that would magnify an early switch.
  EXPECT_EQ(rmse("checker",
                 "camera { orthographic location <0.5, 10, -1> look_at <0.5, 0, -1> up z*4 right "
                 "x*4 }\nplane { y, 0 pigment { checker rgb 0 rgb 1 scale <1, 1, 10000> } finish "
                 "{ ambient 1 diffuse 0 } }\n",
                 16, 400),
            0);
  // Looking straight down the sky vector, POV-Ray keeps the given right vector (and turns it
  // over when the given vectors are not left-handed): which way is up and which is left.
  const double down = rmse("down",
                           "camera { location <0.5, 10, -1> look_at <0.5, 0, -1> }\n"
                           "plane { y, 0 pigment { gradient <1, 0, 3> color_map { [0 rgb 0] [1 "
                           "rgb 1] } scale 20 translate <-9, 0, -11> } finish { ambient 1 "
                           "diffuse 0 } }\n",
                           64, 48);
  std::printf("a camera looking down the sky vector: RMSE %.3f/255\n", down);
  EXPECT_LE(down, 0.5);
}

// Image maps by POV-Ray's map types (spherical, nearest and bilinear; cylindrical once,
// by normalised distance; torus) and bump maps (a planar one interpolated, a spherical one
// by palette index, one by normalised distance, one `once` on a box's faces), against
// povray's images of the same scenes (POV-Ray's own test.png, bumpmap_.png, mtmandj.png).
// Measured: both images are povray's (RMSE 0.000/255 at 128x96; 0.011/255 at 320x240, two
// pixels of the bump maps one step apart).
constexpr double kImageMapsMaxRmse = 0.5;

TEST_F(Agreement, ImageMapTypesAndBumpMapsMatchPovray) {
  if (!have("povray")) FAIL() << "povray is not installed (scripts/setup installs it)";
  const std::string head = R"(#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { location <0, 1.5, -6> look_at <0, 0, 0> angle 55 right x*image_width/image_height }
light_source { <-3, 5, -6> color rgb 1 }
background { rgb <0.1, 0.1, 0.15> }
)";
  write("maps.pov", head + R"(
#declare F = finish { ambient 0.3 diffuse 0.7 }
sphere { 0, 1 pigment { image_map { png "test.png" map_type 1 } } finish { F } rotate <-20, 30, 0> translate <-2.2, 0.6, 0> }
sphere { 0, 1 pigment { image_map { png "test.png" map_type 1 interpolate 2 } } finish { F } rotate <50, -60, 0> translate <0, 0.6, 0> }
cylinder { 0, y, 1 open pigment { image_map { png "test.png" map_type 2 once interpolate 4 } } finish { F }
  translate -0.5*y scale <0.8, 1.6, 0.8> rotate <20, -40, 0> translate <2.2, 0.6, 0> }
torus { 1, 0.35 pigment { image_map { png "test.png" map_type 5 } } finish { F } rotate <-50, 20, 0> translate <-1.2, -1.4, 0> }
)");
  write("bumps.pov", head + R"(
plane { z, 1 pigment { rgb 0.8 } normal { bump_map { png "bumpmap_.png" bump_size 3 interpolate 2 } scale 3 translate <-1.5, -1.5, 0> } finish { phong 0.4 } }
sphere { 0, 1 pigment { rgb <1, 0.7, 0.4> } normal { bump_map { png "test.png" map_type 1 bump_size 0.3 use_index } }
  finish { phong 0.5 } rotate <-20, 30, 0> translate <-1.8, 0.2, -1> }
sphere { 0, 1 pigment { rgb <0.4, 0.7, 1> } normal { bump_map { png "mtmandj.png" map_type 1 bump_size 5 interpolate 4 } }
  finish { phong 0.5 } rotate <20, -30, 0> translate <0.6, 0.2, -1> }
box { -0.6, 0.6 pigment { rgb 0.9 } normal { bump_map { png "mtmandj.png" once bump_size 2 } scale 1.2 translate -0.6 }
  rotate <30, -40, 0> translate <2.4, -0.5, -1> }
)");
  for (const char* name : {"maps", "bumps"}) {
    const Comparison c = side_by_side(name, kWidth, kHeight);
    ASSERT_TRUE(c.ok) << c.error;
    std::printf("%s against povray: RMSE %.3f/255, %.3f%% of pixels over 4/255\n", name, c.rmse,
                100 * c.over);
    EXPECT_LE(c.rmse, kImageMapsMaxRmse) << name;
  }
}

// interior_texture (a clipped sphere's inside, a filtering union's far side seen from inside
// and in its shadow) under a parallel light, against povray's image. Measured: the same image
// (RMSE 0.000/255 at 128x96).
TEST_F(Agreement, InteriorTexturesAndParallelLightsMatchPovray) {
  if (!have("povray")) FAIL() << "povray is not installed (scripts/setup installs it)";
  write("inside.pov", R"(#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { location <0, 3, -6> look_at <0, 0.3, 0> angle 50 right x*image_width/image_height }
light_source { <20, 70, -10> rgb 1 parallel point_at <0, 0, 0> }
light_source { <-4, 5, -6> rgb 0.4 }
plane { y, -1 pigment { checker rgb 0.9 rgb 0.6 } }
sphere { 0, 1 texture { pigment { rgb <0.4, 0.5, 1> } finish { phong 0.5 } }
  interior_texture { pigment { gradient y color_map { [0 rgb <1, 0.6, 0.1>] [1 rgb <0.6, 0.1, 0.1>] } } }
  clipped_by { plane { -z, 0.2 } } rotate y*30 translate <-1.3, 0.2, 0> }
union { box { -0.6, 0.6 } sphere { <0, 0.6, 0>, 0.45 }
  texture { pigment { rgb 1 filter 0.7 } }
  interior_texture { pigment { rgb <0.2, 1, 0.3> } finish { ambient 0.4 } }
  rotate y*-25 translate <1.3, -0.2, 0.5> }
)");
  const Comparison c = side_by_side("inside", kWidth, kHeight);
  ASSERT_TRUE(c.ok) << c.error;
  std::printf("interior textures and a parallel light against povray: RMSE %.3f/255\n", c.rmse);
  EXPECT_LE(c.rmse, kImageMapsMaxRmse);
}

// Pattern normals lean as POV-Ray's do: its slope estimate from four samples on a
// tetrahedron 0.02 across, which sets both the steepness (2/15 of the bump size per unit of
// slope) and the one-sided creases where a ramp wraps, on planes and spheres, scaled, turned
// and steep.
TEST_F(Agreement, PatternNormalsAreTheSameImage) {
  if (!have("povray")) FAIL() << "povray is not installed (scripts/setup installs it)";
  each_within(
      "normal",
      {"gradient x, 1 scale 0.3", "gradient <1, 1, 0>, 3 scale 0.5", "onion, 2 scale 0.4",
       "leopard, 4 scale 0.05", "radial, 1 frequency 6", "spiral1 3, 1 scale 0.5 rotate x*90",
       "marble, 2 scale 0.5 rotate y*30", "gradient y, 8 scale 0.2"},
      [](const std::string& normal) {
        return "global_settings { assumed_gamma 1.0 }\n"
               "camera { location <0, 2, -4> look_at <0, 0.3, 0> angle 50 }\n"
               "light_source { <-4, 6, -3> color rgb 1 }\n"
               "plane { y, -1 pigment { rgb 0.8 } normal { " +
               normal +
               " } finish { ambient 0.1 diffuse 0.9 } }\n"
               "sphere { <0, 0.2, 0>, 1.1 pigment { rgb <1, 0.6, 0.3> } normal { " +
               normal + " } finish { ambient 0.1 diffuse 0.9 phong 0.5 } }\n";
      },
      64, 48, 0.1);
}

// The normals POV-Ray computes apart from their pattern's slope (quilted: the offset from the
// cube's centre times its cubic, with the default control points and a bump size over 1),
// slope_maps whose entries lie closer than 1 apart (their slopes are per unit of the weight
// between two entries), reflections of steep normals that would point under the surface
// (POV-Ray mirrors them back), and `accuracy`, the size of the slope's tetrahedron (which
// sets the width of the creases where a ramp wraps). Measured: RMSE 0 to 0.01/255 at 64x48,
// 0.116 for the onion of accuracy 0.005 (pixels on its narrow creases).
TEST_F(Agreement, OwnNormalsSlopeMapsAndTheirReflectionsAreTheSameImage) {
  if (!have("povray")) FAIL() << "povray is not installed (scripts/setup installs it)";
  each_within(
      "own",
      {"quilted 0.6 scale 0.4", "quilted 3 control0 0 control1 0.5 scale 0.3 rotate <20, 30, 0>",
       "quilted 1 control0 0.8 control1 -0.3 scale 0.5 translate 0.2",
       "gradient x slope_map { [0 <0, 1>] [0.5 <1, 1>] [0.5 <1, -1>] [1 <0, -1>] } scale 0.4",
       "onion slope_map { [0 <0, 3>] [0.2 <1, 0>] [0.7 <0, -3>] [0.7 <0.5, 0>] } scale 0.5",
       "gradient y, 6 scale 0.15", "gradient x, 1 accuracy 0.1 scale 0.3",
       "onion, 2 accuracy 0.005 scale 0.4"},
      [](const std::string& normal) {
        return "global_settings { assumed_gamma 1.0 }\n"
               "camera { location <0, 2, -4> look_at <0, 0.3, 0> angle 50 }\n"
               "light_source { <-4, 6, -3> color rgb 1 }\n"
               "background { rgb <0.2, 0.3, 0.5> }\n"
               "plane { y, -1 pigment { checker rgb 0.8 rgb 0.3 } normal { " +
               normal +
               " } finish { ambient 0.1 diffuse 0.9 reflection 0.3 } }\n"
               "sphere { <0, 0.2, 0>, 1.1 pigment { rgb <1, 0.6, 0.3> } normal { " +
               normal + " } finish { ambient 0.1 diffuse 0.6 phong 0.5 reflection 0.4 } }\n";
      },
      64, 48, 0.2);
}

// The camera's items: since #version 3.5 POV-Ray takes them in a fixed order (angle, look_at,
// then the transforms, whatever the order written); before it, each where it is written (a
// transform before look_at moves only the location, an angle before right sizes by the
// default right, a second location after look_at no longer aims, orthographic sizes itself
// by the look_at of that moment). Measured: RMSE 0 to 0.01/255 at 64x48.
TEST_F(Agreement, CameraItemsTakeTheirOrderAsInPovray) {
  if (!have("povray")) FAIL() << "povray is not installed (scripts/setup installs it)";
  const char* const cameras[] = {
      "location <0, 2, -10> translate x*3 look_at <0, 0, 0>",
      "angle 30 right x*2 location <0, 3, -8> look_at 0",
      "location <1, 5, -6> look_at <0, 0, 0> location <0, 2, -10>",
      "location <0, 2, -10> scale <1, 2, 1> look_at <0, 0, 0> sky <0.3, 1, 0>",
      "orthographic location <0, 4, -10> look_at 0",
      "location <0, 2, -10> matrix <1, 0, 0, 0, 1, 0, 0.2, 0, 1, 1, 0, 0> look_at 0 rotate z*10",
  };
  std::vector<std::string> items;
  for (const char* version : {"3.1", "3.7"})
    for (const char* camera : cameras)
      items.push_back("#version " + std::string(version) + "; camera { " + camera + " }");
  each_within(
      "camera", items,
      [](const std::string& camera) {
        return camera +
               "\nglobal_settings { assumed_gamma 1.0 }\n"
               "light_source { <10, 20, -30> color rgb 1 }\n"
               "sphere { 0, 1 pigment { rgb <1, 0, 0> } }\n"
               "sphere { <3, 0, 0>, 1 pigment { rgb <0, 1, 0> } }\n"
               "box { <-3, -0.9, -1>, <-1.5, 2, 1> pigment { rgb <0.3, 0.3, 1> } }\n"
               "plane { y, -1 pigment { checker rgb 1 rgb 0.5 } }\n";
      },
      64, 48, 0.1);
}

// Surfaces that meet the ray at the same point: a glass box and an opaque one standing on a
// plane, their bottom faces in it (POV-Ray tests the plane first, and its box and plane
// crossings are the same arithmetic, so the plane shows), and a box whose faces lie on the
// edges of brick joints (POV-Ray's joints end 1e-10 before their place). Measured: RMSE
// 0.000/255 at 128x96 (11.2/255 before).
TEST_F(Agreement, CoincidentFacesAndJointEdgesAreTheSameImage) {
  if (!have("povray")) FAIL() << "povray is not installed (scripts/setup installs it)";
  write("coincident.pov", R"(#version 3.7;
global_settings { assumed_gamma 1.0 max_trace_level 10 }
camera { location <0, 3, -7> look_at <0, 0.2, 0> angle 50 right x*image_width/image_height }
light_source { <-4, 8, -5> color rgb 1 }
background { rgb <0.2, 0.3, 0.5> }
plane { y, -1 pigment { checker rgb <0.9, 0.8, 0.6> rgb <0.2, 0.3, 0.2> } }
box { -1, 1 rotate y*35 translate <-2.2, 0, 0> pigment { rgbf <1, 1, 1, 0.8> } finish { phong 0.5 } interior { ior 1.5 } }
box { <-0.8, -1, -0.8>, <0.8, 0.3, 0.8> rotate y*-20 pigment { rgb <1, 0.3, 0.2> } }
box { -0.75, 0.75 pigment { brick rgb 1, rgb <0.5, 0.1, 0> scale 0.1 } rotate <-30, 30, 0> translate <2.2, 0.3, 0> }
)");
  const Comparison c = side_by_side("coincident", kWidth, kHeight);
  ASSERT_TRUE(c.ok) << c.error;
  std::printf("coincident faces against povray: RMSE %.3f/255, %.3f%% of pixels over 4/255\n",
              c.rmse, 100 * c.over);
  EXPECT_LE(c.rmse, 0.1);
}

// brick, hexagon, quilted and mandel pigments, and patterned textures: a checker of two
// textures (one with a highlight), a gradient texture_map blending two finishes, an average,
// against POV-Ray's image of the same scene.
TEST_F(Agreement, PatternsAndTextureMapsMatchPovray) {
  if (!have("povray")) FAIL() << "povray is not installed (scripts/setup installs it)";
  write("pat.pov", R"(#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { location <0, 2.5, -6> look_at <0, 0.3, 0> angle 55 right x*image_width/image_height }
light_source { <-4, 6, -5> color rgb 1 }
background { rgb <0.1, 0.1, 0.15> }
plane { y, -1
  texture { checker
    texture { pigment { rgb <0.8, 0.8, 0.7> } finish { ambient 0.2 diffuse 0.6 phong 0.8 } }
    texture { pigment { brick rgb 0.3, rgb <0.7, 0.2, 0.1> brick_size 0.5 mortar 0.05 }
              finish { ambient 0.2 diffuse 0.7 } }
    scale 2 }
}
box { <-2.4, -1, -0.5>, <-1.2, 0.6, 0.5>
  pigment { hexagon rgb <1, 0.2, 0.2>, rgb <0.2, 1, 0.2>, rgb <0.2, 0.2, 1> scale 0.2 rotate x*90 }
  finish { ambient 0.3 diffuse 0.6 }
}
sphere { <0, 0, 0>, 0.9
  texture { gradient y
    texture_map {
      [0.3 pigment { quilted control0 0.2 control1 0.9 color_map { [0 rgb 0.2] [1 rgb <1, 0.8, 0.3>] } scale 0.3 }
           finish { ambient 0.2 diffuse 0.7 }]
      [0.7 pigment { rgb <0.2, 0.4, 0.9> } finish { ambient 0.1 diffuse 0.5 phong 1 phong_size 60 }]
    }
    scale 1.8 translate -0.9*y }
}
box { <1.2, -1, -0.5>, <2.4, 0.6, 0.5>
  texture { average texture_map {
    [1 pigment { mandel 40 color_map { [0 rgb 0] [0.3 rgb <1, 0.5, 0>] [1 rgb 1] } scale 0.6 translate <1.6, 0, 0> }
       finish { ambient 0.3 diffuse 0.6 }]
    [2 pigment { rgb <0.3, 0.3, 0.8> } finish { ambient 0.2 diffuse 0.5 }]
  } }
}
)");
  const Comparison c = side_by_side("pat", kWidth, kHeight);
  ASSERT_TRUE(c.ok) << c.error;
  std::printf("patterns against povray: RMSE %.3f/255, %.3f%% of pixels over 4/255\n", c.rmse,
              100 * c.over);
  EXPECT_LE(c.rmse, kPatternsMaxRmse);
}

// The classic model is split like the path model: tiles across ranks change no pixel.
TEST_F(Agreement, ClassicModelUnderMpirunIsTheSameImage) {
  if (!have("povray")) FAIL() << "povray is not installed (scripts/setup installs it)";
  for (const Scene& s : kScenes) {
    if (std::string(s.name) != "csg") continue;
    write("csg.pov", s.text);
  }
  const Timed one = builtin("csg.pov", "one.png", kWidth, kHeight);
  ASSERT_EQ(one.result.code, 0) << one.result.err;
  const Timed many = timed([&] {
    return render(3, {"csg.pov", "--engine", "builtin", "--set", "builtin.model=classic", "--spp",
                      "1", "-o", "many.png", "--width", std::to_string(kWidth), "--height",
                      std::to_string(kHeight), "--no-report", "--bucket-size", "19"});
  });
  ASSERT_EQ(many.result.code, 0) << many.result.err;
  const Image a = read_image(dir / "one.png"), b = read_image(dir / "many.png");
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_TRUE(a.pixels == b.pixels);
}

// Blender's bundled exporter: a generated .blend (cubes, spheres, a camera, a point light,
// coloured and mirror materials) exported to .pov, rendered by both engines.
TEST_F(Agreement, BlenderExportRendersAndAgrees) {
  if (!have("povray") || !have("blender"))
    FAIL() << "povray or blender is not installed (scripts/setup installs it)";
  write("make_scene.py", R"PY(
import bpy, sys
import addon_utils
out = sys.argv[sys.argv.index('--') + 1]
bpy.ops.wm.read_factory_settings(use_empty=True)
addon_utils.enable("render_povray", default_set=True)
sc = bpy.context.scene
def mat(name, color, mirror=0.0):
    m = bpy.data.materials.new(name)
    m.diffuse_color = color + (1,)
    if mirror > 0:
        m.pov_raytrace_mirror.use = True
        m.pov_raytrace_mirror.reflect_factor = mirror
        m.pov.mirror_color = (mirror, mirror, mirror)
    return m
bpy.ops.mesh.primitive_cube_add(size=2, location=(0, 0, -1.05)); fl = bpy.context.object; fl.scale = (5, 5, 0.05)
fl.data.materials.append(mat('Floor', (0.8, 0.8, 0.75)))
bpy.ops.mesh.primitive_cube_add(size=1, location=(-1.5, 0.2, -0.45)); bpy.context.object.rotation_euler = (0, 0, 0.4)
bpy.context.object.data.materials.append(mat('Red', (0.8, 0.1, 0.1)))
bpy.ops.mesh.primitive_uv_sphere_add(radius=0.6, location=(0.3, 0.5, -0.35)); bpy.ops.object.shade_smooth()
bpy.context.object.data.materials.append(mat('Blue', (0.1, 0.2, 0.8)))
bpy.ops.mesh.primitive_uv_sphere_add(radius=0.55, location=(1.6, -0.6, -0.4))
bpy.context.object.data.materials.append(mat('Mirror', (0.9, 0.9, 0.9), 0.8))
bpy.ops.object.light_add(type='POINT', location=(3, -4, 5))
bpy.ops.object.camera_add(location=(0, -7, 2.5), rotation=(1.25, 0, 0)); sc.camera = bpy.context.object
w = bpy.data.worlds.new("World"); sc.world = w
w.pov.horizon_color = (0.2, 0.25, 0.4)
w.pov.ambient_color = (0.08, 0.08, 0.08)
# Radiosity (on by default) is global illumination: the classic model has none, so the
# comparison switches it off in the exporter.
sc.pov.radio_enable = False
bpy.ops.wm.save_as_mainfile(filepath=out)
)PY");
  write("export.py", R"PY(
import bpy, sys
import addon_utils
d = sys.argv[sys.argv.index('--') + 1]
addon_utils.enable("render_povray", default_set=True)
sc = bpy.context.scene
sc.render.engine = 'POVRAY_RENDER'
sc.pov.tempfiles_enable = False
sc.pov.scene_path = d
sc.pov.scene_name = "exported"
sc.pov.deletefiles_enable = False
sc.render.resolution_x = 160
sc.render.resolution_y = 120
sc.render.resolution_percentage = 100
bpy.ops.render.render(write_still=True)
)PY");
  // Absolute paths: Blender resolves relative ones against $PWD, not its working directory.
  auto r = run({"blender", "-b", "--factory-startup", "-noaudio", "--python",
                (dir / "make_scene.py").string(), "--python-exit-code", "3", "--",
                (dir / "scene.blend").string()},
               dir);
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  ASSERT_TRUE(fs::exists(dir / "scene.blend")) << r.out << r.err;
  r = run({"blender", "-b", "-noaudio", (dir / "scene.blend").string(), "--python",
           (dir / "export.py").string(), "--python-exit-code", "3", "--", dir.string() + "/"},
          dir);
  ASSERT_TRUE(fs::exists(dir / "exported.pov")) << r.out << r.err;
  const std::string pov = slurp(dir / "exported.pov");
  EXPECT_NE(pov.find("mesh2"), std::string::npos);
  EXPECT_NE(pov.find("matrix"), std::string::npos);
  EXPECT_NE(pov.find("srgb"), std::string::npos);
  EXPECT_EQ(pov.find("radiosity {\n        adc_bailout"), std::string::npos);
  const Timed p = povray("exported.pov", "exported.povray.png", 160, 120);
  ASSERT_EQ(p.result.code, 0) << p.result.err;
  const Timed b = builtin("exported.pov", "exported.builtin.png", 160, 120);
  ASSERT_EQ(b.result.code, 0) << b.result.err;
  const Comparison c = compare(dir / "exported.povray.png", dir / "exported.builtin.png");
  ASSERT_TRUE(c.ok) << c.error;
  std::printf(
      "\nblender export: RMSE %.3f/255, %.3f%% over 4/255, worst %d at (%d,%d); povray %.2f s, "
      "builtin %.2f s\n",
      c.rmse, 100 * c.over, c.worst, c.worst_x, c.worst_y, p.seconds, b.seconds);
  std::fflush(stdout);
  EXPECT_LE(c.rmse, kMaxRmse);
  EXPECT_LE(c.over, kMaxOverFraction);
}

// A colour-valued function read through its components, pigment_pattern, trace() placing
// pins on a declared object's surface along its normals, and a declared light placed inside
// a transformed union: each is exact, so the images are the same (measured RMSE 0.000/255 at
// 64x48 and at 128x96).
constexpr double kSyntaxMaxRmse = 0.5;

TEST_F(Agreement, ColourFunctionsTraceAndPlacedLightsMatchPovray) {
  if (!have("povray")) FAIL() << "povray is not installed (scripts/setup installs it)";
  write("syntax.pov", R"(global_settings { assumed_gamma 1.0 }
camera { location <0, 3, -7> look_at <0, 0.6, 0> angle 45 right x*image_width/image_height }
#declare Lamp = light_source { <0, 0, 0> rgb <1, 0.9, 0.8> translate <0, 4, -3> }
union { light_source { Lamp } light_source { <0, 1, 0> rgb 0.3 } rotate y*30 translate x*-1 }
#declare F = function { pigment { gradient x color_map { [0 rgb <1, 0, 0.5>] [1 rgb <0, 1, 0.2>] } scale 1.5 } }
plane { y, 0 pigment { function { F(x, y, z).red * 0.6 + F(x, y, z).gray * 0.4 }
  color_map { [0 rgb <0.2, 0.2, 0.3>] [1 rgb <0.9, 0.8, 0.6>] } } }
#declare Ball = sphere { 0, 1 scale <1.4, 1, 1> translate y }
object { Ball pigment { pigment_pattern { checker rgb 1 rgb <0, 0.5, 0> scale 0.5 } color_map { [0 rgb <0.1, 0.3, 0.8>] [1 rgb <1, 0.6, 0.2>] } } }
#declare N = <0, 0, 0>;
#declare I = 0;
#while (I < 8)
  #declare P = trace(Ball, <4 * cos(I * pi / 4), 1.3, 4 * sin(I * pi / 4)>, <-cos(I * pi / 4), 0, -sin(I * pi / 4)>, N);
  cylinder { P, P + N * 0.6, 0.06 pigment { rgb <0.9, 0.9, 0.2> } }
  #declare I = I + 1;
#end
)");
  const Comparison c = side_by_side("syntax", 64, 48);
  ASSERT_TRUE(c.ok) << c.error;
  std::printf("colour functions, trace and placed lights against povray: RMSE %.3f/255\n", c.rmse);
  EXPECT_LE(c.rmse, kSyntaxMaxRmse);
}
