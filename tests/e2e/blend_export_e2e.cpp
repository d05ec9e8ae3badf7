// The .blend -> .pov export (adapters/blender/blend_to_scene.py) end to end: Blender writes tiny
// scenes (jobs/blender/make_export_scene.py), the export carries them to the built-in engine, and
// the built-in path model's light matches Cycles' (the units), and its image Cycles' image.
#include "blender_fixture.h"

#include <cmath>

using namespace e2e;
using nlohmann::json;

namespace {

const fs::path kMakeScene = kSource / "jobs/blender/make_export_scene.py";
const fs::path kExport = kSource / "adapters/blender/blend_to_scene.py";

struct BlendExport : BlenderTest {
  // OUT.blend of make_export_scene.py's scene `kind`.
  void make(const std::string& name, const std::string& kind, int width, int height, int samples) {
    Result made = run(
        {"blender", "-b", "--factory-startup", "-noaudio", "--python", kMakeScene.string(), "--",
         (dir / (name + ".blend")).string(), "--scene", kind, "--width", std::to_string(width),
         "--height", std::to_string(height), "--samples", std::to_string(samples)},
        dir);
    ASSERT_EQ(made.code, 0) << made.out << made.err;
  }
  // `dispatcher compare NAME.blend --engines blender,builtin` at 64x48, 32 samples, into out/;
  // returns the exported .pov.
  std::string compare(const std::string& name) {
    Result r = run({kBinary.string(), "compare", name + ".blend", "--engines", "blender,builtin",
                    "--spp", "32", "--width", "64", "--height", "48", "-o", "out"},
                   dir);
    EXPECT_EQ(r.code, 0) << r.out << r.err;
    return slurp(dir / "out" / (name + ".pov"));
  }
  // The mean of a centred square of `side` pixels of an image's first channel.
  static double centre(const Image& img, int side) {
    double sum = 0;
    for (int y = (img.height - side) / 2; y < (img.height + side) / 2; ++y)
      for (int x = (img.width - side) / 2; x < (img.width + side) / 2; ++x)
        sum += img.pixels[(size_t(y) * img.width + x) * img.channels];
    return sum / (side * side);
  }
  // A white plane under one light: Cycles' linear radiance at the centre against the path
  // model's on the exported scene.
  void light_agrees(const std::string& kind) {
    SCOPED_TRACE(kind);
    make(kind, kind, 16, 16, 64);
    Result cycles =
        run({"blender", "-b", "-noaudio", "-Y", (dir / (kind + ".blend")).string(), "-o",
             (dir / (kind + "_cycles_#")).string(), "-F", "OPEN_EXR", "-x", "1", "-f", "1"},
            dir);
    ASSERT_EQ(cycles.code, 0) << cycles.out << cycles.err;
    Result exported =
        run({"blender", "-b", "-noaudio", "-Y", (dir / (kind + ".blend")).string(), "--python",
             kExport.string(), "--python-exit-code", "3", "--", dir.string(), kind, "16", "16"},
            dir);
    ASSERT_EQ(exported.code, 0) << exported.out << exported.err;
    Result built = render(
        0, {kind + ".pov", "--engine", "builtin", "--set", "builtin.model=path", "--spp", "256",
            "--width", "16", "--height", "16", "-o", kind + "_builtin.exr", "--no-report"});
    ASSERT_EQ(built.code, 0) << built.err;
    Image c = read_image(dir / (kind + "_cycles_1.exr"));
    Image b = read_image(dir / (kind + "_builtin.exr"));
    ASSERT_TRUE(c.ok() && b.ok());
    const double vc = centre(c, 4), vb = centre(b, 4);
    std::printf("%s light, white plane's centre: Cycles %.4f, built-in %.4f (ratio %.4f)\n",
                kind.c_str(), vc, vb, vb / vc);
    EXPECT_GT(vc, 0.05);
    EXPECT_NEAR(vb / vc, 1.0, 0.03);
  }
};

}  // namespace

TEST_F(BlendExport, PointAndSpotLightUnitsMatchCycles) {
  light_agrees("POINT");
  light_agrees("SPOT");
}

TEST_F(BlendExport, AreaAndSunLightUnitsMatchCycles) {
  light_agrees("AREA");
  light_agrees("SUN");
}

TEST_F(BlendExport, CompareGetsTheColoursAndComesCloseToCycles) {
  make("scene", "objects", 64, 48, 16);
  const std::string pov = compare("scene");
  ASSERT_FALSE(HasFailure());
  // Each object's Principled BSDF: the red sphere red, the metal a conductor of roughness 0.05
  // (GGX alpha 0.0025), the cube blue, the sky its colour.
  EXPECT_NE(pov.find("pigment { rgb <0.8, 0.05, 0.05> } finish { ambient 0 diffuse 1 }"),
            std::string::npos)
      << pov.substr(0, 2000);
  EXPECT_NE(pov.find("finish { ambient 0 diffuse 0 specular 1 roughness 3.12502e-06 reflection "
                     "{ 1 metallic 1 } conserve_energy }"),
            std::string::npos);
  EXPECT_NE(pov.find("pigment { rgb <0.05, 0.1, 0.8> }"), std::string::npos);
  EXPECT_NE(pov.find("background { rgb <0.2, 0.3, 0.5> }"), std::string::npos);
  EXPECT_NE(slurp(dir / "out/scene.notes.txt").find("'Text': a font object, not carried"),
            std::string::npos);

  const json builtin = builtin_row(dir / "out/compare.json");
  ASSERT_FALSE(builtin.is_null());
  ASSERT_TRUE(builtin["ok"]) << builtin.dump();
  // The export's notes reach the row.
  bool noted = false;
  for (auto& n : builtin["notes"])
    noted |= n.get<std::string>().find("'Text'") != std::string::npos;
  EXPECT_TRUE(noted) << builtin.dump();
  // Against Cycles (the common reference): 59.9/255 through render_povray at 64 samples;
  // this export measured 8-10/255 at 32 samples, mostly noise and the area light that Cycles'
  // mirror shows and the built-in engine's lights do not.
  EXPECT_LT(rmse_from_cycles(dir / "out/compare.json", "exported scene"), 16.0);
}

