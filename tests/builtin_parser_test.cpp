// The built-in engine's tokenizer and parser: numbers, vectors, colours, directives, the real
// colors.inc, scene syntax, and errors that carry file:line:column and the offending token.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "adapters/builtin/parser.h"
#include "adapters/builtin/tokenizer.h"
#include "adapters/engine.h"

namespace dispatcher::builtin {
namespace {

Scene parse(const std::string& text, Parser& p) { return p.parse_string(text, "scene.pov"); }

// The message of the Error that parsing `text` throws ("" when it parses).
std::string parse_error(const std::string& text) {
  Parser p;
  try {
    p.parse_string(text, "scene.pov");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

Numeric declared(const Parser& p, const std::string& name) {
  const Value* v = p.lookup(name);
  EXPECT_NE(v, nullptr) << name;
  if (!v) return {};
  EXPECT_EQ(v->kind, Value::Kind::Numeric) << name;
  return v->numeric;
}

double declared_float(const Parser& p, const std::string& name) {
  const Numeric n = declared(p, name);
  EXPECT_TRUE(n.is_float()) << name;
  return n.c[0];
}

void expect_components(const Numeric& n, std::initializer_list<double> want, double tol = 1e-12) {
  int i = 0;
  for (double w : want) {
    EXPECT_NEAR(n.c[i], w, tol) << "component " << i;
    ++i;
  }
}

std::filesystem::path temp_dir(const std::string& name) {
  auto d = std::filesystem::temp_directory_path() / ("builtin_parser_test_" + name);
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

void write(const std::filesystem::path& p, const std::string& text) {
  std::ofstream(p) << text;
}

TEST(BuiltinTokenizer, NumbersWordsSymbolsAndLocations) {
  Tokenizer t("f.pov", "sphere 1 2.5 .5 1e3 2.5E-2 <= \"s\\\"q\" #declare\n  x");
  Token a = t.next();
  EXPECT_EQ(a.kind, TokenKind::Word);
  EXPECT_EQ(a.text, "sphere");
  EXPECT_EQ(a.loc.line, 1);
  EXPECT_EQ(a.loc.column, 1);
  for (double want : {1.0, 2.5, 0.5, 1000.0, 0.025}) {
    Token n = t.next();
    ASSERT_EQ(n.kind, TokenKind::Number);
    EXPECT_DOUBLE_EQ(n.number, want);
  }
  EXPECT_EQ(t.next().text, "<=");
  Token s = t.next();
  EXPECT_EQ(s.kind, TokenKind::String);
  EXPECT_EQ(s.text, "s\"q");
  Token d = t.next();
  EXPECT_EQ(d.kind, TokenKind::Directive);
  EXPECT_EQ(d.text, "declare");
  Token x = t.next();
  EXPECT_EQ(x.text, "x");
  EXPECT_EQ(x.loc.line, 2);
  EXPECT_EQ(x.loc.column, 3);
  EXPECT_EQ(x.loc.prefix(), "f.pov:2:3: ");
  EXPECT_EQ(t.next().kind, TokenKind::End);
}

TEST(BuiltinTokenizer, CommentsNest) {
  Tokenizer t("f.pov", "a // line\n/* outer /* inner */ still */ b");
  EXPECT_EQ(t.next().text, "a");
  Token b = t.next();
  EXPECT_EQ(b.text, "b");
  EXPECT_EQ(b.loc.line, 2);
  EXPECT_EQ(t.next().kind, TokenKind::End);
}

TEST(BuiltinTokenizer, Errors) {
  auto error = [](const std::string& text) {
    Tokenizer t("f.pov", text);
    try {
      while (t.next().kind != TokenKind::End) {}
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(error("a\n  /* never /* closed */"), "f.pov:2:3: unterminated comment '/*' (missing '*/')");
  EXPECT_EQ(error("x 1e+"), "f.pov:1:3: bad number '1e+' (exponent without digits)");
  EXPECT_EQ(error("12abc"), "f.pov:1:1: bad number '12abc'");
  EXPECT_EQ(error("\"open"), "f.pov:1:1: unterminated string (missing '\"')");
  EXPECT_EQ(error("a $"), "f.pov:1:3: unexpected character '$'");
}

TEST(BuiltinParser, FloatAndVectorExpressions) {
  Parser p;
  parse(R"(
    #declare A = 1 + 2 * 3;
    #declare B = -(A - 1) / 2;
    #declare V = <1, 2, 3> * 2 - x;
    #declare W = <1, 2, 3> + 1;
    #declare F = sqrt(16) + pow(2, 3) + max(1, 5, 3) + min(4, 2) + mod(7, 3) + abs(-1);
    #declare G = vlength(<3, 4, 0>) + vdot(x, <5, 6, 7>);
    #declare C = vcross(x, y);
    #declare N = vnormalize(<0, 0, 9>);
    #declare R = degrees(radians(90)) + sin(0) + cos(0) + tan(0);
    #declare M = V.y + C.z;
    #declare T = (1 < 2) + (2 <= 2) + (3 = 3) + (3 != 3) + (1 > 2) + (2 >= 3);
    #declare Q = (A > 5 ? 10 : 20);
    #declare P = pi;
  )", p);
  EXPECT_DOUBLE_EQ(declared_float(p, "A"), 7);
  EXPECT_DOUBLE_EQ(declared_float(p, "B"), -3);
  expect_components(declared(p, "V"), {1, 4, 6});
  EXPECT_EQ(declared(p, "V").size, 3);
  expect_components(declared(p, "W"), {2, 3, 4});
  EXPECT_DOUBLE_EQ(declared_float(p, "F"), 4 + 8 + 5 + 2 + 1 + 1);
  EXPECT_DOUBLE_EQ(declared_float(p, "G"), 10);
  expect_components(declared(p, "C"), {0, 0, 1});
  expect_components(declared(p, "N"), {0, 0, 1});
  EXPECT_NEAR(declared_float(p, "R"), 91, 1e-12);
  EXPECT_DOUBLE_EQ(declared_float(p, "M"), 5);
  EXPECT_DOUBLE_EQ(declared_float(p, "T"), 3);
  EXPECT_DOUBLE_EQ(declared_float(p, "Q"), 10);
  EXPECT_DOUBLE_EQ(declared_float(p, "P"), 3.14159265358979323846);
}

TEST(BuiltinParser, Colours) {
  Parser p;
  parse(R"(
    #declare A = rgb <1, 0.5, 0>;
    #declare B = rgb 1;
    #declare C = rgbf <0.1, 0.2, 0.3, 0.4>;
    #declare D = rgbt <0.1, 0.2, 0.3, 0.4>;
    #declare E = rgbft <0.1, 0.2, 0.3, 0.4, 0.5>;
    #declare F = color red 0.3 green 0.2 blue 0.1;
    #declare G = colour B * 0.25;
    #declare H = color rgb <1, 1, 1> filter 0.5;
    #declare I = A * 0.5 + B * 0.5;
    #declare J = color red 0.5 blue 1.0;
  )", p);
  expect_components(declared(p, "A"), {1, 0.5, 0, 0, 0});
  EXPECT_TRUE(declared(p, "A").color);
  expect_components(declared(p, "B"), {1, 1, 1, 0, 0});
  expect_components(declared(p, "C"), {0.1, 0.2, 0.3, 0.4, 0});
  expect_components(declared(p, "D"), {0.1, 0.2, 0.3, 0, 0.4});
  expect_components(declared(p, "E"), {0.1, 0.2, 0.3, 0.4, 0.5});
  expect_components(declared(p, "F"), {0.3, 0.2, 0.1, 0, 0});
  expect_components(declared(p, "G"), {0.25, 0.25, 0.25, 0, 0});
  expect_components(declared(p, "H"), {1, 1, 1, 0.5, 0});
  expect_components(declared(p, "I"), {1, 0.75, 0.5, 0, 0});
  expect_components(declared(p, "J"), {0.5, 0, 1, 0, 0});
}

TEST(BuiltinParser, RealColorsIncLoads) {
  ASSERT_TRUE(std::filesystem::exists("/usr/share/povray-3.7/include/colors.inc"));
  Parser p;
  parse("#include \"colors.inc\"\n", p);
  expect_components(declared(p, "Red"), {1, 0, 0, 0, 0});
  expect_components(declared(p, "Gray50"), {0.5, 0.5, 0.5, 0, 0});
  expect_components(declared(p, "DimGray"), {0.329412, 0.329412, 0.329412, 0, 0});
  expect_components(declared(p, "Clear"), {1, 1, 1, 1, 0});
  expect_components(declared(p, "MediumSlateBlue"), {0.498039, 0, 1, 0, 0});
  // Its macros are defined (and skipped with their nested #switch/#if), not callable.
  const Value* m = p.lookup("CH2RGB");
  ASSERT_NE(m, nullptr);
  EXPECT_EQ(m->kind, Value::Kind::Macro);
  // #version inside it is restored.
  parse("#include \"colors.inc\"\n#declare V = version;\n", p);
  EXPECT_DOUBLE_EQ(declared_float(p, "V"), 3.7);
  // Including it twice is harmless (#ifndef guard).
  parse("#include \"colors.inc\"\n#include \"colors.inc\"\n#declare X = Gray50;", p);
  expect_components(declared(p, "X"), {0.5, 0.5, 0.5});
}

TEST(BuiltinParser, CallingAMacroIsOutsideTheSubset) {
  const std::string e = parse_error("#include \"colors.inc\"\n#declare C = CH2RGB(120);");
  EXPECT_EQ(e.rfind("scene.pov:2:14: 'CH2RGB' is a macro", 0), 0u) << e;
  EXPECT_NE(e.find("--engine povray"), std::string::npos) << e;
}

TEST(BuiltinParser, Conditionals) {
  Parser p;
  parse(R"(
    #declare A = 2;
    #if (A > 1) #declare R1 = 1; #else #declare R1 = 2; #end
    #if (A > 5) #declare R2 = 1; #elseif (A = 2) #declare R2 = 2; #else #declare R2 = 3; #end
    #if (0) #declare R3 = 1; #elseif (0) #declare R3 = 2; #else #declare R3 = 3; #end
    #if (0)
      #if (1) #declare Bad = 1; #end   // nested inside a skipped branch
      #macro M() #if (1) #end #end
      isosurface { }                    // not parsed: skipped
    #end
    #ifdef (A) #declare R4 = 1; #end
    #ifndef (Undefined) #declare R5 = 1; #end
    #ifdef (Undefined) #declare R6 = 1; #end
    #local L = 4;
    #declare S = 0;
    #declare I = 1;
    #while (I <= 10) #declare S = S + I; #declare I = I + 1; #end
    #undef I
  )", p);
  EXPECT_DOUBLE_EQ(declared_float(p, "R1"), 1);
  EXPECT_DOUBLE_EQ(declared_float(p, "R2"), 2);
  EXPECT_DOUBLE_EQ(declared_float(p, "R3"), 3);
  EXPECT_EQ(p.lookup("Bad"), nullptr);
  EXPECT_DOUBLE_EQ(declared_float(p, "R4"), 1);
  EXPECT_DOUBLE_EQ(declared_float(p, "R5"), 1);
  EXPECT_EQ(p.lookup("R6"), nullptr);
  EXPECT_DOUBLE_EQ(declared_float(p, "L"), 4);
  EXPECT_DOUBLE_EQ(declared_float(p, "S"), 55);
  EXPECT_EQ(p.lookup("I"), nullptr);
}

TEST(BuiltinParser, JobIdentifiers) {
  Parser p;
  p.set_clock(0.25);
  p.set_frame_number(7);
  p.set_image_size(640, 480);
  parse("#declare C = clock; #declare F = frame_number; #declare A = image_width/image_height;"
        "#declare T = t; #declare V = version;", p);
  EXPECT_DOUBLE_EQ(declared_float(p, "C"), 0.25);
  EXPECT_DOUBLE_EQ(declared_float(p, "F"), 7);
  EXPECT_DOUBLE_EQ(declared_float(p, "A"), 640.0 / 480.0);
  expect_components(declared(p, "T"), {0, 0, 0, 1});
  EXPECT_DOUBLE_EQ(declared_float(p, "V"), 3.7);
}

TEST(BuiltinParser, SceneSyntaxAndDefaults) {
  Parser p;
  p.set_image_size(400, 200);
  const Scene s = parse(R"(
    #include "colors.inc"
    global_settings { assumed_gamma 1.0 max_trace_level 5 }
    camera { location <0, 1, -3> look_at <0, 1, 0> right x*image_width/image_height angle 60 }
    light_source { <1, 2, 3> color White*0.5 fade_distance 2 fade_power 1 }
    light_source { <0, 0, 0>, rgb <1, 0, 0> translate <0, 5, 0> shadowless }
    background { color Gray20 }
    sphere { <0, 1, 2>, 0.5 }
    plane { <0, 2, 0>, -1 pigment { Red } }
    box { <1, 1, 1>, <-1, -1, -1> scale 2 rotate y*90 translate x }
    triangle { <0, 0, 0>, <1, 0, 0>, <0, 1, 0> no_shadow }
    union {
      sphere { 0, 1 pigment { Blue } }
      sphere { x, 1 }
      pigment { rgbf <1, 1, 1, 0.9> }
      finish { phong 1 phong_size 80 reflection 0.25 ambient 0 diffuse 0.5 }
      interior { ior 1.5 }
    }
  )", p);
  EXPECT_DOUBLE_EQ(*s.globals.assumed_gamma, 1.0);
  EXPECT_EQ(*s.globals.max_trace_level, 5);
  EXPECT_DOUBLE_EQ(s.camera.location.y, 1);
  EXPECT_DOUBLE_EQ(s.camera.right.x, 2.0);
  EXPECT_DOUBLE_EQ(*s.camera.angle, 60);
  ASSERT_EQ(s.lights.size(), 2u);
  EXPECT_DOUBLE_EQ(s.lights[0].color.g, 0.5);
  EXPECT_DOUBLE_EQ(s.lights[0].fade_distance, 2);
  EXPECT_DOUBLE_EQ(s.lights[1].position.y, 5);
  EXPECT_DOUBLE_EQ(s.lights[1].color.r, 1);
  EXPECT_TRUE(s.lights[1].shadowless);
  EXPECT_DOUBLE_EQ(s.background.r, 0.2);
  ASSERT_EQ(s.objects.size(), 5u);
  const ObjectNode& sphere = s.objects[0];
  EXPECT_EQ(sphere.kind, ObjectNode::Kind::Sphere);
  EXPECT_FALSE(sphere.texture.has_value());  // default texture applies
  const ObjectNode& plane = s.objects[1];
  EXPECT_DOUBLE_EQ(plane.a.y, 1);  // the normal is normalised, the distance is not scaled
  EXPECT_DOUBLE_EQ(plane.radius, -1);
  EXPECT_DOUBLE_EQ(plane.texture->pigment.rgb.r, 1);
  EXPECT_DOUBLE_EQ(plane.texture->finish.ambient.r, 0.1);  // POV-Ray defaults
  EXPECT_DOUBLE_EQ(plane.texture->finish.diffuse, 0.6);
  EXPECT_DOUBLE_EQ(plane.texture->finish.phong_size, 40);
  // scale 2, rotate y*90 (x -> -z), translate x: object point <1,0,0> -> <1,0,-2>.
  const Vec3 q = s.objects[2].transform.point({1, 0, 0});
  EXPECT_NEAR(q.x, 1, 1e-12);
  EXPECT_NEAR(q.y, 0, 1e-12);
  EXPECT_NEAR(q.z, -2, 1e-12);
  EXPECT_TRUE(s.objects[3].no_shadow);
  const ObjectNode& u = s.objects[4];
  ASSERT_EQ(u.children.size(), 2u);
  EXPECT_DOUBLE_EQ(u.children[0].texture->pigment.rgb.b, 1);
  EXPECT_FALSE(u.children[1].texture.has_value());
  EXPECT_DOUBLE_EQ(u.texture->pigment.filter, 0.9);
  EXPECT_DOUBLE_EQ(u.texture->finish.phong, 1);
  EXPECT_DOUBLE_EQ(u.texture->finish.reflection.g, 0.25);
  EXPECT_DOUBLE_EQ(u.texture->finish.ambient.r, 0);
  EXPECT_DOUBLE_EQ(u.interior->ior, 1.5);
}

TEST(BuiltinParser, RotationOrderIsXThenYThenZ) {
  Parser p;
  const Scene s = parse("sphere { 0, 1 rotate <90, 90, 0> }", p);
  // x first: y -> z; then y: z -> x.
  const Vec3 v = s.objects[0].transform.vector({0, 1, 0});
  EXPECT_NEAR(v.x, 1, 1e-12);
  EXPECT_NEAR(v.y, 0, 1e-12);
  EXPECT_NEAR(v.z, 0, 1e-12);
}

TEST(BuiltinParser, DeclaredObjectsAndTextures) {
  Parser p;
  const Scene s = parse(R"(
    #declare Shiny = finish { phong 0.7 }
    #declare Tex = texture { pigment { rgb <0, 1, 0> } finish { Shiny diffuse 0.9 } }
    #declare Ball = sphere { 0, 2 texture { Tex } }
    #declare Pig = pigment { color rgb 0.5 }
    #declare Glass = interior { ior 1.33 }
    object { Ball translate y }
    object { Ball pigment { Pig } interior { Glass } }
  )", p);
  ASSERT_EQ(s.objects.size(), 2u);
  EXPECT_DOUBLE_EQ(s.objects[0].radius, 2);
  EXPECT_DOUBLE_EQ(s.objects[0].transform.point({0, 0, 0}).y, 1);
  EXPECT_DOUBLE_EQ(s.objects[0].texture->finish.phong, 0.7);
  EXPECT_DOUBLE_EQ(s.objects[0].texture->finish.diffuse, 0.9);
  EXPECT_DOUBLE_EQ(s.objects[0].texture->pigment.rgb.g, 1);
  EXPECT_DOUBLE_EQ(s.objects[1].texture->pigment.rgb.g, 0.5);  // pigment replaced ...
  EXPECT_DOUBLE_EQ(s.objects[1].texture->finish.phong, 0.7);   // ... finish kept
  EXPECT_DOUBLE_EQ(s.objects[1].interior->ior, 1.33);
}

TEST(BuiltinParser, IncludeSearchOrderAndExtraPaths) {
  const auto dir = temp_dir("include");
  std::filesystem::create_directories(dir / "sub" / "deeper");
  std::filesystem::create_directories(dir / "extra");
  write(dir / "scene.pov", "#include \"sub/a.inc\"\n#include \"mine.inc\"\n");
  write(dir / "sub" / "a.inc", "#include \"b.inc\"\n");  // next to a.inc
  write(dir / "sub" / "b.inc", "#declare FromB = 2;\n#include \"top.inc\"\n");
  write(dir / "top.inc", "#declare FromTop = 3;\n");  // found in the scene's directory
  write(dir / "extra" / "mine.inc", "#declare FromExtra = 4;\n");
  Parser p;
  p.include_paths.push_back(dir / "extra");
  p.parse_file(dir / "scene.pov");
  EXPECT_DOUBLE_EQ(declared_float(p, "FromB"), 2);
  EXPECT_DOUBLE_EQ(declared_float(p, "FromTop"), 3);
  EXPECT_DOUBLE_EQ(declared_float(p, "FromExtra"), 4);
}

TEST(BuiltinParser, ErrorsInIncludedFilesNameThatFile) {
  const auto dir = temp_dir("include_error");
  write(dir / "scene.pov", "#include \"bad.inc\"\n");
  write(dir / "bad.inc", "\n  #declare X = 1 + ;\n");
  Parser p;
  try {
    p.parse_file(dir / "scene.pov");
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string want = (dir / "bad.inc").lexically_normal().string() + ":2:20: ";
    EXPECT_EQ(std::string(e.what()).rfind(want, 0), 0u) << e.what();
  }
}

TEST(BuiltinParser, ErrorsCarryLocationAndToken) {
  struct Case {
    std::string scene, want;
  };
  const Case cases[] = {
      {"sphere { 0, 1 }\n    isosurface { }",
       "scene.pov:2:5: 'isosurface' is outside the built-in engine's subset (try --engine povray)"},
      {"sphere { 0, 1 pigment { checker } }",
       "scene.pov:1:25: 'checker' is outside the built-in engine's subset (try --engine povray)"},
      {"sphere { 0, 1 normal { bumps } }",
       "scene.pov:1:15: 'normal' is outside the built-in engine's subset (try --engine povray)"},
      {"sphere { 0, Radius }", "scene.pov:1:13: unknown identifier 'Radius' in an expression "
                               "(missing #declare or #include?)"},
      {"sphere { 0, 1 pigment { Redd } }",
       "scene.pov:1:25: unknown identifier 'Redd' in 'pigment' (the subset has uniform colours "
       "only) (missing #declare or #include?)"},
      {"sphere <0, 0, 0>, 1 }", "scene.pov:1:8: expected '{' after 'sphere', found '<'"},
      {"\n  sphere { <0, 0, 0>, 1\n", "scene.pov:2:3: unterminated 'sphere' block: missing '}'"},
      {"#if (1)\nsphere { 0, 1 }\n", "scene.pov:1:1: '#if' has no matching '#end' before the end of the file"},
      {"#if (0)\nsphere { 0, 1 }\n", "scene.pov:1:1: '#if' has no matching '#end' before the end of the file"},
      {"#end", "scene.pov:1:1: '#end' without an open '#if' or '#while'"},
      {"#include \"no_such_file.inc\"",
       "scene.pov:1:1: cannot find include file \"no_such_file.inc\" (looked in: ., "
       "/usr/share/povray-3.7/include)"},
      {"#declare A = 1 / 0;", "scene.pov:1:16: division by zero"},
      {"#declare A = <1, 2;", "scene.pov:1:19: expected ',' or '>' in a vector, found ';'"},
      {"#switch (1) #end", "scene.pov:1:1: '#switch' is outside the built-in engine's subset (try --engine povray)"},
      {"#frobnicate", "scene.pov:1:1: unknown directive '#frobnicate'"},
      {"sphere { 0, 1 phong 1 }", "scene.pov:1:15: 'phong' cannot appear in 'sphere'"},
      {"sphere { 0, -1 }", "scene.pov:1:13: a sphere's radius must be positive"},
      {"camera { orthographic }", "scene.pov:1:10: 'orthographic' is outside the built-in engine's subset (try --engine povray)"},
      {"light_source { <0, 0, 0> spotlight }", "scene.pov:1:26: 'spotlight' is outside the built-in engine's subset (try --engine povray)"},
      {"#error \"stop here\"", "scene.pov:1:1: #error: stop here"},
      {"#declare sphere = 1;", "scene.pov:1:10: cannot #declare 'sphere': it is a POV-Ray keyword"},
      {"#declare A = sqrt(-1);", "scene.pov:1:14: 'sqrt' of a negative number"},
  };
  for (const Case& c : cases) {
    EXPECT_EQ(parse_error(c.scene), c.want) << c.scene;
  }
}

TEST(BuiltinParser, EveryOutOfSubsetKeywordIsRefusedNotIgnored) {
  for (const char* s : {"sphere { 0, 1 hollow }", "merge { sphere { 0, 1 } }",
                        "difference { sphere { 0, 1 } sphere { x, 1 } }", "fog { }",
                        "sky_sphere { pigment { rgb 1 } }", "cylinder { 0, y, 1 }",
                        "global_settings { radiosity { } }", "sphere { 0, 1 finish { specular 1 } }",
                        "sphere { 0, 1 interior { media { } } }", "#default { finish { ambient 0 } }",
                        "sphere { 0, 1 finish { reflection { 0.1, 0.9 } } }",
                        "sphere { 0, 1 matrix <1,0,0,0,1,0,0,0,1,0,0,0> }"}) {
    const std::string e = parse_error(s);
    EXPECT_NE(e.find("outside the built-in engine's subset (try --engine povray)"),
              std::string::npos)
        << s << " -> " << e;
    EXPECT_EQ(e.rfind("scene.pov:1:", 0), 0u) << e;
  }
}

TEST(BuiltinParser, UnknownIdentifiersSuggestDeclaredOnes) {
  const std::string e = parse_error("#include \"colors.inc\"\nsphere { 0, 1 pigment { Redd } }");
  EXPECT_EQ(e, "scene.pov:2:25: unknown identifier 'Redd' in 'pigment' (the subset has uniform "
               "colours only) (did you mean 'Red'?)");
}

TEST(BuiltinParser, SuggestionsIncludeBuiltInsAndKeywords) {
  EXPECT_EQ(parse_error("camera { right x*image_width/image_heigt }"),
            "scene.pov:1:30: unknown identifier 'image_heigt' in an expression (did you mean "
            "'image_height'?)");
  EXPECT_EQ(parse_error("sphere { 0, 1 finish { reflecton 0.5 } }"),
            "scene.pov:1:24: unknown identifier 'reflecton' in 'finish' (did you mean "
            "'reflection'?)");
  EXPECT_EQ(parse_error("#ifdef (A)\n#declare B = 1;\n"),
            "scene.pov:1:1: '#ifdef' has no matching '#end' before the end of the file");
  EXPECT_EQ(parse_error("#declare I = 0;\n#while (I < 3)\n#declare I = I + 1;\n"),
            "scene.pov:2:1: '#while' has no matching '#end' before the end of the file");
}

TEST(BuiltinParser, PathologicalNestingIsAnErrorNotACrash) {
  const std::string parens = "#declare A = " + std::string(100000, '(') + "1" +
                             std::string(100000, ')') + ";";
  EXPECT_NE(parse_error(parens).find("nesting deeper than"), std::string::npos);
  std::string unions;
  for (int i = 0; i < 100000; ++i) unions += "union { ";
  EXPECT_NE(parse_error(unions).find("nesting deeper than"), std::string::npos);
  std::string minus = "#declare A = " + std::string(100000, '-') + "1;";
  EXPECT_NE(parse_error(minus).find("nesting deeper than"), std::string::npos);
  // A directive inside the value of a directive, looping forever.
  EXPECT_NE(parse_error("#while (1) #declare A = #end").find("nesting deeper than"),
            std::string::npos);
  // Moderate nesting is fine.
  Parser p;
  parse("#declare A = " + std::string(100, '(') + "2" + std::string(100, ')') + ";", p);
  EXPECT_DOUBLE_EQ(declared_float(p, "A"), 2);
}

TEST(BuiltinParser, DirectivesMayAppearBetweenAnyTokens) {
  Parser p;
  const Scene s = parse(R"(
    #declare Warm = 1;
    sphere { 0,
      #if (Warm) 2 #else 3 #end
      pigment { color #if (Warm) rgb <1, 0, 0> #else rgb <0, 0, 1> #end }
      #declare Inner = 5;
    }
  )", p);
  ASSERT_EQ(s.objects.size(), 1u);
  EXPECT_DOUBLE_EQ(s.objects[0].radius, 2);
  EXPECT_DOUBLE_EQ(s.objects[0].texture->pigment.rgb.r, 1);
  EXPECT_DOUBLE_EQ(declared_float(p, "Inner"), 5);
}

TEST(BuiltinParser, CommasAreOptionalBetweenVectors) {
  Parser p;
  const Scene s = parse("box { <0, 0, 0> <1, 2, 3> } triangle { <0,0,0> <1,0,0> <0,1,0> }", p);
  ASSERT_EQ(s.objects.size(), 2u);
  EXPECT_DOUBLE_EQ(s.objects[0].b.z, 3);
  EXPECT_DOUBLE_EQ(s.objects[1].c.y, 1);
}

TEST(BuiltinParser, MissingSceneFile) {
  Parser p;
  EXPECT_THROW(p.parse_file("/nonexistent/scene.pov"), Error);
}

}  // namespace
}  // namespace dispatcher::builtin
