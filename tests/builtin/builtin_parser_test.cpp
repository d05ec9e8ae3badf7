// The built-in engine's tokenizer and parser: numbers, vectors, colours, directives, the real
// colors.inc, scene syntax, and errors that carry file:line:column and the offending token.
#include "adapters/builtin/sdl/parser.h"
#include "adapters/builtin/sdl/tokenizer.h"
#include "adapters/engine.h"
#include "parse_helpers.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>

namespace dispatcher::builtin {
namespace {

Scene parse(const std::string& text, Parser& p) { return p.parse_string(text, "scene.pov"); }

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

void write(const std::filesystem::path& p, const std::string& text) { std::ofstream(p) << text; }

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
      while (t.next().kind != TokenKind::End) {
      }
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(error("a\n  /* never /* closed */"),
            "f.pov:2:3: unterminated comment '/*' (missing '*/')");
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
  )",
        p);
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
  )",
        p);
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

TEST(BuiltinParser, MacrosTakeParametersAndMayRecurse) {
  Parser p;
  // colors.inc's own macros (#local, #switch / #range / #break inside) are callable.
  parse("#include \"colors.inc\"\n#declare C = CH2RGB(120);\n#declare D = CH2RGB(300);\n", p);
  expect_components(declared(p, "C"), {0, 1, 0});
  expect_components(declared(p, "D"), {1, 0, 1});
  parse(R"(
    #macro Twice(X) (2 * X) #end
    #macro Fact(N) #if (N <= 1) 1 #else N * Fact(N - 1) #end #end
    #macro Ball(P, R) sphere { P, R } #end
    #declare A = Twice(3) + 1;
    #declare F = Fact(5);
    #declare S = Ball(<1, 2, 3>, Twice(0.25));
    #macro Pair() sphere { 0, 1 } sphere { x, 1 } #end
    Pair()
    #declare Outer = 7;
    #macro Shadow(Outer) #declare Seen = Outer; #end
    Shadow(2)
  )",
        p);
  EXPECT_DOUBLE_EQ(declared_float(p, "A"), 7);
  EXPECT_DOUBLE_EQ(declared_float(p, "F"), 120);
  const Value* s = p.lookup("S");
  ASSERT_NE(s, nullptr);
  ASSERT_EQ(s->kind, Value::Kind::Object);
  EXPECT_DOUBLE_EQ(s->object->radius, 0.5);
  EXPECT_DOUBLE_EQ(s->object->a.z, 3);
  EXPECT_DOUBLE_EQ(declared_float(p, "Seen"), 2);   // the parameter, not the global
  EXPECT_DOUBLE_EQ(declared_float(p, "Outer"), 7);  // untouched
  // A bare identifier argument is passed by reference (POV-Ray's macro2.pov relies on it);
  // an expression is a value.
  parse(R"(
    #macro Bump(V) #declare V = V + 1; #end
    #macro Twice(W) Bump(W) Bump(W) #end
    #declare N = 1;
    Bump(N)
    Twice(N)
    Bump(N + 0)
    #declare Thing = sphere { 0, 1 }
    #macro Move(Stuff) #declare Stuff = object { Stuff translate x } #end
    Move(Thing)
    #declare Copy = Thing;
    // #local of such a parameter changes the caller's identifier too (macro4.pov), and a
    // #local of any other name stays the macro's own.
    #macro Inc(V) #local V = V + 1; #local Mine = 9; #end
    #declare Value = 5;
    #declare Mine = 1;
    Inc(Value + 0)
    Inc(+Value)
    Inc(Value)
  )",
        p);
  EXPECT_DOUBLE_EQ(declared_float(p, "N"), 4);
  EXPECT_DOUBLE_EQ(declared_float(p, "Value"), 6);
  EXPECT_DOUBLE_EQ(declared_float(p, "Mine"), 1);
  EXPECT_DOUBLE_EQ(p.lookup("Thing")->object->transform.point({0, 0, 0}).x, 1);
  EXPECT_EQ(parse_error("#macro M(A, B) A #end\n#declare X = M(1);"),
            "scene.pov:2:17: macro 'M' takes 2 arguments, got 1");
  EXPECT_EQ(parse_error("#macro M(A) A #end\n#declare X = M(1, 2);"),
            "scene.pov:2:17: macro 'M' takes 1 argument, got more");
  EXPECT_EQ(parse_error("#macro M() 1 #end\n#declare X = M(2);"),
            "scene.pov:2:16: macro 'M' takes no arguments, found '2'");
}

TEST(BuiltinParser, LoopsAndSwitch) {
  Parser p;
  parse(R"(
    #declare S = 0;
    #for (I, 1, 10) #declare S = S + I; #end
    #declare T = 0;
    #for (J, 10, 1, -3) #declare T = T + J; #end     // 10 7 4 1
    #declare U = 0;
    #for (K, 5, 1) #declare U = 1; #end              // never runs
    #macro Kind(V)
      #switch (V)
        #case (1) 10 #break
        #range (2, 4) 20 #break
        #case (5)                                     // falls through into #else
        #else 30
      #end
    #end
    #declare K1 = Kind(1);
    #declare K3 = Kind(3);
    #declare K5 = Kind(5);
    #declare K9 = Kind(9);
    #declare B = 0;
    #while (1) #declare B = B + 1; #if (B = 3) #break #end #end
  )",
        p);
  EXPECT_DOUBLE_EQ(declared_float(p, "S"), 55);
  EXPECT_DOUBLE_EQ(declared_float(p, "T"), 22);
  EXPECT_DOUBLE_EQ(declared_float(p, "U"), 0);
  EXPECT_DOUBLE_EQ(declared_float(p, "K1"), 10);
  EXPECT_DOUBLE_EQ(declared_float(p, "K3"), 20);
  EXPECT_DOUBLE_EQ(declared_float(p, "K5"), 30);
  EXPECT_DOUBLE_EQ(declared_float(p, "K9"), 30);
  EXPECT_DOUBLE_EQ(declared_float(p, "B"), 3);
}

// Malformed or hostile input ends with an error in bounded time and memory (limits.h). The
// defaults are checked where that is quick; the rest with small limits, same mechanism.
TEST(BuiltinParser, RunawayInputHitsDocumentedLimits) {
  const ParserLimits defaults;
  EXPECT_EQ(defaults.include_depth, 64u);
  EXPECT_EQ(defaults.macro_depth, 200u);
  EXPECT_EQ(defaults.loop_iterations, 1'000'000);
  EXPECT_EQ(defaults.tokens, 50'000'000);
  EXPECT_EQ(defaults.objects, 200'000);
  EXPECT_EQ(defaults.mesh_triangles, 4'000'000);
  EXPECT_NE(
      parse_error("#macro R(N) R(N + 1) #end\nR(0)").find("macro calls nested more than 200 deep"),
      std::string::npos);
  const auto dir = temp_dir("self_include");
  write(dir / "self.pov", "#include \"self.pov\"\n");
  {
    Parser p;
    try {
      p.parse_file(dir / "self.pov");
      FAIL() << "no error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("nested more than 64 files deep"), std::string::npos)
          << e.what();
    }
  }
  auto limited = [](const std::string& text, auto&& set) {
    Parser p;
    set(p.limits);
    try {
      p.parse_string(text, "scene.pov");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(
      limited("#while (1)\n#end", [](ParserLimits& l) { l.loop_iterations = 1000; }),
      "scene.pov:1:1: '#while' loop ran 1000 times (the limit; is its condition ever false?)");
  EXPECT_EQ(limited("#for (I, 0, 1e12) #end", [](ParserLimits& l) { l.loop_iterations = 1000; }),
            "scene.pov:1:1: '#for' loop ran 1000 times (the limit; is its condition ever false?)");
  EXPECT_EQ(
      limited("#declare I = 0; #while (1) sphere { 0, 1 } #declare I = I + 1; #end",
              [](ParserLimits& l) { l.objects = 100; }),
      "scene.pov:1:28: the scene has more than 100 objects (the limit; a runaway loop or macro?)");
  EXPECT_NE(limited("#macro M(N) #if (N > 0) M(N - 1) M(N - 1) #end #end\nM(30)",
                    [](ParserLimits& l) { l.tokens = 100000; })
                .find("reads more than 100000 tokens (a runaway loop or macro?)"),
            std::string::npos);
  EXPECT_NE(
      limited("#declare I = 0; #while (1) mesh { triangle { 0, x, y } } #declare I = I + 1; #end",
              [](ParserLimits& l) { l.mesh_triangles = 50; })
          .find("the scene has more than 50 mesh triangles"),
      std::string::npos);
  EXPECT_NE(parse_error("#macro M(A) M(concat(A, A)) #end\nM(\"x\")").find("a string longer than"),
            std::string::npos);
  EXPECT_EQ(parse_error("sphere { 0, 1"),
            "scene.pov:1:1: unterminated 'sphere' block: missing '}'");
  EXPECT_EQ(parse_error("union { sphere { 0, 1 } } }"),
            "scene.pov:1:27: unexpected '}' at the top level of the scene");
  EXPECT_EQ(parse_error("sphere { <0, 1, 0>, 1 pigment { rgb <1, 0, 0 } }"),
            "scene.pov:1:46: expected ',' or '>' in a vector, found '}'");
  // Truncated anywhere: always an error with a location, never a crash.
  const std::string full = R"(#version 3.7;
#include "colors.inc"
#macro Ring(N) #local I = 0; #while (I < N) sphere { <I, 0, 0>, 0.4 pigment { Red } } #local I = I + 1; #end #end
camera { location <0, 2, -5> look_at 0 }
light_source { <2, 4, -3> color White area_light x, z, 2, 2 }
difference { box { -1, 1 } sphere { 0, 1.2 } texture { pigment { checker Red, Blue } finish { phong 1 } } }
mesh2 { vertex_vectors { 3, <0,0,0>, <1,0,0>, <0,1,0> } face_indices { 1, <0,1,2> } }
Ring(3)
)";
  for (std::size_t n = 0; n < full.size(); n += 3) {
    const std::string e = parse_error(full.substr(0, n));
    if (!e.empty()) {
      EXPECT_EQ(e.rfind("scene.pov:", 0), 0u) << n << ": " << e;
    }
  }
}

// A declaration that copies earlier ones doubles with each copy: its size and its depth are
// bounded (limits.value_nodes, limits.nesting), and every copy of a declared object counts
// towards the scene's objects.
TEST(BuiltinParser, CopiesOfDeclarationsAreBounded) {
  auto error = [](const std::string& text, long long value_nodes = 1'000'000,
                  long long objects = 200'000) {
    Parser p;
    p.limits.value_nodes = value_nodes;
    p.limits.objects = objects;
    try {
      p.parse_string(text, "scene.pov");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(error("#declare P = pigment { rgb 1 }\n"
                  "#while (1) #declare P = pigment { checker P P } #end",
                  1000),
            "scene.pov:2:21: 'P' holds more than 1000 shapes and patterns (the limit; does it "
            "copy itself?)");
  EXPECT_EQ(error("#declare P = pigment { rgb 1 }\n"
                  "#while (1) #declare P = pigment { checker P rgb 0 } #end"),
            "scene.pov:2:21: 'P' is nested deeper than 256 levels (does it copy itself?)");
  EXPECT_EQ(error("#declare U = union { sphere { 0, 1 } sphere { 0, 1 } }\n"
                  "#while (1) #declare U = union { object { U } object { U } } #end",
                  1'000'000, 1000),
            "scene.pov:2:55: the scene has more than 1000 objects (the limit; a runaway loop or "
            "macro?)");
  EXPECT_NE(error("#macro M(P) M(pigment { checker P P }) #end\nM(pigment { rgb 1 })", 1000)
                .find("holds more than 1000 shapes and patterns"),
            std::string::npos);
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
      julia_fractal { }                 // not parsed: skipped
    #end
    #ifdef (A) #declare R4 = 1; #end
    #ifndef (Undefined) #declare R5 = 1; #end
    #ifdef (Undefined) #declare R6 = 1; #end
    #local L = 4;
    #declare S = 0;
    #declare I = 1;
    #while (I <= 10) #declare S = S + I; #declare I = I + 1; #end
    #undef I
  )",
        p);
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
  parse(
      "#declare C = clock; #declare F = frame_number; #declare A = image_width/image_height;"
      "#declare T = t; #declare V = version;",
      p);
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
  )",
                        p);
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
  EXPECT_DOUBLE_EQ(s.background.rgb.r, 0.2);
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
  )",
                        p);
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

