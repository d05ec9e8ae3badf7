// #macro definitions and calls. A definition records where its body is in the file; a call
// binds the arguments as the body's #local identifiers and reads the body like an included
// file, so a macro may stand for any run of tokens: a number, a colour, an object, several
// objects, directives.
#include "adapters/builtin/sdl/keywords.h"
#include "adapters/builtin/sdl/limits.h"
#include "adapters/builtin/sdl/parser.h"
#include "adapters/builtin/sdl/parser_internal.h"
#include "adapters/engine.h"

#include <fmt/format.h>

#include <algorithm>

namespace dispatcher::builtin {

using namespace parser_internal;

void Parser::define_macro(const Token& d) {
  const Token name = raw_next();
  if (name.kind != TokenKind::Word) {
    fail(name, "expected a macro name after '#macro', found " + name.describe());
  }
  if (is_povray_keyword(name.text)) {
    fail(name, "cannot use '" + name.text + "' as a macro name: it is a POV-Ray keyword");
  }
  auto m = std::make_shared<MacroDef>();
  m->name = name.text;
  // The parameter list is read raw: nothing in it is expanded.
  const Token open = raw_next();
  if (!open.is("("))
    fail(open, "expected '(' after '#macro " + name.text + "', found " + open.describe());
  for (;;) {
    const Token p = raw_next();
    if (p.is(")") && m->parameters.empty()) break;
    if (p.kind != TokenKind::Word || is_povray_keyword(p.text)) {
      fail(p, "expected a parameter name in '#macro " + name.text + "', found " + p.describe());
    }
    if (std::find(m->parameters.begin(), m->parameters.end(), p.text) != m->parameters.end()) {
      fail(p, "parameter '" + p.text + "' appears twice in '#macro " + name.text + "'");
    }
    m->parameters.push_back(p.text);
    const Token sep = raw_next();
    if (sep.is(")")) break;
    if (!sep.is(","))
      fail(sep, "expected ',' or ')' in '#macro " + name.text + "', found " + sep.describe());
  }
  const Input& in = inputs_.back();
  m->source = in.tokenizer;
  m->body = in.tokenizer->position();
  m->directory = in.directory;
  m->body_end = skip_to_end(d).offset;
  Value v;
  v.kind = Value::Kind::Macro;
  v.macro = std::move(m);
  v.where = name.loc;
  globals_[name.text] = std::move(v);  // macros are global, wherever they are defined
}

void Parser::call_macro(const Token& name, std::shared_ptr<const MacroDef> macro) {
  const MacroDef& m = *macro;
  std::size_t depth = 0;
  for (const Input& in : inputs_) depth += in.macro ? 1 : 0;
  if (depth >= limits.macro_depth) {
    fail(name,
         fmt::format("macro calls nested more than {} deep (does '{}' call itself without end?)",
                     limits.macro_depth, m.name));
  }
  const NestingGuard guard(*this, name);
  const Token open = next();
  if (!open.is("(")) {
    fail(open, "expected '(' after macro '" + m.name + "', found " + open.describe());
  }
  std::map<std::string, Value> locals;
  for (std::size_t i = 0; i < m.parameters.size(); ++i) {
    const Token t = peek();
    if (t.is(")")) {
      fail(t, fmt::format("macro '{}' takes {} argument{}, got {}", m.name, m.parameters.size(),
                          m.parameters.size() == 1 ? "" : "s", i));
    }
    // Anything a #declare can hold: a number, colour or string expression, an identifier, or
    // a pigment { }, texture { }, object, ... block.
    const long long before = tokens_;
    Value v = declared_value(name, name);
    check_tree(t, v);
    // A bare identifier is passed by reference: find where it lives.
    if (t.kind == TokenKind::Word && tokens_ - before <= 1 && (peek().is(",") || peek().is(")"))) {
      long scope = -1;
      for (long k = static_cast<long>(inputs_.size()) - 1; k >= 0; --k) {
        if (inputs_[k].locals.count(t.text)) {
          scope = k;
          break;
        }
      }
      if (scope >= 0 || globals_.count(t.text)) {
        v.alias_of = t.text;
        v.alias_scope = scope;
      }
    }
    v.where = t.loc;
    // POV-Ray's comma after an argument is optional; one that is a block (an object, a
    // pigment, ...) cannot run on into the next argument, so none is needed after it.
    const bool block = v.kind != Value::Kind::Numeric && v.kind != Value::Kind::String;
    locals[m.parameters[i]] = std::move(v);
    if (block && i + 1 < m.parameters.size() && !peek().is(",") && !peek().is(")")) continue;
    const Token sep = next();
    if (i + 1 < m.parameters.size()) {
      if (!sep.is(",")) {
        fail(sep, sep.is(")") ? fmt::format("macro '{}' takes {} arguments, got {}", m.name,
                                            m.parameters.size(), i + 1)
                              : "expected ',' between the arguments of '" + m.name + "', found " +
                                    sep.describe());
      }
    } else if (!sep.is(")")) {
      fail(sep, sep.is(",") ? fmt::format("macro '{}' takes {} argument{}, got more", m.name,
                                          m.parameters.size(), m.parameters.size() == 1 ? "" : "s")
                            : "expected ')' after the arguments of '" + m.name + "', found " +
                                  sep.describe());
    }
  }
  if (m.parameters.empty()) {
    const Token close = next();
    if (!close.is(")"))
      fail(close, "macro '" + m.name + "' takes no arguments, found " + close.describe());
  }
  // The call's tokens are all read; the body follows them in the stream.
  Input in;
  in.tokenizer = std::make_shared<Tokenizer>(*m.source, m.body, m.body_end);
  in.directory = m.directory;
  in.conditionals_at_start = conditionals_.size();
  in.locals = std::move(locals);
  in.macro = std::move(macro);
  inputs_.push_back(std::move(in));
}

}  // namespace dispatcher::builtin