// The lens, a dielectric and an emitter: depth of field from the camera's f-stop and focus
// distance, a glass sphere with its IOR, an emitting panel with its strength.
TEST_F(BlendExport, DepthOfFieldGlassAndEmissionReachTheBuiltInEngine) {
  make("lens", "lens", 64, 48, 32);
  const std::string pov = compare("lens");
  ASSERT_FALSE(HasFailure());
  // 50 mm at f/1: a lens 50 mm across; the focus 8 m along the view, on the glass sphere.
  EXPECT_NE(pov.find("aperture 0.05\n"), std::string::npos) << pov.substr(0, 800);
  EXPECT_NE(pov.find("focal_point <0, 0.477421, -0.408123>"), std::string::npos);
  EXPECT_NE(pov.find("pigment { rgbf <1, 1, 1, 1> } finish { ambient 0 diffuse 0 } } interior { "
                     "ior 1.5 }"),
            std::string::npos);
  EXPECT_NE(pov.find("pigment { rgb <1, 0.9, 0.7> } finish { ambient 0 emission 4 diffuse 0 }"),
            std::string::npos);
  // Measured 13.3/255 against Cycles at 32 samples each (noise, and refraction through a
  // tessellated sphere: 32 segments).
  EXPECT_LT(rmse_from_cycles(dir / "out/compare.json", "lens scene"), 20.0);
}

// Rough metal, rough glass and a glossy plastic (Principled specular 0.5): the path model's GGX
// lobes against Cycles'.
TEST_F(BlendExport, RoughMetalGlassAndPlasticComeCloseToCycles) {
  make("rough", "rough", 64, 48, 32);
  const std::string pov = compare("rough");
  ASSERT_FALSE(HasFailure());
  // Roughness 0.35, 0.25, 0.3: alpha 0.1225, 0.0625, 0.09 as POV-Ray's roughness.
  EXPECT_NE(pov.find("pigment { rgb <0.9, 0.7, 0.3> } finish { ambient 0 diffuse 0 specular 1 "
                     "roughness 0.00761743 reflection { 1 metallic 1 } conserve_energy }"),
            std::string::npos)
      << pov.substr(0, 2000);
  EXPECT_NE(pov.find("pigment { rgbf <1, 1, 1, 1> } finish { ambient 0 diffuse 0 specular 1 "
                     "roughness 0.00196078 reflection { 0, 1 fresnel } conserve_energy } } "
                     "interior { ior 1.45 }"),
            std::string::npos);
  // Specular 0.5: f0 0.04, the ior 1.5.
  EXPECT_NE(pov.find("pigment { rgb <0.7, 0.08, 0.05> } finish { ambient 0 diffuse 1 specular 1 "
                     "roughness 0.00408307 reflection { 0, 1 fresnel } conserve_energy } } "
                     "interior { ior 1.5 }"),
            std::string::npos);
  // Nothing of the materials is dropped (the one note is the area light's emitter).
  EXPECT_EQ(slurp(dir / "out/rough.notes.txt").find("material"), std::string::npos)
      << slurp(dir / "out/rough.notes.txt");
  // Measured 11.1/255 against Cycles at 32 samples each (18.1/255 when the metal
  // was a mirror, the glass smooth and the plastic's specular layer dropped).
  EXPECT_LT(rmse_from_cycles(dir / "out/compare.json", "rough scene"), 14.0);
}

// An Image Texture on the base colour, on the meshes' UV maps: the export writes their uv
// coordinates and a uv-mapped image_map of the (packed) image, which it writes beside the .pov.
TEST_F(BlendExport, ImageTexturesAreUvMappedImageMaps) {
  make("textured", "textured", 64, 48, 32);
  const std::string pov = compare("textured");
  ASSERT_FALSE(HasFailure());
  EXPECT_NE(pov.find("uv_vectors { 4,"), std::string::npos) << pov.substr(0, 2000);
  EXPECT_NE(pov.find("uv_indices { 2,"), std::string::npos);
  EXPECT_NE(pov.find("pigment { uv_mapping image_map { png \"checker.png\" interpolate 2 } }"),
            std::string::npos);
  const Image image = read_image(dir / "out/checker.png");
  ASSERT_TRUE(image.ok());
  EXPECT_EQ(image.width, 64);
  EXPECT_EQ(slurp(dir / "out/textured.notes.txt").find("image texture"), std::string::npos);
  // Measured 7.52/255 against Cycles at 32 samples each (noise, and the sphere seen by its
  // 32x16 tessellation).
  EXPECT_LT(rmse_from_cycles(dir / "out/compare.json", "textured scene"), 12.0);
}
