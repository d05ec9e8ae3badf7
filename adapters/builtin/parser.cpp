// The token stream and the directives. Expressions are in expressions.cpp, scene syntax in
// scene_syntax.cpp.
#include "adapters/builtin/parser.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <sstream>

#include "adapters/builtin/keywords.h"
#include "adapters/builtin/parser_internal.h"
#include "adapters/engine.h"

namespace dispatcher::builtin {

using namespace parser_internal;

namespace {

constexpr long kMaxWhileIterations = 10'000'000;
constexpr std::size_t kMaxIncludeDepth = 64;
constexpr int kMaxNesting = 256;

// Directives that need a matching #end, for skipping over nested blocks.
bool opens_block(const std::string& d) {
  return d == "if" || d == "ifdef" || d == "ifndef" || d == "while" || d == "switch" ||
         d == "macro" || d == "for";
}

bool read_text(const std::filesystem::path& p, std::string& out) {
  std::ifstream in(p, std::ios::binary);
  if (!in) return false;
  std::ostringstream s;
  s << in.rdbuf();
  out = s.str();
  return true;
}

}  // namespace

Parser::Parser() {
  builtins_ = {{"clock", 0},      {"frame_number", 1}, {"image_width", 320},
               {"image_height", 240}, {"pi", std::numbers::pi}, {"true", 1},
               {"yes", 1},        {"on", 1},           {"false", 0},
               {"no", 0},         {"off", 0}};
}

// ---------------------------------------------------------------------------------------------
// Entry points

Scene Parser::parse_file(const std::filesystem::path& file) {
  std::string text;
  if (!read_text(file, text)) {
    throw Error(file.string() + ":1:1: cannot read the scene file");
  }
  std::filesystem::path dir = file.parent_path();
  if (dir.empty()) dir = ".";
  return run(std::make_unique<Tokenizer>(file.string(), std::move(text)), dir);
}

Scene Parser::parse_string(const std::string& text, const std::string& name,
                           const std::filesystem::path& directory) {
  return run(std::make_unique<Tokenizer>(name, text), directory);
}

Scene Parser::run(std::unique_ptr<Tokenizer> tokenizer, const std::filesystem::path& directory) {
  inputs_.clear();
  conditionals_.clear();
  lookahead_.reset();
  globals_.clear();
  scene_ = Scene{};
  version_ = 3.7;
  scene_directory_ = directory;
  inputs_.push_back(Input{std::move(tokenizer), directory, 0, {}});
  for (;;) {
    Token t = next();
    if (t.kind == TokenKind::End) break;
    parse_scene_item(t);
  }
  return std::move(scene_);
}

const Value* Parser::lookup(const std::string& name) const { return find(name); }

const Value* Parser::find(const std::string& name) const {
  for (auto it = inputs_.rbegin(); it != inputs_.rend(); ++it) {
    auto f = it->locals.find(name);
    if (f != it->locals.end()) return &f->second;
  }
  auto g = globals_.find(name);
  return g == globals_.end() ? nullptr : &g->second;
}

Value* Parser::find_of_kind(const Token& t, Value::Kind kind) {
  if (t.kind != TokenKind::Word) return nullptr;
  const Value* v = find(t.text);
  return v && v->kind == kind ? const_cast<Value*>(v) : nullptr;
}

Parser::NestingGuard::NestingGuard(Parser& p, const Token& at) : parser(p) {
  if (++parser.nesting_ > kMaxNesting) {
    --parser.nesting_;
    parser.fail(at, "nesting deeper than " + std::to_string(kMaxNesting) + " levels at " +
                        at.describe());
  }
}

// The declared identifier closest to a misspelt one (edit distance at most 2).
std::string Parser::suggestion(const std::string& unknown) const {
  auto distance = [](const std::string& a, const std::string& b) {
    std::vector<std::size_t> row(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
    for (std::size_t i = 1; i <= a.size(); ++i) {
      std::size_t diagonal = row[0];
      row[0] = i;
      for (std::size_t j = 1; j <= b.size(); ++j) {
        const std::size_t up = row[j];
        row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] != b[j - 1])});
        diagonal = up;
      }
    }
    return row[b.size()];
  };
  std::string best;
  std::size_t best_distance = 3;
  auto consider = [&](const std::string& name) {
    const std::size_t d = distance(unknown, name);
    if (d < best_distance) {
      best_distance = d;
      best = name;
    }
  };
  for (const auto& [name, v] : globals_) consider(name);
  // Keywords are lower case; a capitalised word is meant as an identifier.
  const bool lower = std::none_of(unknown.begin(), unknown.end(),
                                  [](char c) { return c >= 'A' && c <= 'Z'; });
  if (lower) {
    for (const auto& [name, v] : builtins_) consider(name);
    for (const char* word : kSubsetKeywords) consider(word);
  }
  for (const Input& in : inputs_)
    for (const auto& [name, v] : in.locals) consider(name);
  return best.empty() ? "" : " (did you mean '" + best + "'?)";
}