// The seam the fuzz harness uses: #include reads an in-memory file set, and the disk not at all.
TEST(BuiltinParser, IncludesFromAnInMemoryFileSet) {
  const std::map<std::filesystem::path, std::string> files{
      {"parts/a.inc", "#declare A = 2;\n#include \"b.inc\"\n"},  // b.inc: next to a.inc
      {"parts/b.inc", "#declare B = A * 3;\n"},
      {"/lib/c.inc", "#declare C = B + 1;\n"}};
  Parser p;
  p.include_paths = {"/lib"};
  p.files = &files;
  parse("#include \"parts/a.inc\"\n#include \"c.inc\"\n", p);
  EXPECT_DOUBLE_EQ(declared_float(p, "B"), 6);
  EXPECT_DOUBLE_EQ(declared_float(p, "C"), 7);
  Parser q;
  q.files = &files;  // colors.inc is on disk, not in the set
  try {
    parse("#include \"colors.inc\"", q);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(
        std::string(e.what()).rfind("scene.pov:1:1: cannot find include file \"colors.inc\"", 0),
        0u)
        << e.what();
  }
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
      {"sphere { 0, 1 }\n    parametric { }",
       "scene.pov:2:5: 'parametric' is outside the built-in engine's subset (try --engine "
       "povray)"},
      {"sphere { 0, 1 pigment { facets } }",
       "scene.pov:1:25: 'facets' is outside the built-in engine's subset (try --engine povray)"},
      {"sphere { 0, 1 normal { bumps image_map { } } }",
       "scene.pov:1:30: 'normal { image_map }' is outside the built-in engine's subset (try "
       "--engine povray)"},
      {"sphere { 0, Radius }",
       "scene.pov:1:13: unknown identifier 'Radius' in an expression "
       "(missing #declare or #include?)"},
      {"sphere { 0, 1 pigment { Redd } }",
       "scene.pov:1:25: unknown identifier 'Redd' in 'pigment' (missing #declare or #include?)"},
      {"sphere <0, 0, 0>, 1 }", "scene.pov:1:8: expected '{' after 'sphere', found '<'"},
      {"\n  sphere { <0, 0, 0>, 1\n", "scene.pov:2:3: unterminated 'sphere' block: missing '}'"},
      {"#if (1)\nsphere { 0, 1 }\n",
       "scene.pov:1:1: '#if' has no matching '#end' before the end of the file"},
      {"#if (0)\nsphere { 0, 1 }\n",
       "scene.pov:1:1: '#if' has no matching '#end' before the end of the file"},
      {"#end", "scene.pov:1:1: '#end' without an open '#if', '#while', '#for' or '#switch'"},
      {"#include \"no_such_file.inc\"",
       "scene.pov:1:1: cannot find include file \"no_such_file.inc\" (looked in: ., "
       "/usr/share/povray-3.7/include)"},
      {"#declare A = 1 / 0;", "scene.pov:1:16: division by zero"},
      {"#declare A = <1, 2;", "scene.pov:1:19: expected ',' or '>' in a vector, found ';'"},
      {"#fopen F \"f.txt\" read",
       "scene.pov:1:18: '#fopen ... read' is outside the built-in engine's subset (try --engine "
       "povray)"},
      {"#frobnicate", "scene.pov:1:1: unknown directive '#frobnicate'"},
      {"sphere { 0, 1 phong 1 }", "scene.pov:1:15: 'phong' cannot appear in 'sphere'"},
      {"sphere { 0, -1 }", "scene.pov:1:13: a sphere's radius must be positive"},
      {"camera { mesh_camera { } }",
       "scene.pov:1:10: 'mesh_camera' is outside the built-in engine's subset (try --engine "
       "povray)"},
      {"camera { cylinder 5 }", "scene.pov:1:19: the cylinder camera's type must be 1, 2, 3 or 4"},
      {"light_source { <0, 0, 0> rgb 1 cylinder }",
       "scene.pov:1:32: a 'cylinder' light is outside the built-in engine's subset (try --engine "
       "povray)"},
      {"light_source { <0, 0, 0> rgb 1 radius 5 }",
       "scene.pov:1:32: 'radius' needs 'spotlight' (or 'parallel') before it"},
      {"#error \"stop here\"", "scene.pov:1:1: #error: stop here"},
      {"#declare sphere = 1;", "scene.pov:1:10: cannot #declare 'sphere': it is a POV-Ray keyword"},
      {"#declare A = sqrt(-1);", "scene.pov:1:14: 'sqrt' of a negative number"},
      {"#switch (2) #case (1) #end #case (2) #end", "scene.pov:1:28: '#case' outside a '#switch'"},
      {"cylinder { 0, 0, 1 }", "scene.pov:1:12: a cylinder's two end points must differ"},
      {"prism { 0, 1, 2, <0, 0>, <1, 0> }",
       "scene.pov:1:15: a prism with a linear_spline needs at least 3 points, not 2"},
      {"prism { 0, 1, 2.5, <0, 0>, <1, 0> }",
       "scene.pov:1:15: a prism's number of points must be a whole number"},
      {"prism { quadratic_spline 0, 1, 5, <0, 0>, <1, 0>, <1, 1>, <0, 1>, <0.5, 0.5> }",
       "scene.pov:1:35: a prism with a quadratic_spline is not closed: the part starting here "
       "must end on its second point <1, 0> again"},
      {"prism { cubic_spline 0, 1, 6, <0, 0>, <1, 0>, <1, 1>, <0, 1>, <0.5, 0>, <2, 2> }",
       "scene.pov:1:31: a prism with a cubic_spline is not closed: the part starting here must "
       "end on its second point <1, 0> again, then one control point"},
      {"prism { bezier_spline 0, 1, 8, <0, 0>, <1, 0>, <1, 1>, <0, 1>, <5, 5>, <1, 0>, <1, 1>, "
       "<0, 0> }",
       "scene.pov:1:64: a prism with a bezier_spline is not closed: no segment ends at <5, 5>, "
       "where the one starting here begins"},
      {"prism { bezier_spline 0, 1, 6, <0, 0>, <1, 0>, <1, 1>, <0, 1>, <5, 5>, <1, 0> }",
       "scene.pov:1:29: a prism with a bezier_spline needs 4 points per segment, not 6 in all"},
      {"lathe { 3, <0, 0>, <1, 1> }",
       "scene.pov:1:27: the lathe's count says 3 points, but after 2 comes '}'"},
      {"lathe { cubic_spline 3, <0, 0>, <1, 1>, <1, 2> }",
       "scene.pov:1:22: a lathe with a cubic_spline needs at least 4 points, not 3"},
      {"lathe { 2, <-1, 0>, <1, 1> }",
       "scene.pov:1:12: a lathe's point must not have a negative radius (x)"},
      {"sor { 4, <1, 0>, <1, 1>, <1, 0.5>, <1, 2> }",
       "scene.pov:1:26: a sor's points must rise in y from the second to the one but last: "
       "<1, 0.5> is not above <1, 1>"},
      {"sor { 3, <1, 0>, <1, 1>, <1, 2> }", "scene.pov:1:7: a sor needs at least 4 points, not 3"},
      {"sor { 4, <1, 0>, <1, 1>, <1, 2>, <1, 0> open phong 1 }",
       "scene.pov:1:46: 'phong' cannot appear in 'sor'"},
      {"superellipsoid { <0, 1> }",
       "scene.pov:1:18: a superellipsoid's two exponents must be positive"},
      {"sphere { 0, 1 matrix <1,0,0, 0,1,0, 0,0,0, 0,0,0> }",
       "scene.pov:1:15: this 'matrix' cannot be inverted (it flattens space)"},
      {"mesh2 { vertex_vectors { 2, <0,0,0>, <1,0,0> } face_indices { 1, <0,1,2> } }",
       "scene.pov:1:1: face 0 uses vertex 2 of 2"},
      {"global_settings { radiosity { count 100 ",
       "scene.pov:1:19: unterminated 'radiosity' block: missing '}'"},
  };
  for (const Case& c : cases) {
    EXPECT_EQ(parse_error(c.scene), c.want) << c.scene;
  }
}

