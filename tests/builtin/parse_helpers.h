// What the built-in engine's parser tests share: the error a scene text gives, and the
// numbers it declares.
#pragma once

#include "adapters/builtin/sdl/parser.h"
#include "adapters/engine.h"

#include <gtest/gtest.h>

#include <string>

namespace dispatcher::builtin {

// The message of the Error that parsing `text` throws ("" when it parses).
inline std::string parse_error(const std::string& text) {
  Parser p;
  try {
    p.parse_string(text, "scene.pov");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

inline Numeric declared(const Parser& p, const std::string& name) {
  const Value* v = p.lookup(name);
  EXPECT_NE(v, nullptr) << name;
  if (!v) return {};
  EXPECT_EQ(v->kind, Value::Kind::Numeric) << name;
  return v->numeric;
}

inline double declared_float(const Parser& p, const std::string& name) {
  const Numeric n = declared(p, name);
  EXPECT_TRUE(n.is_float()) << name;
  return n.c[0];
}

}  // namespace dispatcher::builtin