void Parser::fail(const Token& at, const std::string& message) const {
  throw Error(at.loc.prefix() + message);
}

// ---------------------------------------------------------------------------------------------
// Token stream

Token Parser::raw_next() {
  if (lookahead_) {
    Token t = std::move(*lookahead_);
    lookahead_.reset();
    return t;
  }
  for (;;) {
    Input& in = inputs_.back();
    Token t = in.tokenizer->next();
    if (t.kind != TokenKind::End) return t;
    if (conditionals_.size() > in.conditionals_at_start) {
      const Conditional& c = conditionals_.back();
      throw Error(c.opened.prefix() + "'#" + c.directive +
                  "' has no matching '#end' before the end of the file");
    }
    if (inputs_.size() == 1) return t;
    inputs_.pop_back();  // end of an included file: continue in the includer
  }
}

const Token& Parser::raw_peek() {
  if (!lookahead_) lookahead_ = raw_next();
  return *lookahead_;
}

Token Parser::next() {
  for (;;) {
    Token t = raw_next();
    if (t.kind == TokenKind::Directive) {
      directive(t);
      continue;
    }
    if (t.kind == TokenKind::Word && find_of_kind(t, Value::Kind::Macro)) {
      fail(t, "'" + t.text + "' is a macro; calling macros" + outside_subset());
    }
    return t;
  }
}

const Token& Parser::peek() {
  for (;;) {
    const Token& t = raw_peek();
    if (t.kind == TokenKind::Directive) {
      Token d = std::move(*lookahead_);
      lookahead_.reset();
      directive(d);
      continue;
    }
    if (t.kind == TokenKind::Word && find_of_kind(t, Value::Kind::Macro)) {
      fail(t, "'" + t.text + "' is a macro; calling macros" + outside_subset());
    }
    return *lookahead_;
  }
}

// Reads tokens of a skipped #if branch or macro body: never leaves the current file.
Token Parser::skip_token(const SourceLocation& opened, const std::string& what) {
  if (lookahead_) {
    Token t = std::move(*lookahead_);
    lookahead_.reset();
    if (t.kind != TokenKind::End) return t;
  }
  Token t = inputs_.back().tokenizer->next();
  if (t.kind == TokenKind::End) {
    throw Error(opened.prefix() + what + " has no matching '#end' before the end of the file");
  }
  return t;
}

// ---------------------------------------------------------------------------------------------
// Directives

void Parser::directive(const Token& d) {
  // A directive inside another's value ("#declare A = #declare B = ...") recurses.
  const NestingGuard guard(*this, d);
  const std::string& n = d.text;
  if (n == "include") {
    include(d);
  } else if (n == "declare" || n == "local") {
    declare(d, n == "local");
  } else if (n == "undef") {
    Token name = raw_next();
    if (name.kind != TokenKind::Word) fail(name, "expected an identifier after '#undef'");
    inputs_.back().locals.erase(name.text);
    globals_.erase(name.text);
  } else if (n == "if") {
    begin_if(d, parse_condition(d));
  } else if (n == "ifdef" || n == "ifndef") {
    expect_symbol("(", d);
    Token name = raw_next();
    if (name.kind != TokenKind::Word) {
      fail(name, "expected an identifier in '#" + n + "', found " + name.describe());
    }
    expect_symbol(")", name);
    const bool defined = find(name.text) != nullptr;
    begin_if(d, n == "ifdef" ? defined : !defined);
  } else if (n == "else" || n == "elseif") {
    // Reached at the end of a branch that was taken: skip the rest of the #if.
    if (conditionals_.size() <= inputs_.back().conditionals_at_start ||
        conditionals_.back().is_while) {
      fail(d, "'#" + n + "' without an open '#if'");
    }
    conditionals_.pop_back();
    skip_to_end(d);
  } else if (n == "end") {
    end_directive(d);
  } else if (n == "while") {
    begin_while(d, inputs_.size() - 1, inputs_.back().tokenizer->position());
  } else if (n == "version") {
    version_ = to_float(parse_expression(), d);
    if (raw_peek().is(";")) raw_next();
  } else if (n == "debug" || n == "warning") {
    parse_string_expression();  // messages are not shown
  } else if (n == "error") {
    fail(d, "#error: " + parse_string_expression());
  } else if (n == "macro") {
    define_macro(d);
  } else if (n == "switch" || n == "case" || n == "range" || n == "break" || n == "for" ||
             n == "default" || n == "fopen" || n == "fclose" || n == "read" || n == "write") {
    fail(d, "'#" + n + "'" + outside_subset());
  } else {
    fail(d, "unknown directive '#" + n + "'");
  }
}

