// The token stream, directives and expressions. Scene syntax is in scene_syntax.cpp.
#include "adapters/builtin/parser.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <sstream>

#include "adapters/builtin/keywords.h"
#include "adapters/engine.h"

namespace dispatcher::builtin {

namespace {

constexpr double kEpsilon = 1e-10;  // POV-Ray's tolerance for = and for truth
constexpr long kMaxWhileIterations = 10'000'000;
constexpr std::size_t kMaxIncludeDepth = 64;
constexpr int kMaxNesting = 256;

// Directives that need a matching #end, for skipping over nested blocks.
bool opens_block(const std::string& d) {
  return d == "if" || d == "ifdef" || d == "ifndef" || d == "while" || d == "switch" ||
         d == "macro" || d == "for";
}

Numeric make_float(double v) {
  Numeric n;
  n.c[0] = v;
  return n;
}

Numeric make_vector(double a, double b, double c) {
  Numeric n;
  n.c = {a, b, c, 0, 0};
  n.size = 3;
  return n;
}

const char* kind_name(Value::Kind k) {
  switch (k) {
    case Value::Kind::Numeric: return "a number, vector or colour";
    case Value::Kind::String: return "a string";
    case Value::Kind::Object: return "an object";
    case Value::Kind::Pigment: return "a pigment";
    case Value::Kind::Finish: return "a finish";
    case Value::Kind::Texture: return "a texture";
    case Value::Kind::Interior: return "an interior";
    case Value::Kind::Camera: return "a camera";
    case Value::Kind::Macro: return "a macro";
  }
  return "a value";
}

bool read_text(const std::filesystem::path& p, std::string& out) {
  std::ifstream in(p, std::ios::binary);
  if (!in) return false;
  std::ostringstream s;
  s << in.rdbuf();
  out = s.str();
  return true;
}

bool is_color_keyword(const std::string& w) {
  return w == "color" || w == "colour" || w == "rgb" || w == "rgbf" || w == "rgbt" ||
         w == "rgbft" || w == "red" || w == "green" || w == "blue" || w == "filter" ||
         w == "transmit";
}

bool is_function(const std::string& w) {
  static const char* const names[] = {
      "abs",  "acos",  "asin",    "atan",    "atan2", "ceil",   "cos",     "degrees",
      "div",  "exp",   "floor",   "int",     "ln",    "log",    "max",     "min",
      "mod",  "pow",   "radians", "select",  "sin",   "sqrt",   "tan",     "vcross",
      "vdot", "vlength", "vnormalize", "vrotate", "defined"};
  for (const char* n : names)
    if (w == n) return true;
  return false;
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
      throw Error(c.opened.prefix() + "'" + (c.is_while ? "#while" : "#if") +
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
    conditionals_.push_back(Conditional{false, d.loc, 0, {}, 0});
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
      conditionals_.push_back(Conditional{false, opened.loc, 0, {}, 0});
      return;
    } else if (depth == 0 && t.text == "elseif") {
      if (parse_condition(t)) {
        conditionals_.push_back(Conditional{false, opened.loc, 0, {}, 0});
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
    conditionals_.push_back(Conditional{true, d.loc, input, at, 0});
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

// ---------------------------------------------------------------------------------------------
// Expressions. Precedence, lowest first: ?:, |, &, comparisons, + -, * /, unary, .member.
// Inside <...> comparisons are off (so '>' closes the vector), as in scene syntax, where
// "box { <0,0,0> <1,1,1> }" must read as two vectors; parentheses turn them back on.

Numeric Parser::parse_expression(bool in_vector) { return parse_ternary(in_vector); }

Numeric Parser::parse_ternary(bool in_vector) {
  Numeric c = parse_or(in_vector);
  if (!raw_peek().is("?")) return c;
  const Token q = raw_next();
  const bool cond = std::abs(to_float(c, q)) > kEpsilon;
  Numeric a = parse_ternary(in_vector);
  expect_symbol(":", q);
  Numeric b = parse_ternary(in_vector);
  return cond ? a : b;
}

Numeric Parser::parse_or(bool in_vector) {
  Numeric l = parse_and(in_vector);
  while (raw_peek().is("|")) {
    const Token op = raw_next();
    const Numeric r = parse_and(in_vector);
    l = make_float((std::abs(to_float(l, op)) > kEpsilon) || (std::abs(to_float(r, op)) > kEpsilon));
  }
  return l;
}

Numeric Parser::parse_and(bool in_vector) {
  Numeric l = parse_comparison(in_vector);
  while (raw_peek().is("&")) {
    const Token op = raw_next();
    const Numeric r = parse_comparison(in_vector);
    l = make_float((std::abs(to_float(l, op)) > kEpsilon) && (std::abs(to_float(r, op)) > kEpsilon));
  }
  return l;
}

Numeric Parser::parse_comparison(bool in_vector) {
  Numeric l = parse_additive();
  if (in_vector) return l;
  for (;;) {
    const Token& p = raw_peek();
    if (p.kind != TokenKind::Symbol) return l;
    const std::string s = p.text;
    if (s != "<" && s != "<=" && s != "=" && s != "!=" && s != ">=" && s != ">") return l;
    const Token op = raw_next();
    const double a = to_float(l, op), b = to_float(parse_additive(), op);
    bool r = false;
    if (s == "<") r = a < b;
    else if (s == "<=") r = a <= b;
    else if (s == "=") r = std::abs(a - b) < kEpsilon;
    else if (s == "!=") r = std::abs(a - b) >= kEpsilon;
    else if (s == ">=") r = a >= b;
    else r = a > b;
    l = make_float(r ? 1 : 0);
  }
}

namespace {
// Componentwise arithmetic; a float applies to every component, a shorter vector is padded
// with zeros, and anything involving a colour is a colour (POV-Ray's promotion rules).
Numeric combine(const Numeric& l, const Numeric& r, char op) {
  Numeric out;
  out.color = l.color || r.color;
  out.size = out.color ? 5 : std::max(l.size, r.size);
  for (int i = 0; i < out.size; ++i) {
    const double a = l.is_float() ? l.c[0] : l.c[i];
    const double b = r.is_float() ? r.c[0] : r.c[i];
    switch (op) {
      case '+': out.c[i] = a + b; break;
      case '-': out.c[i] = a - b; break;
      case '*': out.c[i] = a * b; break;
      default: out.c[i] = a / b; break;
    }
  }
  return out;
}
}  // namespace

Numeric Parser::parse_additive() {
  Numeric l = parse_multiplicative();
  while (raw_peek().is("+") || raw_peek().is("-")) {
    const Token op = raw_next();
    l = combine(l, parse_multiplicative(), op.text[0]);
  }
  return l;
}

Numeric Parser::parse_multiplicative() {
  Numeric l = parse_unary();
  while (raw_peek().is("*") || raw_peek().is("/")) {
    const Token op = raw_next();
    const Numeric r = parse_unary();
    if (op.text[0] == '/') {
      const int n = r.is_float() ? 1 : (l.color || r.color ? 3 : r.size);
      for (int i = 0; i < n; ++i) {
        if (r.c[i] == 0) fail(op, "division by zero");
      }
    }
    l = combine(l, r, op.text[0]);
    for (int i = 0; i < l.size; ++i) {
      if (!std::isfinite(l.c[i])) fail(op, "the result of '" + op.text + "' is not a finite number");
    }
  }
  return l;
}

Numeric Parser::parse_unary() {
  const Token& p = raw_peek();
  if (p.is("-")) {
    const Token op = raw_next();
    const NestingGuard guard(*this, op);
    Numeric v = parse_unary();
    for (double& c : v.c) c = -c;
    return v;
  }
  if (p.is("+")) {
    raw_next();
    return parse_unary();
  }
  if (p.is("!")) {
    const Token op = raw_next();
    return make_float(std::abs(to_float(parse_unary(), op)) > kEpsilon ? 0 : 1);
  }
  return parse_postfix();
}

Numeric Parser::parse_postfix() {
  Numeric v = parse_primary();
  while (raw_peek().is(".")) {
    const Token dot = raw_next();
    const Token m = raw_next();
    int index = -1;
    if (m.is("x") || m.is("u") || m.is("red")) index = 0;
    else if (m.is("y") || m.is("v") || m.is("green")) index = 1;
    else if (m.is("z") || m.is("blue")) index = 2;
    else if (m.is("t") || m.is("filter")) index = 3;
    else if (m.is("transmit")) index = 4;
    else if (m.is("gray") || m.is("grey")) {
      v = make_float(0.297 * v.c[0] + 0.589 * v.c[1] + 0.114 * v.c[2]);
      continue;
    } else {
      fail(m, "expected x, y, z, t, red, green, blue, filter or transmit after '.', found " +
                  m.describe());
    }
    if (v.is_float() || index >= v.size) {
      fail(m, "'." + m.text + "' needs a vector with at least " + std::to_string(index + 1) +
                  " components");
    }
    v = make_float(v.c[index]);
  }
  return v;
}

Numeric Parser::parse_primary() {
  const Token t = next();
  if (t.kind == TokenKind::Number) return make_float(t.number);
  if (t.is("(")) {
    const NestingGuard guard(*this, t);
    Numeric v = parse_expression(false);
    expect_symbol(")", t);
    return v;
  }
  if (t.is("<")) {
    const NestingGuard guard(*this, t);
    Numeric v;
    v.size = 0;
    for (;;) {
      const Token at = peek();
      const Numeric c = parse_expression(true);
      if (!c.is_float()) fail(at, "a vector's components must be numbers");
      if (v.size == 5) fail(at, "a vector has at most 5 components");
      v.c[v.size++] = c.c[0];
      const Token sep = next();
      if (sep.is(">")) break;
      if (!sep.is(",")) fail(sep, "expected ',' or '>' in a vector, found " + sep.describe());
    }
    if (v.size < 2) fail(t, "a vector needs at least 2 components");
    return v;
  }
  if (t.kind != TokenKind::Word) {
    fail(t, "expected a number, vector or colour, found " + t.describe());
  }
  const std::string& w = t.text;
  if (w == "color" || w == "colour") return parse_color_body(t);
  if (is_color_keyword(w)) {
    lookahead_ = t;  // next() left it empty; the colour body reads the keyword again
    return parse_color_body(t);
  }
  if (w == "x") return make_vector(1, 0, 0);
  if (w == "y") return make_vector(0, 1, 0);
  if (w == "z") return make_vector(0, 0, 1);
  if (w == "t") {
    Numeric n;
    n.size = 4;
    n.c[3] = 1;
    return n;
  }
  if (w == "u" || w == "v") {
    Numeric n;
    n.size = 2;
    n.c[w == "u" ? 0 : 1] = 1;
    return n;
  }
  if (w == "version") return make_float(version_);
  if (auto b = builtins_.find(w); b != builtins_.end()) return make_float(b->second);
  if (is_function(w)) return parse_function(t);
  if (const Value* v = find(w)) {
    if (v->kind == Value::Kind::Numeric) return v->numeric;
    fail(t, "'" + w + "' is " + kind_name(v->kind) + ", not a number, vector or colour");
  }
  unexpected(t, "in an expression");
}

Numeric Parser::parse_function(const Token& name) {
  const std::string& f = name.text;
  expect_symbol("(", name);
  if (f == "defined") {
    const Token id = raw_next();
    expect_symbol(")", name);
    return make_float(id.kind == TokenKind::Word && find(id.text) ? 1 : 0);
  }
  std::vector<Numeric> args;
  std::vector<Token> where;
  if (!peek().is(")")) {
    for (;;) {
      where.push_back(peek());
      args.push_back(parse_expression(false));
      if (!peek().is(",")) break;
      next();
    }
  }
  expect_symbol(")", name);
  auto arity = [&](std::size_t lo, std::size_t hi) {
    if (args.size() < lo || args.size() > hi) {
      fail(name, "'" + f + "' takes " +
                     (lo == hi ? std::to_string(lo) : std::to_string(lo) + " or more") +
                     " argument" + (hi == 1 ? "" : "s") + ", got " + std::to_string(args.size()));
    }
  };
  auto num = [&](std::size_t i) { return to_float(args[i], where[i]); };
  auto vec = [&](std::size_t i) {
    const Numeric& a = args[i];
    if (a.is_float()) return Vec3(a.c[0]);
    return Vec3(a.c[0], a.c[1], a.c[2]);
  };
  auto finite = [&](double r) {
    if (!std::isfinite(r)) fail(name, "'" + f + "' gives no finite result for these arguments");
    return make_float(r);
  };
  auto from_vec = [&](Vec3 v) {
    if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z)) {
      fail(name, "'" + f + "' gives no finite result for these arguments");
    }
    return make_vector(v.x, v.y, v.z);
  };
  const double deg = std::numbers::pi / 180;
  if (f == "min" || f == "max") {
    arity(1, 64);
    double r = num(0);
    for (std::size_t i = 1; i < args.size(); ++i) r = f == "min" ? std::min(r, num(i)) : std::max(r, num(i));
    return make_float(r);
  }
  if (f == "select") {
    arity(3, 4);
    const double a = num(0);
    if (args.size() == 3) return a < 0 ? args[1] : args[2];
    return a < 0 ? args[1] : (a == 0 ? args[2] : args[3]);
  }
  if (f == "pow" || f == "atan2" || f == "mod" || f == "div") {
    arity(2, 2);
    const double a = num(0), b = num(1);
    if ((f == "mod" || f == "div") && b == 0) fail(name, "'" + f + "' by zero");
    if (f == "pow") return finite(std::pow(a, b));
    if (f == "atan2") return finite(std::atan2(a, b));
    if (f == "mod") return finite(std::fmod(a, b));
    return finite(std::trunc(a / b));
  }
  if (f == "vdot" || f == "vcross") {
    arity(2, 2);
    if (f == "vdot") return finite(dot(vec(0), vec(1)));
    return from_vec(cross(vec(0), vec(1)));
  }
  if (f == "vrotate") {
    arity(2, 2);
    return from_vec(Transform::rotate(vec(1)).vector(vec(0)));
  }
  arity(1, 1);
  if (f == "vlength") return finite(length(vec(0)));
  if (f == "vnormalize") {
    const Vec3 v = vec(0);
    if (length(v) == 0) fail(name, "'vnormalize' of a zero vector");
    return from_vec(normalize(v));
  }
  const double a = num(0);
  if (f == "sqrt") {
    if (a < 0) fail(name, "'sqrt' of a negative number");
    return make_float(std::sqrt(a));
  }
  if (f == "abs") return make_float(std::abs(a));
  if (f == "sin") return make_float(std::sin(a));
  if (f == "cos") return make_float(std::cos(a));
  if (f == "tan") return finite(std::tan(a));
  if (f == "asin") return finite(std::asin(a));
  if (f == "acos") return finite(std::acos(a));
  if (f == "atan") return finite(std::atan(a));
  if (f == "radians") return make_float(a * deg);
  if (f == "degrees") return make_float(a / deg);
  if (f == "floor") return make_float(std::floor(a));
  if (f == "ceil") return make_float(std::ceil(a));
  if (f == "int") return make_float(std::trunc(a));
  if (f == "exp") return finite(std::exp(a));
  if (f == "ln") return finite(std::log(a));
  return finite(std::log10(a));  // log
}

// A colour: keywords (rgb, rgbf, rgbt, rgbft, red, green, blue, filter, transmit) and at most
// one leading colour expression, in any order, as after POV-Ray's `color`.
Numeric Parser::parse_color_body(const Token& start) {
  Numeric c;
  c.size = 5;
  c.color = true;
  bool any = false;
  for (;;) {
    // raw_peek: a directive ends the colour ("#declare C = color Red #declare ...").
    const Token& p = raw_peek();
    if (p.kind == TokenKind::Directive && !any) {  // color #if (A) Red #else Blue #end
      const Token d = raw_next();
      directive(d);
      continue;
    }
    if (p.kind == TokenKind::Word &&
        (p.text == "rgb" || p.text == "rgbf" || p.text == "rgbt" || p.text == "rgbft")) {
      const Token k = raw_next();
      const Numeric v = parse_additive();
      const int need = k.text == "rgb" ? 3 : (k.text == "rgbft" ? 5 : 4);
      if (!v.is_float() && v.size < need && !v.color) {
        fail(k, "'" + k.text + "' needs a vector with " + std::to_string(need) + " components");
      }
      auto comp = [&](int i) { return v.is_float() ? v.c[0] : v.c[i]; };
      c.c[0] = comp(0);
      c.c[1] = comp(1);
      c.c[2] = comp(2);
      if (k.text == "rgbf") c.c[3] = comp(3);
      if (k.text == "rgbt") c.c[4] = comp(3);
      if (k.text == "rgbft") {
        c.c[3] = comp(3);
        c.c[4] = comp(4);
      }
    } else if (p.kind == TokenKind::Word &&
               (p.text == "red" || p.text == "green" || p.text == "blue" ||
                p.text == "filter" || p.text == "transmit")) {
      const Token k = raw_next();
      const double v = to_float(parse_additive(), k);
      const int i = k.text == "red" ? 0 : k.text == "green" ? 1 : k.text == "blue" ? 2
                                      : k.text == "filter" ? 3 : 4;
      c.c[i] = v;
    } else if (!any && p.kind != TokenKind::Directive && starts_expression(p)) {
      const Token at = p;
      const Numeric e = parse_additive();
      if (e.color) {
        c = e;
      } else if (e.is_float()) {
        c.c.fill(e.c[0]);  // POV-Ray promotes a float to all five components
      } else if (e.size >= 3) {
        c.c = {e.c[0], e.c[1], e.c[2], e.size >= 4 ? e.c[3] : 0, e.size >= 5 ? e.c[4] : 0};
      } else {
        fail(at, "a colour needs at least 3 components");
      }
    } else {
      break;
    }
    any = true;
  }
  if (!any) {
    const Token& p = raw_peek();
    fail(p, "expected a colour after " + start.describe() + ", found " + p.describe());
  }
  return c;
}

Numeric Parser::parse_color_expression() {
  const Token start = peek();
  if (start.is("color") || start.is("colour")) next();
  return parse_color_body(start);
}

bool Parser::starts_color(const Token& t) const {
  return t.kind == TokenKind::Word && is_color_keyword(t.text);
}

bool Parser::starts_expression(const Token& t) {
  if (t.kind == TokenKind::Number) return true;
  if (t.kind == TokenKind::Symbol) {
    return t.text == "<" || t.text == "(" || t.text == "-" || t.text == "+" || t.text == "!";
  }
  if (t.kind != TokenKind::Word) return false;
  const std::string& w = t.text;
  if (w == "x" || w == "y" || w == "z" || w == "t" || w == "u" || w == "v" || w == "version" ||
      builtins_.count(w) || is_function(w) || is_color_keyword(w)) {
    return true;
  }
  const Value* v = find(w);
  return v && v->kind == Value::Kind::Numeric;
}

double Parser::to_float(const Numeric& n, const Token& at) const {
  if (!n.is_float()) {
    fail(at, std::string("expected a number, found a ") + (n.color ? "colour" : "vector"));
  }
  return n.c[0];
}

double Parser::parse_float() {
  const Token at = peek();
  const Numeric n = parse_expression(true);
  if (!n.is_float()) {
    fail(at, std::string("expected a number, found a ") + (n.color ? "colour" : "vector"));
  }
  return n.c[0];
}

Vec3 Parser::parse_vector() {
  const Numeric n = parse_expression(true);
  if (n.is_float()) return Vec3(n.c[0]);  // POV-Ray promotes a float to <f, f, f>
  return {n.c[0], n.c[1], n.c[2]};
}

Color Parser::parse_color() {
  const Numeric c = parse_color_expression();
  return {c.c[0], c.c[1], c.c[2]};
}

}  // namespace dispatcher::builtin
