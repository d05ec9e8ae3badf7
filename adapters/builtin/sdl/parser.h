// Reads a scene in the built-in subset of POV-Ray's scene language into a Scene.
//
// Directives (#include, #declare, #if, #while, #for, #switch, #macro, ...) are handled in the
// token stream, so they may appear anywhere between tokens, as in POV-Ray; a macro call is
// read there too, by pushing its body like an included file. Every error is a
// dispatcher::Error whose message starts with "file:line:column: " and names the offending
// token. The limits that keep malformed or hostile input bounded are in limits.h.
#pragma once

#include "adapters/builtin/geometry/function.h"
#include "adapters/builtin/sdl/limits.h"
#include "adapters/builtin/sdl/scene.h"
#include "adapters/builtin/sdl/tokenizer.h"

#include <array>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace dispatcher::builtin {

class ObjectTracer;  // render/world.h

// A number, a vector of 2..5 components, or a colour (always 5: r, g, b, filter, transmit).
struct Numeric {
  std::array<double, 5> c{};
  int size = 1;  // 1: float
  bool color = false;
  bool is_float() const { return size == 1 && !color; }
};

// A #macro: where its body is, and its parameters.
struct MacroDef {
  std::string name;
  std::vector<std::string> parameters;
  std::shared_ptr<const class Tokenizer> source;  // the defining file (its text is shared)
  Tokenizer::Position body;                       // just after the parameter list
  std::size_t body_end = 0;                       // where its #end starts
  std::filesystem::path directory;                // for #include inside the body
};

// What an identifier can stand for.
struct Value;
// `array[N][M]...`: its sizes and its elements, row-major (null: not given a value yet).
struct ArrayData {
  std::vector<int> sizes;
  std::vector<std::shared_ptr<const Value>> items;
};

struct Value {
  enum class Kind {
    Numeric,
    String,
    Object,
    Pigment,
    Finish,
    Texture,
    Interior,
    Camera,
    Macro,
    Transform,
    ColorMap,
    SkySphere,
    Normal,
    Material,
    Array,
    File,        // a #fopen handle for writing: what is written goes nowhere
    Function,    // function { }: compiled code (geometry/function.h)
    Media,       // media { }
    Density,     // density { }: a pattern read as a colour (in `pigment`)
    Unsupported  // declared with something outside the subset: an error where it is used
  };
  Kind kind = Kind::Numeric;
  Numeric numeric;
  std::string string;
  std::shared_ptr<const ObjectNode> object;
  Pigment pigment;
  Finish finish;
  Normal normal;
  Texture texture;
  Interior interior;
  MediaSpec media;
  CameraSpec camera;
  Transform transform;
  std::shared_ptr<const MacroDef> macro;
  std::shared_ptr<const Function> function;
  std::vector<ColorMapEntry> color_map;
  SkySphere sky;
  MaterialSpec material;
  std::shared_ptr<ArrayData> array;  // shared by copies until one is written (#declare A[i])
  std::string unsupported;           // Unsupported: the error its declaration met
  // A macro parameter given as a bare identifier refers to the caller's variable (POV-Ray):
  // #declare of the parameter changes that too. `alias_scope` is the input that holds it
  // (-1: global).
  std::string alias_of;
  long alias_scope = -1;
  SourceLocation where;  // of the declaration
};

class Parser {
public:
  Parser();

  // Searched after the including file's directory and the scene's directory.
  std::vector<std::filesystem::path> include_paths{"/usr/share/povray-3.7/include"};
  // Bounds on runaway input (limits.h).
  ParserLimits limits;
  // An in-memory file set (path as the parser forms it, lexically normal -> contents): when
  // set, #include reads from it alone and never from disk, and image maps are not read.
  const std::map<std::filesystem::path, std::string>* files = nullptr;