// clipped_by's objects live in the object's own frame: transforms before the clip leave it
// where it was given, transforms after move both.
TEST(BuiltinParser, ClipsAreKeptInTheObjectsFrame) {
  Parser p;
  Scene s = parse(
      "sphere { 0, 1 translate x clipped_by { plane { y, 0 } sphere { 0, 2 } } translate y*3 }\n"
      "box { -1, 1 bounded_by { sphere { 0, 1.8 } } clipped_by { bounded_by } }\n"
      "sphere { 0, 1 bounded_by { clipped_by } }",
      p);
  ASSERT_EQ(s.objects.size(), 3u);
  const ObjectNode& a = s.objects[0];
  ASSERT_EQ(a.clipped_by.size(), 2u);
  // The plane was given at the origin, before the sphere's move up: in the sphere's frame
  // (one to the right, three up) it sits at x = -1; the world puts it back at x = 0, y = 3.
  const Transform clip_world = a.transform * a.clipped_by[0].transform;
  EXPECT_DOUBLE_EQ(a.clipped_by[0].transform.point({0, 0, 0}).x, -1);
  EXPECT_DOUBLE_EQ(clip_world.point({0, 0, 0}).x, 0);
  EXPECT_DOUBLE_EQ(clip_world.point({0, 0, 0}).y, 3);
  ASSERT_EQ(s.objects[1].clipped_by.size(), 1u);
  EXPECT_EQ(s.objects[1].clipped_by[0].kind, ObjectNode::Kind::Sphere);
  EXPECT_TRUE(s.objects[2].clipped_by.empty());
  EXPECT_EQ(parse_error("sphere { 0, 1 clipped_by { bounded_by } }"),
            "scene.pov:1:28: 'clipped_by { bounded_by }' before the object has a 'bounded_by'");
  EXPECT_EQ(parse_error("sphere { 0, 1 clipped_by { } }"),
            "scene.pov:1:15: 'clipped_by' needs at least one object inside");
}

// POV-Ray 3.7's arrays: fixed sizes, any values, initializers, element writes and reads in
// every context, copies that do not share writes, and a macro that fills its caller's array.
TEST(BuiltinParser, ArraysHoldAnyValueAndAreReadWhereverAnIdentifierIs) {
  Parser p;
  Scene s = parse(R"(
#declare N = array[2][3] { {1, 2, 3}, {4, 5, 6} };
#declare Sum = 0;
#for (I, 0, dimension_size(N, 1) - 1)
  #for (J, 0, dimension_size(N, 2) - 1)
    #declare Sum = Sum + N[I][J];
  #end
#end
#declare Dims = dimensions(N);
#declare P = array[2] { pigment { rgb <1, 0, 0> }, pigment { rgb <0, 0, 1> } }
#declare Shapes = array[3]
#declare Shapes[0] = sphere { 0, 1 }
#declare Shapes[1] = box { -1, 1 }
#local Shapes[2] = object { Shapes[0] scale 2 }
#declare Copy = Shapes;
#declare Copy[0] = box { 0, 1 };
#macro Fill(A, V) #declare A[1] = V; #end
#declare M = array[2] { 7, 8 }
Fill(M, 9)
#declare Nine = M[1];
#declare V = array[1] { <1, 2, 3> }
#declare Y = V[0].y;
#declare C = array[2] { rgb <0.5, 0.25, 1>, rgb 1, }
#declare Blueish = color C[0];
object { Shapes[1] pigment { P[1] } }
object { Shapes[0] pigment { P[ 0 ] } translate <N[1][2], 0, 0> }
object { Shapes[2] }
object { Copy[0] }
)",
                  p);
  EXPECT_DOUBLE_EQ(declared_float(p, "Sum"), 21);
  EXPECT_DOUBLE_EQ(declared_float(p, "Dims"), 2);
  EXPECT_DOUBLE_EQ(declared_float(p, "Nine"), 9);
  EXPECT_DOUBLE_EQ(declared_float(p, "Y"), 2);
  EXPECT_DOUBLE_EQ(declared(p, "Blueish").c[1], 0.25);
  ASSERT_EQ(s.objects.size(), 4u);
  EXPECT_EQ(s.objects[0].kind, ObjectNode::Kind::Box);
  EXPECT_DOUBLE_EQ(s.objects[0].texture->pigment.rgb.b, 1);
  EXPECT_EQ(s.objects[1].kind, ObjectNode::Kind::Sphere);
  EXPECT_DOUBLE_EQ(s.objects[1].texture->pigment.rgb.r, 1);
  EXPECT_DOUBLE_EQ(s.objects[1].transform.point({0, 0, 0}).x, 6);
  EXPECT_EQ(s.objects[2].kind, ObjectNode::Kind::Sphere);  // the copy's write left it
  EXPECT_DOUBLE_EQ(s.objects[2].transform.point({1, 0, 0}).x, 2);
  EXPECT_EQ(s.objects[3].kind, ObjectNode::Kind::Box);
}

TEST(BuiltinParser, StringFunctions) {
  Parser p;
  parse(R"(
#declare S = "Hello, world";
#declare L = strlen(S);
#declare Sub = substr(S, 8, 5);
#declare Up = strupr(Sub);
#declare Lo = strlwr("ABC");
#declare A = asc(Up);
#declare V = val("2.5e1 apples");
#declare Less = strcmp("abc", "abd");
#declare Same = strcmp(Lo, "abc");
)",
        p);
  EXPECT_DOUBLE_EQ(declared_float(p, "L"), 12);
  EXPECT_EQ(p.lookup("Sub")->string, "world");
  EXPECT_EQ(p.lookup("Up")->string, "WORLD");
  EXPECT_EQ(p.lookup("Lo")->string, "abc");
  EXPECT_DOUBLE_EQ(declared_float(p, "A"), 'W');
  EXPECT_DOUBLE_EQ(declared_float(p, "V"), 25);
  EXPECT_LT(declared_float(p, "Less"), 0);
  EXPECT_DOUBLE_EQ(declared_float(p, "Same"), 0);
  EXPECT_EQ(parse_error("#declare S = substr(\"abc\", 2, 5);"),
            "scene.pov:1:28: substr(2, 5): outside the string's 3 characters");
}

TEST(BuiltinParser, MaterialsGiveATextureAndAnInterior) {
  Parser p;
  Scene s = parse(R"(
#declare M = material { texture { pigment { rgbf <1, 1, 1, 0.9> } } interior { ior 1.5 } }
#declare N = material { M translate x }
sphere { 0, 1 material { M } }
sphere { 0, 1 material { N interior { ior 1.2 } } }
box { 0, 1 material { texture { pigment { rgb 1 } } } }
)",
                  p);
  ASSERT_EQ(s.objects.size(), 3u);
  ASSERT_TRUE(s.objects[0].texture && s.objects[0].interior);
  EXPECT_DOUBLE_EQ(s.objects[0].interior->ior, 1.5);
  EXPECT_DOUBLE_EQ(s.objects[0].texture->pigment.filter, 0.9);
  EXPECT_DOUBLE_EQ(s.objects[1].interior->ior, 1.2);
  EXPECT_DOUBLE_EQ(s.objects[1].texture->pigment.transform.point({0, 0, 0}).x, 1);
  EXPECT_FALSE(s.objects[2].interior);
  EXPECT_EQ(parse_error("sphere { 0, 1 material { pigment { rgb 1 } } }"),
            "scene.pov:1:26: 'pigment' cannot appear in 'material'");
}

TEST(BuiltinParser, NoiseGeneratorIsReadAndChecked) {
  EXPECT_EQ(parse_error("global_settings { noise_generator 2 }\n"
                        "sphere { 0, 1 pigment { bozo noise_generator 3 } }"),
            "");
  EXPECT_EQ(parse_error("global_settings { noise_generator 4 }"),
            "scene.pov:1:35: 'noise_generator' must be 1, 2 or 3");
}