void Parser::include(const Token& d) {
  const std::string name = parse_string_expression();
  const std::filesystem::path p(name);
  std::vector<std::filesystem::path> candidates;
  if (p.is_absolute()) {
    candidates.push_back(p);
  } else {
    candidates.push_back(inputs_.back().directory / p);
    candidates.push_back(scene_directory_ / p);
    for (const auto& dir : include_paths) candidates.push_back(dir / p);
  }
  for (const auto& c : candidates) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(c, ec)) continue;
    if (inputs_.size() >= kMaxIncludeDepth) {
      fail(d, "'#include \"" + name + "\"' is nested too deeply (does a file include itself?)");
    }
    std::string text;
    if (!read_text(c, text)) fail(d, "cannot read include file \"" + c.string() + "\"");
    std::filesystem::path dir = c.parent_path();
    if (dir.empty()) dir = ".";
    inputs_.push_back(Input{
        std::make_unique<Tokenizer>(c.lexically_normal().string(), std::move(text)), dir,
        conditionals_.size(), {}});
    return;
  }
  std::string looked;
  std::vector<std::string> seen;
  for (const auto& c : candidates) {
    const std::string dir = c.parent_path().lexically_normal().string();
    if (std::find(seen.begin(), seen.end(), dir) != seen.end()) continue;
    seen.push_back(dir);
    looked += (looked.empty() ? "" : ", ") + dir;
  }
  fail(d, "cannot find include file \"" + name + "\" (looked in: " + looked + ")");
}

void Parser::declare(const Token& d, bool local) {
  const Token name = raw_next();
  if (name.kind != TokenKind::Word) {
    fail(name, "expected an identifier after '#" + d.text + "', found " + name.describe());
  }
  if (is_povray_keyword(name.text)) {
    fail(name, "cannot #" + d.text + " '" + name.text + "': it is a POV-Ray keyword");
  }
  const Token eq = next();
  if (!eq.is("=")) {
    fail(eq, "expected '=' after '#" + d.text + " " + name.text + "', found " + eq.describe());
  }
  Value v;
  const Token t = peek();
  const Value* existing = t.kind == TokenKind::Word ? find(t.text) : nullptr;
  if (t.is("sphere") || t.is("plane") || t.is("box") || t.is("triangle") || t.is("union") ||
      t.is("object")) {
    v.kind = Value::Kind::Object;
    v.object = std::make_shared<ObjectNode>(parse_object(next()));
  } else if (t.is("pigment")) {
    v.kind = Value::Kind::Pigment;
    parse_pigment(v.pigment, next());
  } else if (t.is("finish")) {
    v.kind = Value::Kind::Finish;
    parse_finish(v.finish, next());
  } else if (t.is("texture")) {
    v.kind = Value::Kind::Texture;
    parse_texture(v.texture, next());
  } else if (t.is("interior")) {
    v.kind = Value::Kind::Interior;
    parse_interior(v.interior, next());
  } else if (t.is("camera")) {
    v.kind = Value::Kind::Camera;
    parse_camera(v.camera, next());
  } else if (existing && existing->kind != Value::Kind::Numeric &&
             existing->kind != Value::Kind::String) {
    v = *existing;  // #declare A = B, for objects, pigments, ...
    next();
  } else if (t.kind == TokenKind::String || t.is("concat") || t.is("str") || t.is("chr") ||
             (existing && existing->kind == Value::Kind::String)) {
    v.kind = Value::Kind::String;
    v.string = parse_string_expression();
  } else if (t.kind == TokenKind::Word && is_povray_keyword(t.text) && !starts_expression(t)) {
    unexpected(next(), "as the value of '#" + d.text + " " + name.text + "'");
  } else {
    v.kind = Value::Kind::Numeric;
    v.numeric = parse_expression();
  }
  v.where = name.loc;
  if (raw_peek().is(";")) raw_next();
  if (local) {
    inputs_.back().locals[name.text] = std::move(v);
  } else {
    globals_[name.text] = std::move(v);
  }
}

void Parser::begin_if(const Token& d, bool condition) {
  if (condition) {
    conditionals_.push_back(Conditional{false, d.loc, d.text});
  } else {
    skip_false_branch(d);
  }
}