  // Job-defined identifiers; defaults: clock 0, frame_number 1, image 320x240.
  void set_clock(double clock) { builtins_["clock"] = clock; }
  void set_frame_number(int frame) { builtins_["frame_number"] = frame; }
  void set_image_size(int width, int height) {
    builtins_["image_width"] = width;
    builtins_["image_height"] = height;
  }

  Scene parse_file(const std::filesystem::path& file);
  // `name` appears in error messages; `directory` resolves #include like a scene's own.
  Scene parse_string(const std::string& text, const std::string& name = "<string>",
                     const std::filesystem::path& directory = ".");

  // Every file the parses so far read: scenes, #include files, image maps (as found).
  const std::vector<std::filesystem::path>& files_read() const { return files_read_; }

  // A #declare'd (or top-level #local) identifier after parsing, for tests and tools.
  const Value* lookup(const std::string& name) const;

private:
  // One file or macro body being read; #local identifiers live here and die with it.
  struct Input {
    std::shared_ptr<Tokenizer> tokenizer;
    std::filesystem::path directory;
    std::size_t conditionals_at_start = 0;  // #if/#while must close in the file that opened them
    std::map<std::string, Value> locals;
    std::shared_ptr<const MacroDef> macro;  // set while a macro body is read
  };
  // An open #if branch, a running #while or #for loop, or a #switch.
  struct Conditional {
    enum class Type { If, While, For, Switch };
    Type type = Type::If;
    SourceLocation opened;
    std::string directive;  // "if", "ifdef", "ifndef", "while", ...: for messages
    std::size_t input = 0;  // loops: the file and position to go back to
    Tokenizer::Position condition = {};
    long iterations = 0;
    std::string variable;      // #for
    double end = 0, step = 1;  // #for
    bool is_while() const { return type == Type::While || type == Type::For; }
  };

  Scene run(std::shared_ptr<Tokenizer> tokenizer, const std::filesystem::path& directory);
  Scene run_here(std::shared_ptr<Tokenizer> tokenizer, const std::filesystem::path& directory);

  // Token stream. raw_* do not act on directives; next()/peek() run them (and macro calls)
  // and return the first ordinary token.
  Token raw_next();
  const Token& raw_peek();
  // What follows a value in an expression: raw_peek, but the #else, #elseif or #end of an
  // #if whose taken branch the value ended run first (POV-Ray reads on through them, so
  // `M(A) * 2` goes on after a macro whose value is inside an #if).
  const Token& operator_peek();
  Token next();
  const Token& peek();
  Token skip_token(const SourceLocation& opened, const std::string& what);
  void count_token(const Token& at);

  // Directives.
  void directive(const Token& d);
  void include(const Token& d);
  bool read_include(const Token& d, const std::filesystem::path& candidate,
                    std::string& text) const;
  void declare(const Token& d, bool local);
  void open_file(const Token& d);
  void write_file(const Token& d);
  Value declared_value(const Token& d, const Token& name);
  Value parse_array(const Token& keyword);
  void parse_material(MaterialSpec& m, const Token& keyword);
  void parse_noise_generator();
  // `[i][j]...` after an array's name: the element's index (row-major), checked.
  std::size_t parse_subscripts(const Token& name, const ArrayData& a);
  // next()/peek(): an array element read as `A[i]` becomes a token naming a hidden variable
  // that holds the element, so that every context that takes an identifier takes it.
  void substitute_element(Token& t);
  void assign_element(const Token& d, const Token& name);
  void end_of_declaration();  // the optional ';' and the directives that close a block
  std::vector<std::string> element_slots_;  // the hidden variables in use, oldest first
  long long array_elements_ = 0;            // declared so far, against limits.array_elements
  void check_tree(const Token& at, const Value& v) const;
  // `scope`: the input a #local belongs to (by default the innermost).
  void set_variable(const std::string& name, Value v, bool local,
                    std::size_t scope = static_cast<std::size_t>(-1));
  void begin_if(const Token& d, bool condition);
  Token next_branch_directive(const Token& opened, bool cases = false);
  void skip_false_branch(const Token& opened);
  Token skip_to_end(const Token& opened);
  void end_directive(const Token& d);
  void begin_while(const Token& d, std::size_t input, const Tokenizer::Position& at);
  void begin_for(const Token& d);
  void begin_switch(const Token& d);
  void skip_to_case(const Token& opened, double value);
  bool case_matches(const Token& d, double value);
  void default_directive(const Token& d);
  void define_macro(const Token& d);
  void call_macro(const Token& name, std::shared_ptr<const MacroDef> macro);
  bool parse_condition(const Token& d);
  std::string parse_string_expression();