TEST(BuiltinParser, ArrayMistakesSayWhatAndWhere) {
  EXPECT_EQ(parse_error("#declare A = array[2];\n#declare B = A[1];"),
            "scene.pov:2:14: 'A[1]' is used before it was given a value");
  EXPECT_EQ(parse_error("#declare A = array[2] {1, 2};\n#declare B = A[2];"),
            "scene.pov:2:16: index 2 of 'A' is out of range (0 to 1)");
  EXPECT_EQ(parse_error("#declare A = array[3] {1, 2};"),
            "scene.pov:1:28: this array initializer has 2 of the 3 elements its size says");
  EXPECT_EQ(parse_error("#declare A = 1;\n#declare A[0] = 2;"),
            "scene.pov:2:10: 'A' is not an array: '#declare A[...] = ...' needs one declared with "
            "'array[N]'");
  EXPECT_EQ(parse_error("#declare A = array[0];"),
            "scene.pov:1:20: an array size of 0 (sizes are at least 1, and all arrays together "
            "hold at most 10000000 elements)");
  EXPECT_EQ(parse_error("#declare A = array[2][2];\n#declare B = A[1];"),
            "scene.pov:2:18: 'A' has 2 dimensions: expected '[' for the next index, found ';'");
}

TEST(BuiltinParser, EveryOutOfSubsetKeywordIsRefusedNotIgnored) {
  for (const char* s :
       {"sphere { 0, 1 normal { bumps image_map { } } }",
        "rainbow { }",
        "parametric { }",
        "sphere { 0, 1 interior { media { collect off } } }",
        "media { density { density_file df3 \"x.df3\" } }",
        "sphere { 0, 1 pigment { cells } }",
        "sphere { 0, 1 pigment { gradient y warp { repeat x } } }",
        "camera { mesh_camera { } }",
        "light_source { 0, 1 cylinder }",
        "sphere { 0, 1 texture { tiles { } } }",
        "sphere_sweep { }",
        "blob { sphere { 0, 1, 1 texture { } } }",
        "height_field { function 2, 2 { x } }",
        "height_field { tga \"x.tga\" }",
        "light_source { 0, 1 projected_through { sphere { 0, 1 } } }",
        "sphere { 0, 1 pigment { mandel 10 exterior 2, 1 color_map { [0 rgb 0] } } }",
        "sphere { 0, 1 pigment { mandel 10 } }",
        "sphere { 0, 1 pigment { magnet 1 mandel 10 color_map { [0 rgb 0] } } }",
        "sphere { 0, 1 finish { brilliance 1, 2 } }",
        "sphere { 0, 1 interior { dispersion 1.1 } }",
        "#declare R = spline { };",
        "sphere { 0, 1 photons { target } }"}) {
    const std::string e = parse_error(s);
    EXPECT_NE(e.find("outside the built-in engine's subset (try --engine povray)"),
              std::string::npos)
        << s << " -> " << e;
    EXPECT_EQ(e.rfind("scene.pov:1:", 0), 0u) << e;
  }
}

// min_extent and max_extent: the corners of the engine's bounds of the object in the world,
// its transforms and CSG included; +-1e10 for an unbounded one.
TEST(BuiltinParser, MinAndMaxExtentAreTheObjectsBoundingBox) {
  Parser p;
  parse(R"(
#declare Ball = sphere { <1, 2, 3>, 0.5 scale 2 }
#declare Lo = min_extent(Ball);
#declare Hi = max_extent(Ball);
#declare Two = union { box { -1, 1 } sphere { <3, 0, 0>, 1 } translate y }
#declare Lo2 = min_extent(Two);
#declare Hi2 = max_extent(Two);
#declare Floor = plane { y, 0 }
#declare Lo3 = min_extent(Floor);
)",
        p);
  const Numeric lo = declared(p, "Lo"), hi = declared(p, "Hi");
  EXPECT_EQ(lo.size, 3);
  EXPECT_NEAR(lo.c[0], 1, 1e-9);
  EXPECT_NEAR(lo.c[1], 3, 1e-9);
  EXPECT_NEAR(lo.c[2], 5, 1e-9);
  EXPECT_NEAR(hi.c[0], 3, 1e-9);
  EXPECT_NEAR(hi.c[2], 7, 1e-9);
  const Numeric lo2 = declared(p, "Lo2"), hi2 = declared(p, "Hi2");
  EXPECT_NEAR(lo2.c[0], -1, 1e-9);
  EXPECT_NEAR(lo2.c[1], 0, 1e-9);
  EXPECT_NEAR(hi2.c[0], 4, 1e-9);
  EXPECT_NEAR(hi2.c[1], 2, 1e-9);
  EXPECT_EQ(declared(p, "Lo3").c[1], -1e10);
  EXPECT_EQ(parse_error("#declare X = min_extent(3);"),
            "scene.pov:1:25: 'min_extent' takes an object identifier, found '3'");
}

// looks_like { object }: the object is moved to the light, and with the light's later
// transforms; it casts no shadow.
TEST(BuiltinParser, LooksLikeAttachesAShadowlessObjectToTheLight) {
  Parser p;
  const Scene s = parse(
      "light_source { <1, 2, 3> rgb 1 looks_like { sphere { 0, 0.5 pigment { rgb 1 } } } "
      "translate x }",
      p);
  ASSERT_EQ(s.lights.size(), 1u);
  EXPECT_EQ(s.lights[0].position.x, 2);
  ASSERT_EQ(s.objects.size(), 1u);
  const ObjectNode& o = s.objects[0];
  EXPECT_TRUE(o.no_shadow);
  const Vec3 c = o.transform.point(o.a);
  EXPECT_EQ(c.x, 2);
  EXPECT_EQ(c.y, 2);
  EXPECT_EQ(c.z, 3);
  EXPECT_EQ(parse_error("light_source { 0, 1 looks_like { rgb 1 } }"),
            "scene.pov:1:34: 'rgb' cannot appear in 'looks_like' (expected an object)");
}

// POV-Ray's layering: the texture written last is on top, whether the textures follow each
// other in a declaration or an object, or a declared object gets another one.
TEST(BuiltinParser, LayeredTexturesPutTheLastOnTop) {
  Parser p;
  const Scene s = parse(R"(
#declare T = texture { pigment { rgb 0.1 } } texture { pigment { rgbt <0.2, 0.2, 0.2, 0.5> } }
#declare Ball = sphere { 0, 1 texture { pigment { rgb 0.3 } } }
sphere { 0, 1 texture { T } texture { pigment { rgbt <0.4, 0.4, 0.4, 0.5> } finish { crand 0.2 } } }
object { Ball texture { pigment { rgbt <0.5, 0.5, 0.5, 0.5> } } scale 2 }
)",
                        p);
  ASSERT_EQ(s.objects.size(), 2u);
  const Texture& a = *s.objects[0].texture;
  EXPECT_DOUBLE_EQ(a.pigment.rgb.r, 0.4);
  EXPECT_DOUBLE_EQ(a.finish.crand, 0.2);
  ASSERT_EQ(a.under.size(), 2u);
  EXPECT_DOUBLE_EQ(a.under[0].pigment.rgb.r, 0.2);
  EXPECT_DOUBLE_EQ(a.under[1].pigment.rgb.r, 0.1);
  EXPECT_TRUE(a.under[0].under.empty());
  const Texture& b = *s.objects[1].texture;
  EXPECT_DOUBLE_EQ(b.pigment.rgb.r, 0.5);
  ASSERT_EQ(b.under.size(), 1u);
  EXPECT_DOUBLE_EQ(b.under[0].pigment.rgb.r, 0.3);
  // The object's scale moves every layer's pattern.
  EXPECT_DOUBLE_EQ(b.under[0].pigment.transform.fwd.m[0][0], 2);
  std::string many = "sphere { 0, 1";
  for (int i = 0; i < 17; ++i) many += " texture { pigment { rgbt 0.5 } }";
  EXPECT_EQ(parse_error(many + " }").rfind("scene.pov:1:", 0), 0u);
  EXPECT_NE(parse_error(many + " }").find("more than 16 layers"), std::string::npos);
  EXPECT_NE(parse_error("sphere { 0, 1 finish { crand -1 } }").find("'crand' must not be negative"),
            std::string::npos);
}

TEST(BuiltinParser, FogReadsBothTypesAndTurnsItsUpVector) {
  Parser p;
  const Scene s = parse(R"(
#declare C = rgbf <0.5, 0.6, 0.7, 0.2>;
fog { distance 10 color rgbt <0.1, 0.2, 0.3, 0.4> }
fog { fog_type 2 C 5 fog_offset 1 fog_alt 0.5 up <0, 2, 0> rotate z*90 turbulence 0.3 octaves 20 }
sphere { 0, 1 hollow } sphere { 0, 1 hollow off }
)",
                        p);
  ASSERT_EQ(s.fogs.size(), 2u);
  EXPECT_EQ(s.fogs[0].type, 1);
  EXPECT_DOUBLE_EQ(s.fogs[0].distance, 10);
  EXPECT_DOUBLE_EQ(s.fogs[0].colour.transmit, 0.4);
  EXPECT_FALSE(s.fogs[0].turbulent);
  const FogSpec& g = s.fogs[1];
  EXPECT_EQ(g.type, 2);
  EXPECT_DOUBLE_EQ(g.distance, 5);  // the old bare-number form
  EXPECT_DOUBLE_EQ(g.colour.filter, 0.2);
  EXPECT_DOUBLE_EQ(g.alt, 0.5);
  EXPECT_NEAR(g.up.x, -1, 1e-12);  // unit length, turned by the rotation
  EXPECT_NEAR(g.up.y, 0, 1e-12);
  EXPECT_TRUE(g.turbulent);
  EXPECT_EQ(g.octaves, 10);  // POV-Ray's limit
  EXPECT_TRUE(*s.objects[0].hollow);
  EXPECT_FALSE(*s.objects[1].hollow);
  EXPECT_EQ(parse_error("fog { fog_type 3 }"),
            "scene.pov:1:16: 'fog_type' must be 1 (constant) or 2 (ground fog)");
  EXPECT_EQ(parse_error("fog { fog_type 2 distance 3 }"),
            "scene.pov:1:1: a ground fog (fog_type 2) needs a 'fog_alt' other than 0");
}

