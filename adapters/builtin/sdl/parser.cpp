// The token stream and the directives. Macros are in macros.cpp, expressions in
// expressions.cpp, scene syntax in scene_syntax.cpp, object_syntax.cpp, texture_syntax.cpp.
#include "adapters/builtin/sdl/parser.h"

#include "adapters/builtin/sdl/keywords.h"
#include "adapters/builtin/sdl/limits.h"
#include "adapters/builtin/sdl/parser_internal.h"
#include "adapters/engine.h"
#include "dispatcher/core/parallel.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <sstream>

namespace dispatcher::builtin {

using namespace parser_internal;

namespace {

// Directives that need a matching #end, for skipping over nested blocks.
bool opens_block(const std::string& d) {
  return d == "if" || d == "ifdef" || d == "ifndef" || d == "while" || d == "switch" ||
         d == "macro" || d == "for";
}

}  // namespace

Parser::Parser() {
  builtins_ = {{"clock", 0},
               {"frame_number", 1},
               {"image_width", 320},
               {"image_height", 240},
               {"pi", std::numbers::pi},
               {"true", 1},
               {"yes", 1},
               {"on", 1},
               {"false", 0},
               {"no", 0},
               {"off", 0},
               {"clock_delta", 0},
               {"initial_clock", 0},
               {"final_clock", 0},
               {"clock_on", 0}};
}

// ---------------------------------------------------------------------------------------------
// Entry points

Scene Parser::parse_file(const std::filesystem::path& file) {
  std::string text;
  if (!read_text(file, text)) {
    throw Error(file.string() + ":1:1: cannot read the scene file");
  }
  files_read_.push_back(file);
  std::filesystem::path dir = file.parent_path();
  if (dir.empty()) dir = ".";
  return run(std::make_shared<Tokenizer>(file.string(), std::move(text)), dir);
}

Scene Parser::parse_string(const std::string& text, const std::string& name,
                           const std::filesystem::path& directory) {
  return run(std::make_shared<Tokenizer>(name, text), directory);
}

// On a thread with a stack of its own: the nesting limit (limits.nesting) bounds the parser's
// recursion, and this keeps that within the stack whatever thread calls (measured: 256 levels
// of parentheses overflowed an 8 MiB stack under AddressSanitizer).
Scene Parser::run(std::shared_ptr<Tokenizer> tokenizer, const std::filesystem::path& directory) {
  Scene scene;
  run_with_stack(std::size_t(256) << 20,
                 [&] { scene = run_here(std::move(tokenizer), directory); });
  return scene;
}

Scene Parser::run_here(std::shared_ptr<Tokenizer> tokenizer,
                       const std::filesystem::path& directory) {
  inputs_.clear();
  conditionals_.clear();
  lookahead_.reset();
  injected_primary_.reset();
  globals_.clear();
  scene_ = Scene{};
  version_ = 3.7;
  version_given_ = false;
  default_texture_ = Texture{};
  tokens_ = 0;
  primitives_ = 0;
  triangles_ = 0;
  string_characters_ = 0;
  array_elements_ = 0;
  element_slots_.clear();
  nesting_ = 0;
  scene_directory_ = directory;
  inputs_.push_back(Input{std::move(tokenizer), directory, 0, {}, {}});
  for (;;) {
    Token t = next();
    if (t.kind == TokenKind::End) break;
    parse_scene_item(t);
  }
  for (const ObjectNode& o : scene_.objects) place_object_lights(o, Transform{});
  scene_.version = version_;
  scene_.version_given = version_given_;
  scene_.default_texture = default_texture_;
  return std::move(scene_);
}

const Value* Parser::lookup(const std::string& name) const { return find(name); }

// Innermost first: the macro or file being read, then those that called or included it
// (POV-Ray's dynamic scoping of #local), then the globals.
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
  if (++parser.nesting_ > parser.limits.nesting) {
    --parser.nesting_;
    parser.fail(at, fmt::format("nesting deeper than {} levels at {}", parser.limits.nesting,
                                at.describe()));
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
  const bool lower =
      std::none_of(unknown.begin(), unknown.end(), [](char c) { return c >= 'A' && c <= 'Z'; });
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

void Parser::fail_unsupported(const Token& at, const Value& v) const {
  const std::string where = v.where.prefix();
  fail(at, "'" + at.text + "' (declared at " + where.substr(0, where.size() - 2) +
               ") cannot be used: its declaration failed with: " + v.unsupported);
}

// ---------------------------------------------------------------------------------------------
// Token stream

void Parser::count_token(const Token& at) {
  if (++tokens_ > limits.tokens) {
    fail(at, fmt::format("the scene reads more than {} tokens (a runaway loop or macro?)",
                         limits.tokens));
  }
}

Token Parser::raw_next() {
  if (lookahead_) {
    Token t = std::move(*lookahead_);
    lookahead_.reset();
    return t;
  }
  for (;;) {
    Input& in = inputs_.back();
    Token t = in.tokenizer->next();
    if (t.kind != TokenKind::End) {
      count_token(t);
      return t;
    }
    if (conditionals_.size() > in.conditionals_at_start) {
      const Conditional& c = conditionals_.back();
      throw Error(c.opened.prefix() + "'#" + c.directive + "' has no matching '#end' before " +
                  (in.macro ? "the end of macro '" + in.macro->name + "'" : "the end of the file"));
    }
    if (inputs_.size() == 1) return t;
    inputs_.pop_back();  // end of an included file or macro body: continue in the caller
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
    if (t.kind == TokenKind::Word) {
      if (const Value* v = find_of_kind(t, Value::Kind::Macro)) {
        call_macro(t, v->macro);
        continue;
      }
      substitute_element(t);
    }
    return t;
  }
}

const Token& Parser::operator_peek() {
  for (;;) {
    const Token& t = raw_peek();
    const bool in_if = conditionals_.size() > inputs_.back().conditionals_at_start &&
                       conditionals_.back().type == Conditional::Type::If;
    if (t.kind != TokenKind::Directive || !in_if ||
        !(t.text == "else" || t.text == "elseif" || t.text == "end")) {
      return t;
    }
    const Token d = raw_next();
    directive(d);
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
    if (t.kind == TokenKind::Word) {
      if (const Value* v = find_of_kind(t, Value::Kind::Macro)) {
        const Token name = std::move(*lookahead_);
        lookahead_.reset();
        std::shared_ptr<const MacroDef> m = v->macro;
        call_macro(name, std::move(m));
        continue;
      }
      if (find_of_kind(t, Value::Kind::Array)) {
        Token name = std::move(*lookahead_);
        lookahead_.reset();
        substitute_element(name);  // reads `[i]...` when they follow, and nothing more
        lookahead_ = std::move(name);
      }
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
    throw Error(opened.prefix() + what + " has no matching '#end' before the end of the " +
                (inputs_.back().macro ? "macro" : "file"));
  }
  count_token(t);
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
    bool defined = find(name.text) != nullptr;
    // #ifdef(A[i]): whether the array's element has been given a value.
    if (const Value* v = find(name.text);
        v && v->kind == Value::Kind::Array && raw_peek().is("[")) {
      const std::shared_ptr<const ArrayData> a = v->array;
      defined = a->items[parse_subscripts(name, *a)] != nullptr;
    }
    expect_symbol(")", name);
    begin_if(d, n == "ifdef" ? defined : !defined);
  } else if (n == "else" || n == "elseif") {
    const bool open = conditionals_.size() > inputs_.back().conditionals_at_start;
    if (open && conditionals_.back().type == Conditional::Type::Switch && n == "else") {
      return;  // falling through from a #case into the #else of a #switch
    }
    // Reached at the end of a branch that was taken: skip the rest of the #if.
    if (!open || conditionals_.back().type != Conditional::Type::If) {
      fail(d, "'#" + n + "' without an open '#if'");
    }
    conditionals_.pop_back();
    skip_to_end(d);
  } else if (n == "end") {
    end_directive(d);
  } else if (n == "while") {
    begin_while(d, inputs_.size() - 1, inputs_.back().tokenizer->position());
  } else if (n == "for") {
    begin_for(d);
  } else if (n == "switch") {
    begin_switch(d);
  } else if (n == "case" || n == "range") {
    // Reached while reading a matching case: C-like fall through into the next one.
    if (conditionals_.size() <= inputs_.back().conditionals_at_start ||
        conditionals_.back().type != Conditional::Type::Switch) {
      fail(d, "'#" + n + "' outside a '#switch'");
    }
    case_matches(d, 0);  // read its (value) and go on
  } else if (n == "break") {
    // Leaves the innermost #switch or loop, and any #if it is inside.
    for (;;) {
      if (conditionals_.size() <= inputs_.back().conditionals_at_start) {
        fail(d, "'#break' outside a '#switch' or loop");
      }
      const Conditional c = conditionals_.back();
      conditionals_.pop_back();
      Token opened;
      opened.kind = TokenKind::Directive;
      opened.text = c.directive;
      opened.loc = c.opened;
      skip_to_end(opened);
      if (c.type != Conditional::Type::If) break;
    }
  } else if (n == "version") {
    version_ = to_float(parse_expression(), d);
    version_given_ = true;
    if (raw_peek().is(";")) raw_next();
  } else if (n == "debug" || n == "warning") {
    parse_string_expression();  // messages are not shown
  } else if (n == "error") {
    fail(d, "#error: " + parse_string_expression());
  } else if (n == "macro") {
    define_macro(d);
  } else if (n == "default") {
    default_directive(d);
  } else if (n == "fopen") {
    open_file(d);
  } else if (n == "write") {
    write_file(d);
  } else if (n == "fclose") {
    const Token name = next();
    if (!find_of_kind(name, Value::Kind::File))
      fail(name, "'#fclose' needs a file #fopen opened, found " + name.describe());
  } else if (n == "read") {
    fail(d, std::string("'#read'") + outside_subset() +
                ": a scene reads no files but its includes and images");
  } else {
    fail(d, "unknown directive '#" + n + "'");
  }
}

// An #include candidate's text, from the in-memory file set when there is one, else from disk:
// false when it is not there, an error when it is there but cannot be read.
bool Parser::read_include(const Token& d, const std::filesystem::path& candidate,
                          std::string& text) const {
  if (files) {
    const auto it = files->find(candidate.lexically_normal());
    if (it == files->end()) return false;
    text = it->second;
    return true;
  }
  std::error_code ec;
  if (!std::filesystem::is_regular_file(candidate, ec)) return false;
  if (!read_text(candidate, text))
    fail(d, fmt::format("cannot read include file \"{}\"", candidate.string()));
  return true;
}

std::vector<std::filesystem::path> Parser::search_dirs() const {
  std::vector<std::filesystem::path> dirs{inputs_.back().directory, scene_directory_};
  dirs.insert(dirs.end(), include_paths.begin(), include_paths.end());
  return dirs;
}

void Parser::include(const Token& d) {
  const std::string name = parse_string_expression();
  const std::filesystem::path p(name);
  std::vector<std::filesystem::path> candidates;
  if (p.is_absolute()) {
    candidates.push_back(p);
  } else {
    for (const auto& dir : search_dirs()) candidates.push_back(dir / p);
  }
  for (const auto& c : candidates) {
    std::string text;
    if (!read_include(d, c, text)) continue;
    std::size_t depth = 0;
    for (const Input& in : inputs_) depth += in.macro ? 0 : 1;
    if (depth >= limits.include_depth) {
      fail(d, fmt::format("'#include \"{}\"' is nested more than {} files deep (does a file "
                          "include itself?)",
                          name, limits.include_depth));
    }
    files_read_.push_back(c);
    std::filesystem::path dir = c.parent_path();
    if (dir.empty()) dir = ".";
    inputs_.push_back(
        Input{std::make_shared<Tokenizer>(c.lexically_normal().string(), std::move(text)),
              dir,
              conditionals_.size(),
              {},
              {}});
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

void Parser::set_variable(const std::string& name, Value v, bool local, std::size_t scope) {
  // #local makes or changes the scope's own (the current macro's or file's), but for a
  // parameter that was passed a lone identifier: that changes the caller's identifier, as
  // #declare does (POV-Ray's language/macros/macro4.pov).
  if (local) {
    auto& locals = inputs_[std::min(scope, inputs_.size() - 1)].locals;
    auto own = locals.find(name);
    if (own == locals.end() || own->second.alias_of.empty()) {
      locals[name] = std::move(v);
      return;
    }
  }
  // #declare of a name that is a parameter or #local of an enclosing macro or file changes
  // that one, as in POV-Ray; otherwise it is global.
  for (auto it = inputs_.rbegin(); it != inputs_.rend(); ++it) {
    auto f = it->locals.find(name);
    if (f != it->locals.end()) {
      const std::string target = f->second.alias_of;
      const long scope = f->second.alias_scope;
      v.alias_of = target;
      v.alias_scope = scope;
      f->second = v;
      // The parameter stands for the caller's identifier (which may be a parameter itself):
      // change those as well, down the chain.
      std::string next_name = target;
      long next_scope = scope;
      while (!next_name.empty()) {
        Value original = f->second;
        if (next_scope >= 0 && next_scope < static_cast<long>(inputs_.size())) {
          auto g = inputs_[next_scope].locals.find(next_name);
          if (g != inputs_[next_scope].locals.end()) {
            original.alias_of = g->second.alias_of;
            original.alias_scope = g->second.alias_scope;
            next_name = original.alias_of;
            next_scope = original.alias_scope;
            g->second = std::move(original);
            continue;
          }
        }
        original.alias_of.clear();
        original.alias_scope = -1;
        globals_[next_name] = std::move(original);
        break;
      }
      return;
    }
  }
  globals_[name] = std::move(v);
}

void Parser::declare(const Token& d, bool local) {
  Token name = raw_next();
  // #declare deprecated [once] "message" Name = ... (POV-Ray 3.7): the warning is not shown.
  if (name.is("deprecated")) {
    name = raw_next();
    if (name.is("once")) name = raw_next();
    if (name.kind == TokenKind::String) name = raw_next();
  }
  if (name.kind != TokenKind::Word) {
    fail(name, "expected an identifier after '#" + d.text + "', found " + name.describe());
  }
  if (is_povray_keyword(name.text)) {
    fail(name, "cannot #" + d.text + " '" + name.text + "': it is a POV-Ray keyword");
  }
  if (raw_peek().is("[")) {
    assign_element(d, name);
    end_of_declaration();
    return;
  }
  const Token eq = next();
  if (!eq.is("=")) {
    fail(eq, "expected '=' after '#" + d.text + " " + name.text + "', found " + eq.describe());
  }
  // Include files such as textures.inc declare much that is outside the subset. Such a
  // declaration is kept as an error that is raised where (if ever) the name is used.
  // Only in included files: a scene's own declarations fail where they are.
  const std::size_t input = inputs_.size() - 1;
  const Tokenizer::Position at = inputs_.back().tokenizer->position();
  const std::size_t conditionals = conditionals_.size();
  const bool clean = !lookahead_ && input > 0 && !inputs_.back().macro;
  Value v;
  try {
    v = declared_value(d, name);
  } catch (const Error& e) {
    const std::string what = e.what();
    if (!clean || what.find(outside_subset()) == std::string::npos || inputs_.size() <= input)
      throw;
    inputs_.resize(input + 1);
    conditionals_.resize(conditionals);
    lookahead_.reset();
    injected_primary_.reset();
    inputs_.back().tokenizer->restore(at);
    skip_value(name);
    v = Value{};
    v.kind = Value::Kind::Unsupported;
    v.unsupported = what;
  }
  v.where = name.loc;
  check_tree(name, v);
  // A #local belongs to the scope it was written in, even when its value was a macro's
  // result and the macro's own input is still open (its body ends in the value's ';').
  set_variable(name.text, std::move(v), local, input);
  end_of_declaration();
}

// #fopen Name "file" write|append: a handle whose #write output is evaluated (so its errors
// are found) and discarded; a scene is untrusted input and never writes files. Reading is
// outside the subset.
void Parser::open_file(const Token& d) {
  const Token name = raw_next();
  if (name.kind != TokenKind::Word || is_povray_keyword(name.text))
    fail(name, "expected a file identifier after '#fopen', found " + name.describe());
  parse_string_expression();
  const Token mode = next();
  if (mode.is("read")) fail(mode, std::string("'#fopen ... read'") + outside_subset());
  if (!mode.is("write") && !mode.is("append"))
    fail(mode, "expected 'read', 'write' or 'append' after the file name of " + d.describe() +
                   ", found " + mode.describe());
  Value v;
  v.kind = Value::Kind::File;
  v.where = name.loc;
  set_variable(name.text, std::move(v), false);
}

// #write(Handle, items): strings and numbers, read and discarded.
void Parser::write_file(const Token& d) {
  expect_symbol("(", d);
  const Token handle = next();
  if (!find_of_kind(handle, Value::Kind::File))
    fail(handle, "'#write' needs a file #fopen opened, found " + handle.describe());
  if (!scene_.wrote) scene_.wrote = d.loc;
  for (;;) {
    if (peek().is(",")) next();
    if (peek().is(")")) {
      next();
      return;
    }
    if (starts_string(peek()))
      parse_string_expression();
    else
      parse_expression();
  }
}

void Parser::end_of_declaration() {
  // The optional ';'. A value ending a macro body or an #if branch leaves their closing
  // directives ahead of it: those run now (the value is already stored, so a loop that
  // #end restarts sees it); any other directive starts a new statement.
  for (;;) {
    const Token& t = raw_peek();
    if (t.is(";")) {
      raw_next();
      return;
    }
    if (t.kind != TokenKind::Directive ||
        !(t.text == "end" || t.text == "else" || t.text == "elseif" || t.text == "break")) {
      return;
    }
    const Token d = raw_next();
    directive(d);
  }
}

// Skips a declaration's value without reading it: a keyword and its { ... } block (and any
// further blocks of a colour list), or an expression up to ';'.
void Parser::skip_value(const Token& first) {
  int depth = 0;
  for (;;) {
    const Token& p = raw_peek();
    if (p.kind == TokenKind::End) fail(first, "unterminated declaration of '" + first.text + "'");
    if (depth == 0 && (p.is(";") || p.kind == TokenKind::Directive)) return;
    const Token t = raw_next();
    if (t.is("{")) {
      ++depth;
    } else if (t.is("}") && --depth == 0) {
      // A layered texture is several texture { } blocks in a row.
      if (!raw_peek().is("texture")) return;
    }
  }
}

namespace parser_internal {

bool read_text(const std::filesystem::path& p, std::string& out) {
  std::ifstream in(p, std::ios::binary);
  if (!in) return false;
  std::ostringstream s;
  s << in.rdbuf();
  out = s.str();
  return true;
}

namespace {
void add(TreeSize& to, const TreeSize& child) {
  to.nodes += child.nodes;
  to.objects += child.objects;
  to.depth = std::max(to.depth, child.depth + 1);
}
}  // namespace

TreeSize tree_size(const Pigment& p) {
  TreeSize s{1, 0, 0};
  for (const Pigment& c : p.checker) add(s, tree_size(c));
  for (const PigmentMapEntry& e : p.pigment_map) add(s, tree_size(e.pigment));
  return s;
}

TreeSize tree_size(const Texture& t) {
  TreeSize s = tree_size(t.pigment);
  if (t.normal) {
    TreeSize n = tree_size(t.normal->pattern);
    for (const NormalMapEntry& e : t.normal->normal_map) add(n, tree_size(e.normal.pattern));
    s.nodes += n.nodes, s.depth = std::max(s.depth, n.depth);  // beside the pigment
  }
  for (const Texture& layer : t.under) {
    const TreeSize l = tree_size(layer);
    s.nodes += l.nodes, s.depth = std::max(s.depth, l.depth);  // layers lie beside each other
  }
  for (const TextureMapEntry& e : t.map) {
    const TreeSize l = tree_size(e.texture);
    s.nodes += l.nodes, s.depth = std::max(s.depth, l.depth + 1);  // under the pattern
  }
  return s;
}

TreeSize tree_size(const ObjectNode& o) {
  TreeSize s{1, 1, 0};
  if (o.texture) add(s, tree_size(*o.texture));
  for (const ObjectNode& c : o.children) add(s, tree_size(c));
  return s;
}

TreeSize tree_size(const Value& v) {
  switch (v.kind) {
    case Value::Kind::Object:
      return v.object ? tree_size(*v.object) : TreeSize{};
    case Value::Kind::Pigment:
      return tree_size(v.pigment);
    case Value::Kind::Normal:
      return tree_size(v.normal.pattern);
    case Value::Kind::Texture:
      return tree_size(v.texture);
    case Value::Kind::Array: {
      TreeSize s{1, 0, 0};
      if (v.array)
        for (const auto& e : v.array->items)
          if (e) add(s, tree_size(*e));
      return s;
    }
    case Value::Kind::SkySphere: {
      TreeSize s{1, 0, 0};
      for (const Pigment& p : v.sky.pigments) add(s, tree_size(p));
      return s;
    }
    default:
      return {1, 0, 0};
  }
}

}  // namespace parser_internal

// Every tree is built from text (bounded by the tokens and the nesting) and from copies of
// declared values: bounding those bounds every tree, and the recursion over it.
void Parser::check_tree(const Token& at, const Value& v) const {
  const TreeSize s = tree_size(v);
  if (s.nodes > limits.value_nodes)
    fail(at, fmt::format("'{}' holds more than {} shapes and patterns (the limit; does it copy "
                         "itself?)",
                         at.text, limits.value_nodes));
  if (s.depth > limits.nesting)
    fail(at, fmt::format("'{}' is nested deeper than {} levels (does it copy itself?)", at.text,
                         limits.nesting));
}

// array[N][M]... [{ {a, b, ...}, ... }]: POV-Ray 3.7's arrays, of fixed sizes, of any values.
Value Parser::parse_array(const Token& keyword) {
  auto a = std::make_shared<ArrayData>();
  long long count = 1;
  // raw_peek: a directive after `array[N]` belongs to what follows the declaration.
  while (raw_peek().is("[")) {
    const Token open = next();
    const Token at = peek();
    const double n = parse_float();
    expect_symbol("]", open);
    if (!(n >= 1) || n * double(count) > double(limits.array_elements - array_elements_))
      fail(at, fmt::format("an array size of {} (sizes are at least 1, and all arrays together "
                           "hold at most {} elements)",
                           n, limits.array_elements));
    a->sizes.push_back(static_cast<int>(n));
    count *= a->sizes.back();
  }
  if (a->sizes.empty()) fail(keyword, "expected '[' and a size after 'array'");
  array_elements_ += count;
  a->items.resize(static_cast<std::size_t>(count));
  if (raw_peek().is("{")) {
    // One brace level per dimension, the elements in row-major order.
    std::size_t at = 0;
    auto fill = [&](auto& self, std::size_t dim) -> void {
      const Token open = next();
      if (!open.is("{"))
        fail(open, "expected '{' in the initializer of an array, found " + open.describe());
      for (int k = 0; k < a->sizes[dim]; ++k) {
        if (k > 0) skip_comma();
        if (peek().is("}"))
          fail(peek(), fmt::format("this array initializer has {} of the {} elements its size "
                                   "says",
                                   k, a->sizes[dim]));
        if (dim + 1 < a->sizes.size()) {
          self(self, dim + 1);
        } else {
          Value e = declared_value(keyword, keyword);
          e.where = open.loc;
          a->items[at++] = std::make_shared<const Value>(std::move(e));
        }
      }
      skip_comma();
      expect_symbol("}", open);
    };
    fill(fill, 0);
  }
  Value v;
  v.kind = Value::Kind::Array;
  v.array = std::move(a);
  return v;
}

std::size_t Parser::parse_subscripts(const Token& name, const ArrayData& a) {
  std::size_t index = 0;
  for (std::size_t d = 0; d < a.sizes.size(); ++d) {
    const Token open = raw_next();
    if (!open.is("["))
      fail(open, fmt::format("'{}' has {} dimensions: expected '[' for the next index, found {}",
                             name.text, a.sizes.size(), open.describe()));
    const Token at = peek();
    const double i = parse_float();
    expect_symbol("]", open);
    if (!(i >= 0 && i < a.sizes[d]))
      fail(at,
           fmt::format("index {} of '{}' is out of range (0 to {})", i, name.text, a.sizes[d] - 1));
    index = index * std::size_t(a.sizes[d]) + static_cast<std::size_t>(i);
  }
  return index;
}

void Parser::substitute_element(Token& t) {
  const Value* v = find(t.text);
  if (!v || v->kind != Value::Kind::Array || lookahead_ || !inputs_.back().tokenizer->next_is('['))
    return;
  const std::shared_ptr<const ArrayData> a = v->array;  // alive while the indices are read
  const std::size_t i = parse_subscripts(t, *a);
  std::string shown = t.text;  // "A[1][2]": no identifier can be spelt so
  for (std::size_t d = a->sizes.size(), k = i; d-- > 0; k /= std::size_t(a->sizes[d]))
    shown.insert(t.text.size(), fmt::format("[{}]", k % std::size_t(a->sizes[d])));
  if (!a->items[i]) fail(t, fmt::format("'{}' is used before it was given a value", shown));
  // A few hidden variables at a time: an element is read as soon as its token is.
  if (element_slots_.size() >= 8) {
    globals_.erase(element_slots_.front());
    element_slots_.erase(element_slots_.begin());
  }
  globals_[shown] = *a->items[i];
  element_slots_.push_back(shown);
  t.text = shown;
}

void Parser::assign_element(const Token& d, const Token& name) {
  Value* var = const_cast<Value*>(find(name.text));
  if (!var || var->kind != Value::Kind::Array)
    fail(name, fmt::format("'{}' is not an array: '#{} {}[...] = ...' needs one declared "
                           "with 'array[N]'",
                           name.text, d.text, name.text));
  // Copies share their elements until one is written; a macro's parameter is the caller's.
  if (var->array.use_count() > 1 && var->alias_of.empty())
    var->array = std::make_shared<ArrayData>(*var->array);
  const std::shared_ptr<ArrayData> a = var->array;
  const std::size_t i = parse_subscripts(name, *a);
  const Token eq = next();
  if (!eq.is("="))
    fail(eq, "expected '=' after '#" + d.text + " " + name.text + "[...]', found " + eq.describe());
  Value v = declared_value(d, name);
  v.where = name.loc;
  v.alias_of.clear();
  v.alias_scope = -1;
  check_tree(name, v);
  a->items[i] = std::make_shared<const Value>(std::move(v));
}

Value Parser::declared_value(const Token& d, const Token& name) {
  Value v;
  const Token t = peek();
  const Value* existing = t.kind == TokenKind::Word ? find(t.text) : nullptr;
  if (is_object_keyword(t)) {
    v.kind = Value::Kind::Object;
    v.object = std::make_shared<ObjectNode>(parse_object(next()));
  } else if (t.is("light_source")) {
    // A declared light is an object: `object { L }` and `light_source { L }` place it.
    v.kind = Value::Kind::Object;
    v.object = std::make_shared<ObjectNode>(parse_light_node(next()));
  } else if (t.is("pigment")) {
    v.kind = Value::Kind::Pigment;
    v.pigment = default_texture_.pigment;
    parse_pigment(v.pigment, next());
  } else if (t.is("normal")) {
    v.kind = Value::Kind::Normal;
    parse_normal(v.normal, next());
  } else if (t.is("finish")) {
    v.kind = Value::Kind::Finish;
    v.finish = default_texture_.finish;
    parse_finish(v.finish, next());
  } else if (t.is("texture")) {
    v.kind = Value::Kind::Texture;
    v.texture = default_texture_;
    parse_texture(v.texture, next());
    // A layered texture: more texture { } blocks, each on top of the ones before. raw_peek:
    // a directive after the value belongs to what follows the declaration.
    while (raw_peek().is("texture")) {
      const Token at = next();
      Texture top = default_texture_;
      parse_texture(top, at);
      layer_texture(top, std::move(v.texture), at);
      v.texture = std::move(top);
    }
  } else if (t.is("interior")) {
    v.kind = Value::Kind::Interior;
    parse_interior(v.interior, next());
  } else if (t.is("media")) {
    v.kind = Value::Kind::Media;
    parse_media(v.media, next());
  } else if (t.is("density")) {
    v.kind = Value::Kind::Density;
    parse_density(v.pigment, next());
  } else if (t.is("camera")) {
    v.kind = Value::Kind::Camera;
    parse_camera(v.camera, next());
  } else if (t.is("transform")) {
    v.kind = Value::Kind::Transform;
    parse_transform_block(v.transform, next());
  } else if (t.is("color_map") || t.is("colour_map")) {
    v.kind = Value::Kind::ColorMap;
    parse_color_map(v.color_map, next());
  } else if (t.is("sky_sphere")) {
    v.kind = Value::Kind::SkySphere;
    parse_sky_sphere(next(), &v.sky);
  } else if (t.is("array")) {
    v = parse_array(next());
  } else if (t.is("material")) {
    v.kind = Value::Kind::Material;
    parse_material(v.material, next());
  } else if (t.is("function")) {
    v.kind = Value::Kind::Function;
    v.function = parse_function_block(next());
  } else if (existing && existing->kind == Value::Kind::Unsupported) {
    fail_unsupported(t, *existing);
  } else if (existing && existing->kind == Value::Kind::Function) {
    // #declare G = F copies the function; #declare A = F(1, 2, 3) + 1 is a number.
    const Token id = next();
    const std::shared_ptr<const Function> f = existing->function;
    if (peek().is("(")) {
      v.kind = Value::Kind::Numeric;
      injected_primary_ = call_declared_function(id, *f);
      v.numeric = parse_expression();
    } else {
      v.kind = Value::Kind::Function;
      v.function = f;
    }
  } else if (existing && existing->kind != Value::Kind::Numeric &&
             existing->kind != Value::Kind::String) {
    v = *existing;  // #declare A = B, for objects, pigments, ...
    v.alias_of.clear();
    v.alias_scope = -1;
    next();
  } else if (starts_string(t)) {
    v.kind = Value::Kind::String;
    v.string = parse_string_expression();
  } else if (t.kind == TokenKind::Word && is_povray_keyword(t.text) && !starts_expression(t)) {
    unexpected(next(), "as the value of '#" + d.text + " " + name.text + "'");
  } else {
    v.kind = Value::Kind::Numeric;
    v.numeric = parse_expression();
  }
  return v;
}

void Parser::begin_if(const Token& d, bool condition) {
  if (condition) {
    Conditional c;
    c.opened = d.loc;
    c.directive = d.text;
    conditionals_.push_back(c);
  } else {
    skip_false_branch(d);
  }
}

// Reads past tokens up to the next directive of the block `opened` itself, outside any block
// nested in it: its #end, or an #else / #elseif, and with `cases` a #case / #range (#switch).
Token Parser::next_branch_directive(const Token& opened, bool cases) {
  int depth = 0;
  for (;;) {
    const Token t = skip_token(opened.loc, opened.describe());
    if (t.kind != TokenKind::Directive) continue;
    if (opens_block(t.text)) {
      ++depth;
    } else if (t.text == "end") {
      if (depth == 0) return t;
      --depth;
    } else if (depth == 0 && (t.text == "else" || t.text == "elseif" ||
                              (cases && (t.text == "case" || t.text == "range")))) {
      return t;
    }
  }
}

// Skips an #if branch that is not taken, stopping after the #else or the #elseif whose
// condition holds (its branch is then read normally) or after the matching #end.
void Parser::skip_false_branch(const Token& opened) {
  for (;;) {
    const Token t = next_branch_directive(opened);
    if (t.text == "end") return;
    if (t.text == "else" || parse_condition(t)) {
      Conditional c;
      c.opened = opened.loc;
      c.directive = opened.text;
      conditionals_.push_back(c);
      return;
    }
  }
}

// Skips to the #end matching `opened` (the rest of an #if, a false #while, a macro body) and
// returns that #end.
Token Parser::skip_to_end(const Token& opened) {
  for (;;) {
    const Token t = next_branch_directive(opened);
    if (t.text == "end") return t;
  }
}

void Parser::end_directive(const Token& d) {
  if (conditionals_.size() <= inputs_.back().conditionals_at_start) {
    fail(d, "'#end' without an open '#if', '#while', '#for' or '#switch'");
  }
  Conditional c = conditionals_.back();
  conditionals_.pop_back();
  if (!c.is_while()) return;
  Token opened;
  opened.kind = TokenKind::Directive;
  opened.text = c.directive;
  opened.loc = c.opened;
  if (++c.iterations >= limits.loop_iterations) {
    fail(opened, fmt::format("'#{}' loop ran {} times (the limit; is its condition ever false?)",
                             c.directive, limits.loop_iterations));
  }
  if (c.type == Conditional::Type::For) {
    const Value* v = find(c.variable);
    if (!v || v->kind != Value::Kind::Numeric || !v->numeric.is_float()) {
      fail(opened, "the '#for' loop variable '" + c.variable + "' is no longer a number");
    }
    Value next_value = *v;
    next_value.numeric.c[0] += c.step;
    const double x = next_value.numeric.c[0];
    set_variable(c.variable, next_value, false);  // where begin_for put it
    const bool again = c.step > 0 ? x <= c.end + kEpsilon : x >= c.end - kEpsilon;
    if (again) {
      lookahead_.reset();
      inputs_[c.input].tokenizer->restore(c.condition);
      conditionals_.push_back(c);
    }
    return;
  }
  // #while: re-read the condition from where it starts.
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
    Conditional c;
    c.type = Conditional::Type::While;
    c.opened = d.loc;
    c.directive = "while";
    c.input = input;
    c.condition = at;
    conditionals_.push_back(c);
  } else {
    skip_to_end(d);
  }
}

// #for (Identifier, Start, End [, Step]): #local Identifier = Start, then the body while
// Identifier <= End (>= for a negative step), adding Step after each pass.
void Parser::begin_for(const Token& d) {
  expect_symbol("(", d);
  const Token name = raw_next();
  if (name.kind != TokenKind::Word || is_povray_keyword(name.text)) {
    fail(name, "expected the loop variable's name after '#for (', found " + name.describe());
  }
  expect_symbol(",", name);
  const double start = parse_float();
  expect_symbol(",", name);
  const double end = parse_float();
  double step = 1;
  if (peek().is(",")) {
    next();
    const Token at = peek();
    step = parse_float();
    if (step == 0) fail(at, "a '#for' step of 0 never ends the loop");
  }
  // The body starts after ')': do not let a lookahead token read past it.
  const Token close = raw_next();
  if (!close.is(")"))
    fail(close, "expected ')' after the '#for' values, found " + close.describe());
  Value v;
  v.numeric.c[0] = start;
  v.where = name.loc;
  set_variable(name.text, v, true);
  if (step > 0 ? start > end + kEpsilon : start < end - kEpsilon) {
    skip_to_end(d);
    return;
  }
  Conditional c;
  c.type = Conditional::Type::For;
  c.opened = d.loc;
  c.directive = "for";
  c.input = inputs_.size() - 1;
  c.condition = inputs_.back().tokenizer->position();
  c.variable = name.text;
  c.end = end;
  c.step = step;
  conditionals_.push_back(c);
}

// #switch (value): reads the first #case (v) / #range (lo, hi) that matches, or #else; from
// there on reading goes on until #break (which skips to the #end) or #end.
void Parser::begin_switch(const Token& d) {
  expect_symbol("(", d);
  const double value = parse_float();
  const Token close = raw_next();
  if (!close.is(")"))
    fail(close, "expected ')' after the '#switch' value, found " + close.describe());
  Conditional c;
  c.type = Conditional::Type::Switch;
  c.opened = d.loc;
  c.directive = "switch";
  conditionals_.push_back(c);
  skip_to_case(d, value);
}

bool Parser::case_matches(const Token& d, double value) {
  expect_symbol("(", d);
  bool match = false;
  if (d.text == "case") {
    match = std::abs(parse_float() - value) < kEpsilon;
  } else {
    const double lo = parse_float();
    expect_symbol(",", d);
    const double hi = parse_float();
    match = value >= lo && value <= hi;
  }
  const Token close = raw_next();
  if (!close.is(")"))
    fail(close, "expected ')' after '#" + d.text + "', found " + close.describe());
  return match;
}

void Parser::skip_to_case(const Token& opened, double value) {
  for (;;) {
    const Token t = next_branch_directive(opened, true);
    if (t.text == "end") {
      conditionals_.pop_back();
      return;
    }
    if (t.text == "else") return;
    if (t.text != "elseif" && case_matches(t, value)) return;  // #case or #range
  }
}

// #default { texture {...} } / { pigment {...} } / { finish {...} }: what textures start from.
void Parser::default_directive(const Token& d) {
  expect_symbol("{", d);
  for (;;) {
    const Token t = next();
    if (t.kind == TokenKind::End) unterminated(d);
    if (t.is("}")) return;
    if (t.is("texture")) {
      Texture tex = default_texture_;
      parse_texture(tex, t);
      default_texture_ = tex;
    } else if (t.is("pigment")) {
      parse_pigment(default_texture_.pigment, t);
    } else if (t.is("finish")) {
      parse_finish(default_texture_.finish, t);
    } else if (t.is("normal")) {
      if (!default_texture_.normal) default_texture_.normal = Normal{};
      // POV-Ray's #default normal may be only a bump_size, for the normals that follow.
      plain_normal_ = true;
      parse_normal(*default_texture_.normal, t);
      plain_normal_ = false;
    } else {
      unexpected(t, "in '#default'");
    }
  }
}

bool Parser::parse_condition(const Token& d) {
  const Numeric v = parse_expression();
  if (!v.is_float()) fail(d, d.describe() + " needs a number as its condition, not a vector");
  return std::abs(v.c[0]) > kEpsilon;
}

std::string Parser::parse_string_expression() {
  const Token t = next();
  std::string s;
  if (t.kind == TokenKind::String) {
    s = t.text;
  } else if (t.is("concat")) {
    expect_symbol("(", t);
    s = parse_string_expression();
    while (peek().is(",")) {
      next();
      s += parse_string_expression();
      if (s.size() > limits.string_length) {
        fail(t, fmt::format("a string longer than {} characters", limits.string_length));
      }
    }
    expect_symbol(")", t);
  } else if (t.is("str")) {
    expect_symbol("(", t);
    const double v = parse_float();
    skip_comma();
    const int width = clamp_to_int(parse_float(), 0, 64);
    skip_comma();
    int precision = clamp_to_int(parse_float(), -1, 32);
    expect_symbol(")", t);
    if (precision < 0) precision = 6;
    char buf[128];
    std::snprintf(buf, sizeof buf, "%*.*f", width, precision, v);
    s = buf;
  } else if (t.is("chr")) {
    expect_symbol("(", t);
    const Token at = peek();
    const double v = parse_float();
    expect_symbol(")", t);
    if (!(v >= 0 && v < 256)) fail(at, "'chr' takes a character code from 0 to 255");
    s = std::string(1, static_cast<char>(static_cast<int>(v)));
  } else if (t.is("substr")) {
    // substr(S, P, L): L characters from position P (1 is the first), all inside S.
    expect_symbol("(", t);
    const std::string whole = parse_string_expression();
    expect_symbol(",", t);
    const Token at = peek();
    const double p = parse_float();
    expect_symbol(",", t);
    const double l = parse_float();
    expect_symbol(")", t);
    if (!(p >= 1 && l >= 0 && p - 1 + l <= double(whole.size())))
      fail(at,
           fmt::format("substr({}, {}): outside the string's {} characters", p, l, whole.size()));
    s = whole.substr(static_cast<std::size_t>(p) - 1, static_cast<std::size_t>(l));
  } else if (t.is("strupr") || t.is("strlwr")) {
    expect_symbol("(", t);
    s = parse_string_expression();
    expect_symbol(")", t);
    for (char& c : s)
      c = static_cast<char>(t.is("strupr") ? std::toupper(static_cast<unsigned char>(c))
                                           : std::tolower(static_cast<unsigned char>(c)));
  } else if (const Value* v = find_of_kind(t, Value::Kind::String)) {
    s = v->string;
  } else if (t.kind == TokenKind::Word && is_povray_keyword(t.text)) {
    fail(t, "'" + t.text + "' in a string expression" + outside_subset());
  } else {
    fail(t, "expected a string, found " + t.describe());
  }
  if ((string_characters_ += static_cast<long long>(s.size())) > limits.string_characters) {
    fail(t, fmt::format("the scene's string expressions make more than {} characters in all (the "
                        "limit; a runaway loop or macro?)",
                        limits.string_characters));
  }
  return s;
}

}  // namespace dispatcher::builtin