  // Expressions.
  Numeric parse_expression(bool in_vector = false);
  Numeric parse_ternary(bool in_vector);
  Numeric parse_or(bool in_vector);
  Numeric parse_and(bool in_vector);
  Numeric parse_comparison(bool in_vector);
  Numeric parse_additive();
  Numeric parse_multiplicative();
  Numeric parse_unary();
  Numeric parse_postfix();
  Numeric parse_primary();
  Numeric parse_function(const Token& name);
  Numeric parse_trace(const Token& name);  // trace_syntax.cpp
  // trace(): each object traced so far (kept alive, so its address stays its own).
  std::map<const ObjectNode*,
           std::pair<std::shared_ptr<const ObjectNode>, std::shared_ptr<const ObjectTracer>>>
      tracers_;
  Numeric parse_color_body(const Token& start);
  Numeric parse_color_expression();
  bool starts_expression(const Token& t);
  bool starts_color(const Token& t) const;
  // A string literal, a string function or a string identifier.
  bool starts_string(const Token& t);
  double parse_float();
  Vec3 parse_vector();
  Vec3 uv_vector();  // <u, v> (or a float for both), as (u, v, 0)
  // Where a file a scene names is looked for: beside the file naming it, the scene's
  // directory, the library path.
  std::vector<std::filesystem::path> search_dirs() const;
  // text { ttf "font" "string" thickness, offset }: a union of glyphs.
  void parse_text(ObjectNode& o, const Token& keyword);
  // <n numbers separated by commas>, as a quartic's coefficients are given.
  std::vector<double> parse_number_list(const Token& keyword, int n);
  Color parse_color();
  RGBFT parse_rgbft();
  double to_float(const Numeric& n, const Token& at) const;

  // Functions (function_syntax.cpp): `function [(params)] { body }` after its keyword,
  // compiled; a declared function called in an ordinary expression, evaluated.
  std::shared_ptr<const Function> parse_function_block(const Token& keyword);
  Numeric call_declared_function(const Token& name, const Function& f);
  struct FunctionScope;
  void fn_expression(FunctionScope& s, int level);
  void fn_primary(FunctionScope& s);
  void fn_call_builtin(FunctionScope& s, const Token& name);
  VectorComponent fn_vector_component(const Token& name);
  std::shared_ptr<const Pigment> parse_pigment_value(const Token& keyword);
  std::shared_ptr<const Function> parse_pigment_pattern(const Token& keyword);
  void fn_arguments(FunctionScope& s, const Token& name, std::size_t lo, std::size_t hi,
                    std::size_t* count = nullptr);

  // Scene syntax (scene_syntax.cpp).
  void parse_scene_item(const Token& t);
  void expect_symbol(const char* symbol, const Token& after);
  void skip_comma();
  void parse_camera(CameraSpec& camera, const Token& keyword);
  void parse_light(const Token& keyword);
  // A light_source as a node (scene_syntax.cpp): a union of its looks_like shape, with the
  // light in `lights`; `light_source { Declared ... }` starts from a declared one.
  ObjectNode parse_light_node(const Token& keyword);
  // The lights inside the scene's objects, placed in the scene by their nodes' transforms.
  void place_object_lights(const ObjectNode& o, const Transform& parent);
  void parse_global_settings(const Token& keyword);
  void parse_background(const Token& keyword);
  void parse_sky_sphere(const Token& keyword, SkySphere* declaring = nullptr);
  void parse_fog(const Token& keyword);
  // Transforms: translate, rotate, scale, matrix, transform; false if `t` is none of them.
  bool parse_transform_item(const Token& t, Transform& out);
  void parse_transform_block(Transform& out, const Token& keyword);