TEST(BuiltinParser, MediaReadsPovRaysItemsAndDefaults) {
  Parser p;
  const Scene s = parse(R"(#version 3.7;
#declare D = density { spherical color_map { [0 rgb 0] [1 rgb <1, 0.5, 0.25>] } }
#declare M = media { emission 0.5 intervals 3 }
media { scattering { 1, rgb 0.03 } samples 5 }
sphere { 0, 1 hollow
  interior { media { M absorption <0.1, 0.2, 0.3> method 2 samples 2, 8 jitter 0.5
                     confidence 0.95 variance 0.01 ratio 0.7 aa_threshold 0.2 aa_level 4
                     scattering { 5, rgb 0.1 eccentricity 0.6 extinction 0.5 }
                     density { D scale 2 } density { gradient x density_map { [0 D] [1 rgb 1] } } }
             media { emission 1 } }
  translate x }
light_source { 0, rgb 1 media_interaction off media_attenuation }
)",
                        p);
  ASSERT_EQ(s.media.size(), 1u);
  const MediaSpec& a = s.media[0];
  EXPECT_EQ(a.method, 3);  // POV-Ray's defaults since 3.5
  EXPECT_EQ(a.intervals, 1);
  EXPECT_EQ(a.min_samples, 5);
  EXPECT_EQ(a.max_samples, 5);
  EXPECT_DOUBLE_EQ(a.scattering.r, 0.03);
  EXPECT_DOUBLE_EQ(a.aa_threshold, 0.1);
  EXPECT_EQ(a.aa_level, 3);
  EXPECT_DOUBLE_EQ(a.jitter, 0);
  ASSERT_TRUE(s.objects[0].interior.has_value());
  const auto& media = s.objects[0].interior->media;
  ASSERT_EQ(media.size(), 2u);
  const MediaSpec& m = media[0];
  EXPECT_DOUBLE_EQ(m.emission.g, 0.5);  // from M
  EXPECT_EQ(m.intervals, 3);
  EXPECT_DOUBLE_EQ(m.absorption.b, 0.3);
  EXPECT_EQ(m.method, 2);
  EXPECT_EQ(m.min_samples, 2);
  EXPECT_EQ(m.max_samples, 8);
  EXPECT_DOUBLE_EQ(m.jitter, 0.5);
  EXPECT_DOUBLE_EQ(m.confidence, 0.95);
  EXPECT_DOUBLE_EQ(m.variance, 0.01);
  EXPECT_DOUBLE_EQ(m.ratio, 0.7);
  EXPECT_DOUBLE_EQ(m.aa_threshold, 0.2);
  EXPECT_EQ(m.aa_level, 4);
  EXPECT_EQ(m.scattering_type, 5);
  EXPECT_DOUBLE_EQ(m.eccentricity, 0.6);
  EXPECT_DOUBLE_EQ(m.extinction, 0.5);
  ASSERT_EQ(m.density.size(), 2u);
  EXPECT_EQ(m.density[0].pattern, Pigment::Pattern::Spherical);
  // The density's scale, then the object's translate.
  EXPECT_DOUBLE_EQ(m.density[0].transform.fwd.m[0][0], 2);
  EXPECT_DOUBLE_EQ(m.density[0].transform.fwd.m[0][3], 1);
  ASSERT_EQ(m.density[1].pigment_map.size(), 2u);
  EXPECT_EQ(m.density[1].pigment_map[0].pigment.pattern, Pigment::Pattern::Spherical);
  EXPECT_DOUBLE_EQ(media[1].emission.r, 1);
  ASSERT_EQ(s.lights.size(), 1u);
  EXPECT_FALSE(s.lights[0].media_interaction);
  EXPECT_TRUE(s.lights[0].media_attenuation);
  // Scenes before 3.5 sampled with method 1 over 10 intervals.
  Parser old;
  const Scene o = parse("#version 3.1;\nmedia { emission 1 }\n", old);
  EXPECT_EQ(o.media[0].method, 1);
  EXPECT_EQ(o.media[0].intervals, 10);
  EXPECT_EQ(o.media[0].min_samples, 1);
}

TEST(BuiltinParser, MediaErrorsNameTheKeyword) {
  EXPECT_EQ(parse_error("media { method 4 }"), "scene.pov:1:16: 'method' must be 1, 2 or 3");
  EXPECT_EQ(parse_error("media { intervals 0 }"), "scene.pov:1:19: 'intervals' must be at least 1");
  EXPECT_EQ(parse_error("media { samples 4, 2 }"),
            "scene.pov:1:20: the most samples in 'samples' must not be fewer than the least");
  EXPECT_EQ(parse_error("media { scattering { 6, rgb 1 } }"),
            "scene.pov:1:22: the scattering type must be 1 (isotropic), 2 (Mie hazy), 3 (Mie "
            "murky), 4 (Rayleigh) or 5 (Henyey-Greenstein)");
  EXPECT_EQ(parse_error("media { scattering { 1, rgb 1 eccentricity 0.5 } }"),
            "scene.pov:1:31: 'eccentricity' needs scattering type 5 (Henyey-Greenstein)");
  EXPECT_EQ(parse_error("media { aa_threshold 0 }"),
            "scene.pov:1:22: 'aa_threshold' in media must be greater than 0");
  EXPECT_EQ(parse_error("media { confidence 1 }"),
            "scene.pov:1:20: 'confidence' must be at least 0 and less than 1");
  EXPECT_EQ(parse_error("media { collect off }"),
            "scene.pov:1:9: 'collect' (media photons) is outside the built-in engine's subset (try "
            "--engine povray)");
  EXPECT_EQ(parse_error("media { density { pigment_map { [0 rgb 1] } } }"),
            "scene.pov:1:19: 'pigment_map' cannot appear in 'density'");
  EXPECT_EQ(parse_error("sphere { 0, 1 pigment { gradient x density_map { [0 rgb 1] } } }"),
            "scene.pov:1:36: 'density_map' cannot appear in 'pigment'");
}

// A scene may #write (POV-Ray's html_gen.inc does): the items are evaluated and the output
// discarded, never written; reading files is refused.
TEST(BuiltinParser, WritesAreEvaluatedAndDiscardedAndReadsRefused) {
  Parser p;
  const std::filesystem::path out =
      std::filesystem::temp_directory_path() / "dispatcher-parser-write-test.html";
  std::filesystem::remove(out);
  const Scene s =
      parse("#declare A = array[3];\n#declare A[1] = \"b\";\n#fopen F \"" + out.string() +
                "\" write\n#write(F \"<p>\", concat(\"x\", str(2, 0, 1)), 3.5, "
                "<1, 2>)\n#ifdef(A[1]) #write(F, A[1]) #end\n#ifndef(A[2]) "
                "sphere { 0, 1 pigment { planar } } #end\n#fclose F\n",
            p);
  EXPECT_FALSE(std::filesystem::exists(out));
  ASSERT_TRUE(s.wrote);
  EXPECT_EQ(s.wrote->line, 4);
  ASSERT_EQ(s.objects.size(), 1u);  // A[2] has no value
  EXPECT_NE(parse_error("#fopen F \"x.txt\" read").find("'#fopen ... read' is outside"),
            std::string::npos);
  EXPECT_NE(parse_error("#read(F, X)").find("'#read' is outside"), std::string::npos);
  EXPECT_EQ(parse_error("#write(G, 1)").rfind("scene.pov:1:8: '#write' needs a file", 0), 0u);
}

// text: one glyph per character, laid out along x from the origin (the first glyph's left
// edge at 0), a space without an outline; the font is found like an include file.
TEST(BuiltinParser, TextIsAUnionOfGlyphsFromTheFont) {
  Parser p;
  const Scene s = parse(
      "text { ttf \"timrom.ttf\" \"Hi there\" 0.25, <0.1, 0, 0> }\n"
      "text { ttf \"cyrvetic\" \"AV\" 1, 0 }\n",
      p);
  ASSERT_EQ(s.objects.size(), 2u);
  const ObjectNode& t = s.objects[0];
  EXPECT_EQ(t.kind, ObjectNode::Kind::Union);
  ASSERT_EQ(t.children.size(), 8u);
  double last = -1;
  for (const ObjectNode& g : t.children) {
    EXPECT_EQ(g.kind, ObjectNode::Kind::Glyph);
    EXPECT_DOUBLE_EQ(g.radius, 0.25);
    const double x = g.transform.fwd.m[0][3];
    EXPECT_GT(x, last);  // each after the one before (the offset adds 0.1)
    last = x;
  }
  EXPECT_TRUE(t.children[2].glyph->edges.empty());  // the space
  const GlyphOutline& h = *t.children[0].glyph;
  EXPECT_NEAR(h.x_min + t.children[0].transform.fwd.m[0][3], 0, 1e-12);
  EXPECT_GT(h.y_max, 0.5);  // a capital is most of an em high
  EXPECT_LT(h.y_max, 1);
  // Across the H below its bar: two stems; across the bar: one run.
  auto runs = [&](double y) {
    int n = 0;
    bool was = false;
    for (double x = h.x_min - 0.01; x < h.x_max + 0.01; x += 0.001) {
      const bool in = h.inside_2d(x, y);
      n += in && !was;
      was = in;
    }
    return n;
  };
  EXPECT_EQ(runs(0.15), 2);
  EXPECT_EQ(runs(h.y_max * 0.52), 1);
  EXPECT_EQ(s.objects[1].children.size(), 2u);  // "cyrvetic" is cyrvetic.ttf
  EXPECT_NE(parse_error("text { ttf \"nofont.ttf\" \"A\" 1, 0 }")
                .find("scene.pov:1:12: cannot find the font \"nofont.ttf\""),
            std::string::npos);
  EXPECT_NE(parse_error("text { internal 1 \"A\" 1, 0 }").find("internal fonts"),
            std::string::npos);
  // Each glyph counts against the scene's object limit.
  Parser small;
  small.limits.objects = 5;
  try {
    small.parse_string("text { ttf \"timrom.ttf\" \"too long\" 1, 0 }", "scene.pov");
    ADD_FAILURE() << "8 glyphs accepted under a limit of 5 objects";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("more than 5 objects"), std::string::npos) << e.what();
  }
}

