// Reads a scene in the built-in subset of POV-Ray's scene language into a Scene.
//
// Directives (#include, #declare, #if, #while, ...) are handled in the token stream, so they
// may appear anywhere between tokens, as in POV-Ray. Every error is a dispatcher::Error
// whose message starts with "file:line:column: " and names the offending token.
#pragma once

#include <array>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "adapters/builtin/scene.h"
#include "adapters/builtin/tokenizer.h"

namespace dispatcher::builtin {

// A number, a vector of 2..5 components, or a colour (always 5: r, g, b, filter, transmit).
struct Numeric {
  std::array<double, 5> c{};
  int size = 1;  // 1: float
  bool color = false;
  bool is_float() const { return size == 1 && !color; }
};

// What an identifier can stand for.
struct Value {
  enum class Kind { Numeric, String, Object, Pigment, Finish, Texture, Interior, Camera, Macro };
  Kind kind = Kind::Numeric;
  Numeric numeric;
  std::string string;
  std::shared_ptr<const ObjectNode> object;
  Pigment pigment;
  Finish finish;
  Texture texture;
  Interior interior;
  CameraSpec camera;
  SourceLocation where;  // of the declaration
};

class Parser {
public:
  Parser();

  // Searched after the including file's directory and the scene's directory.
  std::vector<std::filesystem::path> include_paths{"/usr/share/povray-3.7/include"};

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

  // A #declare'd (or top-level #local) identifier after parsing, for tests and tools.
  const Value* lookup(const std::string& name) const;

private:
  // One file being read; #local identifiers live here and die with it.
  struct Input {
    std::unique_ptr<Tokenizer> tokenizer;
    std::filesystem::path directory;
    std::size_t conditionals_at_start = 0;  // #if/#while must close in the file that opened them
    std::map<std::string, Value> locals;
  };
  // An open #if branch being read, or a running #while loop.
  struct Conditional {
    bool is_while = false;
    SourceLocation opened;
    std::string directive;          // "if", "ifdef", "ifndef", "while": for messages
    std::size_t input = 0;          // #while: the file and position of its condition
    Tokenizer::Position condition = {};
    long iterations = 0;
  };

  Scene run(std::unique_ptr<Tokenizer> tokenizer, const std::filesystem::path& directory);

  // Token stream. raw_* do not act on directives; next()/peek() run them and return the
  // first ordinary token.
  Token raw_next();
  const Token& raw_peek();
  Token next();
  const Token& peek();
  Token skip_token(const SourceLocation& opened, const std::string& what);

  // Directives.
  void directive(const Token& d);
  void include(const Token& d);
  void declare(const Token& d, bool local);
  void begin_if(const Token& d, bool condition);
  void skip_false_branch(const Token& opened);
  void skip_to_end(const Token& opened);
  void end_directive(const Token& d);
  void begin_while(const Token& d, std::size_t input, const Tokenizer::Position& at);
  void define_macro(const Token& d);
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
  Numeric parse_color_body(const Token& start);
  Numeric parse_color_expression();
  bool starts_expression(const Token& t);
  bool starts_color(const Token& t) const;
  double parse_float();
  Vec3 parse_vector();
  Color parse_color();
  double to_float(const Numeric& n, const Token& at) const;

  // Scene syntax.
  void parse_scene_item(const Token& t);
  void expect_symbol(const char* symbol, const Token& after);
  void skip_comma();
  ObjectNode parse_object(const Token& keyword);
  void parse_object_modifiers(ObjectNode& object, const Token& keyword);
  void parse_pigment(Pigment& pigment, const Token& keyword);
  void parse_finish(Finish& finish, const Token& keyword);
  void parse_texture(Texture& texture, const Token& keyword);
  void parse_interior(Interior& interior, const Token& keyword);
  void parse_camera(CameraSpec& camera, const Token& keyword);
  void parse_light(const Token& keyword);
  void parse_global_settings(const Token& keyword);
  void parse_background(const Token& keyword);
  // Throws the most helpful error for a token that cannot appear at this place.
  [[noreturn]] void unexpected(const Token& t, const std::string& where) const;
  [[noreturn]] void unterminated(const Token& keyword) const;
  [[noreturn]] void fail(const Token& at, const std::string& message) const;

  const Value* find(const std::string& name) const;
  std::string suggestion(const std::string& unknown) const;  // " (did you mean 'X'?)" or ""

  // Bounds the recursion of nested parentheses and unions, so that a pathological scene is
  // an error rather than a stack overflow.
  struct NestingGuard {
    NestingGuard(Parser& p, const Token& at);
    ~NestingGuard() { --parser.nesting_; }
    Parser& parser;
  };
  int nesting_ = 0;
  Value* find_of_kind(const Token& t, Value::Kind kind);

  std::vector<Input> inputs_;  // the include stack; back() is being read
  std::optional<Token> lookahead_;
  std::vector<Conditional> conditionals_;
  std::map<std::string, Value> globals_;
  std::map<std::string, double> builtins_;
  std::filesystem::path scene_directory_;
  double version_ = 3.7;
  Scene scene_;
};

}  // namespace dispatcher::builtin