  // Objects (object_syntax.cpp).
  static bool is_object_keyword(const Token& t);
  ObjectNode parse_object(const Token& keyword);
  void parse_object_modifiers(ObjectNode& object, const Token& keyword);
  void parse_clip_list(ObjectNode& object, const Token& keyword);
  void parse_mesh(ObjectNode& o, const Token& keyword);
  void parse_mesh2(ObjectNode& o, const Token& keyword);
  // prism, lathe and sor (their modifiers are read by parse_object).
  void parse_prism(ObjectNode& o, const Token& keyword);
  void parse_lathe(ObjectNode& o, const Token& keyword);
  void parse_sor(ObjectNode& o, const Token& keyword);
  // blob and height_field (blob_syntax.cpp; their modifiers are read by parse_object).
  void parse_blob(ObjectNode& o, const Token& keyword);
  void parse_height_field(ObjectNode& o, const Token& keyword);
  void parse_polygon(ObjectNode& o, const Token& keyword);
  // An isosurface's own item (function, contained_by, threshold, ...; isosurface_syntax.cpp);
  // false if `t` is none.
  bool parse_isosurface_item(ObjectNode& o, const Token& t);
  // julia_fractal's parameter and items (julia_fractal_syntax.cpp).
  void parse_julia_fractal(ObjectNode& o);
  // bicubic_patch, as a mesh of smooth triangles (bicubic_patch_syntax.cpp).
  void parse_bicubic_patch(ObjectNode& o, const Token& keyword);
  // <a, b, c, d> (a float promoted to all four); `what` names it in errors.
  std::array<double, 4> parse_vector4(const char* what);
  // The point count and the 2-D points of a prism, lathe or sor; `where` is the tokens each
  // point starts at.
  std::vector<Point2> parse_spline_points(const Token& keyword, std::vector<Token>& where);
  void apply_transform(ObjectNode& o, const Transform& t);
  // Fails at the first shape under `o` whose texture is uv-mapped (its own, or one it
  // inherits from `o`) and that has no uv coordinates in the built-in engine.
  void check_uv_shapes(const ObjectNode& o, bool inherited_uv) const;