// POV-Ray's forms seen in its examples: the bump height after a comma, and a default normal.
TEST(BuiltinParser, NormalsTakeTheirHeightAfterACommaAndCanBeDefaults) {
  Parser p;
  const Scene s = parse(
      "sphere { 0, 1 normal { gradient x, 5.6 scale 0.24 } }\n"
      "sphere { 0, 1 normal { spiral1 5, 1.6 } }\n"
      "#default { normal { bumps 0.3 } }\nsphere { 0, 1 }\n",
      p);
  ASSERT_EQ(s.objects.size(), 3u);
  EXPECT_DOUBLE_EQ(s.objects[0].texture->normal->amount, 5.6);
  EXPECT_DOUBLE_EQ(s.objects[1].texture->normal->amount, 1.6);
  ASSERT_TRUE(s.default_texture.normal);
  EXPECT_DOUBLE_EQ(s.default_texture.normal->amount, 0.3);
}

TEST(BuiltinParser, UnknownIdentifiersSuggestDeclaredOnes) {
  const std::string e = parse_error("#include \"colors.inc\"\nsphere { 0, 1 pigment { Redd } }");
  EXPECT_EQ(e, "scene.pov:2:25: unknown identifier 'Redd' in 'pigment' (did you mean 'Red'?)");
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
  const std::string parens =
      "#declare A = " + std::string(100000, '(') + "1" + std::string(100000, ')') + ";";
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
  )",
                        p);
  ASSERT_EQ(s.objects.size(), 1u);
  EXPECT_DOUBLE_EQ(s.objects[0].radius, 2);
  EXPECT_DOUBLE_EQ(s.objects[0].texture->pigment.rgb.r, 1);
  EXPECT_DOUBLE_EQ(declared_float(p, "Inner"), 5);
}

TEST(BuiltinParser, SweptSolidsAndTheirModifiers) {
  Parser p;
  const Scene s = parse(R"(
    #declare P = <1, 0>;
    #declare Arrow = prism {
      conic_sweep cubic_spline 1, 0.25, 7,
      <0, 1>, P, <0, -1>, <-1, 0>, <0, 1>, P, <0, -1>
      open sturm
    }
    object { Arrow translate y }
    prism { 0, 1, 10, <0, 0>, <1, 0>, <0, 1>, <0, 0>,  <2, 2>, <3, 2>, <3, 3>, <2, 2>, <5, 5>, <6, 5> }
    lathe { bezier_spline 8, <0, 0>, <1, 0>, <1, 1>, <1, 2>, <1, 2>, <1, 3>, <0.5, 3>, <0, 3> sturm }
    sor { 5, <0, -1>, <1, 0>, <2, 1>, <1, 2>, <0, 3> open }
    superellipsoid { <0.25, 2> scale 2 }
  )",
                        p);
  ASSERT_EQ(s.objects.size(), 5u);
  const ObjectNode& arrow = s.objects[0];
  ASSERT_EQ(arrow.kind, ObjectNode::Kind::Prism);
  EXPECT_TRUE(arrow.prism->conic);
  EXPECT_TRUE(arrow.prism->open);
  EXPECT_DOUBLE_EQ(arrow.prism->height1, 0.25);  // the heights in either order
  EXPECT_DOUBLE_EQ(arrow.prism->height2, 1);
  // A closed cubic outline of 7 points: 4 segments, the first from the second point.
  ASSERT_EQ(arrow.prism->curve.segments.size(), 4u);
  EXPECT_DOUBLE_EQ(arrow.prism->curve.segments[0].start.x, 1);
  EXPECT_DOUBLE_EQ(arrow.prism->curve.segments[3].end.x, 1);
  EXPECT_DOUBLE_EQ(arrow.transform.fwd.point({0, 0, 0}).y, 1);
  // Two closed triangles (the first point of each repeated), then an open last part that is
  // closed by a segment back to its start.
  const Curve& parts = s.objects[1].prism->curve;
  ASSERT_EQ(parts.segments.size(), 8u);
  EXPECT_DOUBLE_EQ(parts.segments[3].start.x, 2);
  EXPECT_DOUBLE_EQ(parts.segments[7].start.x, 6);
  EXPECT_DOUBLE_EQ(parts.segments[7].end.x, 5);
  ASSERT_EQ(s.objects[2].kind, ObjectNode::Kind::Lathe);
  EXPECT_EQ(s.objects[2].lathe->curve.segments.size(), 2u);
  ASSERT_EQ(s.objects[3].kind, ObjectNode::Kind::Sor);
  ASSERT_EQ(s.objects[3].sor->pieces.size(), 2u);  // between the second and the one but last
  EXPECT_DOUBLE_EQ(s.objects[3].sor->pieces[0].y0, 0);
  EXPECT_DOUBLE_EQ(s.objects[3].sor->pieces[1].y1, 2);
  EXPECT_DOUBLE_EQ(s.objects[3].sor->pieces[1].radius2_at(1), 4);
  EXPECT_TRUE(s.objects[3].sor->open);
  EXPECT_EQ(s.objects[4].kind, ObjectNode::Kind::Superellipsoid);
  EXPECT_DOUBLE_EQ(s.objects[4].radius, 0.25);
  EXPECT_DOUBLE_EQ(s.objects[4].radius2, 2);
}

TEST(BuiltinParser, CommasAreOptionalBetweenVectors) {
  Parser p;
  const Scene s = parse("box { <0, 0, 0> <1, 2, 3> } triangle { <0,0,0> <1,0,0> <0,1,0> }", p);
  ASSERT_EQ(s.objects.size(), 2u);
  EXPECT_DOUBLE_EQ(s.objects[0].b.z, 3);
  EXPECT_DOUBLE_EQ(s.objects[1].c.y, 1);
}

TEST(BuiltinParser, ArrayListsOfVectorsNeedNoCommasAndVectorsMayEndInOne) {
  // POV-Ray's grenadine/lemon.inc leaves out a comma at a line's end, float4.pov writes
  // `rgb <0.2, 0.1, 0.5,>`; a vector is never the left side of a comparison.
  Parser p;
  const Scene s = parse(
      "#declare A = array[3] { <1, 2>, <3, 4>\n <5, 6> }\n"
      "#declare C = rgb <0.2, 0.1, 0.5,>;\n"
      "#declare B = (1 < 2);",
      p);
  const Value* a = p.lookup("A");
  ASSERT_TRUE(a && a->array);
  ASSERT_EQ(a->array->items.size(), 3u);
  EXPECT_DOUBLE_EQ(a->array->items[2]->numeric.c[1], 6);
  const Value* c = p.lookup("C");
  ASSERT_TRUE(c);
  EXPECT_DOUBLE_EQ(c->numeric.c[2], 0.5);
  EXPECT_DOUBLE_EQ(p.lookup("B")->numeric.c[0], 1);
}

TEST(BuiltinParser, Mesh2ListsMayEndInAComma) {
  Parser p;
  const Scene s = parse(
      "mesh2 { vertex_vectors { 3, <0, 0, 0>, <1, 0, 0>, <0, 1, 0>, }\n"
      "  face_indices { 1, <0, 1, 2> } }",
      p);
  ASSERT_EQ(s.objects.size(), 1u);
}

TEST(BuiltinParser, CommasAreOptionalInsideVectors) {
  // POV-Ray's quilt1.pov writes `area_light <4 0 0> <0 0 4> 10 10`.
  Parser p;
  const Scene s = parse(
      "light_source { 0, 1 area_light <4 0 0> <0 0 4> 10 10 }\n"
      "#declare V = <1 -3 2*2>;",
      p);
  ASSERT_EQ(s.lights.size(), 1u);
  EXPECT_DOUBLE_EQ(s.lights[0].axis1.x, 4);
  EXPECT_DOUBLE_EQ(s.lights[0].axis2.z, 4);
  const Value* v = p.lookup("V");
  ASSERT_TRUE(v);
  EXPECT_EQ(v->numeric.size, 2);  // 1 - 3, then 2 * 2: as POV-Ray reads it
  EXPECT_DOUBLE_EQ(v->numeric.c[0], -2);
  EXPECT_DOUBLE_EQ(v->numeric.c[1], 4);
}

TEST(BuiltinParser, RadiosityBlockIsARequestForGlobalIllumination) {
  Parser p;
  const Scene s = parse(
      "global_settings { assumed_gamma 1 radiosity { count 100 #if (1) "
      "pretrace_end 0.01 #end media off } max_trace_level 3 }",
      p);
  ASSERT_TRUE(s.globals.radiosity.has_value());
  EXPECT_EQ(s.globals.radiosity->line, 1);
  EXPECT_EQ(s.globals.max_trace_level.value_or(0), 3);
}