// Skips an #if branch that is not taken, stopping after the #else or the #elseif whose
// condition holds (its branch is then read normally) or after the matching #end.
void Parser::skip_false_branch(const Token& opened) {
  int depth = 0;
  for (;;) {
    const Token t = skip_token(opened.loc, opened.describe());
    if (t.kind != TokenKind::Directive) continue;
    if (opens_block(t.text)) {
      ++depth;
    } else if (t.text == "end") {
      if (depth == 0) return;
      --depth;
    } else if (depth == 0 && t.text == "else") {
      conditionals_.push_back(Conditional{false, opened.loc, opened.text});
      return;
    } else if (depth == 0 && t.text == "elseif") {
      if (parse_condition(t)) {
        conditionals_.push_back(Conditional{false, opened.loc, opened.text});
        return;
      }
    }
  }
}

// Skips to the #end matching `opened` (the rest of an #if, a false #while, a macro body).
void Parser::skip_to_end(const Token& opened) {
  int depth = 0;
  for (;;) {
    const Token t = skip_token(opened.loc, opened.describe());
    if (t.kind != TokenKind::Directive) continue;
    if (opens_block(t.text)) {
      ++depth;
    } else if (t.text == "end") {
      if (depth == 0) return;
      --depth;
    }
  }
}

void Parser::end_directive(const Token& d) {
  if (conditionals_.size() <= inputs_.back().conditionals_at_start) {
    fail(d, "'#end' without an open '#if' or '#while'");
  }
  Conditional c = conditionals_.back();
  conditionals_.pop_back();
  if (!c.is_while) return;
  // Loop: re-read the condition from where it starts.
  Token opened;
  opened.kind = TokenKind::Directive;
  opened.text = "while";
  opened.loc = c.opened;
  if (++c.iterations > kMaxWhileIterations) {
    fail(opened, "'#while' loop ran more than " + std::to_string(kMaxWhileIterations) +
                     " times (is its condition ever false?)");
  }
  lookahead_.reset();
  inputs_[c.input].tokenizer->restore(c.condition);
  if (parse_condition(opened)) {
    conditionals_.push_back(c);
  } else {
    skip_to_end(opened);
  }
}

void Parser::begin_while(const Token& d, std::size_t input, const Tokenizer::Position& at) {
  if (parse_condition(d)) {
    conditionals_.push_back(Conditional{true, d.loc, "while", input, at, 0});
  } else {
    skip_to_end(d);
  }
}

void Parser::define_macro(const Token& d) {
  const Token name = raw_next();
  if (name.kind != TokenKind::Word) {
    fail(name, "expected a macro name after '#macro', found " + name.describe());
  }
  skip_to_end(d);  // the parameter list and the body; calling a macro is refused
  Value v;
  v.kind = Value::Kind::Macro;
  v.where = name.loc;
  globals_[name.text] = std::move(v);
}

bool Parser::parse_condition(const Token& d) {
  const Numeric v = parse_expression();
  if (!v.is_float()) fail(d, d.describe() + " needs a number as its condition, not a vector");
  return std::abs(v.c[0]) > kEpsilon;
}

std::string Parser::parse_string_expression() {
  const Token t = next();
  if (t.kind == TokenKind::String) return t.text;
  if (t.is("concat")) {
    expect_symbol("(", t);
    std::string s = parse_string_expression();
    while (peek().is(",")) {
      next();
      s += parse_string_expression();
    }
    expect_symbol(")", t);
    return s;
  }
  if (t.is("str")) {
    expect_symbol("(", t);
    const double v = parse_float();
    skip_comma();
    const int width = static_cast<int>(parse_float());
    skip_comma();
    int precision = static_cast<int>(parse_float());
    expect_symbol(")", t);
    if (precision < 0) precision = 6;
    char buf[128];
    std::snprintf(buf, sizeof buf, "%*.*f", std::clamp(width, 0, 64), std::min(precision, 32), v);
    return buf;
  }
  if (t.is("chr")) {
    expect_symbol("(", t);
    const double v = parse_float();
    expect_symbol(")", t);
    return std::string(1, static_cast<char>(static_cast<int>(v)));
  }
  if (const Value* v = find_of_kind(t, Value::Kind::String)) return v->string;
  if (t.kind == TokenKind::Word && is_povray_keyword(t.text)) {
    fail(t, "'" + t.text + "' in a string expression" + outside_subset());
  }
  fail(t, "expected a string, found " + t.describe());
}

}  // namespace dispatcher::builtin