  // Textures (texture_syntax.cpp).
  void parse_pigment(Pigment& pigment, const Token& keyword);
  // The items of a pigment up to `close` ("}" or, in a pigment_map entry, "]").
  void parse_pigment_items(Pigment& pigment, const Token& keyword, const char* close);
  // A pattern keyword with its arguments, or a pattern modifier (turbulence, octaves, omega,
  // lambda, frequency, phase, waves, warp, transforms); false if `t` is none of them (and
  // nothing was read).
  bool parse_pattern_item(const Token& t, Pigment& pattern);
  void parse_pigment_map(Pigment& pigment, const Token& keyword);
  // keyword { [entry] ... } (pigment_map, texture_map, normal_map, slope_map): `entry` reads
  // one entry after its '[' (given), through its ']', and returns how many the map holds now;
  // at most 256, at least one.
  void parse_map_entries(const Token& keyword,
                         const std::function<std::size_t(const Token&)>& entry);
  // An entry's value (its weight in an `average` map, which may leave it out: 1) and a comma.
  double parse_map_value(Pigment::Pattern pattern);
  void parse_normal(Normal& normal, const Token& keyword);
  // The items of a normal up to `close` ("}" or, in a normal_map entry, "]").
  void parse_normal_items(Normal& normal, const Token& keyword, const char* close);
  void parse_finish(Finish& finish, const Token& keyword);
  void parse_texture(Texture& texture, const Token& keyword);
  // `texture { A } texture { B }`: B goes on top of A (and of A's own layers).
  void layer_texture(Texture& top, Texture below, const Token& at);
  void parse_interior(Interior& interior, const Token& keyword);
  // Media (media_syntax.cpp): media { }, and a density { } (a pigment whose map is a
  // density_map of densities).
  void parse_media(MediaSpec& media, const Token& keyword);
  void parse_density(Pigment& density, const Token& keyword);
  void parse_color_map(std::vector<ColorMapEntry>& map, const Token& keyword);
  // image_map { } of a pigment, or with `bump` a normal's bump_map { } (its image in
  // bump->pattern, its bump_size and use_index in *bump).
  void parse_image_map(Pigment& p, const Token& keyword, Normal* bump = nullptr);
  Pigment parse_checker_entry(const Token& at);
  // checker, brick or hexagon (the keyword `t`, already read) with its entries and modifiers.
  // Without `entries` the pigments are not read (a texture pattern's entries are textures).
  Pigment parse_list_pattern(const Token& t, const Transform& transform, bool entries = true);
  // brick's brick_size and mortar, after its entries.
  void parse_list_modifiers(const Token& t, Pigment& pattern);
  // The items of a texture up to `close` ("}" or, in a texture_map entry, "]").
  void parse_texture_items(Texture& texture, const Token& keyword, const char* close);
  void parse_texture_map(Texture& texture, const Token& keyword);
  Texture default_texture() const { return default_texture_; }

  // Throws the most helpful error for a token that cannot appear at this place.
  [[noreturn]] void unexpected(const Token& t, const std::string& where) const;
  [[noreturn]] void unterminated(const Token& keyword) const;
  [[noreturn]] void fail(const Token& at, const std::string& message) const;
  [[noreturn]] void fail_unsupported(const Token& at, const Value& v) const;
  void skip_value(const Token& first);

  const Value* find(const std::string& name) const;
  std::string suggestion(const std::string& unknown) const;  // " (did you mean 'X'?)" or ""

  // Bounds the recursion of nested parentheses and objects, so that a pathological scene is
  // an error rather than a stack overflow.
  struct NestingGuard {
    NestingGuard(Parser& p, const Token& at);
    ~NestingGuard() { --parser.nesting_; }
    Parser& parser;
  };
  int nesting_ = 0;
  Value* find_of_kind(const Token& t, Value::Kind kind);

  std::vector<Input> inputs_;  // the include and macro stack; back() is being read
  std::optional<Token> lookahead_;
  // A value already read that the next parse_primary returns (a declared function's call
  // that starts a #declare's expression).
  std::optional<Numeric> injected_primary_;
  std::vector<Conditional> conditionals_;
  std::map<std::string, Value> globals_;
  std::map<std::string, double> builtins_;
  std::filesystem::path scene_directory_;
  std::vector<std::filesystem::path> files_read_;
  double version_ = 3.7;
  bool in_density_ = false;  // reading a density { }: its map is a density_map
  bool version_given_ = false;
  Texture default_texture_;
  bool plain_normal_ = false;  // reading #default's normal, which needs no pattern
  // global_settings { number_of_waves N }: the wave sources of the waves and ripples patterns
  // read after it, and where the first such pattern was read (a later, different count is
  // an error: POV-Ray's count holds for the whole scene).
  int number_of_waves_ = 10;
  std::optional<Token> first_wave_pattern_;
  long long tokens_ = 0;             // read so far, against limits.tokens
  long long primitives_ = 0;         // objects created so far, against limits.objects
  long long triangles_ = 0;          // mesh triangles so far, against limits.mesh_triangles
  long long string_characters_ = 0;  // built so far, against limits.string_characters
  Scene scene_;
};

}  // namespace dispatcher::builtin