TEST(BuiltinParser, MissingSceneFile) {
  Parser p;
  EXPECT_THROW(p.parse_file("/nonexistent/scene.pov"), Error);
}

}  // namespace
}  // namespace dispatcher::builtin

namespace dispatcher::builtin {
namespace {

TEST(BuiltinParser, ShapesCsgAndMeshes) {
  Parser p;
  const Scene s = parse(R"(
    cylinder { <0, 0, 0>, <0, 2, 0>, 0.5 open }
    cone { 0, 1, y, 0.25 }
    disc { <1, 2, 3>, <0, 2, 0>, 1.5, 0.5 }
    torus { 2, 0.5 sturm }
    smooth_triangle { <0,0,0>, <0,0,-1>, <1,0,0>, <0,0,-1>, <0,1,0>, <0,0,-1> }
    difference { box { -1, 1 } sphere { 0, 1.2 } inverse hollow }
    object { sphere { 0, 1 } translate x }
    mesh { triangle { 0, x, y } triangle { 0, x, x } inside_vector z }
    mesh2 {
      vertex_vectors { 4, <0,0,0>, <1,0,0>, <1,1,0>, <0,1,0> }
      normal_vectors { 1, <0,0,-2> }
      texture_list { 2, texture { pigment { rgb 1 } } texture { pigment { rgb 0.5 } } }
      face_indices { 2, <0,1,2>, 1, <0,2,3> 0 }
      normal_indices { 2, <0,0,0>, <0,0,0> }
    }
  )",
                        p);
  ASSERT_EQ(s.objects.size(), 9u);
  EXPECT_EQ(s.objects[0].kind, ObjectNode::Kind::Cylinder);
  EXPECT_TRUE(s.objects[0].open);
  EXPECT_EQ(s.objects[1].kind, ObjectNode::Kind::Cone);
  EXPECT_DOUBLE_EQ(s.objects[1].radius2, 0.25);
  EXPECT_EQ(s.objects[2].kind, ObjectNode::Kind::Disc);
  EXPECT_DOUBLE_EQ(s.objects[2].b.y, 1);  // the normal is unit length
  EXPECT_DOUBLE_EQ(s.objects[2].radius2, 0.5);
  EXPECT_EQ(s.objects[3].kind, ObjectNode::Kind::Torus);
  EXPECT_EQ(s.objects[4].kind, ObjectNode::Kind::SmoothTriangle);
  EXPECT_EQ(s.objects[5].kind, ObjectNode::Kind::Difference);
  EXPECT_TRUE(s.objects[5].inverse);
  EXPECT_EQ(s.objects[5].children.size(), 2u);
  EXPECT_DOUBLE_EQ(s.objects[6].transform.point({0, 0, 0}).x, 1);
  ASSERT_EQ(s.objects[7].kind, ObjectNode::Kind::Mesh);
  EXPECT_EQ(s.objects[7].mesh->triangles.size(), 1u);  // the degenerate one is dropped
  const MeshData& m = *s.objects[8].mesh;
  ASSERT_EQ(m.triangles.size(), 2u);
  EXPECT_EQ(m.triangles[0].texture, 1);
  EXPECT_EQ(m.triangles[1].texture, 0);
  EXPECT_EQ(m.triangles[1].v[2], 3);
  EXPECT_EQ(m.triangles[0].n[1], 0);
  EXPECT_DOUBLE_EQ(m.normals[0].z, -1);
  EXPECT_EQ(m.textures.size(), 2u);
}

TEST(BuiltinParser, TexturesFinishesLightsAndCamera) {
  Parser p;
  const Scene s = parse(R"(
    #version 3.7;
    global_settings { assumed_gamma 1 adc_bailout 0.01 max_trace_level 7 }
    #default { finish { ambient 0 } }
    #declare Sky = color_map { [0 rgb 0] [1 rgb <0, 0, 1>] }
    camera { orthographic location <0, 0, -5> look_at 0 right 4*x up 3*y }
    light_source { <0, 5, 0> srgb <1, 0.5, 0.2> spotlight point_at 0 radius 10 falloff 20 tightness 2 }
    light_source { <1, 5, 0> rgb 1 area_light <1, 0, 0>, <0, 0, 1>, 4, 3 adaptive 1 jitter circular orient
                   area_illumination on translate <1, 0, 0> }
    sky_sphere { pigment { gradient y color_map { Sky } } }
    sphere { 0, 1
      pigment { checker rgb 1, pigment { gradient x color_map { [0 rgb 0] [1 rgbt 1] } } scale 2 }
      finish { diffuse albedo 0.7, 0.2 brilliance 3 specular albedo 0.5 roughness 0.01 metallic
               reflection { 0.1, 0.8 fresnel falloff 2 exponent 0.5 metallic } conserve_energy }
      interior { ior 1.5 caustics 0.5 fade_distance 2 fade_power 1001 fade_colour rgb <1, 0, 0> }
      no_image no_reflection double_illuminate
    }
    box { 0, 1 matrix <1, 0, 0, 0, 2, 0, 0, 0, 1, 3, 0, 0> transform { rotate y*90 inverse } }
  )",
                        p);
  EXPECT_DOUBLE_EQ(*s.globals.adc_bailout, 0.01);
  EXPECT_EQ(*s.globals.max_trace_level, 7);
  EXPECT_EQ(s.camera.type, CameraSpec::Type::Orthographic);
  ASSERT_EQ(s.lights.size(), 2u);
  EXPECT_TRUE(s.lights[0].spotlight);
  EXPECT_NEAR(s.lights[0].color.g, 0.214041, 1e-6);  // srgb 0.5 in linear
  EXPECT_DOUBLE_EQ(s.lights[0].spot_radius, 10);
  EXPECT_DOUBLE_EQ(s.lights[0].tightness, 2);
  EXPECT_TRUE(s.lights[1].area && s.lights[1].jitter && s.lights[1].circular && s.lights[1].orient);
  EXPECT_TRUE(s.lights[1].area_illumination);
  EXPECT_FALSE(s.lights[0].area_illumination);
  EXPECT_EQ(s.lights[1].size1, 4);
  EXPECT_EQ(s.lights[1].adaptive, 1);
  EXPECT_DOUBLE_EQ(s.lights[1].position.x, 2);
  ASSERT_TRUE(s.sky_sphere.has_value());
  EXPECT_EQ(s.sky_sphere->pigments[0].color_map.size(), 2u);
  const ObjectNode& o = s.objects[0];
  const Pigment& pg = o.texture->pigment;
  EXPECT_EQ(pg.pattern, Pigment::Pattern::Checker);
  ASSERT_EQ(pg.checker.size(), 2u);
  EXPECT_EQ(pg.checker[1].pattern, Pigment::Pattern::Gradient);
  EXPECT_DOUBLE_EQ(pg.transform.point({1, 0, 0}).x, 2);
  const Finish& f = o.texture->finish;
  EXPECT_DOUBLE_EQ(f.ambient.r, 0);  // from #default
  EXPECT_DOUBLE_EQ(f.diffuse_back, 0.2);
  EXPECT_DOUBLE_EQ(f.brilliance_adjust, 2);
  EXPECT_DOUBLE_EQ(f.metallic, 1);
  EXPECT_TRUE(f.fresnel_reflection);
  EXPECT_DOUBLE_EQ(f.reflection_min.r, 0.1);
  EXPECT_DOUBLE_EQ(f.reflection.r, 0.8);
  EXPECT_DOUBLE_EQ(f.reflection_exponent, 2);
  EXPECT_DOUBLE_EQ(f.reflect_metallic, 1);
  EXPECT_TRUE(f.conserve_energy);
  EXPECT_DOUBLE_EQ(o.interior->caustics, 0.5 * 45);
  EXPECT_DOUBLE_EQ(o.interior->fade_power, 1001);
  EXPECT_TRUE(o.no_image && o.no_reflection && o.double_illuminate);
  const Vec3 q = s.objects[1].transform.point({1, 1, 0});  // matrix, then rotate y*90 inverted
  EXPECT_NEAR(q.x, 0, 1e-12);
  EXPECT_NEAR(q.y, 2, 1e-12);
  EXPECT_NEAR(q.z, 4, 1e-12);
}

// Library include files declare much that is outside the subset (dispersion, media, ...);
// they load, and only using such a declaration is an error.
TEST(BuiltinParser, LibraryIncludesLoadAndUnsupportedDeclarationsFailWhereUsed) {
  Parser p;
  parse(
      "#include \"colors.inc\"\n#include \"textures.inc\"\n#include \"metals.inc\"\n"
      "#include \"glass.inc\"\n#include \"woods.inc\"\n"
      "sphere { 0, 1 texture { T_Chrome_4C } }\nsphere { 0, 1 texture { Glass } interior { "
      "I_Glass1 } }\n",
      p);
  // PinkAlabaster is a layered texture: a marble over a granite.
  const Value* layered = p.lookup("PinkAlabaster");
  ASSERT_NE(layered, nullptr);
  ASSERT_EQ(layered->kind, Value::Kind::Texture);
  EXPECT_EQ(layered->texture.under.size(), 1u);
  EXPECT_EQ(p.lookup("Jade")->kind, Value::Kind::Pigment);  // a marble: in the subset
  EXPECT_EQ(p.lookup("I_Glass_Dispersion1")->kind, Value::Kind::Unsupported);
  const std::string e =
      parse_error("#include \"glass.inc\"\nsphere { 0, 1 interior { I_Glass_Dispersion1 } }");
  EXPECT_EQ(e.rfind("scene.pov:2:26: 'I_Glass_Dispersion1' (declared at "
                    "/usr/share/povray-3.7/include/glass.inc:",
                    0),
            0u)
      << e;
  EXPECT_NE(e.find("outside the built-in engine's subset (try --engine povray)"), std::string::npos)
      << e;
}

