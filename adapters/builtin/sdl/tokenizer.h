// Splits one POV-Ray scene or include file into tokens, each with its file:line:column.
// Directives come out as one token ("#declare" -> Directive "declare"); the parser gives
// them meaning. Comments (// and nested /* */) never leave the tokenizer.
#pragma once

#include <memory>
#include <string>

namespace dispatcher::builtin {

struct SourceLocation {
  std::shared_ptr<const std::string> file;  // shared by every token of a file
  int line = 1, column = 1;
  // "file:line:column: ", the prefix of every parse error.
  std::string prefix() const;
};

enum class TokenKind { Number, String, Word, Symbol, Directive, End };

struct Token {
  TokenKind kind = TokenKind::End;
  std::string text;   // word, symbol ("<", "<=", ...), directive name, string contents
  double number = 0;  // for Number
  SourceLocation loc;
  std::size_t offset = 0;  // where the token starts in its file's text (macro bodies)
  bool is(const char* symbol_or_word) const {
    return (kind == TokenKind::Symbol || kind == TokenKind::Word) && text == symbol_or_word;
  }
  // How the token reads in an error message: 'sphere', '{', end of file.
  std::string describe() const;
};

// Throws dispatcher::Error("file:line:column: ...") on bad input.
class Tokenizer {
public:
  Tokenizer(std::string file_name, std::string text);

  // Where the next token starts; restoring it re-reads from there (#while loops).
  struct Position {
    std::size_t offset = 0;
    int line = 1, column = 1;
  };
  // Reads [begin, end) of another tokenizer's text, sharing it: a macro body is re-read on
  // every call without copying its file.
  Tokenizer(const Tokenizer& source, Position begin, std::size_t end);

  Token next();
  // Whether the next token starts with `c` (skips space and comments, as next() would).
  bool next_is(char c) {
    skip_space_and_comments();
    return peek() == c;
  }

  Position position() const { return {pos_, line_, column_}; }
  void restore(Position p) {
    pos_ = p.offset;
    line_ = p.line;
    column_ = p.column;
  }
  const std::shared_ptr<const std::string>& file() const { return file_; }

private:
  void skip_space_and_comments();
  char peek(std::size_t ahead = 0) const {
    return pos_ + ahead < end_ ? (*text_)[pos_ + ahead] : '\0';
  }
  void advance();
  SourceLocation here() const { return {file_, line_, column_}; }
  [[noreturn]] void fail(const SourceLocation& at, const std::string& what) const;

  std::shared_ptr<const std::string> file_;
  std::shared_ptr<const std::string> text_;
  std::size_t end_ = 0;  // one past the last character this tokenizer reads
  std::size_t pos_ = 0;
  int line_ = 1, column_ = 1;
};

}  // namespace dispatcher::builtin
