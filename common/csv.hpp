#pragma once
// A CSV writer over a stream: a header row, typed cells, a row end and an error check. Numbers
// are written with the stream's own `<<` at `precision` significant digits in the default
// floating-point format (what std::setprecision alone gives), so a writer produces the same bytes
// as a stream set up that way by hand. A text cell holding a comma, a double quote or a line
// break is quoted (RFC 4180: the field in double quotes, each quote doubled); other text is
// written as it is.
#include <initializer_list>
#include <ostream>
#include <string>
#include <string_view>
#include <type_traits>

namespace mhgame::csv {

/// The text of a cell as CSV holds it: `text` itself, or quoted when it holds , " CR or LF.
std::string quoted(std::string_view text);

class Writer {
 public:
  /// Writes into `os` (not owned; it must outlive the writer) and sets its precision.
  explicit Writer(std::ostream& os, int precision = 9);

  /// One row of column names.
  void header(std::initializer_list<std::string_view> names);

  /// A number cell: `v` through the stream's `<<` (e.g. 0.1 -> "0.1", 1e-12 -> "1e-12", inf ->
  /// "inf" at precision 9).
  Writer& cell(double v);
  /// An integer cell (not bool or char: those say what they mean as text or a number).
  template <class T, std::enable_if_t<std::is_integral_v<T> && !std::is_same_v<T, bool> &&
                                          !std::is_same_v<T, char>,
                                      int> = 0>
  Writer& cell(T v) {
    separate();
    os_ << v;
    return *this;
  }
  /// A text cell, quoted if needed (quoted()); an empty one is an empty cell.
  Writer& cell(std::string_view text);
  Writer& cell(const char* text) { return cell(std::string_view(text)); }
  Writer& cell(const std::string& text) { return cell(std::string_view(text)); }

  /// Ends the row (a line feed); the next cell starts a new row.
  void endRow();

  /// Has every write so far reached the stream (no failbit or badbit)?
  bool ok() const { return !os_.fail(); }

 private:
  void separate();

  std::ostream& os_;
  bool row_started_ = false;
};

}  // namespace mhgame::csv