// uv_mapping in a pigment, a normal, a texture and on an object; uv coordinates of mesh2 (its
// uv_indices, or its face_indices without them) and of mesh triangles.
TEST(BuiltinParser, UvMappingAndUvCoordinates) {
  Parser p;
  const Scene s = parse(R"(
    mesh2 {
      vertex_vectors { 4, <0,0,0>, <1,0,0>, <1,1,0>, <0,1,0> }
      uv_vectors { 4, <0,0>, <2,0>, <2,2>, 0.5 }
      face_indices { 2, <0,1,2>, <0,2,3> }
      uv_indices { 2, <3,2,1>, <0,1,2> }
      texture { pigment { uv_mapping checker scale 0.5 } }
    }
    mesh2 {
      vertex_vectors { 3, <0,0,0>, <1,0,0>, <0,1,0> }
      uv_vectors { 3, <0,0>, <1,0>, <0,1> }
      face_indices { 1, <2,1,0> }
      texture { uv_mapping pigment { checker } normal { bumps 0.5 } }
    }
    mesh { triangle { 0, x, y uv_vectors <0,0>, <1,0>, <0,1> } smooth_triangle { 0, -z, x, -z, -y, -z } }
    sphere { 0, 1 uv_mapping pigment { checker } scale 2 normal { uv_mapping dents } }
    sphere { 0, 1 pigment { checker } }
  )",
                        p);
  ASSERT_EQ(s.objects.size(), 5u);
  const MeshData& a = *s.objects[0].mesh;
  ASSERT_EQ(a.uvs.size(), 4u);
  EXPECT_DOUBLE_EQ(a.uvs[3].x, 0.5);  // a float is both u and v
  EXPECT_DOUBLE_EQ(a.uvs[3].y, 0.5);
  EXPECT_DOUBLE_EQ(a.uvs[1].z, 0);
  EXPECT_EQ(a.triangles[0].uv[0], 3);
  EXPECT_EQ(a.triangles[1].uv[2], 2);
  EXPECT_TRUE(s.objects[0].texture->pigment.uv_mapping);
  EXPECT_FALSE(s.objects[0].texture->normal);
  // Without uv_indices the uv vectors follow the face indices.
  const MeshData& b = *s.objects[1].mesh;
  EXPECT_EQ(b.triangles[0].uv[0], 2);
  EXPECT_EQ(b.triangles[0].uv[2], 0);
  EXPECT_TRUE(s.objects[1].texture->pigment.uv_mapping);
  EXPECT_TRUE(s.objects[1].texture->normal->pattern.uv_mapping);
  const MeshData& c = *s.objects[2].mesh;
  ASSERT_EQ(c.triangles.size(), 2u);
  EXPECT_DOUBLE_EQ(c.uvs[c.triangles[0].uv[2]].y, 1);
  EXPECT_EQ(c.triangles[1].uv[0], -1);  // no uv_vectors: (0, 0)
  // The object's uv_mapping maps its textures; its later transforms leave them in uv space.
  const Texture& t = *s.objects[3].texture;
  EXPECT_TRUE(t.pigment.uv_mapping);
  EXPECT_TRUE(t.normal->pattern.uv_mapping);
  EXPECT_DOUBLE_EQ(t.pigment.transform.point({1, 1, 1}).x, 1);
  EXPECT_DOUBLE_EQ(s.objects[3].transform.point({1, 1, 1}).x, 2);
  EXPECT_FALSE(s.objects[4].texture->pigment.uv_mapping);
  EXPECT_DOUBLE_EQ(s.objects[4].texture->pigment.transform.point({1, 1, 1}).x, 1);
}

TEST(BuiltinParser, UvMappingErrors) {
  struct Case {
    std::string scene, want;
  };
  const Case cases[] = {
      {"box { 0, 1 uv_mapping pigment { checker } }",
       "scene.pov:1:1: uv_mapping on a box (the built-in engine has uv coordinates for sphere, "
       "mesh and mesh2 only) is outside the built-in engine's subset (try --engine povray)"},
      {"union {\n  sphere { 0, 1 }\n  torus { 1, 0.2 }\n  texture { uv_mapping pigment { checker } "
       "}\n}",
       "scene.pov:3:3: uv_mapping on a torus (the built-in engine has uv coordinates for "
       "sphere, mesh and mesh2 only) is outside the built-in engine's subset (try --engine "
       "povray)"},
      {"plane { y, 0 pigment { uv_mapping checker } }",
       "scene.pov:1:1: uv_mapping on a plane (the built-in engine has uv coordinates for sphere, "
       "mesh and mesh2 only) is outside the built-in engine's subset (try --engine povray)"},
      {"sphere { 0, 1 pigment { checker } uv_mapping }",
       "scene.pov:1:35: 'uv_mapping' must come before the object's texture"},
      {"mesh2 { vertex_vectors { 3, 0, x, y } uv_vectors { 2, <0,0>, <1,0> } "
       "face_indices { 1, <0,1,2> } }",
       "scene.pov:1:1: face 0 uses uv vector 2 of 2"},
      {"mesh2 { vertex_vectors { 3, 0, x, y } uv_vectors { 3, 0, 1, 2 } "
       "face_indices { 1, <0,1,2> } uv_indices { 1, <0,1,3> } }",
       "scene.pov:1:93: face 0 uses uv vector 3 of 3"},
      {"mesh2 { vertex_vectors { 3, 0, x, y } uv_vectors { 3, 0, 1, 2 } "
       "face_indices { 1, <0,1,2> } uv_indices { 0 } }",
       "scene.pov:1:93: 'uv_indices' must have one entry per face (1), not 0"},
      {"mesh { triangle { 0, x, y uv_vectors <0,0>, <1,0> } }",
       "scene.pov:1:51: expected a number, vector or colour, found '}'"},
  };
  for (const Case& c : cases) {
    EXPECT_EQ(parse_error(c.scene), c.want) << c.scene;
  }
}

// interior_texture: read like a texture, moved by the object's later transforms, inherited by
// a CSG's children apart from the texture; parallel lights keep their point_at.
TEST(BuiltinParser, InteriorTexturesAndParallelLights) {
  Parser p;
  const Scene s = parse(
      "sphere { 0, 1 texture { pigment { rgb 1 } } interior_texture { pigment { gradient x } } "
      "translate x }\n"
      "union { sphere { 0, 1 } sphere { x, 1 texture { pigment { rgb 0 } } } "
      "interior_texture { pigment { rgb <1, 0, 0> } } }\n"
      "light_source { <20, 70, 0> rgb 1 parallel point_at <10, 0, 20> }\n",
      p);
  ASSERT_EQ(s.lights.size(), 1u);
  EXPECT_TRUE(s.lights[0].parallel);
  EXPECT_FALSE(s.lights[0].spotlight);
  EXPECT_NEAR(s.lights[0].point_at.z, 20, 1e-12);
  ASSERT_EQ(s.objects.size(), 2u);
  const ObjectNode& ball = s.objects[0];
  ASSERT_TRUE(ball.interior_texture);
  EXPECT_EQ(ball.interior_texture->pigment.pattern, Pigment::Pattern::Gradient);
  EXPECT_NEAR(ball.interior_texture->pigment.transform.fwd.m[0][3], 1, 1e-12);
  EXPECT_TRUE(s.objects[1].interior_texture);
  EXPECT_FALSE(s.objects[1].children[1].interior_texture);  // the union's, through World
}

// Values that POV-Ray reads on past directives: a macro whose value is inside an #if, then an
// operator (advanced/isocacti.pov: `Rand_Array_Item(...) * RRand(...)` in a pigment); a
// mesh2's faces given by declared vectors after a comma (shapes.inc's `F1 + A, F2 + A`),
// which are not texture indices.
TEST(BuiltinParser, ExpressionsGoOnAfterAnIfAndFacesAfterACommaAreFaces) {
  Parser p;
  const Scene s = parse(
      "#declare C = array[2] { rgb 0.5, rgb 0.8 }\n"
      "#macro Pick(A) #if (1) A[1] #else A[0] #end #end\n"
      "#macro Half(V) #if (V > 1) V #else 2 * V #end #end\n"
      "#declare N = Half(0.25) * 3 + 1;\n"
      "sphere { 0, 1 pigment { Pick(C) * 0.5 } }\n"
      "#declare F1 = <0, 1, 2>;\n"
      "#declare F2 = <0, 2, 3>;\n"
      "#declare A = 0;\n"
      "mesh2 { vertex_vectors { 4, <0, 0, 0>, <1, 0, 0>, <1, 1, 0>, <0, 1, 0> }\n"
      "  face_indices { 2, F1 + A, F2 + A, } }\n",
      p);
  EXPECT_NEAR(declared_float(p, "N"), 2.5, 1e-12);
  ASSERT_EQ(s.objects.size(), 2u);
  EXPECT_NEAR(s.objects[0].texture->pigment.rgb.g, 0.4, 1e-12);
  ASSERT_TRUE(s.objects[1].mesh);
  EXPECT_EQ(s.objects[1].mesh->triangles.size(), 2u);
  const MeshData& mesh = *s.objects[1].mesh;
  EXPECT_EQ(mesh.vertices[mesh.triangles[1].v[2]].y, 1);  // vertex 3, <0, 1, 0>
  EXPECT_EQ(mesh.vertices[mesh.triangles[1].v[2]].x, 0);
}

}  // namespace
}  // namespace dispatcher::builtin
